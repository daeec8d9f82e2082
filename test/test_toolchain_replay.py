"""OpenFAST and TurbSim inputs through simulate and through the converter into twin_node (issue 20, must-show 1).

An OpenFAST binary output (written in OpenFAST's documented layout, test/openfast_files.py) and a
TurbSim file (written by openfast-io's own writer) each drive ``rotor-twin simulate --scenario``
(follow mode from RotSpeed; plant mode from the TurbSim wind) and, converted by ``rotor-twin
convert`` to a bag, a lock-step replay into twin_node (real processes, sim time).  The bearing-2
peaks agree to the tolerance of test_twin_node.py::test_lockstep_replay_matches_simulate (0.5 %).
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from openfast_files import example_channels, write_binary_outb, write_bts
from ros_util import fresh_domain_id
from twin_util import start_entry, stop

from rotor_twin.replay import BagReader
from rotor_twin.resources import config_path

MODEL = str(config_path("turbine_10mw.yaml"))


def _cli(*args):
    r = subprocess.run([sys.executable, "-m", "rotor_twin", *args], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.parametrize("kind", ["outb_follow", "bts_plant"])
def test_lockstep_replay_of_a_converted_file_matches_simulate(tmp_path, kind):
    if kind == "outb_follow":
        src, mode, topic = tmp_path / "run.outb", "follow", "/shaft_speed"
        write_binary_outb(src, *example_channels(duration_s=12.0, dt_s=0.05, max_rpm=8.0), file_id=2)
    else:
        src, mode, topic = tmp_path / "turb.bts", "plant", "/wind_speed"
        write_bts(src, duration_s=12.0, u_hub_m_s=11.0)
    ref = json.loads(_cli("simulate", MODEL, "--scenario", str(src), "--method", "sde", "--dof", "20",
                          "--dt", "0.001", "--no-elastic", "--json"))
    assert ref["mode"] == mode
    bag = tmp_path / "bag"
    conv = json.loads(_cli("convert", str(src), "--out", str(bag), "--json"))
    assert topic in conv["topics"]
    domain = fresh_domain_id()
    rec = tmp_path / "twin.mcap"
    twin = start_entry("twin_node", domain, {"dof": 20, "method": "sde", "mode": mode, "use_sim_time": True,
                                             "dt_s": 1e-3, "record_file": str(rec)}, log_path=tmp_path / "twin.log")
    replay = start_entry("replay_node", domain, {"bag": str(bag), "rate": 0.0, "topics": [topic],
                                                 "wait_for_subscribers_s": 120.0}, log_path=tmp_path / "replay.log")
    try:
        assert replay.wait(360) == 0, (tmp_path / "replay.log").read_text()
    finally:
        stop(replay)
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()
    assert "0 ack timeouts" in (tmp_path / "replay.log").read_text()
    with BagReader(rec) as b:
        peaks = np.array([(m.message.wrench.force.x, m.message.wrench.force.y)
                          for m in b.messages(["/bearing_force_peaks/bearing_2"])])
    b2 = ref["bearings"][1]
    print(f"{kind}: bearing-2 peak fx, fy {b2['fx_peak_n']:.1f}, {b2['fy_peak_n']:.1f} N (simulate); twin / simulate "
          f"- 1 = {peaks.max(axis=0) / [b2['fx_peak_n'], b2['fy_peak_n']] - 1}")
    np.testing.assert_allclose(peaks.max(axis=0), [b2["fx_peak_n"], b2["fy_peak_n"]], rtol=0.005)
