"""Rainflow counting per ASTM E1049-85 (2017), section 5.4.4, as a batch count and as a streaming counter.

The algorithm (three-point, with the standard's starting-point rule):

1. reduce the series to its turning points (peaks and valleys; a plateau counts once, the first
   and last samples are kept);
2. push each turning point on a stack; while the stack holds three or more points, let X be the
   range of the two newest points and Y the range of the two before it.  If X < Y, read the next
   point.  Otherwise Y is a cycle: if Y contains the stack's first point it counts as a **half**
   cycle and the first point is dropped, else it counts as a **full** cycle and its two points are
   removed (the newest point stays);
3. at the end of the series, each range left on the stack (the residue) counts as a half cycle.

Half cycles are therefore counted as the standard counts them: count 0.5 at their range, both
the half cycles of the starting-point rule and those of the residue (as MLife, pCrunch and the
``rainflow`` package do).  The residue is not "closed" by repeating the series.

:func:`count_cycles` is the batch count (numpy turning points, a Python stack);
:class:`StreamingRainflow` is the same algorithm fed block by block for many channels at once (a
numba kernel): it keeps the last unconfirmed turning point and the stack between blocks, counts
each cycle as it closes, and :meth:`StreamingRainflow.finish_sums` adds the residue without
changing the state.  Fed with any chunking, it counts exactly the cycles of the batch count.
"""
import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit

__all__ = ["Cycles", "turning_points", "count_cycles", "StreamingRainflow", "warm_up"]


@dataclass(frozen=True, eq=False)
class Cycles:
    """Counted cycles of one channel, in the order they were counted.

    Attributes
    ----------
    ranges, means, counts : ndarray, shape (k,)
        Range (peak to valley) and mean of each cycle [unit of the signal]; count 1.0 (full) or
        0.5 (half).
    """

    ranges: np.ndarray
    means: np.ndarray
    counts: np.ndarray

    def sum_power(self, m):
        """sum_i n_i S_i^m [unit^m]."""
        return float(np.sum(self.counts * self.ranges ** m))


def turning_points(x):
    """Turning points of a series (first and last sample kept, plateaus counted once), shape (j,)."""
    x = np.asarray(x, dtype=float).reshape(-1)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return x.copy()
    u = x[np.concatenate(([True], np.diff(x) != 0.0))]          # collapse plateaus
    if u.size < 3:
        return u          # a constant series has one turning point and no cycle
    d = np.sign(np.diff(u))
    rev = np.flatnonzero(d[:-1] * d[1:] < 0) + 1
    return np.concatenate(([u[0]], u[rev], [u[-1]]))


def count_cycles(x) -> Cycles:
    """Batch rainflow count of one series (ASTM E1049 5.4.4; see the module docstring)."""
    rng, mean, cnt = [], [], []
    stack = []
    for p in turning_points(x):
        stack.append(float(p))
        while len(stack) >= 3:
            big_x = abs(stack[-1] - stack[-2])
            y = abs(stack[-2] - stack[-3])
            if big_x < y:
                break
            rng.append(y)
            mean.append(0.5 * (stack[-2] + stack[-3]))
            if len(stack) == 3:
                cnt.append(0.5)
                stack.pop(0)
            else:
                cnt.append(1.0)
                last = stack.pop()
                del stack[-2:]
                stack.append(last)
    for a, b in zip(stack, stack[1:]):
        rng.append(abs(b - a))
        mean.append(0.5 * (a + b))
        cnt.append(0.5)
    return Cycles(np.array(rng), np.array(mean), np.array(cnt))


@njit
def _push(stack, top, c, p, m, sums, emit, out, n_out):
    """Push turning point ``p`` on channel ``c``'s stack and count what closes; returns (top, n_out)."""
    stack[c, top] = p
    top += 1
    while top >= 3:
        big_x = abs(stack[c, top - 1] - stack[c, top - 2])
        y = abs(stack[c, top - 2] - stack[c, top - 3])
        if big_x < y:
            break
        if top == 3:
            n = 0.5
        else:
            n = 1.0
        sums[c] += n * y ** m
        if emit:
            out[n_out, 0] = c
            out[n_out, 1] = y
            out[n_out, 2] = 0.5 * (stack[c, top - 2] + stack[c, top - 3])
            out[n_out, 3] = n
            n_out += 1
        if top == 3:
            stack[c, 0] = stack[c, 1]
            stack[c, 1] = stack[c, 2]
            top = 2
        else:
            stack[c, top - 3] = stack[c, top - 1]
            top -= 2
    return top, n_out


@njit
def _feed(y, m, stack, top, cand, cand_open, direction, started, sums, emit, out):
    """Feed samples y (k, c) to the counters of c channels; state arrays are updated in place.

    Returns the number of rows written to ``out`` (c, range, mean, count) when ``emit``.
    """
    n_out = 0
    for c in range(y.shape[1]):
        t = top[c]
        for j in range(y.shape[0]):
            v = y[j, c]
            if not math.isfinite(v):
                continue
            if started[c] == 0:
                started[c] = 1
                t, n_out = _push(stack, t, c, v, m[c], sums, emit, out, n_out)
                cand[c] = v
                cand_open[c] = 0
                direction[c] = 0
                continue
            if v == cand[c]:
                continue
            d = 1 if v > cand[c] else -1
            if direction[c] != 0 and d != direction[c] and cand_open[c] == 1:
                t, n_out = _push(stack, t, c, cand[c], m[c], sums, emit, out, n_out)
            cand[c] = v
            cand_open[c] = 1
            direction[c] = d
        top[c] = t
    return n_out


@njit
def _finish(stack_row, top, cand, cand_open, m, emit, out, c):
    """sum n S^m of what finishing the series would add (the last point, then the residue), and the
    rows written to ``out``; works on a copy of the stack."""
    s = np.empty((1, top + 1))
    for i in range(top):
        s[0, i] = stack_row[i]
    acc = np.zeros(1)
    t, n_out = top, 0
    if cand_open == 1:
        t, n_out = _push(s, t, 0, cand, m, acc, emit, out, 0)
        if emit:
            out[:n_out, 0] = c
    total = acc[0]
    for i in range(t - 1):
        y = abs(s[0, i + 1] - s[0, i])
        total += 0.5 * y ** m
        if emit:
            out[n_out, 0] = c
            out[n_out, 1] = y
            out[n_out, 2] = 0.5 * (s[0, i + 1] + s[0, i])
            out[n_out, 3] = 0.5
            n_out += 1
    return total, n_out


class StreamingRainflow:
    """Rainflow counters for ``n_channels`` signals, fed block by block (ASTM E1049 5.4.4).

    Parameters
    ----------
    wohler_m : float or array_like (n_channels,)
        Exponent m of the accumulated sums sum_i n_i S_i^m [-].
    keep_cycles : bool
        Also keep every counted cycle (tests, small runs); the sums are kept either way.

    Attributes
    ----------
    sums : ndarray, shape (n_channels,)
        sum_i n_i S_i^m over the cycles counted so far (closed ones, without the residue).
    """

    MAX_BLOCK = 65536          # samples per kernel call: bounds the stack headroom per call

    def __init__(self, n_channels, wohler_m, keep_cycles=False):
        self.c = int(n_channels)
        self.m = np.broadcast_to(np.asarray(wohler_m, dtype=float), (self.c,)).copy()
        self.keep = bool(keep_cycles)
        self.reset()

    def reset(self, channels=None):
        """Forget everything (or, with ``channels``, a slice or index array, only those channels)."""
        c = self.c
        if channels is None:
            self.stack = np.zeros((c, 64))
            self.top = np.zeros(c, dtype=np.int64)
            self.cand = np.zeros(c)
            self.cand_open = np.zeros(c, dtype=np.int64)
            self.direction = np.zeros(c, dtype=np.int64)
            self.started = np.zeros(c, dtype=np.int64)
            self.sums = np.zeros(c)
            self._cycles = []
            self._none = np.zeros((0, 4))
            return
        for a in (self.top, self.cand, self.cand_open, self.direction, self.started, self.sums):
            a[channels] = 0

    def feed(self, y):
        """Feed samples ``y`` of shape (k, n_channels) (or (k,) for one channel); non-finite samples are skipped."""
        y = np.asarray(y, dtype=float)
        if y.ndim == 1:
            y = y.reshape(-1, 1)
        for a in range(0, y.shape[0], self.MAX_BLOCK):
            blk = np.ascontiguousarray(y[a:a + self.MAX_BLOCK])
            need = int(self.top.max()) + blk.shape[0] + 2
            if need > self.stack.shape[1]:
                grown = np.zeros((self.c, max(need, 2 * self.stack.shape[1])))
                grown[:, :self.stack.shape[1]] = self.stack
                self.stack = grown
            out = np.empty((self.c * (blk.shape[0] + int(self.top.max()) + 2), 4)) if self.keep else self._none
            n = _feed(blk, self.m, self.stack, self.top, self.cand, self.cand_open, self.direction, self.started,
                      self.sums, self.keep, out)
            if self.keep and n:
                self._cycles.append(out[:n].copy())

    def finish_sums(self, channels=None):
        """sum n S^m per channel if the series ended now: counted cycles plus the last point and the
        residue as half cycles, shape (n_channels,) (or of ``channels``, a slice).  The state is not changed."""
        idx = range(self.c)[channels] if channels is not None else range(self.c)
        out = self.sums[list(idx)].copy()
        for j, c in enumerate(idx):
            extra, _ = _finish(self.stack[c], int(self.top[c]), self.cand[c], int(self.cand_open[c]), self.m[c],
                               False, self._none, c)
            out[j] += extra
        return out

    def cycles(self, channel=0, finish=True) -> Cycles:
        """The cycles of one channel counted so far (``keep_cycles`` only), plus the residue if ``finish``."""
        if not self.keep:
            raise RuntimeError("StreamingRainflow(keep_cycles=False) keeps no cycles")
        rows = np.concatenate(self._cycles) if self._cycles else np.zeros((0, 4))
        rows = rows[rows[:, 0] == channel]
        if finish:
            buf = np.empty((int(self.top[channel]) + 2, 4))
            _, n = _finish(self.stack[channel], int(self.top[channel]), self.cand[channel],
                           int(self.cand_open[channel]), self.m[channel], True, buf, channel)
            rows = np.concatenate([rows, buf[:n]])
        return Cycles(rows[:, 1].copy(), rows[:, 2].copy(), rows[:, 3].copy())

    # -- persistence -------------------------------------------------------------------------
    def state(self, channels=None):
        """The counter's state (of ``channels``, a slice) as plain lists, for a JSON state file."""
        idx = list(range(self.c)[channels] if channels is not None else range(self.c))
        return {"stack": [self.stack[c, :self.top[c]].tolist() for c in idx],
                "cand": self.cand[idx].tolist(), "cand_open": self.cand_open[idx].tolist(),
                "direction": self.direction[idx].tolist(), "started": self.started[idx].tolist(),
                "sums": self.sums[idx].tolist()}

    def load_state(self, st, channels=None):
        """Restore :meth:`state` output (into ``channels``, a slice); raises ValueError (naming the
        field) when it does not fit."""
        idx = list(range(self.c)[channels] if channels is not None else range(self.c))
        c = len(idx)
        for key in ("stack", "cand", "cand_open", "direction", "started", "sums"):
            if key not in st or len(st[key]) != c:
                raise ValueError(f"rainflow state: field {key!r} missing or not {c} channels long")
        stacks = [np.asarray(v, dtype=float).reshape(-1) for v in st["stack"]]
        vals = {k: np.asarray(st[k], dtype=float) for k in ("cand", "cand_open", "direction", "started", "sums")}
        if not (all(np.all(np.isfinite(v)) for v in stacks) and all(np.all(np.isfinite(v)) for v in vals.values())
                and np.all(vals["sums"] >= 0)):
            raise ValueError("rainflow state: non-finite or negative values")
        need = max([len(v) for v in stacks] + [int(self.top.max()) if self.c else 0])
        if need > self.stack.shape[1]:
            grown = np.zeros((self.c, 2 * need))
            grown[:, :self.stack.shape[1]] = self.stack
            self.stack = grown
        for j, ch in enumerate(idx):
            self.stack[ch, :len(stacks[j])] = stacks[j]
            self.top[ch] = len(stacks[j])
        self.cand[idx] = vals["cand"]
        self.cand_open[idx] = vals["cand_open"].astype(np.int64)
        self.direction[idx] = vals["direction"].astype(np.int64)
        self.started[idx] = vals["started"].astype(np.int64)
        self.sums[idx] = vals["sums"]


def warm_up():
    """Compile (or load from the cache) the streaming kernels, e.g. before a live loop starts."""
    s = StreamingRainflow(2, 4.0, keep_cycles=True)
    s.feed(np.array([[0.0, 1.0], [2.0, -1.0], [1.0, 3.0], [3.0, 0.0]]))
    s.finish_sums()
    s.cycles(0)
