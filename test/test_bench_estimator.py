"""Smoke test of tools/bench/estimator.py: a tiny case runs, every timing did the work it reports."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_bench_estimator_runs_both_variants_and_the_shaft_kernel():
    spec = importlib.util.spec_from_file_location("bench_estimator", ROOT / "tools" / "bench" / "estimator.py")
    bench_estimator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_estimator)
    rows = bench_estimator.measure(ROOT / "config" / "turbine_10mw.yaml", ["sde:6"], seconds=0.05, rounds=1)
    assert [r["variant"] for r in rows] == ["steady", "full"]
    for r in rows:
        assert r["kernel_steps"] == 100 and r["tick_steps"] == 100
        assert r["kernel_ns_min"] > 0 and r["tick_ns"] > 0 and r["shaft_ns_min"] > 0
        assert r["n_aug"] == 14
    assert rows[-1]["diff_force_rel"] >= 0.0


# --- rotor-twin benchmark-estimator (rotor_twin/bench/estimator.py) on a tiny case -----------------------------------
# A 10-element mesh, 12 s at a constant 8.6 rpm, every case, every table row, the figures.  The twin is the truth's own
# model (lumped mass 40 DOF) so that there is an independent check: the open-loop twin (nominal excitation) is then off
# by the excitation change alone, |1 - 1.3 e^{i 45 deg}| / 1.3 = 0.710 in NRMSE at every bearing, and its DEL by
# 1 / 1.3 - 1 (a sine's DEL is proportional to its amplitude), in closed form.

OPEN_LOOP_NRMSE = abs(1.0 - 1.3 * np.exp(1j * np.pi / 4)) / 1.3


@pytest.fixture(scope="module")
def tiny_benchmark(tmp_path_factory):
    from rotor_twin.bench.estimator import run_benchmark
    from rotor_twin.bench.estimator_report import markdown, write_outputs
    from rotor_twin.config import load_model
    spec = load_model(ROOT / "config" / "turbine_10mw.yaml", {"shaft.n_elements": "10"})
    notes = []
    result = run_benchmark(spec, ("const",), ("A", "B", "hard"), (("lumped", 40),), truth=("lumped", 40),
                           duration_s=12.0, score_from_s=2.0, settle_s=0.5, note=notes.append)
    out = tmp_path_factory.mktemp("bench_estimator")
    return spec, result, write_outputs(result, out), markdown(result), notes


def test_benchmark_estimator_scores_every_case_bearing_and_axis(tiny_benchmark):
    spec, result, _, _, notes = tiny_benchmark
    n_b = len(spec.bearings)
    assert [(s["case"], s["method"]) for s in result["runs"]] == [("A", "lumped"), ("B", "lumped"), ("hard", "lumped")]
    assert len(result["rows"]) == 3 * 2 * n_b
    assert [t["truth"] for t in result["truth_runs"]] == ["A", "B"]      # hard reuses A's truth
    steps = int(round(12.0 * 2000)) + 1
    for s in result["runs"]:
        assert s["steps"] == steps and s["scored_steps"] == steps - 4000
        assert s["nis_windows"] == 1 and s["n_sensors"] == 4
        assert len(s["snr"]) == 4 and all(v > 0 for v in s["snr"].values())
    for r in result["rows"]:
        assert np.isfinite(r["nrmse"]) and np.isfinite(r["del_error"]) and r["rms_true_n"] > 0
        assert r["measured"] == (r["bearing"] in (("bearing_2", "bearing_3") if r["case"] != "hard"
                                                  else ("bearing_1", "bearing_4")))
    assert any("const A lumped 40" in n for n in notes)


def test_benchmark_estimator_errors_are_plausible_against_the_truth(tiny_benchmark):
    _, result, _, _, _ = tiny_benchmark
    a = [r for r in result["rows"] if r["case"] == "A"]
    # the open loop misses the changed excitation by the closed-form amount
    np.testing.assert_allclose([r["nrmse_open_loop"] for r in a], OPEN_LOOP_NRMSE, rtol=0.01)
    np.testing.assert_allclose([r["del_error_open_loop"] for r in a], 1 / 1.3 - 1, atol=0.01)
    # the estimate follows the truth: far below the open loop, and the excitation identified
    assert max(r["nrmse"] for r in a) < 0.1 * OPEN_LOOP_NRMSE
    run_a = result["runs"][0]
    assert abs(run_a["amplitude_error"]) < 0.01 and abs(run_a["phase_error_deg"]) < 1.0
    assert 3.0 < run_a["mean_nis"] < 5.0           # its own model: consistent (4 sensors) up to Q's caution
    # case B's truth has other bearings than the twin: the estimate is worse than in A, still far below the open loop
    b = [r for r in result["rows"] if r["case"] == "B"]
    assert max(r["nrmse"] for r in a) < max(r["nrmse"] for r in b) < 0.5 * OPEN_LOOP_NRMSE


def test_benchmark_estimator_writes_its_tables_and_figures(tiny_benchmark):
    import csv
    from pathlib import Path
    _, result, files, md, _ = tiny_benchmark
    names = {Path(f).name for f in files}
    assert {"estimator_forces.png", "estimator_identification.png", "estimator_nis.png", "estimator_table.csv",
            "estimator.md", "estimator.json", "estimator_runs.csv"} <= names
    for f in files:
        assert Path(f).stat().st_size > 500
    with open(next(f for f in files if f.endswith("estimator_table.csv"))) as fh:
        assert len(list(csv.DictReader(fh))) == len(result["rows"])
    assert md.count("\n| const |") == len(result["rows"]) + len(result["runs"])
