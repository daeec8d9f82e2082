"""Offline fatigue: ``simulate --json`` reports DELs; ``rotor-twin fatigue`` gives the same DELs
from the run saved as .npz or as an MCAP bag (the same numbers, read back)."""
import json

import pytest

from rotor_twin.cli import main
from rotor_twin.resources import config_path

MODEL = str(config_path("turbine_10mw.yaml"))


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["simulate", MODEL, "--method", "sde", "--dof", "20", "--t-end", "3", "--out", str(d / "run.npz"),
                     "--json", "--no-elastic"]) == 0
        assert main(["simulate", MODEL, "--method", "sde", "--dof", "20", "--t-end", "3", "--out", str(d / "run.mcap"),
                     "--no-elastic"]) == 0
    first = buf.getvalue()
    return d, json.loads(first[:first.rindex("}") + 1])


def test_simulate_json_reports_dels_and_damage(saved):
    _, sim = saved
    for b in sim["bearings"]:
        assert b["del_fx_n"] > 0 and b["del_fy_n"] > 0 and b["wohler_m"] == 4.0 and b["damage_fx"] > 0
    assert sim["bearings"][1]["del_fx_n"] > sim["bearings"][0]["del_fx_n"]


@pytest.mark.parametrize("name", ["run.npz", "run.mcap"])
def test_fatigue_of_a_saved_run_equals_simulate(saved, capsys, name):
    d, sim = saved
    out = run_json(capsys, ["fatigue", str(d / name), "--json"])
    assert out["duration_s"] == pytest.approx(3.0) and out["sample_rate_hz"] == pytest.approx(1000.0)
    for ours, ref in zip(out["bearings"], sim["bearings"]):
        assert ours["name"] == ref["name"] and ours["z_m"] == ref["z_m"]
        assert ours["del_fx_n"] == pytest.approx(ref["del_fx_n"], rel=1e-12)
        assert ours["del_fy_n"] == pytest.approx(ref["del_fy_n"], rel=1e-12)
        assert ours["damage_fy"] == pytest.approx(ref["damage_fy"], rel=1e-12)


def test_wohler_m_override(saved, capsys):
    d, sim = saved
    out = run_json(capsys, ["fatigue", str(d / "run.npz"), "--wohler-m", "10", "--json"])
    b = out["bearings"][1]
    assert b["wohler_m"] == 10.0 and "damage_fx" not in b        # the S-N curve has m = 4: no damage with m = 10
    import numpy as np

    from rotor_twin.fatigue import count_cycles
    f = np.load(d / "run.npz")["forces_n"][:, 2]                  # the batch count, by hand: (sum n S^10 / T)^(1/10)
    assert b["del_fx_n"] == pytest.approx((count_cycles(f).sum_power(10.0) / 3.0) ** 0.1, rel=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["fatigue", "nope.npz"], "nope.npz: file not found"),
    (["fatigue", MODEL], "expected a run .npz"),
    (["fatigue", "RUN", "--wohler-m", "0.5"], "--wohler-m: 0.5 is outside the allowed range [1, 20]"),
])
def test_bad_input_gives_one_line(saved, capsys, argv, message):
    d, _ = saved
    argv = [str(d / "run.npz") if a == "RUN" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
