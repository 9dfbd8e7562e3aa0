"""Camera frames rendered by a child process, so a large image does not stall the physics.

TinyRenderer holds Python's interpreter lock while it draws (about 50 ms for 640 x 480 against
3 ms for 128 x 128): in sim_bridge_node's own process that stops the physics thread and the
joint states, and the arm then jumps by a whole catch-up in one message. The child keeps a
mirror of the world (the same task and seed build the same bodies) and renders it with the
pose of every body and joint copied from the node's world (`snapshot`, well under a millisecond):

    node -> child                                   child -> node
    (task, sim, seed) at start                      'ready'
    (task name, seed, snapshot)                     (rgb (H, W, 3) uint8, depth (H, W) float32 m)
    None (or the socket closing): exit              -

The child is `python -m sim_bridge.render_process FD`, in its own session (a terminal's Ctrl-C
reaches only the node, which stops it); a dead child is started again at the next frame.
"""
import signal
import socket
import subprocess
import sys
from multiprocessing.connection import Connection

import pybullet as p

START_TIMEOUT_S = 60.0


def snapshot(world) -> list:
    """[(body id, base position, base orientation, joint positions)] of every body of `world`."""
    c, out = world.client, []
    for n in range(p.getNumBodies(physicsClientId=c)):
        body = p.getBodyUniqueId(n, physicsClientId=c)
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
        joints = p.getNumJoints(body, physicsClientId=c)
        q = [s[0] for s in p.getJointStates(body, range(joints), physicsClientId=c)] if joints else []
        out.append((body, pos, orn, q))
    return out


def apply_snapshot(world, bodies: list) -> None:
    """Put every body of the mirror `world` where `snapshot` saw it."""
    c = world.client
    for body, pos, orn, q in bodies:
        p.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=c)
        for j, value in enumerate(q):
            p.resetJointState(body, j, value, physicsClientId=c)


class RenderProcess:
    """Renders frames of a SimWorld in a child process.

    Args:
        sim: the node's SimConfig (camera size and pose included).
    """

    def __init__(self, sim):
        self.sim = sim
        self._proc = self._conn = None

    @property
    def running(self) -> bool:
        """True while a child is started (it may still have died since the last frame)."""
        return self._conn is not None

    def start(self, task, seed: int) -> None:
        """Start the child with a mirror of `task` (TaskConfig) at `seed`; RuntimeError when it fails."""
        ours, theirs = socket.socketpair()
        try:
            self._proc = subprocess.Popen([sys.executable, '-m', 'sim_bridge.render_process', str(theirs.fileno())],
                                          pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
                                          start_new_session=True)
        finally:
            theirs.close()
        self._conn = Connection(ours.detach())
        try:
            self._conn.send((task, self.sim, int(seed)))
            ready = self._conn.poll(START_TIMEOUT_S) and self._conn.recv() == 'ready'
        except (EOFError, OSError):
            ready = False
        if not ready:
            self.close()
            raise RuntimeError(f'the render process did not start within {START_TIMEOUT_S:.0f} s')

    def request(self, world) -> None:
        """Send the state of `world` to the child (under the world's lock: `snapshot` only)."""
        try:
            self._conn.send((world.task.name, world.seed, snapshot(world)))
        except OSError as err:
            self.close()
            raise RuntimeError(f'the render process is gone ({err}); restarting it') from None

    def result(self):
        """(rgb, depth) of the last request; RuntimeError when the child died (`start` it again)."""
        try:
            return self._conn.recv()
        except (EOFError, OSError) as err:
            self.close()
            raise RuntimeError(f'the render process died ({err or "closed"}); restarting it') from None

    def close(self) -> None:
        """Stop the child (it exits when its socket closes)."""
        conn, proc, self._conn, self._proc = self._conn, self._proc, None, None
        if conn is not None:
            try:
                conn.send(None)
            except OSError:
                pass
            conn.close()
        if proc is not None:
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _serve(conn: Connection) -> int:
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    task, sim, seed = conn.recv()
    world = SimWorld(task, sim=sim)
    world.reset(seed)
    conn.send('ready')
    while True:
        msg = conn.recv()
        if msg is None:
            return 0
        name, seed, bodies = msg
        if name != world.task.name or seed != world.seed:  # a /sim/reset to another layout
            if name != world.task.name:
                world.task = load_task(name)
            world.reset(seed)
        apply_snapshot(world, bodies)
        conn.send(world.render())


def child_main(argv) -> int:
    """Entry of the child: serve the node until it says stop or goes away (always exit 0)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node stops us; a Ctrl-C is the node's
    try:
        return _serve(Connection(int(argv[0])))
    except (EOFError, OSError, KeyboardInterrupt):  # the node is gone
        return 0


if __name__ == '__main__':
    raise SystemExit(child_main(sys.argv[1:]))
