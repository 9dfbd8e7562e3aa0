"""ROS parameter conventions shared by every node: one parameter per field of a config dataclass.

Fields keep their dataclass defaults, so `--ros-args --params-file config/nodes/<node>.yaml`
overrides any subset. Supported field types: bool, int, float, str and lists of those. Every
parameter carries its description (from the dataclass docstring's `Args:`), a range where one
applies and `read_only` where a change needs a restart; `watch_parameters` makes the others live
(`ros2 param set` changes behaviour, or is refused with a reason). Only message classes are
imported here; the node objects are passed in.
"""
import dataclasses
import inspect

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


def field_descriptions(config_type) -> dict:
    """{field: one-line description} parsed from a config dataclass's `Args:` docstring section.

    A line `a, b, c: text.` describes several fields; indented lines continue the previous entry.
    """
    doc = inspect.getdoc(config_type) or ''
    lines = doc.split('Args:', 1)[1].splitlines() if 'Args:' in doc else []
    names = {f.name for f in dataclasses.fields(config_type)}
    out, current, pending = {}, [], ''
    for line in lines:
        if not pending and line.strip().endswith(',') and ':' not in line:
            pending = line.strip() + ' '   # `a, b,` continued by `c: text.` on the next line
            continue
        line, pending = (' ' * 4 + pending + line.strip(), '') if pending else (line, '')
        head, sep, text = line.strip().partition(':')
        keys = [k.strip() for k in head.split(',')] if sep else []
        if keys and all(k in names for k in keys) and not line.startswith(' ' * 8):
            current = keys
            for k in keys:
                out[k] = text.strip()
        elif current and line.strip():
            for k in current:
                out[k] = f'{out[k]} {line.strip()}'
    return out


def _descriptor(name: str, description: str, read_only: bool, bounds, dynamic: bool) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(name=name, description=description, read_only=read_only,
                                     dynamic_typing=dynamic)
    if bounds is not None:
        lo, hi = bounds
        if isinstance(lo, int) and isinstance(hi, int):
            descriptor.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return descriptor


def declare_from_dataclass(node, config, read_only=(), ranges=None):
    """Declare every field of `config` as a parameter of `node` and return the resolved copy.

    Each parameter gets the field's description from the dataclass docstring, `read_only` when
    its name is in `read_only` (topics, rates, files: a change needs a restart; `ros2 param set`
    is refused), and a range from `ranges` ({name: (lo, hi)}, shown by `ros2 param describe`
    and enforced by rclpy).

    Args:
        node: an rclpy Node.
        config: a dataclass instance holding the defaults.
        read_only: names of parameters that cannot change at run time.
        ranges: optional {name: (lo, hi)} for numeric parameters.

    Returns:
        A new instance of the same dataclass with the values the node was started with.
    """
    descriptions = field_descriptions(type(config))
    ranges = ranges or {}
    values = {}
    for f in dataclasses.fields(config):
        default = getattr(config, f.name)
        if isinstance(default, tuple):
            default = list(default)
        empty_list = isinstance(default, list) and not default
        descriptor = _descriptor(f.name, descriptions.get(f.name, ''), f.name in read_only,
                                 ranges.get(f.name), dynamic=empty_list)
        if empty_list:
            # An empty list has no type: let the override (YAML or -p) decide it.
            value = node.declare_parameter(f.name, None, descriptor).value
            value = [] if value is None else list(value)
        else:
            value = node.declare_parameter(f.name, default, descriptor).value
        if isinstance(getattr(config, f.name), tuple):
            value = tuple(value)
        values[f.name] = value
    return dataclasses.replace(config, **values)


def watch_parameters(node, get_config, apply, validate=None):
    """Make `ros2 param set` take effect: each accepted change becomes a new config.

    The candidate config (the current one with the new values) is checked by `validate`
    (returns '' when fine, else the reason, which `ros2 param set` prints) and then handed to
    `apply(new_config)`. Read-only parameters never get here (rclpy refuses them first).

    Args:
        node: the rclpy Node whose parameters were declared by declare_from_dataclass.
        get_config: () -> the node's current config dataclass.
        apply: (new_config) -> None; makes the change effective.
        validate: optional (new_config) -> '' or a reason to refuse.
    """
    from rcl_interfaces.msg import SetParametersResult

    def on_set(params):
        current = get_config()
        names = {f.name: f for f in dataclasses.fields(current)}
        changes = {}
        for param in params:
            if param.name not in names:
                continue
            value = param.value
            old = getattr(current, param.name)
            if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if isinstance(old, (list, tuple)):
                value = type(old)(value)
            changes[param.name] = value
        if not changes:
            return SetParametersResult(successful=True)
        candidate = dataclasses.replace(current, **changes)
        try:
            reason = validate(candidate) if validate else ''
        except (TypeError, ValueError) as err:
            reason = str(err)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        apply(candidate)
        node.get_logger().info('parameters changed: ' + ', '.join(f'{k}={v!r}' for k, v in changes.items()))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
