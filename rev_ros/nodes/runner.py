"""The shared main() of the project's nodes (`run_node`) and their --help.

Parameters are declared with rev_msgs_py.params (declare_from_dataclass, watch_parameters), which
sim_bridge uses too.
"""
import dataclasses
import os
import sys
import threading

from rev_runtime.stop_watch import STOP_DEADLINE_S, StopRequest, disarm_stop_deadline, enable_stack_dumps


DESTROY_TIMEOUT_S = 5.0  # longest wait for rclpy's destroy_node at shutdown (_shutdown_quietly)


def wants_help(argv=None) -> bool:
    """True when the command line asks for --help / -h (outside --ros-args)."""
    args = sys.argv[1:] if argv is None else argv
    if '--ros-args' in args:
        args = args[:args.index('--ros-args')]
    return '--help' in args or '-h' in args


def print_help(name: str, description: str, config) -> None:
    """Print a node's usage: what it does and its parameters with defaults."""
    print(f'usage: ros2 run rev_ros {name} [--ros-args -p name:=value | --params-file FILE | -r from:=to]')
    print()
    print(description.strip())
    print()
    print('parameters (name: default):')
    for f in dataclasses.fields(config):
        print(f'  {f.name}: {getattr(config, f.name)!r}')


def run_node(name: str, description: str, config, make_node, args=None, on_exit=None, executor=None,
             stop_deadline_s: float = STOP_DEADLINE_S) -> int:
    """The shared main() of the project's nodes: --help, init, spin, clean shutdown.

    SIGINT and SIGTERM only ask the spin loop to stop (rclpy's own handlers are not installed,
    they shut the context down under running callbacks and threads); then `on_exit` runs and the
    node is destroyed (its destroy_node stops its threads) while the context is still valid, and
    only then is rclpy shut down. A stop therefore exits 0 without a traceback.

    A clean-up that has not finished `stop_deadline_s` after the signal prints every thread's
    stack and exits 1 instead of hanging (rev_runtime.stop_watch); `kill -USR1` prints the
    stacks of a running node.

    Args:
        name: executable name (for --help).
        description: the module docstring (for --help).
        config: a default config dataclass instance (its fields are listed by --help).
        make_node: callable () -> Node, called after rclpy.init.
        args: command-line arguments (default sys.argv).
        on_exit: optional callable(node) run before the node is destroyed (e.g. close a bag).
        executor: 'single' or 'events' for this node whatever REV_EXECUTOR says (None: as it says).
        stop_deadline_s: longest clean-up after SIGINT / SIGTERM, s (None: no deadline).

    Returns:
        0 after a normal, Ctrl-C or SIGTERM shutdown, 1 when the node could not be constructed
        (the reason, e.g. a missing checkpoint file, is printed).
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    if wants_help(args if args is not None else sys.argv[1:]):
        print_help(name, description, config)
        return 0
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    enable_stack_dumps()
    stop = StopRequest(stop_deadline_s)
    node = None
    try:
        from rev_runtime.executors import executor_kind
        executor_kind()  # a bad REV_EXECUTOR is a start-up failure, not a traceback in the spin loop
        node = make_node()
    except Exception as err:  # start-up failures end with a message, not a traceback
        print(f'[{name}] start-up failed: {err}', flush=True)
        _shutdown_quietly(name, None, None)
        return 1
    except KeyboardInterrupt:
        _shutdown_quietly(name, None, None)
        return 0
    try:
        _spin_until(node, stop, executor)
    finally:
        _shutdown_quietly(name, node, on_exit)
        disarm_stop_deadline()
    return 0


def _spin_until(node, stop: StopRequest, kind=None, poll_s: float = 0.1) -> None:
    """Spin `node` until a stop is requested or the context goes away (ExternalShutdown)."""
    from rclpy.executors import ExternalShutdownException
    from rev_runtime.executors import make_executor
    executor = make_executor(node.context, kind)
    executor.add_node(node)
    try:
        while not stop.event.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=poll_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)


def _shutdown_quietly(name: str, node, on_exit) -> None:
    """on_exit, destroy the node (stopping its threads), then shut rclpy down; errors on the way
    are reported in one line each, never as a traceback.

    destroy_node waits until nothing uses the node's handle any more, and once in CI that wait
    never ended (a target streamer stopped after a kill -9 scenario: 15 s, then the stop
    deadline). It gets DESTROY_TIMEOUT_S: after that the process says so and exits 0 at once,
    its work (on_exit: a bag closed, a stream stopped) done; the operating system frees the rest."""
    import rclpy
    steps = []
    if node is not None:
        if on_exit is not None:
            steps.append(('on_exit', lambda: on_exit(node)))
        steps.append(('destroy_node', lambda: _within(node.destroy_node, DESTROY_TIMEOUT_S)))
    steps.append(('shutdown', rclpy.try_shutdown))
    for label, step in steps:
        try:
            step()
        except TimeoutError as err:
            print(f'[{name}] {label} during shutdown: {err}; exiting without it', flush=True)
            sys.stderr.flush()
            os._exit(0)
        except Exception as err:  # the process is ending: say what failed and go on
            print(f'[{name}] {label} during shutdown failed: {type(err).__name__}: {err}', flush=True)


def _within(call, seconds: float) -> None:
    """Run `call()` on a daemon thread; TimeoutError when it has not returned after `seconds`,
    its own exception when it raised."""
    done, errors = threading.Event(), []

    def run():
        try:
            call()
        except BaseException as err:  # noqa: BLE001 - handed to the caller
            errors.append(err)
        finally:
            done.set()
    threading.Thread(target=run, name='shutdown_step', daemon=True).start()
    if not done.wait(seconds):
        raise TimeoutError(f'not finished after {seconds:.0f} s')
    if errors:
        raise errors[0]
