"""Run a sweep of load cases: serially, or as one task per case on ``dask.distributed``.

By default a :class:`distributed.LocalCluster` of worker processes (one thread each) is started
and closed again; ``scheduler`` connects to an existing cluster instead (``tcp://host:8786``),
whose workers need the same rotor_twin installed.  Each case is one task; results come back in
case order whatever order they finish in, so a sweep gives the same table serially, on one worker
or on many.  A task whose worker dies (killed, out of memory) is re-run elsewhere by the scheduler.

Start-up is what decides a sweep's parallel efficiency (a case is well under a second), so the
client prepares the model once (:func:`.cases.prepared`: model, tables, compiled kernels) and a
worker plugin (:class:`.plugin.SweepModel`) hands that one object to every worker, instead of
each worker building its own; every worker then steps with the client's tables, bit for bit.
On Linux the local workers are forked from the prepared client, so they start with the modules
imported and the kernels loaded; elsewhere (and for an existing cluster's workers) they import
rotor_twin when the plugin arrives and load the kernels from numba's cache with their first case.
"""
import contextlib
import logging
import multiprocessing
import os
import sys
import time
import uuid

from .cases import SweepSettings, prepared, run_case

__all__ = ["case_list", "run_sweep"]


def case_list(wind_speeds_m_s, n_seeds, base_seed=1):
    """[(wind_m_s, seed)], wind-major: seed = base_seed + j, j = 0 .. n_seeds - 1."""
    return [(float(v), int(base_seed + j)) for v in wind_speeds_m_s for j in range(int(n_seeds))]


def _serial(settings, cases, progress):
    out = []
    for i, case in enumerate(cases):
        out.append(run_case(settings, *case))
        progress(i + 1, out[-1])
    return out


def run_sweep(settings: SweepSettings, cases, workers=None, scheduler=None, progress=None):
    """Run ``cases`` [(wind_m_s, seed)] or [(wind_m_s, seed, (t_s, wind_m_s))]; returns (results in case
    order, info dict).

    Parameters
    ----------
    workers : int, optional
        0: serially in this process (no Dask); N >= 1: a LocalCluster of N worker processes
        (default: the machine's cores).
    scheduler : str, optional
        Address of an existing Dask scheduler (then ``workers`` is ignored).
    progress : callable(done, result), optional
        Called as each case finishes, with the number done and that case's result.
    """
    progress = progress or (lambda done, result: None)
    t0 = time.perf_counter()
    if scheduler is None and workers == 0:
        res = _serial(settings, cases, progress)
        return res, {"engine": "serial", "workers": 0, "wall_s": time.perf_counter() - t0}
    try:
        import dask
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        from ..config import ConfigError
        raise ConfigError("rotor-twin sweep needs dask.distributed: pip install 'rotor_twin[sweep]' "
                          "(or --workers 0 to run the cases serially)") from None
    cluster = None
    with dask.config.set({"distributed.worker.multiprocessing-method": _start_method()}):
        if scheduler is None:
            prep, built = prepared(settings)          # before the workers fork: they start with it
            prepare_s = time.perf_counter() - t0
            n = workers or os.cpu_count() or 1
            # CRITICAL: a worker's heartbeat racing the shutdown logs a harmless traceback at ERROR; task
            # errors still reach us through fut.result(), and the processes that ran cases are counted
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.CRITICAL)
            client = Client(cluster)
            engine = f"LocalCluster({n} processes)"
        else:
            try:
                client = Client(scheduler)
            except (OSError, ValueError, TypeError) as exc:
                from ..config import ConfigError
                raise ConfigError(f"--scheduler: cannot connect to {scheduler!r} ({exc})") from None
            engine = f"scheduler {scheduler}"
        token = None
        try:
            if cluster is None:
                t1 = time.perf_counter()
                prep, built = prepared(settings, warm=False)  # this client never calls the kernels
                prepare_s = time.perf_counter() - t1
            from .plugin import SweepModel, run_installed_case
            token = f"rotor-twin-sweep-{uuid.uuid4().hex[:12]}"
            client.register_plugin(SweepModel(token, settings, prep), name=token)
            futures = [client.submit(run_installed_case, token, *case, key=f"case-{i}-{case[0]:g}-{case[1]}",
                                     pure=False) for i, case in enumerate(cases)]
            index = {f.key: i for i, f in enumerate(futures)}
            results = [None] * len(futures)
            done = 0
            for fut in as_completed(futures):
                results[index[fut.key]] = fut.result()
                done += 1
                progress(done, results[index[fut.key]])
            n_workers = len(client.scheduler_info()["workers"])
        finally:
            if cluster is None and token is not None:
                with contextlib.suppress(Exception):      # a closing scheduler: nothing left to unregister
                    client.unregister_worker_plugin(token)
            client.close()
            if cluster is not None:
                cluster.close()
    return results, {"engine": engine, "workers": n_workers, "wall_s": time.perf_counter() - t0,
                     "prepare_s": prepare_s if built else 0.0,
                     "worker_processes": len({r["worker_pid"] for r in results})}


def _start_method():
    """How a LocalCluster starts its workers: forked from the prepared client on Linux, else spawned."""
    return "fork" if sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods() \
        else "spawn"
