"""A toolchain series as a rosbag2 bag (MCAP) on the topics twin_node takes, for replay_node.

Each row of the file becomes one std_msgs/Float64 message per channel, logged at the row's time
(ns from the first row), in SI:

- ``/shaft_speed`` [rad/s] from ``RotSpeed`` (twin_node in follow mode);
- ``/wind_speed`` [m/s] from ``Wind1VelX`` or the TurbSim wind (plant mode);
- ``/generator_torque_cmd`` [N m] from ``GenTq`` and ``/pitch_cmd`` [rad] from ``BldPitch1``, the
  external commands of plant mode with ``controller: external``.

Replayed in lock-step (``replay_node -p rate:=0.0``), ``/clock`` comes at every row time.
"""
from .series import ToolchainSeries

__all__ = ["TOPICS", "write_bag"]

TOPICS = {"shaft_speed_rad_s": "/shaft_speed", "wind_m_s": "/wind_speed",
          "gen_torque_n_m": "/generator_torque_cmd", "pitch_rad": "/pitch_cmd"}
"""The bag topic of each field of :class:`~rotor_twin.toolchain.series.ToolchainSeries`."""


def write_bag(series: ToolchainSeries, target, fields=None):
    """Write ``series`` to the rosbag2 bag ``target`` (a new directory, or a path ending in ``.mcap``).

    Parameters
    ----------
    series : ToolchainSeries
    target : str or Path
    fields : iterable of str, optional
        The fields to write (keys of :data:`TOPICS`); default: every one the series has.

    Returns
    -------
    dict
        ``{topic: messages written}``.
    """
    from ..replay import BagWriter
    from ..replay.types import FLOAT64
    chosen = [f for f in (TOPICS if fields is None else fields) if getattr(series, f) is not None]
    columns = [(TOPICS[f], getattr(series, f).tolist()) for f in chosen]
    times = series.times_ns.tolist()
    with BagWriter(target, flush_period_s=None) as bag:
        for k, ns in enumerate(times):
            for topic, values in columns:
                bag.write(topic, FLOAT64, {"data": values[k]}, ns)
    return {topic: len(times) for topic, _ in columns}
