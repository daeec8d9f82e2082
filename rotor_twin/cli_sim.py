"""``rotor-twin simulate`` and ``rotor-twin benchmark``: transient runs and the paper's Table A1."""
import json
import resource
import sys

from .config import ConfigError, load_model

__all__ = ["register", "parse_sets"]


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


def _scenario(args):
    from .resources import config_path
    from .sim.io import load_wind_source
    path = args.scenario or str(config_path("scenarios/paper_ramp.yaml"))
    return load_wind_source(path, args.wind_filter_s)


def _peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def cmd_simulate(args):
    from .sim.io import save_result
    from .sim.transient import simulate
    spec = load_model(args.model, parse_sets(args.set))
    wind, t_end = _scenario(args)
    if args.t_end is not None:
        t_end = args.t_end
    if not (0.0 < args.dt <= 0.01):
        raise ConfigError(f"--dt: must lie in (0, 0.01] s, got {args.dt:g}")
    from .progress import Progress
    with Progress(100, f"simulate {args.method} {args.dof or ''} ({t_end:g} s)".replace("  ", " ")) as bar:
        res = simulate(spec, args.method, args.dof, wind, t_end_s=t_end, dt_s=args.dt, elastic=args.elastic,
                       progress=bar if bar.enabled else None)
    if args.out:
        save_result(res, args.out)
    out = res.summary()
    from .cli_fatigue import add_run_dels
    add_run_dels(out["bearings"], spec, res.forces_n, out["sim_s"], args.wohler_m)
    out["peak_rss_mb"] = _peak_rss_mb()
    out["table_mb"] = res.timing["table_bytes"] / 1e6
    if args.json:
        json.dump(out, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return
    print(f"method {out['method']}, dof {out['dof']}, {out['sim_s']:g} s simulated at dt = {args.dt:g} s")
    print(f"build {out['build_s']:.3f} s, run {out['wall_s']:.4f} s (driveline {out['driveline_wall_s']:.4f}, "
          f"shaft {out['shaft_wall_s']:.4f}), run/sim {out['run_sim_ratio']:.2e}, peak RSS {out['peak_rss_mb']:.0f} MB")
    print(f"peak speed {out['peak_speed_rpm']:.3f} rpm")
    for b in out["bearings"]:
        print(f"  {b['name']:>10} z = {b['z_m']:5.2f} m: peak fx {b['fx_peak_n']:10.1f} N, "
              f"fy {b['fy_peak_n']:10.1f} N, DEL fx {b['del_fx_n']:10.1f} N, fy {b['del_fy_n']:10.1f} N")
    if args.out:
        print(f"wrote {args.out}")


def cmd_benchmark(args):
    from .analysis.benchmark import run_benchmark
    spec = load_model(args.model, parse_sets(args.set))
    wind, t_end = _scenario(args)
    report = run_benchmark(spec, wind, t_end, out_dir=args.out, quick=args.quick, repeats=args.repeats,
                           dt_s=args.dt, progress=sys.stderr.isatty(), reference_window_s=args.reference_window)
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(report["table_md"])
        print(f"wrote {args.out}/table_a1.md, figure4.png, figure8.png, figure9.png, benchmark.json "
              f"({report['benchmark_wall_s']:.1f} s in all)")


def _common(p):
    p.add_argument("model", help="model file (YAML) with a driveline section")
    p.add_argument("--scenario", help="wind: scenario .yaml, .csv (time_s, wind_m_s) or .mcap (/wind_speed); "
                                      "default: the paper's ramp")
    p.add_argument("--wind-filter-s", type=float, default=None,
                   help="rotor-effective wind filter time constant for .csv/.mcap winds [s] (default 5)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step [s] (default 0.001)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a model-file value, e.g. driveline.generator.torque_rate_limit_n_m_s=5.904e7")
    p.add_argument("--json", action="store_true", help="JSON on stdout")


def register(sub):
    """Add the simulate and benchmark subcommands to the rotor-twin parser."""
    p = sub.add_parser("simulate", help="transient run of the driveline and one shaft model")
    _common(p)
    p.add_argument("--method", required=True, choices=("lumped", "static", "sde", "cb"))
    p.add_argument("--dof", type=int, default=None, help="DOF as the paper counts them")
    p.add_argument("--t-end", type=float, default=None, help="end time [s] (default: the scenario's)")
    p.add_argument("--out", help="write the time series to FILE.csv, .npz or .mcap")
    p.add_argument("--no-elastic", dest="elastic", action="store_false",
                   help="do not track the elastic part K x of the bearing forces")
    p.add_argument("--wohler-m", type=float, default=None,
                   help="Woehler exponent of the DELs del_fx_n, del_fy_n (default: the model's fatigue section)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("benchmark", help="the paper's Table A1 / Figure 8: methods x DOF, accuracy and speed")
    _common(p)
    p.add_argument("--quick", action="store_true", help="a subset that still shows each method's convergence")
    p.add_argument("--out", default="out/benchmark", help="output directory (default out/benchmark)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per configuration (median; default 3)")
    p.add_argument("--reference-window", type=float, default=None,
                   help="seconds of solve_ivp (Radau) reference on lumped 200 DOF (default 0.5 quick, 2 full)")
    p.set_defaults(func=cmd_benchmark)
