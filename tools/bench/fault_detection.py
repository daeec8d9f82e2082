"""Fault detection in turbulence (issue 17, Must-show "Faults"): delays, which test named it, false alarms.

For each wind (IEC 61400-1 NTM, Kaimal, the sweep's generator :func:`rotor_twin.sweep.wind.ntm_wind`)
a turbulent run of the driveline drives the truth (lumped mass 200 DOF at dt 0.5 ms on the
benchmark's 0.05 rpm table grid, the same :func:`rotor_twin.sim.measure.measure` that ``rotor-twin
simulate --sensors --faults`` runs), whose
sensor samples (accelerometers x, y at bearings 2 and 3, 1e-4 m/s^2) the estimator (cm 40, the
steady variant, ``settle_s`` of full update) filters as ``rotor-twin estimate`` does.  The samples
stay in memory (a 600 s bag would be 200 MB).  Cases:

- **faults**: per wind, a healthy run and the two faults from ``--fault-time`` (300 s), ramped over
  ``CaseSetup.fault_ramp_s`` (1 s: a truth that switches its tables at once spikes the NIS as no
  machine does): bearing 3 stiffness x 0.8 and excitation amplitude x 1.2; the detector
  (:mod:`rotor_twin.estimate.detect`) reports each alarm, its delay and the fault it names;
- **healthy**: ``--healthy-seeds`` runs per wind (seeds not used in tuning), e.g. 12 x 3 x 600 s
  = 6 h, reporting false alarms and the tail: the maximum over the run of each statistic against
  its threshold.

Each case's filter outputs that the detectors need (NIS at every step, the amplitude factor and its
std every :data:`DECIMATE` steps, the speed) are cached in ``--cache`` as ``.npz`` keyed by the
case, so the detectors can be re-run over the same data without simulating again.  Progress on
stderr; a Markdown table on stdout; JSON and PNGs in ``--out``.

Run (the full set takes hours on a loaded 2-core machine: nohup it)::

    python tools/bench/fault_detection.py --out /tmp/fdet/out --cache /tmp/fdet/cache
    python tools/bench/fault_detection.py --part healthy --healthy-seeds 101-112 --out ... --cache ...
"""
import argparse
import hashlib
import json
import pickle
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from rotor_twin.bench.estimator import TRUTH_GRID_STEP_RPM  # noqa: E402
from rotor_twin.config import load_model  # noqa: E402
from rotor_twin.config.faults import FaultSpec  # noqa: E402
from rotor_twin.driveline import simulate_driveline  # noqa: E402
from rotor_twin.driveline.scenario import WindSeries  # noqa: E402
from rotor_twin.estimate import KalmanEstimator, NoiseSettings, build_tables, plant_from_spec, speed_grid  # noqa: E402
from rotor_twin.estimate.detect import DetectorSettings, FaultDetector  # noqa: E402
from rotor_twin.estimate.residual import nis_speed_profile  # noqa: E402
from rotor_twin.reduction import build_reduced  # noqa: E402
from rotor_twin.sim.measure import measure  # noqa: E402
from rotor_twin.sweep.wind import ntm_wind  # noqa: E402
from rotor_twin.units import RAD_S_TO_RPM, RPM_TO_RAD_S  # noqa: E402

DECIMATE = 20
"""The amplitude factor, its std and the speed are kept every this many steps (10 ms at 0.5 ms)."""

FAULTS = {
    "healthy": (),
    "bearing_3_stiffness_x0.8": (("bearing_stiffness", "bearing_3", 0.8),),
    "excitation_amplitude_x1.2": (("excitation_amplitude", "excitation", 1.2),),
}
EXPECTED = {"healthy": None, "bearing_3_stiffness_x0.8": "model", "excitation_amplitude_x1.2": "excitation"}
CACHE_VERSION = 2
"""2: the truth on the benchmark's 0.05 rpm table grid, ramped faults, model_error 2e-4 (1: 0.25 rpm, steps)."""


@dataclass(frozen=True)
class CaseSetup:
    """What every case shares: model file, sensors, truth and twin, step, speed grid of the filter tables."""

    model: str = str(ROOT / "config" / "turbine_10mw.yaml")
    sensors: str = str(ROOT / "config" / "sensors_bearings_2_3.yaml")
    truth_method: str = "lumped"
    truth_dof: int = 200
    twin_method: str = "cm"
    twin_dof: int = 40
    dt_s: float = 5e-4
    settle_s: float = 5.0
    grid_lo_rpm: float = 4.0
    grid_hi_rpm: float = 11.0
    grid_step_rpm: float = 0.25
    turbulence_class: str = "A"
    truth_grid_step_rpm: float = TRUTH_GRID_STEP_RPM
    """The truth's table grid (the benchmark's: on 0.25 rpm its blending shows as model error in the NIS)."""
    fault_ramp_s: float = 1.0
    """Each fault develops linearly over this long from ``--fault-time`` [s] (0: a step)."""
    sets: tuple = ()
    """Model-file overrides (``--set`` pairs ``key=value``), e.g. a coarser mesh for a smoke test."""


def _initial_speed(spec, v):
    r = spec.driveline.rating
    return min(r.optimal_tsr * v, r.optimal_tsr * r.rated_wind_m_s) / spec.driveline.aero.radius_m


class Runner:
    """Builds the twin's tables once; :meth:`case` simulates (or loads) one case's filter outputs."""

    def __init__(self, setup: CaseSetup, cache_dir=None, log=print):
        from rotor_twin.cli_measure import load_sensors
        from rotor_twin.cli_sim import parse_sets
        self.setup, self.log = setup, log
        self.spec = load_model(setup.model, parse_sets(list(setup.sets)))
        self.sensors = load_sensors(setup.sensors, self.spec)
        self.cache = Path(cache_dir) if cache_dir else None
        self._tables = None

    def tables(self):
        """The twin's filter tables, built once (and kept in the cache: minutes to build on a loaded machine)."""
        if self._tables is None and self.cache is not None:
            text = json.dumps([CACHE_VERSION, asdict(self.setup), self.spec.sha256, asdict(NoiseSettings())])
            path = self.cache / f"tables_{hashlib.sha256(text.encode()).hexdigest()[:16]}.pkl"
            if path.exists():
                self._tables = pickle.loads(path.read_bytes())
            else:
                self._build_tables()
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(".tmp")
                tmp.write_bytes(pickle.dumps(self._tables))
                tmp.replace(path)
        elif self._tables is None:
            self._build_tables()
        return self._tables

    def _build_tables(self):
        if self._tables is None:
            s = self.setup
            t0 = time.perf_counter()
            model = build_reduced(self.spec, s.twin_method, s.twin_dof)
            plant = plant_from_spec(model, self.spec, self.sensors)
            grid = speed_grid(s.grid_lo_rpm * RPM_TO_RAD_S, s.grid_hi_rpm * RPM_TO_RAD_S,
                              s.grid_step_rpm * RPM_TO_RAD_S)
            self._tables = build_tables(plant, s.dt_s, grid, NoiseSettings())
            self.log(f"twin {s.twin_method} {s.twin_dof}: tables on {len(grid)} speeds in "
                     f"{time.perf_counter() - t0:.0f} s")

    def key(self, wind_m_s, seed, fault, duration_s, fault_time_s):
        setup = asdict(self.setup)
        if not setup["sets"]:
            del setup["sets"]                          # the key of the cases cached before the field existed
        text = json.dumps([CACHE_VERSION, setup, self.spec.sha256, float(wind_m_s), int(seed), fault,
                           float(duration_s), float(fault_time_s)])
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def case(self, wind_m_s, seed, fault, duration_s, fault_time_s, simulate=True):
        """None if not cached and not ``simulate``, else a dict of ``nis`` (K,) float32, ``alpha``,
        ``alpha_std``, ``omega`` every DECIMATE steps, ``dt_s`` and timings."""
        name = f"{fault}_v{wind_m_s:g}_s{seed}_{duration_s:g}s"
        path = None
        if self.cache is not None:
            path = self.cache / f"{name}_{self.key(wind_m_s, seed, fault, duration_s, fault_time_s)}.npz"
            if path.exists():
                with np.load(path) as z:
                    return {k: z[k] for k in z.files} | {"name": name, "cached": True}
        if not simulate:
            return None
        out = self._simulate(wind_m_s, seed, fault, duration_s, fault_time_s)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp.npz")
            np.savez(tmp, **out)
            tmp.replace(path)
        return out | {"name": name, "cached": False}

    def _simulate(self, wind_m_s, seed, fault, duration_s, fault_time_s):
        s, spec = self.setup, self.spec
        tb = self.tables()
        t0 = time.perf_counter()
        tw, u = ntm_wind(wind_m_s, duration_s, 0.05, seed, s.turbulence_class)
        wind = WindSeries(tw, u, 5.0)
        dl = simulate_driveline(spec, wind, s.dt_s, duration_s, initial_speed_rad_s=_initial_speed(spec, wind_m_s))
        om = np.asarray(dl.omega_rad_s)
        lo, hi = om.min() * RAD_S_TO_RPM, om.max() * RAD_S_TO_RPM
        if lo < s.grid_lo_rpm or hi > s.grid_hi_rpm:
            self.log(f"  warning: speed {lo:.2f}-{hi:.2f} rpm leaves the tables' {s.grid_lo_rpm}-{s.grid_hi_rpm} rpm")
        faults = tuple(FaultSpec(kind, target, fault_time_s, ramp_s=s.fault_ramp_s, factor=f)
                       for kind, target, f in FAULTS[fault])
        K = len(om)
        Y = np.full((K, len(self.sensors)), np.nan)
        step_ns = int(round(s.dt_s * 1e9))

        def consumer(chunk):
            for i, (ts, v, _) in enumerate(chunk.samples):
                Y[ts // step_ns, i] = v

        t1 = time.perf_counter()
        measure(spec, s.truth_method, s.truth_dof, dl, self.sensors, consumer,
                noise_seed=int(seed) * 1000 + int(round(wind_m_s * 10)), faults=faults, decimate=K,
                grid_step_rad_s=s.truth_grid_step_rpm * RPM_TO_RAD_S)
        t2 = time.perf_counter()
        est = KalmanEstimator(tb, "steady", om[0], dl.theta_rad[0], settle_steps=int(round(s.settle_s / s.dt_s)))
        nis = np.empty(K, dtype=np.float32)
        keep = np.arange(0, K, DECIMATE)
        alpha, astd = np.empty(len(keep)), np.empty(len(keep))
        chunk = 20000                                  # a multiple of DECIMATE
        for a in range(0, K, chunk):
            b = min(a + chunk, K)
            e = est.run(om[a:b], dl.theta_rad[a:b], Y[a:b])
            nis[a:b] = e.nis
            sel = slice(a // DECIMATE, (b - 1) // DECIMATE + 1)
            amp = e.amplitude_n[::DECIMATE, 0] / e.amplitude_factor[::DECIMATE, 0]
            alpha[sel] = e.amplitude_factor[::DECIMATE, 0]
            astd[sel] = e.amplitude_std_n[::DECIMATE, 0] / amp
        t3 = time.perf_counter()
        self.log(f"  {fault} {wind_m_s:g} m/s seed {seed}: speed {lo:.2f}-{hi:.2f} rpm, driveline {t1 - t0:.0f} s, "
                 f"truth {t2 - t1:.0f} s ({(t2 - t1) / K * 1e6:.0f} us/step), filter {t3 - t2:.0f} s")
        return {"nis": nis, "alpha": alpha, "alpha_std": astd, "omega": om[keep], "dt_s": np.float64(s.dt_s),
                "wind": np.interp(keep * s.dt_s, tw, u), "truth_s": np.float64(t2 - t1),
                "filter_s": np.float64(t3 - t2)}


def detect(case, settings: DetectorSettings, n_sensors=4):
    """Run the detector over a case's stored outputs: the detector after it (episodes, tails, baselines) and
    every alarm it named, unmerged."""
    dt = float(case["dt_s"])
    K = len(case["nis"])
    t_ns = np.round(np.arange(K) * dt * 1e9).astype(np.int64)
    det = FaultDetector(settings, n_sensors, 1.0 / dt, keep_window_ratios=True)
    named = det.run(t_ns, case["nis"], t_ns[::DECIMATE], case["alpha"], case["alpha_std"], nis_speeds(case))
    return det, named + det.flush()


def parse_seeds(text):
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def parser():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--part", choices=("faults", "healthy", "all"), default="all")
    p.add_argument("--winds", default="8,11,14", help="mean winds [m/s] (default 8,11,14)")
    p.add_argument("--fault-seeds", default="1", help="wind seeds of the fault runs (default 1)")
    p.add_argument("--faults", default=",".join(FAULTS),
                   help=f"cases of the fault part (default {','.join(FAULTS)}: the healthy one is the seed's own)")
    p.add_argument("--healthy-seeds", default="101-112", help="wind seeds of the healthy runs (default 101-112)")
    p.add_argument("--duration", type=float, default=600.0, help="each run [s] (default 600)")
    p.add_argument("--fault-time", type=float, default=300.0, help="fault onset [s] (default 300)")
    p.add_argument("--cache", default="", help="directory of cached case outputs")
    p.add_argument("--out", default="", help="directory for the JSON report and PNGs")
    p.add_argument("--simulate-only", action="store_true", help="fill the cache, run no detector")
    p.add_argument("--cached-only", action="store_true", help="judge the cached cases only, simulate none")
    p.add_argument("--speed-shape", action="store_true",
                   help="learn the NIS baseline's speed shape from the tuning seeds' healthy runs (default: a\n"
                        "constant baseline: on the 0.05 rpm truth grid the healthy NIS is flat in speed)")
    return p


def main(argv=None):
    return run(parser().parse_args(argv))


def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def profile(cases, settings: DetectorSettings, step_rpm=0.25):
    """The healthy NIS baseline shape over speed from tuning cases (after ``start_s``): (speeds [rad/s], shape)."""
    w, x = [], []
    for c in cases:
        k0 = int(round(settings.start_s / float(c["dt_s"])))
        w.append(nis_speeds(c)[k0:])
        x.append(np.asarray(c["nis"][k0:], dtype=float))
    speeds, mean, _ = nis_speed_profile(np.concatenate(w), np.concatenate(x), step_rpm * RPM_TO_RAD_S)
    return tuple(speeds.tolist()), tuple((mean / mean.mean()).tolist())


LADDER_PER_DAY = (3000.0, 1000.0, 300.0)
"""Budgets [1/day] at which the healthy runs are long enough to count each test's alarms (:func:`ladder`)."""


def rate_upper(n, days, confidence=0.95):
    """Upper confidence bound of a Poisson rate from ``n`` events in ``days`` [1/day]."""
    from scipy import stats
    return float(stats.chi2.ppf(confidence, 2 * (n + 1)) / 2.0 / days)


def ladder(cases, settings: DetectorSettings, budgets=LADDER_PER_DAY, n_sensors=4):
    """Each test alone on the healthy cases at budgets high enough to alarm: counted against the expected count.

    At the default budget a few hours of healthy data show no alarm whatever the truth, so they cannot
    tell a kept budget from one missed tenfold.  At budgets of hundreds a day the same data give tens
    of alarms per test: if the counts follow the budget there, the thresholds' law holds on this data
    (the NIS chi-square, the amplitude's learned scale), and the default threshold, further out in the
    same law, keeps its budget too.  Every test restarts after an alarm (no re-learning: no dead time).
    Returns rows of budget [1/day], test, alarms, expected.
    """
    from rotor_twin.estimate.residual import ResidualTest
    from rotor_twin.estimate.tracked import TrackedTest
    rows = []
    for b in budgets:
        s = replace(settings, alarms_per_day=float(b), warn_per_day=float(b))
        counts = {"window": 0, "cusum": 0, "amplitude": 0}
        days = {"window": 0.0, "cusum": 0.0, "amplitude": 0.0}
        for c in cases:
            dt = float(c["dt_s"])
            k0 = int(round(s.start_s / dt))
            t_ns = np.round(np.arange(len(c["nis"])) * dt * 1e9).astype(np.int64)
            res = ResidualTest(s.residual(n_sensors, 1.0 / dt))
            r = res.run(t_ns[k0:], c["nis"][k0:], nis_speeds(c)[k0:] if s.baseline_shape else None)
            for al in r.alarms:
                counts[al.kind] += 1
            judged = (len(c["nis"]) - k0) * dt - s.settle_s
            days["window"] += judged / 86400.0
            days["cusum"] += judged / 86400.0
            tr = TrackedTest(replace(s.tracked(1), relearn_after_alarm=False))
            j0 = -(-k0 // DECIMATE)
            counts["amplitude"] += len(tr.run(t_ns[::DECIMATE][j0:], c["alpha"][j0:], c["alpha_std"][j0:])[2])
            days["amplitude"] += ((len(c["nis"]) - k0) * dt - s.amplitude_settle_s) / 86400.0
        share = {"window": 0.5 * s.residual_share, "cusum": 0.5 * s.residual_share,
                 "amplitude": 1.0 - s.residual_share}
        for k in counts:
            rows.append({"budget_per_day": float(b), "test": k, "alarms": counts[k],
                         "expected": share[k] * float(b) * days[k]})
    return rows


def nis_speeds(case):
    """The speed at each NIS sample (the stored speed held over its DECIMATE steps) [rad/s]."""
    return np.repeat(case["omega"], DECIMATE)[:len(case["nis"])]


def run(a, setup=CaseSetup(), settings=None):
    """Simulate (or load) the cases, learn the NIS shape from the tuning seeds' healthy runs, judge every case."""
    settings = DetectorSettings() if settings is None else settings
    winds = [float(w) for w in a.winds.split(",")]
    runner = Runner(setup, a.cache or None, _log)
    jobs = []
    if a.part in ("faults", "all"):
        names = [f for f in a.faults.split(",") if f]
        bad = [f for f in names if f not in FAULTS]
        if bad:
            raise SystemExit(f"--faults: {', '.join(bad)} not one of {', '.join(FAULTS)}")
        jobs += [(w, sd, f) for w in winds for sd in parse_seeds(a.fault_seeds) for f in names]
    if a.part in ("healthy", "all"):
        jobs += [(w, sd, "healthy") for sd in parse_seeds(a.healthy_seeds) for w in winds]
    t_start = time.perf_counter()
    cases = []
    for i, (w, sd, f) in enumerate(jobs):
        _log(f"[{i + 1}/{len(jobs)}] {f} at {w:g} m/s, seed {sd} ({time.perf_counter() - t_start:.0f} s so far)")
        cases.append(runner.case(w, sd, f, a.duration, a.fault_time, simulate=not a.cached_only))
    jobs = [j for j, c in zip(jobs, cases) if c is not None]
    cases = [c for c in cases if c is not None]
    if a.simulate_only:
        return []
    if a.speed_shape and not settings.baseline_shape:
        tuning = [runner.case(w, sd, "healthy", a.duration, a.fault_time, simulate=not a.cached_only) for w in winds
                  for sd in parse_seeds(a.fault_seeds)]
        speeds, shape = profile([c for c in tuning if c is not None], settings)
        settings = replace(settings, baseline_shape_speeds_rad_s=speeds, baseline_shape=shape)
        _log(f"NIS baseline shape from {len(tuning)} tuning runs: {len(speeds)} speeds, "
             f"{speeds[0] * RAD_S_TO_RPM:.2f}-{speeds[-1] * RAD_S_TO_RPM:.2f} rpm, {min(shape):.3f}-{max(shape):.3f}")
    rows = []
    for (w, sd, f), case in zip(jobs, cases):
        rows.append(evaluate(case, settings, w, sd, f, a.fault_time, a.duration))
        _log(f"judged {case['name']}: {rows[-1]['false_alarms']} false alarms")
    det = FaultDetector(settings, len(runner.sensors), 1.0 / setup.dt_s)
    th = det.residual.thresholds
    healthy = [r for r in rows if r["fault"] == "healthy" and r["seed"] not in parse_seeds(a.fault_seeds)]
    summary = {"healthy_runs": len(healthy), "healthy_hours": sum(r["duration_s"] for r in healthy) / 3600.0,
               "false_alarms": sum(r["false_alarms"] for r in healthy),
               "tails": {k: max((r["tails"][k] for r in healthy), default=float("nan"))
                         for k in ("cusum", "window", "amplitude")},
               "thresholds": {"window_sum": th.window_error, "window_steps": det.residual.settings.window_steps,
                              "cusum": th.cusum_error, "amplitude_cusum": det.tracked[0].height}}
    days = summary["healthy_hours"] / 24.0
    if days > 0:
        summary["false_alarms_per_day_upper95"] = rate_upper(summary["false_alarms"], days)
    hc = [c for (w, sd, f), c in zip(jobs, cases) if f == "healthy" and sd not in parse_seeds(a.fault_seeds)]
    summary["ladder"] = ladder(hc, settings) if hc else []
    report = {"setup": asdict(setup), "settings": asdict(settings), "summary": summary, "rows": rows}
    print(table(rows))
    if summary["ladder"]:
        print("\n| budget [1/day] | test | alarms | expected |\n|---|---|---|---|")
        for r in summary["ladder"]:
            print(f"| {r['budget_per_day']:g} | {r['test']} | {r['alarms']} | {r['expected']:.1f} |")
    print(f"\nvalidation (seeds not used in tuning): {summary['healthy_runs']} healthy runs, "
          f"{summary['healthy_hours']:.2f} h, {summary['false_alarms']} false alarms; largest statistic over its "
          f"threshold: NIS CUSUM {summary['tails']['cusum']:.3f}, window {summary['tails']['window']:.3f}, "
          f"amplitude CUSUM {summary['tails']['amplitude']:.3f}"
          + (f"; false-alarm rate < {summary['false_alarms_per_day_upper95']:.3g} a day (95 %)" if days > 0 else ""))
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "fault_detection.json").write_text(json.dumps(report, indent=1))
        _log(f"wrote {out / 'fault_detection.json'}")
        for f in plots(report, cases, jobs, out, settings):
            _log(f"wrote {f}")
    return rows


def plots(report, cases, jobs, out, settings):
    """PNGs: the tail (each healthy run's maxima and the window statistic's survival against chi-square) and
    the fault timelines (NIS over its baseline, amplitude factor, alarms)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import stats
    files = []
    rows, th = report["rows"], report["summary"]["thresholds"]
    healthy = [r for r in rows if r["fault"] == "healthy"]
    if healthy:
        fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
        for k, mk in (("cusum", "o"), ("window", "s"), ("amplitude", "^")):
            ax[0].plot(range(len(healthy)), [r["tails"][k] for r in healthy], mk, label=k, alpha=0.8)
        ax[0].axhline(1.0, color="r", lw=1, label="alarm")
        ax[0].set_xlabel("healthy run")
        ax[0].set_ylabel("max over the run / threshold")
        ax[0].set_title("the tail: each statistic's maximum per run")
        ax[0].legend()
        r = np.sort(np.concatenate([x["window_ratios"] for x in healthy]))
        if len(r):
            dof = 4 * th["window_steps"]
            ax[1].semilogy(r, 1.0 - np.arange(len(r)) / len(r), ".", ms=3, label=f"{len(r)} healthy windows")
            x = np.linspace(min(r.min(), 0.97), 1.01, 200)
            ax[1].semilogy(x, stats.chi2.sf(x * th["window_sum"], dof), "k-", label=f"chi2({dof}) (consistent)")
            ax[1].axvline(1.0, color="r", lw=1, label="threshold")
            ax[1].set_xlabel("window sum of q / threshold")
            ax[1].set_ylabel("P(larger)")
            ax[1].set_title(f"{settings.window_s:g} s window NIS: survival (chi2: a known baseline)")
            ax[1].legend()
        fig.tight_layout()
        files.append(out / "fault_detection_tail.png")
        fig.savefig(files[-1], dpi=90)
        plt.close(fig)
    faulty = [(j, c, r) for j, c, r in zip(jobs, cases, rows) if r["fault"] != "healthy"]
    if faulty:
        fig, axs = plt.subplots(len(faulty), 2, figsize=(13, 2.2 * len(faulty)), squeeze=False)
        for i, ((w, _, f), c, r) in enumerate(faulty):
            dt = float(c["dt_s"])
            W = int(round(0.5 / dt))
            n = len(c["nis"]) // W
            t = (np.arange(n) + 0.5) * W * dt
            om = nis_speeds(c)[:n * W].reshape(n, W).mean(1)
            base = r["baselines"]["nis_mean"] * settings.residual(4, 1.0 / dt).shape_at(om)
            q = np.asarray(c["nis"][:n * W], dtype=float).reshape(n, W).mean(1) / base
            ax = axs[i, 0]
            ax.semilogy(t, q, lw=0.7)
            ax.set_ylabel("NIS / baseline")
            ax.set_title(f"{f}, {w:g} m/s: 0.5 s means", fontsize=9)
            ax2 = axs[i, 1]
            ta = np.arange(len(c["alpha"])) * DECIMATE * dt
            ax2.plot(ta, c["alpha"], lw=0.7)
            vis = (ta >= 250) & (ta <= 350)
            if np.any(vis):
                ax2.set_ylim(c["alpha"][vis].min() - 0.01, c["alpha"][vis].max() + 0.01)
            ax2.set_ylabel("amplitude factor")
            for al in r["alarms"][:50]:
                col = "C3" if al["cause"] == "model" else "C2"
                (ax if al["test"] == "residual" else ax2).axvline(al["t_s"], color=col, lw=0.6, alpha=0.6)
            for a_ in (ax, ax2):
                a_.set_xlim(250, 350)
        axs[-1, 0].set_xlabel("t [s] (red: named model change, green: named excitation)")
        fig.tight_layout()
        files.append(out / "fault_detection_faults.png")
        fig.savefig(files[-1], dpi=80)
        plt.close(fig)
    return files


def head(case, t_end_s):
    """The case's outputs before ``t_end_s`` [s]."""
    k = int(round(t_end_s / float(case["dt_s"])))
    return case | {"nis": case["nis"][:k], "alpha": case["alpha"][:(k + DECIMATE - 1) // DECIMATE],
                   "alpha_std": case["alpha_std"][:(k + DECIMATE - 1) // DECIMATE]}


def evaluate(case, settings, wind, seed, fault, fault_time_s, duration_s):
    """One table row: the first alarm at or after the onset, its delay and named cause; false alarms; the
    tails (each statistic's maximum over its threshold) of the healthy stretch (before the onset)."""
    onset = fault_time_s if fault != "healthy" else None
    res, named = detect(case, settings)
    healthy = res if onset is None else detect(head(case, onset), settings)[0]
    alarms = [{"t_s": al.t_ns * 1e-9, "onset_s": al.onset_ns * 1e-9, "named_s": al.named_ns * 1e-9, "test": al.test,
               "kind": al.kind, "cause": al.cause, "source": al.source}
              for al in sorted(named, key=lambda a: a.named_ns)]
    false = [al for al in alarms if onset is None or al["t_s"] < onset]
    after = [al for al in alarms if onset is not None and al["t_s"] >= onset]
    row = {"case": case["name"], "wind_m_s": wind, "seed": seed, "fault": fault, "duration_s": duration_s,
           "speed_rpm": [float(case["omega"].min() * RAD_S_TO_RPM), float(case["omega"].max() * RAD_S_TO_RPM)],
           "false_alarms": len(false), "alarms": alarms, "episodes": res.alarms.count, "tails": healthy.tails,
           "baselines": res.baselines, "window_ratios": healthy.window_ratios}
    if after:
        first = after[0]
        row.update(delay_s=first["t_s"] - onset, named_delay_s=first["named_s"] - onset, named=first["cause"],
                   test=f"{first['test']}.{first['kind']}",
                   correct=first["cause"] == EXPECTED[fault])
    elif onset is not None:
        row.update(delay_s=None, named=None, test=None, correct=False)
    return row


def table(rows):
    lines = ["| fault | wind [m/s] | seed | speed [rpm] | detected after [s] | named after [s] | named | by | "
             "false alarms | tail: NIS CUSUM / window / amplitude |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        d, t = r.get("delay_s"), r["tails"]
        det = "-" if d is None else f"{d:.2f}"
        nam = "-" if d is None else f"{r['named_delay_s']:.2f}"
        lo, hi = r["speed_rpm"]
        lines.append(f"| {r['fault']} | {r['wind_m_s']:g} | {r['seed']} | {lo:.2f}-{hi:.2f} | {det} | {nam} | "
                     f"{r.get('named') or '-'} | {r.get('test') or '-'} | {r['false_alarms']} | "
                     f"{t['cusum']:.2f} / {t['window']:.2f} / {t['amplitude']:.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
