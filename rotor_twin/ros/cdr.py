"""Messages serialized once: fixed-layout outputs whose numbers are written straight into CDR bytes.

Publishing a Python message makes rclpy convert it field by field into a C struct, which the
middleware then serializes: per WrenchStamped that conversion is about as costly as the send
itself (measured in docs/performance.md).  A twin's outputs have a fixed layout
(the frame name and the array sizes never change), so each is serialized once by rclpy
(``serialize_message``) into a template, and per tick only its stamp and numbers are written into
the bytes, which ``Publisher.publish`` sends as they are (``publish_raw``); the recorder writes the
same bytes.  Where the template is not little-endian plain CDR (the only layout written here), the
caller falls back to the message.

The layout facts used, all checked against ``serialize_message`` in ``test/test_ros_cdr.py``:
the 4-byte encapsulation header comes first; a message starting with ``std_msgs/Header`` has its
stamp (int32 sec, uint32 nanosec) at bytes 4..12; fixed-size trailing doubles (a Wrench, a
Float64MultiArray's data) are the last bytes of the buffer.
"""
import struct

import numpy as np
from rclpy.serialization import serialize_message

__all__ = ["RawMessage", "little_endian_cdr"]

_STAMP = struct.Struct("<iI")


def little_endian_cdr(data):
    """Whether serialized bytes are plain CDR, little-endian (encapsulation 0x0001)."""
    return len(data) >= 4 and data[0] == 0 and data[1] == 1


class RawMessage:
    """One message serialized once; ``values`` is a writable view of its last ``n_doubles`` doubles.

    Parameters
    ----------
    msg : a ROS message
        The template (frame names, array layout, and zeros or constants where the numbers go).
    n_doubles : int
        How many float64 at the end of the message are written per publish.
    stamped : bool
        The message starts with a std_msgs/Header whose stamp :meth:`stamp` sets.
    """

    def __init__(self, msg, n_doubles, stamped=False):
        cls = type(msg)
        self.type_name = f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
        self.buf = bytearray(serialize_message(msg))
        if not little_endian_cdr(self.buf):
            raise ValueError(f"{self.type_name}: not little-endian CDR")
        self.stamped = stamped
        self.values = np.frombuffer(self.buf, dtype="<f8", count=n_doubles, offset=len(self.buf) - 8 * n_doubles)

    def stamp(self, t_ns):
        """Set the header stamp to ROS time ``t_ns`` [ns]."""
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        _STAMP.pack_into(self.buf, 4, sec, nsec)

    def data(self):
        """The serialized message now (a copy: rclpy publishes ``bytes``)."""
        return bytes(self.buf)
