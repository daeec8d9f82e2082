"""The Quick start's demo, ``rotor-twin demo``, end to end on a short wind bag (real processes, real DDS).

The README's first Quick-start line is ``pip install ... && rotor-twin demo``; the demo replays the
100 s paper bag, which takes about 2 minutes from a cold cache.  Here the same command replays 8 s of
wind (``--bag``), so what a newcomer runs first is run by the suite: twin_node and replay_node as
processes in lock-step, the recording read back, the plot and the summaries written.
"""
import json
import subprocess
import sys

import numpy as np
from ros_util import fresh_domain_id, ros_env

from rotor_twin.replay import BagWriter


def _wind_bag(path, t_end_s=8.0, rate_hz=20.0):
    """/wind_speed (std_msgs/Float64) ramping 6 -> 12 m/s, stamped from 0 [ns]."""
    with BagWriter(path) as bag:
        for k in range(int(t_end_s * rate_hz) + 1):
            t_s = k / rate_hz
            bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 6.0 + 6.0 * t_s / t_end_s},
                      log_time_ns=int(round(t_s * 1e9)))


def test_the_demo_replays_a_bag_through_the_twin_and_writes_its_report(tmp_path):
    bag = tmp_path / "wind.mcap"
    _wind_bag(bag)
    out = tmp_path / "demo"
    r = subprocess.run([sys.executable, "-m", "rotor_twin", "demo", "--bag", str(bag), "--out", str(out)],
                       env=ros_env(fresh_domain_id()), capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    for name in ("demo.png", "summary.md", "summary.json", "twin_node.log", "replay_node.log",
                 "twin_bag/metadata.yaml"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert abs(summary["sim_s"] - 8.0) < 0.05, summary["sim_s"]        # the whole bag went through the twin
    assert summary["peak_speed_rpm"] > 0.0
    assert [b["name"] for b in summary["bearings"]] == [f"bearing_{i}" for i in range(1, 5)]
    peaks = np.array([[b["fx_peak_n"], b["fy_peak_n"]] for b in summary["bearings"]])
    assert np.all(np.isfinite(peaks)) and np.all(peaks > 0.0), peaks
    assert summary["twin_ready_s"] > 0.0
