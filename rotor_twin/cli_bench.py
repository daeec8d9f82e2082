"""The ``rotor-twin bench-*`` commands: argument checks, then the benchmarks in :mod:`rotor_twin.bench`.

- ``bench-kernel``: the shaft kernel against the minimal same-work loop, as a ratio;
- ``bench-memory``: peak RSS of long ``simulate`` runs (its own parser, :mod:`rotor_twin.bench.memory`);
- ``bench-twin``: twin_node on wall time, measured from outside (ROS);
- ``benchmark-estimator``: the Kalman filter's accuracy against a lumped-mass truth (:mod:`rotor_twin.bench.estimator`).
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


QUICK = {"scenarios": "const,turb11", "duration_s": 60.0}
"""What ``benchmark-estimator --quick`` runs (a smoke run of every case in about two minutes, twins built)."""


def _names(text, allowed, key):
    out = tuple(x.strip() for x in text.split(",") if x.strip())
    bad = [x for x in out if x not in allowed]
    if bad or not out:
        raise ConfigError(f"{key}: expected a comma-separated list of {', '.join(allowed)}, got {text!r}")
    return out


def cmd_benchmark_estimator(args):
    from .bench.estimator import CASES, SCENARIOS, run_benchmark
    from .bench.estimator_report import json_ready, markdown, write_outputs
    from .cli_sim import check_number, parse_sets
    from .estimate import NoiseSettings
    from .outputs import check_output_dir
    from .twin.cache import ModelCache
    spec = load_model(args.model, parse_sets(args.set))
    scenarios = _names(args.scenarios or (QUICK["scenarios"] if args.quick else ",".join(SCENARIOS)), tuple(SCENARIOS),
                       "--scenarios")
    cases = _names(args.cases, tuple(CASES), "--cases")
    methods = _cases(args.methods)
    truth = _cases(args.truth)
    if len(truth) != 1 or truth[0][0] not in ("lumped", "cb"):
        raise ConfigError(f"--truth: one method:dof of lumped or cb (bearing faults need bearing-independent "
                          f"coordinates), got {args.truth!r}")
    duration = args.duration_s if args.duration_s is not None else (QUICK["duration_s"] if args.quick else None)
    check_number(duration, "--duration-s", lo=1.0, hi=86400.0, unit="s")
    check_number(args.score_from_s, "--score-from-s", lo=0.0, hi=86400.0, unit="s")
    check_number(args.noise_seed, "--noise-seed", lo=0, hi=2**63 - 1, integer=True)
    kw = {}
    if args.model_error is not None:
        kw["model_error"] = check_number(args.model_error, "--model-error", lo=0.0, hi=10.0)
    if args.amplitude_walk_per_sqrt_s is not None:
        kw["amplitude_walk_per_sqrt_s"] = check_number(args.amplitude_walk_per_sqrt_s, "--amplitude-walk-per-sqrt-s",
                                                       lo=0.0, lo_open=True, hi=10.0)
    if duration is not None and args.score_from_s + 10.0 > duration:
        raise ConfigError(f"--score-from-s: {args.score_from_s:g} s leaves under one 10 s NIS window of the "
                          f"{duration:g} s runs; allowed up to --duration-s - 10")
    out_dir = check_output_dir(args.out_dir, "--out-dir") if args.out_dir else None

    def note(msg):
        print(f"benchmark-estimator: {msg}", file=sys.stderr, flush=True)

    result = run_benchmark(spec, scenarios, cases, methods, truth[0], duration, args.noise_seed, NoiseSettings(**kw),
                           args.score_from_s, cache=ModelCache(args.cache_dir or None), note=note)
    files = write_outputs(result, out_dir) if out_dir is not None else []
    if args.json:
        json.dump(json_ready(result) | {"files": files}, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(markdown(result))
        if files:
            print("wrote " + ", ".join(files))


def register(sub):
    """Add the bench-kernel, bench-memory, bench-twin and benchmark-estimator subcommands."""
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

    p = sub.add_parser("benchmark-estimator", help="the Kalman filter against a lumped-mass truth: virtual sensing, "
                                                   "identification, NIS (issue 17)")
    p.add_argument("model", help="model file (YAML) with a driveline section")
    p.add_argument("--quick", action="store_true",
                   help=f"scenarios {QUICK['scenarios']} of {QUICK['duration_s']:g} s (unless given)")
    p.add_argument("--scenarios", default=None, help="comma-separated subset of ramp,turb8,turb11,turb14,const "
                                                     "(default all)")
    p.add_argument("--cases", default="A,B,hard", help="comma-separated subset of A,B,hard (default all)")
    p.add_argument("--methods", default="cm:40,sde:20", help="twins as method:dof (default cm:40,sde:20)")
    p.add_argument("--truth", default="lumped:200", help="truth model method:dof (default lumped:200)")
    p.add_argument("--duration-s", type=float, default=None,
                   help="length of every scenario [s] (default: 600 turbulence, 100 ramp, 60 const)")
    p.add_argument("--score-from-s", type=float, default=10.0, help="score from this time on [s] (default 10)")
    p.add_argument("--noise-seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument("--model-error", type=float, default=None, help="the estimator's relative model error "
                                                                   "(default: rotor_twin.estimate.NoiseSettings)")
    p.add_argument("--amplitude-walk-per-sqrt-s", type=float, default=None,
                   help="random-walk rate of the amplitude factors [1/sqrt(s)] (default: NoiseSettings)")
    p.add_argument("--cache-dir", default=None, help="model cache (default ~/.cache/rotor_twin/models; 'off')")
    p.add_argument("--out-dir", default=None, help="write tables (CSV, markdown, JSON) and PNGs here")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a model-file value")
    p.add_argument("--json", action="store_true", help="JSON on stdout")
    p.set_defaults(func=cmd_benchmark_estimator)
