"""Demo outputs: an MP4 of the camera view with the referring point and anchors drawn, and a
PNG plot of the tcp path against the point."""
from pathlib import Path

import cv2
import numpy as np

POINT_COLOUR = (255, 40, 40)
ANCHOR_COLOUR = (255, 200, 0)
SLOT_COLOUR = (40, 220, 60)
PATH_COLOUR = (60, 140, 255)


def _pixel(project, point):
    uv = np.asarray(project(point), dtype=float).reshape(-1)
    return None if not np.all(np.isfinite(uv[:2])) else (int(round(uv[0])), int(round(uv[1])))


def annotate_frame(rgb, project, point=None, anchors=None, k=None, tcp_trace=None, scale: int = 4, text=''):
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

    Returns:
        (H*scale, W*scale, 3) uint8 annotated frame.
    """
    img = cv2.resize(np.ascontiguousarray(rgb), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def px(p):
        uv = _pixel(project, p)
        return None if uv is None else (uv[0] * scale + scale // 2, uv[1] * scale + scale // 2)

    if tcp_trace is not None and len(tcp_trace) >= 2:
        pts = [px(p) for p in tcp_trace]
        pts = np.array([p for p in pts if p is not None], dtype=np.int32)
        if len(pts) >= 2:
            cv2.polylines(img, [pts], False, PATH_COLOUR, 2, cv2.LINE_AA)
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


def plot_path(tcp_path, path, point=None, object_position=None, anchors=None, title='') -> Path:
    """PNG with top (x-y) and side (x-z) views of the tcp path and the referring point.

    Args:
        tcp_path: (T, 3) tcp positions in base_link, m.
        path: PNG file to write.
        point: (3,) referring point or None.
        object_position: (3,) initial object position or None.
        anchors: (N1, >=3) last anchor plan or None.
        title: figure title.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    tcp_path = np.asarray(tcp_path)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, (a, b, la, lb) in zip(axes, [(0, 1, 'x (m)', 'y (m)'), (0, 2, 'x (m)', 'z (m)')]):
        ax.plot(tcp_path[:, a], tcp_path[:, b], '-', color='tab:blue', label='tcp path')
        ax.plot(tcp_path[0, a], tcp_path[0, b], 'o', color='tab:blue', label='start')
        if anchors is not None:
            anchors = np.asarray(anchors)
            ax.plot(anchors[:, a], anchors[:, b], '.', color='orange', label='last anchor plan')
        if point is not None:
            circle = plt.Circle((point[a], point[b]), 0.05, color='tab:red', fill=False, ls='--')
            ax.add_patch(circle)
            ax.plot(point[a], point[b], 'x', color='tab:red', ms=10, mew=2, label='referring point (5 cm)')
        if object_position is not None:
            ax.plot(object_position[a], object_position[b], 's', color='tab:green', label='object')
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
        ax.set_aspect('equal', adjustable='datalim')
        ax.grid(True, alpha=0.3)
    axes[0].set_title('top view')
    axes[1].set_title('side view')
    axes[1].legend(loc='best', fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def min_distance(tcp_path, point) -> float:
    """Minimum distance (m) between the tcp path (T, 3) and the point (3,)."""
    return float(np.min(np.linalg.norm(np.asarray(tcp_path) - np.asarray(point), axis=1)))
