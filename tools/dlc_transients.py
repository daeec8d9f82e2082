"""Start-up and shutdown transients through the 200x resonance crossings: bearing-2 peak and DEL per shaft model.

Runs the DLC 3.1 start-up (from parked) and DLC 4.1 normal shutdown (from steady operation) of
``sweep --dlc`` on SDE 20, cm 40, lumped mass 200 (the reference) and the static eigenmodes frozen
at the model file's nominal speed (4.3 rpm), and prints bearing 2's peak |force| and DEL per axis,
with each model's deviation from the lumped-mass run.  A developer probe (minutes): not a test.

    python tools/dlc_transients.py config/turbine_10mw.yaml --wind 10.7 --start-s 150 --stop-s 60
"""
import argparse
import json

from rotor_twin.config import load_model
from rotor_twin.sweep.cases import CaseRun, SweepSettings, run_case

MODELS = (("lumped", 200), ("sde", 20), ("cm", 40), ("static", 20))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--wind", type=float, default=10.7, help="steady wind [m/s] (default 10.7, rated)")
    ap.add_argument("--start-s", type=float, default=150.0, help="analysed time of the start-up [s]")
    ap.add_argument("--stop-s", type=float, default=60.0, help="analysed time of the shutdown [s]")
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    spec = load_model(a.model)
    runs = {"start-up": CaseRun("start-up", 0.0, a.start_s), "shutdown": CaseRun("shutdown", 60.0, a.stop_s, 5.0)}
    rows = []
    for kind, run in runs.items():
        for method, dof in MODELS:
            r = run_case(SweepSettings(spec=spec, method=method, dof=dof, dt_s=a.dt, cache_dir=""), a.wind, 1, None,
                         run)
            b = r["bearings"][1]
            rows.append({"kind": kind, "method": method, "dof": dof, "max_speed_rpm": r["max_speed_rpm"],
                         "fx_peak_n": b["fx_peak_n"], "fy_peak_n": b["fy_peak_n"], "del_fx_n": b["del_fx_n"],
                         "del_fy_n": b["del_fy_n"], "wall_s": r["wall_s"]})
    if a.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"bearing 2, steady wind {a.wind:g} m/s, dt {a.dt:g} s; deviation from lumped 200 in brackets")
    print(f"{'case':<10}{'model':<12}{'peak fx kN':>18}{'peak fy kN':>18}{'DEL fx kN':>18}{'DEL fy kN':>18}")
    for kind in runs:
        ref = next(r for r in rows if r["kind"] == kind and r["method"] == "lumped")
        for r in (x for x in rows if x["kind"] == kind):
            cells = "".join(f"{r[k] / 1e3:10.2f} ({100 * (r[k] / ref[k] - 1):+5.1f}%)"
                            for k in ("fx_peak_n", "fy_peak_n", "del_fx_n", "del_fy_n"))
            print(f"{kind:<10}{r['method'] + ' ' + str(r['dof']):<12}{cells}   max {r['max_speed_rpm']:.2f} rpm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
