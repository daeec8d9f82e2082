"""Before / after the cut-out hysteresis: the 20-24 m/s NTM cases' rotor speed, stops and restarts.

"Before" is the model file without ``restart_wind_m_s`` / ``restart_delay_s`` (the published model's
stateless cut-out: stopped exactly while the 5 s-filtered wind is above cut-out); "after" is the
model file as given.  Writes one PNG (speed against time, one row per wind speed, both variants)
and prints per case the stopped fraction, the stops and the restarts.  Driveline only (seconds).

    python tools/cut_out_plots.py config/turbine_10mw.yaml --out cut_out.png
"""
import argparse
import dataclasses

import numpy as np

from rotor_twin.config import load_model
from rotor_twin.driveline import DrivelineParams
from rotor_twin.driveline.layout import FLAG_RESTART, FLAG_SHUTDOWN, Y_FLAGS, Y_OMEGA
from rotor_twin.driveline.plant import run_driveline
from rotor_twin.sweep.wind import ntm_wind
from rotor_twin.units import RAD_S_TO_RPM


def runs(spec, v, seed, dt, total_s):
    t_w, u = ntm_wind(v, total_s, 0.05, seed)
    t = np.arange(int(round(total_s / dt)) + 1) * dt
    raw = np.interp(t, t_w, u)
    r = spec.driveline.rating
    before = dataclasses.replace(spec.driveline, rating=dataclasses.replace(r, restart_wind_m_s=None,
                                                                             restart_delay_s=0.0))
    out = {}
    for name, d in (("before", before), ("after", spec.driveline)):
        p = DrivelineParams.from_spec(d, 5.0)
        w0 = min(r.optimal_tsr * v / d.aero.radius_m, d.rated_speed_rad_s)
        y, _ = run_driveline(p.initial_state(w0, raw[0], 0.0, 0.0), raw, dt, p.p, p.tables, np.empty(0), np.empty(0))
        out[name] = (t, y[Y_OMEGA] * RAD_S_TO_RPM, y[Y_FLAGS].astype(np.int64))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--winds", default="20,22,24")
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=6, help="seeds in the printed table")
    ap.add_argument("--duration", type=float, default=660.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--out", default="cut_out.png")
    a = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    spec = load_model(a.model)
    winds = [float(x) for x in a.winds.split(",")]
    print(f"{'wind':>5} {'seed':>4}  {'before: stopped, stops, restarts':>34}  {'after: stopped, stops, restarts':>33}")
    for v in winds:
        for seed in range(1, a.seeds + 1):
            res = runs(spec, v, seed, a.dt, a.duration)
            cells = []
            for name in ("before", "after"):
                f = res[name][2]
                sd = (f & FLAG_SHUTDOWN) > 0
                stops = int(np.count_nonzero(sd[1:] & ~sd[:-1]) + sd[0])
                cells.append(f"{100 * sd.mean():5.1f} %, {stops:3d}, {int(np.count_nonzero(f & FLAG_RESTART)):3d}")
            print(f"{v:5g} {seed:4d}  {cells[0]:>34}  {cells[1]:>33}")
    fig, axes = plt.subplots(len(winds), 1, figsize=(11, 2.6 * len(winds)), sharex=True, squeeze=False)
    for ax, v in zip(axes[:, 0], winds):
        res = runs(spec, v, a.seed, a.dt, a.duration)
        for name, colour in (("before", "tab:gray"), ("after", "tab:blue")):
            t, rpm, f = res[name]
            label = f"{name}: {'stateless cut-out' if name == 'before' else 'hysteresis'}"
            ax.plot(t, rpm, color=colour, lw=0.9, label=label)
            restart = t[(f & FLAG_RESTART) > 0]
            if name == "after":
                ax.plot(restart, np.full(restart.size, 0.3), "^", color="tab:green", ms=7, label="restart (after)")
        ax.set_ylabel("rotor speed [rpm]")
        ax.set_title(f"NTM {v:g} m/s, seed {a.seed}", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    r = spec.driveline.rating
    fig.suptitle(f"cut-out at {r.cut_out_wind_m_s:g} m/s; after: cut back in once the filtered wind has stayed "
                 f"at or below {r.restart_wind:g} m/s for {r.restart_delay_s:g} s")
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
