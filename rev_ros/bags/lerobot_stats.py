"""Feature statistics in the form LeRobot keeps them (meta/stats.json, the episodes' stats/ columns).

Each feature gets min, max, mean, std, count and the quantiles q01 q10 q50 q90 q99 that LeRobot's
normalisers read. Vectors give per-dimension arrays (shape (D,)); scalar columns give shape (1,);
colour frames give per-channel arrays of shape (3, 1, 1) in [0, 1], computed on evenly sampled,
subsampled frames as LeRobot does, with `count` the number of frames sampled.
"""
import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = tuple(f'q{int(round(q * 100)):02d}' for q in QUANTILES)
IMAGE_SAMPLES_MIN = 100
IMAGE_SAMPLES_MAX = 10_000
IMAGE_SIDE_TARGET = 150  # frames larger than twice this are strided down to about this size


def vector_stats(values: np.ndarray) -> dict:
    """Stats of an (N,) or (N, D) array over its first axis; (N,) gives shape (1,) entries."""
    data = np.asarray(values, np.float64)
    data = data.reshape(len(data), -1)
    stats = {'min': data.min(axis=0), 'max': data.max(axis=0), 'mean': data.mean(axis=0),
             'std': data.std(axis=0), 'count': np.array([len(data)], np.int64)}
    for key, value in zip(QUANTILE_KEYS, np.quantile(data, QUANTILES, axis=0)):
        stats[key] = value
    return stats


def sampled_frame_indices(num_frames: int) -> np.ndarray:
    """Frame indices to take image stats on: all of a short episode, about N**0.75 of a long one."""
    wanted = min(num_frames, max(IMAGE_SAMPLES_MIN, min(int(num_frames ** 0.75), IMAGE_SAMPLES_MAX)))
    return np.unique(np.round(np.linspace(0, num_frames - 1, wanted)).astype(int))


def image_stats(rgb: np.ndarray) -> dict:
    """Per-channel stats (3, 1, 1) in [0, 1] of (K, H, W, 3) uint8 frames, on sampled frames."""
    frames = rgb[sampled_frame_indices(len(rgb))]
    side = max(frames.shape[1:3])
    if side >= 2 * IMAGE_SIDE_TARGET:
        step = side // IMAGE_SIDE_TARGET
        frames = frames[:, ::step, ::step]
    pixels = frames.reshape(-1, 3).astype(np.float64) / 255.0
    flat = vector_stats(pixels)
    stats = {key: value.reshape(3, 1, 1) for key, value in flat.items() if key != 'count'}
    stats['count'] = np.array([len(frames)], np.int64)
    return stats


def aggregate(per_episode: list) -> dict:
    """Dataset stats of one feature from its episodes' stats, the way LeRobot combines them.

    Means weighted by count, the pooled variance, min of mins, max of maxes; quantiles cannot be
    pooled exactly, so (as LeRobot does) the lower ones take the smallest and the upper ones the
    largest episode value.
    """
    counts = np.array([s['count'][0] for s in per_episode], np.float64)
    means = np.stack([s['mean'] for s in per_episode])
    weights = (counts / counts.sum()).reshape((-1,) + (1,) * (means.ndim - 1))
    mean = (weights * means).sum(axis=0)
    variance = (weights * (np.stack([s['std'] for s in per_episode]) ** 2 + (means - mean) ** 2)).sum(axis=0)
    stats = {'min': np.min([s['min'] for s in per_episode], axis=0),
             'max': np.max([s['max'] for s in per_episode], axis=0),
             'mean': mean, 'std': np.sqrt(variance), 'count': np.array([int(counts.sum())], np.int64)}
    for key, q in zip(QUANTILE_KEYS, QUANTILES):
        values = np.stack([s[key] for s in per_episode])
        stats[key] = values.min(axis=0) if q <= 0.5 else values.max(axis=0)
    return stats


def to_json(stats: dict) -> dict:
    """{feature: {stat: nested lists}} ready for json.dump."""
    return {feature: {key: np.asarray(value).tolist() for key, value in entry.items()}
            for feature, entry in stats.items()}
