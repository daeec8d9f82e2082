"""Per-tick cost of the twin's online fatigue counting: ``python -m rotor_twin.bench.fatigue``.

Runs the live twin's core (SDE 20 modes, dt 0.5 ms, 100 Hz ticks = 20 steps, follow mode at
8.6 rpm) and, in the same loop, the fatigue monitor on every tick's per-step forces.  Prints per
tick: the core's integration, the monitor's update, the limit (one bare rainflow kernel pass over
the same 20 x 8 samples: the work that cannot be avoided; and the same for the monitor's three
counters side by side), the monitor's report (done at the publish rate, 1 Hz by default) and the
ratios, all measured in one run.
"""
import json
import sys
import time

import numpy as np

__all__ = ["main"]


def main(argv=None):
    from ..config import load_model
    from ..fatigue.online import FatigueMonitor, FatigueSettings
    from ..fatigue.rainflow import StreamingRainflow
    from ..reduction import build_reduced
    from ..resources import default_model_path
    from ..twin.core import TwinCore
    from ..units import RPM_TO_RAD_S
    ticks = int(argv[0]) if argv else 20000
    spec = load_model(default_model_path())
    model = build_reduced(spec, "sde", 20)
    core = TwinCore(model, 5e-4, 25.7 * RPM_TO_RAD_S)
    core.record_steps = True
    names = tuple(model.bearing_labels[2 * b].split(".")[0] for b in range(len(model.bearing_z_m)))
    mon = FatigueMonitor(names, spec.fatigue, FatigueSettings(window_s=60.0, blocks=10), 5e-4)
    bare = StreamingRainflow(2 * len(names), 4.0)
    bare3 = StreamingRainflow(6 * len(names), 4.0)         # the monitor's three counters side by side
    w = 8.6 * RPM_TO_RAD_S
    for k in range(1, 101):                                 # warm-up: compile or load the kernels
        out = core.advance(k * 0.01, omega_rad_s=w)
        mon.update(out.t_s, out.step_forces_n)
        bare.feed(out.step_forces_n)
        bare3.feed(np.tile(out.step_forces_n, 3))
    mon.report()
    t_core = t_mon = t_bare = t_bare3 = 0.0
    for k in range(101, ticks + 101):
        a = time.perf_counter()
        out = core.advance(k * 0.01, omega_rad_s=w)
        b = time.perf_counter()
        mon.update(out.t_s, out.step_forces_n)
        c = time.perf_counter()
        bare.feed(out.step_forces_n)
        d = time.perf_counter()
        bare3.feed(np.tile(out.step_forces_n, 3))
        e = time.perf_counter()
        t_bare3 += e - d
        t_core += b - a
        t_mon += c - b
        t_bare += d - c
    reps = 200
    a = time.perf_counter()
    for _ in range(reps):
        mon.report()
    t_rep = (time.perf_counter() - a) / reps
    res = {"ticks": ticks, "steps_per_tick": out.steps, "channels": 2 * len(names),
           "core_advance_us": 1e6 * t_core / ticks, "fatigue_update_us": 1e6 * t_mon / ticks,
           "bare_kernel_pass_us": 1e6 * t_bare / ticks, "bare_three_counters_us": 1e6 * t_bare3 / ticks,
           "report_us": 1e6 * t_rep,
           "update_over_core": t_mon / t_core, "update_over_bare": t_mon / t_bare,
           "stack_depth_max": int(mon.rf.top[mon.life].max())}
    if "--json" in (argv or []):
        json.dump(res, sys.stdout, indent=1)
        print()
        return
    print(f"{ticks} ticks of {out.steps} steps, {res['channels']} channels:")
    print(f"  core advance      {res['core_advance_us']:8.1f} us/tick")
    print(f"  fatigue update    {res['fatigue_update_us']:8.1f} us/tick  ({100 * res['update_over_core']:.1f} % of the "
          f"core; {res['update_over_bare']:.2f} x one bare kernel pass, {res['bare_kernel_pass_us']:.1f} us)")
    print(f"  limit: bare kernel passes {res['bare_kernel_pass_us']:.1f} us (one counter), "
          f"{res['bare_three_counters_us']:.1f} us (three, as the monitor keeps)")
    print(f"  report (1 Hz)     {res['report_us']:8.1f} us each (residue depth {res['stack_depth_max']})")


if __name__ == "__main__":
    main([a for a in sys.argv[1:] if a != "--json"] + (["--json"] if "--json" in sys.argv else []))
