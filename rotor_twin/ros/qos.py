"""The QoS profiles of rotor_twin's topics, named once."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["INPUT_QOS", "OUTPUT_QOS", "STATUS_QOS", "DIAGNOSTICS_QOS", "CLOCK_QOS"]

# Inputs (speed, wind, commands): reliable, and a queue long enough that a replay at a real-time
# factor loses nothing while the twin is busy for a moment (100 samples: 1.25 s of a 20 Hz bag at
# 4x); on sim time every input is taken at its /clock, so none is applied late.
INPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100,
                       durability=DurabilityPolicy.VOLATILE)
# Outputs at the tick rate (bearing forces, peaks, modal states, plant outputs).
OUTPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# The lock-step acknowledgement read by replay_node.
STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
DIAGNOSTICS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# /clock as rclpy's TimeSource subscribes to it (reliable, depth 1 would drop lock-step stamps:
# keep a few so every stamp is acknowledged).
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
