"""``rotor-twin benchmark-estimator``: the estimator against a lumped-mass truth (issue 17, item 8).

What it does, per scenario (:data:`SCENARIOS`):

1. the driveline over the scenario's wind (``ramp``: the paper's Figure 4 ramp; ``turb8``,
   ``turb11``, ``turb14``: IEC 61400-1 NTM class A Kaimal turbulence at that mean wind from
   :func:`rotor_twin.sweep.wind.ntm_wind` with a fixed seed, the turbine started in its steady state
   at the mean wind as the sweep starts it; ``const``: the shaft held at 8.6 rpm, for the
   identification);
2. the truth (lumped mass, 200 DOF by default) along that speed, through
   :func:`rotor_twin.sim.measure.measure`, with accelerometers in x and y at every bearing (noise
   1e-4 m/s^2, 2 kHz, one seeded stream each) and the case's faults from t = 0: case ``A`` the
   excitation amplitude x 1.3 and phase + 45 deg; case ``B`` A plus every bearing's stiffness x 0.95
   and damping x 1.1 (the truth only);
3. per case and twin method (``cm`` 40 and ``sde`` 20 by default), the estimator
   (:func:`rotor_twin.estimate.offline.run_offline`: the nominal model, the sensors of the case:
   bearings 2 and 3 for A and B, bearings 1 and 4 for ``hard``, which reuses A's truth) and the
   open-loop twin (the same model with the model file's excitation and no samples);
4. scores from ``score_from_s`` on (:func:`score`).

The definitions the numbers use:

- **dynamic force**: each series minus its own mean over the scored window (the shaft model has
  no static load, so the means are small; a mean offset of the estimate is thereby not counted);
  ``nrmse`` = RMS(dyn estimate - dyn truth) / RMS(dyn truth) per bearing and axis;
- **DEL error**: DEL(estimate) / DEL(truth) - 1 over the scored window, rainflow with the Woehler
  exponent of the model file's ``fatigue`` section at its f_eq (:mod:`rotor_twin.fatigue`);
- **identification**: amplitude error (relative) and phase error [deg] of the identified source at
  the last step (:func:`rotor_twin.estimate.offline.source_errors`);
- **NIS**: the share of whole 10 s windows whose mean NIS lies in the two-sided 95 % chi-square
  band of 10 s x 2 kHz x m degrees of freedom (:func:`rotor_twin.estimate.window_nis_fraction`;
  about +-1 % of m for m = 4);
- **SNR**: RMS of each channel's noiseless reading over the scored window / its noise std.

Targets (:data:`TARGETS`, from the issue): the method ``cm``, case A, 3 % NRMSE and DEL at the
measured bearings, 10 % at the others; case B 8 % at the measured bearings; identification 2 % and
2 deg at the end of ``const``; NIS in band in >= 90 % of windows on the healthy cases (A, hard).
"""
import math
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from ..config import ConfigError
from ..config.faults import FaultSpec
from ..config.sensors import SensorSpec
from ..driveline import simulate_driveline
from ..driveline.scenario import WindSeries
from ..estimate import NoiseSettings, nis_bounds, plant_from_spec, window_nis_fraction
from ..estimate.offline import run_offline, source_errors
from ..fatigue.offline import run_fatigue_of_series
from ..reduction import build_reduced
from ..resources import config_path
from ..sim.io import load_wind_source
from ..sim.measure import measure
from ..sweep.wind import ntm_wind
from ..units import RPM_TO_RAD_S

__all__ = ["Scenario", "Case", "SCENARIOS", "CASES", "TARGETS", "SENSOR_NOISE_STD", "SAMPLE_RATE_HZ",
           "NIS_WINDOW_S", "bearing_accelerometers", "driveline_of", "truth_run", "score", "run_benchmark"]

SENSOR_NOISE_STD = 1e-4
"""Accelerometer noise, RMS [m/s^2] (a good seismic accelerometer over 1 kHz; issue 17)."""
SAMPLE_RATE_HZ = 2000.0
"""Sample rate of every sensor, and the truth's and the filter's step 1 / rate [Hz]."""
NIS_WINDOW_S = 10.0
"""Length of the NIS consistency windows [s]."""
WIND_SEED = 17
"""Seed of the turbulent winds (each mean wind its own stream, :func:`~rotor_twin.sweep.wind.ntm_wind`)."""
CONSTANT_RPM = 8.6
"""Speed of the ``const`` scenario [rpm] (the issue's identification case)."""
TRUTH_GRID_STEP_RPM = 0.05
"""Speed grid of the truth's one-step tables [rpm]: the kernel blends neighbouring tables linearly, and on the
default 0.25 rpm grid that blending alone shows in the filter's NIS (turb11, cm 40: mean NIS 4.33 of 4 against 4.01 on
0.05 rpm, with the filter's own grid at either); 8.6 rpm is a grid point of it."""
ZOOM_S = 0.25
"""Length of the zoomed force window kept for the plot [s]."""
SERIES_HZ = 100.0
"""Rate of the decimated series kept for the plots [Hz]."""


@dataclass(frozen=True)
class Scenario:
    """A speed history: ``kind`` "ramp" (the paper's), "turbulence" (``wind_m_s`` mean) or "constant"."""

    name: str
    kind: str
    wind_m_s: float = 0.0
    duration_s: float = 600.0


@dataclass(frozen=True)
class Case:
    """What differs from the nominal model in the truth (``truth``: A or B) and where the sensors are."""

    name: str
    truth: str
    sensor_bearings: tuple
    description: str


SCENARIOS = {
    "ramp": Scenario("ramp", "ramp", duration_s=100.0),
    "turb8": Scenario("turb8", "turbulence", 8.0),
    "turb11": Scenario("turb11", "turbulence", 11.0),
    "turb14": Scenario("turb14", "turbulence", 14.0),
    "const": Scenario("const", "constant", duration_s=60.0),
}
CASES = {
    "A": Case("A", "A", (1, 2), "excitation x1.3, +45 deg; sensors at bearings 2 and 3"),
    "B": Case("B", "B", (1, 2), "A + every bearing's stiffness x0.95, damping x1.1; sensors at bearings 2 and 3"),
    "hard": Case("hard", "A", (0, 3), "as A, sensors at bearings 1 and 4 only"),
}
TARGETS = {"method": "cm", "A_measured": 0.03, "A_unmeasured": 0.10, "B_measured": 0.08,
           "amplitude": 0.02, "phase_deg": 2.0, "nis_fraction": 0.90, "nis_cases": ("A", "hard")}


def _truth_faults(spec, truth):
    src = spec.excitation[0].name
    out = [FaultSpec("excitation_amplitude", src, 0.0, factor=1.3),
           FaultSpec("excitation_phase", src, 0.0, offset_rad=math.pi / 4)]
    if truth == "B":
        for b in spec.bearings:
            out += [FaultSpec("bearing_stiffness", b.name, 0.0, factor=0.95),
                    FaultSpec("bearing_damping", b.name, 0.0, factor=1.1)]
    return tuple(out)


def bearing_accelerometers(spec, noise_std=SENSOR_NOISE_STD, rate_hz=SAMPLE_RATE_HZ):
    """x and y accelerometers at every bearing, named ``<bearing>_ax`` / ``_ay`` (as in sensors_bearings_2_3.yaml)."""
    return tuple(SensorSpec(f"{b.name}_a{a}", float(b.z_m), a, "acceleration", noise_std, rate_hz)
                 for b in spec.bearings for a in ("x", "y"))


def _initial_speed_rad_s(spec, v_m_s):
    r = spec.driveline.rating
    return min(r.optimal_tsr * v_m_s, r.optimal_tsr * r.rated_wind_m_s) / spec.driveline.aero.radius_m


def driveline_of(spec, scenario: Scenario, dt_s, duration_s=None):
    """(t_s, omega_rad_s, theta_rad) of a scenario on steps of ``dt_s`` (a namespace :func:`measure` takes)."""
    if scenario.kind == "constant":
        t_end = scenario.duration_s if duration_s is None else duration_s
        n = int(round(t_end / dt_s)) + 1
        t = np.arange(n) * dt_s
        om = np.full(n, CONSTANT_RPM * RPM_TO_RAD_S)
        return SimpleNamespace(t_s=t, omega_rad_s=om, theta_rad=om * t)
    if scenario.kind == "ramp":
        wind, t_end = load_wind_source(str(config_path("scenarios/paper_ramp.yaml")))
        t_end = t_end if duration_s is None else min(duration_s, t_end)
        return simulate_driveline(spec, wind, dt_s, t_end)
    t_end = scenario.duration_s if duration_s is None else duration_s
    t_w, u = ntm_wind(scenario.wind_m_s, t_end, 0.05, WIND_SEED)
    wind = WindSeries(t_w, u, 5.0)
    w0 = _initial_speed_rad_s(spec, scenario.wind_m_s)
    return simulate_driveline(spec, wind, dt_s, t_end, initial_speed_rad_s=w0)


@dataclass
class TruthRun:
    """A truth run on the sample grid (one row a step of 1 / rate): K steps, m sensors, B bearings, S sources."""

    t_s: np.ndarray            # (K,)
    omega_rad_s: np.ndarray    # (K,)
    theta_rad: np.ndarray      # (K,)
    y: np.ndarray              # (K, m) samples with noise [m/s^2]
    y_clean: np.ndarray        # (K, m) noiseless readings
    forces_n: np.ndarray       # (K, 2 B) true bearing forces (b1 fx, b1 fy, ...) [N]
    excitation_n: np.ndarray   # (K, 2 S) true excitation forces [N]
    wall_s: float = 0.0


def truth_run(spec, dl, sensors, faults, method="lumped", dof=200, noise_seed=0, grid_step_rpm=TRUTH_GRID_STEP_RPM):
    """The truth model along ``dl`` with every sensor sampled at every step (rate = 1 / dt)."""
    t0 = time.perf_counter()
    chunks = []
    info = measure(spec, method, dof, dl, sensors, chunks.append, noise_seed=noise_seed, faults=faults,
                   grid_step_rad_s=grid_step_rpm * RPM_TO_RAD_S)
    if any(c != info["steps"] for c in info["samples"]):
        raise ConfigError("benchmark-estimator: every sensor must sample at every truth step (rate = 1 / dt)")
    y = np.column_stack([np.concatenate([c.samples[s][1] for c in chunks]) for s in range(len(sensors))])
    yc = np.column_stack([np.concatenate([c.samples[s][2] for c in chunks]) for s in range(len(sensors))])
    return TruthRun(np.asarray(dl.t_s, dtype=float), np.asarray(dl.omega_rad_s, dtype=float),
                    np.asarray(dl.theta_rad, dtype=float), y, yc, np.concatenate([c.forces_n for c in chunks]),
                    np.concatenate([c.excitation_n for c in chunks]), time.perf_counter() - t0)


def _dynamic_nrmse(est, true):
    e = est - est.mean(axis=0)
    t = true - true.mean(axis=0)
    den = np.sqrt(np.mean(t ** 2, axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, np.sqrt(np.mean((e - t) ** 2, axis=0)) / den, np.nan)


def _dels(spec, forces, duration_s):
    rows = run_fatigue_of_series(spec.fatigue, forces, duration_s)
    return np.array([[r["del_fx_n"], r["del_fy_n"]] for r in rows]).reshape(-1)


def _target(case, measured):
    key = f"{case}_{'measured' if measured else 'unmeasured'}"
    return TARGETS.get(key)


@dataclass
class Scored:
    """One (scenario, case, method) run: its table rows, summary and the series the plots use."""

    rows: list
    summary: dict
    series: dict = field(default_factory=dict)


def score(spec, truth: TruthRun, cols, run, plant, scenario, case: Case, method, dof, dt_s, score_from_s):
    """Table rows and summary of one estimate against its truth (``cols``: the case's sensor columns of it;
    the module docstring has the definitions)."""
    k0 = min(int(round(score_from_s / dt_s)), len(truth.t_s) - 1)
    est, ol = run.estimate, run.open_loop
    ft = truth.forces_n[k0:]
    dur = (len(ft) - 1) * dt_s
    ne, no = _dynamic_nrmse(est.forces_n[k0:], ft), _dynamic_nrmse(ol.forces_n[k0:], ft)
    dt_true = _dels(spec, ft, dur)
    de, do = _dels(spec, est.forces_n[k0:], dur) / dt_true - 1.0, _dels(spec, ol.forces_n[k0:], dur) / dt_true - 1.0
    measured = {spec.bearings[b].name for b in case.sensor_bearings}
    rows = []
    for j, lab in enumerate(plant.force_labels):
        bearing, axis = lab.rsplit(".", 1)
        meas = bearing in measured
        tgt = _target(case.name, meas) if method == TARGETS["method"] else None
        rows.append({"scenario": scenario.name, "case": case.name, "method": method, "dof": dof, "bearing": bearing,
                     "axis": axis[-1], "measured": meas, "nrmse": float(ne[j]), "nrmse_open_loop": float(no[j]),
                     "del_error": float(de[j]), "del_error_open_loop": float(do[j]), "del_true_n": float(dt_true[j]),
                     "rms_true_n": float(np.std(ft[:, j])), "target": tgt,
                     "meets": None if tgt is None else bool(ne[j] <= tgt and abs(de[j]) <= tgt)})
    m = len(plant.sensor_labels)
    w = max(int(round(NIS_WINDOW_S / dt_s)), 1)
    frac, means = window_nis_fraction(est.nis[k0:], w, m)
    lo, hi = nis_bounds(w, m)
    k = np.arange(k0, len(truth.t_s))
    src = source_errors(est, k, truth.excitation_n[k0:], truth.theta_rad[k0:], plant.orders)[0]
    snr = np.sqrt(np.mean(truth.y_clean[k0:, cols] ** 2, axis=0)) / plant.sensor_noise_std
    nis_target = method == TARGETS["method"] and case.name in TARGETS["nis_cases"]
    summary = {"scenario": scenario.name, "case": case.name, "method": method, "dof": dof,
               "steps": int(len(est.nis)), "scored_steps": int(len(ft)), "score_from_s": float(k0 * dt_s),
               "mean_nis": float(np.nanmean(est.nis[k0:])), "n_sensors": m, "nis_windows": int(len(means)),
               "nis_fraction": frac, "nis_band": [lo, hi],
               "nis_target": TARGETS["nis_fraction"] if nis_target else None,
               "amplitude_error": src["amplitude_error"], "phase_error_deg": math.degrees(src["phase_error_rad"]),
               "amplitude_std_rel": src["amplitude_std_rel"], "phase_std_deg": math.degrees(src["phase_std_rad"]),
               "snr": {lab: float(v) for lab, v in zip(plant.sensor_labels, snr)},
               "speed_rpm": [float(truth.omega_rad_s.min() / RPM_TO_RAD_S),
                             float(truth.omega_rad_s.max() / RPM_TO_RAD_S)]}
    series = _series(truth, run, plant, dt_s, k0)
    series.update({"nis_10s": means, "nis_10s_t_s": k0 * dt_s + (np.arange(len(means)) + 0.5) * w * dt_s,
                   "nis_band_10s": (lo, hi), "fraction": frac})
    return Scored(rows, summary, series)


def _series(truth, run, plant, dt_s, k0):
    """Decimated series for the plots, and a full-rate zoom of the forces in the middle of the scored window."""
    est, ol = run.estimate, run.open_loop
    d = max(int(round(1.0 / (SERIES_HZ * dt_s))), 1)
    ex = truth.excitation_n[::d, :2]
    p = plant.orders[0]
    th = truth.theta_rad[::d]
    phase_true = np.angle(np.exp(1j * (np.arctan2(ex[:, 1], ex[:, 0]) - p * th)))
    n = len(truth.t_s)
    z = max(int(round(ZOOM_S / dt_s)), 2)
    a = min(max(k0, (k0 + n) // 2 - z // 2), max(n - z, 0))
    zs = slice(a, a + z)
    w1 = max(int(round(1.0 / dt_s)), 1)
    nis1 = est.nis[: (n // w1) * w1].reshape(-1, w1).mean(axis=1)
    return {"t_s": truth.t_s[::d], "speed_rpm": truth.omega_rad_s[::d] / RPM_TO_RAD_S,
            "amplitude_n": est.amplitude_n[::d, 0], "amplitude_std_n": est.amplitude_std_n[::d, 0],
            "phase_rad": est.phase_rad[::d, 0], "phase_std_rad": est.phase_std_rad[::d, 0],
            "amplitude_true_n": np.hypot(ex[:, 0], ex[:, 1]), "phase_true_rad": phase_true,
            "zoom_t_s": truth.t_s[zs], "zoom_truth_n": truth.forces_n[zs], "zoom_estimate_n": est.forces_n[zs],
            "zoom_open_loop_n": ol.forces_n[zs], "zoom_std_n": est.force_std_n[zs],
            "force_labels": tuple(plant.force_labels), "nis_1s": nis1,
            "nis_1s_t_s": (np.arange(len(nis1)) + 0.5) * w1 * dt_s,
            "nis_band_1s": nis_bounds(w1, len(plant.sensor_labels)), "n_sensors": len(plant.sensor_labels)}


def _model(spec, method, dof, cache):
    if cache is None:
        return build_reduced(spec, method, dof)
    return cache.get_or_build(("model", spec.sha256, method, dof), lambda: build_reduced(spec, method, dof))


def run_benchmark(spec, scenarios=("ramp", "turb8", "turb11", "turb14", "const"), cases=("A", "B", "hard"),
                  methods=(("cm", 40), ("sde", 20)), truth=("lumped", 200), duration_s=None, noise_seed=0,
                  noise=None, score_from_s=10.0, settle_s=5.0, grid_step_rpm=0.25, cache=None, note=None):
    """Run the benchmark; returns ``{"rows", "runs", "series", "truth_runs", "wall_s"}``.

    Parameters
    ----------
    spec : ModelSpec
        The model file (truth and twins are built from it; the twins keep it nominal).
    scenarios, cases : sequences of names of :data:`SCENARIOS`, :data:`CASES`
    methods : sequence of (method, dof)
        The twins.
    truth : (method, dof)
        The truth model (``lumped`` or ``cb``: case B's bearing faults need bearing-independent coordinates).
    duration_s : float, optional
        Length of every scenario [s] (the ramp at most its 100 s); default each scenario's.
    noise : NoiseSettings, optional
    score_from_s, settle_s : float
        Scores from this time on [s]; the filter's first seconds with the full covariance update [s].
    cache : ModelCache, optional
        Where built twins are kept between runs.
    note : callable(str), optional
        Progress messages.
    """
    t_all = time.perf_counter()
    note = note or (lambda msg: None)
    noise = NoiseSettings() if noise is None else noise
    dt = 1.0 / SAMPLE_RATE_HZ
    sensors = bearing_accelerometers(spec)
    models = {}
    for method, dof in methods:
        t0 = time.perf_counter()
        models[(method, dof)] = _model(spec, method, dof, cache)
        note(f"twin {method} {dof}: {time.perf_counter() - t0:.1f} s")
    out = {"rows": [], "runs": [], "series": {}, "truth_runs": []}
    for name in scenarios:
        sc = SCENARIOS[name]
        dl = driveline_of(spec, sc, dt, duration_s)
        truths = {}
        for case_name in cases:
            case = CASES[case_name]
            if case.truth not in truths:
                note(f"{name}: truth {truth[0]} {truth[1]}, case {case.truth} ({dl.t_s[-1]:g} s) ...")
                truths[case.truth] = truth_run(spec, dl, sensors, _truth_faults(spec, case.truth), truth[0], truth[1],
                                               noise_seed)
                tr = truths[case.truth]
                out["truth_runs"].append({"scenario": name, "truth": case.truth, "steps": int(len(tr.t_s)),
                                          "wall_s": tr.wall_s})
            tr = truths[case.truth]
            names = tuple(spec.bearings[b].name + "_" for b in case.sensor_bearings)
            cols = [i for i, s in enumerate(sensors) if s.name.startswith(names)]
            for method, dof in methods:
                t0 = time.perf_counter()
                plant = plant_from_spec(models[(method, dof)], spec, [sensors[i] for i in cols])
                run = run_offline(plant, dt, tr.omega_rad_s, tr.theta_rad, tr.y[:, cols], noise,
                                  settle_steps=int(round(settle_s / dt)), grid_step_rad_s=grid_step_rpm * RPM_TO_RAD_S)
                sc_out = score(spec, tr, cols, run, plant, sc, case, method, dof, dt, score_from_s)
                sc_out.summary["wall_s"] = time.perf_counter() - t0
                out["rows"] += sc_out.rows
                out["runs"].append(sc_out.summary)
                out["series"][(name, case_name, method)] = sc_out.series
                s = sc_out.summary
                note(f"{name} {case_name} {method} {dof}: NRMSE {_span(sc_out.rows, 'nrmse')}, mean NIS "
                     f"{s['mean_nis']:.3f} of {s['n_sensors']}, {s['nis_fraction']:.0%} of windows in band, amplitude "
                     f"{s['amplitude_error']:+.2%}, phase {s['phase_error_deg']:+.2f} deg ({s['wall_s']:.1f} s)")
                del run
    out["wall_s"] = time.perf_counter() - t_all
    out["settings"] = {"truth": list(truth), "methods": [list(m) for m in methods], "dt_s": dt,
                       "noise_std": SENSOR_NOISE_STD, "score_from_s": score_from_s, "settle_s": settle_s,
                       "grid_step_rpm": grid_step_rpm, "truth_grid_step_rpm": TRUTH_GRID_STEP_RPM,
                       "noise_seed": noise_seed, "wind_seed": WIND_SEED,
                       "nis_window_s": NIS_WINDOW_S, "noise": {k: getattr(noise, k) for k in
                                                               noise.__dataclass_fields__}}
    return out


def _span(rows, key):
    v = [r[key] for r in rows]
    return f"{min(v):.2%}-{max(v):.2%}"

