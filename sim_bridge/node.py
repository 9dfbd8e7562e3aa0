"""sim_bridge_node: the PyBullet PiPER on the vendor driver's topics (stands in for piper_ctrl_single_node).

Subscribes  joint_ctrl_single (sensor_msgs/JointState: joint1..joint6 rad + gripper opening m)
Publishes   /joint_states (joint1..joint6 + 'gripper'), joint_states_single (joint0..joint6),
            end_pose (geometry_msgs/Pose), /camera/color/image_raw (rgb8; also .../compressed with
            color_compression), /camera/depth/image_raw (32FC1 m or 16UC1 mm),
            /camera/color/camera_info, /sim/task_status, /clock (publish_clock)
Serves      /sim/reset (std_srvs/Trigger): rebuild the world for the current `task` / `seed`
            parameters (changes made with `ros2 param set` take effect here).
Physics runs in real time: each tick runs the steps that wall time asks for (bounded catch-up).
The physics ticks and the joint-state publisher run on one thread of their own (TickLoop, not
executor timers: cheaper per tick); the camera, status, reset and parameters on the executor,
every access to the world under one lock. With `render_process` the camera is drawn by a child
process (sim_bridge.render_process), so a large image does not stall the physics.
"""
import dataclasses
import sys
import threading
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Pose
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from rev_msgs_py import qos
from rev_msgs_py.params import declare_from_dataclass, watch_parameters
from rev_msgs_py.joint_state import build_joint_state
from rev_msgs_py.status import make_status
from rev_msgs_py.time import seconds_to_stamp
from rev_runtime.executors import executor_kind, make_executor
from rev_runtime.polled import PolledSubscription
from rev_runtime.stop_watch import STOP_DEADLINE_S, StopRequest, disarm_stop_deadline, enable_stack_dumps
from sim_bridge.bridge_config import RANGES, READ_ONLY, SimBridgeConfig
from sim_bridge.camera_streams import CameraStreams
from sim_bridge.render_process import RenderProcess
from sim_bridge.command import ARM_NAMES, CommandError, check_command
from sim_bridge.description import DescriptionPublisher
from sim_bridge.sim_config import load_sim_config
from sim_bridge.tasks import load_task
from sim_bridge.tick_loop import TickLoop
from sim_bridge.world import SimWorld

NODE_NAME = 'sim_bridge_node'
STATE_NAMES = ARM_NAMES + ('gripper',)
DRIVER_NAMES = ('joint0', 'joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6')
RATE_TIMERS = {'camera_hz': '_publish_camera', 'status_hz': '_publish_status'}  # joint_state_hz: the TickLoop
SWITCH_INTERVAL_S = 0.001  # sys.setswitchinterval (main): the loop thread waits at most this for the GIL


class SimBridgeNode(Node):
    """The simulated arm, camera and task behind ROS topics (see module docstring)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.cfg = declare_from_dataclass(self, SimBridgeConfig(), read_only=READ_ONLY, ranges=RANGES)
        sim = load_sim_config()
        camera = dataclasses.replace(sim.camera, width=self.cfg.camera_width, height=self.cfg.camera_height,
                                     frame_id=self.cfg.camera_frame)
        self.sim = dataclasses.replace(sim, physics_hz=self.cfg.physics_hz, camera=camera)
        self.world = SimWorld(load_task(self.cfg.task), sim=self.sim)
        self.world_lock = threading.RLock()  # the TickLoop's thread and the executor's
        self.loop = None
        self._last_warn = {}
        self.renderer = RenderProcess(self.sim) if self.cfg.render_process else None
        self._make_interfaces()
        watch_parameters(self, lambda: self.cfg, self._apply_config, self._check_config)
        self._reset_world(self.cfg.task, self.cfg.seed)
        if self.renderer is not None:
            self.renderer.start(self.world.task, self.world.seed)
        self.description = DescriptionPublisher(self, self.world, self.cfg.base_frame, self.cfg.camera_frame)
        self._tf_every = max(1, int(round(self.cfg.joint_state_hz / 50.0)))  # TF at about 50 Hz
        self._state_count = 0
        self.loop = TickLoop({'physics': (lambda: self.cfg.steps_per_tick / self.cfg.physics_hz,
                                          self._locked(self._on_physics)),
                              'state': (lambda: 1.0 / self.cfg.joint_state_hz, self._locked(self._publish_state))},
                             on_error=self._on_loop_error, name='sim_tick_loop')
        self.get_logger().info(f'sim bridge ready: task {self.cfg.task}, seed {self.cfg.seed}')

    def _locked(self, fn):
        """`fn` run under the world's lock."""
        def run(*args):
            with self.world_lock:
                return fn(*args)
        return run

    def _on_loop_error(self, job: str, err: Exception) -> None:
        if self.context.ok():  # at shutdown a publish into the closing context fails: quiet
            self._warn(f'loop_{job}', f'{job} tick failed: {type(err).__name__}: {err}')

    def destroy_node(self):
        """Stop the tick loop, then destroy the node."""
        if self.loop is not None:
            self.loop.stop()
        if self.renderer is not None:
            self.renderer.close()
        return super().destroy_node()

    def _end_pose_every(self) -> int:
        """end_pose goes out with every n-th joint state (end_pose_hz; 0 = all of them)."""
        c = self.cfg
        return max(1, int(round(c.joint_state_hz / c.end_pose_hz))) if c.end_pose_hz > 0 else 1

    def _make_interfaces(self) -> None:
        c = self.cfg
        self.pub_joints = self.create_publisher(JointState, c.joint_states_topic, qos.STATE)
        self.pub_single = self.create_publisher(JointState, c.joint_states_single_topic, qos.STATE)
        self.pub_pose = self.create_publisher(Pose, c.end_pose_topic, qos.STATE)
        self.camera_streams = CameraStreams(self, lambda: self.cfg)
        self.pub_status = self.create_publisher(DiagnosticStatus, c.task_status_topic, qos.LATCHED)
        self.pub_clock = self.create_publisher(Clock, c.clock_topic, 10) if c.publish_clock else None
        # taken by the physics tick, which applies them before it steps (rev_runtime.polled)
        self.commands = PolledSubscription(self, JointState, c.joint_ctrl_topic, qos.COMMANDS, on_error=lambda err: (
            self._warn('take', f'could not take a joint command: {type(err).__name__}: {err}')))
        self.create_service(Trigger, c.reset_service, self._locked(self._on_reset))
        # both take the world's lock themselves (the camera renders outside it with render_process)
        self.rate_timers = {name: self.create_timer(1.0 / getattr(c, name), getattr(self, method))
                            for name, method in RATE_TIMERS.items()}

    # ---- world --------------------------------------------------------------------------------
    def _reset_world(self, task_name: str, seed: int) -> None:
        if task_name != self.world.task.name:
            self.world.task = load_task(task_name)
        self.world.reset(int(seed))
        self.seed = int(seed)
        self.success_so_far = False
        self._wall_start = time.monotonic()
        self._captured = False  # commands are applied once one comes within reset_capture_rad

    def _on_physics(self) -> None:
        for msg in self.commands.take_all():  # oldest first: the newest valid one is the arm's target
            self._on_command(msg)
        due = int((time.monotonic() - self._wall_start) * self.cfg.physics_hz) - self.world.steps
        n = min(max(due, 0), self.cfg.max_catch_up_steps)
        if n:
            self.world.step(n)
            if due > self.cfg.max_catch_up_steps:  # fell behind: drop the backlog, keep real time
                self._wall_start = time.monotonic() - self.world.steps / self.cfg.physics_hz
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=seconds_to_stamp(self.world.time_s)))

    def _stamp(self):
        return seconds_to_stamp(self.world.time_s) if self.cfg.publish_clock else self.get_clock().now().to_msg()

    # ---- callbacks ----------------------------------------------------------------------------
    def _warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -np.inf) >= self.cfg.warn_throttle_s:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    def _on_command(self, msg: JointState) -> None:
        try:
            cmd = check_command(msg.position, self.world.lower, self.world.upper, msg.name)
        except CommandError as err:
            self._warn('rejected', f'rejected joint command: {err}')
            return
        if cmd.clamped:
            self._warn('clamped', cmd.message)
        if not self._captured and not self._capture(cmd.q7):
            return
        self.world.apply_command(cmd.q7)

    def _capture(self, q7) -> bool:
        """After a start or reset: True once a command is within reset_capture_rad of the arm's
        start pose on every joint (from then on every valid command is applied)."""
        start = self.world.state().q6
        off = float(np.max(np.abs(np.asarray(q7[:6], dtype=float) - start)))
        self._captured = off <= self.cfg.reset_capture_rad
        if not self._captured:
            self._warn('capture', 'holding the arm at its start pose after a start or reset: '
                                  f'the joint command is {off:.3f} rad '
                                  f'away (more than reset_capture_rad {self.cfg.reset_capture_rad} rad); waiting for '
                                  f'the command source to ramp to the measured joints')
        return self._captured

    def _on_reset(self, request, response):
        task = self.get_parameter('task').value
        seed = self.get_parameter('seed').value
        try:
            self._reset_world(task, seed)
        except (OSError, ValueError) as err:
            response.success, response.message = False, f'reset failed: {err}'
            return response
        response.success, response.message = True, f'reset to task {task}, seed {seed}'
        self._publish_status()
        return response

    def _check_config(self, cfg) -> str:
        """'' when a live parameter change is acceptable, else the reason it is refused."""
        if cfg.task != self.cfg.task:
            try:
                load_task(str(cfg.task))
            except (OSError, ValueError) as err:
                return f'unknown task {cfg.task!r}: {err}'
        return ''

    def _apply_config(self, cfg) -> None:
        """Take a validated change: rates re-time their publishers now; task/seed wait for reset."""
        old, self.cfg = self.cfg, cfg
        for name, method in RATE_TIMERS.items():
            if getattr(cfg, name) != getattr(old, name):
                self.destroy_timer(self.rate_timers[name])
                self.rate_timers[name] = self.create_timer(1.0 / getattr(cfg, name), getattr(self, method))

    # ---- publishers ---------------------------------------------------------------------------
    def _publish_state(self) -> None:
        """Joint states, end pose and (about 50 Hz) TF, each only while someone subscribes it
        (three messages at joint_state_hz; often nothing reads joint_states_single or /tf)."""
        wanted = [_wanted(p) for p in (self.pub_joints, self.pub_single, self.pub_pose)]
        self._state_count += 1
        tf_due = self._state_count % self._tf_every == 0 and self.description.tf_wanted()
        if not any(wanted) and not tf_due:
            return
        st, stamp = self.world.state(), self._stamp()
        positions = np.append(st.q6, st.gripper_m)
        velocities = np.append(st.qd6, self.world.gripper_velocity())
        for pub, names, want in ((self.pub_joints, STATE_NAMES, wanted[0]), (self.pub_single, DRIVER_NAMES, wanted[1])):
            if want:
                pub.publish(build_joint_state(names, positions, velocities, stamp))
        if wanted[2] and self._state_count % self._end_pose_every() == 0:
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = (float(v) for v in st.tcp_pose7[:3])
            o = pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in st.tcp_pose7[3:])
            self.pub_pose.publish(pose)
        if tf_due:
            self.description.publish_tf(stamp)

    def _publish_camera(self) -> None:
        """Colour, depth and camera_info; no frame is rendered while nobody subscribes any."""
        if not self.camera_streams.wanted():
            return
        try:
            if self.renderer is not None and not self.renderer.running:
                self.renderer.start(self.world.task, self.world.seed)  # the last one died
            with self.world_lock:
                stamp = self._stamp()
                if self.renderer is None:
                    rgb, depth = self.world.render()
                else:
                    self.renderer.request(self.world)
            if self.renderer is not None:
                rgb, depth = self.renderer.result()
        except RuntimeError as err:
            self._warn('render', f'camera frame lost: {err}')
            return
        self.camera_streams.publish(rgb, depth, self.world.camera, self.cfg.camera_frame, stamp)

    def _publish_status(self) -> None:
        with self.world_lock:
            self._publish_status_locked()

    def _publish_status_locked(self) -> None:
        ok = self.world.task_success()
        self.success_so_far = self.success_so_far or ok
        st = self.world.state()
        values = {'task': self.world.task.name, 'seed': self.seed, 'success': ok,
                  'success_so_far': self.success_so_far, 'time_s': st.time_s,
                  'tcp_pose': ' '.join(f'{v:.4f}' for v in st.tcp_pose7),
                  'object_position': ' '.join(f'{v:.4f}' for v in self.world.object_position())}
        text = 'task succeeded' if ok else 'task running'
        self.pub_status.publish(make_status(NODE_NAME, 'ok', text, values))


def _wanted(publisher) -> bool:
    """True when some subscription is matched to `publisher`."""
    return publisher.get_subscription_count() > 0


def print_usage(config) -> None:
    """--help text: usage, what the node does, parameters with defaults."""
    print(f'usage: ros2 run rev_ros {NODE_NAME} [--ros-args -p name:=value | --params-file FILE | -r from:=to]')
    print()
    print(__doc__.strip())
    print()
    print('parameters (name: default):')
    for f in dataclasses.fields(config):
        print(f'  {f.name}: {getattr(config, f.name)!r}')


def _wants_help(argv) -> bool:
    args = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    return '--help' in args or '-h' in args


def main(args=None) -> int:
    """Entry point of sim_bridge_node."""
    argv = sys.argv[1:] if args is None else list(args)
    if _wants_help(argv):
        print_usage(SimBridgeConfig())
        return 0
    try:
        executor_kind()
    except ValueError as err:
        print(f'[{NODE_NAME}] start-up failed: {err}', flush=True)
        return 1
    # SIGINT / SIGTERM only stop the spin loop: rclpy's handlers would shut the context down
    # under a running callback ('Unable to convert call argument' in _take_subscription).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    enable_stack_dumps()  # kill -USR1 <pid>: every thread's Python stack on stderr
    stop = StopRequest(STOP_DEADLINE_S)  # kept until the process ends
    node = None
    try:
        node = SimBridgeNode()
        _spin_until(node, stop.event)
    finally:
        _close_quietly(node)
        disarm_stop_deadline()
    return 0


def _spin_until(node: Node, stop: threading.Event, poll_s: float = 0.1) -> None:
    """Spin until `stop` is set or the context goes away."""
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        while not stop.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=poll_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)


def _close_quietly(node) -> None:
    """Close the world, destroy the node, shut rclpy down; one line per failure, no traceback."""
    steps = [] if node is None else [('loop.stop', node.loop.stop if node.loop else lambda: None),
                                     ('world.close', node.world.close), ('destroy_node', node.destroy_node)]
    for label, step in steps + [('shutdown', rclpy.try_shutdown)]:
        try:
            step()
        except Exception as err:  # the process is ending: report and go on
            print(f'[{NODE_NAME}] {label} during shutdown failed: {type(err).__name__}: {err}', flush=True)


if __name__ == '__main__':
    sys.exit(main())
