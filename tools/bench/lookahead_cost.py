"""What the look-ahead costs beside the twin's ticks, ROS-free, in one process and one run.

Runs the twin as twin_node's loop does in plant mode (TwinCore + TwinHealth, a 10 ms tick on a
steady clock, sleeping until the next tick) for ``--duration`` s twice: without the look-ahead,
then with a :class:`~rotor_twin.twin.lookahead_worker.LookAheadWorker` offered a snapshot every
second (its runs in the worker thread, kernels without the GIL).  Prints the CPU of each phase
(process time over wall time), the worker's own thread CPU, the ratio with / without, the tick
work p50 / p99 of both phases, late ticks (> 1.5 periods since the previous one) and skipped
runs.  ``--json`` for a machine-readable line.

    python tools/bench/lookahead_cost.py --duration 30 --members 16
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from rotor_twin.config import load_model  # noqa: E402
from rotor_twin.resources import default_model_path  # noqa: E402
from rotor_twin.sim.envelope import build_envelope_tables  # noqa: E402
from rotor_twin.twin.build import build_twin  # noqa: E402
from rotor_twin.twin.health import TwinHealth  # noqa: E402
from rotor_twin.twin.lookahead import ForecastInputs, LookAhead, LookAheadSettings  # noqa: E402
from rotor_twin.twin.lookahead_worker import LookAheadWorker  # noqa: E402
from rotor_twin.twin.settings import TwinSettings  # noqa: E402
from rotor_twin.units import RPM_TO_RAD_S  # noqa: E402

TICK_NS = 10_000_000


def phase(twin, settings, duration_s, worker=None):
    """Tick in real time for ``duration_s``; (cpu fraction, tick work (n,) [s], late ticks, ticks)."""
    core = twin.core
    health = TwinHealth(settings, twin.bearing_names, twin.forecast_speeds_rad_s, twin.forecast_amplitude_n)
    core.reset(core.t_ns, 8.6 * RPM_TO_RAD_S, 11.0)
    n = int(duration_s / (TICK_NS * 1e-9))
    work = np.empty(n)
    late = 0
    t0_wall, t0_cpu = time.perf_counter(), time.process_time()
    start_ns = time.monotonic_ns()
    last = None
    wind = 11.0
    for k in range(n):
        target = start_ns + (k + 1) * TICK_NS
        while (now := time.monotonic_ns()) < target:
            time.sleep(max((target - now) * 1e-9 - 2e-4, 0.0))
        if last is not None and now - last > 1.5 * TICK_NS:
            late += 1
        last = now
        a = time.perf_counter()
        wind = 11.0 + np.sin(k * 0.001)
        out = core.advance(core.t_ns + TICK_NS, wind_m_s=wind)
        health.after_tick(out, forecast=k % 10 == 0)
        if worker is not None:
            if k % 100 == 0:
                worker.offer(out.t_ns, core.snapshot(), ForecastInputs(wind_m_s=wind))
            worker.poll()
        work[k] = time.perf_counter() - a
    cpu = (time.process_time() - t0_cpu) / (time.perf_counter() - t0_wall)
    return cpu, work, late, n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds per phase (default 30)")
    ap.add_argument("--members", type=int, default=16)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    settings = TwinSettings(mode="plant")
    twin = build_twin(load_model(default_model_path()), settings)
    tables = build_envelope_tables(twin.model, settings.max_speed_rpm * RPM_TO_RAD_S)
    la = LookAhead(tables, 30e3, twin.health.channels, LookAheadSettings(members=args.members), twin.core.params)
    worker = LookAheadWorker(la)
    worker.offer(0, twin.core.snapshot(), ForecastInputs(10.0))         # compile before measuring
    worker.wait_idle(120.0)
    worker.poll()
    base = phase(twin, settings, args.duration)
    busy0, fin0 = worker.busy_s, worker.finished
    off0, skip0 = worker.offered, worker.skipped
    with_la = phase(twin, settings, args.duration, worker)
    worker.wait_idle(30.0)
    worker.close()
    runs = worker.finished - fin0
    res = {"members": args.members, "duration_s": args.duration,
           "cpu_without": base[0], "cpu_with": with_la[0], "ratio": with_la[0] / base[0],
           "worker_cpu_per_run_ms": (worker.busy_s - busy0) / max(runs, 1) * 1e3,
           "runs": runs, "offered": worker.offered - off0, "skipped": worker.skipped - skip0,
           "tick_work_us_without": [float(np.percentile(base[1], q) * 1e6) for q in (50, 99)],
           "tick_work_us_with": [float(np.percentile(with_la[1], q) * 1e6) for q in (50, 99)],
           "late_without": base[2], "late_with": with_la[2], "ticks": base[3]}
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"CPU of the loop without the look-ahead {100 * res['cpu_without']:.2f} % of a core, with it "
          f"{100 * res['cpu_with']:.2f} % (ratio {res['ratio']:.2f}); worker {res['worker_cpu_per_run_ms']:.1f} ms CPU "
          f"per run of {args.members} members, {res['runs']} runs, {res['skipped']} skipped")
    print(f"tick work p50/p99 without {res['tick_work_us_without'][0]:.0f}/{res['tick_work_us_without'][1]:.0f} us, "
          f"with {res['tick_work_us_with'][0]:.0f}/{res['tick_work_us_with'][1]:.0f} us; late ticks "
          f"{res['late_without']} / {res['late_with']} of {res['ticks']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
