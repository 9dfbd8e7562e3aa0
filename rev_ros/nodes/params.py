"""Declare a node's ROS parameters from a config dataclass, one parameter per field.

Fields keep their dataclass defaults, so `--ros-args --params-file config/nodes/<node>.yaml`
overrides any subset. Supported field types: bool, int, float, str and lists of those.
"""
import dataclasses
import sys

from rcl_interfaces.msg import ParameterDescriptor


def declare_from_dataclass(node, config):
    """Declare every field of `config` as a parameter of `node` and return the resolved copy.

    Args:
        node: an rclpy Node.
        config: a dataclass instance holding the defaults.

    Returns:
        A new instance of the same dataclass with the values the node was started with.
    """
    values = {}
    for f in dataclasses.fields(config):
        default = getattr(config, f.name)
        if isinstance(default, tuple):
            default = list(default)
        if isinstance(default, list) and not default:
            # An empty list has no type: let the override (YAML or -p) decide it.
            value = node.declare_parameter(f.name, None, ParameterDescriptor(dynamic_typing=True)).value
            value = [] if value is None else list(value)
        else:
            value = node.declare_parameter(f.name, default).value
        if isinstance(getattr(config, f.name), tuple):
            value = tuple(value)
        values[f.name] = value
    return dataclasses.replace(config, **values)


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


def run_node(name: str, description: str, config, make_node, args=None, on_exit=None) -> int:
    """The shared main() of the project's nodes: --help, init, spin, clean shutdown.

    Args:
        name: executable name (for --help).
        description: the module docstring (for --help).
        config: a default config dataclass instance (its fields are listed by --help).
        make_node: callable () -> Node, called after rclpy.init.
        args: command-line arguments (default sys.argv).
        on_exit: optional callable(node) run before the node is destroyed (e.g. close a bag).

    Returns:
        0 after a normal or Ctrl-C shutdown, 1 when the node could not be constructed
        (the reason, e.g. a missing checkpoint file, is printed).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    if wants_help(args if args is not None else sys.argv[1:]):
        print_help(name, description, config)
        return 0
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:  # start-up failures end with a message, not a traceback
        if node is not None:
            raise
        print(f'[{name}] start-up failed: {err}', flush=True)
        return 1
    finally:
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
