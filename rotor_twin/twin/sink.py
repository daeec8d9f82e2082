"""What the live loop hands out, and to whom: the :class:`LoopSink` protocol and the status layout.

Data flows one way: :class:`~rotor_twin.twin.loop.LiveLoop` computes every number it reports and
calls its sink with plain values during the tick, in time order; the sink (twin_node's
publishers, a test's recorder) converts and publishes them and never calls back into the loop.
Time is integer nanoseconds of ROS time.
"""
from typing import Protocol

import numpy as np

__all__ = ["LoopSink", "NullSink", "STATUS_FIELDS", "status_description"]

STATUS_FIELDS = ("sim_time_s", "ticks", "late_ticks", "inputs_received", "sim_time_sec", "sim_time_nanosec",
                 "matched_inputs", "outputs")
"""twin/status, in this order: sim time [s] for people (the ROS time of the twin's state, as
``sim_time_s`` on /diagnostics), and exactly as ROS time (sec, nanosec) for the lock-step; ticks
integrated, late ticks, inputs received, the number of input topics with a matched publisher,
output instants published.  Before its first /clock the twin reports sim time -1 s every 0.1 s
(wall time), so a replay can see that the twin has matched its publishers."""


def status_description():
    """The ``status_topic`` parameter's description, listing :data:`STATUS_FIELDS`."""
    return (f"Float64MultiArray [{', '.join(STATUS_FIELDS)}] after every tick (replay_node's lock-step "
            "acknowledgement)")


class LoopSink(Protocol):
    """Receives what :class:`~rotor_twin.twin.loop.LiveLoop` produces; never calls the loop.

    ``stamp_ns`` is always the ROS time [ns] the value is published or recorded with.
    """

    def output(self, stamp_ns: int, out, peaks: np.ndarray | None) -> None:
        """One output instant: ``out`` a :class:`~rotor_twin.twin.core.TickOutput` (forces [N],
        shape (m,); q, qdot, shape (n,); plant mode: ``omega_rad_s`` [rad/s] and ``plant`` pitch
        [rad], torque [N m], power [W]), valid during the call only; ``peaks``: when due (every
        ``publish_rate_hz / peaks_rate_hz`` outputs) the moving-window peak |force| per channel
        [N], shape (m,), else None."""

    def estimate(self, stamp_ns: int, report, values: tuple) -> None:
        """With the estimator, after each ``output`` (whose forces are then the estimates, stamped
        with the instant they refer to): ``report`` a :class:`~rotor_twin.twin.estimation.EstimateReport`
        (force stds [N], shape (m,); each source's amplitude [N], phase [rad] and their stds, and its
        force F_x, F_y [N], shape (S, 2)), valid during the call only; ``values`` the estimator's
        numbers in the order of :data:`~rotor_twin.twin.estimation.ESTIMATOR_STATUS_FIELDS`."""

    def damage(self, stamp_ns: int, report, channels: tuple) -> None:
        """A fatigue report (when fatigue counting is on): ``report`` a
        :class:`~rotor_twin.fatigue.online.FatigueReport` (``values``, shape (5, c), quantities
        :data:`~rotor_twin.fatigue.online.QUANTITIES`), ``channels`` its c channel names
        (``bearing_1.fx``, ...)."""

    def input(self, item, stamp_ns: int) -> None:
        """An input to record: ``item`` as given to ``LiveLoop.offer`` (not None)."""

    def clock(self, item, stamp_ns: int) -> None:
        """Sim time only: the /clock being processed (not a re-sent stamp); ``item`` as given to
        ``LiveLoop.tick`` (None: nothing to record)."""

    def status(self, stamp_ns: int, values: tuple, record: bool) -> None:
        """twin/status: the time reached, ``values`` in the order of :data:`STATUS_FIELDS`
        (8 floats); ``record``: sim time, a new stamp (the lock-step acknowledgement to record)."""

    def warn(self, message: str) -> None:
        """A one-off warning for the log."""


class NullSink:
    """A :class:`LoopSink` that drops everything: a base for sinks that take only some outputs."""

    def output(self, stamp_ns, out, peaks):
        pass

    def estimate(self, stamp_ns, report, values):
        pass

    def damage(self, stamp_ns, report, channels):
        pass

    def input(self, item, stamp_ns):
        pass

    def clock(self, item, stamp_ns):
        pass

    def status(self, stamp_ns, values, record):
        pass

    def warn(self, message):
        pass
