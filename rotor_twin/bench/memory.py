"""Peak memory of long transient runs: ``rotor-twin bench-memory`` (issue 8, bounded memory).

Writes turbulent wind records of the requested lengths (a fixed seed, so every machine gets the
same records), runs ``rotor-twin simulate MODEL --method sde --dof 20 --scenario <record>`` as a
separate process for each length, with and without ``--out``, and reports each run's peak RSS
(the child's own ``ru_maxrss``, from ``os.wait4``) and wall time.  The claim under test: the
peak does not grow with simulated time (the longest run within 1.3 x of the shortest).

The work of each run is reported beside it: the simulated time and peak bearing forces of the
child's own ``--json`` summary and, with ``--out`` (.csv or .npz), the rows the file holds and its
last time.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["turbulent_wind", "write_wind_csv", "peak_rss_of", "rows_written", "main"]


def turbulent_wind(duration_s, mean_m_s=11.0, intensity=0.15, time_constant_s=10.0, dt_s=0.1, seed=8):
    """A turbulent wind record: mean plus first-order (Ornstein-Uhlenbeck) turbulence, fixed seed.

    Returns (t_s, v_m_s), shape (n,), sampled every ``dt_s``; the standard deviation is
    ``intensity x mean`` and the speed is kept in [0, 24] m/s (below the 10 MW model's cut-out).
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / dt_s)) + 1
    a = np.exp(-dt_s / time_constant_s)
    sigma = intensity * mean_m_s
    e = rng.standard_normal(n) * sigma * np.sqrt(1.0 - a * a)
    u = np.empty(n)
    u[0] = 0.0
    for k in range(1, n):
        u[k] = a * u[k - 1] + e[k]
    return dt_s * np.arange(n), np.clip(mean_m_s + u, 0.0, 24.0)


def write_wind_csv(path, duration_s, **kw):
    """Write :func:`turbulent_wind` as a ``time_s,wind_m_s`` CSV; returns the path."""
    t, v = turbulent_wind(duration_s, **kw)
    np.savetxt(path, np.column_stack([t, v]), delimiter=",", header="time_s,wind_m_s", comments="", fmt="%.6g")
    return Path(path)


def peak_rss_of(cmd, env=None):
    """Run ``cmd``; return (exit status, peak RSS of that process [MB], wall [s], stderr tail, stdout)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as out:       # not a pipe: nothing reads it until the child has ended
        p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.PIPE, env=env)
        err = p.stderr.read().decode(errors="replace")
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read().decode(errors="replace")
    return p.returncode, usage.ru_maxrss / 1024.0, time.perf_counter() - t0, err.strip().splitlines()[-1:], text


def rows_written(path):
    """(rows, last time [s]) of a ``simulate --out`` file (.csv, .npz); (None, None) for other formats."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":                       # a header line, then one line per row
        with open(path, "rb") as f:
            lines = sum(block.count(b"\n") for block in iter(lambda: f.read(1 << 20), b""))
            f.seek(max(0, f.tell() - 4096))
            last = f.read().splitlines()[-1]
        return lines - 1, (float(last.split(b",")[0]) if lines > 1 else None)
    if suffix == ".npz":
        with np.load(path) as z:
            t_s = z["t_s"]
        return int(t_s.shape[0]), (float(t_s[-1]) if t_s.shape[0] else None)
    return None, None


def _summary(stdout):
    """The work in a ``simulate --json`` summary: simulated time [s] and each bearing's peak |fx|, |fy| [N]."""
    try:
        s = json.loads(stdout)
    except ValueError:
        return {"sim_s": None, "peaks_n": None}
    return {"sim_s": s["sim_s"], "peaks_n": [[b["fx_peak_n"], b["fy_peak_n"]] for b in s["bearings"]]}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="rotor-twin bench-memory", description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default=None, help="model file (default: the 10 MW model)")
    ap.add_argument("--durations", default="600,3600,7200", help="record lengths [s] (default 600,3600,7200)")
    ap.add_argument("--out-suffix", default=".csv", choices=(".csv", ".npz", ".mcap"),
                    help="format of the --out runs (default .csv)")
    ap.add_argument("--work", default="out/bench_memory", help="directory for the records and outputs")
    ap.add_argument("--keep", action="store_true", help="keep the output files")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from ..resources import default_model_path
    model = args.model or str(default_model_path())
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    durations = [float(d) for d in args.durations.split(",")]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    base = [sys.executable, "-m", "rotor_twin", "simulate", model, "--method", "sde", "--dof", "20", "--json"]
    rows = []
    peak_rss_of(base + ["--t-end", "1"], env)                     # compile / load the numba cache first
    for d in durations:
        wind = write_wind_csv(work / f"wind_{d:g}s.csv", d)
        for with_out in (False, True):
            out = work / f"run_{d:g}s{args.out_suffix}"
            cmd = base + ["--scenario", str(wind)] + (["--out", str(out)] if with_out else [])
            code, rss, wall, err, text = peak_rss_of(cmd, env)
            size = out.stat().st_size if with_out and out.exists() else 0
            n_rows, last_s = rows_written(out) if size else (None, None)
            rows.append({"sim_s": d, "out": args.out_suffix if with_out else "", "exit": code, "peak_rss_mb": rss,
                         "wall_s": wall, "out_mb": size / 1e6, "stderr": err, "simulated": _summary(text),
                         "out_rows": n_rows, "out_last_t_s": last_s})
            if with_out and not args.keep:
                out.unlink(missing_ok=True)
            if not args.json:
                print(f"{d:7g} s  {'--out ' + args.out_suffix if with_out else 'no --out':>11}  exit {code}  "
                      f"peak RSS {rss:7.1f} MB  wall {wall:6.1f} s" + (f"  file {size / 1e6:.0f} MB" if size else "")
                      + (f", {n_rows} rows to {last_s:g} s" if n_rows else "")
                      + (f"  {err}" if code else ""), flush=True)
    ratios = {}
    for kind in ("", args.out_suffix):
        sel = [r for r in rows if r["out"] == kind]
        ratios[kind or "no_out"] = sel[-1]["peak_rss_mb"] / sel[0]["peak_rss_mb"]
    load = os.getloadavg()
    report = {"model": model, "rows": rows, "longest_over_shortest": ratios, "loadavg": load,
              "cpus": os.cpu_count()}
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print("peak RSS, longest / shortest run: " + ", ".join(f"{k} {v:.3f}x" for k, v in ratios.items())
              + f"  (load average {load[0]:.1f} on {os.cpu_count()} CPUs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
