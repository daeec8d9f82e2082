"""Numbers to messages: the twin's outputs as standard ROS 2 messages (SI units, REP-103)."""
import array

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

__all__ = ["stamp", "WrenchOut", "modal_states_msg", "status_msg", "float64", "diagnostic_array", "STATUS_FIELDS",
           "MODAL_LAYOUT"]

STATUS_FIELDS = ("sim_time_s", "ticks", "late_ticks", "inputs_received", "sim_time_sec", "sim_time_nanosec",
                 "matched_inputs", "outputs")
"""twin/status: sim time [s] for people (the ROS time of the twin's state, as ``sim_time_s`` on
/diagnostics), and exactly as ROS time (sec, nanosec) for the lock-step; ticks integrated, late
ticks, inputs received, the number of input topics with a matched publisher, output instants
published.  Before its first /clock the twin reports sim
time -1 s every 0.1 s (wall time), so a replay can see that the twin has matched its publishers."""
MODAL_LAYOUT = "q_qdot"


def stamp(t_ns):
    """builtin_interfaces/Time of an integer time in ns."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class WrenchOut:
    """One reusable WrenchStamped per bearing (frame ``bearing_<k>``); only force x, y are set [N]."""

    def __init__(self, names):
        self.msgs = []
        for name in names:
            m = WrenchStamped()
            m.header.frame_id = name
            self.msgs.append(m)

    def fill(self, t_ns, values):
        """Set each bearing's force (fx, fy) from ``values`` (b1 fx, b1 fy, b2 fx, ...)."""
        st = stamp(t_ns)
        for b, m in enumerate(self.msgs):
            m.header.stamp = st
            m.wrench.force.x = float(values[2 * b])
            m.wrench.force.y = float(values[2 * b + 1])
        return self.msgs


def modal_states_msg(q, qdot, msg=None):
    """Float64MultiArray of shape (2, n): row 0 = q, row 1 = qdot (dims labelled q_qdot, mode)."""
    n = len(q)
    if msg is None:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=MODAL_LAYOUT, size=2, stride=2 * n),
                          MultiArrayDimension(label="mode", size=n, stride=n)]
    buf = array.array("d", bytes(q.tobytes()) + bytes(qdot.tobytes()))
    msg.data = buf
    return msg


def status_msg(values, msg=None):
    """Float64MultiArray with STATUS_FIELDS (the label of dim 0 lists them, comma-separated)."""
    if msg is None:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=",".join(STATUS_FIELDS), size=len(STATUS_FIELDS), stride=1)]
    msg.data = array.array("d", [float(v) for v in values])
    return msg


def float64(value, msg=None):
    msg = msg or Float64()
    msg.data = float(value)
    return msg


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
