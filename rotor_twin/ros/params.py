"""Declare a node's parameters from its table (generated from a settings dataclass, :mod:`rotor_twin.config.params`).

Every node (twin_node, replay_node, controller_node) declares through :func:`declare_checked`:
the start-up overrides are checked first (one line naming the parameter and the allowed range),
then each parameter is declared with a descriptor that states its type, range, choices and
unit, and whether it is read-only after start-up.  :func:`start_values` is the same check on the
overrides read from the ROS arguments before the node exists (:mod:`rotor_twin.ros.startup`),
which each node's ``main`` runs first.
"""
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..config import ConfigError
from ..config.params import check_overrides, defaults
from ..twin.settings import PARAMS, TwinSettings, check_paths, validate

__all__ = ["declare_twin_parameters", "read_twin_parameters", "descriptor", "node_overrides", "declare_checked",
           "START_UP_ONLY", "live_changes", "start_values", "twin_settings"]

_TYPES = {"double": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
          "bool": ParameterType.PARAMETER_BOOL, "string": ParameterType.PARAMETER_STRING,
          "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY, "string_array": ParameterType.PARAMETER_STRING_ARRAY}


START_UP_ONLY = "; read-only: takes effect at start-up (restart the node to change it)"
"""Ends the description of every parameter that cannot change while the node runs."""


def descriptor(p, ros_read_only=False):
    """ParameterDescriptor with description, type, range and read-only flag of a ParamDef.

    Every start-up parameter says so in its description (:data:`START_UP_ONLY`).
    ``ros_read_only``: also set ``read_only`` for rclpy, which then refuses a change itself
    ("Trying to set a read-only parameter"); a node without a parameter callback of its own
    (replay_node, controller_node) has nothing else that refuses one.  twin_node refuses in its
    callback, with a message that says to restart.
    """
    d = ParameterDescriptor(name=p.name, type=_TYPES[p.kind], read_only=bool(ros_read_only and p.read_only))
    extra = f" (one of: {', '.join(p.choices)})" if p.choices else ""
    d.description = p.description + extra + (START_UP_ONLY if p.read_only else "; may change while running")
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


def start_values(start, params):
    """{name: value} a node will declare, from its start-up overrides checked as :func:`declare_checked` checks them.

    Parameters
    ----------
    start : rotor_twin.ros.startup.StartNode
        The node's name and overrides, read from the ROS arguments before the node exists.
    params : sequence of ParamDef
        The node's parameter table.

    Raises ConfigError (``<name>: <what is wrong and what is allowed>``), the same line the node's
    own declaration would raise.  Arrays are lists; names outside the table (``use_sim_time``,
    ``qos_overrides.*``) are left out.
    """
    check_overrides(start.overrides, params, start.name)
    values = defaults(params)
    values.update((k, v) for k, v in start.overrides.items() if k in values)
    return values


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


def declare_twin_parameters(node, ros_read_only=False):
    """Declare every twin parameter on ``node`` with its descriptor and default (overrides checked first).

    ``ros_read_only``: see :func:`descriptor` (False: the node's own parameter callback refuses
    a change of a start-up parameter).
    """
    return declare_checked(node, PARAMS, ros_read_only)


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
        return twin_settings(values)
    except ConfigError:
        node.destroy_node()             # see declare_checked
        raise


def twin_settings(values) -> TwinSettings:
    """Validated twin settings from declared values (also before the node exists): :func:`validate`, output paths."""
    settings = validate(values)
    check_paths(settings)
    return settings


def live_changes(params, settings, apply):
    """Check a set-parameters request against the twin's table; returns a SetParametersResult.

    A start-up parameter is refused (restart to change it); the live ones are validated together
    over ``settings`` and, if valid, passed to ``apply(new_settings)``.  Unknown names are left to
    rclpy (they are not ours).
    """
    from rcl_interfaces.msg import SetParametersResult
    changes = {}
    for p in params:
        d = PARAMS.by_name.get(p.name)
        if d is None:
            continue
        if d.read_only:
            return SetParametersResult(successful=False, reason=f"{p.name} takes effect at start-up: restart "
                                                                "the node to change it")
        changes[p.name] = list(p.value) if d.kind == "double_array" else p.value
    if changes:
        try:
            apply(validate(changes, base=settings))
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)
