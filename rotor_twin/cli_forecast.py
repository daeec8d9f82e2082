"""``rotor-twin forecast-score``: run scenarios through the twin (no ROS) and score its forecasts.

Each scenario runs the twin as twin_node does in plant mode (:class:`~rotor_twin.twin.core.TwinCore`
at 0.5 ms, output instants at 100 Hz, :class:`~rotor_twin.twin.health.TwinHealth` with the warn
limits and alarm delays as shipped, today's steady-state forecast at 10 Hz) with the look-ahead
ensemble (:class:`~rotor_twin.twin.lookahead.LookAhead`) every forecast period, synchronously, and
scores both forecasts against the alarm of the same run (:mod:`rotor_twin.monitor.scoring`).
The scenarios: the paper's wind (``config/scenarios/paper_ramp.yaml``, as ``rotor-twin demo``
replays it) and turbulent runs (IEC Kaimal, :func:`rotor_twin.sweep.wind.ntm_wind`) at mean winds
spread over ``--wind-m-s`` with the turbulence classes of ``--classes`` in turn, each a start-up
from rest.  Progress goes to stderr; ``--json`` prints everything on stdout.
"""
import json
import math
import sys
import time

import numpy as np

from .config import ConfigError, load_model

__all__ = ["register", "run_scenario", "scenarios"]

STEADY = "steady-state (today)"
LOOK = "look-ahead ensemble"


def scenarios(paper, turbulent, duration_s, wind_range, classes, seed0):
    """[(name, WindSeries, t_end_s)] of the runs asked for."""
    from .driveline import WindSeries, load_wind_scenario
    from .resources import config_path
    from .sweep.wind import ntm_wind
    out = []
    if paper:
        spec, wind = load_wind_scenario(config_path("scenarios/paper_ramp.yaml"))
        out.append(("paper", wind, float(spec.t_end_s)))
    lo, hi = wind_range
    for i in range(turbulent):
        v = lo if turbulent == 1 else lo + (hi - lo) * i / (turbulent - 1)
        cls = classes[i % len(classes)]
        t, w = ntm_wind(v, duration_s, 0.05, seed0 + i, turbulence_class=cls)
        out.append((f"turb_{v:.1f}ms_{cls}_s{seed0 + i}", WindSeries(t, w, 0.0), float(duration_s)))
    return out


def run_scenario(twin, tables, settings, la_settings, wind, t_end_s, oracle=False):
    """One run: the alarm's state at every output instant and both forecasts at their instants.

    ``oracle``: every member follows the scenario's own future wind (a wind plan): the look-ahead's
    physics alone, without the wind's uncertainty (a diagnostic).

    Returns a dict: ``t_s`` (T,), ``on`` (T, m) bool, ``steady_t_s`` (F1,), ``steady_p`` (F1, m) 0/1,
    ``look_t_s`` (F2,), ``look_p`` (F2, m), ``cost_s`` (F2,) per look-ahead, ``omega_rad_s`` (T,),
    ``envelope_n`` (T, m): the alarm's input.
    """
    from .monitor.levels import WARN
    from .twin.health import TwinHealth
    from .twin.lookahead import ForecastInputs, LookAhead
    core = twin.core
    health = TwinHealth(settings, twin.bearing_names, twin.forecast_speeds_rad_s, twin.forecast_amplitude_n)
    warn = health.alarm.settings.limits(len(health.channels))[0]
    la = LookAhead(tables, warn, health.channels, la_settings, core.params)
    tick_ns = settings.tick_period_ns
    every = max(1, int(round(settings.publish_rate_hz / settings.peaks_rate_hz)))
    period = max(1, int(round(1.0 / (tick_ns * 1e-9))))          # look-ahead each second
    n = int(round(t_end_s / (tick_ns * 1e-9)))
    core.anchor(0, 0.0, float(wind.at(0.0)))
    m = len(health.channels)
    on = np.zeros((n + 1, m), dtype=bool)
    env_rec = np.zeros((n + 1, m))
    omega = np.zeros(n + 1)
    st_t, st_p, lk_t, lk_p, cost = [], [], [], [], []
    H = la_settings.horizon_s
    for k in range(n + 1):
        t_ns = k * tick_ns
        if k:
            out = core.advance(t_ns, wind_m_s=(float(wind.at((t_ns - tick_ns) * 1e-9)), float(wind.at(t_ns * 1e-9))))
        else:
            out = core.advance(0, wind_m_s=float(wind.at(0.0)))
        due = k % every == 0
        env_rec[k] = health.after_tick(out, forecast=due)
        on[k] = health.alarm.levels >= WARN
        omega[k] = out.omega_rad_s
        if due and health.forecast_result is not None:
            tte = health.forecast_result.channel_time_to_exceed_s
            st_t.append(out.t_s)
            st_p.append(((tte >= 0.0) & (tte <= H)).astype(float))      # 0: already at the steady amplitude
        if k % period == 0:
            plan = None
            if oracle:
                tau = np.arange(0.0, H + 0.5, 0.25)
                plan = (tau, np.asarray(wind.at(out.t_s + tau), dtype=float))
            inp = ForecastInputs(wind_m_s=float(wind.at(out.t_s)), wind_plan=plan)
            la.observe(out.t_s, inp)
            c0 = time.perf_counter()
            r = la.run(core.snapshot(), inp)
            cost.append(time.perf_counter() - c0)
            lk_t.append(out.t_s)
            lk_p.append(np.where(r.already_above, 1.0, r.p_exceed))
    return {"t_s": np.arange(n + 1) * tick_ns * 1e-9, "on": on, "steady_t_s": np.array(st_t),
            "steady_p": np.array(st_p).reshape(-1, m), "look_t_s": np.array(lk_t), "look_p": np.array(lk_p),
            "cost_s": np.array(cost), "omega_rad_s": omega, "envelope_n": env_rec, "channels": health.channels}


def _plot(summaries, path, runs_note):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.8))
    a.plot([0, 1], [0, 1], color="0.6", lw=1, label="perfect reliability")
    a.fill_between([0, 1], [-0.1, 0.9], [0.1, 1.1], color="0.9", label="+-0.1")
    for (name, s), c, mk in zip(summaries.items(), ("C1", "C0"), ("s", "o")):
        rel = [r for r in s["reliability"] if r["count"] > 0]
        x = [r["mean_p"] for r in rel]
        y = [r["observed"] for r in rel]
        a.plot(x, y, marker=mk, color=c, label=f"{name}: Brier {s['brier']:.4f}")
        for r in rel:
            a.annotate(str(r["count"]), (r["mean_p"], r["observed"]), fontsize=7, color=c,
                       xytext=(3, -9 if c == "C1" else 4), textcoords="offset points")
        b.bar(np.arange(10) + (0.2 if c == "C0" else -0.2), [r["count"] for r in s["reliability"]], width=0.4,
              color=c, label=name)
    a.set(xlim=(0, 1), ylim=(0, 1), xlabel="forecast probability of exceedance within the horizon",
          ylabel="observed frequency", title="reliability diagram (numbers: pairs per bin)")
    a.legend(fontsize=8, loc="upper left")
    b.set_yscale("log")
    b.set_xticks(np.arange(10), [f"{i / 10:.1f}" for i in range(10)], fontsize=7)
    b.set(xlabel="probability bin (lower edge)", ylabel="forecast instants x channels", title="sharpness")
    b.legend(fontsize=8)
    fig.suptitle(f"exceedance forecasts scored against the alarm: {runs_note}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_forecast_score(args):
    from .monitor.scoring import combine, score_run
    from .resources import default_model_path
    from .sim.envelope import build_envelope_tables
    from .twin.build import build_twin
    from .twin.lookahead import LookAheadSettings
    from .twin.settings import TwinSettings
    from .units import RPM_TO_RAD_S
    if not 0 <= args.turbulent <= 1000:
        raise ConfigError(f"--turbulent: {args.turbulent} is outside the allowed range [0, 1000]")
    if not (math.isfinite(args.duration_s) and 10.0 <= args.duration_s <= 86400.0):
        raise ConfigError(f"--duration-s: {args.duration_s} s is outside the allowed range [10, 86400]")
    try:
        lo, hi = (float(v) for v in args.wind_m_s.split(":"))
        if not 0.5 <= lo <= hi <= 40.0:
            raise ValueError
    except ValueError:
        raise ConfigError(f"--wind-m-s: expected lo:hi with 0.5 <= lo <= hi <= 40 m/s, got {args.wind_m_s!r}") from None
    classes = [c.strip() for c in args.classes.split(",") if c.strip()]
    from .driveline.turbulence import TURBULENCE_I_REF
    if not classes or any(c not in TURBULENCE_I_REF for c in classes):
        raise ConfigError(f"--classes: expected a comma-separated list of {', '.join(TURBULENCE_I_REF)}, "
                          f"got {args.classes!r}")
    try:
        la_settings = LookAheadSettings(horizon_s=args.horizon_s, members=args.members,
                                        probability_threshold=args.threshold, seed=args.seed,
                                        driveline_step_s=args.driveline_step_s, wind_sample_s=args.wind_sample_s)
    except ValueError as exc:
        field, what = str(exc).split(":", 1)
        option = {"probability_threshold": "threshold"}.get(field, field).replace("_", "-")
        raise ConfigError(f"--{option}: {what.strip()}") from None
    spec = load_model(args.model or default_model_path())
    settings = TwinSettings(mode="plant", predict_horizon_s=args.horizon_s)
    runs = scenarios(not args.no_paper, args.turbulent, args.duration_s, (lo, hi), classes, args.scenario_seed)
    if not runs:
        raise ConfigError("--turbulent: 0 runs and --no-paper: nothing to score")
    print(f"forecast-score: building the twin ({settings.method})", file=sys.stderr)
    twin = build_twin(spec, settings)
    tables = build_envelope_tables(twin.model, settings.max_speed_rpm * RPM_TO_RAD_S)
    scores = {STEADY: [], LOOK: []}
    per_run, costs = [], []
    for i, (name, wind, t_end) in enumerate(runs):
        t0 = time.perf_counter()
        r = run_scenario(twin, tables, settings, la_settings, wind, t_end, oracle=args.oracle_wind)
        row = {"run": name, "duration_s": t_end, "wall_s": time.perf_counter() - t0,
               "look_aheads": int(r["look_t_s"].size), "output_instants": int(r["t_s"].size),
               "look_ahead_cost_ms_median": float(np.median(r["cost_s"]) * 1e3)}
        costs.extend(r["cost_s"].tolist())
        if args.save_runs:
            from pathlib import Path
            Path(args.save_runs).mkdir(parents=True, exist_ok=True)
            np.savez_compressed(Path(args.save_runs) / f"{name}.npz", **{k: np.asarray(v) for k, v in r.items()})
        for key, t, p in ((STEADY, r["steady_t_s"], r["steady_p"]), (LOOK, r["look_t_s"], r["look_p"])):
            sc = score_run(r["t_s"], r["on"], t, p, args.horizon_s, args.threshold, args.min_lead_s, name,
                           r["channels"])
            scores[key].append(sc)
            row[key] = {k: v for k, v in sc.summary().items() if k != "reliability"}
        per_run.append(row)
        lk = row[LOOK]
        print(f"forecast-score: [{i + 1}/{len(runs)}] {name}: {t_end:g} s in {row['wall_s']:.1f} s; "
              f"episodes {lk['episodes']}, look-ahead recall {lk['recall']:.2f} precision {lk['precision']:.2f}; "
              f"steady-state recall {row[STEADY]['recall']:.2f} precision {row[STEADY]['precision']:.2f}",
              file=sys.stderr)
    total = {k: combine(v) for k, v in scores.items()}
    summaries = {k: v.summary() for k, v in total.items()}
    out = {"model": str(spec.source), "horizon_s": args.horizon_s, "threshold": args.threshold,
           "min_lead_s": args.min_lead_s, "members": args.members, "seed": args.seed,
           "scenario_seeds": [args.scenario_seed, args.scenario_seed + args.turbulent - 1] if args.turbulent else [],
           "runs": per_run, "scores": summaries,
           "look_ahead_cost_ms": {"median": float(np.median(costs) * 1e3), "p90": float(np.quantile(costs, 0.9) * 1e3)},
           "missed": {k: v.missed for k, v in total.items()}, "false_alarms": {k: v.false for k, v in total.items()},
           "lead_times_s": {k: v.lead_times_s for k, v in total.items()}}
    if args.png:
        _plot(summaries, args.png, f"{len(runs)} run(s), horizon {args.horizon_s:g} s, threshold {args.threshold:g}")
        out["png"] = args.png
    if args.json:
        json.dump(out, sys.stdout, indent=1, default=float)
        sys.stdout.write("\n")
        return
    print(f"{len(runs)} run(s), horizon {args.horizon_s:g} s, warning at p >= {args.threshold:g}, "
          f"recall counts episodes forecast >= {args.min_lead_s:g} s ahead")
    print(f"{'forecast':<22} {'episodes':>8} {'recall':>7} {'lead_s':>7} {'warnings':>8} {'precision':>9} "
          f"{'false/h':>8} {'Brier':>8} {'rel.gap':>7}")
    for k, s in summaries.items():
        print(f"{k:<22} {s['episodes']:>8} {s['recall']:>7.3f} {s['median_lead_s']:>7.1f} {s['warnings']:>8} "
              f"{s['precision']:>9.3f} {s['false_alarms_per_h']:>8.2f} {s['brier']:>8.5f} "
              f"{s['reliability_max_gap']:>7.3f}")
    print(f"look-ahead cost: median {out['look_ahead_cost_ms']['median']:.1f} ms per run of {args.members} members")


def register(sub):
    """Add ``forecast-score`` to the rotor-twin parser."""
    from .twin.lookahead import LookAheadSettings
    p = sub.add_parser("forecast-score", help="run scenarios through the twin and score its exceedance forecasts "
                                              "(look-ahead ensemble against today's steady-state forecast)")
    p.add_argument("model", nargs="?", default=None, help="model file (default: the packaged 10 MW model)")
    p.add_argument("--no-paper", action="store_true", help="leave out the paper's wind scenario")
    p.add_argument("--turbulent", type=int, default=3, help="turbulent runs (default 3)")
    p.add_argument("--duration-s", type=float, default=600.0, help="length of each turbulent run [s] (default 600)")
    p.add_argument("--wind-m-s", default="6:20", help="mean winds of the turbulent runs, spread over lo:hi [m/s]")
    p.add_argument("--classes", default="A,B,C", help="IEC turbulence classes, in turn (default A,B,C)")
    p.add_argument("--scenario-seed", type=int, default=1000, help="seed of the first turbulent run (then +1 each)")
    p.add_argument("--members", type=int, default=16, help="look-ahead ensemble members (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the look-ahead's wind futures")
    p.add_argument("--horizon-s", type=float, default=30.0, help="forecast horizon [s] (default 30)")
    p.add_argument("--threshold", type=float, default=0.5, help="warning probability threshold (default 0.5)")
    p.add_argument("--min-lead-s", type=float, default=10.0, help="least lead for a forecast episode [s] (default 10)")
    p.add_argument("--png", default=None, help="reliability diagram (PNG)")
    p.add_argument("--driveline-step-s", type=float, default=LookAheadSettings.driveline_step_s,
                   help="the look-ahead's driveline step [s]")
    p.add_argument("--wind-sample-s", type=float, default=LookAheadSettings.wind_sample_s,
                   help="spacing of the look-ahead's wind samples [s]")
    p.add_argument("--oracle-wind", action="store_true", help="diagnostic: the look-ahead's members follow the "
                   "scenario's own future wind (its physics alone, without the wind's uncertainty)")
    p.add_argument("--save-runs", default=None, help="directory: each run's alarm and forecasts as <run>.npz")
    p.add_argument("--json", action="store_true", help="JSON on stdout")
    p.set_defaults(func=cmd_forecast_score)
