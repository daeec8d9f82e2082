"""The worker side of a Dask sweep: a worker plugin that gives every worker the client's prepared model.

:func:`.run.run_sweep` registers one :class:`SweepModel` per sweep before it submits the cases.
The scheduler keeps it and sets it up on every worker, those running and those joining later (a
worker that replaces a killed one, a node that comes up late), so the tasks carry only a token,
the wind speed and the seed, and no task depends on data that a dying worker could take with it.
Needs ``distributed`` (imported by :func:`.run.run_sweep` only when a sweep runs on Dask).
"""
import ctypes
import os
import sys

from distributed.diagnostics.plugin import WorkerPlugin

from .cases import prepared, run_case

__all__ = ["SweepModel", "run_installed_case"]

_INSTALLED = {}          # token -> SweepSettings of the sweeps set up in this worker process


class SweepModel(WorkerPlugin):
    """Installs ``prep`` (:func:`.cases.prepared` in the client) for ``settings`` under ``token``.

    Setting up refuses a model prepared by other rotor_twin sources than the worker runs (a
    one-line :class:`rotor_twin.config.ConfigError` that reaches the client).
    """

    def __init__(self, token, settings, prep):
        self.token, self.settings, self.prep = token, settings, prep

    def setup(self, worker):
        prepared(self.settings, self.prep)
        heap_for_large_arrays()
        _INSTALLED[self.token] = self.settings

    def teardown(self, worker):
        _INSTALLED.pop(self.token, None)


_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3      # glibc mallopt parameters (malloc.h)


def heap_for_large_arrays():
    """Let glibc serve a case's arrays (up to 32 MiB) from the heap and keep up to 64 MiB of it.

    A Dask nanny starts its worker with ``MALLOC_TRIM_THRESHOLD_=65536``, which also freezes
    glibc's mmap threshold at 128 kB: every array of a 30 s chunk is then mapped and unmapped
    again, and a case costs about 40 % more CPU (0.36 s against 0.26 s, 6.6 times the page faults;
    docs/performance.md).  Returns whether both settings took (False off glibc: nothing to do).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20)) and bool(libc.mallopt(_M_TRIM_THRESHOLD, 64 << 20))
    except (OSError, AttributeError):   # not glibc (musl has no mallopt)
        return False


def run_installed_case(token, wind_m_s, seed, wind_series=None, run=None):
    """The task: :func:`.cases.run_case` with the settings and model :class:`SweepModel` installed."""
    settings = _INSTALLED.get(token)
    if settings is None:
        raise RuntimeError(f"sweep worker (pid {os.getpid()}): sweep {token} was not set up in this worker "
                           "(its SweepModel plugin failed or was removed)")
    return run_case(settings, wind_m_s, seed, wind_series, run)
