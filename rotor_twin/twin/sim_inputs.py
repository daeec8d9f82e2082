"""Inputs on sim time, without ROS: which /clock an input belongs to, and the wind between samples.

A replay (``replay_node``, ``ros2 bag play``) publishes the data logged at t, then ``/clock(t)``.
The twin may see them in either order (one executor, several subscriptions), and a twin lagging
behind a replay at a real-time factor may hold the data of several times at once.  An input
therefore belongs to the first ``/clock`` *published* after it, decided by the publishers' source
timestamps (one machine's clock), not by the order of the callbacks.

Between two ``/clock`` stamps the wind ramps linearly from the held value to the new sample, as
``simulate`` interpolates a wind record: on sim time the sample stamped t is known before the twin
integrates to t, so a 20 Hz and a 100 Hz bag of the same wind give the same run.
"""
import bisect
from collections import deque
from collections.abc import Callable

__all__ = ["NEVER_NS", "SimTimeInputs", "wind_ramp"]

NEVER_NS = 1 << 62
"""A source timestamp later than any real one (a message without one belongs to the next /clock)."""


class SimTimeInputs:
    """Inputs waiting for the /clock they belong to.

    ``add(key, item, source_ns)`` when one arrives; ``due(clock_source_ns, clock_stamp_ns)``
    hands over (in arrival order) those published before that /clock and keeps the later ones.
    Each comes with its original stamp: the stamp of the first /clock published after it.  That is
    the current /clock, unless the input was delayed past it (a retransmission on a loaded
    machine); then it is an earlier one (``late`` counts those: they act from now on).
    """

    HISTORY = 4096     # /clock (source, stamp) pairs kept to stamp a late input

    def __init__(self):
        self._pending: list[tuple[str, object, int]] = []
        self._clocks: deque = deque(maxlen=self.HISTORY)
        self.late = 0

    def add(self, key: str, item, source_ns: int) -> None:
        self._pending.append((key, item, int(source_ns)))

    def due(self, clock_source_ns: int, clock_stamp_ns: int = 0) -> list[tuple[str, object, int]]:
        """(key, item, original stamp [ns]) of the inputs published before this /clock."""
        if not self._clocks or clock_source_ns > self._clocks[-1][0]:
            self._clocks.append((clock_source_ns, clock_stamp_ns))
        sources = [c[0] for c in self._clocks]
        now = []
        for key, item, src in self._pending:
            if src <= clock_source_ns:
                i = bisect.bisect_left(sources, src)
                stamp = self._clocks[i][1] if i < len(sources) else clock_stamp_ns
                self.late += stamp != clock_stamp_ns
                now.append((key, item, stamp))
        self._pending = [p for p in self._pending if p[2] > clock_source_ns]
        return now

    def peek(self, key: str, clock_source_ns: int) -> list:
        """The items of ``key`` that :meth:`due` would hand over, without taking them."""
        return [item for k, item, src in self._pending if k == key and src <= clock_source_ns]

    def __len__(self) -> int:
        return len(self._pending)


def wind_ramp(w0_m_s: float, t0_ns: int, t1_ns: int, w1_m_s: float | None) -> Callable[[int], float]:
    """Wind [m/s] over (t0, t1] [ns] as a function of ROS time: linear from ``w0`` to the new sample ``w1``.

    Without a new sample (``w1`` None) or an interval (t1 <= t0) the wind is held at ``w0``.
    """
    if w1_m_s is None or t1_ns <= t0_ns:
        return lambda t_ns: w0_m_s
    slope = (w1_m_s - w0_m_s) / (t1_ns - t0_ns)
    return lambda t_ns: w0_m_s + slope * (t_ns - t0_ns)
