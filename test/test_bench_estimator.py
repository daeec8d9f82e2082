"""Smoke test of tools/bench/estimator.py: a tiny case runs, every timing did the work it reports."""
import importlib.util
from pathlib import Path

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
