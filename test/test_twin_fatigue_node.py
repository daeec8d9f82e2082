"""twin_node's online fatigue counting, with real rclpy across processes (issue 11).

- The paper scenario replayed in lock-step: the twin's DEL over the run at bearing 2 equals
  ``simulate --json``'s ``del_fx_n`` / ``del_fy_n`` of the same run within 0.5 % (the same
  model, step and wind; the twin counts every integration step online).  That run is the one of
  ``test_twin_node.py::test_lockstep_replay_matches_simulate``, which calls
  ``fatigue_util.check_online_fatigue`` (one lock-step run serves both checks).
- Accumulated damage survives a restart through the state file; a corrupt file is reported on
  /diagnostics (ERROR, kept aside), never silently reset.
"""
import json
import time

import numpy as np
import pytest
from ros_util import Peer, fresh_domain_id, wait_until
from twin_util import TwinProbe, start_entry, stop

from rotor_twin.config import load_model
from rotor_twin.fatigue.online import FatigueMonitor, FatigueSettings
from rotor_twin.resources import config_path

OK, WARN, ERROR = 0, 1, 2
NAMES = ("bearing_1", "bearing_2", "bearing_3", "bearing_4")


@pytest.fixture
def domain_id():
    return fresh_domain_id()


def start_twin(domain_id, tmp_path, **params):
    base = {"dof": 20, "diagnostics_rate_hz": 10.0}
    base.update(params)
    return start_entry("twin_node", domain_id, base, log_path=tmp_path / "twin.log")


def _saved_state(path):
    """A state file with known damage, written by the ROS-free monitor (the same format the node writes)."""
    spec = load_model(config_path("turbine_10mw.yaml"))
    mon = FatigueMonitor(NAMES, spec.fatigue, FatigueSettings(state_file=str(path)), 1e-3)
    t = np.arange(20000) * 1e-3
    mon.update(20.0, np.tile(3e4 * np.sin(2 * np.pi * 36 * t)[:, None], (1, 8)))
    assert mon.save()
    return mon.report().damage


def test_damage_survives_a_restart_and_a_corrupt_state_file_is_reported(domain_id, tmp_path):
    state = tmp_path / "fatigue.json"
    before = _saved_state(state)
    from std_msgs.msg import Float64
    for attempt in ("restart", "corrupt"):
        if attempt == "corrupt":
            state.write_text('{"format": "rotor_twin.fatigue_state", "version": 1, "chan')   # a torn write
        twin = start_twin(domain_id, tmp_path, **{"fatigue.state_file": str(state)})
        try:
            with Peer(domain_id) as peer:
                probe = TwinProbe(peer)
                pub = peer.node.create_publisher(Float64, "/shaft_speed", 10)
                wait_until(lambda p=pub: p.get_subscription_count() > 0, 30.0, "twin subscribed")
                st = probe.wait_diag("rotor_twin: fatigue state", lambda r: True, 30.0, "fatigue state reported")
                if attempt == "restart":
                    assert st[0] == OK and "restored" in st[1], st
                    for _ in range(50):
                        pub.publish(Float64(data=0.9))
                        time.sleep(0.02)
                    b2 = probe.wait_diag("rotor_twin: fatigue bearing_2", lambda r: float(r[2]["run_s"]) > 0.5, 20.0,
                                         "fatigue counted")
                    assert float(b2[2]["damage_fx"]) >= before[2] * (1 - 1e-9)
                else:
                    assert st[0] == ERROR, st
                    assert "unusable" in st[1] and str(state) in st[1] and "restarted from 0" in st[1], st
                    assert st[2]["moved_to"] == str(state) + ".corrupt-1"
        finally:
            assert stop(twin) == 0, (tmp_path / "twin.log").read_text()
        if attempt == "restart":
            assert json.loads(state.read_text())["damage"][2] >= before[2] * (1 - 1e-9)
            assert json.loads(state.read_text())["operating_s"] > 20.0
    assert (tmp_path / "fatigue.json.corrupt-1").read_text().endswith('"chan')
    assert json.loads(state.read_text())["format"] == "rotor_twin.fatigue_state"   # a fresh file after shutdown
