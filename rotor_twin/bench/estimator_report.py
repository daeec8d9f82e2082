"""Tables and figures of ``rotor-twin benchmark-estimator`` (:mod:`rotor_twin.bench.estimator`'s result).

:func:`markdown` gives the accuracy table (one row per scenario, case, method, bearing and axis,
open loop beside), the per-run table (NIS, identification, SNR) and the targets met or missed;
:func:`write_outputs` writes ``estimator_table.csv``, ``estimator_runs.csv``, ``estimator.md``,
``estimator.json`` and the PNGs to a directory.
"""
import csv
import json
import math
from pathlib import Path

import numpy as np

from .estimator import TARGETS

__all__ = ["markdown", "write_outputs", "json_ready", "target_checks"]

ROW_KEYS = ("scenario", "case", "method", "dof", "bearing", "axis", "measured", "nrmse", "nrmse_open_loop",
            "del_error", "del_error_open_loop", "del_true_n", "rms_true_n", "target", "meets")
RUN_KEYS = ("scenario", "case", "method", "dof", "mean_nis", "n_sensors", "nis_windows", "nis_fraction",
            "nis_target", "amplitude_error", "phase_error_deg", "amplitude_std_rel", "phase_std_deg",
            "speed_rpm", "snr", "wall_s")


def _pct(v):
    return "-" if v is None or not np.isfinite(v) else f"{100 * v:.2f}"


def target_checks(result):
    """List of dicts: each target of the issue the result can show, its value(s) and whether it is met."""
    out = []
    m = TARGETS["method"]
    for case, kind, lim in (("A", True, TARGETS["A_measured"]), ("A", False, TARGETS["A_unmeasured"]),
                            ("B", True, TARGETS["B_measured"])):
        rows = [r for r in result["rows"] if r["method"] == m and r["case"] == case and r["measured"] == kind]
        if rows:
            worst = max(max(r["nrmse"], abs(r["del_error"])) for r in rows)
            out.append({"target": f"case {case}, {m}, {'measured' if kind else 'unmeasured'} bearings: NRMSE and "
                                  f"|DEL error| <= {lim:.0%}", "worst": worst, "met": bool(worst <= lim),
                        "failing": sorted({f"{r['scenario']} {r['bearing']}.f{r['axis']}" for r in rows
                                           if max(r["nrmse"], abs(r["del_error"])) > lim})})
    ident = [s for s in result["runs"] if s["scenario"] == "const" and s["case"] == "A" and s["method"] == m]
    for s in ident:
        out.append({"target": f"identification at 8.6 rpm, end of the run: |amplitude error| "
                              f"<= {TARGETS['amplitude']:.0%}, |phase error| <= {TARGETS['phase_deg']:g} deg",
                    "worst": [s["amplitude_error"], s["phase_error_deg"]],
                    "met": bool(abs(s["amplitude_error"]) <= TARGETS["amplitude"]
                                and abs(s["phase_error_deg"]) <= TARGETS["phase_deg"]), "failing": []})
    nis = [s for s in result["runs"] if s["nis_target"] is not None]
    if nis:
        bad = [s for s in nis if not s["nis_fraction"] >= TARGETS["nis_fraction"]]
        out.append({"target": f"NIS in its 95 % band in >= {TARGETS['nis_fraction']:.0%} of 10 s windows, {m}, "
                              f"cases {', '.join(TARGETS['nis_cases'])}",
                    "worst": min(s["nis_fraction"] for s in nis), "met": not bad,
                    "failing": [f"{s['scenario']} {s['case']} ({s['nis_fraction']:.0%})" for s in bad]})
    return out


def markdown(result):
    """The result as markdown: targets, the accuracy table and the run table."""
    st = result["settings"]
    lines = [f"Truth {st['truth'][0]} {st['truth'][1]}; twins "
             + ", ".join(f"{a} {b}" for a, b in st["methods"])
             + f"; accelerometers {st['noise_std']:g} m/s^2 at {1 / st['dt_s']:g} Hz; scored from "
               f"{st['score_from_s']:g} s; model_error {st['noise']['model_error']:g}, amplitude walk "
               f"{st['noise']['amplitude_walk_per_sqrt_s']:g}/sqrt(s). NRMSE of the dynamic force (each series minus "
               f"its mean over the scored window), DEL error = DEL(est)/DEL(truth) - 1, in %.", "",
             "| target | worst | met | failing |", "|---|---|---|---|"]
    for t in target_checks(result):
        w = t["worst"]
        w = (f"{100 * w[0]:+.2f} %, {w[1]:+.2f} deg" if isinstance(w, list) else f"{100 * w:.2f} %")
        lines.append(f"| {t['target']} | {w} | {'yes' if t['met'] else 'NO'} | {', '.join(t['failing'][:8])} |")
    lines += ["", "| scenario | case | method | bearing | axis | sensor | NRMSE % | open loop % | DEL err % | "
                  "open loop % | target % |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['scenario']} | {r['case']} | {r['method']} {r['dof']} | {r['bearing']} | {r['axis']} | "
                     f"{'yes' if r['measured'] else 'no'} | {_pct(r['nrmse'])} | {_pct(r['nrmse_open_loop'])} | "
                     f"{_pct(r['del_error'])} | {_pct(r['del_error_open_loop'])} | "
                     f"{_pct(r['target'])} |")
    lines += ["", "| scenario | case | method | mean NIS | of | 10 s windows in band | amplitude err % | "
                  "phase err deg | amplitude std % | speed rpm | SNR per channel |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in result["runs"]:
        snr = ", ".join(f"{k} {v:.3g}" for k, v in s["snr"].items())
        lines.append(f"| {s['scenario']} | {s['case']} | {s['method']} {s['dof']} | {s['mean_nis']:.3f} | "
                     f"{s['n_sensors']} | {s['nis_fraction']:.0%} of {s['nis_windows']} | "
                     f"{100 * s['amplitude_error']:+.2f} | {s['phase_error_deg']:+.2f} | "
                     f"{100 * s['amplitude_std_rel']:.2f} | {s['speed_rpm'][0]:.2f}-{s['speed_rpm'][1]:.2f} | {snr} |")
    return "\n".join(lines)


def json_ready(result):
    """The result without its plot series, as JSON-serialisable plain values."""
    def clean(v):
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, (np.floating, float)):
            return None if not math.isfinite(v) else float(v)
        if isinstance(v, np.integer):
            return int(v)
        return v
    return clean({k: v for k, v in result.items() if k != "series"} | {"targets": target_checks(result)})


def _pick(series, scenario_order, case, method):
    for sc in scenario_order:
        if (sc, case, method) in series:
            return sc, series[(sc, case, method)]
    return None, None


def write_outputs(result, out_dir):
    """Write the tables, the JSON and the figures to ``out_dir``; returns the list of paths written."""
    from ..analysis.estimator_plots import plot_forces_zoom, plot_identification, plot_nis
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    with open(out / "estimator_table.csv", "w", newline="") as f:
        w = csv.DictWriter(f, ROW_KEYS)
        w.writeheader()
        w.writerows({k: r[k] for k in ROW_KEYS} for r in result["rows"])
    with open(out / "estimator_runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, RUN_KEYS)
        w.writeheader()
        w.writerows({k: (json.dumps(s[k]) if isinstance(s[k], (dict, list)) else s[k]) for k in RUN_KEYS}
                    for s in result["runs"])
    (out / "estimator.md").write_text(markdown(result) + "\n")
    (out / "estimator.json").write_text(json.dumps(json_ready(result), indent=1) + "\n")
    files += [out / n for n in ("estimator_table.csv", "estimator_runs.csv", "estimator.md", "estimator.json")]
    series = result["series"]
    methods = [m for m, _ in result["settings"]["methods"]]
    main = methods[0]
    sc, s = _pick(series, ("turb11", "turb14", "turb8", "const", "ramp"), "A", main)
    if s is not None:
        measured = {r["bearing"] for r in result["rows"] if r["case"] == "A" and r["measured"]}
        labels = [lab for lab in s["force_labels"] if lab.split(".")[0] not in measured and lab.endswith("fx")]
        labels = labels[:2] or list(s["force_labels"][:1])
        p = out / "estimator_forces.png"
        plot_forces_zoom(s, labels, p, f"{sc}, case A, {main}: force at unmeasured bearings "
                                       f"(truth vs open loop vs estimate)")
        files.append(p)
    sc, _ = _pick(series, ("ramp", "const", "turb11", "turb8", "turb14"), "A", main)
    if sc is not None:
        runs = {f"{m} {d}": series[(sc, "A", m)] for m, d in result["settings"]["methods"] if (sc, "A", m) in series}
        p = out / "estimator_identification.png"
        plot_identification(runs, p, f"{sc}, case A (truth x1.3, +45 deg): identified excitation")
        files.append(p)
    panels = {f"{sc} {c} {m}": s for (sc, c, m), s in series.items() if m == main and c in ("A", "hard")}
    if panels:
        p = out / "estimator_nis.png"
        plot_nis(panels, p, f"NIS of {main} (healthy cases), mean over windows, against the 95 % chi-square band")
        files.append(p)
    return [str(f) for f in files]
