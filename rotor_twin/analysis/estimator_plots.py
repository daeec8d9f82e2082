"""PNG plots of the estimator benchmark (``rotor-twin benchmark-estimator``): plain arrays in, files out.

Each function takes the ``series`` dicts :func:`rotor_twin.bench.estimator.score` keeps (decimated
time series and a full-rate zoom of the forces) and writes one figure.
"""
import numpy as np

from .plots import new_figure, save

__all__ = ["plot_forces_zoom", "plot_identification", "plot_nis"]


def plot_forces_zoom(series, labels, path, title):
    """Truth, open loop and estimate (+-2 sigma) of the force rows ``labels`` over the zoom window.

    Parameters
    ----------
    series : dict
        ``zoom_t_s`` (k,), ``zoom_truth_n``, ``zoom_estimate_n``, ``zoom_open_loop_n``, ``zoom_std_n`` (k, mf) [N],
        ``force_labels`` (mf,).
    labels : sequence of str
        Force rows to plot (one panel each), e.g. ``("bearing_1.fx", "bearing_4.fx")``.
    """
    fig, axes = new_figure(len(labels), 1, figsize=(9, 2.8 * len(labels)), sharex=True, squeeze=False)
    t = series["zoom_t_s"]
    for ax, lab in zip(axes[:, 0], labels):
        j = series["force_labels"].index(lab)
        est, sd = series["zoom_estimate_n"][:, j], series["zoom_std_n"][:, j]
        ax.fill_between(t, (est - 2 * sd) / 1e3, (est + 2 * sd) / 1e3, color="tab:blue", alpha=0.25, lw=0,
                        label="estimate +-2 sigma")
        ax.plot(t, series["zoom_truth_n"][:, j] / 1e3, "k-", lw=2.2, label="truth (lumped mass 200)")
        ax.plot(t, series["zoom_open_loop_n"][:, j] / 1e3, "-", color="tab:orange", lw=1.2, label="open-loop twin")
        ax.plot(t, est / 1e3, "--", color="tab:blue", lw=1.4, label="estimate")
        ax.set_ylabel(f"{lab} [kN]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=4, loc="upper center", bbox_to_anchor=(0.5, 1.32))
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, y=1.04 if len(labels) > 1 else 1.12, fontsize=11)
    save(fig, path)


def plot_identification(runs, path, title):
    """Identified amplitude and phase (+-2 sigma) against the truth over time, one line per method.

    Parameters
    ----------
    runs : dict name -> series
        Series with ``t_s``, ``speed_rpm``, ``amplitude_n``, ``amplitude_std_n``, ``phase_rad``,
        ``phase_std_rad``, ``amplitude_true_n``, ``phase_true_rad``.
    """
    fig, axes = new_figure(3, 1, figsize=(9, 8.5), sharex=True, gridspec_kw={"height_ratios": [1, 2, 2]})
    colours = ["tab:blue", "tab:green", "tab:red", "tab:purple"]
    first = next(iter(runs.values()))
    t = first["t_s"]
    axes[0].plot(t, first["speed_rpm"], "k-", lw=1.2)
    axes[0].set_ylabel("speed [rpm]")
    axes[1].plot(t, first["amplitude_true_n"] / 1e3, "k-", lw=2.4, label="truth")
    axes[2].plot(t, np.degrees(first["phase_true_rad"]), "k-", lw=2.4, label="truth")
    for c, (name, s) in zip(colours, runs.items()):
        a, sa = s["amplitude_n"] / 1e3, s["amplitude_std_n"] / 1e3
        axes[1].fill_between(s["t_s"], a - 2 * sa, a + 2 * sa, color=c, alpha=0.25, lw=0)
        axes[1].plot(s["t_s"], a, "--", color=c, lw=1.3, label=f"{name} (+-2 sigma shaded)")
        ph, sp = np.degrees(s["phase_rad"]), np.degrees(s["phase_std_rad"])
        axes[2].fill_between(s["t_s"], ph - 2 * sp, ph + 2 * sp, color=c, alpha=0.25, lw=0)
        axes[2].plot(s["t_s"], ph, "--", color=c, lw=1.3, label=name)
    axes[1].set_ylabel("excitation amplitude [kN]")
    axes[2].set_ylabel("excitation phase [deg]")
    axes[2].set_ylim(np.degrees(np.nanmedian(first["phase_true_rad"])) + np.array([-30.0, 30.0]))
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    save(fig, path)


def plot_nis(panels, path, title):
    """NIS over time: 1 s and 10 s window means with their two-sided 95 % chi-square bands.

    Parameters
    ----------
    panels : dict name -> dict
        ``nis_1s_t_s``, ``nis_1s`` (1 s window means), ``nis_band_1s`` (lo, hi), ``nis_10s_t_s``,
        ``nis_10s``, ``nis_band_10s`` (lo, hi), ``n_sensors``, ``fraction`` (share of 10 s windows in band).
    """
    fig, axes = new_figure(len(panels), 1, figsize=(9, 2.6 * len(panels)), squeeze=False)
    for ax, (name, p) in zip(axes[:, 0], panels.items()):
        ax.plot(p["nis_1s_t_s"], p["nis_1s"], "-", color="tab:gray", lw=0.8, label="1 s mean")
        ax.axhspan(*p["nis_band_1s"], color="tab:gray", alpha=0.12, label="95 % band, 1 s")
        ax.plot(p["nis_10s_t_s"], p["nis_10s"], "o-", color="tab:blue", ms=3, lw=1.2, label="10 s mean")
        ax.axhspan(*p["nis_band_10s"], color="tab:blue", alpha=0.25, label="95 % band, 10 s")
        ax.axhline(p["n_sensors"], color="k", lw=0.8)
        ten = np.asarray(p["nis_10s"], dtype=float)
        lo = min(p["nis_band_1s"][0], float(np.nanmin(ten)) if ten.size else p["n_sensors"])
        hi = max(p["nis_band_1s"][1], float(np.nanmax(ten)) if ten.size else p["n_sensors"])
        pad = 0.15 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)          # the 1 s means of the start-up run off the top
        ax.set_ylabel("NIS [-]")
        ax.set_title(f"{name}: {p['fraction']:.0%} of 10 s windows in band", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    save(fig, path)
