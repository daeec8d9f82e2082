"""The ``rotor-twin bench-*`` commands: argument checks, then the benchmarks in :mod:`rotor_twin.bench`.

- ``bench-kernel``: the shaft kernel against the minimal same-work loop, as a ratio;
- ``bench-memory``: peak RSS of long ``simulate`` runs (its own parser, :mod:`rotor_twin.bench.memory`);
- ``bench-twin``: twin_node on wall time, measured from outside (ROS).
"""
import json
import os
import sys

from .config import ConfigError, load_model
from .methods import METHODS

__all__ = ["register"]


def _cases(text):
    out = []
    for item in text.split(","):
        method, _, dof = item.strip().partition(":")
        if method not in METHODS or not dof.isdigit() or int(dof) < 1:
            raise ConfigError(f"--cases: expected method:dof items such as sde:20,cm:40 with a method in "
                              f"{', '.join(METHODS)} and a positive dof, got {item!r}")
        out.append((method, int(dof)))
    return tuple(out)


def cmd_bench_kernel(args):
    from .bench.kernel import bench_kernel, format_table
    from .resources import config_path
    from .sim.io import load_wind_source
    spec = load_model(args.model)
    wind, t_end = load_wind_source(str(config_path("scenarios/paper_ramp.yaml")), None)
    if args.repeats < 1:
        raise ConfigError(f"--repeats: must be a positive integer, got {args.repeats}")

    def note(row):
        if not args.json:
            print(f"  {row['method']} {row['dof']}: kernel {row['kernel_ns_per_step']:.0f} ns/step, minimal "
                  f"{row['minimal_ns_per_step']:.0f} ns/step (medians), ratio {row['ratio']:.2f}", file=sys.stderr)

    report = bench_kernel(spec, wind, t_end, cases=_cases(args.cases), repeats=args.repeats,
                          elastic=not args.no_elastic, progress=note)
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(format_table(report))


def cmd_bench_twin(args):
    from .bench.twin import check_twin_params
    from .bench.twin import main as bench_main
    from .cli_sim import check_number
    check_number(args.duration, "--duration", lo=0.0, lo_open=True, hi=86400.0, unit="s")
    check_number(args.dt, "--dt", lo=1e-5, hi=1e-2, unit="s")
    check_number(args.rate, "--rate", lo=1.0, hi=1000.0, unit="Hz")
    check_number(args.speed_rpm, "--speed-rpm", lo=0.0, hi=100.0, unit="rpm")
    check_number(args.twins, "--twins", lo=1, hi=200, integer=True)
    if args.pin_core is not None and args.pin_core not in os.sched_getaffinity(0):
        raise ConfigError(f"--pin-core: {args.pin_core} is not one of this machine's cores "
                          f"{sorted(os.sched_getaffinity(0))}")
    rest = ["--duration", str(args.duration), "--dt", str(args.dt), "--rate", str(args.rate),
            "--speed-rpm", str(args.speed_rpm), "--twins", str(args.twins), "--method", args.method]
    rest += ["--one-process"] * args.one_process + ["--busy"] * args.busy + ["--json"] * args.json
    rest += ["--with-floor"] * args.with_floor + ["--estimator"] * args.estimator
    if args.pin_core is not None:
        rest += ["--pin-core", str(args.pin_core)]
    check_twin_params(args.param)
    for param in args.param:
        rest += ["--param", param]
    return bench_main(rest)


def register(sub):
    """Add the bench-kernel, bench-memory and bench-twin subcommands."""
    p = sub.add_parser("bench-kernel", help="shaft kernel ns/step against the minimal same-work loop (one run)")
    p.add_argument("model", help="model file (YAML) with a driveline section")
    p.add_argument("--cases", default="sde:20,cm:40,lumped:200", help="method:dof list (default sde:20,cm:40,"
                                                                        "lumped:200; cm counts first-order states)")
    p.add_argument("--repeats", type=int, default=5, help="timing rounds, each running every loop once (default 5)")
    p.add_argument("--no-elastic", action="store_true", help="without the elastic-part output rows")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench_kernel)

    sub.add_parser("bench-memory", help="peak memory of long simulate runs, with and without --out "
                   "(rotor-twin bench-memory --help)", add_help=False)     # parsed by rotor_twin.bench.memory

    p = sub.add_parser("bench-twin", help="real-time benchmark of twin_node in wall-clock mode (ROS)")
    p.add_argument("--duration", type=float, default=60.0, help="measured window [s]")
    p.add_argument("--dt", type=float, default=5e-4, help="integration step [s]")
    p.add_argument("--rate", type=float, default=100.0, help="tick / publish rate [Hz]")
    p.add_argument("--speed-rpm", type=float, default=8.6, help="mean shaft speed fed to the twins [rpm] (0: at rest)")
    p.add_argument("--method", choices=METHODS, default="sde", help="reduction method")
    p.add_argument("--twins", type=int, default=1, help="twins, each in its own namespace /turbine_NN")
    p.add_argument("--one-process", action="store_true", help="host the twins in one twin_farm process")
    p.add_argument("--busy", action="store_true", help="keep one core busy with another process meanwhile")
    p.add_argument("--pin-core", type=int, default=None, help="run the twins on this core only (what one core "
                   "sustains); the feeder runs on the others")
    p.add_argument("--with-floor", action="store_true", help="run the minimal same-work process beside the twin "
                   "(the limit): CPU as a ratio to it, in the same run")
    p.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="another twin_node parameter for the twins (repeatable), e.g. fatigue.enabled:=false")
    p.add_argument("--estimator", action="store_true", help="twin_node without and with the estimator side by "
                   "side in one run, the second fed sensor batches (4 accelerometers, 2 kHz): the CPU ratio")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench_twin)
