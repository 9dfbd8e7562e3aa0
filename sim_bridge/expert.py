"""Scripted expert: Cartesian waypoints per task, joined by minimum-jerk segments at dt.

The plan is a dense stream of (tcp pose (7,), gripper opening m) at the task's control rate,
exactly N samples long (sample 0 = the current pose), so a demonstration has N steps. Targets go
through the same IK + Ruckig servo as the policy's. Grasps tilt the tool about the finger axis
(the top of the gripper leans back toward the robot), which keeps PiPER's wrist (J5 +-70 deg)
comfortably inside its limits over the workspace.

    pick_place: approach | descend | close+wait | lift | carry | lower | open | retreat | hold
    lift:       approach | descend | close+wait | lift | hold
    push:       approach (closed) | descend behind block | push to zone | retreat | hold
"""
from dataclasses import dataclass

import numpy as np

from sim_bridge.rotations import matrix_to_quat, min_jerk, quat_to_matrix, slerp

OPEN_M = 0.08
CLOSED_M = 0.0
UP = np.array([0.0, 0.0, 1.0])


@dataclass
class ExpertConfig:
    """Geometry of the scripted motions.

    Args:
        tilt_deg: tilt of the tool axis from vertical, deg (lean back toward the robot).
        grasp_height_m: tcp height above the cube centre when grasping, m.
        approach_m: pre-grasp distance back along the tool axis, m.
        lift_m: tcp height above the table when carrying, m.
        lift_task_height_m: tcp height reached by the lift task, m.
        push_height_m: tcp height while pushing, m.
        push_clearance_m: gap between pads and block at the push start, m.
        pad_half_m: half thickness of the closed pads along the push direction, m.
    """

    tilt_deg: float = 20.0
    grasp_height_m: float = 0.015
    approach_m: float = 0.08
    lift_m: float = 0.12
    lift_task_height_m: float = 0.17
    push_height_m: float = 0.03
    push_clearance_m: float = 0.03
    pad_half_m: float = 0.012


def tool_rotation(finger_axis, tilt_rad: float) -> np.ndarray:
    """Tool frame whose x is the (horizontal) finger axis and z points down, leaning outward.

    Args:
        finger_axis: (3,) horizontal finger closing direction.
        tilt_rad: angle between the tool z axis and straight down, rad.

    Returns:
        (3, 3) rotation, columns x y z of the tcp frame in base_link.
    """
    x = np.asarray(finger_axis, dtype=float)
    x = x / np.linalg.norm(x)
    lean = np.cross(x, UP)  # horizontal, perpendicular to the fingers
    z = np.cos(tilt_rad) * -UP + np.sin(tilt_rad) * lean
    return np.column_stack([x, np.cross(z, x), z])


def _finger_axis(candidates_rad, position) -> np.ndarray:
    """Among horizontal directions at the given angles, the one closest to the tangential one."""
    az = np.arctan2(position[1], position[0])
    tangential = np.array([-np.sin(az), np.cos(az), 0.0])
    dirs = [np.array([np.cos(a), np.sin(a), 0.0]) for a in candidates_rad]
    return max(dirs, key=lambda d: float(d @ tangential))


def _yaw(quat) -> float:
    R = quat_to_matrix(quat)
    return float(np.arctan2(R[1, 0], R[0, 0]))


class ScriptedExpert:
    """Plans one demonstration for a task from the scene's ground truth.

    Args:
        task: TaskConfig (kind, N, dt, object size).
        cfg: motion geometry.
    """

    def __init__(self, task, cfg: ExpertConfig | None = None):
        self.task = task
        self.cfg = cfg or ExpertConfig()

    def plan(self, scene_state) -> list:
        """Dense target stream for one episode.

        Args:
            scene_state: SimWorld.scene_state() (tcp pose, gripper, object pose, goal).

        Returns:
            list of N tuples (pose7 (7,) ndarray, gripper opening m); sample 0 = current pose.
        """
        builder = {'pick_place': self._pick_place, 'lift': self._lift, 'push': self._push}[self.task.kind]
        start = (np.asarray(scene_state.tcp_pose7, dtype=float), float(scene_state.gripper_m))
        return _sample(start, builder(scene_state), self.task.N)

    # ---- per-task waypoints: list of (steps, pose7, gripper_m) -----------------------------------
    def _grasp(self, s):
        c, obj = self.cfg, np.asarray(s.object_pose7)
        yaw = _yaw(obj[3:])
        if self.task.grasp_yaw == 'tangential':
            yaw = np.arctan2(obj[1], obj[0]) + np.pi / 2  # the object's own yaw is not looked at
        axis = _finger_axis([yaw + k * np.pi / 2 for k in range(4)], obj[:3])
        R = tool_rotation(axis, np.deg2rad(c.tilt_deg))
        grasp = obj[:3] + np.array([0.0, 0.0, c.grasp_height_m])
        pre = grasp - c.approach_m * R[:, 2]
        return R, _pose(pre, R), _pose(grasp, R)

    def _lift(self, s):
        _, pre, grasp = self._grasp(s)
        up = grasp.copy()
        up[2] = self.cfg.lift_task_height_m
        return [(33, pre, OPEN_M), (15, grasp, OPEN_M), (15, grasp, CLOSED_M), (30, up, CLOSED_M)]

    def _pick_place(self, s):
        c = self.cfg
        R, pre, grasp = self._grasp(s)
        lifted = grasp.copy()
        lifted[2] = c.lift_m
        goal = np.asarray(s.goal_position, dtype=float)
        axis = _finger_axis([np.arctan2(R[1, 0], R[0, 0]) + k * np.pi / 2 for k in range(4)], goal)
        Rp = tool_rotation(axis, np.deg2rad(c.tilt_deg))
        place = _pose(goal + np.array([0, 0, s.goal_top_z + 0.5 * self.task.object_size_m + c.grasp_height_m
                                       + 0.005]), Rp)
        above = place.copy()
        above[2] = c.lift_m
        retreat = _pose(place[:3] - c.approach_m * Rp[:, 2], Rp)
        return [(33, pre, OPEN_M), (15, grasp, OPEN_M), (15, grasp, CLOSED_M), (15, lifted, CLOSED_M),
                (30, above, CLOSED_M), (15, place, CLOSED_M), (12, place, OPEN_M), (15, retreat, OPEN_M)]

    def _push(self, s):
        c, obj = self.cfg, np.asarray(s.object_pose7)
        goal = np.asarray(s.goal_position, dtype=float)
        d = goal[:2] - obj[:2]
        d = np.append(d / np.linalg.norm(d), 0.0)
        ang = np.arctan2(d[1], d[0])
        axis = _finger_axis([ang + k * np.pi / 2 for k in range(4)], obj[:3])
        R = tool_rotation(axis, np.deg2rad(c.tilt_deg))
        back = 0.5 * self.task.object_size_m + c.pad_half_m
        start = np.append(obj[:2] - (back + c.push_clearance_m) * d[:2], c.push_height_m)
        end = np.append(goal[:2] - back * d[:2], c.push_height_m)
        above = start + np.array([0.0, 0.0, 0.08])
        retreat = end - 0.04 * d + np.array([0.0, 0.0, 0.06])
        return [(36, _pose(above, R), CLOSED_M), (18, _pose(start, R), CLOSED_M),
                (42, _pose(end, R), CLOSED_M), (15, _pose(retreat, R), CLOSED_M)]


def _pose(position, R) -> np.ndarray:
    return np.concatenate([np.asarray(position, dtype=float), matrix_to_quat(R)])


def _sample(start, waypoints, n: int) -> list:
    """Join waypoints with min-jerk segments; pad with the last target to exactly n samples."""
    pose, grip = start
    out = [(pose.copy(), grip)]
    for steps, target, g in waypoints:
        for k in range(1, steps + 1):
            s = min_jerk(k / steps)
            p = pose[:3] + s * (target[:3] - pose[:3])
            out.append((np.concatenate([p, slerp(pose[3:], target[3:], s)]), float(g)))
        pose, grip = np.asarray(target, dtype=float), g
    if len(out) > n:
        raise ValueError(f'expert script needs {len(out)} steps but the task allows N={n}')
    while len(out) < n:
        out.append((pose.copy(), float(grip)))
    return out
