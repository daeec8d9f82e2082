"""Plots of the fatigue DLC set: load-duration and load-revolution distributions, range-mean matrices, DEL by group.

Inputs are the plain dicts of :func:`rotor_twin.sweep.dlc.dlc_spectra` and
:func:`rotor_twin.sweep.dlc.dlc_lifetime` (this module imports nothing of the sweep).
"""
import numpy as np

__all__ = ["plot_load_duration", "plot_range_mean", "plot_del_by_group"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_load_duration(spectra, path, title=""):
    """Per channel: lifetime hours (bars, log) and mean shaft speed (line) in each force bin, total scope."""
    plt = _plt()
    chans = spectra["channels"]
    w = spectra["force_bin_n"]
    cols = 2
    rows = -(-len(chans) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.2 * cols, 3.0 * rows), squeeze=False)
    for c, ch in enumerate(chans):
        ax = axes[c // cols][c % cols]
        d = spectra["duration"]["total"][c]
        lo = np.asarray(d["bin"], dtype=float) * w / 1e3
        hours = np.asarray(d["hours"])
        revs = np.asarray(d["revs"])
        ax.bar(lo, hours, width=w / 1e3, align="edge", color="tab:blue", alpha=0.7, label="hours")
        ax.set_yscale("log")
        ax.set_ylabel("lifetime hours in bin")
        ax.set_title(ch)
        ax.grid(alpha=0.3)
        ax2 = ax.twinx()
        speed = np.divide(revs, hours * 60.0, out=np.zeros_like(revs), where=hours > 0)
        ax2.plot(lo + 0.5 * w / 1e3, speed, ".-", color="tab:red", ms=3, label="mean speed")
        ax2.set_ylabel("mean shaft speed [rpm]", color="tab:red")
        if c == 0:
            ax.legend(loc="upper left", fontsize=8)
            ax2.legend(loc="upper right", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel(f"bearing force [kN] (bins of {w / 1e3:g} kN)")
    for c in range(len(chans), rows * cols):
        axes[c // cols][c % cols].set_visible(False)
    total_h = sum(spectra["duration"]["total"][0]["hours"])
    total_r = sum(spectra["duration"]["total"][0]["revs"])
    fig.suptitle(f"{title} load-duration distribution: {total_h:.4g} h, {total_r:.4g} revolutions over the life")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_range_mean(spectra, path, channel=None, title=""):
    """Lifetime rainflow range-mean matrix (log10 cycles) of one channel (default the second bearing's fx)."""
    plt = _plt()
    chans = spectra["channels"]
    c = chans.index(channel) if channel is not None else min(2, len(chans) - 1)
    d = spectra["range_mean"]["total"][c]
    wr, wm = spectra["range_bin_n"], spectra["mean_bin_n"]
    ri, mi, n = (np.asarray(d[k]) for k in ("range_bin", "mean_bin", "cycles"))
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    if n.size:
        grid = np.full((mi.max() - mi.min() + 1, ri.max() - ri.min() + 1), np.nan)
        grid[mi - mi.min(), ri - ri.min()] = np.log10(np.maximum(n, 1e-300))
        ext = (ri.min() * wr / 1e3, (ri.max() + 1) * wr / 1e3, mi.min() * wm / 1e3, (mi.max() + 1) * wm / 1e3)
        im = ax.imshow(grid, origin="lower", aspect="auto", extent=ext, cmap="viridis")
        fig.colorbar(im, ax=ax, label="log10 lifetime cycles")
    ax.set_xlabel(f"range [kN] (bins of {wr / 1e3:g} kN)")
    ax.set_ylabel(f"mean [kN] (bins of {wm / 1e3:g} kN)")
    ax.set_title(f"{title} rainflow range-mean matrix, {chans[c]}\n{n.sum():.4g} cycles over the life", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_del_by_group(life, path, title=""):
    """Per bearing and axis: lifetime DEL of each DLC group and of the total (bars)."""
    plt = _plt()
    groups = life["groups"]
    labels = [f"{b['name']}.{ax}" for b in life["bearings"] for ax in ("fx", "fy")]
    x = np.arange(len(labels))
    width = 0.8 / (len(groups) + 1)
    fig, ax = plt.subplots(figsize=(max(7.0, 1.2 * len(labels)), 4.2))
    for j, g in enumerate([*groups, "total"]):
        vals = [(b[a]["total"] if g == "total" else b[a]["groups"][g])["del_n"] / 1e3
                for b in life["bearings"] for a in ("fx", "fy")]
        ax.bar(x + (j - len(groups) / 2) * width, vals, width, label=f"DLC {g}" if g != "total" else "total",
               color="black" if g == "total" else None)
    ax.set_xticks(x, labels, rotation=30)
    ax.set_ylabel(f"lifetime DEL at {life['f_eq_hz']:g} Hz [kN]")
    ax.set_title(f"{title} lifetime DEL per DLC group over {life['years']:g} years")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
