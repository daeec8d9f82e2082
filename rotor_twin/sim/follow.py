"""Follow mode offline: the shaft driven by a recorded speed, held from sample to sample as twin_node does.

twin_node in follow mode holds the last ``/shaft_speed`` over its steps, and on sim time a sample
logged at t_i is taken from the first step at or after it: step k (from t0 + k dt) runs at the
sample i with the largest (t_i - t0) // dt <= k, in integer nanoseconds.  :class:`HeldSpeed` puts
a recorded speed on the step grid the same way, and the shaft angle is the running sum
theta_{k+1} = theta_k + Omega_k dt, as the twin's is.  So ``simulate`` on a recorded speed and a
lock-step replay of the same samples into twin_node integrate the same steps.

The other recorded channels (wind, generator torque, pitch) are carried along for the output rows
only, held the same way; nothing integrates them.
"""
from dataclasses import dataclass

import numpy as np

__all__ = ["HeldSpeed", "FollowChunk", "follow_chunks"]


@dataclass(frozen=True, eq=False)
class HeldSpeed:
    """A recorded shaft speed, held from each sample to the next.

    Parameters
    ----------
    times_ns : array_like of int, shape (n,)
        Strictly increasing sample times from the record's start [ns].
    speed_rad_s : array_like, shape (n,)
        Shaft speed >= 0 [rad/s].
    extras : dict, optional
        ``wind_m_s``, ``gen_torque_n_m``, ``pitch_rad``: arrays of shape (n,) carried to the output
        rows (missing ones are NaN there).
    """

    times_ns: np.ndarray
    speed_rad_s: np.ndarray
    extras: dict | None = None

    def __post_init__(self):
        t = np.asarray(self.times_ns, dtype=np.int64).reshape(-1)
        w = np.asarray(self.speed_rad_s, dtype=float).reshape(-1)
        if t.size == 0 or t.shape != w.shape:
            raise ValueError(f"times_ns and speed_rad_s need the same non-zero length, got {t.size} and {w.size}")
        if np.any(np.diff(t) <= 0):
            raise ValueError("times_ns must be strictly increasing")
        if not np.all(np.isfinite(w)) or np.any(w < 0.0):
            raise ValueError("speed_rad_s must be finite and >= 0")
        object.__setattr__(self, "times_ns", t)
        object.__setattr__(self, "speed_rad_s", w)
        object.__setattr__(self, "extras", {k: np.asarray(v, dtype=float) for k, v in (self.extras or {}).items()})

    @property
    def end_s(self):
        """Time of the last sample [s]."""
        return float(self.times_ns[-1]) * 1e-9

    def sample_index(self, dt_s, a, b, t0_s=0.0):
        """Index of the sample each step k in [a, b) runs at, shape (b - a,) (-1: before the first)."""
        dt_ns = int(round(dt_s * 1e9))
        first = (self.times_ns - int(round(t0_s * 1e9))) // dt_ns        # the first step each sample reaches
        return np.searchsorted(first, np.arange(a, b), side="right") - 1


@dataclass(frozen=True, eq=False)
class FollowChunk:
    """The rows of a follow-mode chunk, with the fields of a driveline run the writers read, shape (k,)."""

    t_s: np.ndarray
    omega_rad_s: np.ndarray
    theta_rad: np.ndarray
    pitch_rad: np.ndarray
    gen_torque_n_m: np.ndarray
    power_w: np.ndarray
    wind_m_s: np.ndarray


def follow_chunks(speed: HeldSpeed, dt_s, t0_s, n, length):
    """Yield (a, b, FollowChunk) for consecutive chunks [a, b) of n steps; the angle runs on across chunks."""
    theta = 0.0
    nan = np.full(length, np.nan)
    for a in range(0, n, length):
        b = min(a + length, n)
        i = speed.sample_index(dt_s, a, b, t0_s)
        held = i >= 0
        idx = np.maximum(i, 0)
        om = np.where(held, speed.speed_rad_s[idx], 0.0)
        th = np.empty(b - a)
        th[0] = theta
        np.cumsum(om[:-1] * dt_s, out=th[1:])
        th[1:] += theta
        theta = th[-1] + om[-1] * dt_s
        extra = {k: (np.where(held, speed.extras[k][idx], np.nan) if k in speed.extras else nan[:b - a].copy())
                 for k in ("pitch_rad", "gen_torque_n_m", "wind_m_s")}
        yield a, b, FollowChunk(t_s=t0_s + dt_s * np.arange(a, b), omega_rad_s=om, theta_rad=th,
                                power_w=nan[:b - a].copy(), **extra)
