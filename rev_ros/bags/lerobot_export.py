"""Write demonstration bags as a LeRobotDataset (codebase v3.0) for LeRobot's ACT / Diffusion Policy.

The layout follows LeRobot's own definition (src/lerobot/datasets/utils.py and lerobot_dataset.py):
meta/info.json, meta/stats.json, meta/tasks.parquet, meta/episodes/chunk-000/file-000.parquet, frame
rows of many episodes per data/chunk-XXX/file-YYY.parquet, and per camera key one mp4 per chunk file
holding the episodes one after another (each episode's from/to timestamps locate it). A file rolls
over to the next index at LeRobot's default sizes. Written with pyarrow and imageio-ffmpeg (h264);
LeRobot itself is not needed.

One LeRobot frame per camera frame: `observation.state` is the measured joint1..joint6 (rad) and
gripper opening (m), `action` the joint1..joint6 + gripper command of /joint_ctrl_single, both
held (latest sample at or before the frame time; the first sample for frames before it). Frame
timestamps are frame_index / fps, the way LeRobot records: the mp4 plays at that rate.
"""
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from rev_ros.bags import layout, lerobot_stats
from rev_ros.bags.read import load_episodes

CODEBASE_VERSION = 'v3.0'
CHUNKS_SIZE = 1000  # files per chunk directory
DATA_FILES_SIZE_IN_MB = 100
VIDEO_FILES_SIZE_IN_MB = 200
INFO_PATH = 'meta/info.json'
STATS_PATH = 'meta/stats.json'
TASKS_PATH = 'meta/tasks.parquet'
EPISODES_PATH = 'meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet'
DATA_PATH = 'data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet'
VIDEO_PATH = 'videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4'

STATE_KEY = 'observation.state'
ACTION_KEY = 'action'
IMAGE_KEY = 'observation.images.color'
JOINT_NAMES = list(layout.ARM_JOINTS) + [layout.GRIPPER_JOINT]
ROBOT_TYPE = 'piper'
DEFAULT_TASK = 'demonstration'  # task text when neither --task-text nor the bag names one
VIDEO_CODEC = 'libx264'  # LeRobot reads h264, hevc and av1; h264 decodes everywhere
VIDEO_OUTPUT_PARAMS = ['-g', '2', '-crf', '23', '-preset', 'fast']  # key frames every 2 for random access
RATE_TOLERANCE = 0.05  # an episode whose camera rate differs more from fps gets a warning

DEFAULT_FEATURES = {
    'timestamp': {'dtype': 'float32', 'shape': [1], 'names': None},
    'frame_index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'episode_index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'task_index': {'dtype': 'int64', 'shape': [1], 'names': None},
}


class SkipEpisode(Exception):
    """An episode that cannot become LeRobot frames; the message says why."""


def held(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """values of the latest `times` at or before each of `at` (zero-order hold); the first before it."""
    i = np.searchsorted(times, at, side='right') - 1
    return values[np.clip(i, 0, len(times) - 1)]


def camera_fps(episodes: list) -> int:
    """The camera rate in whole frames per second, from the median frame interval of all episodes."""
    gaps = np.concatenate([np.diff(ep.image_times) for ep in episodes] or [np.zeros(0)])
    gaps = gaps[gaps > 0]
    if not len(gaps):
        raise ValueError('cannot tell the camera rate (no episode has two frames); pass fps')
    return max(1, int(round(1.0 / float(np.median(gaps)))))


def episode_columns(ep, fps: int, shape: tuple | None) -> dict:
    """The state, action and rgb of one episode, one row per camera frame; SkipEpisode if unusable."""
    if not len(ep.cmd_times):
        raise SkipEpisode(f'has no {layout.JOINT_CTRL_SINGLE} commands to take the action from')
    if shape is not None and ep.rgb.shape[1:] != shape:
        raise SkipEpisode(f'frames are {ep.rgb.shape[1:]}, the dataset\'s are {shape}')
    measured = np.column_stack([ep.q, ep.gripper])
    state = held(ep.joint_times, measured, ep.image_times).astype(np.float32)
    action = held(ep.cmd_times, np.asarray(ep.cmd)[:, :7], ep.image_times).astype(np.float32)
    if not (np.all(np.isfinite(state)) and np.all(np.isfinite(action))):
        raise SkipEpisode('joint states or commands are not finite (gripper opening not recorded?)')
    return {'state': state, 'action': action, 'rgb': ep.rgb}


def rate_warning(ep, fps: int) -> str:
    """A warning line when the episode's camera rate is far from fps ('' when it is close)."""
    gaps = np.diff(ep.image_times)
    if not len(gaps) or np.median(gaps) <= 0:
        return ''
    rate = 1.0 / float(np.median(gaps))
    if abs(rate - fps) <= RATE_TOLERANCE * fps:
        return ''
    return f'camera runs at {rate:.1f} Hz; its frames are stamped at {fps} fps'


def _next_file(chunk_index: int, file_index: int) -> tuple:
    """The (chunk, file) indices after these, CHUNKS_SIZE files to a chunk."""
    return (chunk_index + 1, 0) if file_index + 1 >= CHUNKS_SIZE else (chunk_index, file_index + 1)


class _VideoFiles:
    """Appends episodes' frames to the current mp4 of one camera key, rolling over by size."""

    def __init__(self, root: Path, key: str, fps: int):
        self.root, self.key, self.fps = root, key, fps
        self.chunk_index = self.file_index = 0
        self.frames = 0  # frames in the current file
        self._writer = None
        self._path = None
        self.pix_fmt = None

    def add(self, rgb: np.ndarray) -> dict:
        """Encode (K, H, W, 3) uint8 frames; the episode's videos/<key>/... columns."""
        # ffmpeg creates and fills the file as it encodes, so the size on disk lags a little.
        written = self._path.stat().st_size if self._writer is not None and self._path.exists() else 0
        if written >= VIDEO_FILES_SIZE_IN_MB * 2 ** 20:
            self.close()
            self.chunk_index, self.file_index = _next_file(self.chunk_index, self.file_index)
        if self._writer is None:
            self._open(rgb.shape[1:3])
        start = self.frames
        for frame in rgb:
            self._writer.send(np.ascontiguousarray(frame))
        self.frames += len(rgb)
        prefix = f'videos/{self.key}/'
        return {prefix + 'chunk_index': self.chunk_index, prefix + 'file_index': self.file_index,
                prefix + 'from_timestamp': start / self.fps, prefix + 'to_timestamp': self.frames / self.fps}

    def _open(self, size_hw: tuple) -> None:
        import imageio_ffmpeg
        h, w = size_hw
        # yuv420p halves the chroma resolution, so it needs even sides; odd ones keep full chroma.
        self.pix_fmt = 'yuv420p' if h % 2 == 0 and w % 2 == 0 else 'yuv444p'
        self._path = self.root / VIDEO_PATH.format(video_key=self.key, chunk_index=self.chunk_index,
                                                   file_index=self.file_index)
        self._path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio_ffmpeg.write_frames(
            str(self._path), (w, h), fps=self.fps, codec=VIDEO_CODEC, pix_fmt_in='rgb24', pix_fmt_out=self.pix_fmt,
            quality=None, macro_block_size=1, ffmpeg_log_level='error', output_params=VIDEO_OUTPUT_PARAMS)
        self._writer.send(None)
        self.frames = 0

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


class _DataFiles:
    """Appends episodes' frame rows to the current data parquet, rolling over by size."""

    def __init__(self, root: Path):
        self.root = root
        self.chunk_index = self.file_index = 0
        self.schema = pa.schema([
            (STATE_KEY, pa.list_(pa.float32(), len(JOINT_NAMES))),
            (ACTION_KEY, pa.list_(pa.float32(), len(JOINT_NAMES))),
            ('timestamp', pa.float32()), ('frame_index', pa.int64()), ('episode_index', pa.int64()),
            ('index', pa.int64()), ('task_index', pa.int64())])
        self._writer = None
        self._bytes = 0

    def add(self, columns: dict) -> dict:
        """Write one episode's rows (name -> array); the episode's data/... columns."""
        if self._writer is not None and self._bytes >= DATA_FILES_SIZE_IN_MB * 2 ** 20:
            self.close()
            self.chunk_index, self.file_index = _next_file(self.chunk_index, self.file_index)
        if self._writer is None:
            path = self.root / DATA_PATH.format(chunk_index=self.chunk_index, file_index=self.file_index)
            path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = pq.ParquetWriter(path, self.schema, compression='snappy')
            self._bytes = 0
        arrays = []
        for field in self.schema:
            values = columns[field.name]
            if pa.types.is_fixed_size_list(field.type):
                flat = pa.array(np.ascontiguousarray(values).reshape(-1), field.type.value_type)
                arrays.append(pa.FixedSizeListArray.from_arrays(flat, field.type.list_size))
            else:
                arrays.append(pa.array(values, field.type))
        table = pa.Table.from_arrays(arrays, schema=self.schema)
        self._writer.write_table(table)
        self._bytes += table.nbytes
        return {'data/chunk_index': self.chunk_index, 'data/file_index': self.file_index}

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def _features(fps: int, shape: tuple, pix_fmt: str) -> dict:
    h, w, c = (int(v) for v in shape)
    vector = {'dtype': 'float32', 'shape': [len(JOINT_NAMES)], 'names': list(JOINT_NAMES)}
    video_info = {'video.height': h, 'video.width': w, 'video.codec': 'h264', 'video.pix_fmt': pix_fmt,
                  'video.is_depth_map': False, 'video.fps': fps, 'video.channels': c, 'has_audio': False}
    return {STATE_KEY: dict(vector), ACTION_KEY: dict(vector),
            IMAGE_KEY: {'dtype': 'video', 'shape': [h, w, c], 'names': ['height', 'width', 'channels'],
                        'info': video_info},
            **{key: dict(value) for key, value in DEFAULT_FEATURES.items()}}


def _write_tasks(root: Path, tasks: list) -> None:
    """meta/tasks.parquet as pandas writes a frame indexed by task text with a task_index column."""
    table = pa.table({'task_index': pa.array(range(len(tasks)), pa.int64()),
                      '__index_level_0__': pa.array(tasks, pa.string())})
    pandas_meta = {
        'index_columns': ['__index_level_0__'],
        'column_indexes': [{'name': None, 'field_name': None, 'pandas_type': 'unicode', 'numpy_type': 'object',
                            'metadata': {'encoding': 'UTF-8'}}],
        'columns': [{'name': 'task_index', 'field_name': 'task_index', 'pandas_type': 'int64',
                     'numpy_type': 'int64', 'metadata': None},
                    {'name': None, 'field_name': '__index_level_0__', 'pandas_type': 'unicode',
                     'numpy_type': 'object', 'metadata': None}],
        'creator': {'library': 'pyarrow', 'version': pa.__version__}, 'pandas_version': '2.2.3'}
    table = table.replace_schema_metadata({b'pandas': json.dumps(pandas_meta).encode()})
    pq.write_table(table, root / TASKS_PATH)


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=4, ensure_ascii=False) + '\n', encoding='utf-8')


def _task_of(ep, task_text: str | None) -> str:
    if task_text:
        return task_text
    task = ep.metadata.get('task') if isinstance(ep.metadata, dict) else None
    return task if isinstance(task, str) and task.strip() else DEFAULT_TASK


def _episode_name(i: int, ep) -> str:
    seed = ep.metadata.get('seed') if isinstance(ep.metadata, dict) else None
    return f'episode {i}' + (f' (seed {seed})' if seed is not None else '')


def export_lerobot(bag_dir, out_dir, task_text: str | None = None, fps: int | None = None,
                   progress: bool = True, warn=None) -> dict:
    """Export every episode bag at or below `bag_dir` as a LeRobotDataset v3.0 in `out_dir`.

    Args:
        bag_dir: a folder of episode bags (or one bag).
        out_dir: the dataset root to create; it must not exist or be empty.
        task_text: the task prompt of every episode; default each bag's metadata 'task'.
        fps: frames per second of the dataset; default the camera rate (median frame interval).
        progress: show a tqdm progress bar.
        warn: callable taking one warning line (a bag or episode skipped); default prints.

    Returns:
        {'out', 'fps', 'episodes' (exported), 'frames', 'tasks', 'skipped' (bags + episodes),
        'skipped_bags': {path: reason}, 'skipped_episodes': {name: reason}}. Nothing is written
        when no episode can be exported.

    Raises:
        FileNotFoundError: no such `bag_dir`. FileExistsError: `out_dir` holds files.
        ValueError: fps is not a positive whole number, or cannot be told from the bags.
    """
    warn = warn or tqdm.write
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise FileExistsError(f'{out} exists and is not an empty directory')
    if fps is not None and (int(fps) != fps or fps <= 0):
        raise ValueError(f'fps must be a positive whole number, got {fps}')
    episodes, errors = load_episodes(bag_dir)
    skipped_bags = {str(err.path): err.reason for err in errors}
    for path, reason in skipped_bags.items():
        warn(f'warning: skipping bag {path}: {reason}')
    fps = int(fps) if fps is not None else (camera_fps(episodes) if episodes else 0)
    summary = {'out': str(out), 'fps': fps, 'episodes': 0, 'frames': 0, 'tasks': [],
               'skipped_bags': skipped_bags, 'skipped_episodes': {}}
    created = not out.exists()
    try:
        _export(episodes, out, task_text, fps, progress, warn, summary)
        if not summary['episodes']:
            _remove(out, created)
    except BaseException:
        _remove(out, created)  # no half-written dataset is left behind
        raise
    summary['skipped'] = len(skipped_bags) + len(summary['skipped_episodes'])
    return summary


def _remove(out: Path, created: bool) -> None:
    """Remove what the export wrote: `out` itself when it made it, else what is inside."""
    if not out.exists():
        return
    if created:
        shutil.rmtree(out)
        return
    for path in out.iterdir():
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()


def _export(episodes: list, out: Path, task_text, fps: int, progress: bool, warn, summary: dict) -> None:
    """Write the dataset files for `episodes` into `out`, filling `summary`."""
    videos, data = _VideoFiles(out, IMAGE_KEY, fps), _DataFiles(out)
    tasks, rows, stats_rows, shape = [], [], [], None
    total = 0
    try:
        for i, ep in enumerate(tqdm(episodes, desc='export-lerobot', unit='episode', disable=not progress)):
            try:
                cols = episode_columns(ep, fps, shape)
            except SkipEpisode as why:
                summary['skipped_episodes'][_episode_name(i, ep)] = str(why)
                warn(f'warning: skipping {_episode_name(i, ep)}: {why}')
                continue
            if note := rate_warning(ep, fps):
                warn(f'warning: {_episode_name(i, ep)}: {note}')
            shape = ep.rgb.shape[1:]
            task = _task_of(ep, task_text)
            if task not in tasks:
                tasks.append(task)
            k, index = len(ep.rgb), len(rows)
            frame_index = np.arange(k, dtype=np.int64)
            columns = {STATE_KEY: cols['state'], ACTION_KEY: cols['action'],
                       'timestamp': (frame_index / fps).astype(np.float32), 'frame_index': frame_index,
                       'episode_index': np.full(k, index, np.int64), 'index': total + frame_index,
                       'task_index': np.full(k, tasks.index(task), np.int64)}
            row = {'episode_index': index, 'tasks': [task], 'length': k, **data.add(columns),
                   'dataset_from_index': total, 'dataset_to_index': total + k, **videos.add(cols['rgb'])}
            ep_stats = {key: lerobot_stats.vector_stats(value) for key, value in columns.items()}
            ep_stats[IMAGE_KEY] = lerobot_stats.image_stats(cols['rgb'])
            for feature, entry in ep_stats.items():
                row.update({f'stats/{feature}/{stat}': np.asarray(v).tolist() for stat, v in entry.items()})
            row.update({'meta/episodes/chunk_index': 0, 'meta/episodes/file_index': 0})
            rows.append(row)
            stats_rows.append((columns, ep_stats[IMAGE_KEY]))
            total += k
    finally:
        videos.close()
        data.close()
    if not rows:
        return
    _write_meta(out, fps, shape, videos.pix_fmt, tasks, rows, stats_rows)
    summary.update(episodes=len(rows), frames=total, tasks=tasks)


def _write_meta(out: Path, fps: int, shape: tuple, pix_fmt: str, tasks: list, rows: list, stats_rows: list):
    """meta/: the episodes table, the tasks, the dataset stats and info.json."""
    path = out / EPISODES_PATH.format(chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows), path, compression='snappy')
    _write_tasks(out, tasks)
    # Frame columns: exact stats over all frames; images: LeRobot's pooling of the episodes' stats.
    stats = {key: lerobot_stats.vector_stats(np.concatenate([cols[key] for cols, _ in stats_rows]))
             for key in stats_rows[0][0]}
    stats[IMAGE_KEY] = lerobot_stats.aggregate([image for _, image in stats_rows])
    _write_json(out / STATS_PATH, lerobot_stats.to_json(stats))
    total = rows[-1]['dataset_to_index']
    _write_json(out / INFO_PATH, {
        'codebase_version': CODEBASE_VERSION, 'robot_type': ROBOT_TYPE, 'total_episodes': len(rows),
        'total_frames': total, 'total_tasks': len(tasks), 'chunks_size': CHUNKS_SIZE,
        'data_files_size_in_mb': DATA_FILES_SIZE_IN_MB, 'video_files_size_in_mb': VIDEO_FILES_SIZE_IN_MB,
        'fps': fps, 'splits': {'train': f'0:{len(rows)}'}, 'data_path': DATA_PATH, 'video_path': VIDEO_PATH,
        'features': _features(fps, shape, pix_fmt)})
