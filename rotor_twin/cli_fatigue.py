"""``rotor-twin fatigue`` (DELs and damage of a saved run or a bag) and ``rotor-twin sweep`` (load cases on Dask)."""
import json
import sys

from .config import ConfigError, load_model

__all__ = ["register", "add_run_dels"]


def add_run_dels(summary_bearings, spec, forces_n, duration_s, wohler_m=None):
    """Add ``del_fx_n``, ``del_fy_n`` (and the damage) to ``simulate``'s per-bearing JSON rows, in place."""
    from .fatigue.offline import run_fatigue_of_series
    rows = run_fatigue_of_series(spec.fatigue, forces_n, duration_s, wohler_m=wohler_m)
    for b, r in zip(summary_bearings, rows):
        b.update(r)
    return summary_bearings


def cmd_fatigue(args):
    from .fatigue.offline import load_force_run, run_fatigue_of_series
    from .resources import default_model_path
    spec = load_model(args.model or default_model_path())
    t, forces, names = load_force_run(args.run)
    if forces.shape[1] != 2 * len(spec.bearings):
        raise ConfigError(f"{args.run}: {forces.shape[1] // 2} bearings, but the model file "
                          f"{spec.source} has {len(spec.bearings)}; pass the run's model with --model")
    duration = float(t[-1] - t[0])
    if not duration > 0:
        raise ConfigError(f"{args.run}: the run has zero duration")
    rate_hz = (t.size - 1) / duration
    rows = run_fatigue_of_series(spec.fatigue, forces, duration, z_m=[b.z_m for b in spec.bearings],
                                 wohler_m=args.wohler_m)
    out = {"run": str(args.run), "duration_s": duration, "samples": int(t.size), "sample_rate_hz": rate_hz,
           "f_eq_hz": spec.fatigue.f_eq_hz, "bearings": [{"name": n, **r} for n, r in zip(names, rows)]}
    if rate_hz < 500.0:
        out["note"] = (f"forces sampled at {rate_hz:.4g} Hz: cycles above {rate_hz / 2:.4g} Hz (the 200x excitation "
                       "reaches 36 Hz) are missed or cut, so the DELs are low; record every step for fatigue")
        print(f"rotor-twin: note: {out['note']}", file=sys.stderr)
    if args.json:
        json.dump(out, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return
    print(f"{args.run}: {duration:g} s, {t.size} samples ({rate_hz:.4g} Hz), DEL at f_eq = {out['f_eq_hz']:g} Hz")
    for r in out["bearings"]:
        dmg = (f", damage fx {r['damage_fx']:.3e}, fy {r['damage_fy']:.3e}" if "damage_fx" in r else "")
        print(f"  {r['name']:>10} z = {r['z_m']:5.2f} m: DEL fx {r['del_fx_n']:10.1f} N, fy {r['del_fy_n']:10.1f} N "
              f"(m = {r['wohler_m']:g}){dmg}")


def register(sub):
    """Add the fatigue and sweep subcommands to the rotor-twin parser."""
    p = sub.add_parser("fatigue", help="DELs and Miner damage of a saved run (.npz) or a bag (.mcap)")
    p.add_argument("run", help="run .npz (rotor-twin simulate --out) or .mcap with /bearing_forces/<bearing>")
    p.add_argument("--model", help="model file whose fatigue section applies (default: the packaged 10 MW model)")
    p.add_argument("--wohler-m", type=float, default=None, help="Woehler exponent for the DELs (default: the model's)")
    p.add_argument("--json", action="store_true", help="JSON on stdout")
    p.set_defaults(func=cmd_fatigue)
    from .sweep.cli import register_sweep
    register_sweep(sub)
