"""Moving-window peak of the bearing forces: the largest |force| per channel over the last seconds.

The twin calls :meth:`PeakEnvelope.update` once per tick with the largest |force| of each channel
within that tick.  The window is the half-open time interval (t - window_s, t] ending at the
latest update.  It is kept as a queue built from two stacks, vectorised across channels: new
ticks are pushed onto an *in* stack that keeps only its running maximum; when the oldest tick has
to leave and the *out* stack is empty, the whole in stack moves over at once as an array of suffix
maxima (one ``np.maximum.accumulate``), so that popping the oldest is an index increment and the
window maximum is ``max(out_suffix[head], in_max)``.  Every tick is pushed, moved and popped once:
O(1) amortised per update, however long the window, with no per-channel Python loop.
"""
import numpy as np

__all__ = ["PeakEnvelope"]


class PeakEnvelope:
    """Maximum of per-tick peaks over a sliding time window, per channel.

    Parameters
    ----------
    n_channels : int
        Number of channels n (e.g. 2 per bearing: fx, fy).
    window_s : float
        Window length [s], > 0.

    Notes
    -----
    - Time going backwards (a restarted simulation or a looped bag) empties the window first.
    - After a gap longer than the window only the newest tick is left.  Asked at a time after the
      latest update (``value(t_s)``), the window may be empty: the value is then NaN, so "no data"
      cannot be mistaken for "no force".
    - A NaN peak propagates: the channel's value is NaN until that tick has left the window.
    """

    def __init__(self, n_channels, window_s):
        n_channels = int(n_channels)
        window_s = float(window_s)
        if n_channels < 1:
            raise ValueError(f"n_channels: {n_channels} must be >= 1")
        if not (window_s > 0.0 and np.isfinite(window_s)):
            raise ValueError(f"window_s: {window_s} s must be finite and > 0")
        self._n = n_channels
        self._window_s = window_s
        self.reset()

    @property
    def n_channels(self):
        """Number of channels n."""
        return self._n

    @property
    def window_s(self):
        """Window length [s]."""
        return self._window_s

    @property
    def n_samples(self):
        """Number of ticks currently inside the window (a run of ticks added by :meth:`repeat` counts
        as one)."""
        return len(self._in_t) + len(self._out_t) - self._head

    @property
    def t_last_s(self):
        """Time of the latest update [s], or None before the first."""
        return self._t_last

    def reset(self):
        """Empty the window."""
        self._in_t = []                          # times of the in stack, oldest first
        self._in_v = []                          # their peaks, each (n,)
        self._in_max = np.full(self._n, -np.inf)
        self._out_t = np.empty(0)                # times of the out stack, oldest first
        self._out_suf = np.empty((0, self._n))   # out_suf[i] = max(peaks[i:]) over the out stack
        self._head = 0                           # first out-stack entry still in the window
        self._t_last = None
        self._v_last = None                      # the latest update's peaks

    def update(self, t_s, peak_abs):
        """Add one tick's peaks.

        Parameters
        ----------
        t_s : float
            Time of the tick [s] (sim or wall time; any origin).
        peak_abs : array_like, shape (n,)
            Largest |force| of each channel within the tick [N].
        """
        v = np.array(peak_abs, dtype=float)
        if v.shape != (self._n,):
            raise ValueError(f"peak_abs: shape {v.shape}, expected ({self._n},)")
        t_s = float(t_s)
        if self._t_last is not None and t_s < self._t_last:
            self.reset()
        self._t_last = t_s
        self._in_t.append(t_s)
        self._in_v.append(v)
        self._v_last = v
        np.maximum(self._in_max, v, out=self._in_max)
        self._evict(t_s - self._window_s)

    def repeat(self, t_s):
        """Add a tick whose peaks equal the latest update's (a twin at rest), in O(1) without arrays.

        The same window maximum as ``update(t_s, <the latest peaks>)``: a run of equal peaks in a
        row is kept as its latest tick, which leaves the window last.  Returns whether an older tick
        left the window (else :meth:`value` is unchanged).  Before any update, or with time going
        backwards, it is an update with the latest peaks (or does nothing before any).
        """
        t_s = float(t_s)
        if self._t_last is None:
            return False
        if t_s < self._t_last:
            self.update(t_s, self._v_last)
            return True
        before = self.n_samples
        if self._in_t:
            self._in_t[-1] = t_s
        else:
            self._out_t[-1] = t_s
        self._t_last = t_s
        self._evict(t_s - self._window_s)
        return self.n_samples != before

    def value(self, t_s=None):
        """Maximum per channel over the window [N], shape (n,); NaN when the window is empty.

        Parameters
        ----------
        t_s : float, optional
            The time the window ends at [s]; default (and at least) the latest update's time.  A
            later time only narrows this answer: the window kept for later updates is unchanged.
        """
        if self._t_last is None:
            return np.full(self._n, np.nan)
        self._evict(self._t_last - self._window_s)
        if t_s is not None and float(t_s) > self._t_last:
            return self._value_after(float(t_s) - self._window_s)
        if self._head == len(self._out_t):
            return self._in_max.copy()
        return np.maximum(self._out_suf[self._head], self._in_max)

    def _value_after(self, cutoff_s):
        """Maximum over the ticks after ``cutoff_s``, without dropping any (the rare, O(window) path)."""
        j = int(np.searchsorted(self._out_t, cutoff_s, side="right"))
        out = self._out_suf[j] if j < len(self._out_t) else np.full(self._n, -np.inf)
        k = int(np.searchsorted(self._in_t, cutoff_s, side="right")) if self._in_t else 0
        if k == 0 and self._in_t:
            return np.maximum(out, self._in_max)
        if k < len(self._in_t):
            out = np.maximum(out, np.max(self._in_v[k:], axis=0))
        return np.where(np.isneginf(out), np.nan, out)

    def _evict(self, cutoff_s):
        """Drop every tick at or before ``cutoff_s``."""
        if self._head < len(self._out_t):
            if self._out_t[self._head] > cutoff_s:
                return
            self._head = int(np.searchsorted(self._out_t, cutoff_s, side="right"))
            if self._head < len(self._out_t):
                return
        if not self._in_t or self._in_t[0] > cutoff_s:
            return
        # the out stack is exhausted and the oldest in-stack tick must go: move the in stack over
        self._out_t = np.array(self._in_t)
        self._out_suf = np.maximum.accumulate(np.array(self._in_v)[::-1], axis=0)[::-1]
        self._in_t = []
        self._in_v = []
        self._in_max.fill(-np.inf)
        self._head = int(np.searchsorted(self._out_t, cutoff_s, side="right"))
