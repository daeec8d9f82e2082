"""Declare the twin's parameters from the one table in :mod:`rotor_twin.twin.settings`."""
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..config import ConfigError
from ..twin.settings import PARAMS, TwinSettings, check_overrides, check_paths, validate

__all__ = ["declare_twin_parameters", "read_twin_parameters", "descriptor", "node_overrides", "declare_checked"]

_TYPES = {"double": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
          "bool": ParameterType.PARAMETER_BOOL, "string": ParameterType.PARAMETER_STRING,
          "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY, "string_array": ParameterType.PARAMETER_STRING_ARRAY}


def descriptor(p, ros_read_only=False):
    """ParameterDescriptor with description, type, range and read-only flag of a ParamDef.

    ``ros_read_only``: mark start-up parameters read-only for rclpy too (a node without a
    parameter callback of its own, such as replay_node, has nothing else that refuses a change).
    """
    d = ParameterDescriptor(name=p.name, type=_TYPES[p.kind], read_only=bool(ros_read_only and p.read_only))
    extra = f" (one of: {', '.join(p.choices)})" if p.choices else ""
    d.description = p.description + extra + ("" if not p.read_only else "; takes effect at start-up")
    if not p.read_only:
        # A live parameter's range is checked by our validation, not by rclpy's descriptor check
        # (which runs first and has its own wording), so a change is refused with the same message
        # as a bad start-up value.  The range is still stated.
        if p.lo is not None:
            d.description += f"; allowed range [{p.lo:g}, {p.hi:g}]"
        return d
    if p.kind == "double" and p.lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(p.lo), to_value=float(p.hi), step=0.0)]
    elif p.kind == "int" and p.lo is not None:
        d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=1)]
    return d


def node_overrides(node):
    """{name: value} of the start-up overrides for ``node`` (``-p name:=value`` and parameter files).

    rclpy keeps them in ``Node._parameter_overrides`` and has no public accessor; they are read
    before anything is declared, so a bad one is reported by our validation in one line rather than
    by ``declare_parameter``'s exception (which would also ignore an unknown name silently).
    """
    return {name: _value(param) for name, param in dict(getattr(node, "_parameter_overrides", {}) or {}).items()}


def declare_checked(node, params, ros_read_only=False):
    """Validate the overrides against ``params`` (ParamDefs), then declare each with its descriptor.

    Raises ConfigError (``<name>: <what is wrong and what is allowed>``) before declaring anything.
    Returns {name: value} as declared (an empty string array without an override: None).
    """
    try:
        check_overrides(node_overrides(node), params, node.get_name())
    except ConfigError:
        # The node's constructor is failing: destroy its handles now, while the context is alive
        # (garbage-collected after rclpy.shutdown they can crash the process on exit).
        node.destroy_node()
        raise
    values = {}
    for p in params:
        default = list(p.default) if p.kind.endswith("_array") else p.default
        if p.kind == "string_array" and not default:        # rclpy cannot type an empty list
            from rclpy.parameter import Parameter
            default = Parameter.Type.STRING_ARRAY
        values[p.name] = node.declare_parameter(p.name, default, descriptor(p, ros_read_only)).value
    return values


def declare_twin_parameters(node):
    """Declare every twin parameter on ``node`` with its descriptor and default (overrides checked first)."""
    declare_checked(node, PARAMS)


def _value(param):
    v = param.value
    return list(v) if isinstance(v, (list, tuple)) or hasattr(v, "tolist") else v


def read_twin_parameters(node) -> TwinSettings:
    """Validated settings from the node's parameters (raises ConfigError naming the parameter)."""
    values = {p.name: _value(node.get_parameter(p.name)) for p in PARAMS}
    for p in PARAMS:   # ROS hands integers to a double parameter given as "5" on the command line
        if p.kind == "double" and isinstance(values[p.name], int) and not isinstance(values[p.name], bool):
            values[p.name] = float(values[p.name])
    try:
        settings = validate(values)
        check_paths(settings)
    except ConfigError:
        node.destroy_node()             # see declare_checked
        raise
    return settings


