"""A sweep's parallel efficiency: the same cases on 1 and on 2 workers, one run after the other.

Each run is a fresh process (as ``rotor-twin sweep`` is), so every run pays the start-up a user
pays: the model's preparation, the cluster, the workers' start.  ``--cluster`` runs the cases on a
separately started ``dask scheduler`` with ``dask worker`` processes instead of a LocalCluster
(the workers are started once; the first sweep on a new worker pays its imports).  Prints one
JSON line per run and then the best wall times, the efficiency 1-worker wall / (2 x 2-worker
wall) and whether every run's table was identical.  Quote ``uptime`` beside the numbers.

    python tools/bench/sweep_scaling.py --repeats 3
    python tools/bench/sweep_scaling.py --repeats 2 --cluster
"""
import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = "4:24:2"          # 11 speeds x 2 seeds = 22 cases of 600 s (660 s simulated each)


def one_run(args, workers=None, scheduler=None):
    from rotor_twin.config import load_model
    from rotor_twin.resources import config_path
    from rotor_twin.sweep import SweepSettings, case_list, run_sweep
    from rotor_twin.sweep.cli import parse_wind_speeds
    from rotor_twin.sweep.report import case_rows
    settings = SweepSettings(spec=load_model(config_path("turbine_10mw.yaml")), duration_s=args.duration)
    cases = case_list(parse_wind_speeds(args.wind_speeds), args.seeds)
    load = open("/proc/loadavg").read().split()[0]
    t0 = time.perf_counter()
    res, info = run_sweep(settings, cases, workers=workers, scheduler=scheduler)
    wall = time.perf_counter() - t0
    busiest = max(sum(r["wall_s"] for r in res if r["worker_pid"] == p) for p in {r["worker_pid"] for r in res})
    return {"workers": info["workers"], "wall_s": round(wall, 2), "outside_cases_s": round(wall - busiest, 2),
            "case_s": round(sum(r["wall_s"] for r in res) / len(res), 3), "load": float(load),
            "rows": case_rows(res)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--wind-speeds", default=CASES)
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--duration", type=float, default=600.0)
    p.add_argument("--cluster", action="store_true", help="a separately started dask scheduler and workers")
    p.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)     # a single run, in this process
    p.add_argument("--scheduler", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one is not None or args.scheduler:
        print(json.dumps(one_run(args, workers=args.one, scheduler=args.scheduler)))
        return 0
    same = ["--wind-speeds", args.wind_speeds, "--seeds", str(args.seeds), "--duration", str(args.duration)]
    runs = []

    def run(*extra):
        out = subprocess.run([sys.executable, __file__, *same, *extra], check=True, capture_output=True, text=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        runs.append(r)
        print(json.dumps({k: v for k, v in r.items() if k != "rows"}), flush=True)

    if args.cluster:
        with _cluster() as (address, add_worker):
            for _n in (1, 2):
                add_worker()
                for _ in range(args.repeats):
                    run("--scheduler", address)
    else:
        for _ in range(args.repeats):
            for n in (1, 2):
                run("--one", str(n))
    best = {n: min(r["wall_s"] for r in runs if r["workers"] == n) for n in (1, 2)}
    print(json.dumps({"best_wall_s": best, "efficiency": round(best[1] / (2 * best[2]), 3),
                      "tables_identical": all(r["rows"] == runs[0]["rows"] for r in runs)}))
    return 0


class _cluster:
    """``dask scheduler`` and, one by one, ``dask worker`` processes; SIGTERM to all on exit."""

    def __enter__(self):
        self.dir = Path(tempfile.mkdtemp())
        f = self.dir / "scheduler.json"
        self.procs = [self._start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(f))]
        while not (f.exists() and f.stat().st_size):
            time.sleep(0.05)
        self.address = json.loads(f.read_text())["address"]
        return self.address, self.add_worker

    def _start(self, *args):
        return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)

    def add_worker(self):
        from distributed import Client
        self.procs.append(self._start("worker", self.address, "--nthreads", "1", "--host", "127.0.0.1",
                                      "--no-dashboard"))
        with Client(self.address) as c:
            c.wait_for_workers(len(self.procs) - 1, timeout=120)

    def __exit__(self, *exc):
        for proc in self.procs[::-1]:
            proc.send_signal(signal.SIGTERM)
        for proc in self.procs[::-1]:
            proc.wait(timeout=60)


if __name__ == "__main__":
    sys.exit(main())
