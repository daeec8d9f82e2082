"""SIGTERM stops twin_node, replay_node and controller_node cleanly while a lock-step replay runs (issue 7).

One try of ``python tools/bench/shutdown_check.py`` (the 20-try measurement is quoted in
docs/performance.md); SIGINT is what every other node test stops its processes with.
"""
import importlib.util
import signal
from pathlib import Path

from ros_util import fresh_domain_id

_TOOL = Path(__file__).resolve().parent.parent / "tools" / "bench" / "shutdown_check.py"


def _one_try(*args):
    """``one_try`` of the developer tool (tools/ is not a package)."""
    spec = importlib.util.spec_from_file_location("shutdown_check", _TOOL)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool.one_try(*args)


def test_sigterm_while_replaying_is_clean_and_the_recording_complete(tmp_path):
    r = _one_try(0, signal.SIGTERM, tmp_path, fresh_domain_id())
    assert r["clean"], r
    assert all(v["status"] == 0 and not v["traceback"] for v in r["nodes"].values()), r
    assert r["recording"] == "complete" and r["recorded_messages"] > 0, r
