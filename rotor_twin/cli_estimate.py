"""``rotor-twin estimate MODEL --measurements BAG``: twin_node's estimator over a measurement bag (issue 17, item 7).

**The same code as the node.**  The bag's inputs go into the live loop twin_node runs
(:class:`~rotor_twin.twin.loop.LiveLoop` with its :class:`~rotor_twin.twin.estimation.LiveEstimation`,
follow mode, sim time) exactly as a lock-step replay hands them to twin_node
(:class:`~rotor_twin.twin.lockstep.LockstepFeed`): per log time, the /shaft_speed and sensor messages
logged then, then /clock at that time.  The twin holds each speed sample until the next (the speed
and shaft angle of each filter step are the twin's), and the filter runs ``estimator.delay_s``
behind it.  So ``replay_node`` (rate 0, topics /shaft_speed and /sensors/*) into twin_node with
the parameters the summary lists under ``twin_params`` gives the estimates of this command (to
1e-9; test/test_twin_node_estimator.py).  After the bag's last message the twin's time runs on
``estimator.delay_s`` (one /clock without inputs), so the last samples are filtered too; a
lock-step replay ends at the bag's end, so the node's estimates are these but for that last stretch.

The bag is what ``rotor-twin simulate ... --sensors`` writes (rotor_twin/sim/measure_bag.py), or any
rosbag2 bag (MCAP or sqlite3, any writer, stamps from any epoch) with the same topics:

- ``/shaft_speed`` (std_msgs/Float64 [rad/s], log time the stamp): the speed;
- ``/sensors/<name>`` (trajectory_msgs/JointTrajectory, ``header.stamp`` + each point's
  ``time_from_start``, ``positions[0]`` [SI]) for each sensor of the model file's ``sensors``
  section or of ``--sensors FILE``.  All sensors share one sample rate, which is the twin's step
  (``dt_s``); the estimator checks every sample as the node does (its counts are in the summary);
- optional ``/truth/bearing_forces/<bearing>`` and ``/truth/excitation/<source>`` (WrenchStamped):
  then the summary scores the estimate and the open-loop twin against them.

Times in the summary and ``--out FILE.csv|npz`` are relative to the first ``/shaft_speed`` sample, so a
wall-clock bag reads as one from 0; ``--out FILE.mcap`` holds the estimates as twin_node publishes them
(:class:`~rotor_twin.twin.estimate_bag.EstimateBag`: its topics, types and stamps).
"""
import json
import sys

import numpy as np

from .config import ConfigError, load_model
from .methods import METHOD_HELP, METHODS

__all__ = ["register", "cmd_estimate", "twin_params", "OUT_SUFFIXES"]

OUT_SUFFIXES = (".csv", ".npz", ".mcap")
SPEED_TOPIC = "/shaft_speed"


def _stamp_ns(stamp):
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _sample_period_ns(sensors):
    rates = {s.sample_rate_hz for s in sensors}
    if len(rates) != 1:
        raise ConfigError(f"--sensors: the estimator steps once per sample, so every sensor needs the same "
                          f"sample_rate_hz; got {', '.join(f'{r:g}' for r in sorted(rates))} Hz")
    return int(round(1e9 / rates.pop()))


def _check_bag(bag, path, sensors):
    """The input topics (speed and sensors) after checking they are there with their types; (t0, t_end) [ns]."""
    from .replay.types import FLOAT64
    from .sim.measure_bag import JOINT_TRAJECTORY, sensor_topic
    topics = bag.topics()
    if SPEED_TOPIC not in topics:
        raise ConfigError(f"--measurements: {path} has no {SPEED_TOPIC} topic (std_msgs/msg/Float64 [rad/s]); "
                          f"topics: {', '.join(sorted(topics)) or '(none)'}")
    bag.expect_type(SPEED_TOPIC, FLOAT64)
    st, sw = bag.float64_series(SPEED_TOPIC)
    if len(st) < 2 or np.any(np.diff(st) <= 0) or not np.all(np.isfinite(sw)):
        raise ConfigError(f"--measurements: {SPEED_TOPIC} in {path} needs at least 2 finite samples at "
                          "increasing times")
    names = []
    for s in sensors:
        topic = sensor_topic(s.name)
        if topic not in topics:
            have = ", ".join(sorted(t for t in topics if t.startswith("/sensors/"))) or "(none)"
            raise ConfigError(f"--measurements: {path} has no {topic} for sensor {s.name!r}; sensor topics: {have}")
        bag.expect_type(topic, JOINT_TRAJECTORY)
        names.append(topic)
    return names, int(st[0]), int(st[-1])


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


def twin_params(args, period_ns, settle_s, grid_rpm):
    """twin_node's parameters that run the estimator of this command (``--model-error`` etc. when given)."""
    from pathlib import Path
    p = {"model_file": str(Path(args.model).resolve()), "mode": "follow", "dt_s": period_ns * 1e-9,
         "method": args.method, "dof": int(args.dof or 0), "fatigue.enabled": False, "estimator.enabled": True,
         "estimator.sensors_file": str(Path(args.sensors).resolve()) if args.sensors else "",
         "estimator.variant": args.variant, "estimator.settle_s": settle_s, "estimator.grid_step_rpm": grid_rpm}
    if args.model_error is not None:
        p["estimator.model_error"] = args.model_error
    if args.amplitude_walk_per_sqrt_s is not None:
        p["estimator.amplitude_walk"] = args.amplitude_walk_per_sqrt_s
    if getattr(args, "gate_sigma", None) is not None:
        p["estimator.gate_sigma"] = args.gate_sigma
    return p


def _payload(bag, m):
    """What twin_node reads of a bag message: a Float64's value, a sensor batch's numbers (from its bytes)."""
    from .twin.batch_cdr import batch_numbers
    if m.topic == SPEED_TOPIC:
        return bag.check(m).data
    return batch_numbers(m.data, lambda _data: bag.check(m))


class _Steps:
    """Every step the estimator filters: times [ns], speeds, angles, samples and the filter's batch."""

    def __init__(self):
        self.parts = []

    def __call__(self, t_ns, omega, theta, y, batch):
        self.parts.append((t_ns, omega, theta, y, batch))

    def until(self, end_ns):
        """(t_ns, omega, theta, y, EstimateBatch) of the steps at or before ``end_ns``."""
        from .estimate.filter import FIELDS, EstimateBatch
        if not self.parts:
            raise ConfigError("--measurements: no sensor sample was used: nothing was estimated (the summary's "
                              "sample counts say why)")
        t, w, th, y = (np.concatenate([p[i] for p in self.parts]) for i in range(4))
        keep = t <= end_ns
        b = EstimateBatch(*(np.concatenate([getattr(p[4], f) for p in self.parts])[keep] for f in FIELDS))
        return t[keep], w[keep], th[keep], y[keep], b


def cmd_estimate(args):
    """Run twin_node's estimator over ``--measurements`` and write ``--out`` / print the summary."""
    from .cli_sim import check_number, parse_sets
    from .config.sensor_file import load_sensors
    from .estimate.offline import open_loop
    from .limits import check_dof
    from .outputs import check_output_file
    from .progress import Progress
    from .replay import BagError, BagReader
    from .replay.playback import group_by_time
    from .twin.build import build_loop
    from .twin.estimate_bag import EstimateBag
    from .twin.lockstep import LockstepFeed
    from .twin.settings import validate
    from .twin.sink import NullSink
    spec = load_model(args.model, parse_sets(args.set))
    check_dof(spec, args.method, args.dof)
    settle_s = check_number(args.settle_s, "--settle-s", lo=0.0, hi=3600.0, unit="s")
    score_from = check_number(args.score_from_s, "--score-from-s", lo=0.0, hi=1e7, unit="s")
    grid = check_number(args.grid_step_rpm, "--grid-step-rpm", lo=0.01, hi=10.0, unit="rpm")
    if args.gate_sigma is not None:
        check_number(args.gate_sigma, "--gate-sigma", lo=0.0, lo_open=True, hi=1e6)
    for key in ("model_error", "amplitude_walk_per_sqrt_s"):
        v = getattr(args, key)
        if v is not None:
            check_number(v, f"--{key.replace('_', '-')}", lo=0.0, lo_open=key != "model_error", hi=10.0)
    out = check_output_file(args.out, "--out", OUT_SUFFIXES) if args.out else None
    sensors = load_sensors(args.sensors, spec)
    period_ns = _sample_period_ns(sensors)
    if not 10_000 <= period_ns <= 10_000_000:
        raise ConfigError(f"--sensors: a sample rate of {1e9 / period_ns:g} Hz; the twin steps once per sample, so "
                          "allowed 100 Hz to 100 kHz")
    params = twin_params(args, period_ns, settle_s, grid)
    settings = validate(params)
    bearings, sources = [b.name for b in spec.bearings], [e.name for e in spec.excitation]
    try:
        with BagReader(args.measurements, hint="it cannot be estimated") as bag:
            topics, t0, t_speed_end = _check_bag(bag, args.measurements, sensors)
            truth = _read_truth(bag, bag.topics(), bearings, sources, t0)
            if truth is not None and score_from * 1e9 > t_speed_end - t0:
                raise ConfigError(f"--score-from-s: {score_from:g} s is after the last sample "
                                  f"({(t_speed_end - t0) * 1e-9:g} s); allowed below it")
            mcap = out is not None and out.suffix.lower() == ".mcap"
            safe = None
            if mcap:
                from .outputs import SafeOutput
                safe = SafeOutput(out, "--out")

            def make_sink(twin):      # without --out est.mcap nothing is needed: the steps come from the estimator
                return EstimateBag(str(safe.tmp), settings, twin.bearing_names, sources) if mcap else NullSink()
            loop = build_loop(spec, settings, make_sink, sim_time=True)
            est = loop.estimation
            loop.warm_up()
            steps = est.recorder = _Steps()
            feed = LockstepFeed(loop, {SPEED_TOPIC: "speed"}, {t: s.name for t, s in zip(topics, sensors)})
            counts = bag.message_counts()
            total = sum(counts[t] for t in [SPEED_TOPIC, *topics])
            done = 0
            with Progress(total, f"estimate {args.method} (twin_node's estimator, lock-step)") as bar:
                for t_ns, group in group_by_time(bag.raw_messages([SPEED_TOPIC, *topics])):
                    feed.time(t_ns, [(m.topic, _payload(bag, m)) for m in group])
                    done += len(group)
                    if bar.enabled and done % 2000 < len(group):
                        bar.update(done, "")
                end_ns = feed.last_ns
                feed.run_on(est.delay_ns)
    except BagError as exc:
        raise ConfigError(f"--measurements: {exc}") from None
    if mcap:
        loop.sink.close()
        failure = safe.commit()
        if failure is not None:
            raise failure
    t_ns, omega, theta, y, batch = steps.until(end_ns)
    run = _Run(batch, open_loop(est.tables, omega, theta))
    meas = {"t_ns": t_ns - t0, "y": y, "period_ns": period_ns, "truth": truth}
    if out is not None and not mcap:
        _write(out, meas["t_ns"], omega, theta, run.estimate, est.tables, spec)
    summary = _summary(args, spec, est.tables, meas, theta, run, score_from, period_ns * 1e-9)
    summary["samples"] = dict(zip(_STATUS_KEYS, (int(v) for v in est.status_values(loop.core.t_ns)[1:7])))
    summary["twin_params"] = params
    if out is not None:
        summary["out"] = str(out)
    if args.json:
        json.dump(summary, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(_text(summary))


_STATUS_KEYS = ("steps", "steps_missing_samples", "used", "rejected", "late", "sensors_stale")


class _Run:
    def __init__(self, estimate, open_loop):
        self.estimate, self.open_loop = estimate, open_loop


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
    p.add_argument("--out", help="write the estimates to FILE.csv or .npz (every step), or .mcap (as twin_node "
                                 "publishes them)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a model-file value")
    p.add_argument("--json", action="store_true", help="JSON summary on stdout")
    p.set_defaults(func=cmd_estimate)
