"""The QoS profiles of rotor_twin's topics, named once."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["INPUT_QOS", "OUTPUT_QOS", "STATUS_QOS", "DIAGNOSTICS_QOS", "CLOCK_QOS"]

# Inputs (speed, wind, commands): reliable so lock-step replays lose nothing; a short queue so
# a burst is dropped at the reader instead of being replayed late.
INPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10,
                       durability=DurabilityPolicy.VOLATILE)
# Outputs at the tick rate (bearing forces, peaks, modal states, plant outputs).
OUTPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# The lock-step acknowledgement read by replay_node.
STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
DIAGNOSTICS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# /clock as rclpy's TimeSource subscribes to it (reliable, depth 1 would drop lock-step stamps:
# keep a few so every stamp is acknowledged).
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
