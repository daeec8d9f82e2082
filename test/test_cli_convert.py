"""``rotor-twin convert`` and ``rotor-twin simulate --scenario`` on OpenFAST and TurbSim files (issue 20)."""
import json

import numpy as np
import pytest
from openfast_files import example_channels, write_binary_outb, write_bts, write_text_out

from rotor_twin.cli import main
from rotor_twin.replay import BagReader, read_float64_series
from rotor_twin.resources import config_path

MODEL = str(config_path("turbine_10mw.yaml"))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("toolchain")
    channels = example_channels(duration_s=6.0, dt_s=0.05, max_rpm=7.0)
    out = {"out": d / "run.out", "outb": d / "run.outb", "bts": d / "turb.bts", "speed": d / "speed.out"}
    write_text_out(out["out"], *channels)
    write_binary_outb(out["outb"], *channels, file_id=4)
    write_bts(out["bts"], duration_s=6.0)
    names, units, cols = channels
    write_text_out(out["speed"], names[::2], units[::2], cols[::2])        # Time, RotSpeed, BldPitch1
    return out


def _simulate(capsys, *args):
    assert main(["simulate", MODEL, "--method", "sde", "--dof", "12", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_follows_rotspeed_of_text_and_binary_outputs_alike(inputs, capsys):
    a = _simulate(capsys, "--scenario", str(inputs["out"]))
    b = _simulate(capsys, "--scenario", str(inputs["outb"]))
    assert a["mode"] == b["mode"] == "follow"
    assert a["peak_speed_rpm"] == pytest.approx(7.0, rel=1e-3) and a["sim_s"] == 6.0
    for x, y in zip(a["bearings"], b["bearings"]):       # the text file's 4 digits against 16-bit compression
        assert x["fy_peak_n"] == pytest.approx(y["fy_peak_n"], rel=2e-3)
    plant = _simulate(capsys, "--scenario", str(inputs["outb"]), "--drive", "plant")
    assert plant["mode"] == "plant" and plant["peak_speed_rpm"] < 7.0
    assert _simulate(capsys, "--scenario", str(inputs["bts"]), "--bts-wind", "rotor")["mode"] == "plant"


def test_simulate_follow_mode_writes_what_the_file_recorded(inputs, capsys, tmp_path):
    out = tmp_path / "r.mcap"
    _simulate(capsys, "--scenario", str(inputs["speed"]), "--out", str(out), "--decimate", "50")
    with BagReader(out) as bag:
        counts = bag.message_counts()
        assert counts.get("/wind_speed", 0) == 0 and counts["/shaft_speed"] > 100
    t, w = read_float64_series(out, "/shaft_speed")
    assert np.all(np.isfinite(w)) and w.max() == pytest.approx(7.0 * np.pi / 30, rel=1e-3)


def test_convert_writes_a_bag_replay_node_takes(inputs, capsys, tmp_path):
    assert main(["convert", str(inputs["outb"]), "--out", str(tmp_path / "bag"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["kind"] == "openfast-binary" and set(doc["topics"]) == {"/shaft_speed", "/wind_speed",
                                                                      "/generator_torque_cmd", "/pitch_cmd"}
    from rotor_twin.replay.playback import open_plan
    plan = open_plan(tmp_path / "bag", ["/shaft_speed"])
    assert plan.message_count == doc["rows"] == 121 and plan.duration_s == pytest.approx(6.0)
    _, tq = read_float64_series(tmp_path / "bag", "/generator_torque_cmd")
    assert tq.max() == pytest.approx(4000e3, rel=1e-3)                     # 4000 kN m in the file
    assert main(["convert", str(inputs["bts"]), "--out", str(tmp_path / "w.mcap"), "--bts-wind", "rotor"]) == 0
    assert "/wind_speed (121)" in capsys.readouterr().out
    # the text output of the same run gives the same bag, to the text's 4 significant digits
    assert main(["convert", str(inputs["out"]), "--out", str(tmp_path / "text.mcap")]) == 0
    for topic in doc["topics"]:
        (ta, a), (tb, b) = read_float64_series(tmp_path / "bag", topic), read_float64_series(tmp_path / "text.mcap",
                                                                                              topic)
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_allclose(a, b, rtol=6e-4, atol=1e-3 * np.abs(a).max())


@pytest.mark.parametrize("argv, expect", [
    (["simulate", MODEL, "--method", "sde", "--scenario", "{bts}", "--drive", "follow"],
     "{bts}: has no RotSpeed channel, which --drive follow needs"),
    (["simulate", MODEL, "--method", "sde", "--scenario", "{speed}", "--drive", "plant"],
     "{speed}: has no Wind1VelX channel, which plant mode needs"),
    (["simulate", MODEL, "--method", "sde", "--scenario", "{missing}"], "{missing}: file not found"),
    (["convert", "{csv}", "--out", "{tmp}/b"], "{csv}: convert reads an OpenFAST output"),
    (["convert", "{outb}", "--out", "{tmp}"], "--out: {tmp} exists"),
    (["convert", "{outb}", "--out", "{tmp}/b.db3"], "--out: {tmp}/b.db3: a bag directory (no suffix) or a .mcap"),
])
def test_bad_input_is_one_line_and_status_2(inputs, capsys, tmp_path, argv, expect):
    names = {**{k: str(v) for k, v in inputs.items()}, "tmp": str(tmp_path), "missing": str(tmp_path / "no.outb"),
             "csv": str(tmp_path / "w.csv")}
    assert main([a.format(**names) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rotor-twin: error: ") and err.count("\n") == 1 and expect.format(**names) in err, err
