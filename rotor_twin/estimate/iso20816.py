"""Band RMS of each accelerometer as ISO 20816-21 evaluates it, against zone limits; streaming.

ISO 20816-21:2025 (wind turbines) judges bearing-housing vibration by the RMS velocity in
10-1000 Hz and the RMS acceleration in 0.1-10 Hz, against the boundaries of zones A/B, B/C and C/D.
Here each accelerometer's samples [m/s^2] go through two IIR filters (second-order sections):

- **velocity**: a Butterworth band-pass of ``order`` per edge on [lo, hi] times the trapezoidal
  integrator (T/2)(1 + z^-1)/(1 - z^-1), one of the band-pass's zeros at z = 1 cancelling the
  integrator's pole (the filter is stable, and a DC offset of the sensor never reaches the
  velocity).  Both are the bilinear transform of analog filters, with the band edges prewarped, so
  at a frequency f the gain is, exactly,

      |H_v(f)| = |B(f_w)| (T/2) cot(pi f T),   f_w = tan(pi f T) / (pi T),

  |B(f_w)|^2 = 1 / (1 + ((f_w^2 - f_lo,w f_hi,w) / (f_w (f_hi,w - f_lo,w)))^(2 order)) the analog
  Butterworth band-pass (-3 dB at the edges).  The integrator reads 1/(2 pi f) times
  (pi f T) / tan(pi f T): within 1 % of it below fs / 18 (below 111 Hz at 2 kHz), low above;
  ISO 2954 instruments allow +-10 % in the band.  When ``hi`` is at or above the Nyquist frequency
  (a 2 kHz sensor and the 1000 Hz edge) the upper edge is dropped: the sensor's anti-alias filter
  ends the band.
- **acceleration**: the same band-pass on [0.1, 10] Hz, no integrator.

Each filter starts at the steady state of the first sample (no switch-on transient from a sensor's
DC offset or gravity).  The squared outputs are summed per block of ``block_s``; the RMS is over
the last ``window_s`` of whole blocks (the standard's 10 min by default).  Zones: A and B -> OK,
C -> WARN, D -> ERROR; STALE until the first window is full.
"""
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy import signal

from ._detect_kernels import sos_cascade
from .thresholds import ERROR, OK, STALE, WARN, Detection, check_positive

__all__ = ["ZoneLimits", "BandRmsSettings", "BandRms", "velocity_filter", "acceleration_filter", "zone_of", "STALE"]


@dataclass(frozen=True)
class ZoneLimits:
    """Zone boundaries A/B, B/C and C/D [m/s for velocity, m/s^2 for acceleration], 0 < ab <= bc <= cd."""
    ab: float
    bc: float
    cd: float

    def __post_init__(self):
        check_positive("ab", self.ab)
        if not (float(self.ab) <= float(self.bc) <= float(self.cd) and np.isfinite(float(self.cd))):
            raise ValueError(f"bc, cd: zone limits {self.ab}, {self.bc}, {self.cd} must be finite and non-decreasing")


def zone_of(rms, limits: ZoneLimits):
    """'A', 'B', 'C' or 'D' of an RMS value (a value at a boundary is in the upper zone)."""
    return "A" if rms < limits.ab else "B" if rms < limits.bc else "C" if rms < limits.cd else "D"


def _band(fs, lo, hi, order):
    """zpk of the digital Butterworth band-pass (high-pass when hi >= fs / 2)."""
    if hi >= 0.5 * fs:
        return signal.butter(order, lo, "highpass", fs=fs, output="zpk")
    return signal.butter(order, [lo, hi], "bandpass", fs=fs, output="zpk")


def velocity_filter(fs_hz, lo_hz=10.0, hi_hz=1000.0, order=4):
    """Second-order sections from acceleration [m/s^2] to band-limited velocity [m/s] (module docstring)."""
    z, p, k = _band(fs_hz, lo_hz, hi_hz, order)
    i = int(np.argmin(np.abs(z - 1.0)))
    z = np.append(np.delete(z, i), -1.0)             # the integrator's pole cancels a zero at z = 1
    return signal.zpk2sos(z, p, k * 0.5 / fs_hz)


def acceleration_filter(fs_hz, lo_hz=0.1, hi_hz=10.0, order=4):
    """Second-order sections of the acceleration band-pass [m/s^2 -> m/s^2]."""
    return signal.zpk2sos(*_band(fs_hz, lo_hz, hi_hz, order))


@dataclass(frozen=True)
class BandRmsSettings:
    """Settings of :class:`BandRms`.

    Attributes
    ----------
    sample_rate_hz : float
        Accelerometer sample rate [Hz], > 0 and above twice each band's lower edge.
    window_s, block_s : float
        RMS window and block [s], 0 < block_s <= window_s (the window holds whole blocks).
    velocity_band_hz, acceleration_band_hz : (float, float)
        Band edges [Hz], 0 < lo < hi.
    order : int
        Butterworth order per band edge, 1..8.
    velocity_zones, acceleration_zones : ZoneLimits or None
        Zone boundaries [m/s], [m/s^2]; None: reported without a level.
    """
    sample_rate_hz: float
    window_s: float = 600.0
    block_s: float = 1.0
    velocity_band_hz: tuple = (10.0, 1000.0)
    acceleration_band_hz: tuple = (0.1, 10.0)
    order: int = 4
    velocity_zones: ZoneLimits = None
    acceleration_zones: ZoneLimits = None

    def __post_init__(self):
        fs = check_positive("sample_rate_hz", self.sample_rate_hz)
        check_positive("window_s", self.window_s)
        check_positive("block_s", self.block_s, upper=float(self.window_s) * (1 + 1e-12))
        if round(self.block_s * fs) < 1:
            raise ValueError(f"block_s: {self.block_s} s holds no sample at {fs} Hz")
        for key in ("velocity_band_hz", "acceleration_band_hz"):
            band = getattr(self, key)
            try:
                lo, hi = (float(b) for b in band)
            except (TypeError, ValueError):
                raise ValueError(f"{key}: {band!r} must be two frequencies (lo, hi) in Hz") from None
            if not (0.0 < lo < hi and np.isfinite(hi) and lo < 0.5 * fs):
                raise ValueError(f"{key}: {band!r} must satisfy 0 < lo < hi, lo below the Nyquist {0.5 * fs} Hz")
        if not (isinstance(self.order, (int, np.integer)) and 1 <= self.order <= 8):
            raise ValueError(f"order: {self.order!r} must be an integer in [1, 8]")
        for key in ("velocity_zones", "acceleration_zones"):
            if getattr(self, key) is not None and not isinstance(getattr(self, key), ZoneLimits):
                raise ValueError(f"{key}: must be a ZoneLimits or None, got {getattr(self, key)!r}")


class BandRms:
    """Streaming band RMS of n accelerometers; :meth:`update` with any number of samples at a time.

    Parameters
    ----------
    settings : BandRmsSettings
    names : sequence of str
        One name per accelerometer (e.g. 'bearing_2.ax').
    """

    def __init__(self, settings: BandRmsSettings, names):
        self.settings = s = settings
        self.names = tuple(str(n) for n in names)
        if not self.names:
            raise ValueError("names: at least one accelerometer is needed")
        fs = float(s.sample_rate_hz)
        self.sos = {"velocity": np.ascontiguousarray(velocity_filter(fs, *s.velocity_band_hz, s.order)),
                    "acceleration": np.ascontiguousarray(acceleration_filter(fs, *s.acceleration_band_hz, s.order))}
        self.block_steps = int(round(s.block_s * fs))
        self.n_blocks = max(1, int(round(s.window_s / s.block_s)))
        self.reset()

    def reset(self):
        """Forget the filter states and the window."""
        n = len(self.names)
        self._zi = None
        self._acc = {q: np.zeros(n) for q in self.sos}
        self._n_in_block = 0
        self._blocks = {q: deque(maxlen=self.n_blocks) for q in self.sos}
        self.t_ns = None

    def update(self, t_ns, samples):
        """Filter samples (K, n) [m/s^2] (rows evenly spaced at the sample rate, the last at ``t_ns`` [ns])."""
        x = np.asarray(samples, dtype=float)
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != len(self.names):
            raise ValueError(f"samples: shape {np.shape(samples)}, expected (K, {len(self.names)})")
        if not np.all(np.isfinite(x)):
            raise ValueError("samples: NaN or inf (reject the batch before the band RMS)")
        if len(x) == 0:
            return
        if self._zi is None:
            self._zi = {q: np.ascontiguousarray(signal.sosfilt_zi(sos)[:, :, None] * x[0][None, None, :])
                        for q, sos in self.sos.items()}
        y = {}
        x = np.ascontiguousarray(x)
        for q, sos in self.sos.items():                   # scipy's sosfilt recursion, compiled, state kept
            y[q] = np.empty(x.shape, order="F")           # sosfilt's layout: the block sums below add alike
            sos_cascade(sos, x, self._zi[q], y[q])
        k, K, B = 0, len(x), self.block_steps
        while k < K:
            take = min(B - self._n_in_block, K - k)
            for q in self.sos:
                self._acc[q] += np.sum(y[q][k:k + take] ** 2, axis=0)
            self._n_in_block += take
            k += take
            if self._n_in_block == B:
                for q in self.sos:
                    self._blocks[q].append(self._acc[q].copy())
                    self._acc[q][:] = 0.0
                self._n_in_block = 0
        self.t_ns = int(t_ns)

    @property
    def full(self):
        """True once the window holds ``window_s`` of blocks."""
        return len(self._blocks["velocity"]) == self.n_blocks

    def rms(self, quantity):
        """RMS (n,) over the window's whole blocks of 'velocity' [m/s] or 'acceleration' [m/s^2]; NaN if none."""
        blocks = self._blocks[quantity]
        if not blocks:
            return np.full(len(self.names), np.nan)
        return np.sqrt(np.sum(blocks, axis=0) / (len(blocks) * self.block_steps))

    def status(self):
        """One Detection per accelerometer: the worse zone of velocity and acceleration."""
        s = self.settings
        v, a = self.rms("velocity"), self.rms("acceleration")
        out = []
        for i, name in enumerate(self.names):
            values = {"velocity_rms_m_s": f"{v[i]:.6g}", "acceleration_rms_m_s2": f"{a[i]:.6g}"}
            text = f"{name}: velocity {v[i] * 1e3:.3g} mm/s RMS, acceleration {a[i] * 1e3:.3g} mm/s^2 RMS"
            if not self.full:
                out.append(Detection(STALE, f"{text} (window filling: {len(self._blocks['velocity']) * s.block_s:.0f}"
                                     f" of {s.window_s:.0f} s)", values))
                continue
            level = OK
            for key, val, lim in (("velocity", v[i], s.velocity_zones), ("acceleration", a[i], s.acceleration_zones)):
                if lim is None:
                    continue
                zone = zone_of(val, lim)
                values[f"{key}_zone"] = zone
                level = max(level, {"A": OK, "B": OK, "C": WARN, "D": ERROR}[zone])
                text += f", {key} zone {zone}"
            out.append(Detection(level, text, values))
        return out
