"""SimWorld: the simulated PiPER on a table with one task scene, stepped at physics_hz.

Commands are the vendor driver's joint_ctrl_single values: six joint positions (rad) and the total
gripper opening (m), split equally between the two fingers. Joints are position controlled with
the URDF's velocity and effort limits; fingers close no faster than finger_max_velocity.
Every reset rebuilds the PyBullet world, so the same seed and commands give the same trajectory.
"""
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from sim_bridge import scene
from sim_bridge.camera import Camera
from sim_bridge.files import config_file
from sim_bridge.sim_config import SimConfig
from sim_bridge.tasks import lift_success, pick_place_success, push_success

ARM_JOINTS = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6')
FINGER_JOINTS = ('joint7', 'joint8')
TCP_LINK = 'tcp'
PAD_LINKS = ('link7', 'link8')
GRIPPER_MAX_M = 0.08


@dataclass
class RobotState:
    """Measured robot state.

    Args:
        q6: (6,) joint positions, rad.
        qd6: (6,) joint velocities, rad/s.
        gripper_m: total finger opening, m.
        tcp_pose7: (7,) tcp pose in base_link, x y z qx qy qz qw (qw >= 0).
        time_s: simulated time since reset, s.
    """

    q6: np.ndarray
    qd6: np.ndarray
    gripper_m: float
    tcp_pose7: np.ndarray
    time_s: float


@dataclass
class SceneState:
    """What a scripted expert may know about the scene (ground truth).

    Args:
        task: task name.
        tcp_pose7: (7,) current tcp pose.
        gripper_m: current opening, m.
        object_pose7: (7,) cube pose.
        goal_position: (3,) plate / zone centre, or None.
        goal_top_z: top face height of the plate (0 for a zone), m.
    """

    task: str
    tcp_pose7: np.ndarray
    gripper_m: float
    object_pose7: np.ndarray
    goal_position: np.ndarray | None
    goal_top_z: float


def _canonical(quat):
    quat = np.asarray(quat, dtype=float)
    return quat if quat[3] >= 0 else -quat


class SimWorld:
    """PyBullet world of one task (own DIRECT client).

    Args:
        task: TaskConfig.
        camera: CameraConfig; defaults to sim.camera.
        sim: SimConfig; defaults to SimConfig().
        urdf: robot description path; defaults to sim.urdf below config/.
    """

    def __init__(self, task, camera=None, sim: SimConfig | None = None, urdf=None):
        self.task = task
        self.sim = sim or SimConfig()
        self.camera = Camera(camera or self.sim.camera)
        path = Path(urdf) if urdf else Path(self.sim.urdf)
        self.urdf = path if path.is_absolute() else config_file(str(path))
        self.client = p.connect(p.DIRECT)
        self.seed = None
        self.reset(0)

    # ---- lifecycle ----------------------------------------------------------------------------
    def reset(self, seed: int) -> None:
        """Rebuild the world with the layout drawn from `seed`; robot at home, gripper open."""
        c = self.client
        self.seed = int(seed)
        p.resetSimulation(physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=self.sim.dt, numSolverIterations=self.sim.solver_iterations,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        p.setGravity(0, 0, self.sim.gravity, physicsClientId=c)
        self.layout = scene.sample_layout(self.task, np.random.default_rng(self.seed))
        self.table = scene.build_table(c, self.sim.table_friction)
        self._load_robot()
        self.cube = scene.build_cube(c, self.task, self.layout, self.sim.object_friction)
        self.goal_body, self.goal_top_z = scene.build_goal(c, self.task, self.layout)
        self.steps = 0
        self.apply_command(np.append(self.sim.home_q, self.sim.home_gripper_m))

    def _load_robot(self) -> None:
        c = self.client
        flags = p.URDF_USE_INERTIA_FROM_FILE
        self.robot = p.loadURDF(str(self.urdf), (0, 0, 0), useFixedBase=True, flags=flags, physicsClientId=c)
        index = {p.getJointInfo(self.robot, j, physicsClientId=c)[1].decode(): j
                 for j in range(p.getNumJoints(self.robot, physicsClientId=c))}
        self.arm_idx = [index[n] for n in ARM_JOINTS]
        self.finger_idx = [index[n] for n in FINGER_JOINTS]
        links = {p.getJointInfo(self.robot, j, physicsClientId=c)[12].decode(): j for j in index.values()}
        self.tcp_idx = links[TCP_LINK]
        info = [p.getJointInfo(self.robot, j, physicsClientId=c) for j in self.arm_idx]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.max_force = np.array([i[10] for i in info])
        self.max_velocity = np.array([i[11] for i in info])
        for j, q in zip(self.arm_idx, self.sim.home_q):
            p.resetJointState(self.robot, j, q, 0.0, physicsClientId=c)
        half = 0.5 * self.sim.home_gripper_m
        for j in self.finger_idx:
            p.resetJointState(self.robot, j, half, 0.0, physicsClientId=c)
        for name in PAD_LINKS:
            p.changeDynamics(self.robot, links[name], lateralFriction=self.sim.pad_friction,
                             spinningFriction=0.001, physicsClientId=c)

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    # ---- commands and stepping ----------------------------------------------------------------
    def clamp_command(self, q7) -> np.ndarray:
        """Clip a (7,) command into the joint limits and 0 .. 0.08 m gripper opening."""
        q7 = np.asarray(q7, dtype=float)
        out = np.empty(7)
        np.minimum(np.maximum(q7[:6], self.lower), self.upper, out=out[:6])  # np.clip, without its overhead
        out[6] = min(max(q7[6], 0.0), GRIPPER_MAX_M) if np.isfinite(q7[6]) else q7[6]
        return out

    def apply_command(self, q7, qd6=None) -> np.ndarray:
        """Send position targets: six joints (rad) and the total gripper opening (m).

        Args:
            q7: (7,) command; values beyond the limits are clipped.
            qd6: optional (6,) feed-forward joint velocities, rad/s.

        Returns:
            The (7,) command actually applied.
        """
        cmd = self.clamp_command(q7)
        qd6 = np.zeros(6) if qd6 is None else np.minimum(np.maximum(qd6, -self.max_velocity), self.max_velocity)
        c, r = self.client, self.robot
        for k, j in enumerate(self.arm_idx):
            p.setJointMotorControl2(r, j, p.POSITION_CONTROL, targetPosition=float(cmd[k]),
                                    targetVelocity=float(qd6[k]), force=self.max_force[k],
                                    maxVelocity=self.max_velocity[k], physicsClientId=c)
        for j in self.finger_idx:
            p.setJointMotorControl2(r, j, p.POSITION_CONTROL, targetPosition=0.5 * cmd[6],
                                    force=self.sim.grip_force_n, maxVelocity=self.sim.finger_max_velocity,
                                    physicsClientId=c)
        self.command = cmd
        return cmd

    def step(self, n: int = 1) -> None:
        """Advance physics by n steps of 1 / physics_hz s."""
        for _ in range(int(n)):
            p.stepSimulation(physicsClientId=self.client)
        self.steps += int(n)

    @property
    def time_s(self) -> float:
        """Simulated time since reset, s."""
        return self.steps * self.sim.dt

    # ---- observation --------------------------------------------------------------------------
    def state(self) -> RobotState:
        """Measured joints, gripper opening and tcp pose."""
        c, r = self.client, self.robot
        js = p.getJointStates(r, self.arm_idx + self.finger_idx, physicsClientId=c)
        q = np.array([s[0] for s in js[:6]])
        qd = np.array([s[1] for s in js[:6]])
        gripper = float(js[6][0] + js[7][0])
        return RobotState(q, qd, gripper, self.tcp_pose(), self.time_s)

    def gripper_velocity(self) -> float:
        """Rate of change of the total opening, m/s."""
        js = p.getJointStates(self.robot, self.finger_idx, physicsClientId=self.client)
        return float(js[0][1] + js[1][1])

    def tcp_position(self) -> np.ndarray:
        """(3,) tcp position in base_link, m (tcp_pose()[:3] without the orientation)."""
        ls = p.getLinkState(self.robot, self.tcp_idx, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(ls[4])

    def tcp_pose(self) -> np.ndarray:
        """(7,) tcp pose in base_link."""
        ls = p.getLinkState(self.robot, self.tcp_idx, computeForwardKinematics=True, physicsClientId=self.client)
        return np.concatenate([ls[4], _canonical(ls[5])])

    def object_pose(self) -> np.ndarray:
        """(7,) cube pose in base_link."""
        pos, orn = p.getBasePositionAndOrientation(self.cube, physicsClientId=self.client)
        return np.concatenate([pos, _canonical(orn)])

    def object_position(self) -> np.ndarray:
        """(3,) cube centre in base_link, m."""
        return self.object_pose()[:3]

    def goal_position(self):
        """(3,) plate / zone centre on the table, or None (lift)."""
        g = self.layout.goal_position
        return None if g is None else g.copy()

    def privileged_state(self) -> np.ndarray:
        """(10,) the simulator's ground truth that the DIAGNOSTIC state encoder observes: the cube
        pose in base_link (x y z qx qy qz qw, m) and the goal centre (x y z, m; zeros for lift).
        The layout is `rev_core.config.EncoderConfig.state_dim`'s default."""
        goal = self.goal_position()
        return np.concatenate([self.object_pose(), np.zeros(3) if goal is None else goal])

    def scene_state(self) -> SceneState:
        """Ground truth for scripted experts."""
        st = self.state()
        return SceneState(self.task.name, st.tcp_pose7, st.gripper_m, self.object_pose(),
                          self.goal_position(), self.goal_top_z)

    def render(self):
        """Camera frame: rgb (H, W, 3) uint8 and depth (H, W) float32 in m."""
        return self.camera.render(self.client)

    def task_success(self) -> bool:
        """The task's success rule on the current state (without the referring point)."""
        cube = self.object_position()
        if self.task.kind == 'lift':
            return lift_success(self.task, cube)
        if self.task.kind == 'push':
            return push_success(self.task, cube, self.layout.goal_position)
        gripper = self.state().gripper_m
        return pick_place_success(self.task, cube, self.layout.goal_position, self.goal_top_z, gripper)

    def place_object(self, position, yaw: float = 0.0) -> None:
        """Teleport the cube (tests, demos): centre position (3,) m, yaw rad, zero velocity."""
        orn = p.getQuaternionFromEuler((0.0, 0.0, yaw))
        p.resetBasePositionAndOrientation(self.cube, position, orn, physicsClientId=self.client)
        p.resetBaseVelocity(self.cube, (0, 0, 0), (0, 0, 0), physicsClientId=self.client)
