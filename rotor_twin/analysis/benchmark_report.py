"""Benchmark outputs: table_a1.md (ours beside the paper's) and Figures 4, 8 and 9 as PNG."""
import os
import platform

import numpy as np

from ..methods import METHODS
from ..units import RAD_S_TO_RPM, RAD_TO_DEG
from .plots import new_figure, save

__all__ = ["write_outputs", "machine_description"]

ORDER = METHODS
LABEL = {"lumped": "lumped mass", "static": "static eigenmodes (4.3 rpm)", "sde": "speed-dependent eigenmodes",
         "cb": "Craig-Bampton", "cm": "complex modes (DOF = states)"}
COLOR = {"lumped": "tab:blue", "static": "tab:gray", "sde": "tab:red", "cb": "tab:green", "cm": "tab:purple"}


def machine_description():
    """CPU model and core count, for the record."""
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def _fmt(v, spec):
    return "" if v is None else format(v, spec)


def table_markdown(report, paper):
    rows = report["rows"]
    ref = report["reference_peak_n"]
    lines = [
        "# Table A1, reproduced",
        "",
        f"Machine: {machine_description()}. Scenario: {report['scenario_sim_s']:g} s simulated, fixed step "
        f"{report['dt_s'] * 1e3:g} ms (exact discretisation), times = median of {report['repeats']} runs of the "
        "integration (driveline + shaft; a shaft run over 1 s is timed once, on the tables that also carry the "
        "elastic-part rows), build and JIT compilation excluded.",
        "",
        f"Reference (lumped mass, 200 DOF): peak bearing-2 force **{ref['fx']:.0f} N (x), {ref['fy']:.0f} N (y)** "
        f"at t = {report['peak_force_time_s']:.2f} s, {report['peak_force_speed_rpm']:.2f} rpm (peak speed "
        f"{report['peak_speed_rpm']:.2f} rpm). The paper's reference: 2858 N (x), 3175 N (y): see 'Which force does "
        "the paper plot?' below.",
        "",
        "| method | DOF | states | run/sim (ours) | wall s (ours) | err x % (ours) | err y % (ours) "
        "| worst bearing % (ours) | run/sim (paper) | err x % (paper) | err y % (paper) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for m in ORDER:
        for r in (r for r in rows if r["method"] == m):
            p = paper.get((m, r["dof"]))
            best = "**" if r.get("best") else ""
            lines.append(
                f"| {LABEL[m]} | {best}{r['dof']}{best} | {r.get('n_states', '')} "
                f"| {best}{r['run_sim_ratio']:.2e}{best} | {r['wall_s']:.4f} "
                f"| {r['err_x_pct']:+.2f} | {r['err_y_pct']:+.2f} | {r['worst_bearing_err_pct']:+.2f} "
                f"| {_fmt(p and p[0] / 100, '.3f')} | {_fmt(p and p[1], '+.2f')} | {_fmt(p and p[2], '+.2f')} |")
    lines += ["", "Bold: the most efficient configuration of each method within 2 % of the reference in x and y "
              "(the paper's criterion, bearing 2). 'worst bearing': the largest error of the peak force over all "
              "four bearings and both axes. 'states': first-order states integrated (2 per coordinate of a "
              "second-order model); for cm the DOF column counts states too, so cm 40 has the state size of "
              "SDE 20. The paper has no cm rows: complex modes are its future work."]
    if report.get("speed_ratios"):
        lines += ["", "Speed ratios (wall time / SDE wall time): " + ", ".join(
            f"{k.replace('_over_', ' : ')} = {v:.2f}" for k, v in report["speed_ratios"].items()) +
            " (the paper: lumped 80 : SDE 20 = 5.0, CB 20 : SDE 20 = 2.4)."]
    ivp = report["solve_ivp"]
    d = ivp["window_peak_b2_rel_diff"]
    lines += ["", f"solve_ivp ({ivp['method']}, rtol {ivp['rtol']:g}) on the lumped-mass 200-DOF model over "
              f"t = {ivp['window_s'][0]:.2f}-{ivp['window_s'][1]:.2f} s: {ivp['wall_per_sim_s']:.1f} s of wall time "
              f"per simulated second (about {ivp['extrapolated_100s_wall_s'] / 3600:.1f} h for the 100 s scenario); "
              f"the fast integrator on the same model: {ivp['fast_lumped200_wall_per_sim_s'] * 1e3:.1f} ms per "
              f"simulated second, {ivp['speedup_fast_over_ivp']:.0f}x faster. Peak bearing-2 force in the window, "
              f"fast vs solve_ivp: {100 * d[0]:+.4f} % (x), {100 * d[1]:+.4f} % (y)."]
    ela = report["reference_elastic_b3_peak_n"]
    lines += ["", "Which force does the paper plot? The total force at bearing 2 above is about ten times the "
              "paper's 2858 / 3175 N. The elastic part K x alone at bearing 3 (z = 8 m), the case study's "
              f"hypothesis, peaks at {ela['fx']:.0f} N (x) and {ela['fy']:.0f} N (y) over this run: the hypothesis "
              "does not explain the paper's numbers either: it fits the steady state at 10.9 rpm (rotor-twin harmonic "
              "--speeds-rpm 10.9: 2896 N, 3277 N at bearing 3), but over the run it peaks in the passages through "
              "the 6.6 rpm resonance. The total force above is right for this model: it equals the steady-state "
              "amplitude at the peak speed (rotor-twin harmonic --speeds-rpm 11.27; test_sim.py checks it)."]
    return "\n".join(lines) + "\n"


def figure4(dl, path):
    fig, ax = new_figure(4, 1, figsize=(8, 9), sharex=True)
    ax[0].plot(dl.t_s, dl.wind_m_s, color="tab:blue", label="wind")
    ax[0].plot(dl.t_s, dl.wind_filtered_m_s, color="tab:cyan", ls="--", label="filtered (rotor)")
    ax[0].set_ylabel("wind [m/s]")
    ax[0].legend(fontsize=8)
    ax[1].plot(dl.t_s, dl.omega_rad_s * RAD_S_TO_RPM, color="tab:red")
    ax[1].set_ylabel("shaft speed [rpm]")
    ax[1].axhline(dl.omega_rad_s.max() * RAD_S_TO_RPM, color="k", lw=0.5, ls=":")
    ax[2].plot(dl.t_s, dl.pitch_rad * RAD_TO_DEG, color="tab:green")
    ax[2].set_ylabel("pitch [deg]")
    ax[3].plot(dl.t_s, dl.power_w / 1e6, color="tab:purple")
    ax[3].set_ylabel("electric power [MW]")
    ax[3].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(f"Scenario (paper Fig. 4): peak speed {dl.omega_rad_s.max() * RAD_S_TO_RPM:.2f} rpm")
    save(fig, path)


def figure8(report, paper, path):
    fig, axes = new_figure(1, 2, figsize=(13, 5), sharex=True)
    for a, key, title in ((axes[0], "err_x_pct", "horizontal force, bearing 2"),
                          (axes[1], "err_y_pct", "vertical force, bearing 2")):
        for m in ORDER:
            rs = [r for r in report["rows"] if r["method"] == m]
            if not rs:
                continue
            x = [r["run_sim_ratio"] for r in rs]
            a.semilogx(x, [r[key] for r in rs], "-o", color=COLOR[m], ms=4, label=f"{LABEL[m]} (ours)")
            for r in rs:
                if r.get("best"):
                    a.plot(r["run_sim_ratio"], r[key], "o", ms=13, mfc="none", mec=COLOR[m], mew=2)
            pp = sorted((d, v) for (pm, d), v in paper.items() if pm == m)
            if pp:
                j = 1 if key == "err_x_pct" else 2
                a.semilogx([v[0] / 100 for _, v in pp], [v[j] for _, v in pp], ":", marker="x", color=COLOR[m], ms=4,
                           alpha=0.55, label=f"{LABEL[m]} (paper, Simscape)")
        a.axhspan(-2, 2, color="k", alpha=0.06)
        a.axhline(0, color="k", lw=0.6)
        a.set_xlabel("run time / simulated time [-]")
        a.set_ylabel("error vs lumped mass 200 DOF [%]")
        a.set_title(title)
        a.set_ylim(-25, 25)
        a.grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=7, loc="lower right")
    fig.suptitle("Error versus run/sim time ratio (paper Fig. 8); circles: most efficient within 2 %; "
                 "shaded: +-2 %")
    save(fig, path)


def _envelope(t, y, bin_s):
    """Peak |y| in consecutive bins of ``bin_s``: (bin centres, (bins, columns))."""
    dt = t[1] - t[0]
    n = max(int(round(bin_s / dt)), 1)
    k = (len(t) // n) * n
    env = np.abs(y[:k]).reshape(-1, n, y.shape[1]).max(axis=1)
    return t[:k].reshape(-1, n).mean(axis=1), env


def figure9(report, dl, series, path, zoom_s=0.1):
    """Paper Fig. 9: speed and bearing-force envelopes of the best configurations, the static model and
    the reference over the run, plus a zoom on the oscillation at the force peak."""
    picks = [("lumped", 200)] + [(m, b["dof"]) for m, b in report["best"].items() if (m, b["dof"]) != ("lumped", 200)]
    for d in (20, 40):
        if ("static", d) in series and ("static", d) not in picks:
            picks.append(("static", d))
            break
    fig, ax = new_figure(5, 1, figsize=(11, 13), sharex=False)
    ax[0].plot(dl.t_s, dl.omega_rad_s * RAD_S_TO_RPM, color="k")
    ax[0].set_ylabel("shaft speed [rpm]")
    titles = ("bearing 2, |fx| envelope [kN]", "bearing 2, |fy| envelope [kN]", "bearing 3, |fx| envelope [kN]")
    for (m, d) in picks:
        if (m, d) not in series:
            continue
        tb, env = _envelope(dl.t_s, series[(m, d)].astype(float), 0.25)
        ref = (m, d) == ("lumped", 200)
        for j, col in enumerate((0, 1, 2)):
            ax[j + 1].plot(tb, env[:, col] / 1e3, "--" if ref else "-", color=COLOR[m], lw=2.2 if ref else 1.2,
                           alpha=0.9, label=f"{LABEL[m]}, {d} DOF")
    for j, title in enumerate(titles):
        ax[j + 1].set_ylabel(title, fontsize=8)
    ax[1].legend(fontsize=7, ncol=2)
    k_peak = int(round(report["peak_force_time_s"] / report["dt_s"]))
    n = int(round(zoom_s / report["dt_s"]))
    sl = slice(max(k_peak - n // 2, 0), k_peak + n // 2)
    for (m, d) in picks:
        if (m, d) in series:
            ref = (m, d) == ("lumped", 200)
            ax[4].plot(dl.t_s[sl], series[(m, d)][sl, 0] / 1e3, "--" if ref else "-", color=COLOR[m],
                       lw=2.2 if ref else 1.2)
    ax[4].set_ylabel("bearing 2 fx at the peak [kN]", fontsize=8)
    ax[4].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle("Bearing forces over the scenario (paper Fig. 9): 0.25 s envelopes, and the oscillation at the peak")
    save(fig, path)


def figure_states(report, path):
    """Error of SDE and cm at equal state size: bearing 2 (the paper's metric) and the worst bearing."""
    fig, axes = new_figure(1, 2, figsize=(12, 4.8))
    for a, title, err in ((axes[0], "bearing 2 (max of x, y)",
                           lambda r: max(abs(r["err_x_pct"]), abs(r["err_y_pct"]))),
                          (axes[1], "worst of all bearings and axes", lambda r: abs(r["worst_bearing_err_pct"]))):
        for m in ("sde", "cm", "cb", "lumped"):
            rs = sorted((r for r in report["rows"] if r["method"] == m and not (m == "lumped" and r["dof"] == 200)),
                        key=lambda r: r["n_states"])
            if rs:
                a.semilogy([r["n_states"] for r in rs], [max(err(r), 1e-4) for r in rs], "-o", color=COLOR[m],
                           ms=4, lw=2.0 if m in ("sde", "cm") else 0.8, alpha=1.0 if m in ("sde", "cm") else 0.5,
                           label=LABEL[m].replace(" (DOF = states)", ""))
        a.axhline(2.0, color="k", lw=0.6, ls="--")
        a.axhline(0.1, color="k", lw=0.6, ls=":")
        a.set_xlabel("first-order states integrated")
        a.set_ylabel("|error| vs lumped mass 200 DOF [%] (floor 1e-4)")
        a.set_title(title)
        a.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{report.get('model', '')}: error at equal state size (dashed 2 %, dotted 0.1 %)")
    save(fig, path)


def write_outputs(report, dl, series, out, paper):
    """Write table_a1.md and the figures; return the table's markdown."""
    md = table_markdown(report, paper)
    (out / "table_a1.md").write_text(md)
    figure4(dl, out / "figure4.png")
    figure8(report, paper, out / "figure8.png")
    figure9(report, dl, series, out / "figure9.png")
    figure_states(report, out / "figure_states.png")
    return md
