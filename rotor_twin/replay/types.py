"""ROS 2 message types without a ROS install: the ``rosbags`` typestore (ROS 2 Kilted).

``rosbags`` ships the definitions of the standard message packages and (de)serialises CDR, so
rotor_twin no longer carries hand-copied ``.msg`` texts.  This module names the types rotor_twin
uses, gives their ``ros2msg`` schema texts (what rosbag2 stores in an MCAP schema record) and
checks a CDR payload against its type (the check ``replay_node`` and ``simulate --scenario`` run
on every message of a bag before using it).
"""
import functools

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ["CLOCK", "DIAGNOSTIC_ARRAY", "FLOAT64", "FLOAT64_MULTI_ARRAY", "WRENCH_STAMPED", "base_typestore",
           "bag_typestore", "check_payload", "normalize_type_name", "schema_text"]

FLOAT64 = "std_msgs/msg/Float64"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
CLOCK = "rosgraph_msgs/msg/Clock"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
STORE = Stores.ROS2_KILTED


@functools.cache
def base_typestore():
    """The shared, read-only typestore of ROS 2 Kilted's standard messages."""
    return get_typestore(STORE)


def normalize_type_name(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``; ValueError for anything else."""
    parts = type_name.strip().split("/")
    if len(parts) == 2 and all(parts):
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "msg":
        raise ValueError(f"not a ROS 2 message type name: {type_name!r} (expected pkg/msg/Type)")
    return "/".join(parts)


@functools.cache
def schema_text(type_name: str) -> str:
    """The ``ros2msg`` schema text of a standard type: its fields, then each dependency after ``MSG:``.

    Raises
    ------
    ValueError
        For a type the Kilted typestore does not know.
    """
    full = normalize_type_name(type_name)
    store = base_typestore()
    if full not in store.fielddefs:
        raise ValueError(f"no message definition for {type_name!r} in the {STORE.name} typestore")
    return store.generate_msgdef(full, ros_version=2)[0]


def bag_typestore(definitions):
    """A typestore for a bag: the standard types plus those its schemas define.

    Parameters
    ----------
    definitions : iterable of (type name, ros2msg text or "")
        The bag's connections; a type without a text must be a standard one.
    """
    store = get_typestore(STORE)
    for name, text in definitions:
        if text and name not in store.fielddefs:
            found = get_types_from_msg(text, name)
            store.register({k: v for k, v in found.items() if k not in store.fielddefs})
    return store


def check_payload(store, type_name: str, data: bytes):
    """Deserialise one CDR payload and check that its length fits the type; return the message.

    Raises
    ------
    ValueError
        One line: the payload is shorter or (beyond the 3 bytes of CDR end padding) longer than
        the type's encoding, or not CDR at all.
    """
    try:
        message = store.deserialize_cdr(bytes(data), type_name)
        size = len(store.serialize_cdr(message, type_name))
    except Exception as exc:  # noqa: BLE001 - SerdeError, struct.error, IndexError, UnicodeDecodeError ...
        raise ValueError(f"a {len(data)}-byte payload is not a valid CDR {type_name} ({exc})") from None
    if not 0 <= len(data) - size <= 3:
        raise ValueError(f"a {len(data)}-byte payload does not match {type_name}, whose CDR encoding of "
                         f"this message is {size} bytes")
    return message
