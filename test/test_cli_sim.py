"""rotor-twin simulate and benchmark (issue 3): JSON keys, output files, wind sources, errors."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rotor_twin.config import ConfigError
from rotor_twin.sim.io import load_wind_source

ROOT = Path(__file__).resolve().parent.parent
MODEL = str(ROOT / "config/turbine_10mw.yaml")


def run(*args, check=True):
    r = subprocess.run([sys.executable, "-m", "rotor_twin", *args], capture_output=True, text=True, cwd=ROOT)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def test_simulate_json_keys_and_outputs(tmp_path):
    out = json.loads(run("simulate", MODEL, "--method", "sde", "--dof", "12", "--t-end", "20", "--json",
                         "--out", str(tmp_path / "run.npz")).stdout)
    for key in ("method", "dof", "sim_s", "build_s", "wall_s", "run_sim_ratio", "peak_speed_rpm", "bearings"):
        assert key in out
    assert out["method"] == "sde" and out["dof"] == 12 and out["sim_s"] == 20.0
    assert out["run_sim_ratio"] == pytest.approx(out["wall_s"] / out["sim_s"])
    assert [b["z_m"] for b in out["bearings"]] == [0.0, 5.0, 8.0, 10.0]
    data = np.load(tmp_path / "run.npz")
    assert data["forces_n"].shape == (20001, 8)
    np.testing.assert_allclose(data["forces_n"][:, 2].max(), out["bearings"][1]["fx_peak_n"])
    assert data["states"].shape[1] == 24


def test_simulate_writes_csv_and_a_readable_mcap(tmp_path):
    run("simulate", MODEL, "--method", "cb", "--dof", "20", "--t-end", "2", "--out", str(tmp_path / "r.csv"))
    header = (tmp_path / "r.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["t_s", "omega_rad_s"] and "bearing_2_fy_n" in header
    run("simulate", MODEL, "--method", "cb", "--dof", "20", "--t-end", "0.5", "--out", str(tmp_path / "r.mcap"))
    from rotor_twin.replay import BagReader
    bag = BagReader(tmp_path / "r.mcap")
    assert bag.topics()["/bearing_forces/bearing_2"] == "geometry_msgs/msg/WrenchStamped"
    msgs = [m for m in bag.messages(["/bearing_forces/bearing_2"])]
    assert len(msgs) == 501 and msgs[0].message.header.frame_id == "bearing_2"


def test_wind_from_mcap_equals_the_yaml_scenario():
    w_yaml, t_yaml = load_wind_source(ROOT / "config/scenarios/paper_ramp.yaml")
    w_bag, t_bag = load_wind_source(ROOT / "msg_examples/paper_wind.mcap")
    t = np.linspace(0, 100, 1001)
    np.testing.assert_allclose(w_bag.at(t), w_yaml.at(t), atol=1e-9)
    assert w_bag.filter_time_constant_s == w_yaml.filter_time_constant_s == 5.0 and t_bag == t_yaml == 100.0


def test_bad_wind_sources_are_one_line(tmp_path):
    bad = tmp_path / "broken.mcap"
    bad.write_bytes((ROOT / "msg_examples/paper_wind.mcap").read_bytes()[:5000])
    with pytest.raises(ConfigError):
        load_wind_source(bad)
    r = run("simulate", MODEL, "--method", "sde", "--dof", "8", "--scenario", str(bad), check=False)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    r = run("simulate", MODEL, "--method", "sde", "--dof", "8", "--scenario", str(tmp_path / "wind.txt"), check=False)
    assert r.returncode == 2 and "--scenario" in r.stderr
    r = run("simulate", MODEL, "--method", "lumped", "--dof", "42", check=False)
    assert r.returncode == 2 and "multiple of 4" in r.stderr
    r = run("simulate", MODEL, "--method", "sde", "--set", "driveline.nope=1", check=False)
    assert r.returncode == 2 and "driveline: unknown key(s) nope" in r.stderr
    r = run("simulate", MODEL, "--method", "sde", "--set", "driveline.nope.deeper=1", check=False)
    assert r.returncode == 2 and "--set driveline.nope.deeper: no key driveline.nope" in r.stderr


def test_set_override_changes_the_model():
    """The intended torque-rate limit (5 x rated torque per second) lowers the peak speed (case study)."""
    slow = json.loads(run("simulate", MODEL, "--method", "sde", "--dof", "8", "--t-end", "40", "--json").stdout)
    fast = json.loads(run("simulate", MODEL, "--method", "sde", "--dof", "8", "--t-end", "40", "--json", "--set",
                          "driveline.generator.torque_rate_limit_n_m_s=5.904e7").stdout)
    assert fast["peak_speed_rpm"] < slow["peak_speed_rpm"] - 0.3


def test_benchmark_writes_its_outputs(tmp_path, spec):
    from rotor_twin.analysis.benchmark import run_benchmark
    wind, _ = load_wind_source(ROOT / "config/scenarios/paper_ramp.yaml")
    grid = {"lumped": [40, 200], "static": [8], "sde": [8, 20], "cb": [20]}
    rep = run_benchmark(spec, wind, 36.0, out_dir=tmp_path, repeats=3, grid=grid, reference_window_s=0.05)
    for name in ("table_a1.md", "figure4.png", "figure8.png", "figure9.png", "benchmark.json"):
        assert (tmp_path / name).stat().st_size > 1000, name
    saved = json.loads((tmp_path / "benchmark.json").read_text())
    assert {r["method"] for r in saved["rows"]} == {"lumped", "static", "sde", "cb"}
    ref = next(r for r in saved["rows"] if r["method"] == "lumped" and r["dof"] == 200)
    assert ref["err_x_pct"] == 0.0 and ref.get("best") is None or ref["err_x_pct"] == 0.0
    md = rep["table_md"]
    assert "| speed-dependent eigenmodes | 20 |" in md and "0.137" in md        # ours beside the paper's
    assert abs(saved["solve_ivp"]["window_peak_b2_rel_diff"][0]) < 0.005
