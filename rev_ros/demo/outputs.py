"""What `rev demo` leaves behind: demo.mp4 and tcp_path.png with the unsteered and the steered
tcp path, result.json, and the printout comparing the two distances to the point."""
from pathlib import Path

import numpy as np

from rev_ros.demo.scene import UNSTEERED_SOURCE
from sim_bridge.referring_points import path_distance

TOLERANCE_M = 0.05  # the -via tasks' via_success_radius_m


def _outcome(ok) -> str:
    return 'SUCCESS' if ok else 'FAILED'


def _title(args, scene, task_ok: bool, distance) -> str:
    if scene.point is None:
        return f'{args.task} seed {args.seed}, no point: task {_outcome(task_ok)}'
    return (f'{args.task} seed {args.seed}, {scene.kind} point: unsteered misses it by '
            f'{100 * scene.unsteered_miss_m:.1f} cm (task {_outcome(scene.unsteered_task_success)}), '
            f'steered passes within {100 * distance:.1f} cm (task {_outcome(task_ok)})')


def write_outputs(args, observer, scene, out: Path) -> dict:
    """Write demo.mp4 and tcp_path.png under `out`; returns the result dict (result.json).

    Args:
        args: the `rev demo` namespace.
        observer: the DemoObserver that recorded the steered episode.
        scene: rev_ros.demo.scene.DemoScene (point and unsteered path).
        out: output directory.
    """
    from rev_ros.demo.artifacts import annotate_frame, plot_path, write_video
    from sim_bridge.camera import Camera
    from sim_bridge.sim_config import load_sim_config
    camera = Camera(load_sim_config().camera)
    point, tcp = scene.point, observer.tcp_path()
    frames = [annotate_frame(rgb, camera.project, point, anchors, k, tcp[:n] if n else None,
                             text=f't={t - observer.frames[0][0]:.1f}s', unsteered=scene.unsteered)
              for t, rgb, n, anchors, k in observer.frames]
    video = write_video(frames, out / 'demo.mp4') if frames else None
    distance = path_distance(tcp, point) if point is not None and len(tcp) else None
    success = observer.task_status.get('success_so_far', observer.task_status.get('success', 'False'))
    task_ok = str(success).lower() == 'true'
    plot = plot_path(tcp, out / 'tcp_path.png', point, scene.object_position, observer.anchors,
                     title=_title(args, scene, task_ok, distance), unsteered=scene.unsteered,
                     tolerance_m=TOLERANCE_M)
    return {'task': args.task, 'seed': args.seed, 'task_success': task_ok,
            'referring_point': None if point is None else point.tolist(), 'point_kind': scene.kind,
            'point_note': scene.note, 'min_distance_m': distance,
            'passed_point': None if distance is None else distance <= TOLERANCE_M,
            'unsteered_source': None if point is None else UNSTEERED_SOURCE,
            'unsteered_task_success': scene.unsteered_task_success, 'unsteered_miss_m': scene.unsteered_miss_m,
            'video': str(video) if video else None, 'plot': str(plot), 'frames': len(frames)}


def print_result(result: dict) -> None:
    """The printout of a finished demo run."""
    print('[rev demo] ---------------- result ----------------')
    print(f'  task {result["task"]} (seed {result["seed"]})')
    if result['min_distance_m'] is not None:
        miss, near = 100 * result['unsteered_miss_m'], 100 * result['min_distance_m']
        steered = (f'steered path passes within {near:.1f} cm' if result['passed_point']
                   else f'steered path comes within {near:.1f} cm only (missed)')
        print(f'  {result["point_kind"]} point {np.round(result["referring_point"], 3).tolist()}: '
              f'unsteered path misses the point by {miss:.1f} cm; {steered} (tolerance {100 * TOLERANCE_M:.0f} cm)')
        print(f'  unsteered ({result["unsteered_source"]}): task {_outcome(result["unsteered_task_success"])}')
        print(f'  steered (three nodes over DDS): task {_outcome(result["task_success"])}')
    else:
        print(f'  no referring point: task {_outcome(result["task_success"])}')
    print(f'  video: {result["video"]}\n  plot:  {result["plot"]}')
    print(f'  nodes exited with {result["exit_codes"]}')
