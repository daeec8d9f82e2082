"""``rotor-twin estimate MODEL --measurements BAG``: the estimator over a measurement bag (issue 17, item 7).

The bag is what ``rotor-twin simulate ... --sensors`` writes (rotor_twin/sim/measure_bag.py), or any
rosbag2 bag (MCAP or sqlite3, any writer, stamps from any epoch) with the same topics:

- ``/shaft_speed`` (std_msgs/Float64 [rad/s], log time the stamp): the speed; the shaft angle is
  integrated from it trapezoidally, as the driveline does, with theta = 0 at its first sample
  (the phases are those of the run that starts there; :func:`rotor_twin.estimate.offline.shaft_angle`);
- ``/sensors/<name>`` (trajectory_msgs/JointTrajectory, ``header.stamp`` + each point's
  ``time_from_start``, ``positions[0]`` [SI]) for each sensor of the model file's ``sensors``
  section or of ``--sensors FILE``.  All sensors share one sample rate, which is the filter's step;
  each sample must lie on that grid (within 1 % of a period); a step some sensor lacks only predicts;
- optional ``/truth/bearing_forces/<bearing>`` and ``/truth/excitation/<source>`` (WrenchStamped):
  then the summary scores the estimate and the open-loop twin against them.

Times are relative to the first ``/shaft_speed`` sample, so a wall-clock bag reads as one from 0.
"""
import json
import sys

import numpy as np

from .config import ConfigError, load_model
from .methods import METHOD_HELP, METHODS

__all__ = ["register", "cmd_estimate", "read_measurements", "OUT_SUFFIXES"]

OUT_SUFFIXES = (".csv", ".npz")
GRID_TOL = 0.01
"""A sample may lie this share of a sample period off the filter's grid."""


def _stamp_ns(stamp):
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _bag_error(exc):
    return ConfigError(f"--measurements: {exc}")


def read_measurements(path, sensors, bearings, sources):
    """Read a measurement bag: a dict of speed, the samples on the filter grid and the truth (if any).

    Returns
    -------
    dict with ``speed_t_ns`` (n,), ``speed`` (n,), ``t_ns`` (K,) sample-grid times, ``y`` (K, m)
    (NaN where missing), ``period_ns``, ``truth``: None or dict(``t_ns``, ``forces`` (r, 2 B),
    ``excitation`` (r, 2 S)); all times relative to the first speed sample [ns].
    """
    from .replay import BagError, BagReader
    from .sim.measure_bag import JOINT_TRAJECTORY, sensor_topic
    rates = {s.sample_rate_hz for s in sensors}
    if len(rates) != 1:
        raise ConfigError(f"--sensors: the estimator steps once per sample, so every sensor needs the same "
                          f"sample_rate_hz; got {', '.join(f'{r:g}' for r in sorted(rates))} Hz")
    period_ns = int(round(1e9 / rates.pop()))
    try:
        with BagReader(path, hint="it cannot be estimated") as bag:
            topics = bag.topics()
            if "/shaft_speed" not in topics:
                raise ConfigError(f"--measurements: {path} has no /shaft_speed topic (std_msgs/msg/Float64 [rad/s]); "
                                  f"topics: {', '.join(sorted(topics)) or '(none)'}")
            st, sw = bag.float64_series("/shaft_speed")
            if len(st) < 2 or np.any(np.diff(st) <= 0) or not np.all(np.isfinite(sw)):
                raise ConfigError(f"--measurements: /shaft_speed in {path} needs at least 2 finite samples at "
                                  "increasing times")
            t0 = int(st[0])
            samples = []
            for s in sensors:
                topic = sensor_topic(s.name)
                if topic not in topics:
                    have = ", ".join(sorted(t for t in topics if t.startswith("/sensors/"))) or "(none)"
                    raise ConfigError(f"--measurements: {path} has no {topic} for sensor {s.name!r}; sensor topics: "
                                      f"{have}")
                bag.expect_type(topic, JOINT_TRAJECTORY)
                ts, vs = [], []
                for m in bag.messages(topic):
                    t_head = _stamp_ns(m.message.header.stamp)
                    for p in m.message.points:
                        if len(p.positions) != 1:
                            raise ConfigError(f"--measurements: {topic} at {m.log_time_ns} ns: a point with "
                                              f"{len(p.positions)} positions; expected 1 sample each")
                        ts.append(t_head + _stamp_ns(p.time_from_start) - t0)
                        vs.append(float(p.positions[0]))
                samples.append((np.array(ts, dtype=np.int64), np.array(vs)))
            truth = _read_truth(bag, topics, bearings, sources, t0)
    except BagError as exc:
        raise _bag_error(exc) from None
    return {"speed_t_ns": st - t0, "speed": sw, "period_ns": period_ns, "truth": truth,
            **_on_grid(samples, sensors, period_ns, int(st[-1] - t0))}


def _on_grid(samples, sensors, period_ns, end_ns):
    """Samples within the speed's span on a common grid of ``period_ns`` from the first one."""
    starts = [ts[ts >= 0].min() for ts, _ in samples if np.any(ts >= 0)]
    if not starts:
        raise ConfigError("--measurements: no sensor sample lies within the /shaft_speed samples' time span")
    g0 = int(min(starts))
    n = (end_ns - g0) // period_ns + 1
    y = np.full((n, len(sensors)), np.nan)
    for i, (s, (ts, vs)) in enumerate(zip(sensors, samples)):
        keep = (ts >= g0) & (ts <= end_ns)
        ts, vs = ts[keep], vs[keep]
        k = np.rint((ts - g0) / period_ns).astype(np.int64)
        off = np.abs(ts - g0 - k * period_ns)
        if np.any(off > GRID_TOL * period_ns):
            bad = int(np.argmax(off))
            raise ConfigError(f"--measurements: /sensors/{s.name}: the sample at {int(ts[bad])} ns lies {int(off[bad])}"
                              f" ns off the {period_ns} ns sample grid; allowed {GRID_TOL:.0%} of a period")
        if len(np.unique(k)) != len(k):
            raise ConfigError(f"--measurements: /sensors/{s.name}: two samples on one {period_ns} ns grid step")
        y[k, i] = vs
    return {"t_ns": g0 + period_ns * np.arange(n, dtype=np.int64), "y": y}


def _read_truth(bag, topics, bearings, sources, t0):
    names = [f"/truth/bearing_forces/{b}" for b in bearings] + [f"/truth/excitation/{s}" for s in sources]
    if not all(t in topics for t in names):
        return None
    cols = {t: ([], []) for t in names}
    for m in bag.messages(names):
        c = cols[m.topic]
        c[0].append(_stamp_ns(m.message.header.stamp) - t0)
        c[1].append((m.message.wrench.force.x, m.message.wrench.force.y))
    t = np.array(cols[names[0]][0], dtype=np.int64)
    if any(np.array(cols[n][0], dtype=np.int64).shape != t.shape or np.any(np.array(cols[n][0]) != t) for n in names):
        raise ConfigError("--measurements: the /truth/* topics are not stamped alike; cannot score against them")
    block = [np.array(cols[n][1], dtype=float).reshape(-1, 2) for n in names]
    nb = len(bearings)
    return {"t_ns": t, "forces": np.hstack(block[:nb]), "excitation": np.hstack(block[nb:])}


def _noise(args):
    from .cli_sim import check_number
    from .estimate import NoiseSettings
    kw = {}
    for key in ("model_error", "amplitude_walk_per_sqrt_s"):
        v = getattr(args, key)
        if v is not None:
            kw[key] = check_number(v, f"--{key.replace('_', '-')}", lo=0.0, lo_open=key != "model_error", hi=10.0)
    return NoiseSettings(**kw)


def cmd_estimate(args):
    """Run the estimator over ``--measurements`` and write ``--out`` / print the summary."""
    from .cli_measure import load_sensors
    from .cli_sim import check_number, parse_sets
    from .estimate import plant_from_spec
    from .estimate.offline import run_offline, shaft_angle
    from .limits import check_dof
    from .outputs import check_output_file
    from .progress import Progress
    from .reduction import build_reduced
    from .units import RPM_TO_RAD_S
    spec = load_model(args.model, parse_sets(args.set))
    check_dof(spec, args.method, args.dof)
    settle_s = check_number(args.settle_s, "--settle-s", lo=0.0, hi=1e6, unit="s")
    score_from = check_number(args.score_from_s, "--score-from-s", lo=0.0, hi=1e7, unit="s")
    grid = check_number(args.grid_step_rpm, "--grid-step-rpm", lo=0.0, lo_open=True, hi=10.0, unit="rpm")
    gate = None if args.gate_sigma is None else check_number(args.gate_sigma, "--gate-sigma", lo=0.0, lo_open=True,
                                                             hi=1e6)
    noise = _noise(args)
    out = check_output_file(args.out, "--out", OUT_SUFFIXES) if args.out else None
    sensors = load_sensors(args.sensors, spec)
    meas = read_measurements(args.measurements, sensors, [b.name for b in spec.bearings],
                             [e.name for e in spec.excitation])
    dt = meas["period_ns"] * 1e-9
    if meas["truth"] is not None and score_from * 1e9 > meas["t_ns"][-1]:
        raise ConfigError(f"--score-from-s: {score_from:g} s is after the last sample "
                          f"({meas['t_ns'][-1] * 1e-9:g} s); allowed below it")
    theta, omega = shaft_angle(meas["speed_t_ns"], meas["speed"], meas["t_ns"])
    model = build_reduced(spec, args.method, args.dof)
    try:
        plant = plant_from_spec(model, spec, sensors)
    except ValueError as exc:
        raise ConfigError(f"--sensors: {exc}") from None
    k = len(omega)
    with Progress(2 * k, f"estimate {args.method} ({k * dt:g} s)") as bar:
        run = run_offline(plant, dt, omega, theta, meas["y"], noise, args.variant,
                          int(round(settle_s / dt)), grid * RPM_TO_RAD_S, progress=bar if bar.enabled else None,
                          gate_sigma=gate)
    if out is not None:
        _write(out, meas["t_ns"], omega, theta, run.estimate, plant, spec)
    summary = _summary(args, spec, plant, meas, theta, run, score_from, dt)
    if out is not None:
        summary["out"] = str(out)
    if args.json:
        json.dump(summary, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(_text(summary))


def _columns(t_ns, omega, theta, est, plant, spec):
    cols = {"t_s": t_ns * 1e-9, "omega_rad_s": omega, "theta_rad": theta}
    for j, lab in enumerate(plant.force_labels):
        cols[f"{lab}_n"], cols[f"{lab}_std_n"] = est.forces_n[:, j], est.force_std_n[:, j]
    for s, e in enumerate(spec.excitation):
        for key in ("amplitude_n", "amplitude_std_n", "phase_rad", "phase_std_rad"):
            cols[f"{e.name}.{key}"] = getattr(est, key)[:, s]
    for i, lab in enumerate(plant.sensor_labels):
        cols[f"{lab}.innovation"] = est.innovations[:, i]
    cols["nis"] = est.nis
    cols["nis_dof"] = est.nis_dof
    return cols


def _write(out, t_ns, omega, theta, est, plant, spec):
    from .outputs import SafeOutput
    cols = _columns(t_ns, omega, theta, est, plant, spec)
    safe = SafeOutput(out, "--out")
    try:
        if out.suffix.lower() == ".npz":
            np.savez(safe.tmp, **cols)
        else:
            np.savetxt(safe.tmp, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols),
                       comments="", fmt="%.10g")
    except OSError as exc:
        raise safe.fail(exc) from None
    failure = safe.commit()
    if failure is not None:
        raise failure


def _summary(args, spec, plant, meas, theta, run, score_from, dt):
    from .estimate import window_nis_fraction
    from .estimate.offline import nrmse, source_errors
    est = run.estimate
    m = len(plant.sensor_labels)
    last = len(est.nis) - 1
    frac, _ = window_nis_fraction(est.nis, max(int(round(10.0 / dt)), 1), m, dof=est.nis_dof)
    out = {"method": args.method, "dof": args.dof, "variant": args.variant, "steps": int(len(est.nis)), "dt_s": dt,
           "duration_s": float(len(est.nis) * dt), "sensors": list(plant.sensor_labels),
           "steps_without_all_samples": int(np.sum(np.any(np.isnan(meas["y"]), axis=1))),
           "samples_used": dict(zip(plant.sensor_labels, est.used.sum(axis=0).tolist())),
           "samples_rejected": dict(zip(plant.sensor_labels, est.rejected.sum(axis=0).tolist())),
           "mean_nis": float(np.nanmean(est.nis)), "nis_windows_10s_in_95pct": frac,
           "mean_nis_per_dof": float(np.nansum(est.nis) / max(int(est.nis_dof.sum()), 1)),
           "sources": {e.name: {"amplitude_n": float(est.amplitude_n[last, s]),
                                "amplitude_std_n": float(est.amplitude_std_n[last, s]),
                                "amplitude_factor": float(est.amplitude_factor[last, s]),
                                "phase_rad": float(est.phase_rad[last, s]),
                                "phase_std_rad": float(est.phase_std_rad[last, s])}
                       for s, e in enumerate(spec.excitation)},
           "forces": {lab: {"rms_n": float(np.sqrt(np.mean(est.forces_n[:, j] ** 2))),
                            "mean_std_n": float(np.mean(est.force_std_n[:, j]))}
                      for j, lab in enumerate(plant.force_labels)},
           "truth": None}
    tr = meas["truth"]
    if tr is None:
        return out
    g0, p = int(meas["t_ns"][0]), meas["period_ns"]
    k = (tr["t_ns"] - g0) // p
    on = (tr["t_ns"] - g0 == k * p) & (k >= 0) & (k < len(est.nis)) & (tr["t_ns"] >= score_from * 1e9)
    if not np.any(on):
        raise ConfigError(f"--score-from-s: {score_from:g} s leaves no truth row on the sample grid to score; "
                          f"allowed below the run's {out['duration_s']:g} s")
    rows = k[on]
    f_true = tr["forces"][on]
    ne, no = nrmse(est.forces_n[rows], f_true), nrmse(run.open_loop.forces_n[rows], f_true)
    src = source_errors(est, rows, tr["excitation"][on], theta[rows], plant.orders)
    out["truth"] = {"score_from_s": score_from, "rows": int(len(rows)),
                    "nrmse": {lab: {"estimate": float(a), "open_loop": float(b)}
                              for lab, a, b in zip(plant.force_labels, ne, no)},
                    "sources": {e.name: d for e, d in zip(spec.excitation, src)}}
    return out


def _text(s):
    lines = [f"estimate {s['method']} over {s['duration_s']:g} s ({s['steps']} steps of {s['dt_s']:g} s): "
             f"mean NIS {s['mean_nis']:.3g} of {len(s['sensors'])}, {sum(s['samples_rejected'].values())} samples "
             f"rejected by the gate"]
    for name, d in s["sources"].items():
        lines.append(f"  {name}: amplitude {d['amplitude_n']:.6g} +- {d['amplitude_std_n']:.2g} N, phase "
                     f"{np.degrees(d['phase_rad']):.3f} +- {np.degrees(d['phase_std_rad']):.2g} deg")
    if s["truth"]:
        for lab, d in s["truth"]["nrmse"].items():
            lines.append(f"  {lab}: NRMSE {d['estimate']:.4f} (open loop {d['open_loop']:.4f})")
        for name, d in s["truth"]["sources"].items():
            lines.append(f"  {name}: amplitude error {d['amplitude_error']:+.4%}, phase error "
                         f"{np.degrees(d['phase_error_rad']):+.3f} deg")
    return "\n".join(lines)


def register(sub):
    """Add the estimate subcommand to the rotor-twin parser."""
    p = sub.add_parser("estimate", help="the Kalman filter over a measurement bag: bearing forces, excitation, NIS")
    p.add_argument("model", help="model file (YAML)")
    p.add_argument("--measurements", required=True, metavar="BAG",
                   help="rosbag2 bag (.mcap, .db3 or directory) with /shaft_speed and /sensors/<name>")
    p.add_argument("--sensors", default="", metavar="FILE", help="sensors (a YAML sensors list; default: the model "
                                                                 "file's sensors section)")
    p.add_argument("--method", default="sde", choices=METHODS, help=METHOD_HELP + " (default sde)")
    p.add_argument("--dof", type=int, default=None, help="DOF as the paper counts them (default: model file)")
    p.add_argument("--variant", default="steady", choices=("steady", "full"),
                   help="steady-state gains (default) or the full covariance update")
    p.add_argument("--settle-s", type=float, default=5.0, help="first seconds with the full update (default 5)")
    p.add_argument("--gate-sigma", type=float, default=None,
                   help="reject a sample whose innovation is beyond this many sigma (default: no gate)")
    p.add_argument("--grid-step-rpm", type=float, default=0.25, help="speed grid of the filter tables (default 0.25)")
    p.add_argument("--model-error", type=float, default=None, help="relative model error (default: estimate's)")
    p.add_argument("--amplitude-walk-per-sqrt-s", type=float, default=None,
                   help="random-walk rate of the amplitude factors [1/sqrt(s)] (default: estimate's)")
    p.add_argument("--score-from-s", type=float, default=5.0,
                   help="score against /truth/* from this time on [s] (default 5)")
    p.add_argument("--out", help="write the estimates to FILE.csv or .npz")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a model-file value")
    p.add_argument("--json", action="store_true", help="JSON summary on stdout")
    p.set_defaults(func=cmd_estimate)
