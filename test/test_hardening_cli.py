"""Issue 8: every bad command-line argument, scenario and output path is one line and exit 2.

Each case is a real ``rotor-twin`` process; its exit status and its whole stderr are checked (one
line, ``rotor-twin: error: <key>: ...``, no traceback).  The cases run four at a time: each is one
cheap CLI call that fails before any work.
"""
import json
import os
import resource
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from hardening_cases import cli_cases, release

ROOT = Path(__file__).resolve().parent.parent
MODEL = str(ROOT / "config/turbine_10mw.yaml")


def rotor_twin(*args, preexec_fn=None, timeout=120):
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "rotor_twin", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=timeout, preexec_fn=preexec_fn)


def address_space(nbytes):
    """A preexec_fn limiting the child's address space (so 'what fits' is the same on every machine)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (int(nbytes), int(nbytes)))
    return limit


def one_line_error(r, key, status=2):
    """The problem with a finished process, or '' when it failed as promised."""
    lines = r.stderr.splitlines()
    if r.returncode != status:
        return f"exit {r.returncode}, expected {status}; stderr: {r.stderr[-500:]}"
    if len(lines) != 1 or not r.stderr.endswith("\n"):
        return f"{len(lines)} lines on stderr: {r.stderr[-500:]}"
    if "Traceback" in r.stderr or not lines[0].startswith("rotor-twin: error: "):
        return f"not a one-line error: {lines[0]}"
    if key not in lines[0]:
        return f"does not name {key!r}: {lines[0]}"
    return ""


@pytest.fixture(scope="module")
def bad_inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    cases = cli_cases(d)
    yield cases
    release(d)


def test_every_bad_argument_is_one_line_and_exit_2(bad_inputs):
    cases = bad_inputs
    with ThreadPoolExecutor(4) as pool:       # 8 GB of address space: the memory limit is this machine's
        results = list(pool.map(lambda c: rotor_twin(*c[0], preexec_fn=address_space(8e9)), cases))
    problems = [f"{' '.join(map(str, c[0][:1] + c[0][2:]))}: {p}" for c, r in zip(cases, results)
                if (p := one_line_error(r, c[1]))]
    assert not problems, "\n".join(problems)
    one_row = results[[c[1] for c in cases].index("one_row.csv: its end time")]
    assert not one_row.stderr.startswith("rotor-twin: error: --t-end")      # --t-end was not given


def test_a_write_failure_at_the_end_keeps_the_rows_and_says_where(tmp_path):
    """The output file system refuses more than 200 kB (RLIMIT_FSIZE): the run still finishes, prints
    its summary, and the one-line error names the temporary file that holds what was written."""
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
    out = tmp_path / "run.csv"
    r = rotor_twin("simulate", MODEL, "--method", "sde", "--dof", "8", "--t-end", "5", "--json", "--out", out,
                   preexec_fn=limit)
    assert not one_line_error(r, "--out: writing", status=1), r.stderr
    kept = Path(r.stderr.split("is kept in ")[1].strip())
    assert kept.parent == tmp_path and kept.stat().st_size == 200_000 and not out.exists()
    rows = kept.read_text().splitlines()
    assert rows[0].startswith("t_s,omega_rad_s") and len(rows) > 100
    summary = json.loads(r.stdout)
    assert summary["sim_s"] == 5.0 and len(summary["bearings"]) == 4


def test_streamed_csv_equals_the_in_memory_result(tmp_path, spec):
    """The streamed writer (chunks) and the whole-result writer give the same file; peaks agree."""
    from rotor_twin.sim.io import load_wind_source, save_result
    from rotor_twin.sim.stream import run_transient
    from rotor_twin.sim.transient import simulate
    from rotor_twin.sim.writers import CsvWriter
    wind, _ = load_wind_source(ROOT / "config/scenarios/paper_ramp.yaml")
    res = simulate(spec, "sde", 8, wind, 3.0, decimate=3, decimate_states=0)
    save_result(res, tmp_path / "whole.csv")
    w = CsvWriter(tmp_path / "streamed.csv")
    stats = run_transient(spec, "sde", 8, wind, 3.0, consumers=[w], decimate=3, chunk_steps=250)
    w.close(stats)
    assert stats.timing["chunk_steps"] == 252 and stats.n_steps == 3001
    assert (tmp_path / "streamed.csv").read_text() == (tmp_path / "whole.csv").read_text()
    np.testing.assert_array_equal(stats.peak_max_n, res.peak_max_n)
    assert stats.peak_speed_rad_s == pytest.approx(res.omega_rad_s.max(), rel=1e-3)


def test_chunks_hand_over_the_state_exactly(spec):
    """A run in 7 chunks equals one pass of the driveline and the shaft kernel over the whole grid."""
    from rotor_twin.driveline import simulate_driveline
    from rotor_twin.reduction import build_reduced
    from rotor_twin.sim.discrete import discretize
    from rotor_twin.sim.io import load_wind_source
    from rotor_twin.sim.shaft import run_shaft
    from rotor_twin.sim.stream import run_transient
    from rotor_twin.sim.transient import _Collect
    wind, _ = load_wind_source(ROOT / "config/scenarios/paper_ramp.yaml")
    model = build_reduced(spec, "sde", 8)
    dl = simulate_driveline(spec, wind, 1e-3, 30.0)
    disc = discretize(model, 1e-3, dl.omega_rad_s.max(), dl.omega_rad_s.min(), elastic=True)
    ref = run_shaft(disc, dl.omega_rad_s, dl.theta_rad, decimate=1, decimate_states=10)
    keep = _Collect()
    stats = run_transient(spec, "sde", 8, wind, 30.0, consumers=[keep], decimate=1, decimate_states=10, model=model,
                          chunk_steps=4500)
    cols = keep.arrays(8, 16)
    np.testing.assert_array_equal(cols["forces_n"], ref.forces_n[:, :8])
    np.testing.assert_array_equal(cols["states"], ref.states)
    np.testing.assert_array_equal(cols["omega_rad_s"], dl.omega_rad_s)
    np.testing.assert_array_equal(cols["t_s"], dl.t_s)
    np.testing.assert_array_equal(stats.elastic_peak_max_n, ref.peak_max_n[8:])


def test_outputs_are_checked_before_the_work(tmp_path):
    from rotor_twin.outputs import OutputError, SafeOutput, check_output_dir, check_output_file
    assert check_output_file(tmp_path / "new" / "deeper" / "r.csv", "--out", (".csv",)).parent.is_dir()
    with pytest.raises(OutputError, match="the directory .* does not exist"):
        check_output_file(tmp_path / "missing" / "r.mcap", "record_file", create_parents=False)
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is not a directory"):
        check_output_dir(tmp_path / "f" / "cache", "cache_dir")
    target = tmp_path / "keep.png"
    with SafeOutput(target, "--png") as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path
        tmp.write_bytes(b"data")
    assert target.read_bytes() == b"data" and not tmp.exists()
