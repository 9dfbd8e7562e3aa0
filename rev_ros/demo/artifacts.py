"""Demo outputs: an MP4 of the camera view with the referring point, the anchors, the unsteered
tcp path (grey) and the steered one (blue, drawn as it goes), and a PNG plot of both paths against
the point."""
from pathlib import Path

import cv2
import numpy as np

POINT_COLOUR = (255, 40, 40)
ANCHOR_COLOUR = (255, 200, 0)
SLOT_COLOUR = (40, 220, 60)
PATH_COLOUR = (60, 140, 255)
UNSTEERED_COLOUR = (70, 70, 70)


def _pixel(project, point):
    uv = np.asarray(project(point), dtype=float).reshape(-1)
    return None if not np.all(np.isfinite(uv[:2])) else (int(round(uv[0])), int(round(uv[1])))


def _polyline(img, px, path, colour) -> None:
    pts = [px(p) for p in np.asarray(path)] if path is not None else []
    pts = np.array([p for p in pts if p is not None], dtype=np.int32)
    if len(pts) >= 2:
        cv2.polylines(img, [pts], False, colour, 2, cv2.LINE_AA)


def _legend(img, entries) -> None:
    """Colour samples with labels on a light box in the bottom-left corner."""
    h = img.shape[0]
    top = h - 8 - 16 * len(entries)
    cv2.rectangle(img, (4, top - 4), (190, h - 4), (235, 235, 235), -1)
    for j, (label, colour) in enumerate(entries):
        y = top + 16 * j + 8
        cv2.line(img, (10, y), (34, y), colour, 3, cv2.LINE_AA)
        cv2.putText(img, label, (40, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (20, 20, 20), 1, cv2.LINE_AA)


def annotate_frame(rgb, project, point=None, anchors=None, k=None, tcp_trace=None, scale: int = 4, text='',
                   unsteered=None):
    """Upscale one camera frame and draw the overlays.

    Args:
        rgb: (H, W, 3) uint8 camera frame.
        project: callable (3,) point in base_link -> (u, v) pixel of the original frame.
        point: (3,) referring point or None.
        anchors: (N1, >=3) anchor plan or None.
        k: index of the anchor steered through the point, or None.
        tcp_trace: (M, 3) executed tcp positions or None.
        scale: upscaling factor of the output frame.
        text: caption drawn in the top-left corner.
        unsteered: (U, 3) tcp path of the unsteered episode (drawn whole, grey) or None.

    Returns:
        (H*scale, W*scale, 3) uint8 annotated frame.
    """
    img = cv2.resize(np.ascontiguousarray(rgb), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def px(p):
        uv = _pixel(project, p)
        return None if uv is None else (uv[0] * scale + scale // 2, uv[1] * scale + scale // 2)

    _polyline(img, px, unsteered, UNSTEERED_COLOUR)
    _polyline(img, px, tcp_trace, PATH_COLOUR)
    if anchors is not None:
        for j, a in enumerate(np.asarray(anchors)):
            uv = px(a[:3])
            if uv is not None:
                colour = SLOT_COLOUR if k is not None and j == k else ANCHOR_COLOUR
                cv2.circle(img, uv, 6 if colour == SLOT_COLOUR else 4, colour, -1, cv2.LINE_AA)
    if point is not None:
        uv = px(point)
        if uv is not None:
            cv2.circle(img, uv, 9, POINT_COLOUR, 2, cv2.LINE_AA)
            cv2.drawMarker(img, uv, POINT_COLOUR, cv2.MARKER_CROSS, 10, 2)
    if text:
        cv2.putText(img, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    if unsteered is not None:
        _legend(img, [('unsteered (no point)', UNSTEERED_COLOUR), ('steered', PATH_COLOUR),
                      ('referring point', POINT_COLOUR)])
    return img


def write_video(frames, path, fps: float = 30.0) -> Path:
    """Write RGB frames (list of (H, W, 3) uint8) as an H.264 MP4 with imageio-ffmpeg."""
    import imageio.v2 as imageio
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(str(path), fps=fps, codec='libx264', quality=7, macro_block_size=16) as writer:
        for frame in frames:
            writer.append_data(frame)
    return path


def _closest(path, point):
    """The sample of `path` (T, 3) nearest to `point`."""
    path = np.asarray(path)
    return path[int(np.argmin(np.linalg.norm(path - np.asarray(point), axis=1)))]


def plot_path(tcp_path, path, point=None, object_position=None, anchors=None, title='', unsteered=None,
              tolerance_m: float = 0.05) -> Path:
    """PNG with top (x-y) and side (x-z) views of the steered and unsteered tcp paths and the point.

    Args:
        tcp_path: (T, 3) tcp positions of the steered episode in base_link, m.
        path: PNG file to write.
        point: (3,) referring point or None.
        object_position: (3,) initial object position or None.
        anchors: (N1, >=3) last anchor plan or None.
        title: figure title.
        unsteered: (U, 3) tcp path of the unsteered episode of the same seed, or None.
        tolerance_m: radius of the circle drawn around the point, m.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    tcp_path = np.asarray(tcp_path)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    for ax, (a, b, la, lb) in zip(axes, [(0, 1, 'x (m)', 'y (m)'), (0, 2, 'x (m)', 'z (m)')]):
        paths = [(unsteered, 'tab:gray', '--', 'unsteered tcp path')] if unsteered is not None else []
        paths.append((tcp_path, 'tab:blue', '-', 'steered tcp path' if unsteered is not None else 'tcp path'))
        for trace, colour, style, label in paths:
            trace = np.asarray(trace)
            ax.plot(trace[:, a], trace[:, b], style, color=colour, lw=1.8, label=label)
            if point is not None:
                near = _closest(trace, point)
                ax.plot([point[a], near[a]], [point[b], near[b]], ':', color=colour, lw=1.2,
                        label='closest approach' if colour == 'tab:blue' else None)
        ax.plot(tcp_path[0, a], tcp_path[0, b], 'o', color='black', ms=5, label='start')
        if anchors is not None:
            anchors = np.asarray(anchors)
            ax.plot(anchors[:, a], anchors[:, b], '.', color='orange', label='last anchor plan')
        if point is not None:
            ax.add_patch(plt.Circle((point[a], point[b]), tolerance_m, color='tab:red', fill=False, ls='--'))
            ax.plot(point[a], point[b], 'x', color='tab:red', ms=10, mew=2,
                    label=f'referring point ({100 * tolerance_m:.0f} cm tolerance)')
        if object_position is not None:
            ax.plot(object_position[a], object_position[b], 's', color='tab:green', label='object')
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
        ax.set_aspect('equal', adjustable='datalim')
        ax.grid(True, alpha=0.3)
    axes[0].set_title('top view')
    axes[1].set_title('side view')
    axes[1].legend(loc='upper left', bbox_to_anchor=(1.02, 1.0), fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def min_distance(tcp_path, point) -> float:
    """Minimum distance (m) between the tcp path (T, 3) and the point (3,)."""
    return float(np.min(np.linalg.norm(np.asarray(tcp_path) - np.asarray(point), axis=1)))
