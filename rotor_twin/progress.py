"""A minimal progress bar for long CLI work: shown on a terminal (stderr), silent otherwise."""
import sys
import time

__all__ = ["Progress"]


class Progress:
    """``with Progress(total, "label") as p: ... p.update(k)``; draws at most 10 times a second."""

    def __init__(self, total, label="", stream=None, enabled=None):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self._last = 0.0
        self._t0 = time.perf_counter()
        self.done = 0

    def __enter__(self):
        return self

    def update(self, done=None, note=""):
        self.done = self.done + 1 if done is None else done
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and self.done < self.total:
            return
        self._last = now
        frac = min(self.done / self.total, 1.0)
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}% {now - self._t0:6.1f}s {note}".ljust(79)[:79])
        self.stream.flush()

    def __exit__(self, *exc):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
        return False
