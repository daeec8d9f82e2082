"""Plots of a load-case sweep: DEL or peak force against mean wind speed per bearing, with the seeds' spread."""
import numpy as np

__all__ = ["plot_sweep"]


def plot_sweep(results, path, what="del", title=""):
    """One panel per bearing: each seed as a dot, the seed mean as a line and the min-max band, fx and fy.

    ``what`` is 'del' (DEL at f_eq over the case) or 'peak' (largest |force|).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    nb = len(results[0]["bearings"])
    speeds = np.array(sorted({r["wind_m_s"] for r in results}))
    keys = {"del": ("del_fx_n", "del_fy_n", "DEL at f_eq [kN]"),
            "peak": ("fx_peak_n", "fy_peak_n", "peak |force| [kN]")}[what]
    cols = 2 if nb > 1 else 1
    rows = -(-nb // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 3.4 * rows), squeeze=False, sharex=True)
    for b in range(nb):
        ax = axes[b // cols][b % cols]
        bearing = results[0]["bearings"][b]
        for key, colour, label in ((keys[0], "tab:blue", "x (horizontal)"), (keys[1], "tab:red", "y (vertical)")):
            per = [np.array([r["bearings"][b][key] for r in results if r["wind_m_s"] == v]) / 1e3 for v in speeds]
            for v, vals in zip(speeds, per):
                ax.plot(np.full(vals.size, v), vals, ".", color=colour, alpha=0.45, ms=4)
            ax.fill_between(speeds, [p.min() for p in per], [p.max() for p in per], color=colour, alpha=0.15)
            ax.plot(speeds, [p.mean() for p in per], "-", color=colour, label=f"{label}, mean of seeds")
        ax.set_title(f"{bearing['name']} (z = {bearing['z_m']:g} m)")
        ax.set_ylabel(keys[2])
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
        if b == 0:
            ax.legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("hub-height mean wind speed [m/s]")
    n_seeds = max(sum(1 for r in results if r["wind_m_s"] == v) for v in speeds)
    fig.suptitle(f"{title} {'DEL' if what == 'del' else 'peak bearing force'} vs wind speed "
                 f"({n_seeds} seeds per speed; band = min-max)".strip())
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
