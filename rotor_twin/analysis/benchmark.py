"""The paper's benchmark (Table A1, Figures 4, 8 and 9), run and timed on this machine.

Every method x DOF configuration integrates the same driveline trajectory of the scenario; the
metric is the maximum over the run of the x and y force on bearing 2 relative to the lumped-mass
200-DOF model.  Times are the median of ``repeats`` runs of the integration (driveline + shaft),
or of one run when it takes more than a second, excluding model build and JIT compilation, as the
paper's TExec excludes compilation.  A
tight-tolerance ``solve_ivp`` (Radau, rtol 1e-6) run of the lumped-mass 200-DOF model over a
window around the force peak gives the implicit-solver baseline and an accuracy check.
"""
import csv
import json
import time
from importlib import resources
from pathlib import Path

import numpy as np

from ..driveline import simulate_driveline
from ..methods import METHODS
from ..progress import Progress
from ..reduction import build_reduced
from ..sim.discrete import discretize, without_elastic
from ..sim.reference import reference_transient
from ..sim.shaft import run_shaft, warm_up
from ..units import RAD_S_TO_RPM

__all__ = ["FULL_GRID", "QUICK_GRID", "paper_table", "run_benchmark", "CONVERGED"]

FULL_GRID = {"lumped": [40, 80, 120, 160, 200], "static": [8, 12, 16, 20, 24, 32, 40, 48, 56, 64],
             "sde": [8, 12, 16, 20, 24, 32, 40, 48, 56, 64], "cb": [20, 24, 28, 32, 36, 44, 52, 60, 68],
             "cm": [16, 24, 32, 40, 48, 64, 80, 96, 128]}
QUICK_GRID = {"lumped": [40, 80, 200], "static": [8, 20, 40], "sde": [8, 12, 16, 20, 24, 32], "cb": [20, 24, 36],
              "cm": [16, 40]}
# cm's DOF counts first-order states (a conjugate pair is 2): cm 40 has the state size of sde 20
CONVERGED = 0.02        # the paper's "converged": within 2 % of the reference in x and y
LONG_RUN_S = 1.0        # a shaft run longer than this is timed once
PAPER_NAMES = {"lumped_mass": "lumped", "static_eigenmodes": "static", "speed_dependent_eigenmodes": "sde",
               "craig_bampton": "cb"}


def paper_table():
    """Table A1 of the paper as {(method, dof): (texec_s, err_x_pct, err_y_pct)}."""
    text = resources.files("rotor_twin.data").joinpath("paper_table_a1.csv").read_text()
    rows = [r for r in csv.reader(line for line in text.splitlines() if line and not line.startswith("#"))]
    return {(PAPER_NAMES[r[0]], int(r[1])): tuple(float(v) for v in r[2:]) for r in rows[1:]}


def _median_time(fn, repeats, long_s=1.0):
    """Median of ``repeats`` timed calls; one call when it alone takes longer than ``long_s``."""
    ts, out = [], None
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
        if ts[0] > long_s:
            break
    return float(np.median(ts)), out


def run_benchmark(spec, wind, t_end_s, out_dir="out/benchmark", quick=False, repeats=3, dt_s=1e-3, progress=False,
                  reference_window_s=None, grid=None):
    """Run the methods x DOF grid; write table_a1.md, figure4/8/9.png and benchmark.json to ``out_dir``.

    Returns the report dict (also written as benchmark.json).
    """
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grid = grid or (QUICK_GRID if quick else FULL_GRID)
    if 200 not in grid.get("lumped", []):
        grid = {**grid, "lumped": sorted(set(grid.get("lumped", [])) | {200})}
    configs = [(m, d) for m in METHODS for d in grid.get(m, [])]
    simulate_driveline(spec, wind, dt_s, 10 * dt_s)                         # compile
    dl_s, dl = _median_time(lambda: simulate_driveline(spec, wind, dt_s, t_end_s), repeats)
    sim_s = float(t_end_s)
    rows, series = [], {}
    with Progress(len(configs), "benchmark", enabled=None if progress else False) as bar:
        for method, dof in configs:
            tb = time.perf_counter()
            model = build_reduced(spec, method, dof)
            disc_el = discretize(model, dt_s, float(dl.omega_rad_s.max()), float(dl.omega_rad_s.min()),
                                 elastic=True)
            disc = without_elastic(disc_el)            # the timed runs: total forces only, as before
            warm_up(disc)
            build_s = time.perf_counter() - tb
            nb2 = model.n_outputs
            ela = run_shaft(disc_el, dl.omega_rad_s, dl.theta_rad)
            if ela.wall_s > LONG_RUN_S:           # one long run is timing enough: the elastic run's own
                shaft_s = ela.wall_s              # (its tables carry m more output rows; 4 % for lumped 200)
                forces, peaks = ela.forces_n[:, :nb2], ela.peak_max_n[:nb2]
            else:
                shaft_s, run = _median_time(lambda d=disc: run_shaft(d, dl.omega_rad_s, dl.theta_rad), repeats)
                forces, peaks = run.forces_n, run.peak_max_n
            if (method, dof) == ("lumped", 200):
                ref_disc = disc
            rows.append({"method": method, "dof": dof, "n_coordinates": model.n, "n_states": model.n_states,
                         "build_s": build_s,
                         "shaft_s": shaft_s, "wall_s": shaft_s + dl_s, "run_sim_ratio": (shaft_s + dl_s) / sim_s,
                         "peak_n": peaks.tolist(), "elastic_peak_n": ela.peak_max_n[nb2:].tolist(),
                         "table_mb": disc.nbytes / 1e6})
            series[(method, dof)] = forces[:, 2:6].astype(np.float32)    # bearings 2 and 3, x and y
            bar.update(note=f"{method} {dof}")
    ref = next(r for r in rows if r["method"] == "lumped" and r["dof"] == 200)
    k_peak = int(np.argmax(series[("lumped", 200)][:, 1]))
    for r in rows:
        r["err_x_pct"] = 100 * (r["peak_n"][2] / ref["peak_n"][2] - 1)
        r["err_y_pct"] = 100 * (r["peak_n"][3] / ref["peak_n"][3] - 1)
        r["elastic_b3_err_x_pct"] = 100 * (r["elastic_peak_n"][4] / ref["elastic_peak_n"][4] - 1)
        r["elastic_b3_err_y_pct"] = 100 * (r["elastic_peak_n"][5] / ref["elastic_peak_n"][5] - 1)
        r["converged"] = abs(r["err_x_pct"]) <= 100 * CONVERGED and abs(r["err_y_pct"]) <= 100 * CONVERGED
        errs = 100 * (np.array(r["peak_n"]) / np.array(ref["peak_n"]) - 1)
        r["err_all_bearings_pct"] = errs.tolist()
        r["worst_bearing_err_pct"] = float(errs[np.argmax(np.abs(errs))])
    best = {}
    for m in METHODS:
        ok = [r for r in rows if r["method"] == m and r["converged"]]
        if ok:
            b = min(ok, key=lambda r: r["wall_s"])
            b["best"] = True
            best[m] = b
    ivp = _reference(ref_disc, dl, dt_s, k_peak, reference_window_s or (0.1 if quick else 1.0), ref)
    report = {
        "scenario_sim_s": sim_s, "dt_s": dt_s, "repeats": repeats, "quick": quick,
        "driveline_s": dl_s, "peak_speed_rpm": float(dl.omega_rad_s.max() * RAD_S_TO_RPM),
        "peak_force_time_s": float(dl.t_s[k_peak]),
        "peak_force_speed_rpm": float(dl.omega_rad_s[k_peak] * RAD_S_TO_RPM),
        "reference_peak_n": {"fx": ref["peak_n"][2], "fy": ref["peak_n"][3]},
        "reference_elastic_b3_peak_n": {"fx": ref["elastic_peak_n"][4], "fy": ref["elastic_peak_n"][5]},
        "paper_reference_peak_n": {"fx": 2858.0, "fy": 3175.0}, "model": spec.name,
        "rows": rows, "best": {m: {"dof": b["dof"], "wall_s": b["wall_s"]} for m, b in best.items()},
        "solve_ivp": ivp,
    }
    if "sde" in best:
        s = best["sde"]["wall_s"]
        report["speed_ratios"] = {f"{m}_{b['dof']}_over_sde_{best['sde']['dof']}": b["wall_s"] / s
                                  for m, b in best.items() if m != "sde"}
        sde20 = next((r for r in rows if r["method"] == "sde" and r["dof"] == 20), None)
        for m, d in (("lumped", 80), ("cb", 20)):
            r = next((r for r in rows if r["method"] == m and r["dof"] == d), None)
            if r and sde20:
                report["speed_ratios"][f"{m}_{d}_over_sde_20"] = r["wall_s"] / sde20["wall_s"]
    from .benchmark_report import write_outputs
    report["benchmark_wall_s"] = time.perf_counter() - t_start
    report["table_md"] = write_outputs(report, dl, series, out, paper_table())
    report["benchmark_wall_s"] = time.perf_counter() - t_start
    (out / "benchmark.json").write_text(json.dumps({k: v for k, v in report.items() if k != "table_md"}, indent=1))
    return report


def _reference(disc, dl, dt_s, k_peak, window_s, ref_row):
    """solve_ivp (Radau, rtol 1e-6) on lumped 200 DOF (``disc``) over a window ending at the force peak."""
    model = disc.model
    n_win = int(round(window_s / dt_s))
    k1 = min(k_peak + n_win // 4, len(dl.t_s) - 1)
    k0 = max(k1 - n_win, 0)
    pre = run_shaft(disc, dl.omega_rad_s[:k0], dl.theta_rad[:k0])
    sl = slice(k0, k1 + 1)
    fast = run_shaft(disc, dl.omega_rad_s[sl], dl.theta_rad[sl], x0=pre.final_state)
    ivp = reference_transient(model, dl.t_s[sl], dl.omega_rad_s[sl], dl.theta_rad[sl], method="Radau", rtol=1e-6,
                              x0=pre.final_state)
    sim = dl.t_s[k1] - dl.t_s[k0]
    fast_per_s = ref_row["shaft_s"] / (dl.t_s[-1] - dl.t_s[0])
    return {"method": "Radau", "rtol": 1e-6, "window_s": [float(dl.t_s[k0]), float(dl.t_s[k1])],
            "wall_s": ivp.wall_s, "wall_per_sim_s": ivp.wall_s / sim,
            "extrapolated_100s_wall_s": 100 * ivp.wall_s / sim, "fast_lumped200_wall_per_sim_s": fast_per_s,
            "speedup_fast_over_ivp": (ivp.wall_s / sim) / fast_per_s,
            "window_peak_b2_ivp_n": ivp.peak_max_n[2:4].tolist(),
            "window_peak_b2_fast_n": fast.peak_max_n[2:4].tolist(),
            "window_peak_b2_rel_diff": (fast.peak_max_n[2:4] / ivp.peak_max_n[2:4] - 1).tolist(), "nfev": ivp.nfev}
