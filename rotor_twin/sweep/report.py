"""Sweep outputs: one row per case as Parquet and CSV, ``sweep.json``, and the plots."""
import csv
import json
from pathlib import Path

__all__ = ["case_rows", "write_tables", "sweep_json", "write_outputs", "CASE_KEYS"]

CASE_KEYS = ("wind_m_s", "seed", "mean_wind_m_s", "sigma_wind_m_s", "max_speed_rpm", "mean_power_w", "cut_out",
             "restarts", "stopped_fraction")
BEARING_KEYS = ("z_m", "fx_peak_n", "fy_peak_n", "del_fx_n", "del_fy_n", "damage_fx", "damage_fy",
                "sum_fx_n_m", "sum_fy_n_m")
TASK_KEYS = ("worker_pid", "model_built", "build_s", "wall_s", "peak_rss_mb")


def case_rows(results):
    """Flat rows: the case keys, then ``<bearing>_<key>`` for every bearing (no run-time details)."""
    rows = []
    for r in results:
        row = {k: r[k] for k in CASE_KEYS}
        for b in r["bearings"]:
            row.update({f"{b['name']}_{k}": b[k] for k in BEARING_KEYS})
        rows.append(row)
    return rows


def write_tables(results, out_dir):
    """``cases.parquet`` (pyarrow) and ``cases.csv`` (floats written with repr: exact)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        from ..config import ConfigError
        raise ConfigError("rotor-twin sweep writes Parquet with pyarrow: pip install 'rotor_twin[sweep]'") from None
    rows = case_rows(results)
    out = Path(out_dir)
    pq.write_table(pa.Table.from_pylist(rows), out / "cases.parquet")
    with open(out / "cases.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for row in rows:
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})


def sweep_json(results, life, settings, info):
    """The ``sweep.json`` document: settings, ``cases``, ``lifetime``, and what ran (``tasks``, ``workers``)."""
    cases = [{"wind_m_s": r["wind_m_s"], "seed": r["seed"], **{k: r[k] for k in CASE_KEYS[2:]},
              "bearings": [{k: b[k] for k in ("name", *BEARING_KEYS)} for b in r["bearings"]]} for r in results]
    workers = {}
    for r in results:
        w = workers.setdefault(str(r["worker_pid"]), {"cases": 0, "models_built": 0, "peak_rss_mb": 0.0})
        w["cases"] += 1
        w["models_built"] += int(r["model_built"])
        w["peak_rss_mb"] = max(w["peak_rss_mb"], r["peak_rss_mb"])
    return {"settings": settings, "engine": info["engine"], "wall_s": info["wall_s"],
            "worker_processes": info.get("worker_processes", 0), "cases": cases,
            "lifetime": life, "workers": workers,
            "tasks": [{k: r[k] for k in ("wind_m_s", "seed", *TASK_KEYS)} for r in results]}


def write_outputs(results, life, settings, info, out_dir):
    """Write the tables, ``sweep.json`` and the two plots into ``out_dir``; returns the JSON document."""
    from ..analysis.sweep_plots import plot_sweep
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_tables(results, out)
    doc = sweep_json(results, life, settings, info)
    (out / "sweep.json").write_text(json.dumps(doc, indent=1) + "\n")
    plot_sweep(results, out / "del_vs_wind.png", "del", title=settings.get("title", ""))
    plot_sweep(results, out / "peak_vs_wind.png", "peak", title=settings.get("title", ""))
    return doc
