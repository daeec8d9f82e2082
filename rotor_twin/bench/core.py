"""What one live tick of the ROS-free core costs, against the kernel doing the same steps alone.

``python -m rotor_twin.bench.core`` builds (or loads from the model cache) the default model,
SDE-20, and times :meth:`TwinCore.advance` for a 100 Hz tick (20 steps of 0.5 ms) in follow mode
at 8.6 rpm, and in the same run the limit: :func:`~rotor_twin.sim.kernel.shaft_steps` over the
same 20 steps with every array prepared beforehand.  The two are interleaved, so load on the
machine hits both alike; the ratio is the number to compare between machines.
"""
import argparse
import os
import timeit

import numpy as np

from ..units import RPM_TO_RAD_S

__all__ = ["bench_core"]


def bench_core(model, dt_s=5e-4, tick_s=0.01, speed_rpm=8.6, number=2000, repeats=15):
    """Best and median time per tick [us] of ``TwinCore.advance`` and of the bare kernel call.

    Returns a dict: ``advance_us`` and ``kernel_us`` (best, median), ``ratio`` (best / best),
    ``steps`` per tick and ``load`` (os.getloadavg); the work done: ``ticks`` (calls of ``advance``,
    warm-up included), ``core_steps`` (the steps the core integrated over them, its own count: should
    be ``ticks x steps``), ``kernel_calls`` and ``kernel_steps`` (the steps one bare call wrote
    outputs for, in a last call with an output buffer and otherwise the same arguments).
    """
    from ..sim.kernel import shaft_steps
    from ..twin.core import TwinCore
    w = speed_rpm * RPM_TO_RAD_S
    core = TwinCore(model, dt_s, max(2 * w, 1.0))
    tick_ns = int(round(tick_s * 1e9))
    steps = tick_ns // core.dt_ns
    d = core.disc
    x = np.zeros(2 * d.n)
    om = np.full(steps, w)
    ph = np.ascontiguousarray(np.stack([np.mod(e.pole_multiple * w * dt_s * np.arange(steps), 2 * np.pi)
                                        for e in model.excitation], axis=-1))
    amp = np.ascontiguousarray(model.excitation_amplitude(om), dtype=float)
    y0, q0 = np.zeros((0, d.m)), np.zeros((0, 2 * d.n))
    mx, mn, ab = np.zeros(d.m), np.zeros(d.m), np.zeros(d.m)
    t = [0]

    def tick():
        t[0] += tick_ns
        core.advance(t[0], omega_rad_s=w)

    calls = [0]

    def bare(y=y0):
        calls[0] += 1
        shaft_steps(d.W, d.grid_start_rad_s, d.grid_step_rad_s, x, om, ph, amp, y, q0, 1, 1, mx, mn, ab, 128, d.band)

    for _ in range(100):
        tick()
        bare()
    res = {"advance": [], "kernel": []}
    for _ in range(repeats):
        for name, fn in (("advance", tick), ("kernel", bare)):
            res[name].append(timeit.timeit(fn, number=number) / number * 1e6)
    out = {f"{k}_us": (float(min(v)), float(np.median(v))) for k, v in res.items()}
    y = np.full((steps, d.m), np.nan)
    bare(y)                                   # the work of one bare call: the rows it wrote
    out.update(ratio=out["advance_us"][0] / out["kernel_us"][0], steps=int(steps), load=os.getloadavg(),
               ticks=t[0] // tick_ns, core_steps=int(core.k), kernel_calls=calls[0],
               kernel_steps=int(np.isfinite(y).all(axis=1).sum()))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="sde")
    ap.add_argument("--dof", type=int, default=20)
    ap.add_argument("--number", type=int, default=2000, help="ticks per timing")
    ap.add_argument("--repeats", type=int, default=15, help="timings of each")
    a = ap.parse_args(argv)
    from ..config import load_model
    from ..reduction import build_reduced
    from ..resources import config_path
    from ..twin.cache import ModelCache
    spec = load_model(config_path("turbine_10mw.yaml"))
    model = ModelCache().get_or_build(("model", spec.sha256, a.method, a.dof),
                                      lambda: build_reduced(spec, a.method, a.dof))
    r = bench_core(model, number=a.number, repeats=a.repeats)
    print(f"TwinCore.advance, {a.method}-{a.dof}, {r['steps']} steps per tick: "
          f"best {r['advance_us'][0]:.1f} us, median {r['advance_us'][1]:.1f} us")
    print(f"kernel alone (same steps, arrays ready): best {r['kernel_us'][0]:.1f} us, "
          f"median {r['kernel_us'][1]:.1f} us")
    print(f"ratio {r['ratio']:.2f} (one run; load {r['load'][0]:.2f}, {os.cpu_count()} cores)")
    print(f"work: {r['ticks']} ticks, {r['core_steps']} steps integrated by the core; {r['kernel_calls']} bare "
          f"kernel calls of {r['kernel_steps']} steps")


if __name__ == "__main__":
    main()
