"""SIGTERM stops twin_node, replay_node and controller_node cleanly while a lock-step replay runs (issue 7).

One try of ``python -m rotor_twin.ros.shutdown_check`` (the 20-try measurement is quoted in
docs/performance.md); SIGINT is what every other node test stops its processes with.
"""
import signal

from ros_util import fresh_domain_id

from rotor_twin.ros.shutdown_check import one_try


def test_sigterm_while_replaying_is_clean_and_the_recording_complete(tmp_path):
    r = one_try(0, signal.SIGTERM, tmp_path, fresh_domain_id())
    assert r["clean"], r
    assert all(v["status"] == 0 and not v["traceback"] for v in r["nodes"].values()), r
    assert r["recording"] == "complete" and r["recorded_messages"] > 0, r
