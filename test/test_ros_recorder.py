"""The recorder's failure is said once (issue 18): a full disk stops the recording, /diagnostics
says ERROR, and the ``on_error`` callback (twin_node: its logger's ``error``) gets one line.

The full disk is a ``.mcap`` link to /dev/full, where every write fails with ENOSPC (as in
test_twin_node's full-disk test, which checks the line in the node's log).  No ROS needed.
"""
import struct
import time

from ros_util import wait_until

from rotor_twin.monitor import ERROR
from rotor_twin.ros.recorder import Recorder

FLOAT64 = "std_msgs/msg/Float64"


def cdr_float64(value):
    return b"\x00\x01\x00\x00" + struct.pack("<d", value)


def test_a_full_disk_is_reported_once_to_on_error(tmp_path):
    rec = tmp_path / "full.mcap"
    rec.symlink_to("/dev/full")
    lines = []
    r = Recorder(rec, 0.02, serialize=None, on_error=lines.append)
    t0 = time.monotonic()
    k = 0
    while r.error is None and time.monotonic() - t0 < 30.0:      # write until the first flush fails
        r.write_serialized("/x", FLOAT64, cdr_float64(k), k * 1_000_000)
        k += 1
        time.sleep(0.001)
    wait_until(lambda: r.error is not None, 30.0, "the recording to stop")
    for j in range(100):                                          # more writes after the failure: dropped
        r.write_serialized("/x", FLOAT64, cdr_float64(j), (k + j) * 1_000_000)
    r.close()
    r.close()
    level, message, _ = r.status()
    assert level == ERROR and "No space left on device" in message
    assert lines == [message], lines                              # once, the line /diagnostics shows


def test_a_working_recording_calls_on_error_never(tmp_path):
    lines = []
    r = Recorder(tmp_path / "ok.mcap", 0.02, serialize=None, on_error=lines.append)
    for k in range(100):
        r.write_serialized("/x", FLOAT64, cdr_float64(k), k * 1_000_000)
    r.close()
    assert r.error is None and r.written == 100 and lines == []
