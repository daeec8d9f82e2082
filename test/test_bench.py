"""Every benchmark in rotor_twin/bench/ run on a tiny case: it did the work it reports (issue 18).

A benchmark that integrates 0 steps or counts nothing still prints a time, so each test checks
the work against what the benchmark was asked to do, counted by the code doing the work (the
core's step count, the rows a kernel wrote, the messages received against the twin's own output
count) and, where there is one, against an independent count (rainflow cycles by the ``rainflow``
package, rows from the requested duration).  The timings themselves are never asserted.
"""
import json
import subprocess
import sys

import numpy as np
import pytest
import rainflow
from ros_util import fresh_domain_id, ros_env

from rotor_twin.reduction import build_reduced

DT_S, TICK_S = 5e-4, 0.01
STEPS_PER_TICK = round(TICK_S / DT_S)           # 20: what one 100 Hz tick must integrate


@pytest.fixture(scope="module")
def small(spec):
    return build_reduced(spec, "static", 8)


def test_core_probe_integrates_every_tick(small):
    from rotor_twin.bench.core import bench_core
    number, repeats, warm = 5, 1, 100
    r = bench_core(small, dt_s=DT_S, tick_s=TICK_S, number=number, repeats=repeats)
    assert r["steps"] == STEPS_PER_TICK
    assert r["ticks"] == warm + number * repeats
    assert r["core_steps"] == r["ticks"] * STEPS_PER_TICK          # the core's own count
    assert r["kernel_calls"] == warm + number * repeats + 1
    assert r["kernel_steps"] == STEPS_PER_TICK
    assert r["ratio"] > 0


def test_fatigue_bench_counts_every_step_and_every_cycle(spec, small):
    """Steps integrated and samples fed equal ticks x 20; the monitor's sum n S^m over the run equals
    the ``rainflow`` package's count of the same samples (ASTM E1049, residue as half cycles)."""
    from rotor_twin.bench.fatigue import bench_fatigue
    ticks, warm = 40, 5
    r = bench_fatigue(small, spec.fatigue, ticks=ticks, warm_up_ticks=warm, dt_s=DT_S, tick_s=TICK_S,
                      report_reps=2, keep_forces=True)
    assert r["ticks"] == ticks and r["steps_per_tick"] == STEPS_PER_TICK
    assert r["steps"] == r["samples"] == ticks * STEPS_PER_TICK
    assert r["core_steps"] == (ticks + warm) * STEPS_PER_TICK
    f = r["forces"]
    assert f.shape == ((ticks + warm) * STEPS_PER_TICK, r["channels"])
    ref = []
    for c, m in enumerate(r["wohler_m"]):
        cycles = list(rainflow.extract_cycles(f[:, c]))
        assert len(cycles) > 5                                     # the shaft vibrates: cycles to count
        ref.append(sum(n * rng ** m for rng, _, n, _, _ in cycles))
    np.testing.assert_allclose(r["run_sums"], ref, rtol=1e-9)
    assert min(ref) > 0


def test_kernel_bench_runs_every_step(spec):
    from rotor_twin.bench.kernel import bench_kernel
    from rotor_twin.resources import config_path
    from rotor_twin.sim.io import load_wind_source
    wind, _ = load_wind_source(str(config_path("scenarios/paper_ramp.yaml")), None)     # as bench-kernel
    t_end, dt = 1.0, 1e-3
    r = bench_kernel(spec, wind, t_end, cases=(("sde", 8),), dt_s=dt, repeats=1)
    assert r["steps"] == round(t_end / dt) + 1                     # the states at 0, dt, ..., t_end
    (row,) = r["rows"]
    assert row["kernel_steps_done"] == r["steps"]
    assert row["state_max"] > 0
    assert row["minimal_vs_numpy_dot"] < 1e-9 and row["row_dot_vs_numpy_dot"] < 1e-9
    assert row["ratio"] > 0


def test_memory_bench_runs_what_it_measures(tmp_path, capsys):
    """Each ``simulate`` child simulated the requested time, wrote one row per step, and the run with
    --out computed what the run without it did."""
    from rotor_twin.bench.memory import main
    assert main(["--durations", "1", "--work", str(tmp_path), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["out"] for r in rows] == ["", ".csv"]
    for r in rows:
        assert r["exit"] == 0 and r["peak_rss_mb"] > 0, r
        assert r["simulated"]["sim_s"] == 1.0
    assert rows[1]["out_rows"] == round(1.0 / 1e-3) + 1 and rows[1]["out_last_t_s"] == 1.0
    assert rows[1]["out_mb"] > 0
    assert rows[0]["simulated"]["peaks_n"] == rows[1]["simulated"]["peaks_n"]
    assert max(max(p) for p in rows[0]["simulated"]["peaks_n"]) > 0


def test_twin_bench_receives_every_output_of_a_farm_and_the_floor():
    """Two twins in one process and the minimal same-work process beside them, on real rclpy: every
    output instant a twin counts in the window arrived as a message, and every tick the floor
    published to the bench arrived; the floor integrated every step due."""
    r = subprocess.run([sys.executable, "-m", "rotor_twin.entry", "rotor-twin", "bench-twin", "--duration", "2",
                        "--twins", "2", "--one-process", "--with-floor", "--json"],
                       capture_output=True, text=True, env=ros_env(fresh_domain_id()), timeout=600)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert [t["twin"] for t in out["twins_detail"]] == ["/turbine_01", "/turbine_02"]
    for t in out["twins_detail"]:
        assert t["outputs"] > 0 and t["messages"] == t["outputs"] == t["ticks"], t
        assert t["steps"] > 0 and t["steps"] == int(t["steps"]), t          # whole steps, on the twin's grid
        assert "tick_work_us" in t
    fl = out["floor"]
    assert fl["ticks_published"] > 0 and fl["messages_received"] == fl["ticks_published"], fl
    assert fl["dt_ns"] == round(DT_S * 1e9) and fl["steps_integrated"] == fl["target_ns"] // fl["dt_ns"] > 0, fl
    assert out["cpu_ratio_to_floor"] > 0


def test_twin_bench_runs_the_estimator_side_by_side_and_the_estimator_works():
    """bench-twin --estimator: twin_node without and with the estimator in one run, the second fed
    sensor batches; every output instant each counts arrived, and the estimator filtered steps with
    samples and published estimates (its own counts on estimator/status) in the window."""
    r = subprocess.run([sys.executable, "-m", "rotor_twin.entry", "rotor-twin", "bench-twin", "--duration", "3",
                        "--estimator", "--param", "estimator.delay_s:=0.5", "--json"],   # a loaded CI: no batch late
                       capture_output=True, text=True, env=ros_env(fresh_domain_id()), timeout=600)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert [t["twin"] for t in out["twins_detail"]] == ["/without", "/with_estimator"]
    for t in out["twins_detail"]:        # (every output arriving is the farm test's; here: both worked)
        assert t["outputs"] > 0 and 0 < t["messages"] <= t["outputs"], t
    est = out["estimator"]
    assert est["estimates_received"] > 0 and est["steps_in_window"] > 0, est
    assert est["samples_used"] > 0 and est["steps"] >= est["steps_in_window"], est
    assert est["cpu_ratio_with_to_without"] > 0
