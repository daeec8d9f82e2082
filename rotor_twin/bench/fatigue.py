"""Per-tick cost of the twin's online fatigue counting: ``python -m rotor_twin.bench.fatigue [TICKS] [--json]``.

Runs the live twin's core (SDE 20 modes, dt 0.5 ms, 100 Hz ticks = 20 steps, follow mode at
8.6 rpm) and, in the same loop, the fatigue monitor on every tick's per-step forces.  Prints per
tick: the core's integration, the monitor's update, the limit (one bare rainflow kernel pass over
the same 20 x 8 samples: the work that cannot be avoided; and the same for the monitor's three
counters side by side), the monitor's report (done at the publish rate, 1 Hz by default) and the
ratios, all measured in one run, and the work done: steps integrated and samples counted.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from ..units import RPM_TO_RAD_S

__all__ = ["bench_fatigue", "main"]


def bench_fatigue(model, fatigue_spec, ticks=20000, warm_up_ticks=100, dt_s=5e-4, tick_s=0.01, speed_rpm=8.6,
                  report_reps=200, keep_forces=False):
    """Time ``ticks`` ticks of ``TwinCore.advance`` + ``FatigueMonitor.update`` against bare rainflow passes.

    Parameters
    ----------
    model : ReducedModel
    fatigue_spec : FatigueSpec
        S-N curves and f_eq (the model file's ``fatigue`` section).
    ticks, warm_up_ticks : int
        Timed ticks, and ticks before them (compile or load the kernels; also counted and fed).
    dt_s, tick_s : float
        Integration step and tick period [s]; a tick integrates ``tick_s // dt_s`` steps.
    speed_rpm : float
        Shaft speed held in follow mode [rpm].
    report_reps : int
        Timed calls of ``FatigueMonitor.report`` (the publish-rate work).
    keep_forces : bool
        Also return every sample fed to the monitor, shape (samples, m) [N] (small runs: tests).

    Returns
    -------
    dict
        Timings per tick [us] (``core_advance_us``, ``fatigue_update_us``, ``bare_kernel_pass_us``,
        ``bare_three_counters_us``, ``report_us``) and their ratios; the work done: ``ticks``,
        ``steps_per_tick`` (what a tick should integrate), ``steps`` (what the timed ticks integrated,
        from ``TickOutput.steps``), ``core_steps`` (the core's own step count, warm-up included),
        ``samples`` (rows fed to the monitor), ``run_sums`` (the monitor's sum n S^m over the run per
        channel, residue included), ``channels``, ``wohler_m``; ``load`` (os.getloadavg).
    """
    from ..fatigue.online import FatigueMonitor, FatigueSettings
    from ..fatigue.rainflow import StreamingRainflow
    from ..twin.core import TwinCore
    core = TwinCore(model, dt_s, 25.7 * RPM_TO_RAD_S)
    core.record_steps = True
    tick_ns = int(round(tick_s * 1e9))                      # ROS time: integer ns
    names = tuple(model.bearing_labels[2 * b].split(".")[0] for b in range(len(model.bearing_z_m)))
    mon = FatigueMonitor(names, fatigue_spec, FatigueSettings(window_s=60.0, blocks=10), core.dt_s)
    bare = StreamingRainflow(2 * len(names), 4.0)
    bare3 = StreamingRainflow(6 * len(names), 4.0)         # the monitor's three counters side by side
    w = speed_rpm * RPM_TO_RAD_S
    kept = []
    for k in range(1, warm_up_ticks + 1):                  # warm-up: compile or load the kernels
        out = core.advance(k * tick_ns, omega_rad_s=w)
        mon.update(out.t_s, out.step_forces_n)
        bare.feed(out.step_forces_n)
        bare3.feed(np.tile(out.step_forces_n, 3))
        if keep_forces:
            kept.append(out.step_forces_n.copy())
    mon.report()
    t_core = t_mon = t_bare = t_bare3 = 0.0
    steps = samples = 0
    for k in range(warm_up_ticks + 1, warm_up_ticks + ticks + 1):
        a = time.perf_counter()
        out = core.advance(k * tick_ns, omega_rad_s=w)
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
        steps += out.steps
        samples += len(out.step_forces_n)
        if keep_forces:
            kept.append(out.step_forces_n.copy())
    a = time.perf_counter()
    for _ in range(report_reps):
        mon.report()
    t_rep = (time.perf_counter() - a) / max(report_reps, 1)
    ticks = max(ticks, 1)
    res = {"ticks": ticks, "steps_per_tick": tick_ns // core.dt_ns, "steps": steps, "core_steps": core.k,
           "samples": samples, "channels": len(mon.channels),
           "run_sums": mon.rf.finish_sums(mon.run).tolist(), "wohler_m": mon.m.tolist(),
           "core_advance_us": 1e6 * t_core / ticks, "fatigue_update_us": 1e6 * t_mon / ticks,
           "bare_kernel_pass_us": 1e6 * t_bare / ticks, "bare_three_counters_us": 1e6 * t_bare3 / ticks,
           "report_us": 1e6 * t_rep,
           "update_over_core": t_mon / t_core if t_core else float("nan"),
           "update_over_bare": t_mon / t_bare if t_bare else float("nan"),
           "update_over_bare_three": t_mon / t_bare3 if t_bare3 else float("nan"),
           "stack_depth_max": int(mon.rf.top[mon.life].max()), "load": list(os.getloadavg())}
    if keep_forces:
        res["forces"] = np.concatenate(kept) if kept else np.zeros((0, len(mon.channels)))
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m rotor_twin.bench.fatigue", description=__doc__.splitlines()[0])
    ap.add_argument("ticks", nargs="?", type=int, default=20000, help="timed ticks (default 20000)")
    ap.add_argument("--method", default="sde")
    ap.add_argument("--dof", type=int, default=20)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    if a.ticks < 1:
        ap.error(f"ticks: must be a positive integer, got {a.ticks}")
    from ..config import load_model
    from ..reduction import build_reduced
    from ..resources import default_model_path
    from ..twin.cache import ModelCache
    spec = load_model(default_model_path())
    model = ModelCache().get_or_build(("model", spec.sha256, a.method, a.dof),
                                      lambda: build_reduced(spec, a.method, a.dof))
    res = bench_fatigue(model, spec.fatigue, a.ticks)
    if a.json:
        json.dump(res, sys.stdout, indent=1)
        print()
        return 0
    print(f"{res['ticks']} ticks of {res['steps_per_tick']} steps, {res['channels']} channels "
          f"({a.method}-{a.dof}); work: {res['steps']} steps integrated, {res['samples']} samples counted:")
    print(f"  core advance      {res['core_advance_us']:8.1f} us/tick")
    print(f"  fatigue update    {res['fatigue_update_us']:8.1f} us/tick  ({100 * res['update_over_core']:.1f} % of the "
          f"core; {res['update_over_bare']:.2f} x one bare kernel pass, {res['update_over_bare_three']:.2f} x three)")
    print(f"  limit: bare kernel passes {res['bare_kernel_pass_us']:.1f} us (one counter), "
          f"{res['bare_three_counters_us']:.1f} us (three, as the monitor keeps)")
    print(f"  report (1 Hz)     {res['report_us']:8.1f} us each (residue depth {res['stack_depth_max']})")
    print(f"  (one run; load average {res['load'][0]:.2f}, {os.cpu_count()} cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
