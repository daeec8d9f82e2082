"""The QoS profiles of rotor_twin's topics, named once (twin_node, replay_node, controller_node, bench-twin)."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["INPUT_QOS", "OUTPUT_QOS", "STATUS_QOS", "STATUS_SUBSCRIPTION_QOS", "DIAGNOSTICS_QOS", "CLOCK_QOS",
           "REPLAY_DATA_QOS", "PROBE_QOS"]

# Inputs (speed, wind, commands): reliable, and a queue long enough that a replay at a real-time
# factor loses nothing while the twin is busy for a moment (100 samples: 1.25 s of a 20 Hz bag at
# 4x); on sim time every input is taken at its /clock, so none is applied late.
INPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100,
                       durability=DurabilityPolicy.VOLATILE)
# Outputs at the tick rate (bearing forces, peaks, modal states, plant outputs, controller commands).
OUTPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# The lock-step acknowledgement twin_node publishes (read by replay_node).
STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# replay_node's subscription to twin/status: best effort, because a best-effort reader matches a
# publisher of either reliability (twin_node's STATUS_QOS is reliable; another lock-step partner may
# publish best effort), while a reliable reader would not match a best-effort writer at all.  A lost
# acknowledgement costs nothing: replay_node re-sends /clock(t) while it waits and the twin
# acknowledges again.  Depth 10 as the publisher's; volatile as the publisher's.
STATUS_SUBSCRIPTION_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                                     depth=10, durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# /clock: reliable (a reliable writer serves rclpy's and rclcpp's TimeSource, which subscribe best
# effort, and reliable readers alike); depth 1 would drop lock-step stamps: keep 100 so that every
# stamp is acknowledged and a subscriber lagging a moment behind a fast replay loses none.
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100,
                       durability=DurabilityPolicy.VOLATILE)
# What replay_node publishes from a bag is the twin's input: the same profile as INPUT_QOS, so a
# subscriber more than 100 messages behind a fast replay loses the oldest.
REPLAY_DATA_QOS = INPUT_QOS
# A client outside the twin watching its outputs (bench-twin): reliable with a queue that rides out
# a busy moment of the client, so the measured rate is the twin's, not the client's.
PROBE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
