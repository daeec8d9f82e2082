"""The ``bearing_damage`` message: std_msgs/Float64MultiArray, 5 quantities x channels.

dim 0 (label: the quantities, comma-separated): ``del_window_n, del_run_n, damage,
damage_rate_1_h, remaining_life_h``; dim 1 (label: the channels, comma-separated):
``bearing_1.fx, bearing_1.fy, ...``.  Element [i, j] = data[i * channels + j].  SI units: DELs in N
at f_eq, damage [-], rate [1/h], remaining life [h] (inf while no damage accumulates; never NaN).
"""
import array

from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..fatigue.online import QUANTITIES

__all__ = ["damage_msg"]


def damage_msg(report, channels, msg=None):
    """Fill (or make) the message from a :class:`~rotor_twin.fatigue.online.FatigueReport`."""
    c = len(channels)
    if msg is None:
        msg = Float64MultiArray()
        q = len(QUANTITIES)
        msg.layout.dim = [MultiArrayDimension(label=",".join(QUANTITIES), size=q, stride=q * c),
                          MultiArrayDimension(label=",".join(channels), size=c, stride=c)]
    msg.data = array.array("d", report.values.astype(float).ravel().tobytes())
    return msg
