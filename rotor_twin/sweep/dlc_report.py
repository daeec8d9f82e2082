"""Outputs of ``sweep --dlc``: Parquet tables of the cases, lifetime DELs and load spectra, ``dlc.json``, plots.

Files in the output directory:

- ``cases.parquet`` / ``cases.csv``: one row per run (as a plain sweep, plus ``name``, ``group``,
  ``kind`` and ``weight``, its lifetime repetitions);
- ``lifetime.parquet``: per bearing, axis and scope (each DLC group, and ``total``): ``del_n``,
  ``damage`` and the group's ``share`` of the total sum n S^m;
- ``load_duration.parquet``: per scope and channel, each force bin [``force_lo_n``, ``force_hi_n``):
  lifetime ``hours``, ``revolutions`` and the ``mean_speed_rpm`` in it (revolutions / time);
- ``range_mean.parquet``: per scope and channel, each (range, mean) bin: lifetime ``cycles``;
- ``dlc.json``: the settings, the occurrence table, the lifetime and what ran;
- ``load_duration.png``, ``range_mean.png``, ``del_by_group.png`` (:mod:`rotor_twin.analysis.dlc_plots`).
"""
import json
from pathlib import Path

from .report import case_rows, sweep_json

__all__ = ["lifetime_rows", "duration_rows", "range_mean_rows", "write_dlc_outputs"]


def lifetime_rows(life):
    """Flat rows of :func:`~rotor_twin.sweep.dlc.dlc_lifetime`: bearing, axis, scope, del_n, damage, share."""
    rows = []
    for b in life["bearings"]:
        for axis in ("fx", "fy"):
            for g in life["groups"]:
                e = b[axis]["groups"][g]
                rows.append({"bearing": b["name"], "axis": axis, "scope": g, "del_n": e["del_n"],
                             "damage": e["damage"], "share": e["share"]})
            t = b[axis]["total"]
            rows.append({"bearing": b["name"], "axis": axis, "scope": "total", "del_n": t["del_n"],
                         "damage": t["damage"], "share": 1.0})
    return rows


def duration_rows(spectra):
    """Flat rows of the lifetime load-duration / load-revolution distributions."""
    w = spectra["force_bin_n"]
    rows = []
    for scope, per in spectra["duration"].items():
        for ch, d in zip(spectra["channels"], per):
            for b, h, r in zip(d["bin"], d["hours"], d["revs"]):
                rows.append({"scope": scope, "channel": ch, "force_lo_n": b * w, "force_hi_n": (b + 1) * w,
                             "hours": h, "revolutions": r,
                             "mean_speed_rpm": r / (h * 60.0) if h > 0 else 0.0})
    return rows


def range_mean_rows(spectra):
    """Flat rows of the lifetime rainflow range-mean matrices."""
    wr, wm = spectra["range_bin_n"], spectra["mean_bin_n"]
    rows = []
    for scope, per in spectra["range_mean"].items():
        for ch, d in zip(spectra["channels"], per):
            for ri, mi, n in zip(d["range_bin"], d["mean_bin"], d["cycles"]):
                rows.append({"scope": scope, "channel": ch, "range_lo_n": ri * wr, "range_hi_n": (ri + 1) * wr,
                             "mean_lo_n": mi * wm, "mean_hi_n": (mi + 1) * wm, "cycles": n})
    return rows


def _parquet(rows, path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    pq.write_table(pa.Table.from_pylist(rows), path)


def write_dlc_outputs(results, weights, life, spectra, settings, info, out_dir):
    """Write the tables, ``dlc.json`` and the plots into ``out_dir``; returns the JSON document."""
    import csv

    from ..analysis.dlc_plots import plot_del_by_group, plot_load_duration, plot_range_mean
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        from ..config import ConfigError
        raise ConfigError("rotor-twin sweep writes Parquet with pyarrow: pip install 'rotor_twin[sweep]'") from None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [{"name": r["name"], "group": r["group"], "kind": r["kind"], "weight": w, **row}
            for r, w, row in zip(results, weights, case_rows(results))]
    _parquet(rows, out / "cases.parquet")
    with open(out / "cases.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        for row in rows:
            wr.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    _parquet(lifetime_rows(life), out / "lifetime.parquet")
    _parquet(duration_rows(spectra), out / "load_duration.parquet")
    _parquet(range_mean_rows(spectra), out / "range_mean.parquet")
    doc = sweep_json(results, life, settings, info)
    doc["cases"] = [{"name": r["name"], "group": r["group"], "kind": r["kind"], "weight": w, **c}
                    for r, w, c in zip(results, weights, doc["cases"])]
    (out / "dlc.json").write_text(json.dumps(doc, indent=1) + "\n")
    title = settings.get("title", "")
    plot_load_duration(spectra, out / "load_duration.png", title=title)
    plot_range_mean(spectra, out / "range_mean.png", title=title)
    plot_del_by_group(life, out / "del_by_group.png", title=title)
    return doc
