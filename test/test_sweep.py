"""Load-case sweeps: IEC NTM wind, Rayleigh weighting, Dask execution (serial = 1 = 2 workers,
a worker SIGKILLed mid-sweep) and the CLI outputs.  Tiny sweeps (seconds of simulated time)."""
import json
import os
import platform
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.signal import welch

from rotor_twin.cli import main
from rotor_twin.config import load_model
from rotor_twin.resources import config_path
from rotor_twin.sweep import SweepSettings, case_list, lifetime, run_sweep
from rotor_twin.sweep.report import case_rows
from rotor_twin.sweep.wind import (
    kaimal_length_scale_m,
    kaimal_psd,
    ntm_sigma_m_s,
    ntm_wind,
    rayleigh_bin_probabilities,
    rayleigh_cdf,
)


@pytest.fixture(scope="module")
def spec():
    return load_model(config_path("turbine_10mw.yaml"))


def tiny(spec, **kw):
    return SweepSettings(spec=spec, **{"duration_s": 4.0, "lead_in_s": 1.0, **kw})


def test_ntm_sigma_and_length_scale_follow_iec_61400_1():
    assert ntm_sigma_m_s(10.0, "A") == pytest.approx(0.16 * (7.5 + 5.6))
    assert ntm_sigma_m_s(10.0, "C") == pytest.approx(0.12 * 13.1)
    assert kaimal_length_scale_m(119.0) == pytest.approx(8.1 * 42.0)
    assert kaimal_length_scale_m(30.0) == pytest.approx(8.1 * 0.7 * 30.0)


def test_ntm_wind_is_reproducible_has_sigma_1_and_the_kaimal_spectrum():
    v, dt, t_end = 12.0, 0.05, 600.0
    t, u = ntm_wind(v, t_end, dt, seed=3)
    t2, u2 = ntm_wind(v, t_end, dt, seed=3)
    np.testing.assert_array_equal(u, u2)
    assert not np.array_equal(u, ntm_wind(v, t_end, dt, seed=4)[1])
    assert not np.array_equal(u, ntm_wind(14.0, t_end, dt, seed=3)[1])
    sigma = ntm_sigma_m_s(v)
    assert u.mean() == pytest.approx(v, abs=1e-9) and u.std() == pytest.approx(sigma, rel=1e-9)
    # ensemble spectrum against Kaimal, scaled by the variance the discrete sum captures (f >= 1/T)
    length = kaimal_length_scale_m(119.0)
    n = t.size + (t.size % 2)
    f_grid = np.arange(1, n // 2) / (n * dt)
    captured = np.sum(kaimal_psd(f_grid, v, sigma, length)) / (n * dt) / sigma ** 2
    psd = np.mean([welch(ntm_wind(v, t_end, dt, seed=s)[1], fs=1 / dt, nperseg=1024)[1] for s in range(30)], axis=0)
    f = welch(u, fs=1 / dt, nperseg=1024)[0]
    band = (f > 0.05) & (f < 5.0)
    ratio = psd[band] / (kaimal_psd(f[band], v, sigma, length) / captured)
    assert np.all(np.abs(ratio - 1) < 0.15), ratio


def test_rayleigh_bins():
    p = rayleigh_bin_probabilities([4.0, 6.0, 8.0], 10.0)
    np.testing.assert_allclose(p, np.diff(rayleigh_cdf([3.0, 5.0, 7.0, 9.0], 10.0)))
    assert rayleigh_cdf(20.0, 10.0) == pytest.approx(1 - np.exp(-np.pi))
    assert rayleigh_bin_probabilities(np.arange(4, 25, 2.0), 10.0).sum() == pytest.approx(
        rayleigh_cdf(25.0, 10.0) - rayleigh_cdf(3.0, 10.0))


def test_lifetime_weights_cases_by_rayleigh_hours(spec):
    def case(v, seed, s):
        return {"wind_m_s": v, "seed": seed, "bearings": [
            {"name": f"bearing_{b + 1}", "z_m": 0.0, "sum_fx_n_m": s * (b + 1), "sum_fy_n_m": 2 * s}
            for b in range(4)]}
    res = [case(6.0, 1, 1e20), case(6.0, 2, 3e20), case(10.0, 1, 5e20)]
    life = lifetime(res, spec, 600.0, "I", 20.0)
    p = rayleigh_bin_probabilities([6.0, 10.0], 10.0)
    t_life = 20 * 365.25 * 86400
    total = p[0] * t_life / 600 * 2e20 + p[1] * t_life / 600 * 5e20
    assert life["bearings"][0]["fx"]["del_n"] == pytest.approx((total / t_life) ** 0.25, rel=1e-12)
    assert life["bearings"][0]["fx"]["damage"] == pytest.approx(total / (2e6 * 1e6 ** 4), rel=1e-12)
    assert life["bins"][1]["hours"] == pytest.approx(p[1] * t_life / 3600)


def test_serial_one_and_two_workers_give_bit_identical_results(spec):
    settings = tiny(spec)
    cases = case_list([8.0, 14.0], 2)
    serial, info0 = run_sweep(settings, cases, workers=0)
    one, info1 = run_sweep(settings, cases, workers=1)
    two, info2 = run_sweep(settings, cases, workers=2)
    assert info0["engine"] == "serial" and info1["workers"] == 1 and info2["workers"] == 2
    assert case_rows(serial) == case_rows(one) == case_rows(two)
    assert [(r["wind_m_s"], r["seed"]) for r in two] == cases
    # the model is built once, in this process (the serial run); no worker builds one: they get the client's
    assert sum(r["model_built"] for r in serial) == 1 and info1["prepare_s"] == info2["prepare_s"] == 0.0
    assert not any(r["model_built"] for r in one + two)
    assert len({r["worker_pid"] for r in two}) == 2 and os.getpid() not in {r["worker_pid"] for r in one + two}
    assert serial[0]["bearings"][1]["del_fx_n"] > 0 and serial[0]["bearings"][1]["fx_peak_n"] > 0


def test_a_worker_refuses_a_model_prepared_by_other_sources_or_for_other_settings(spec):
    from dataclasses import replace

    from rotor_twin.config import ConfigError
    from rotor_twin.sweep import cases as sweep_cases
    settings = tiny(spec)
    prep, _ = sweep_cases.prepared(settings)
    sweep_cases._CACHE.clear()
    try:
        with pytest.raises(ConfigError, match="install the same rotor_twin on every worker"):
            sweep_cases.prepared(settings, replace(prep, sources="0" * 16))
        with pytest.raises(ValueError, match="other settings"):
            sweep_cases.prepared(tiny(spec, dt_s=5e-4), prep)
        assert sweep_cases.prepared(settings, prep) == (prep, False)
    finally:
        sweep_cases._CACHE.clear()


def test_a_worker_killed_mid_sweep_and_the_sweep_still_completes_identically(spec):
    settings = tiny(spec, duration_s=6.0)
    cases = case_list([6.0, 10.0, 14.0, 18.0], 3)
    killed = []

    def kill_one(done, result):
        if done == 2 and not killed:
            killed.append(result["worker_pid"])
            os.kill(result["worker_pid"], signal.SIGKILL)

    res, info = run_sweep(settings, cases, workers=2, progress=kill_one)
    ref, _ = run_sweep(settings, cases, workers=0)
    assert killed and all(r is not None for r in res)
    assert case_rows(res) == case_rows(ref)
    later = [r for r in res if r["worker_pid"] not in killed]
    assert len({r["worker_pid"] for r in res}) >= 2 and later
    assert info["worker_processes"] == len({r["worker_pid"] for r in res})


def test_cli_writes_table_json_and_plots(tmp_path, capsys):
    import pyarrow.parquet as pq
    out = tmp_path / "sw"
    code = main(["sweep", str(config_path("turbine_10mw.yaml")), "--wind-speeds", "6:12:6", "--seeds", "2",
                 "--duration", "3", "--lead-in", "1", "--workers", "0", "--out", str(out), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert [(c["wind_m_s"], c["seed"]) for c in doc["cases"]] == [(6.0, 1), (6.0, 2), (12.0, 1), (12.0, 2)]
    for key in ("z_m", "fx_peak_n", "fy_peak_n", "del_fx_n", "del_fy_n"):
        assert key in doc["cases"][0]["bearings"][1]
    assert {"del_n", "damage"} <= set(doc["lifetime"]["bearings"][1]["fx"])
    assert json.loads((out / "sweep.json").read_text())["cases"] == doc["cases"]
    table = pq.read_table(out / "cases.parquet").to_pylist()
    assert len(table) == 4 and table[2]["bearing_2_del_fx_n"] == doc["cases"][2]["bearings"][1]["del_fx_n"]
    assert (out / "cases.csv").read_text().count("\n") == 5
    assert (out / "del_vs_wind.png").stat().st_size > 10_000 and (out / "peak_vs_wind.png").stat().st_size > 10_000


@pytest.fixture(scope="module")
def dask_processes(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes, started as they would be on other machines.

    Yields the scheduler address and the worker processes; torn down with SIGTERM, and each
    process must exit cleanly (status 0) within the time allowed.
    """
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    dask_cli = [sys.executable, "-m", "dask"]
    logs = []

    def start(name, *args):
        log = open(d / f"{name}.log", "w")
        logs.append(log)
        return subprocess.Popen([*dask_cli, *args], stdout=log, stderr=subprocess.STDOUT)

    scheduler = start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                      "--scheduler-file", str(sched_file))
    procs = [scheduler]
    try:
        deadline = time.monotonic() + 120
        while not (sched_file.exists() and sched_file.stat().st_size) and scheduler.poll() is None:
            assert time.monotonic() < deadline, "dask scheduler did not write its scheduler file"
            time.sleep(0.05)            # polling for the file the scheduler writes when it listens
        assert scheduler.poll() is None, (d / "scheduler.log").read_text()
        address = json.loads(sched_file.read_text())["address"]
        workers = [start(f"worker{i}", "worker", address, "--nthreads", "1", "--nworkers", "1", "--name", f"w{i}",
                         "--host", "127.0.0.1", "--no-dashboard") for i in (1, 2)]
        procs += workers
        from distributed import Client
        with Client(address) as client:
            client.wait_for_workers(2, timeout=120)
        yield address, workers
    finally:
        for p in procs[::-1]:          # workers first, then the scheduler
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        codes = []
        for p in procs[::-1]:
            try:
                codes.append(p.wait(timeout=60))
            except subprocess.TimeoutExpired:
                p.kill()
                codes.append(p.wait())
        for log in logs:
            log.close()
    tails = [(d / f"{n}.log").read_text()[-2000:] for n in ("worker2", "worker1", "scheduler")]
    assert codes == [0, 0, 0], (codes, tails)


def test_cli_on_a_separately_started_scheduler_and_workers_gives_the_same_cases(dask_processes, tmp_path, capsys):
    """--scheduler ADDRESS: ``dask scheduler`` and ``dask worker`` processes started elsewhere run the tasks."""
    address, _ = dask_processes
    argv = ["sweep", str(config_path("turbine_10mw.yaml")), "--wind-speeds", "8,14", "--seeds", "2", "--duration", "3",
            "--lead-in", "1", "--json"]
    assert main([*argv, "--scheduler", address, "--out", str(tmp_path / "a")]) == 0
    remote = json.loads(capsys.readouterr().out)
    assert main([*argv, "--workers", "0", "--out", str(tmp_path / "b")]) == 0
    local = json.loads(capsys.readouterr().out)
    assert remote["engine"] == f"scheduler {address}" and remote["cases"] == local["cases"]
    assert remote["lifetime"] == local["lifetime"]
    assert remote["worker_processes"] == 2 and str(os.getpid()) not in remote["workers"]
    assert not any(t["model_built"] for t in remote["tasks"])


def test_separately_started_workers_refuse_a_model_from_other_rotor_twin_sources(dask_processes, spec):
    from dataclasses import replace

    from distributed import Client

    from rotor_twin.config import ConfigError
    from rotor_twin.sweep.cases import prepared
    from rotor_twin.sweep.plugin import SweepModel
    settings = tiny(spec)
    prep, _ = prepared(settings)
    with Client(dask_processes[0]) as client, pytest.raises(ConfigError, match="same rotor_twin on every worker"):
        client.register_plugin(SweepModel("t-other", settings, replace(prep, sources="0" * 16)), name="t-other")


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_worker_heap_settings_take_on_glibc():
    from rotor_twin.sweep.plugin import heap_for_large_arrays
    assert heap_for_large_arrays() is True


def test_a_separately_started_worker_killed_mid_sweep_is_replaced_and_the_results_are_unchanged(dask_processes, spec):
    address, workers = dask_processes
    settings = tiny(spec, duration_s=3.0)
    cases = case_list([6.0, 10.0, 14.0], 2)
    killed = []

    def kill_one(done, result):
        if done == 1 and not killed:
            killed.append(result["worker_pid"])
            os.kill(result["worker_pid"], signal.SIGKILL)     # the worker process; its nanny starts a new one

    res, info = run_sweep(settings, cases, scheduler=address, progress=kill_one)
    ref, _ = run_sweep(settings, cases, workers=0)
    assert killed and case_rows(res) == case_rows(ref)
    assert any(r["worker_pid"] not in killed for r in res) and all(w.poll() is None for w in workers)
    from distributed import Client
    with Client(address) as client:
        client.wait_for_workers(2, timeout=120)       # the killed worker's nanny replaced it


def test_cli_names_a_scheduler_it_cannot_reach_in_one_line(tmp_path, capsys):
    import dask
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code = main(["sweep", str(config_path("turbine_10mw.yaml")), "--scheduler", "tcp://127.0.0.1:1",
                     "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("rotor-twin: error: --scheduler: cannot connect to") and err.count("\n") == 1


@pytest.mark.parametrize("args, key", [(["--wind-speeds", "4:2:1"], "--wind-speeds"), (["--seeds", "0"], "--seeds"),
                                       (["--workers", "-1"], "--workers"), (["--duration", "0"], "--duration")])
def test_cli_rejects_bad_input_with_one_line(tmp_path, capsys, args, key):
    code = main(["sweep", str(config_path("turbine_10mw.yaml")), "--out", str(tmp_path), *args])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"rotor-twin: error: {key}") and err.count("\n") == 1


def test_a_case_on_a_given_wind_series_is_the_ntm_case_when_given_the_ntm_series(spec):
    """run_case(..., wind_series=(t, V)) runs on that wind: given the NTM series it gives the NTM case's numbers."""
    from rotor_twin.sweep.cases import run_case
    s = tiny(spec)
    t, u = ntm_wind(10.0, s.lead_in_s + s.duration_s, s.wind_dt_s, 3, s.turbulence_class, s.hub_height_m)
    a, b = run_case(s, 10.0, 3), run_case(s, 10.0, 3, wind_series=(t, u))
    assert a["bearings"] == b["bearings"] and a["mean_wind_m_s"] == b["mean_wind_m_s"]


def test_cli_wind_files_one_case_each_binned_by_their_mean(tmp_path, capsys):
    """--wind-file: a TurbSim file (openfast-io's writer) and an OpenFAST output's Wind1VelX, one case each."""
    from openfast_files import write_binary_outb, write_bts

    from rotor_twin.toolchain import read_toolchain_file
    bts, outb = tmp_path / "turb.bts", tmp_path / "run.outb"
    write_bts(bts, duration_s=5.0, u_hub_m_s=8.0)
    t = np.arange(101) * 0.05
    write_binary_outb(outb, ["Time", "Wind1VelX"], ["(s)", "(m/s)"], [t, 12.0 + np.sin(t)], file_id=3)
    argv = ["sweep", str(config_path("turbine_10mw.yaml")), "--duration", "3", "--lead-in", "1", "--workers", "0",
            "--wind-file", str(bts), "--wind-file", str(outb), "--json"]
    assert main([*argv, "--out", str(tmp_path / "sw")]) == 0
    doc = json.loads(capsys.readouterr().out)
    means = [round(float(np.mean(read_toolchain_file(p).wind_m_s)), 3) for p in (bts, outb)]
    assert [(c["wind_m_s"], c["seed"]) for c in doc["cases"]] == [(means[0], 0), (means[1], 1)]
    assert [b["wind_m_s"] for b in doc["lifetime"]["bins"]] == sorted(means)
    assert main([*argv[:3], "30", *argv[4:], "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rotor-twin: error: --wind-file {bts}: holds 5") and err.count("\n") == 1
