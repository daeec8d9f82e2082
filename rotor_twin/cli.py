"""``rotor-twin``: command-line access to the shaft models, analyses, transient runs and benchmark.

Speeds on the command line are in rpm (human-facing); everything computed is SI.  ``--json``
prints machine-readable results on stdout; ``--png FILE`` writes a plot.  Bad input prints one
line ``rotor-twin: error: ...`` on stderr and exits with status 2.
"""
import argparse
import json
import os
import re
import sys
import traceback
from pathlib import Path

import numpy as np

from .config import ConfigError, load_model
from .methods import METHOD_HELP, METHODS
from .units import RAD_S_TO_RPM, RPM_TO_RAD_S

__all__ = ["main", "parse_speeds"]


def parse_speeds(speeds=None, range_=None, default=None, key="--speeds-rpm"):
    """Speeds [rad/s] from ``--speeds-rpm 1,2.5,5`` or ``--range-rpm start:stop:count``.

    ``None`` means "not given" (the default applies); an empty string is an error, not the default.
    """
    if speeds is not None and range_ is not None:
        raise ConfigError("give either --speeds-rpm or --range-rpm, not both")
    if range_ is not None:
        parts = range_.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ConfigError(f"--range-rpm: expected start:stop:count such as 0.5:11:60, got {range_!r}") from None
        if not (np.isfinite(a) and np.isfinite(b) and 0 <= a < b <= MAX_SPEED_RPM) or not 2 <= n <= 100000:
            raise ConfigError(f"--range-rpm: need finite 0 <= start < stop <= {MAX_SPEED_RPM:g} rpm and "
                              f"2 <= count <= 100000, got {range_!r}")
        rpm = np.linspace(a, b, n)
    elif speeds is not None:
        items = [s.strip() for s in str(speeds).split(",")]
        try:
            rpm = np.array([float(s) for s in items if s])
        except ValueError:
            raise ConfigError(f"{key}: expected comma-separated numbers such as 1,2.5,5,10, got {speeds!r}") from None
        if rpm.size == 0 or "" in items:
            raise ConfigError(f"{key}: expected comma-separated numbers such as 1,2.5,5,10, got {speeds!r} "
                              "(an empty entry)")
        if np.any(~np.isfinite(rpm)) or np.any(rpm < 0) or np.any(rpm > MAX_SPEED_RPM):
            raise ConfigError(f"{key}: speeds must be finite and in [0, {MAX_SPEED_RPM:g}] rpm, got {speeds!r}")
    else:
        rpm = np.asarray(default, dtype=float)
    return rpm * RPM_TO_RAD_S


MAX_SPEED_RPM = 1e5
"""Largest speed accepted on the command line [rpm]."""


def _png(args):
    """Check ``--png`` before the work (suffix, directory, right to write); None when not given."""
    if getattr(args, "png", None) is None:
        return None
    from .outputs import check_output_file
    return check_output_file(args.png, "--png", (".png",))


def _save_png(plot, path, *a, **kw):
    """Draw through a temporary file beside ``path``, renamed at the end (kept, and said, on failure)."""
    from .outputs import SafeOutput
    with SafeOutput(path, "--png") as tmp:
        plot(*a, tmp, **kw)


def _emit(obj, as_json):
    if as_json:
        json.dump(obj, sys.stdout, indent=1)
        sys.stdout.write("\n")


def cmd_campbell(args):
    from .analysis import campbell
    from .limits import check_rotor_memory
    from .model import build_rotor
    png = _png(args)
    spec = load_model(args.model)
    speeds = parse_speeds(args.speeds_rpm, args.range_rpm, np.linspace(0.5, 11.0, 45))
    if np.any(np.diff(speeds) <= 0):
        raise ConfigError("--speeds-rpm: speeds must be strictly increasing for a Campbell diagram")
    _check_modes(args, spec)
    if args.undamped:
        check_rotor_memory(spec, "undamped_eig", "the undamped eigen-solve", "use fewer elements")
    else:
        check_rotor_memory(spec, "damped_eig", "the damped Campbell eigen-solve",
                           "use fewer elements, or --undamped (a quarter of the memory)")
    rotor = build_rotor(spec)
    res = campbell(rotor, speeds, n_modes=args.modes, damped=not args.undamped, progress=True)
    if png:
        from .analysis.plots import plot_campbell
        _save_png(plot_campbell, png, res, title=f"Campbell diagram, {spec.name}")
    if args.json:
        _emit(res.to_json(), True)
    else:
        print(f"{'speed_rpm':>9} " + " ".join(f"{'m' + str(j + 1):>8}" for j in range(min(args.modes, 10))))
        for w, f in zip(res.speeds_rad_s, res.frequencies_hz):
            print(f"{w * RAD_S_TO_RPM:9.3f} " + " ".join(f"{v:8.2f}" for v in f[:10]))
        for m, s in res.crossings():
            print(f"{res.pole_multiple}x speed crosses mode {m} at {s * RAD_S_TO_RPM:.2f} rpm")
        if png:
            print(f"wrote {png}")


def cmd_modes(args):
    from .analysis import mode_shapes
    from .limits import check_rotor_memory
    from .model import build_rotor
    png = _png(args)
    spec = load_model(args.model)
    speed = parse_speeds(args.speed_rpm, key="--speed-rpm")
    if speed.size != 1:
        raise ConfigError(f"--speed-rpm: expected one speed, got {args.speed_rpm!r}")
    _check_modes(args, spec)
    check_rotor_memory(spec, "undamped_eig", "the undamped eigen-solve", "use fewer elements")
    shapes = mode_shapes(build_rotor(spec), speed[0], args.modes)
    if png:
        from .analysis.plots import plot_mode_shapes
        _save_png(plot_mode_shapes, png, shapes)
    if args.json:
        _emit(shapes.to_json(), True)
    else:
        for j, (f, ax) in enumerate(zip(shapes.frequencies_hz, shapes.dominant_axis())):
            print(f"mode {j + 1}: {f:9.3f} Hz  ({ax}-dominant)")
        if png:
            print(f"wrote {png}")


def cmd_harmonic(args):
    from .analysis import harmonic_response
    from .limits import check_dof, check_rotor_memory
    from .reduction import build_reduced
    png = _png(args)
    spec = load_model(args.model)
    speeds = parse_speeds(args.speeds_rpm, args.range_rpm, [5.0, 8.6, 10.9])
    check_dof(spec, args.method, args.dof)
    if args.method != "lumped" or args.dof is None:
        check_rotor_memory(spec, "harmonic" if args.method == "lumped" else "undamped_eig",
                           f"the {args.method} model", "use fewer elements")
    res = harmonic_response(build_reduced(spec, args.method, args.dof), speeds)
    if png:
        from .analysis.plots import plot_harmonic
        _save_png(plot_harmonic, png, res, title=f"Steady-state bearing forces, {spec.name} ({args.method})")
    if args.json:
        _emit(res.to_json(), True)
    else:
        print(f"{'bearing':>10} {'z_m':>5} {'speed_rpm':>9} {'fx_amp_N':>12} {'fy_amp_N':>12}")
        for b, z in enumerate(res.bearing_z_m):
            for w, fx, fy in zip(res.speeds_rad_s, *res.bearing(b)):
                name = res.bearing_labels[2 * b].split(".")[0]
                print(f"{name:>10} {z:5.2f} {w * RAD_S_TO_RPM:9.3f} {fx:12.1f} {fy:12.1f}")


def cmd_reduce(args):
    """Build a shaft model (as the twin does at start-up) and report what it holds and how long it took."""
    import time

    from .limits import check_dof
    from .reduction import build_reduced
    spec = load_model(args.model)
    check_dof(spec, args.method, args.dof)
    _check_int(args.repeat, "--repeat", 1, 1000)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        model = build_reduced(spec, args.method, args.dof)
        times.append(time.perf_counter() - t0)
    out = {"method": model.method, "dof": model.dof_count, "coordinates": model.n, "states": model.n_states,
           "build_s": float(np.median(times)), "build_s_all": times,
           "table_speeds_rpm": (model.speeds_rad_s * RAD_S_TO_RPM).tolist()}
    if model.method == "sde":
        out["inserted_speeds_rpm"] = [w * RAD_S_TO_RPM for w in model.info["inserted_rad_s"]]
        out["mac_min"] = float(np.min(model.info["mac_min"])) if len(model.info["mac_min"]) else 1.0
        out["frequencies_hz_at_table_speeds"] = np.asarray(model.info["frequencies_hz"]).tolist()
    if model.method == "cm":
        out["cluster_sizes"] = model.info["cluster_sizes"]
        out["mac_min"] = float(np.min(model.info["mac_min"])) if len(model.info["mac_min"]) else 1.0
    if args.json:
        _emit(out, True)
        return
    print(f"{out['method']} model, {out['dof']} DOF ({out['states']} first-order states), built in "
          f"{out['build_s']:.3f} s (median of {len(times)})")
    print("table speeds [rpm]: " + ", ".join(f"{v:.4g}" for v in out["table_speeds_rpm"]))
    if model.method == "sde":
        print(f"{len(out['inserted_speeds_rpm'])} speeds inserted for tracking; smallest neighbour MAC "
              f"{out['mac_min']:.3f}")


def cmd_bearings(args):
    from .analysis import bearing_report
    from .model import build_rotor
    spec = load_model(args.model)
    speeds = parse_speeds(args.speeds_rpm, args.range_rpm, [1.0, 2.5, 5.0, 10.0])
    rep = bearing_report(build_rotor(spec), speeds)
    if args.json:
        _emit(rep, True)
        return
    for b in rep["bearings"]:
        print(f"{b['name']} at z = {b['z_m']:g} m ({b['model']})")
        print(f"  {'rpm':>7} {'kxx':>11} {'kxy':>11} {'kyx':>11} {'kyy':>11} {'dxx':>11} {'dyy':>11}")
        for i, r in enumerate(rep["speeds_rpm"]):
            print(f"  {r:7.3f} " + " ".join(f"{b[k][i]:11.4g}" for k in
                                            ("kxx_n_m", "kxy_n_m", "kyx_n_m", "kyy_n_m", "dxx_n_s_m", "dyy_n_s_m")))
        if "eccentricity_ratio" in b:
            print(f"  static load {b['static_load_n']:.4g} N")
            for i, r in enumerate(rep["speeds_rpm"]):
                print(f"  {r:7.3f} rpm: Sommerfeld {b['sommerfeld_number'][i]:.4g}, eccentricity "
                      f"{b['eccentricity_ratio'][i]:.4f}, h_min {b['min_film_thickness_m'][i] * 1e6:.2f} um")


def cmd_demo(args):
    """The Quick-start demo: the paper's wind bag replayed through twin_node (see rotor_twin.demo)."""
    from .demo import run_demo
    from .outputs import check_output_dir
    check_output_dir(args.out, "--out")
    try:
        run_demo(args.out, bag=args.bag)
    except RuntimeError as exc:
        raise ConfigError(str(exc)) from None
    if args.core_plots:
        _core_plots(args.model, args.out)


def _core_plots(model, out_dir):
    """Campbell diagram, mode shapes and steady-state bearing forces of a model, as PNG."""
    from pathlib import Path

    from .analysis import campbell, harmonic_response, mode_shapes
    from .analysis.plots import plot_campbell, plot_harmonic, plot_mode_shapes
    from .model import build_rotor
    from .reduction import lumped_model
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    spec = load_model(model)
    rotor = build_rotor(spec)
    res = campbell(rotor, np.linspace(0.5, 11.0, 45) * RPM_TO_RAD_S, n_modes=12, damped=False, progress=True)
    plot_campbell(res, out / "campbell.png", title=f"Campbell diagram, {spec.name}")
    plot_mode_shapes(mode_shapes(rotor, 8.6 * RPM_TO_RAD_S, 8), out / "modes.png")
    plot_harmonic(harmonic_response(lumped_model(rotor), np.linspace(0.5, 11.0, 120) * RPM_TO_RAD_S),
                  out / "harmonic.png")
    for name in ("campbell.png", "modes.png", "harmonic.png"):
        print(f"wrote {out / name}")


def _add_speed_args(p):
    p.add_argument("--speeds-rpm", help="comma-separated speeds in rpm, e.g. 1,2.5,5,10")
    p.add_argument("--range-rpm", help="start:stop:count in rpm, e.g. 0.5:11:60")


def build_parser():
    ap = ArgumentParser(prog="rotor-twin", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("campbell", help="Campbell diagram (tracked modes; damped unless --undamped)")
    p.add_argument("model", help="model file (YAML)")
    _add_speed_args(p)
    p.add_argument("--modes", type=int, default=20, help="number of tracked modes (default 20)")
    p.add_argument("--undamped", action="store_true", help="K(Omega), M only, as the eigenmode reductions use")
    p.add_argument("--json", action="store_true", help="JSON on stdout")
    p.add_argument("--png", help="write the plot to this PNG file")
    p.set_defaults(func=cmd_campbell)

    p = sub.add_parser("modes", help="undamped mode shapes at a speed (paper Fig. 7)")
    p.add_argument("model")
    p.add_argument("--speed-rpm", required=True, help="shaft speed [rpm]")
    p.add_argument("--modes", type=int, default=8)
    p.add_argument("--json", action="store_true")
    p.add_argument("--png")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("harmonic", help="steady-state bearing-force amplitudes at fixed speeds")
    p.add_argument("model")
    _add_speed_args(p)
    p.add_argument("--method", default="lumped", choices=METHODS, help=METHOD_HELP)
    p.add_argument("--dof", type=int, default=None, help="DOF as the paper counts them (default: model file)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--png")
    p.set_defaults(func=cmd_harmonic)

    p = sub.add_parser("reduce", help="build a shaft model (as the twin does at start-up) and time it")
    p.add_argument("model")
    p.add_argument("--method", default="sde", choices=METHODS, help=METHOD_HELP)
    p.add_argument("--dof", type=int, default=None, help="DOF as the paper counts them (default: model file)")
    p.add_argument("--repeat", type=int, default=3, help="builds to time (median; default 3)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_reduce)

    p = sub.add_parser("bearings", help="bearing coefficients (and short-bearing operating point)")
    p.add_argument("model")
    _add_speed_args(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bearings)

    from .cli_sim import register
    register(sub)
    from .cli_estimate import register as register_estimate
    register_estimate(sub)
    from .cli_bench import register as register_bench
    register_bench(sub)
    from .cli_fatigue import register as register_fatigue
    register_fatigue(sub)
    from .cli_convert import register as register_convert
    register_convert(sub)
    from .cli_forecast import register as register_forecast
    register_forecast(sub)

    p = sub.add_parser("demo", help="the Quick-start demo: the paper's wind scenario through the live twin (ROS)")
    p.add_argument("model", nargs="?", default=_default_model(), help="model file for --core-plots")
    p.add_argument("--out", default="out/demo", help="output directory (default out/demo)")
    p.add_argument("--bag", default=None, help="wind bag to replay (default msg_examples/paper_wind.mcap)")
    p.add_argument("--core-plots", action="store_true", help="also draw the Campbell diagram, mode shapes and "
                                                            "steady-state bearing forces")
    p.set_defaults(func=cmd_demo)

    return ap


def _default_model():
    from .resources import default_model_path
    return str(default_model_path())


def _check_int(value, key, lo, hi):
    if value is not None and not lo <= value <= hi:
        raise ConfigError(f"{key}: {value} is outside the allowed range [{lo}, {hi}]")


def _check_modes(args, spec):
    """``--modes`` between 1 and the model's physical DOF (never silently fewer)."""
    from .limits import physical_dof
    n = physical_dof(spec)
    if not 1 <= args.modes <= n:
        raise ConfigError(f"--modes: {args.modes} is outside the allowed range [1, {n}] (the model's physical DOF, "
                          f"4 x {spec.shaft.n_elements + 1} nodes)")


def _validate_common(args):
    for name in ("modes", "dof"):
        v = getattr(args, name, None)
        if v is not None and v < 1:
            raise ConfigError(f"--{name}: must be a positive integer, got {v}")


class ArgumentParser(argparse.ArgumentParser):
    """argparse with its usage errors as one line, ``rotor-twin: error: --opt: what is wrong``, exit 2."""

    def error(self, message):
        message = re.sub(r"^argument ([^:]+): ", lambda m: m.group(1).split("/")[-1] + ": ", message)
        sys.stderr.write(f"rotor-twin: error: {message} (see {self.prog} --help)\n")
        sys.exit(2)


def _join_values(argv, parser):
    """``--speeds-rpm -1,2`` as ``--speeds-rpm=-1,2``: a value that starts with '-' is still a value.

    argparse takes ``-1,2`` for an option and reports "expected one argument"; here an option that
    takes a value always takes the next token, so the value's own check names what is wrong.
    """
    takes_value = set()
    stack = [parser]
    while stack:
        p = stack.pop()
        for act in p._actions:
            if isinstance(act, argparse._SubParsersAction):
                stack.extend(act.choices.values())
            elif act.option_strings and act.nargs is None:
                takes_value.update(o for o in act.option_strings if o.startswith("--"))
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in takes_value and i + 1 < len(argv) and argv[i + 1].startswith("-") and argv[i + 1] not in takes_value:
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv=None):
    """Entry point of the ``rotor-twin`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench-memory"]:
        from .bench.memory import main as bench_memory
        return bench_memory(argv[1:])
    ap = build_parser()
    args = ap.parse_args(_join_values(argv, ap))
    try:
        _validate_common(args)
        args.func(args)
    except ConfigError as exc:
        print(f"rotor-twin: error: {exc}", file=sys.stderr)
        return getattr(exc, "exit_status", 2)
    except MemoryError:
        print("rotor-twin: error: out of memory; use a smaller model (fewer elements or DOF) or a shorter run",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("rotor-twin: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:                    # a defect: still one line, the traceback on request
        if os.environ.get("ROTOR_TWIN_TRACEBACK"):
            raise
        where = traceback.extract_tb(exc.__traceback__)[-1]
        print(f"rotor-twin: error: internal error {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''} "
              f"(at {Path(where.filename).name}:{where.lineno}; ROTOR_TWIN_TRACEBACK=1 shows the traceback)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
