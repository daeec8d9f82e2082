"""``rotor-twin sweep``: IEC 61400-1 DLC 1.2-style load cases (NTM wind, seeds) on Dask."""
import json
import sys

import numpy as np

from ..config import ConfigError, load_model
from ..methods import METHOD_HELP, METHODS

__all__ = ["register_sweep", "parse_wind_speeds", "cmd_sweep"]


def parse_wind_speeds(text):
    """``start:stop:step`` (inclusive, e.g. 4:24:2) or a comma list ``4,8,12`` [m/s]."""
    try:
        if ":" in text:
            a, b, st = (float(x) for x in text.split(":"))
            if not (0 < a <= b and st > 0):
                raise ValueError
            v = a + st * np.arange(int(np.floor((b - a) / st + 1e-9)) + 1)
        else:
            v = np.array([float(x) for x in text.split(",") if x.strip()])
    except ValueError:
        raise ConfigError(f"--wind-speeds: expected start:stop:step such as 4:24:2 or a list such as 4,8,12 "
                          f"(m/s, > 0), got {text!r}") from None
    if v.size == 0 or np.any(v <= 0) or np.any(v > 50) or np.any(np.diff(v) <= 0):
        raise ConfigError(f"--wind-speeds: speeds must be increasing and in (0, 50] m/s, got {text!r}")
    return [round(float(x), 9) for x in v]


def file_cases(paths, needed_s, bts_wind, rotor_radius_m):
    """One case per wind file (TurbSim ``.bts`` or OpenFAST ``Wind1VelX``): ([(mean wind, index, (t, V))],
    the mean winds [m/s]).  Each file must cover ``needed_s`` (lead-in + duration) [s]."""
    from ..sim.io import load_wind_source
    cases = []
    for i, path in enumerate(paths):
        wind, end_s = load_wind_source(path, bts_wind=bts_wind, rotor_radius_m=rotor_radius_m)
        if end_s < needed_s - 1e-6:
            raise ConfigError(f"--wind-file {path}: holds {end_s:g} s of wind; a case needs --lead-in + --duration "
                              f"= {needed_s:g} s (shorten them)")
        mean = round(float(np.mean(wind.wind_m_s)), 3)
        cases.append((mean, i, (np.array(wind.times_s), np.array(wind.wind_m_s))))
    speeds = [c[0] for c in cases]
    if len(set(speeds)) != len(speeds):
        raise ConfigError("--wind-file: two files have the same mean wind; the lifetime bins them by it")
    return cases, sorted(speeds)


def cmd_sweep(args):
    from ..progress import Progress
    from .cases import SweepSettings
    from .lifetime import lifetime
    from .report import write_outputs
    from .run import case_list, run_sweep
    spec = load_model(args.model)
    if spec.driveline is None:
        raise ConfigError(f"{spec.source}: has no driveline section; a sweep needs one")
    for name, lo, hi in (("seeds", 1, 10000), ("duration", 1.0, 36000.0), ("lead_in", 0.0, 3600.0),
                         ("hub_height", 1.0, 500.0), ("years", 0.1, 100.0)):
        v = getattr(args, name)
        if not (lo <= v <= hi):
            raise ConfigError(f"--{name.replace('_', '-')}: {v:g} is outside the allowed range [{lo:g}, {hi:g}]")
    if not (0.0 < args.dt <= 0.01):
        raise ConfigError(f"--dt: must lie in (0, 0.01] s, got {args.dt:g}")
    if args.workers is not None and args.workers < 0:
        raise ConfigError(f"--workers: must be >= 0 (0: serial, no Dask), got {args.workers}")
    if getattr(args, "dlc", None):
        from .dlc_cli import cmd_dlc
        return cmd_dlc(args, spec)
    if args.wind_file:
        cases, speeds = file_cases(args.wind_file, args.lead_in + args.duration, args.bts_wind,
                                   spec.driveline.aero.radius_m)
    else:
        speeds = parse_wind_speeds(args.wind_speeds)
        cases = case_list(speeds, args.seeds, args.base_seed)
    settings = SweepSettings(spec=spec, method=args.method, dof=args.dof, duration_s=args.duration,
                             lead_in_s=args.lead_in, dt_s=args.dt, turbulence_class=args.turbulence_class,
                             hub_height_m=args.hub_height)
    with Progress(len(cases), f"sweep {len(cases)} cases") as bar:
        results, info = run_sweep(settings, cases, workers=args.workers, scheduler=args.scheduler,
                                  progress=lambda done, result: bar.update(done))
    life = lifetime(results, spec, args.duration, args.wind_class, args.years)
    meta = {"model": str(args.model), "method": args.method, "dof": args.dof, "duration_s": args.duration,
            "lead_in_s": args.lead_in, "dt_s": args.dt, "turbulence_class": args.turbulence_class,
            "wind_class": args.wind_class, "hub_height_m": args.hub_height, "wind_speeds_m_s": speeds,
            "seeds": args.seeds, "base_seed": args.base_seed, "title": spec.name,
            "wind_files": [str(f) for f in args.wind_file or ()], "bts_wind": args.bts_wind}
    doc = write_outputs(results, life, meta, info, args.out)
    if args.json:
        json.dump(doc, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return
    procs = info.get("worker_processes", 0)
    ran = f" ({procs} worker process{'es' if procs != 1 else ''} ran them)" if info["engine"] != "serial" else ""
    print(f"{len(cases)} cases on {info['engine']}{ran} in {info['wall_s']:.1f} s; wrote {args.out}/cases.parquet, "
          f"cases.csv, sweep.json, del_vs_wind.png, peak_vs_wind.png")
    print(f"lifetime ({args.years:g} years, wind class {args.wind_class}, V_ave {life['v_ave_m_s']:g} m/s, "
          f"DEL at f_eq = {life['f_eq_hz']:g} Hz):")
    for b in life["bearings"]:
        print(f"  {b['name']:>10} z = {b['z_m']:5.2f} m: DEL fx {b['fx']['del_n']:10.1f} N, "
              f"fy {b['fy']['del_n']:10.1f} N; damage fx {b['fx']['damage']:.3g}, fy {b['fy']['damage']:.3g}")


def register_sweep(sub):
    p = sub.add_parser("sweep", help="load-case sweep (IEC 61400-1 NTM wind x seeds) on Dask: DELs, peaks, "
                                     "lifetime damage")
    p.add_argument("model", help="model file (YAML) with driveline and fatigue sections")
    p.add_argument("--wind-speeds", default="4:24:2", help="hub-height mean winds, start:stop:step or a list [m/s] "
                                                          "(default 4:24:2)")
    p.add_argument("--seeds", type=int, default=6, help="turbulence seeds per wind speed (default 6)")
    p.add_argument("--base-seed", type=int, default=1, help="first seed (seeds are base, base+1, ...)")
    p.add_argument("--wind-file", action="append", metavar="FILE",
                   help="instead of NTM wind: one case on the wind of FILE, a TurbSim .bts or an OpenFAST output "
                        "(.out, .outb; Wind1VelX); repeat for more cases, binned by their mean wind")
    p.add_argument("--bts-wind", choices=("hub", "rotor"), default="hub",
                   help="TurbSim: the wind at the hub point, or the mean over the rotor disk (default hub)")
    p.add_argument("--dlc", metavar="FILE", default=None,
                   help="run a design-load-case table (e.g. config/dlc_fatigue.yaml: production, idling, start-up, "
                        "shutdown, with their occurrence); it sets the winds, seeds, durations, wind distribution "
                        "and years, so --wind-speeds, --seeds, --duration, --lead-in, --wind-class, "
                        "--turbulence-class and --years do not apply")
    p.add_argument("--duration", type=float, default=600.0, help="analysed time per case [s] (default 600)")
    p.add_argument("--lead-in", type=float, default=60.0, help="simulated first and discarded [s] (default 60)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step [s] (default 0.001)")
    p.add_argument("--turbulence-class", default="A", choices=("A+", "A", "B", "C"),
                   help="IEC 61400-1 turbulence class (I_ref 0.18, 0.16, 0.14, 0.12; default A)")
    p.add_argument("--wind-class", default="I", choices=("I", "II", "III"),
                   help="IEC wind class for the Rayleigh distribution (V_ave 10, 8.5, 7.5 m/s; default I)")
    p.add_argument("--hub-height", type=float, default=119.0, help="hub height [m] (default 119)")
    p.add_argument("--years", type=float, default=20.0, help="design life for the lifetime DEL and damage (default 20)")
    p.add_argument("--method", default="sde", choices=METHODS, help=METHOD_HELP)
    p.add_argument("--dof", type=int, default=20, help="DOF as the paper counts them (default 20)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default: the cores; 0: serial, no Dask)")
    g.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="sweep.json on stdout as well")
    p.set_defaults(func=cmd_sweep)
