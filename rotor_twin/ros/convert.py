"""Numbers to messages: stamps, diagnostics and the layouts of the twin's outputs (SI units, REP-103).

The per-tick outputs are serialized once (:mod:`rotor_twin.ros.twin_io`, :mod:`rotor_twin.ros.cdr`).
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ["stamp", "diagnostic_array", "STATUS_FIELDS", "MODAL_LAYOUT"]

STATUS_FIELDS = ("sim_time_s", "ticks", "late_ticks", "inputs_received", "sim_time_sec", "sim_time_nanosec",
                 "matched_inputs", "outputs")
"""twin/status: sim time [s] for people (the ROS time of the twin's state, as ``sim_time_s`` on
/diagnostics), and exactly as ROS time (sec, nanosec) for the lock-step; ticks integrated, late
ticks, inputs received, the number of input topics with a matched publisher, output instants
published.  Before its first /clock the twin reports sim time -1 s every 0.1 s (wall time), so a
replay can see that the twin has matched its publishers."""
MODAL_LAYOUT = "q_qdot"


def stamp(t_ns):
    """builtin_interfaces/Time of an integer time in ns."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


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
