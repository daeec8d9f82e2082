"""ROS 2 message definitions (``ros2msg`` schema texts) for the topics rotor_twin records.

The ``*_MSG`` constants are verbatim copies of the ``.msg`` files shipped in the ROS 2 Kilted
packages (``<prefix>/share/<pkg>/msg/<Type>.msg``), so bags can be written and read on a machine
without ROS.  :func:`schema_text` joins a type with its dependencies the way rosbag2 does for the
``ros2msg`` schema encoding: the top-level text first, then for each dependency (sorted by name,
depth first, each once) a newline, a line of 80 ``=``, a line ``MSG: pkg/Type`` and its text.

Only the types below are known; :func:`schema_text` raises ``ValueError`` for any other.
"""
import functools
import re
from types import MappingProxyType
from typing import NamedTuple

__all__ = [
    "CLOCK",
    "DIAGNOSTIC_ARRAY",
    "DIAGNOSTIC_STATUS",
    "FLOAT64",
    "FLOAT64_MULTI_ARRAY",
    "HEADER",
    "KEY_VALUE",
    "MSG_DEFINITIONS",
    "MULTI_ARRAY_DIMENSION",
    "MULTI_ARRAY_LAYOUT",
    "PRIMITIVE_TYPES",
    "TIME",
    "VECTOR3",
    "WRENCH",
    "WRENCH_STAMPED",
    "Field",
    "dependencies",
    "message_fields",
    "normalize_type_name",
    "schema_text",
]

FLOAT64 = "std_msgs/msg/Float64"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
MULTI_ARRAY_LAYOUT = "std_msgs/msg/MultiArrayLayout"
MULTI_ARRAY_DIMENSION = "std_msgs/msg/MultiArrayDimension"
HEADER = "std_msgs/msg/Header"
TIME = "builtin_interfaces/msg/Time"
CLOCK = "rosgraph_msgs/msg/Clock"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
WRENCH = "geometry_msgs/msg/Wrench"
VECTOR3 = "geometry_msgs/msg/Vector3"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
DIAGNOSTIC_STATUS = "diagnostic_msgs/msg/DiagnosticStatus"
KEY_VALUE = "diagnostic_msgs/msg/KeyValue"

# --- verbatim .msg texts (ROS 2 Kilted: std_msgs 5.5.1, geometry_msgs 5.5.1, diagnostic_msgs 5.5.1,
# builtin_interfaces 2.3.0, rosgraph_msgs 2.3.0) ---

FLOAT64_MSG = """\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

float64 data
"""

FLOAT64_MULTI_ARRAY_MSG = """\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# Please look at the MultiArrayLayout message definition for
# documentation on all multiarrays.

MultiArrayLayout  layout        # specification of data layout
float64[]         data          # array of data
"""

MULTI_ARRAY_LAYOUT_MSG = """\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# The multiarray declares a generic multi-dimensional array of a
# particular data type.  Dimensions are ordered from outer most
# to inner most.
#
# Accessors should ALWAYS be written in terms of dimension stride
# and specified outer-most dimension first.
#
# multiarray(i,j,k) = data[data_offset + dim_stride[1]*i + dim_stride[2]*j + k]
#
# A standard, 3-channel 640x480 image with interleaved color channels
# would be specified as:
#
# dim[0].label  = "height"
# dim[0].size   = 480
# dim[0].stride = 3*640*480 = 921600  (note dim[0] stride is just size of image)
# dim[1].label  = "width"
# dim[1].size   = 640
# dim[1].stride = 3*640 = 1920
# dim[2].label  = "channel"
# dim[2].size   = 3
# dim[2].stride = 3
#
# multiarray(i,j,k) refers to the ith row, jth column, and kth channel.

MultiArrayDimension[] dim # Array of dimension properties
uint32 data_offset        # padding bytes at front of data
"""

MULTI_ARRAY_DIMENSION_MSG = """\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

string label   # label of given dimension
uint32 size    # size of given dimension (in type units)
uint32 stride  # stride of given dimension
"""

HEADER_MSG = """\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"""

TIME_MSG = """\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9).
uint32 nanosec
"""

CLOCK_MSG = """\
# This message communicates the current time.
#
# For more information, see https://design.ros2.org/articles/clock_and_time.html.
builtin_interfaces/Time clock
"""

WRENCH_STAMPED_MSG = """\
# A wrench with reference coordinate frame and timestamp

std_msgs/Header header
Wrench wrench
"""

WRENCH_MSG = """\
# This represents force in free space, separated into its linear and angular parts.

Vector3  force
Vector3  torque
"""

VECTOR3_MSG = """\
# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
"""

DIAGNOSTIC_ARRAY_MSG = """\
# This message is used to send diagnostic information about the state of the robot.
std_msgs/Header header # for timestamp
DiagnosticStatus[] status # an array of components being reported on
"""

DIAGNOSTIC_STATUS_MSG = """\
# This message holds the status of an individual component of the robot.

# Possible levels of operations.
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

# Level of operation enumerated above.
byte level
# A description of the test/component reporting.
string name
# A description of the status.
string message
# A hardware unique string.
string hardware_id
# An array of values associated with the status.
KeyValue[] values

"""

KEY_VALUE_MSG = """\
# What to label this value when viewing.
string key
# A value to track over time.
string value
"""

MSG_DEFINITIONS = MappingProxyType({
    FLOAT64: FLOAT64_MSG,
    FLOAT64_MULTI_ARRAY: FLOAT64_MULTI_ARRAY_MSG,
    MULTI_ARRAY_LAYOUT: MULTI_ARRAY_LAYOUT_MSG,
    MULTI_ARRAY_DIMENSION: MULTI_ARRAY_DIMENSION_MSG,
    HEADER: HEADER_MSG,
    TIME: TIME_MSG,
    CLOCK: CLOCK_MSG,
    WRENCH_STAMPED: WRENCH_STAMPED_MSG,
    WRENCH: WRENCH_MSG,
    VECTOR3: VECTOR3_MSG,
    DIAGNOSTIC_ARRAY: DIAGNOSTIC_ARRAY_MSG,
    DIAGNOSTIC_STATUS: DIAGNOSTIC_STATUS_MSG,
    KEY_VALUE: KEY_VALUE_MSG,
})
"""Full type name (``pkg/msg/Type``) -> verbatim ``.msg`` text, for every known type."""

PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
"""Primitive ``.msg`` field types (bounded strings such as ``string<=8`` reduce to ``string``)."""

_TYPE_RE = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)(?:/(?:msg/)?([A-Za-z][A-Za-z0-9_]*))?$")
_ARRAY_RE = re.compile(r"^(?P<base>[^\[]+)(?:\[(?P<bound><=)?(?P<size>\d*)\])?$")


class Field(NamedTuple):
    """One field of a message definition.

    Attributes
    ----------
    name : str
        Field name.
    type_name : str
        Primitive type (``float64``, ``string``, ...) or full message type ``pkg/msg/Type``.
    is_array : bool
        True for ``T[]``, ``T[N]`` and ``T[<=N]``.
    array_size : int or None
        ``N`` for fixed-size and bounded arrays, None for unbounded ones and scalars.
    """

    name: str
    type_name: str
    is_array: bool
    array_size: int | None

    @property
    def is_primitive(self) -> bool:
        """True when the element type is a primitive, not a nested message."""
        return self.type_name in PRIMITIVE_TYPES


def normalize_type_name(type_name: str, package: str | None = None) -> str:
    """Return the full ``pkg/msg/Type`` form of a message type name.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``, ``pkg/Type`` or, with ``package`` given, a bare ``Type``.
    package : str, optional
        Package that a bare ``Type`` belongs to (the package of the referring ``.msg`` file).

    Raises
    ------
    ValueError
        If the name is not of one of these forms.
    """
    match = _TYPE_RE.match(type_name.strip())
    if match is None or (match.group(2) is None and package is None):
        raise ValueError(f"not a ROS 2 message type name: {type_name!r} (expected pkg/msg/Type)")
    if match.group(2) is None:
        return f"{package}/msg/{match.group(1)}"
    return f"{match.group(1)}/msg/{match.group(2)}"


def _definition(type_name: str) -> tuple[str, str]:
    """Return (full name, .msg text) of a known type, or raise ValueError listing the known ones."""
    full = normalize_type_name(type_name)
    try:
        return full, MSG_DEFINITIONS[full]
    except KeyError:
        known = ", ".join(sorted(MSG_DEFINITIONS))
        raise ValueError(f"no built-in schema for {type_name!r}; known types: {known}") from None


@functools.cache
def message_fields(type_name: str) -> tuple[Field, ...]:
    """Parse the fields of a known message type (constants are skipped).

    Parameters
    ----------
    type_name : str
        A known type, ``pkg/msg/Type`` or ``pkg/Type``.

    Returns
    -------
    tuple of Field
        In declaration order.
    """
    full, text = _definition(type_name)
    package = full.split("/")[0]
    fields = []
    for raw_line in text.splitlines():
        line = raw_line.split("#", 1)[0].strip()   # the known texts have no '#' inside string defaults
        if not line:
            continue
        tokens = line.split()
        type_token, name = tokens[0], tokens[1]
        if "=" in name or (len(tokens) > 2 and tokens[2].startswith("=")):
            continue   # a constant: "byte OK=0" or "int32 X = 5"
        array = _ARRAY_RE.match(type_token)
        base = array.group("base").split("<=")[0]      # string<=8 -> string
        is_array = "[" in type_token
        size = int(array.group("size")) if array.group("size") else None
        elem = base if base in PRIMITIVE_TYPES else normalize_type_name(base, package)
        fields.append(Field(name, elem, is_array, size))
    return tuple(fields)


def dependencies(type_name: str) -> tuple[str, ...]:
    """Direct message-type dependencies of a known type, as rosbag2 names them (``pkg/Type``), sorted.

    Parameters
    ----------
    type_name : str
        A known type, ``pkg/msg/Type`` or ``pkg/Type``.
    """
    names = {f.type_name.replace("/msg/", "/") for f in message_fields(type_name) if not f.is_primitive}
    return tuple(sorted(names))


@functools.cache
def schema_text(type_name: str) -> str:
    """Return the complete ``ros2msg`` schema text of a known type, rosbag2 style.

    Parameters
    ----------
    type_name : str
        A known type, ``pkg/msg/Type`` or ``pkg/Type``.

    Returns
    -------
    str
        The type's ``.msg`` text followed by each (transitive) dependency, each once, depth first
        in sorted order, preceded by ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n"``; this is what
        rosbag2's ``LocalMessageDefinitionSource`` stores in an MCAP schema record.
    """
    seen = set()

    def append(name: str) -> str:
        text = _definition(name)[1]
        for dep in dependencies(name):
            if dep not in seen:
                seen.add(dep)
                text += "\n" + "=" * 80 + "\n" + f"MSG: {dep}\n" + append(dep)
        return text

    return append(type_name)
