"""The worker side of a Dask sweep: a worker plugin that gives every worker the client's prepared model.

:func:`.run.run_sweep` registers one :class:`SweepModel` per sweep before it submits the cases.
The scheduler keeps it and sets it up on every worker, those running and those joining later (a
worker that replaces a killed one, a node that comes up late), so the tasks carry only a token,
the wind speed and the seed, and no task depends on data that a dying worker could take with it.
Needs ``distributed`` (imported by :func:`.run.run_sweep` only when a sweep runs on Dask).
"""
import os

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
        _INSTALLED[self.token] = self.settings

    def teardown(self, worker):
        _INSTALLED.pop(self.token, None)


def run_installed_case(token, wind_m_s, seed, wind_series=None, run=None):
    """The task: :func:`.cases.run_case` with the settings and model :class:`SweepModel` installed."""
    settings = _INSTALLED.get(token)
    if settings is None:
        raise RuntimeError(f"sweep worker (pid {os.getpid()}): sweep {token} was not set up in this worker "
                           "(its SweepModel plugin failed or was removed)")
    return run_case(settings, wind_m_s, seed, wind_series, run)
