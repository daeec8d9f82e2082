"""PNG plots of results (matplotlib, Agg backend; imported only when a plot is asked for)."""
import numpy as np

from ..units import RAD_S_TO_RPM

__all__ = ["plot_campbell", "plot_mode_shapes", "plot_harmonic", "new_figure", "save"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def new_figure(*args, **kwargs):
    """``plt.subplots`` on the Agg backend."""
    return _plt().subplots(*args, **kwargs)


def save(fig, path):
    """Save a figure as PNG (150 dpi) and close it."""
    fig.savefig(path, dpi=150, bbox_inches="tight")
    _plt().close(fig)


def plot_campbell(result, path, title="Campbell diagram", f_max_hz=None):
    """Campbell diagram like paper Fig. 6: tracked modes and the p x speed excitation line."""
    rpm = result.speeds_rad_s * RAD_S_TO_RPM
    ncols = 2 if result.damped else 1
    fig, axes = new_figure(1, ncols, figsize=(8.5 * ncols, 6), squeeze=False,
                           gridspec_kw={"wspace": 0.35} if ncols > 1 else None)
    ax = axes[0, 0]
    cmap = _plt().get_cmap("tab20")
    for j in range(result.frequencies_hz.shape[1]):
        ax.plot(rpm, result.frequencies_hz[:, j], "-", color=cmap(j % 20), lw=1.4, label=f"mode {j + 1}")
    line = result.pole_multiple * result.speeds_rad_s / (2 * np.pi)
    ax.plot(rpm, line, "k--", lw=1.5, label=f"{result.pole_multiple}x speed")
    for _mode, s in result.crossings():
        ax.plot(s * RAD_S_TO_RPM, result.pole_multiple * s / (2 * np.pi), "ko", ms=5, mfc="none")
    low = result.frequencies_hz[:, :min(8, result.frequencies_hz.shape[1])]
    top = f_max_hz or max(1.05 * float(np.nanmax(line)), float(np.nanmax(low)))
    ax.set_ylim(0, top)
    ax.set_xlim(rpm[0], rpm[-1])
    ax.set_xlabel("shaft speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(title + (" (damped)" if result.damped else " (undamped: K(\u03a9), M)"))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if result.damped:
        ax2 = axes[0, 1]
        for j in range(result.damping_ratio.shape[1]):
            ax2.semilogy(rpm, np.maximum(result.damping_ratio[:, j], 1e-6), "-", color=cmap(j % 20), lw=1.2)
        ax2.set_xlabel("shaft speed [rpm]")
        ax2.set_ylabel("damping ratio [-]")
        ax2.set_title("damping ratio of the tracked modes")
        ax2.grid(alpha=0.3, which="both")
    save(fig, path)


def plot_mode_shapes(shapes, path, title=None):
    """Mode shapes like paper Fig. 7: x and y displacement along z, one panel per mode."""
    m = len(shapes.frequencies_hz)
    ncols = 2 if m > 1 else 1
    nrows = int(np.ceil(m / ncols))
    fig, axes = new_figure(nrows, ncols, figsize=(11, 2.3 * nrows), squeeze=False, sharex=True)
    for j in range(nrows * ncols):
        ax = axes[j // ncols, j % ncols]
        if j >= m:
            ax.axis("off")
            continue
        ax.plot(shapes.z_m, shapes.x[j], "-", color="tab:blue", lw=1.6, label="x (horizontal)")
        ax.plot(shapes.z_m, shapes.y[j], "-", color="tab:red", lw=1.6, label="y (vertical)")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(f"mode {j + 1}: {shapes.frequencies_hz[j]:.2f} Hz ({shapes.dominant_axis()[j]}-dominant)",
                     fontsize=9)
        ax.set_ylim(-1.1, 1.1)
        ax.grid(alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("z [m]")
    fig.suptitle(title or f"Undamped mode shapes at {shapes.speed_rad_s * RAD_S_TO_RPM:.2f} rpm", fontsize=11)
    save(fig, path)


def plot_harmonic(result, path, title="Steady-state bearing forces"):
    """Bearing-force amplitudes over speed, one line per bearing and axis."""
    rpm = result.speeds_rad_s * RAD_S_TO_RPM
    fig, axes = new_figure(1, 2, figsize=(12, 4.5), sharey=True)
    for b, z in enumerate(result.bearing_z_m):
        for a, ax in enumerate(axes):
            ax.semilogy(rpm, result.amplitude_n[:, 2 * b + a], "-o", ms=2, label=f"bearing {b + 1} (z = {z:g} m)")
    for a, ax in enumerate(axes):
        ax.set_title(("horizontal (x)", "vertical (y)")[a])
        ax.set_xlabel("shaft speed [rpm]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("force amplitude [N]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    save(fig, path)
