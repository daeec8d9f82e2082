"""replay_node's parameters, written once as the fields of :class:`ReplaySettings` (no ROS here).

:data:`PARAMS` is generated from the fields (:func:`rotor_twin.config.params.param_table`), and
replay_node declares it through the same check as twin_node and controller_node
(:func:`rotor_twin.ros.params.declare_checked`); :func:`check_combination` holds the checks that
involve more than one parameter.
"""
from dataclasses import dataclass

from ..config.params import param, param_table
from .playback import CLOCK_TOPIC

__all__ = ["ReplaySettings", "PARAMS", "check_combination", "DISCOVERY_GRACE_S", "READY_REPORT_S",
           "TWIN_INPUTS_TIMEOUT_S"]

_BIG = 1e9

DISCOVERY_GRACE_S = 3.0
"""Topics nobody subscribes to yet: wait this long for discovery (slow on a loaded machine) [s]."""
READY_REPORT_S = 5.0
"""Lock-step: log the wait for the twin this often [s]."""
TWIN_INPUTS_TIMEOUT_S = 10.0
"""Wait this long for the twin to report every replayed topic matched [s]."""


@dataclass(frozen=True)
class ReplaySettings:
    """replay_node's parameters (each field: default, description with unit, range)."""

    bag: str = param("", "rosbag2 bag to replay: a bag directory, an .mcap or a .db3 file; empty: the packaged "
                     "msg_examples/paper_wind.mcap")
    rate: float = param(1.0, "speed-up: 1 = recorded timing, 10 = ten times faster; 0 = lock-step with the twin",
                        0.0, 1e6)
    topics: tuple[str, ...] = param((), "topics to replay (string array); empty: every topic of the bag except "
                                    "/clock")
    loop: bool = param(False, "start again at the end of the bag (the clock jumps back)")
    publish_clock: bool = param(True, "publish /clock (rosgraph_msgs/Clock) with the bag's log time at every "
                                "message time")
    start_offset_s: float = param(0.0, "skip messages logged earlier than this after the bag's first message [s]",
                                  0.0, _BIG)
    duration_s: float = param(0.0, "replay this much bag time from the offset, both ends included; 0: to the end "
                              "[s]", 0.0, _BIG)
    recover: bool = param(False, "replay what can be read from a truncated or damaged bag instead of refusing it")
    lockstep_status_topic: str = param("/twin/status", "lock-step: the twin's Float64MultiArray status, data[0] = "
                                       "sim time [s]")
    lockstep_timeout_s: float = param(10.0, "lock-step: give up waiting for one acknowledgement after this long "
                                      "[s]", 1e-3, _BIG)
    wait_for_subscribers_s: float = param(10.0, "before starting, wait up to this long until every replayed topic "
                                          "with a subscriber is matched; 0: start at once [s]", 0.0, 3600.0)
    wait_for_twin_s: float = param(600.0, "lock-step: wait up to this long for the twin to be ready (its status "
                                   "publisher; a cold twin_node builds its model and compiles its kernels first) "
                                   "[s]", 0.0, 86400.0)


PARAMS = param_table(ReplaySettings)
"""replay_node's parameter table, generated from :class:`ReplaySettings`."""


def check_combination(values):
    """The checks across parameters; returns None or the one-line reason the combination is refused."""
    if values["rate"] == 0.0 and not values["publish_clock"]:
        return "rate 0 (lock-step) needs publish_clock true: the twin steps on /clock"
    if values["publish_clock"] and CLOCK_TOPIC in values["topics"]:
        return (f"topics: {CLOCK_TOPIC} is published from the bag's log time while publish_clock is true; drop it "
                f"from topics, or set publish_clock false to replay the bag's own")
    return None
