"""Start-up and shutdown transients through the 200x resonance crossings: bearing-2 peak and DEL per shaft model.

Runs the DLC 3.1 start-up (from parked) and DLC 4.1 normal shutdown (from steady operation) of
``sweep --dlc`` on SDE 20, cm 40, lumped mass 200 (the reference) and the static eigenmodes frozen
at the model file's nominal speed (4.3 rpm), and prints bearing 2's peak |force| and DEL per axis,
with each model's deviation from the lumped-mass run.  A second table isolates the crossings: the
same figures over only the steps where the speed lies inside ``--band`` (default 0.5 to 8 rpm, the
run-up or run-down below region 2.5), where the 200x excitation sweeps through the eigenfrequencies.
A developer probe (minutes): not a test.

    python tools/dlc_transients.py config/turbine_10mw.yaml --wind 10.7 --start-s 150 --stop-s 60
"""
import argparse
import json

import numpy as np

from rotor_twin.config import load_model
from rotor_twin.config.fatigue import default_fatigue
from rotor_twin.driveline.layout import Y_OMEGA, Y_THETA
from rotor_twin.driveline.plant import run_driveline
from rotor_twin.fatigue import count_cycles, damage_equivalent_load
from rotor_twin.sim.shaft import run_shaft
from rotor_twin.sweep.cases import CaseRun, SweepSettings, prepared
from rotor_twin.units import RAD_S_TO_RPM

MODELS = (("lumped", 200), ("sde", 20), ("cm", 40), ("static", 20))


def figures(settings, run, wind_m_s, band_rpm):
    """Bearing 2's peak |force| and DEL over the analysed window (``whole``) and over its steps inside the
    speed band (``band``), with their durations [s] and the peak speed [rpm].  The same driveline
    sequence as ``sweep --dlc`` (:func:`rotor_twin.sweep.cases.run_case`), in one piece."""
    prep, _ = prepared(settings)
    spec, dt = settings.spec, settings.dt_s
    params = prep.params
    n = int(round((run.lead_in_s + run.duration_s) / dt)) + 1
    if run.kind == "start-up":
        x0 = params.parked_state(wind_m_s)
    else:
        r = spec.driveline
        x0 = params.initial_state(min(r.rating.optimal_tsr * wind_m_s / r.aero.radius_m, r.rated_speed_rad_s),
                                  wind_m_s, 0.0, 0.0)
        params = params.with_stop_time(run.lead_in_s + run.stop_after_s)
    out, _ = run_driveline(x0, np.full(n, wind_m_s), dt, params.p, params.tables, np.empty(0), np.empty(0))
    sim = run_shaft(prep.disc, out[Y_OMEGA], out[Y_THETA])
    rpm = out[Y_OMEGA] * RAD_S_TO_RPM
    whole = np.zeros(n, dtype=bool)
    whole[int(round(run.lead_in_s / dt)):] = True
    inside = whole & (rpm > band_rpm[0]) & (rpm < band_rpm[1])
    m = (spec.fatigue or default_fatigue(len(spec.bearings))).curve(1).wohler_m
    out = {"max_speed_rpm": float(rpm[whole].max())}
    for name, sel in (("whole", whole), ("band", inside)):
        res = {"duration_s": float(sel.sum() * dt) if name == "band" else run.duration_s}
        for c, ax in ((2, "fx"), (3, "fy")):
            f = sim.forces_n[sel, c]
            res[f"{ax}_peak_n"] = float(np.abs(f).max())
            res[f"del_{ax}_n"] = float(damage_equivalent_load(count_cycles(f).sum_power(m), m, res["duration_s"]))
        out[name] = res
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--wind", type=float, default=10.7, help="steady wind [m/s] (default 10.7, rated)")
    ap.add_argument("--start-s", type=float, default=150.0, help="analysed time of the start-up [s]")
    ap.add_argument("--stop-s", type=float, default=60.0, help="analysed time of the shutdown [s]")
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--band", default="0.5:8", help="speed band of the crossings, lo:hi [rpm] (default 0.5:8)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    spec = load_model(a.model)
    runs = {"start-up": CaseRun("start-up", 0.0, a.start_s), "shutdown": CaseRun("shutdown", 60.0, a.stop_s, 5.0)}
    rows = []
    for kind, run in runs.items():
        for method, dof in MODELS:
            settings = SweepSettings(spec=spec, method=method, dof=dof, dt_s=a.dt, cache_dir="")
            r = figures(settings, run, a.wind, [float(x) for x in a.band.split(":")])
            rows.append({"kind": kind, "method": method, "dof": dof, **r})
    if a.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"bearing 2, steady wind {a.wind:g} m/s, dt {a.dt:g} s; deviation from lumped 200 in brackets")
    print(f"{'case':<10}{'model':<12}{'peak fx kN':>18}{'peak fy kN':>18}{'DEL fx kN':>18}{'DEL fy kN':>18}")
    for window, what in (("whole", "the analysed window"),
                         ("band", f"the steps with the speed inside {a.band} rpm (the resonance crossings)")):
        print(f"-- {what}")
        for kind in runs:
            ref = next(r for r in rows if r["kind"] == kind and r["method"] == "lumped")[window]
            for r in (x for x in rows if x["kind"] == kind):
                b = r[window]
                cells = "".join(f"{b[k] / 1e3:10.2f} ({100 * (b[k] / ref[k] - 1):+5.1f}%)"
                                for k in ("fx_peak_n", "fy_peak_n", "del_fx_n", "del_fy_n"))
                print(f"{kind:<10}{r['method'] + ' ' + str(r['dof']):<12}{cells}   {b['duration_s']:.1f} s, "
                      f"max {r['max_speed_rpm']:.2f} rpm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
