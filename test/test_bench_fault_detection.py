"""Smoke test of tools/bench/fault_detection.py on a tiny case: it simulates, caches, judges and reports what it did.

A 10-element mesh (lumped-mass truth of 40 DOF, an SDE 8 twin), 40 s of 11 m/s turbulence, faults at 25 s,
short settling.  The excitation step x1.2 is 100 standard deviations of its identified amplitude, so even
this small twin names it; the rest is bookkeeping: the rows, the cache, the JSON and the PNGs.
"""
import importlib.util
import json
from pathlib import Path

import pytest

from rotor_twin.estimate.detect import DetectorSettings

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def fd():
    path = ROOT / "tools" / "bench" / "fault_detection.py"
    spec = importlib.util.spec_from_file_location("bench_fault_detection", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_tiny_case_is_simulated_cached_judged_and_reported(fd, tmp_path, capsys):
    setup = fd.CaseSetup(twin_method="sde", twin_dof=8, truth_dof=None, sets=("shaft.n_elements=10",), settle_s=2.0,
                         grid_lo_rpm=5.0, grid_hi_rpm=11.0, grid_step_rpm=0.5)
    settings = DetectorSettings(settle_s=8.0, amplitude_settle_s=10.0, start_s=3.0, attribution_s=5.0,
                                decorrelation_s=1.0)
    argv = ["--winds", "11", "--fault-seeds", "1", "--healthy-seeds", "2", "--duration", "40", "--fault-time", "25",
            "--speed-shape", "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out")]
    rows = fd.run(fd.parser().parse_args(argv), setup=setup, settings=settings)
    assert [(r["fault"], r["seed"]) for r in rows] == [(f, 1) for f in fd.FAULTS] + [("healthy", 2)]
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 4
    for r in rows:
        assert r["duration_s"] == 40.0 and 5.0 < r["speed_rpm"][0] <= r["speed_rpm"][1] < 11.0
        assert all(0.0 <= v for v in r["tails"].values()) and r["window_ratios"]
        assert [a["named_s"] for a in r["alarms"]] == sorted(a["named_s"] for a in r["alarms"])
    exc = rows[2]
    assert exc["named"] == "excitation" and 0.0 <= exc["delay_s"] < 30.0, exc["alarms"][:3]
    report = json.loads((tmp_path / "out" / "fault_detection.json").read_text())
    assert report["summary"]["healthy_runs"] == 1 and report["summary"]["healthy_hours"] == pytest.approx(40 / 3600)
    assert len(report["settings"]["baseline_shape"]) >= 2        # learned from the tuning seed's healthy run
    assert (tmp_path / "out" / "fault_detection_tail.png").stat().st_size > 0
    assert (tmp_path / "out" / "fault_detection_faults.png").stat().st_size > 0
    out = capsys.readouterr().out
    cases_table = out.split("\n\n")[0]
    assert cases_table.count("\n| ") == len(rows) and "healthy runs" in out     # a table row per case
    assert "| budget [1/day] | test | alarms | expected |" in out and len(report["summary"]["ladder"]) == 9
    again = fd.run(fd.parser().parse_args(argv[:-2] + ["--simulate-only"]), setup=setup, settings=settings)
    assert again == []                                          # every case from the cache
