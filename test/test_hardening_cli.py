"""Issue 8: every bad command-line argument, scenario and output path is one line and exit 2.

Each case is a real ``rotor-twin`` process; its exit status and its whole stderr are checked (one
line, ``rotor-twin: error: <key>: ...``, no traceback).  The cases run four at a time: each is one
cheap CLI call that fails before any work.
"""
import json
import os
import resource
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
MODEL = str(ROOT / "config/turbine_10mw.yaml")


def rotor_twin(*args, preexec_fn=None, timeout=120):
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "rotor_twin", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=timeout, preexec_fn=preexec_fn)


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


def model_with(tmp_path, name, old, new):
    text = Path(MODEL).read_text()
    assert old in text
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.fixture(scope="module")
def bad_inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    (d / "one_row.csv").write_text("time_s,wind_m_s\n0,10\n")
    (d / "far.csv").write_text("time_s,wind_m_s\n0,10\n1e12,10\n")
    (d / "deep.yaml").write_text("x: " + "[" * 5000 + "]" * 5000 + "\n")
    (d / "big.yaml").write_text("# padding\n" * 500_000)
    (d / "a_file").write_text("not a directory\n")
    (d / "dir.csv").mkdir()
    locked = d / "locked.csv"
    locked.write_text("old\n")
    if os.geteuid() == 0 and shutil.which("chattr"):
        subprocess.run(["chattr", "+i", str(locked)], check=True)     # root ignores file modes; not this flag
    else:
        locked.chmod(0o444)
    models = {
        "dup": model_with(d, "dup.yaml", "  length_m: 10.0\n", "  length_m: 10.0\n  length_m: 20.0\n"),
        "n2000": model_with(d, "n2000.yaml", "n_elements: 50 ", "n_elements: 2000 "),
        "cutout": model_with(d, "cutout.yaml", "cut_out_wind_m_s: 25.0", "cut_out_wind_m_s: 8.0"),
    }
    yield d, models
    if os.geteuid() == 0 and shutil.which("chattr"):
        subprocess.run(["chattr", "-i", str(locked)], check=False)


def test_every_bad_argument_is_one_line_and_exit_2(bad_inputs):
    d, m = bad_inputs
    sim = ("simulate", MODEL, "--method", "sde", "--dof", "8")
    cases = [
        # (arguments, the key the line must name)
        (("campbell", MODEL, "--range-rpm", "1:inf:5"), "--range-rpm"),
        (("campbell", MODEL, "--speeds-rpm", ""), "--speeds-rpm"),
        (("campbell", MODEL, "--speeds-rpm", "1,,5"), "--speeds-rpm"),
        (("harmonic", MODEL, "--speeds-rpm", "-1,2"), "--speeds-rpm"),
        (("modes", MODEL, "--speed-rpm", "nan"), "--speed-rpm:"),
        (("campbell", MODEL, "--modes", "100000"), "--modes"),
        (("campbell", MODEL, "--png", d / "plot.jpg"), "--png"),
        (("campbell", m["n2000"]), "shaft.n_elements: 2000 elements"),
        (("bearings", d / "deep.yaml"), "nesting deeper than 64"),
        (("bearings", d / "big.yaml"), "allowed at most 4 MiB"),
        (("bearings", m["dup"]), "duplicate key 'length_m' (first at line 10, again at line 11)"),
        (("simulate", m["cutout"], "--method", "sde"), "rating.cut_out_wind_m_s"),
        ((*sim, "--t-end", "inf"), "--t-end"),
        ((*sim, "--t-end", "nan"), "--t-end"),
        ((*sim, "--t-end", "1e9"), "--t-end"),
        ((*sim, "--t-end", "abc"), "--t-end"),
        ((*sim, "--scenario", d / "far.csv"), "far.csv: its end time"),
        ((*sim, "--scenario", d / "one_row.csv"), "one_row.csv: its end time"),
        ((*sim, "--wind-filter-s", "-5"), "--wind-filter-s"),
        ((*sim, "--wind-filter-s", "nan"), "--wind-filter-s"),
        ((*sim, "--dt", "nan"), "--dt"),
        ((*sim, "--decimate", "0"), "--decimate"),
        (("simulate", MODEL, "--method", "sde", "--dof", "10000"), "--dof: 10000 modes"),
        (("simulate", MODEL, "--method", "lumped", "--dof", "10000"), "--dof: 10000 is 2500 elements"),
        ((*sim, "--out", "run.txt"), "--out"),
        ((*sim, "--out", "/dev/full"), "--out"),
        ((*sim, "--out", d / "a_file" / "run.csv"), "is not a directory"),
        ((*sim, "--out", d / "locked.csv"), "cannot be overwritten"),
        ((*sim, "--out", d / "dir.csv"), "is a directory"),
        (("harmonic", MODEL, "--no-such-option"), "unrecognized arguments"),
    ]
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda c: rotor_twin(*c[0]), cases))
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
    from rotor_twin.sim.stream import run_transient
    from rotor_twin.sim.transient import _Collect, run_shaft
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
