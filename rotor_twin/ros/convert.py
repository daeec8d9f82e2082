"""Numbers to messages: stamps, diagnostics and the layouts of the twin's outputs (SI units, REP-103).

The per-tick outputs are serialized once (:mod:`rotor_twin.ros.twin_io`, :mod:`rotor_twin.ros.cdr`); twin/status's
fields are :data:`rotor_twin.twin.sink.STATUS_FIELDS`, next to the loop that computes them.
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ["stamp", "diagnostic_array", "MODAL_LAYOUT", "stamp_ns"]

MODAL_LAYOUT = "q_qdot"


def stamp(t_ns):
    """builtin_interfaces/Time of an integer time in ns."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def stamp_ns(t):
    """Integer ns of a builtin_interfaces Time or Duration."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def diagnostic_array(t_ns, statuses, hardware_id="rotor_twin"):
    """DiagnosticArray from (name, level, message, values-dict) tuples."""
    arr = DiagnosticArray()
    arr.header.stamp = stamp(t_ns)
    out = []
    for name, level, message, values in statuses:
        s = DiagnosticStatus(level=bytes([int(level)]), name=name, message=str(message), hardware_id=hardware_id)
        s.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        out.append(s)
    arr.status = out
    return arr
