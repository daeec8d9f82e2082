"""``rotor-twin simulate`` and ``rotor-twin benchmark``: transient runs and the paper's Table A1."""
import json
import resource
import sys

from .config import ConfigError, load_model
from .config._checks import check_number as _check_number
from .limits import format_bytes
from .methods import METHOD_HELP, METHODS

__all__ = ["register", "parse_sets", "check_number"]


def check_number(value, key, lo=None, hi=None, lo_open=False, integer=False, unit=""):
    """A command-line number checked like a model-file value (finite, in range): one line naming ``key``."""
    if value is None:
        return None
    try:
        return _check_number(value, key, lo=lo, hi=hi, lo_open=lo_open, integer=integer)
    except ConfigError as exc:
        raise ConfigError(f"{exc}{' ' + unit if unit and 'range' in str(exc) else ''}") from None


def parse_sets(items):
    """``--set key=value`` pairs as a dict (values are parsed as YAML by the loader)."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise ConfigError(f"--set: expected key=value such as driveline.generator.torque_rate_limit_n_m_s=5.9e7, "
                              f"got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _run_inputs(args, spec, drive="plant"):
    """(RunInputs, end time, the name of the end time in messages) of ``--scenario``."""
    from .resources import config_path
    from .sim.io import load_run_inputs
    from .sim.stream import MAX_T_END_S, check_end_time
    check_number(args.wind_filter_s, "--wind-filter-s", lo=0.0, hi=3600.0, unit="s")
    path = args.scenario or str(config_path("scenarios/paper_ramp.yaml"))
    radius = spec.driveline.aero.radius_m if spec.driveline is not None else None
    inputs = load_run_inputs(path, args.wind_filter_s, drive, args.bts_wind, radius)
    if getattr(args, "t_end", None) is not None:
        return inputs, check_number(args.t_end, "--t-end", lo=0.0, lo_open=True, hi=MAX_T_END_S, unit="s"), "--t-end"
    key = f"--scenario {path}: its end time (the default of --t-end)"
    return inputs, check_end_time(inputs.t_end_s, 0.0, key), key


def _scenario(args, spec):
    """(wind, default end time, the name of the end time in messages) of ``--scenario`` (plant mode)."""
    inputs, t_end, key = _run_inputs(args, spec)
    return inputs.wind, t_end, key


def _peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _check_out(args, wind_end_s, n_forces_guess=8):
    """The --out path and its writer's suffix, checked (path, free disk) before the run; or (None, None)."""
    if not args.out:
        return None, None
    from .outputs import OutputError, check_output_file, free_disk_bytes
    from .sim.writers import OUT_SUFFIXES, bytes_per_row
    out = check_output_file(args.out, "--out", OUT_SUFFIXES)
    suffix = out.suffix.lower()
    rows = wind_end_s / args.dt / args.decimate + 1
    need, free = rows * bytes_per_row(suffix, n_forces_guess), free_disk_bytes(out)
    if need > 0.9 * free:
        raise OutputError(f"--out: {out} would take about {format_bytes(need)} ({rows:.3g} rows), but "
                          f"{format_bytes(free)} is free there; use --decimate N or a shorter --t-end")
    return out, suffix


def cmd_simulate(args):
    from .limits import check_dof
    from .progress import Progress
    from .sim.stream import run_transient
    spec = load_model(args.model, parse_sets(args.set))
    check_dof(spec, args.method, args.dof, discretize=True)
    check_number(args.dt, "--dt", lo=0.0, lo_open=True, hi=0.01, unit="s")
    check_number(args.decimate, "--decimate", lo=1, hi=1e9, integer=True)
    inputs, t_end, t_end_key = _run_inputs(args, spec, args.drive)
    wind = inputs.wind
    if args.sensors is not None:                     # measurements with a known truth (cli_measure)
        if inputs.speed is not None:
            raise ConfigError(f"--sensors: runs the driveline (plant mode); {args.scenario} drives the shaft by its "
                              f"RotSpeed (follow mode): add --drive plant")
        from .cli_measure import cmd_measure
        check_number(args.noise_seed, "--noise-seed", lo=0, hi=2**63 - 1, integer=True)
        return cmd_measure(args, spec, wind, t_end)
    out, suffix = _check_out(args, t_end, 2 * len(spec.bearings))
    from .fatigue.offline import RunFatigue
    fatigue = RunFatigue(spec.fatigue, len(spec.bearings), args.wohler_m)
    consumers, writer, safe = [], None, None
    if out is not None:
        from .outputs import SafeOutput
        from .sim.writers import GuardedWriter, make_writer
        safe = SafeOutput(out, "--out")
        writer = GuardedWriter(make_writer(safe.tmp, suffix))
        consumers.append(writer)
    stats = None
    try:
        with Progress(100, f"simulate {args.method} {args.dof or ''} ({t_end:g} s)".replace("  ", " ")) as bar:
            stats = run_transient(spec, args.method, args.dof, wind, t_end_s=t_end, dt_s=args.dt, speed=inputs.speed,
                                  consumers=consumers, decimate=args.decimate if out is not None else 0,
                                  decimate_states=10 * args.decimate if suffix == ".npz" else 0,
                                  elastic=args.elastic, progress=bar if bar.enabled else None, t_end_key=t_end_key,
                                  step_force_consumers=[fatigue.feed])
    finally:
        if writer is not None:
            writer.close(stats)
            if stats is None and writer.error is None:
                safe.discard()
    failure = None
    if writer is not None:
        failure = safe.fail(writer.error) if writer.error is not None else safe.commit()
    _report(args, stats, out if failure is None else None, fatigue, inputs.mode)
    if failure is not None:
        raise failure


def _report(args, stats, written, fatigue, mode="plant"):
    out = stats.summary()
    out["mode"] = mode
    for b, row in zip(out["bearings"], fatigue.bearings(out["sim_s"])):
        b.update(row)
    out["peak_rss_mb"] = _peak_rss_mb()
    out["table_mb"] = stats.timing["table_bytes"] / 1e6
    if args.json:
        json.dump(out, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return
    print(f"method {out['method']}, dof {out['dof']}, {out['sim_s']:g} s simulated at dt = {args.dt:g} s"
          f"{', following the recorded shaft speed' if mode == 'follow' else ''}")
    print(f"build {out['build_s']:.3f} s, run {out['wall_s']:.4f} s (driveline {out['driveline_wall_s']:.4f}, "
          f"shaft {out['shaft_wall_s']:.4f}), run/sim {out['run_sim_ratio']:.2e}, peak RSS {out['peak_rss_mb']:.0f} MB")
    print(f"peak speed {out['peak_speed_rpm']:.3f} rpm")
    for b in out["bearings"]:
        print(f"  {b['name']:>10} z = {b['z_m']:5.2f} m: peak fx {b['fx_peak_n']:10.1f} N, "
              f"fy {b['fy_peak_n']:10.1f} N, DEL fx {b['del_fx_n']:10.1f} N, fy {b['del_fy_n']:10.1f} N")
    if written:
        print(f"wrote {written}")


def cmd_benchmark(args):
    from .analysis.benchmark import run_benchmark
    from .outputs import check_output_dir
    spec = load_model(args.model, parse_sets(args.set))
    check_number(args.dt, "--dt", lo=0.0, lo_open=True, hi=0.01, unit="s")
    check_number(args.repeats, "--repeats", lo=1, hi=1000, integer=True)
    check_number(args.reference_window, "--reference-window", lo=0.0, lo_open=True, hi=100.0, unit="s")
    wind, t_end, _ = _scenario(args, spec)
    check_output_dir(args.out, "--out")
    report = run_benchmark(spec, wind, t_end, out_dir=args.out, quick=args.quick, repeats=args.repeats,
                           dt_s=args.dt, progress=sys.stderr.isatty(), reference_window_s=args.reference_window)
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(report["table_md"])
        print(f"wrote {args.out}/table_a1.md, figure4.png, figure8.png, figure9.png, figure_states.png, benchmark.json "
              f"({report['benchmark_wall_s']:.1f} s in all)")


def _common(p):
    p.add_argument("model", help="model file (YAML) with a driveline section")
    p.add_argument("--scenario", help="wind: scenario .yaml, .csv (time_s, wind_m_s), a rosbag2 bag "
                                      "(directory, .mcap or .db3; /wind_speed), an OpenFAST output (.out, .outb; "
                                      "Wind1VelX, RotSpeed) or a TurbSim file (.bts); default: the paper's ramp")
    p.add_argument("--wind-filter-s", type=float, default=None,
                   help="rotor-effective wind filter time constant for .csv, bag, OpenFAST and TurbSim winds [s] "
                        "(default 5)")
    p.add_argument("--bts-wind", choices=("hub", "rotor"), default="hub",
                   help="TurbSim: the wind at the hub point, or the mean over the rotor disk (default hub)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step [s] (default 0.001)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a model-file value, e.g. driveline.generator.torque_rate_limit_n_m_s=5.904e7")
    p.add_argument("--json", action="store_true", help="JSON on stdout")


def register(sub):
    """Add the simulate and benchmark subcommands to the rotor-twin parser."""
    p = sub.add_parser("simulate", help="transient run of the driveline and one shaft model")
    _common(p)
    p.add_argument("--method", required=True, choices=METHODS, help=METHOD_HELP)
    p.add_argument("--dof", type=int, default=None, help="DOF as the paper counts them")
    p.add_argument("--t-end", type=float, default=None, help="end time [s] (default: the scenario's)")
    p.add_argument("--drive", choices=("auto", "follow", "plant"), default="auto",
                   help="follow: the shaft runs at the scenario's recorded speed (an OpenFAST RotSpeed); plant: the "
                        "driveline runs on its wind; auto (default): follow when the scenario records a speed")
    p.add_argument("--out", help="write the time series to FILE.csv, .npz or .mcap (streamed while it runs)")
    p.add_argument("--decimate", type=int, default=1, metavar="N",
                   help="write every N-th step to --out (default 1: every step)")
    p.add_argument("--no-elastic", dest="elastic", action="store_false",
                   help="do not track the elastic part K x of the bearing forces")
    p.add_argument("--wohler-m", type=float, default=None,
                   help="Woehler exponent of the DELs del_fx_n, del_fy_n (default: the model's fatigue section)")
    p.add_argument("--sensors", nargs="?", const="", default=None, metavar="FILE",
                   help="write sensor samples (the model file's sensors section, or FILE's), the true bearing "
                        "forces and excitation to --out (.mcap or a bag directory)")
    p.add_argument("--noise-seed", type=int, default=0, help="seed of the sensors' noise (default 0)")
    p.add_argument("--faults", metavar="FILE", help="with --sensors: faults to inject (a YAML faults list)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("benchmark", help="the paper's Table A1 / Figure 8: methods x DOF, accuracy and speed")
    _common(p)
    p.add_argument("--quick", action="store_true", help="a subset that still shows each method's convergence")
    p.add_argument("--out", default="out/benchmark", help="output directory (default out/benchmark)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per configuration (median; default 3)")
    p.add_argument("--reference-window", type=float, default=None,
                   help="seconds of solve_ivp (Radau) reference on lumped 200 DOF (default 0.1 quick, 1 full)")
    p.set_defaults(func=cmd_benchmark)
