"""Look-ahead runs: the twin's own model integrated over the horizon from a copy of its state.

From a :class:`~rotor_twin.twin.core.CoreSnapshot` (shaft state, excitation phase, driveline
state with its controllers' states) :class:`LookAhead` runs an ensemble of futures and says, per
bearing-force channel, how likely its warn limit is reached within the horizon, when, and how high
the force gets.  The physics is the twin's, on coarser steps:

- *plant mode*: the driveline kernel itself (:func:`~rotor_twin.sim.lookahead_kernel.plant_envelope_members`,
  the built-in controllers, or the external commands held at their last values) at
  ``driveline_step_s`` (10 ms: the speed within 0.05 rpm of the 0.5 ms run over the paper's
  start-up); each member with its own wind future, drawn from the IEC Kaimal model conditioned on
  the wind now (:func:`~rotor_twin.driveline.turbulence.kaimal_futures`), about the mean and
  with the turbulence :class:`WindStats` estimates from the wind input;
- *follow mode*: one member along a documented speed predictor: a ``speed_plan`` when one is
  given (times [s] from now and speeds [rad/s], linear in between, held after its end), else the
  speed trend extrapolated linearly (clamped to [0, the table's top speed]);
- the shaft as complex envelopes (:mod:`rotor_twin.sim.envelope`) at ``step_s`` (50 ms), exact
  for a speed held over a step, so a resonance builds up as fast as its damping allows, and a
  sweep through it too fast for the response to build up does not reach the steady amplitude.

Accuracy against the full-resolution twin (0.5 ms kernel along the same speed, paper scenario,
30 s from 15, 21, 25, 40, 60 and 70 s): the largest force over each 1 s window within 0.1-3.3 % of
the full run's largest force (``test/test_lookahead.py`` checks 5 %); one 30 s member costs
about 1 ms (envelope 0.6 ms, driveline 0.4 ms), against 15-20 ms for the full resolution.

Every number is deterministic: a run's wind futures are drawn from ``seed`` and the snapshot's
time, so an offline run and a lock-step replay of it give the same forecasts.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..driveline.turbulence import kaimal_futures, ntm_sigma_m_s
from ..monitor.levels import OK, WARN
from ..sim.envelope import EnvelopeTables, envelope_steps
from ..sim.lookahead_kernel import plant_envelope_members
from .core import CoreSnapshot

__all__ = ["LookAheadSettings", "ForecastInputs", "LookAheadResult", "WindStats", "LookAhead"]


@dataclass(frozen=True)
class LookAheadSettings:
    """How the look-ahead runs.

    Attributes
    ----------
    horizon_s : float
        How far ahead [s].
    members : int
        Wind futures per run (plant mode; follow mode runs one).
    step_s : float
        Envelope step [s] (a whole number of driveline steps).
    driveline_step_s : float
        Driveline step of the look-ahead [s].
    probability_threshold : float
        A channel is forecast (WARN) when its probability of exceedance is at or above this [-].
    seed : int
        Seed of the wind futures (with the snapshot's time).
    wind_window_s : float
        Window of the wind's mean and turbulence estimate [s] (the IEC 10 minutes).
    prior_samples : int
        Weight of the IEC prior (``turbulence_class`` NTM at the measured mean) in the turbulence
        estimate, in wind samples: it dominates the first minute, the measured wind then.
    turbulence_class : str
        The prior's IEC class.
    wind_sample_s : float
        Spacing of the wind futures' samples, each held over its interval [s] (a whole number of
        envelope steps; the rotor's 5 s filter passes nothing of the turbulence above 1 Hz).
    """

    horizon_s: float = 30.0
    members: int = 16
    step_s: float = 0.05
    driveline_step_s: float = 0.01
    probability_threshold: float = 0.5
    seed: int = 0
    wind_window_s: float = 600.0
    prior_samples: int = 60
    turbulence_class: str = "A"
    wind_sample_s: float = 0.25

    def __post_init__(self):
        if not (math.isfinite(self.horizon_s) and 0.0 < self.horizon_s <= 600.0):
            raise ValueError(f"horizon_s: {self.horizon_s} s must lie in (0, 600]")
        if not 1 <= int(self.members) <= 1024:
            raise ValueError(f"members: {self.members} must lie in [1, 1024]")
        ratio = self.step_s / self.driveline_step_s if self.driveline_step_s > 0 else 0.0
        if not (self.driveline_step_s > 0 and self.step_s > 0 and abs(ratio - round(ratio)) < 1e-9 and ratio >= 1):
            raise ValueError(f"step_s: {self.step_s} s must be a whole multiple (>= 1) of driveline_step_s "
                             f"{self.driveline_step_s} s")
        if not 0.0 < self.probability_threshold <= 1.0:
            raise ValueError(f"probability_threshold: {self.probability_threshold} must lie in (0, 1]")

    @property
    def n_steps(self):
        """Envelope steps over the horizon."""
        return int(math.ceil(self.horizon_s / self.step_s - 1e-9))

    @property
    def wind_hold_steps(self):
        """Envelope steps each wind sample is held."""
        return max(int(round(self.wind_sample_s / self.step_s)), 1)

    @property
    def substeps(self):
        """Driveline steps per envelope step."""
        return int(round(self.step_s / self.driveline_step_s))


@dataclass(frozen=True)
class ForecastInputs:
    """The inputs held over a look-ahead, from the live loop.

    Attributes
    ----------
    wind_m_s : float
        Plant mode: the wind now [m/s] (the futures start here).
    torque_cmd_n_m, pitch_cmd_rad : float or None
        Plant mode: external commands held over the horizon [N m], [rad]; None: the built-in controller.
    speed_rate_rad_s2 : float
        Follow mode: the speed trend [rad/s^2] (NaN: none, the speed is held).
    speed_plan : tuple of (ndarray, ndarray) or None
        Follow mode: (times from now [s], speeds [rad/s]) a controller published; replaces the trend.
    wind_plan : tuple of (ndarray, ndarray) or None
        Plant mode: a wind forecast (times from now [s], wind [m/s]; e.g. a lidar's preview), linear
        in between, held after its end: every member follows it instead of a drawn future.
    """

    wind_m_s: float = 0.0
    torque_cmd_n_m: float | None = None
    pitch_cmd_rad: float | None = None
    speed_rate_rad_s2: float = math.nan
    speed_plan: tuple | None = None
    wind_plan: tuple | None = None


@dataclass(frozen=True, eq=False)
class LookAheadResult:
    """One look-ahead's forecast, per channel (shapes (m,)).

    Attributes
    ----------
    t_ns, t_s : int, float
        Time of the snapshot it started from [ns], [s since the epoch].
    p_exceed : ndarray
        Fraction of members whose envelope reaches the warn limit within (0, horizon] [-].
    tte_median_s, tte_q25_s, tte_q75_s : ndarray
        Time to the first exceedance over the members that reach it: median and quartiles [s]
        (NaN where none does).
    expected_peak_n : ndarray
        Mean over the members of the largest envelope over the horizon [N].
    already_above : ndarray of bool
        The envelope is at or above the limit at the start.
    level : int
        WARN when a channel's probability is at or above the threshold, else OK.
    message : str
        One line naming the channel, its probability, time and peak.
    members : int
    wind_mean_m_s, wind_sigma_m_s : float
        The wind statistics the futures were drawn with (NaN in follow mode).
    speed_rad_s : ndarray, shape (members, K)
        Each member's mean speed over each envelope step [rad/s].
    """

    t_ns: int
    t_s: float
    p_exceed: np.ndarray
    tte_median_s: np.ndarray
    tte_q25_s: np.ndarray
    tte_q75_s: np.ndarray
    expected_peak_n: np.ndarray
    already_above: np.ndarray
    level: int
    message: str
    members: int
    wind_mean_m_s: float
    wind_sigma_m_s: float
    speed_rad_s: np.ndarray

    def values(self, channel_names):
        """The /diagnostics key-value pairs (strings)."""
        out = {"members": str(self.members), "wind_mean_m_s": f"{self.wind_mean_m_s:.3g}",
               "wind_sigma_m_s": f"{self.wind_sigma_m_s:.3g}"}
        for c, name in enumerate(channel_names):
            out[f"{name}.p_exceed"] = f"{self.p_exceed[c]:.3f}"
            out[f"{name}.time_to_exceed_s"] = f"{self.tte_median_s[c]:.3g}"
            out[f"{name}.expected_peak_n"] = f"{self.expected_peak_n[c]:.6g}"
        return out


class WindStats:
    """Mean and turbulence of the wind input over a sliding window, with an IEC prior.

    sigma^2 = (n s^2 + n0 sigma_NTM(mean)^2) / (n + n0): the sample variance s^2 of the n samples
    in the window, and the NTM value of ``turbulence_class`` at the window's mean weighted as
    ``prior_samples`` = n0 samples.  Samples come at the forecast period (1 s: 600 in 10 minutes).
    """

    def __init__(self, window_s, prior_samples, turbulence_class):
        self.window_s, self.n0, self.cls = float(window_s), int(prior_samples), turbulence_class
        ntm_sigma_m_s(10.0, turbulence_class)                   # a bad class: one line now
        self._t, self._v = [], []

    def add(self, t_s, wind_m_s):
        if not math.isfinite(wind_m_s):
            return
        if self._t and t_s < self._t[-1]:
            self._t, self._v = [], []
        self._t.append(float(t_s))
        self._v.append(float(wind_m_s))
        k = 0
        while self._t[k] <= t_s - self.window_s:
            k += 1
        if k:
            del self._t[:k], self._v[:k]

    def estimate(self):
        """(mean, sigma) [m/s]; (0, 0) before any sample."""
        if not self._v:
            return 0.0, 0.0
        v = np.asarray(self._v)
        mean = float(v.mean())
        n = v.size
        prior = ntm_sigma_m_s(max(mean, 0.0), self.cls) ** 2
        var = (n * float(v.var()) + self.n0 * prior) / (n + self.n0)
        return mean, math.sqrt(var)


class LookAhead:
    """The ensemble look-ahead of one twin (synchronous; :class:`~rotor_twin.twin.lookahead_worker.
    LookAheadWorker` runs it off the tick path).

    Parameters
    ----------
    tables : EnvelopeTables
        The shaft model's envelope tables (:func:`~rotor_twin.sim.envelope.build_envelope_tables`).
    warn_n : array_like, shape (m,)
        Warn limit per channel [N].
    channel_names : sequence of str
    settings : LookAheadSettings
    driveline_params : DrivelineParams or None
        Plant mode: the twin's driveline (None: follow mode).
    max_speed_rad_s : float
        Follow mode: predicted speeds are clamped to [0, this].
    """

    def __init__(self, tables: EnvelopeTables, warn_n, channel_names, settings: LookAheadSettings,
                 driveline_params=None, max_speed_rad_s=math.inf):
        self.tables, self.settings = tables, settings
        self.warn_n = np.ascontiguousarray(np.broadcast_to(np.asarray(warn_n, dtype=float), (tables.m,)))
        self.names = tuple(channel_names)
        if len(self.names) != tables.m:
            raise ValueError(f"channel_names: {len(self.names)} names for {tables.m} channels")
        self.params = driveline_params
        self.max_speed_rad_s = float(max_speed_rad_s)
        self.wind = WindStats(settings.wind_window_s, settings.prior_samples, settings.turbulence_class)
        self.decay = tables.decay(settings.step_s)
        self.runs = 0

    @property
    def plant(self):
        return self.params is not None

    def observe(self, t_s, inputs: ForecastInputs):
        """Feed the wind statistics (call once per forecast period, also when a run is skipped)."""
        if self.plant:
            self.wind.add(t_s, inputs.wind_m_s)

    def run(self, snap: CoreSnapshot, inputs: ForecastInputs, env_out=None, wind=None) -> LookAheadResult:
        """One look-ahead from ``snap`` with ``inputs`` held; ``env_out`` (members, K, m), optional,
        receives every envelope [N]; ``wind`` (mean, sigma) [m/s]: the wind statistics to draw with
        (default: :class:`WindStats`' estimate now; a worker thread is handed the estimate of the
        offer's instant, so it never reads the statistics while the tick path feeds them)."""
        s, tab = self.settings, self.tables
        K, m = s.n_steps, tab.m
        c0, g0 = tab.start(snap.x, snap.phase_rad, snap.omega_rad_s)
        keep = np.zeros((0, 0, m)) if env_out is None else env_out
        if self.plant:
            if snap.driveline_state is None:
                raise ValueError("snapshot: plant-mode look-ahead needs the driveline state")
            mean, sigma = self.wind.estimate() if wind is None else wind
            rng = np.random.default_rng([int(s.seed), int(snap.t_ns) & 0x7FFFFFFFFFFFFFFF])
            hold = s.wind_hold_steps
            n_w = -(-K // hold)
            if inputs.wind_plan is not None:
                t, w = (np.asarray(a, dtype=float) for a in inputs.wind_plan)
                winds = np.tile(np.interp(np.arange(n_w) * hold * s.step_s, t, w), (s.members, 1))
            else:
                winds = np.ascontiguousarray(kaimal_futures(inputs.wind_m_s, mean, sigma, n_w, hold * s.step_s,
                                                            s.members, rng))
            n = s.members
            first_k = np.empty((n, m), dtype=np.int64)
            peak = np.empty((n, m))
            speed = np.empty((n, K))
            g, b = inputs.torque_cmd_n_m, inputs.pitch_cmd_rad
            plant_envelope_members(np.ascontiguousarray(snap.driveline_state), winds, hold, s.driveline_step_s,
                                   s.substeps, self.params.p, self.params.tables, g is not None,
                                   0.0 if g is None else float(g), b is not None, 0.0 if b is None else float(b), c0,
                                   g0, tab.lam, self.decay, tab.V, tab.Vinv, tab.b, tab.CV, tab.d, tab.pole_multiples,
                                   tab.amp_coef, tab.grid_start_rad_s, tab.grid_step_rad_s, s.step_s, self.warn_n,
                                   first_k, peak, speed, keep)
        else:
            mean = sigma = math.nan
            speed = self.predict_speed(snap.omega_rad_s, inputs)[None, :]
            env = np.empty((K, m)) if env_out is None else env_out[0]
            envelope_steps(c0, g0, tab.lam, self.decay, tab.V, tab.Vinv, tab.b, tab.CV, tab.d, tab.pole_multiples,
                           tab.amp_coef, tab.grid_start_rad_s, tab.grid_step_rad_s, s.step_s, speed[0],
                           speed[0] * s.step_s, env)
            over = env >= self.warn_n
            first_k = np.where(over.any(axis=0), over.argmax(axis=0), -1)[None, :]
            peak = env.max(axis=0)[None, :]
        self.runs += 1
        return self._result(snap, c0, g0, first_k, peak, speed, mean, sigma)

    def predict_speed(self, omega_rad_s, inputs: ForecastInputs):
        """Follow mode: the mean speed over each envelope step [rad/s], shape (K,) (see the module docstring)."""
        s = self.settings
        tau = (np.arange(s.n_steps) + 0.5) * s.step_s
        if inputs.speed_plan is not None:
            t, w = (np.asarray(a, dtype=float) for a in inputs.speed_plan)
            w = np.interp(tau, t, w)
        elif math.isfinite(inputs.speed_rate_rad_s2):
            w = omega_rad_s + inputs.speed_rate_rad_s2 * tau
        else:
            w = np.full(tau.shape, float(omega_rad_s))
        return np.clip(w, 0.0, self.max_speed_rad_s)

    def _result(self, snap, c0, g0, first_k, peak, speed, mean, sigma):
        s, tab = self.settings, self.tables
        w0 = np.zeros(tab.m)
        for src in range(c0.shape[0]):
            w0 += np.abs(tab.CV[g0] @ c0[src] + tab.d[g0, src] * (tab.amp_coef[src, 0]
                                                                     + tab.amp_coef[src, 1] * snap.omega_rad_s ** 2))
        above = w0 >= self.warn_n
        hit = first_k >= 0
        p = hit.mean(axis=0)
        t_hit = np.where(hit, (first_k + 1) * s.step_s, np.nan)
        with np.errstate(all="ignore"):
            q25, med, q75 = (np.array([np.nanquantile(t_hit[:, c], q) if hit[:, c].any() else np.nan
                                       for c in range(tab.m)]) for q in (0.25, 0.5, 0.75))
        exp_peak = peak.mean(axis=0)
        fire = (p >= s.probability_threshold) & ~above
        if fire.any():
            c = int(np.nanargmin(np.where(fire, med, np.inf)))
            msg = (f"{self.names[c]} forecast to exceed {self.warn_n[c] / 1e3:.1f} kN with probability {p[c]:.2f} "
                   f"in {med[c]:.1f} s ({q25[c]:.1f}-{q75[c]:.1f} s), peak {exp_peak[c] / 1e3:.1f} kN expected")
            if fire.sum() > 1:
                msg += f" (and {int(fire.sum()) - 1} more)"
        else:
            c = int(np.argmax(np.where(above, -1.0, p)))
            msg = (f"no exceedance forecast within {s.horizon_s:g} s (highest probability {p[c]:.2f}: "
                   f"{self.names[c]}, peak {exp_peak[c] / 1e3:.1f} kN expected)")
        if above.any():
            msg += f"; already at or above warn: {', '.join(n for n, a in zip(self.names, above) if a)}"
        return LookAheadResult(int(snap.t_ns), float(snap.t_s), p, med, q25, q75, exp_peak, above,
                               WARN if fire.any() else OK, msg, int(first_k.shape[0]), mean, sigma, speed)
