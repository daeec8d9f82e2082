"""The parameter machinery every node uses: settings dataclasses whose fields are ROS parameters.

A node's parameters are written once, as the fields of a frozen dataclass made by :func:`param`:
the default, and in the field's metadata the ROS type, a description ending in its unit (``[s]``),
the allowed range or choices and whether it may change while the node runs.  :func:`param_table`
turns the dataclass into a :class:`ParamTable` (one :class:`ParamDef` per field, in order, looked
up by name with :attr:`ParamTable.by_name`); dots group names (``alarm.warn_force_n`` is the field
``alarm_warn_force_n``).  :func:`check_overrides` checks start-up values against a table (names,
ROS types, ranges) with one-line :class:`~rotor_twin.config.ConfigError` messages, and
:func:`load_params_yaml` reads a node's section of a ROS 2 parameter file.  No ROS is imported
here: ``rotor_twin.ros.params`` turns the tables into descriptors.

The settings built on this: twin_node's (:mod:`rotor_twin.twin.settings`), replay_node's
(:mod:`rotor_twin.replay.settings`) and controller_node's (:mod:`rotor_twin.twin.controller_loop`).
"""
import dataclasses
import difflib
import re
from dataclasses import dataclass, field, fields
from types import MappingProxyType

from . import read_yaml
from ._checks import ConfigError, check_number

__all__ = ["KINDS", "ROS_BUILTIN", "ParamDef", "ParamTable", "param", "param_table", "check_type", "check_value",
           "check_overrides", "defaults", "unknown_message", "load_params_yaml"]

KINDS = {float: "double", int: "int", bool: "bool", str: "string", tuple[float, ...]: "double_array",
         tuple[str, ...]: "string_array"}
"""ROS parameter type of a settings field, from its annotation."""

ROS_BUILTIN = ("use_sim_time", "start_type_description_service")
"""Parameters every rclpy node declares itself (also allowed: ``qos_overrides.*``)."""


def param(default, description, lo=None, hi=None, *, choices=(), live=False, group=None, kind=None):
    """A settings field that is also a ROS parameter (all of it written here, once).

    Parameters
    ----------
    default
        The default value (a tuple for an array).
    description : str
        What it is, ending in its unit in brackets where it has one (``"integration step [s]"``).
    lo, hi : float, optional
        Allowed range, inclusive [the unit].
    choices : tuple of str
        Allowed values of a string.
    live : bool
        May change while the node runs; False: read-only after start-up.
    group : str, optional
        Prefix of a dotted name: field ``alarm_hysteresis`` with group ``"alarm"`` is the
        parameter ``alarm.hysteresis``.
    kind : str, optional
        ROS type; by default from the field's annotation (:data:`KINDS`).
    """
    meta = {"description": description, "lo": lo, "hi": hi, "choices": tuple(choices), "read_only": not live,
            "group": group, "kind": kind}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ParamDef:
    """One ROS parameter: name, ROS type, default, description with unit, range or choices, read-only."""

    name: str
    kind: str                  # 'double', 'int', 'bool', 'string', 'double_array', 'string_array'
    default: object
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple = ()
    read_only: bool = True     # needs a restart (model, step, mode, topics); False: may change live

    @property
    def attr(self):
        """The settings field: the name with dots as underscores."""
        return self.name.replace(".", "_")

    @classmethod
    def from_field(cls, f: dataclasses.Field) -> "ParamDef":
        """The parameter of a settings field made by :func:`param`."""
        m = f.metadata
        if "description" not in m:
            raise TypeError(f"{f.name}: not made by param() (no description)")
        group = m.get("group")
        if group is not None and not f.name.startswith(group + "_"):
            raise TypeError(f"{f.name}: does not start with its group {group!r}")
        name = f"{group}.{f.name[len(group) + 1:]}" if group else f.name
        kind = m.get("kind") or KINDS.get(f.type)
        if kind is None:
            raise TypeError(f"{f.name}: no ROS type for the annotation {f.type!r}")
        return cls(name, kind, f.default, m["description"], m["lo"], m["hi"], m["choices"], m["read_only"])


class ParamTable(tuple):
    """A node's parameter table: a tuple of :class:`ParamDef` in field order, with a lookup by name.

    ``by_name`` is the read-only mapping {parameter name: ParamDef}, built once with the table.
    """

    def __new__(cls, defs=()):
        table = super().__new__(cls, defs)
        table.by_name = MappingProxyType({p.name: p for p in table})
        return table

    def __reduce__(self):                   # pickled and copied as its entries; the lookup is rebuilt
        return type(self), (tuple(self),)


def param_table(settings_cls) -> ParamTable:
    """The ROS parameter table of a settings dataclass: one :class:`ParamDef` per field, in order."""
    return ParamTable(ParamDef.from_field(f) for f in fields(settings_cls))


def _table(params) -> ParamTable:
    return params if isinstance(params, ParamTable) else ParamTable(params)


def _unit(p: ParamDef):
    """The unit in a description's last brackets ('integration step [s]' -> ' s', '[h] (1 year)' -> ' h'), or ''."""
    units = re.findall(r"\[([^\[\]]+)\]", p.description)
    return f" {units[-1]}" if units and p.kind != "string" else ""


_KIND_TEXT = {"double": "a floating-point number", "int": "an integer", "bool": "true or false",
              "string": "a string", "double_array": "a list of floating-point numbers",
              "string_array": "a list of strings, e.g. [/wind_speed]"}


def _type_name(value):
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, int):
        return f"the integer {value}"
    if isinstance(value, float):
        return f"the number {value:g}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, (list, tuple)):
        return f"the list {list(value)!r}"
    return repr(value)


def check_type(p: ParamDef, value):
    """Raise ConfigError when ``value`` has the wrong ROS type for ``p`` (an integer is not a double).

    ROS 2 parameters are typed: ``dt_s:=1`` is an integer and would not be accepted for a double
    parameter, so the message says how to write it.
    """
    kind = p.kind
    ok = {"double": lambda v: isinstance(v, float),
          "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
          "bool": lambda v: isinstance(v, bool),
          "string": lambda v: isinstance(v, str),
          "double_array": lambda v: isinstance(v, (list, tuple)) and all(isinstance(x, float) for x in v),
          "string_array": lambda v: isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v)}[kind]
    if ok(value):
        return
    hint = ""
    if kind == "double" and isinstance(value, int) and not isinstance(value, bool):
        hint = f" (write {value}.0, not {value})"
    elif kind == "double_array" and isinstance(value, (list, tuple)):
        hint = " (write every number with a decimal point, e.g. [30000.0])"
    rng = f"; allowed range [{p.lo:g}, {p.hi:g}]{_unit(p)}" if p.lo is not None and kind != "double_array" else ""
    choices = f"; one of {', '.join(p.choices)}" if p.choices else ""
    raise ConfigError(f"{p.name}: expected {_KIND_TEXT[kind]}{hint}, got {_type_name(value)}{rng}{choices}")


def check_value(p: ParamDef, value):
    """``value`` checked against ``p``'s kind, range and choices (an array as a tuple); else ConfigError.

    Numbers are accepted as YAML gives them (an integer for a double); :func:`check_type` is the
    strict ROS-type check.
    """
    where = p.name
    if p.kind == "string":
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        if p.choices and value not in p.choices:
            raise ConfigError(f"{where}: {value!r} is not one of {', '.join(p.choices)}")
        return value
    if p.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if p.kind == "string_array":
        return tuple(value or ())
    try:
        if p.kind == "double_array":
            seq = [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else list(value or ())
            if not seq:
                raise ConfigError(f"{where}: expected at least one number")
            return tuple(check_number(v, f"{where}[{i}]", lo=p.lo, hi=p.hi) for i, v in enumerate(seq))
        return check_number(value, where, lo=p.lo, hi=p.hi, integer=p.kind == "int")
    except ConfigError as exc:
        raise ConfigError(f"{exc}{_unit(p)}") from None


def defaults(params):
    """{name: default} for every parameter of a table (arrays as lists, as ROS and YAML give them)."""
    return {p.name: list(p.default) if p.kind.endswith("_array") else p.default for p in params}


def unknown_message(name, known, node_name):
    """'<name>: not a parameter of <node>; did you mean <nearest>?' (one line)."""
    names = sorted(known)
    near = difflib.get_close_matches(name, names, n=1, cutoff=0.5)
    hint = f"; did you mean {near[0]}?" if near else ""
    return (f"{name}: not a parameter of {node_name}{hint} (known: {', '.join(names)})")


def check_overrides(values, params, node_name):
    """Check start-up parameter overrides (names, ROS types, values) before they are declared.

    Parameters
    ----------
    values : dict
        {name: value} as ROS parsed them (``dt_s:=1`` is an int, ``dt_s:=nan`` a float).
    params : ParamTable or sequence of ParamDef
        The node's parameter table.
    node_name : str
        The node, for the message about an unknown name.

    Raises
    ------
    ConfigError
        One line ``<name>: <what is wrong and what is allowed>``: an unknown name (with the
        nearest known name), a wrong type, or a value out of range.
    """
    table = _table(params).by_name
    for name, value in values.items():
        if name in ROS_BUILTIN or name.startswith("qos_overrides."):
            continue
        p = table.get(name)
        if p is None:
            raise ConfigError(unknown_message(name, table, node_name))
        check_type(p, value)
        check_value(p, list(value) if p.kind == "double_array" else value)


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def load_params_yaml(path, node_name):
    """Flattened ``ros__parameters`` of ``node_name`` (or ``/**``) from a ROS 2 parameter file."""
    data, _ = read_yaml(path)
    for key in (node_name, "/" + node_name, "/**"):
        if isinstance(data, dict) and key in data:
            params = data[key].get("ros__parameters", {}) if isinstance(data[key], dict) else {}
            return _flatten(params)
    raise ConfigError(f"{path}: no '{node_name}: ros__parameters:' section")
