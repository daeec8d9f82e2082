"""Build real ROS 2 message objects from YAML-style data (the form ``ros2 topic pub`` takes).

rosidl_runtime_py (``set_message_fields``) has no PyPI wheel, so this is a small equivalent built
on the generated classes' own introspection: ``get_fields_and_field_types()`` names the fields and
``SLOT_TYPES`` (rosidl_parser types) says what each holds.  Values are checked here, not by the
classes' ``assert``-based setters (those are off unless ``ROS_PYTHON_CHECK_FIELDS=1`` and vanish
under ``python -O``), so a misspelled or mistyped field always gives one clear error with its path::

    >>> message_from_yaml("std_msgs/msg/Float64", {"dta": 1.0})
    Traceback (most recent call last):
    ...
    rotor_twin.ros.yaml_msg.MessageFieldError: std_msgs/msg/Float64: unknown field 'dta' (fields: data)

Conversions are strict: numbers for float fields (ints allowed), integers in range for integer
fields, ``true``/``false`` for bool, text for strings (quote ``"0"`` in YAML), an integer 0..255
or one byte for ``byte`` fields, lists for arrays (with their fixed or maximum length).
"""
import importlib
import math
import numbers
import re
from collections.abc import Mapping
from pathlib import Path

import yaml
from rosidl_parser.definition import (
    AbstractGenericString,
    AbstractNestedType,
    Array,
    BasicType,
    BoundedSequence,
    NamespacedType,
)

__all__ = ["MessageFieldError", "load_yaml_message", "message_class", "message_from_yaml"]

_INT_RANGES = {f"{s}int{b}": ((0, 2**b - 1) if s else (-(2 ** (b - 1)), 2 ** (b - 1) - 1))
               for s in ("", "u") for b in (8, 16, 32, 64)}
_FLOAT_TYPES = {"float": 3.4028234663852886e38, "double": math.inf, "long double": math.inf}
_TYPE_LINE = re.compile(r"^#\s*type:\s*(\S+)\s*$")
_MSG_NAMES = {"double": "float64", "float": "float32", "octet": "byte", "boolean": "bool"}   # IDL -> .msg


class MessageFieldError(ValueError):
    """A message cannot be built from the given data; the text names the field path."""


def message_class(type_name: str) -> type:
    """Import the message class of ``pkg/msg/Type`` (or ``pkg/Type``).

    Raises
    ------
    MessageFieldError
        If the name is malformed, the package is not installed or has no such message.
    """
    parts = type_name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise MessageFieldError(f"not a ROS 2 message type name: {type_name!r} (expected pkg/msg/Type)")
    pkg, _, name = parts
    try:
        module = importlib.import_module(f"{pkg}.msg")
    except ImportError:
        raise MessageFieldError(f"unknown message type {type_name!r}: package {pkg!r} is not installed") from None
    cls = getattr(module, name, None)
    if not (isinstance(cls, type) and hasattr(cls, "get_fields_and_field_types")):
        raise MessageFieldError(f"unknown message type {type_name!r}: {pkg}.msg has no message {name!r}")
    return cls


def _type_name(cls: type) -> str:
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def message_from_yaml(type_name: str, data=None):
    """Build a message of ``type_name`` from a dict (parsed YAML) or a YAML string.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``, e.g. ``"geometry_msgs/msg/WrenchStamped"``.
    data : mapping, str or None
        Field values, nested for nested messages (``{"header": {"frame_id": "bearing_2"}}``);
        fields left out keep their defaults.  A string is parsed as YAML first.

    Returns
    -------
    msg
        An instance of the generated message class.

    Raises
    ------
    MessageFieldError
        Naming the field path (``diagnostic_msgs/msg/DiagnosticArray.status[0].level``) of an
        unknown field or a value of the wrong type, size or range.
    """
    if isinstance(data, str):
        try:
            data = yaml.safe_load(data)
        except yaml.YAMLError as exc:
            raise MessageFieldError(f"{type_name}: not valid YAML ({' '.join(str(exc).split())})") from None
    cls = message_class(type_name)
    return _build(cls, data, _type_name(cls))


def load_yaml_message(path):
    """Read a YAML message file whose first line is ``# type: pkg/msg/Type``.

    Returns
    -------
    (str, msg)
        The type name and the message built by :func:`message_from_yaml`.
    """
    text = Path(path).read_text()
    first = text.splitlines()[0] if text else ""
    match = _TYPE_LINE.match(first)
    if match is None:
        raise MessageFieldError(f"{path}: the first line must be '# type: pkg/msg/Type', not {first!r}")
    try:
        return match.group(1), message_from_yaml(match.group(1), yaml.safe_load(text))
    except MessageFieldError as exc:
        raise MessageFieldError(f"{path}: {exc}") from None


def _build(cls: type, data, where: str):
    msg = cls()
    if data is None:
        return msg
    fields = cls.get_fields_and_field_types()
    if not isinstance(data, Mapping):
        raise MessageFieldError(f"{where}: expected a mapping of fields ({', '.join(fields)}), "
                                f"got {type(data).__name__} {data!r}")
    slot_types = dict(zip(fields, cls.SLOT_TYPES))
    for key, value in data.items():
        if key not in fields:
            of = "" if where == _type_name(cls) else f" for {_type_name(cls)}"
            raise MessageFieldError(f"{where}: unknown field {key!r}{of} (fields: {', '.join(fields)})")
        converted = _convert(slot_types[key], value, f"{where}.{key}")
        try:
            setattr(msg, key, converted)
        except (AssertionError, TypeError, ValueError) as exc:   # the class's own checks, as a backstop
            raise MessageFieldError(f"{where}.{key}: {exc}") from None
    return msg


def _convert(slot_type, value, where: str):
    """Check ``value`` against a rosidl_parser type and return what the message setter takes."""
    if isinstance(slot_type, NamespacedType):
        cls = getattr(importlib.import_module(".".join(slot_type.namespaces)), slot_type.name)
        return _build(cls, value, where)
    if isinstance(slot_type, AbstractNestedType):
        element = getattr(slot_type.value_type, "typename", "")
        if isinstance(value, (bytes, bytearray)) and element in ("octet", "uint8"):
            items = list(value) if element == "uint8" else [bytes([b]) for b in value]
        elif isinstance(value, (list, tuple)):
            items = [_convert(slot_type.value_type, v, f"{where}[{i}]") for i, v in enumerate(value)]
        else:
            raise MessageFieldError(f"{where}: expected a list, got {type(value).__name__} {value!r}")
        if isinstance(slot_type, Array) and len(items) != slot_type.size:
            raise MessageFieldError(f"{where}: expected exactly {slot_type.size} items, got {len(items)}")
        if isinstance(slot_type, BoundedSequence) and len(items) > slot_type.maximum_size:
            raise MessageFieldError(f"{where}: at most {slot_type.maximum_size} items allowed, got {len(items)}")
        return items
    if isinstance(slot_type, AbstractGenericString):
        if not isinstance(value, str):
            raise MessageFieldError(f"{where}: expected a string, got {type(value).__name__} {value!r}"
                                    " (quote it in YAML)")
        limit = getattr(slot_type, "maximum_size", None)
        if limit is not None and len(value) > limit:
            raise MessageFieldError(f"{where}: at most {limit} characters allowed, got {len(value)}")
        return value
    if isinstance(slot_type, BasicType):
        return _basic(slot_type.typename, value, where)
    raise MessageFieldError(f"{where}: unsupported field type {slot_type!r}")


def _basic(typename: str, value, where: str):
    is_int = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if typename in _FLOAT_TYPES:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise MessageFieldError(f"{where}: expected a number ({_MSG_NAMES.get(typename, typename)}), "
                                    f"got {type(value).__name__} {value!r}")
        value = float(value)
        if math.isfinite(value) and abs(value) > _FLOAT_TYPES[typename]:
            raise MessageFieldError(f"{where}: {value!r} is out of range for {_MSG_NAMES.get(typename, typename)}")
        return value
    if typename in _INT_RANGES:
        low, high = _INT_RANGES[typename]
        if not is_int:
            raise MessageFieldError(f"{where}: expected an integer ({typename}), got {type(value).__name__} {value!r}")
        if not low <= value <= high:
            raise MessageFieldError(f"{where}: {value} is out of range for {typename} [{low}, {high}]")
        return int(value)
    if typename == "boolean":
        if not isinstance(value, bool):
            raise MessageFieldError(f"{where}: expected true or false, got {type(value).__name__} {value!r}")
        return value
    if typename == "octet":   # a .msg 'byte': rclpy holds it as bytes of length 1
        if isinstance(value, (bytes, bytearray)) and len(value) == 1:
            return bytes(value)
        if is_int and 0 <= value <= 255:
            return bytes([value])
        raise MessageFieldError(f"{where}: expected a byte (an integer 0..255), "
                                f"got {type(value).__name__} {value!r}")
    if typename in ("char", "wchar"):
        if isinstance(value, str) and len(value) == 1:
            return value
        raise MessageFieldError(f"{where}: expected a single character, got {type(value).__name__} {value!r}")
    raise MessageFieldError(f"{where}: unsupported basic type {typename!r}")
