"""How closely the shaft kernel reproduces the kernel it replaced, and what that closeness can be.

    python tools/bench/kernel_accuracy.py config/turbine_10mw.yaml [--cases sde:20,static:20,cb:36,lumped:200]

Runs the full paper scenario (100 001 steps of 1 ms) through, for each model:

- ``new``: today's kernel (:func:`rotor_twin.sim.kernel.shaft_steps`);
- ``old``: the previous kernel, a verbatim copy in ``test/_kernel_before_i10.py``, compiled for
  this CPU as it always was (numba's default target: the host);
- ``old generic``: the same source compiled for a generic x86-64 (``NUMBA_CPU_NAME=generic``, in a
  child process with its own numba cache): the previous kernel as it would have run on another
  machine.  It left the order of its sums to the compiler (fastmath), so the target changes its
  rounding;
- ``extended``: the same recurrence in extended precision (:mod:`rotor_twin.sim.extended`).

It prints, for the states and the bearing forces, the largest difference relative to the whole
array's maximum and to each component's (each state's, each force channel's) own maximum, and the
peaks per channel.  Takes about 2 minutes on a 2-core AMD EPYC (the lumped model's extended-precision
loop is most of it).  Not part of the package: it needs the previous kernel from ``test/``.
"""
import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "test"))


def trajectory(model_file, steps=None):
    from rotor_twin.config import load_model
    from rotor_twin.driveline import simulate_driveline
    from rotor_twin.resources import config_path
    from rotor_twin.sim.io import load_wind_source
    spec = load_model(model_file)
    wind, t_end = load_wind_source(str(config_path("scenarios/paper_ramp.yaml")), None)
    dl = simulate_driveline(spec, wind, 1e-3, t_end)
    return spec, np.ascontiguousarray(dl.omega_rad_s[:steps]), np.ascontiguousarray(dl.theta_rad[:steps])


def case_inputs(spec, om, theta, method, dof):
    from rotor_twin.reduction import build_reduced
    from rotor_twin.sim.discrete import discretize
    from rotor_twin.sim.stepper import excitation_phases
    model = build_reduced(spec, method, dof)
    disc = discretize(model, 1e-3, float(om.max()), float(om.min()), elastic=True)
    ph = excitation_phases(model.excitation, theta)
    amp = np.ascontiguousarray(model.excitation_amplitude(om), dtype=float)
    return disc, np.ascontiguousarray(ph[:, 0]), np.ascontiguousarray(amp[:, 0])   # one source: the old kernel's (k,)


def run_kernel(which, disc, om, ph, amp):
    """(states (k, N), forces (k, m), peaks |y| (m,)) of one kernel, every step stored."""
    if which == "old":
        import _kernel_before_i10 as kernel
        W = np.ascontiguousarray(disc.W)
    else:
        from rotor_twin.sim import kernel
        W = disc.W
    k, m, n2 = om.size, disc.m, disc.n_state
    q, y = np.zeros((k, n2)), np.zeros((k, m))
    mx, mn, ab = np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)
    kernel.shaft_steps(W, disc.grid_start_rad_s, disc.grid_step_rad_s, np.zeros(n2), om, ph, amp, y, q, 1, 1,
                       mx, mn, ab, 128)
    return q, y, ab


def worker(args):
    """Child process: the old kernel under this process's NUMBA_CPU_NAME, saved to ``args.worker``."""
    spec, om, theta = trajectory(args.model, args.steps)
    out = {}
    for method, dof in args.cases:
        disc, ph, amp = case_inputs(spec, om, theta, method, dof)
        q, y, ab = run_kernel("old", disc, om, ph, amp)
        out.update({f"{method}{dof}_q": q, f"{method}{dof}_y": y, f"{method}{dof}_ab": ab})
    np.savez(args.worker, **out)


def parse_cases(text):
    out = []
    for item in text.split(","):
        method, _, dof = item.partition(":")
        out.append((method, int(dof)))
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("model")
    p.add_argument("--cases", type=parse_cases, default=parse_cases("sde:20,static:20,cb:36,lumped:200"))
    p.add_argument("--steps", type=int, help="only the first STEPS steps of the scenario (default: all)")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        return worker(args)
    from rotor_twin.sim.extended import EXTENDED_MANTISSA_BITS, extended_steps, relative_errors
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CPU_NAME="generic", NUMBA_CACHE_DIR=str(Path(tmp) / "numba"))
        cases = ",".join(f"{m}:{d}" for m, d in args.cases)
        print("old kernel for a generic x86-64, in a child process ...", file=sys.stderr, flush=True)
        extra = [] if args.steps is None else ["--steps", str(args.steps)]
        child = subprocess.Popen([sys.executable, __file__, args.model, "--cases", cases, "--worker",
                                  str(Path(tmp) / "generic.npz"), *extra], env=env)
        spec, om, theta = trajectory(args.model, args.steps)
        results = {}
        for method, dof in args.cases:
            disc, ph, amp = case_inputs(spec, om, theta, method, dof)
            name = f"{method}{dof}"
            print(f"{method} {dof}: old and new kernels, then extended precision ({om.size} steps) ...",
                  file=sys.stderr, flush=True)
            res = {"old": run_kernel("old", disc, om, ph, amp), "new": run_kernel("new", disc, om, ph, amp)}
            q, y = extended_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, om, ph, amp, 128,
                                  progress=lambda k: print(f"  step {k}", file=sys.stderr, flush=True))
            res["extended"] = (q, y, np.abs(y).max(axis=0))
            results[name] = res
        if child.wait() != 0:
            raise SystemExit(f"the generic-target child process failed (status {child.returncode})")
        gen = np.load(Path(tmp) / "generic.npz")
        for name, res in results.items():
            res["old generic"] = tuple(gen[f"{name}_{part}"] for part in ("q", "y", "ab"))
    print(f"\nlongdouble mantissa: {EXTENDED_MANTISSA_BITS} bits; {om.size} steps of the paper scenario; each cell: "
          "largest difference relative to the whole array's maximum / to each component's own maximum\n")
    print("| model | quantity | new vs old | old generic vs old | old vs extended | old generic vs extended "
          "| new vs extended |")
    print("|---|---|---|---|---|---|---|")
    for name, res in results.items():
        for j, label in enumerate(("states", "forces", "peak magnitudes")):
            cells = []
            for a, b in (("new", "old"), ("old generic", "old"), ("old", "extended"), ("old generic", "extended"),
                         ("new", "extended")):
                whole, comp = relative_errors(res[a][j], res[b][j])
                cells.append(f"{whole:.1e} / {comp:.1e}")
            print(f"| {name} | {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
