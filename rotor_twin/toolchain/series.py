"""What a toolchain file gives the twin: SI time series on integer-nanosecond times.

:class:`ToolchainSeries` holds the times of a file's rows (integer ns from its first row, the way
a bag and twin_node count time) and the channels the twin takes, each converted to SI and checked,
or None when the file does not have it.
"""
from dataclasses import dataclass

import numpy as np

from ..config import ConfigError

__all__ = ["SUFFIXES", "ToolchainSeries", "BTS_WIND_CHOICES", "times_ns_from_s"]

SUFFIXES = (".out", ".outb", ".bts")
"""OpenFAST text and binary outputs, TurbSim full-field binary."""

BTS_WIND_CHOICES = ("hub", "rotor")
"""Which wind a TurbSim file gives: the hub point, or the mean over the rotor disk."""


def times_ns_from_s(path, t_s):
    """Row times [s] as int64 ns from the first row; ConfigError unless finite and strictly increasing."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    if t.size < 2:
        raise ConfigError(f"{path}: needs at least 2 time rows, has {t.size}")
    bad = ~np.isfinite(t)
    if bad.any():
        raise ConfigError(f"{path}: time (row {int(np.argmax(bad)) + 1}) is not a finite number")
    ns = np.round((t - t[0]) * 1e9).astype(np.int64)
    back = np.flatnonzero(np.diff(ns) <= 0)
    if back.size:
        k = int(back[0]) + 1
        raise ConfigError(f"{path}: time is not increasing: row {k + 1} has {t[k]:g} s after {t[k - 1]:g} s "
                          f"(rows must be in strictly increasing time)")
    return ns


@dataclass(frozen=True, eq=False)
class ToolchainSeries:
    """Time series read from an OpenFAST output or a TurbSim file, in SI; every array has shape (n,).

    Attributes
    ----------
    source : str
        The file.
    kind : str
        ``openfast-text``, ``openfast-binary`` or ``turbsim``.
    times_ns : ndarray of int64
        Row times from the file's first row [ns], strictly increasing.
    t0_s : float
        The file's own time of its first row [s] (OpenFAST's TStart).
    shaft_speed_rad_s, wind_m_s, gen_torque_n_m, pitch_rad : ndarray or None
        ``RotSpeed`` [rad/s], ``Wind1VelX`` (or the TurbSim wind) [m/s], ``GenTq`` [N m] and
        ``BldPitch1`` [rad]; None where the file has no such channel.
    description : str
        The file's description line.
    """

    source: str
    kind: str
    times_ns: np.ndarray
    t0_s: float = 0.0
    shaft_speed_rad_s: np.ndarray | None = None
    wind_m_s: np.ndarray | None = None
    gen_torque_n_m: np.ndarray | None = None
    pitch_rad: np.ndarray | None = None
    description: str = ""

    @property
    def times_s(self):
        """Row times from the first row [s] (the ns times in seconds), shape (n,)."""
        return self.times_ns * 1e-9

    @property
    def duration_s(self):
        """Time from the first to the last row [s]."""
        return float(self.times_ns[-1]) * 1e-9

    def channels(self):
        """Names of the channels present, among shaft_speed, wind, gen_torque, pitch."""
        names = (("shaft_speed", self.shaft_speed_rad_s), ("wind", self.wind_m_s),
                 ("gen_torque", self.gen_torque_n_m), ("pitch", self.pitch_rad))
        return [k for k, v in names if v is not None]
