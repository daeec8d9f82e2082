"""``rotor-twin bench-kernel``: the shaft kernel against the minimal same-work loop, as a ratio."""
import json
import sys

from .config import ConfigError, load_model

__all__ = ["register"]


def _cases(text):
    out = []
    for item in text.split(","):
        method, _, dof = item.strip().partition(":")
        from .methods import METHODS
        if method not in METHODS or not dof.isdigit() or int(dof) < 1:
            raise ConfigError(f"--cases: expected method:dof items such as sde:20,cm:40 with a method in "
                              f"{', '.join(METHODS)} and a positive dof, got {item!r}")
        out.append((method, int(dof)))
    return tuple(out)


def cmd_bench_kernel(args):
    from .analysis.bench_kernel import bench_kernel, format_table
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


def register(sub):
    """Add the bench-kernel subcommand."""
    p = sub.add_parser("bench-kernel", help="shaft kernel ns/step against the minimal same-work loop (one run)")
    p.add_argument("model", help="model file (YAML) with a driveline section")
    p.add_argument("--cases", default="sde:20,cm:40,lumped:200", help="method:dof list (default sde:20,cm:40,"
                                                                        "lumped:200; cm counts first-order states)")
    p.add_argument("--repeats", type=int, default=5, help="timing rounds, each running every loop once (default 5)")
    p.add_argument("--no-elastic", action="store_true", help="without the elastic-part output rows")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench_kernel)
