"""Wind input: a piecewise-linear wind time series and the first-order filter the rotor sees.

:class:`WindSeries` is what every wind source produces: a YAML scenario
(:meth:`WindSeries.from_scenario`), a CSV (:meth:`WindSeries.from_csv`), or any function returning
(t, V) arrays, e.g. a recorded MCAP topic: ``WindSeries(t, v, filter_time_constant_s=5.0)``.
"""
from dataclasses import dataclass

import numpy as np

from ..config.scenario import ScenarioSpec, load_scenario, read_wind_csv
from .filters import lowpass_series

__all__ = ["WindSeries", "load_wind_scenario"]


@dataclass(frozen=True, eq=False)
class WindSeries:
    """Raw wind V(t), linear between samples and held constant outside them.

    Parameters
    ----------
    times_s : array_like, shape (n,)
        Strictly increasing, finite sample times [s] (n >= 1).
    wind_m_s : array_like, shape (n,)
        Finite wind speeds >= 0 [m/s].
    filter_time_constant_s : float
        The rotor sees V through 1/(tau s + 1) [s]; 0 for none.

    The arrays are stored as read-only float64 copies.
    """

    times_s: np.ndarray
    wind_m_s: np.ndarray
    filter_time_constant_s: float = 0.0

    def __post_init__(self):
        t = np.array(self.times_s, dtype=float).reshape(-1)
        v = np.array(self.wind_m_s, dtype=float).reshape(-1)
        if t.size == 0 or t.shape != v.shape:
            raise ValueError(f"times_s and wind_m_s need the same non-zero length, got {t.size} and {v.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError("times_s and wind_m_s must be finite")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError("times_s must be strictly increasing")
        if np.any(v < 0.0):
            raise ValueError("wind_m_s must be >= 0")
        tau = float(self.filter_time_constant_s)
        if not (np.isfinite(tau) and tau >= 0.0):
            raise ValueError(f"filter_time_constant_s must be finite and >= 0, got {tau!r}")
        t.flags.writeable = False
        v.flags.writeable = False
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "wind_m_s", v)
        object.__setattr__(self, "filter_time_constant_s", tau)

    @classmethod
    def from_scenario(cls, spec: ScenarioSpec):
        """The wind of a :class:`~rotor_twin.config.scenario.ScenarioSpec`."""
        return cls(spec.times_s, spec.wind_m_s, spec.filter_time_constant_s)

    @classmethod
    def from_csv(cls, path, filter_time_constant_s=0.0):
        """Read a CSV with columns ``time_s``, ``wind_m_s`` (see :func:`~rotor_twin.config.scenario.read_wind_csv`)."""
        t, v = read_wind_csv(path)
        return cls(t, v, filter_time_constant_s)

    def at(self, t_s):
        """Raw wind [m/s] at time(s) ``t_s`` [s]: linear interpolation, constant outside the samples."""
        out = np.interp(np.asarray(t_s, dtype=float), self.times_s, self.wind_m_s)
        return float(out) if np.ndim(out) == 0 else out

    def sample_times(self, dt_s, t_end_s, t0_s=0.0):
        """The step times t_k = t0 + k dt, k = 0 .. round((t_end - t0) / dt) [s], shape (n,)."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        n = int(round((t_end_s - t0_s) / dt_s)) + 1
        if n < 1:
            raise ValueError(f"t_end_s ({t_end_s}) must not precede t0_s ({t0_s})")
        return t0_s + dt_s * np.arange(n)

    def sample(self, dt_s, t_end_s, t0_s=0.0, initial_filtered_m_s=None):
        """Raw and filtered wind on the step grid, exactly as the driveline plant filters it.

        Parameters
        ----------
        dt_s, t_end_s, t0_s : float
            Step, end and start time [s].
        initial_filtered_m_s : float, optional
            Filter state at t0 [m/s]; default V(t0) (settled).

        Returns
        -------
        t_s, raw_m_s, filtered_m_s : ndarray, shape (n,)
            filtered[k+1] = filtered[k] + (1 - exp(-dt/tau)) (raw[k] - filtered[k]).
        """
        t = self.sample_times(dt_s, t_end_s, t0_s)
        raw = np.ascontiguousarray(self.at(t), dtype=float).reshape(-1)
        y0 = raw[0] if initial_filtered_m_s is None else float(initial_filtered_m_s)
        return t, raw, lowpass_series(raw, float(dt_s), self.filter_time_constant_s, y0)


def load_wind_scenario(path):
    """Load a scenario YAML: returns (:class:`~rotor_twin.config.scenario.ScenarioSpec`, :class:`WindSeries`)."""
    spec = load_scenario(path)
    return spec, WindSeries.from_scenario(spec)
