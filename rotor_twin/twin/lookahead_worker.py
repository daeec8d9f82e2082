"""The look-ahead off the tick path: one worker thread, one run at a time, never a queue.

:class:`LookAheadWorker` is what the live loop calls (the contract, data one way):

- ``offer(t_ns, snapshot, inputs)`` once per forecast period, on the tick path: it feeds the wind
  statistics and hands the run to the worker thread, or, when the previous run is still going,
  skips this one and counts it (``skipped``).  It returns at once (a lock and an event: a few us);
- ``poll()`` on the tick path: the newest finished :class:`~rotor_twin.twin.lookahead.LookAheadResult`
  not polled yet, or None;
- ``close()`` at shutdown.

The run itself (:meth:`LookAhead.run <rotor_twin.twin.lookahead.LookAhead.run>`) spends its time
in numba kernels compiled ``nogil``, so the tick path keeps the interpreter while the worker
computes; the result is an immutable object handed over under the lock.  ``sync=True`` runs every
offer in the caller's thread instead (offline runs and lock-step tests: then nothing is ever
skipped, and the forecasts are exactly those of a replay, which draws the same seeds).
"""
import threading
import time

from .lookahead import ForecastInputs, LookAhead, LookAheadResult

__all__ = ["LookAheadWorker"]


class LookAheadWorker:
    """Runs a :class:`LookAhead` in a daemon thread, one run at a time (see the module docstring).

    Attributes
    ----------
    offered, skipped, finished : int
        Offers, offers skipped because a run was still going, runs finished.
    busy_s : float
        Thread CPU time spent in runs [s] (``time.thread_time`` of the worker).
    last_cost_s : float
        Wall time of the last run [s].
    """

    def __init__(self, lookahead: LookAhead, sync=False):
        self.lookahead = lookahead
        self.sync = bool(sync)
        self.offered = self.skipped = self.finished = 0
        self.busy_s = self.last_cost_s = 0.0
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._job = None                        # (snapshot, inputs) to run, or None
        self._running = False
        self._result = None                     # the newest result not polled yet
        self._error = None
        self._stop = False
        self._thread = None
        if not self.sync:
            self._thread = threading.Thread(target=self._loop, name="rotor_twin look-ahead", daemon=True)
            self._thread.start()

    def offer(self, t_ns, snapshot, inputs: ForecastInputs):
        """A forecast period fell due at ``t_ns`` [ns]: run from ``snapshot`` (a CoreSnapshot) with
        ``inputs`` held.  Returns True when the run was taken, False when it was skipped."""
        self.offered += 1
        self.lookahead.observe(snapshot.t_s, inputs)
        if self.sync:
            self._finish(*self._timed(snapshot, inputs, None))
            return True
        with self._lock:
            if self._running or self._job is not None:
                self.skipped += 1
                return False
            self._job = (snapshot, inputs, self.lookahead.wind.estimate() if self.lookahead.plant else None)
            self._running = True
        self._wake.set()
        return True

    def poll(self) -> LookAheadResult | None:
        """The newest finished result not returned yet, or None.  A run's exception is raised here."""
        with self._lock:
            r, self._result = self._result, None
            err, self._error = self._error, None
        if err is not None:
            raise err
        return r

    def close(self, timeout_s=5.0):
        """Stop the thread (after the run in progress)."""
        self._stop = True
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    def wait_idle(self, timeout_s=10.0):
        """Block until no run is in progress (tests and benchmarks); returns whether it became idle."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self._lock:
                if not self._running:
                    return True
            time.sleep(0.001)
        return False

    def _timed(self, snapshot, inputs, wind):
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            r, err = self.lookahead.run(snapshot, inputs, wind=wind), None
        except Exception as exc:               # handed to the caller at its next poll
            r, err = None, exc
        return r, err, time.perf_counter() - t0, time.thread_time() - c0

    def _finish(self, r, err, wall_s, cpu_s):
        with self._lock:
            self.last_cost_s = wall_s
            self.busy_s += cpu_s
            if err is None:
                self._result = r
                self.finished += 1
            else:
                self._error = err
            self._running = False

    def _loop(self):
        while True:
            self._wake.wait()
            self._wake.clear()
            if self._stop:
                return
            with self._lock:
                job, self._job = self._job, None
            if job is not None:
                self._finish(*self._timed(*job))
