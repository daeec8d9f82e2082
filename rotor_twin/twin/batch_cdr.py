"""A sensor batch's CDR bytes to numbers, without building the message (trajectory_msgs/JointTrajectory).

Deserializing a 100-point JointTrajectory into rclpy's Python objects costs about 380 us (a
JointTrajectoryPoint with four arrays and a Duration per sample; measured on this 2-core VM), four
sensors every 50 ms about 3 % of a core, more than the filter.  twin_node subscribes the sensor
topics raw and reads the numbers straight from the bytes here (one pass, compiled), and
``rotor-twin estimate`` reads a bag's bytes the same way, so both take the samples from the same
code.  What is read: ``header.stamp``, each point's ``positions`` (all of them, in order, so a
point with more or fewer than one position makes the values' length differ from the offsets'; the
estimator then rejects the batch) and ``time_from_start``; the rest is skipped.

Plain CDR (XCDR1) as ROS 2 writes it: a 4-byte encapsulation header (byte 1: 1 little-endian,
0 big-endian), then the fields, each aligned to its size from the end of the header; a string is
a uint32 length (with its NUL) and the bytes, a sequence a uint32 count and the elements
(``test/test_twin_lockstep.py`` checks the reading against rclpy's deserialization).  Only
little-endian is read here (:func:`decode_batch` returns None otherwise, or for bytes that do not
hold a whole message: the caller then deserializes them the ordinary way).
"""
import numpy as np

from .._jit import njit

__all__ = ["decode_batch", "batch_samples", "batch_numbers"]


def _ns(t):
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def batch_samples(msg):
    """A sensor batch (trajectory_msgs/JointTrajectory, one sample per point; an rclpy or a ``rosbags``
    message) as numbers.

    Returns (first stamp [ns] = ``header.stamp``, offsets (n,) [ns] = each point's ``time_from_start``,
    values [SI] = every point's ``positions`` in order).  A point without exactly one position
    makes the values' length differ from the offsets' (the estimator rejects the batch: wrong size).
    """
    points = msg.points
    offsets = [_ns(p.time_from_start) for p in points]
    values = [float(v) for p in points for v in p.positions]
    return _ns(msg.header.stamp), offsets, values


def batch_numbers(data, deserialize):
    """A batch's numbers from its CDR bytes: :func:`decode_batch`, or :func:`batch_samples` of
    ``deserialize(data)`` (a message) where the bytes are not little-endian CDR."""
    got = decode_batch(data)
    return got if got is not None else batch_samples(deserialize(data))


@njit(cache=True)
def _u32(b, p):
    return np.int64(b[p]) | (np.int64(b[p + 1]) << 8) | (np.int64(b[p + 2]) << 16) | (np.int64(b[p + 3]) << 24)


@njit(cache=True)
def _i32(b, p):
    v = _u32(b, p)
    return v - (np.int64(1) << 32) if v >= (np.int64(1) << 31) else v


@njit(cache=True)
def _parse(b, offsets, values):
    """Fill ``offsets`` [ns] and ``values``; returns (status, first stamp [ns], points, values).

    status 0: read; 1: truncated or inconsistent bytes; 2: more points or values than the buffers hold."""
    n = len(b)
    o = 4                                  # CDR origin: after the encapsulation header
    p = 0
    if n < o + 8:
        return 1, 0, 0, 0
    sec = _i32(b, o + p)
    nsec = _u32(b, o + p + 4)
    p += 8
    if o + p + 4 > n:                      # header.frame_id (at an aligned place after the stamp)
        return 1, 0, 0, 0
    p += 4 + _u32(b, o + p)
    p = (p + 3) & ~3
    if o + p + 4 > n:
        return 1, 0, 0, 0
    names = _u32(b, o + p)
    p += 4
    for _ in range(names):
        p = (p + 3) & ~3
        if o + p + 4 > n:
            return 1, 0, 0, 0
        p += 4 + _u32(b, o + p)
    p = (p + 3) & ~3
    if o + p + 4 > n:
        return 1, 0, 0, 0
    points = _u32(b, o + p)
    p += 4
    if points > len(offsets):
        return 2, 0, points, 0
    nv = 0
    cell = np.empty(1, dtype=np.float64)   # a double's 8 bytes copied into an aligned place
    cell_b = cell.view(np.uint8)
    for k in range(points):
        for seq in range(4):               # positions, velocities, accelerations, effort
            p = (p + 3) & ~3
            if o + p + 4 > n:
                return 1, 0, 0, 0
            c = _u32(b, o + p)
            p += 4
            if c > 0:
                p = (p + 7) & ~7
                if o + p + 8 * c > n:
                    return 1, 0, 0, 0
                if seq == 0:
                    if nv + c > len(values):
                        return 2, 0, points, nv + c
                    for i in range(c):
                        q = o + p + 8 * i
                        for j in range(8):
                            cell_b[j] = b[q + j]
                        values[nv + i] = cell[0]
                    nv += c
                p += 8 * c
        p = (p + 3) & ~3
        if o + p + 8 > n:
            return 1, 0, 0, 0
        offsets[k] = _i32(b, o + p) * 1_000_000_000 + _u32(b, o + p + 4)
        p += 8
    return 0, sec * 1_000_000_000 + nsec, points, nv


_EMPTY = np.zeros(0, dtype=np.uint8)


def decode_batch(data, capacity=4096):
    """(first stamp [ns], offsets (n,) int64 [ns], values float64) of a JointTrajectory's CDR bytes, or None.

    None: not little-endian CDR, or bytes that do not hold a whole message (deserialize those)."""
    b = np.frombuffer(data, dtype=np.uint8) if len(data) else _EMPTY
    if len(b) < 4 or b[0] != 0 or b[1] != 1:
        return None
    while True:
        offsets, values = np.empty(capacity, dtype=np.int64), np.empty(capacity)
        status, first, points, nv = _parse(b, offsets, values)
        if status == 1:
            return None
        if status == 0:
            return int(first), offsets[:points], values[:nv]
        capacity = max(2 * capacity, int(points), int(nv))
