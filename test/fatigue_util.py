"""Checks of twin_node's online fatigue counting shared by the node tests (issue 11)."""
import json

import numpy as np
import pytest

from rotor_twin.cli_fatigue import add_run_dels
from rotor_twin.fatigue.online import QUANTITIES
from rotor_twin.replay import BagReader

__all__ = ["fatigue_params", "check_online_fatigue"]


def fatigue_params(tmp_path):
    """twin_node parameters for :func:`check_online_fatigue`."""
    return {"fatigue.state_file": str(tmp_path / "fatigue.json"), "fatigue.publish_rate_hz": 1.0}


def check_online_fatigue(rec, ref, spec, tmp_path, t_end):
    """The twin's last bearing_damage of a lock-step run (recorded in ``rec``) against ``ref``, the
    same run by :func:`rotor_twin.sim.transient.simulate`: DEL over the run within 0.5 %."""
    rows = add_run_dels(ref.bearing_peaks(), spec, ref.forces_n, ref.timing["sim_s"])
    bag = BagReader(rec)
    msgs = list(bag.messages(["/bearing_damage"]))
    assert len(msgs) >= 95
    last = msgs[-1]
    dims = last.message.layout.dim
    assert dims[0].label.split(",") == list(QUANTITIES) and dims[1].label.split(",")[2:4] == [
        "bearing_2.fx", "bearing_2.fy"]
    values = np.array(last.message.data).reshape(dims[0].size, dims[1].size)
    assert abs(last.log_time_ns * 1e-9 - t_end) < 1e-6
    assert np.all(np.isfinite(values[:4]))
    del_run = values[QUANTITIES.index("del_run_n")]
    np.testing.assert_allclose(del_run[2:4], [rows[1]["del_fx_n"], rows[1]["del_fy_n"]], rtol=0.005)
    np.testing.assert_allclose(values[QUANTITIES.index("damage")][2:4], [rows[1]["damage_fx"], rows[1]["damage_fy"]],
                               rtol=0.02)
    names = {s.name for m in bag.messages(["/diagnostics"]) for s in m.message.status}
    assert {"rotor_twin: fatigue bearing_2", "rotor_twin: fatigue state"} <= names
    saved = json.loads((tmp_path / "fatigue.json").read_text())     # saved on shutdown, after the last report
    assert saved["operating_s"] == pytest.approx(t_end, abs=0.05)
    assert np.all(np.array(saved["damage"])[2:4] >= values[QUANTITIES.index("damage")][2:4] * (1 - 1e-9))
