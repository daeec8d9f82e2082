"""Smoke tests of the developer tools whose figures the docs quote
(tools/cut_out_plots.py, tools/dlc_transients.py, tools/bench/sweep_scaling.py): each runs on a
tiny case as a process, and the test checks it did the work it reports."""
import json
import subprocess
import sys

from conftest import MODEL, ROOT


def run_tool(*args, timeout=600):
    r = subprocess.run([sys.executable, *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_cut_out_plots_runs_the_winds_before_and_after_and_draws(tmp_path):
    png = tmp_path / "cut_out.png"
    out = run_tool(ROOT / "tools/cut_out_plots.py", MODEL, "--winds", "22", "--seeds", "1", "--duration", "60",
                   "--out", png)
    rows = [line for line in out.splitlines() if line.strip().startswith("22 ")]
    assert len(rows) == 1 and rows[0].count("%") == 2, out          # stopped share before and after
    before, after = (float(v.split("%")[0].split()[-1]) for v in rows[0].split("%")[:2])
    assert 0 <= before <= 100 and 0 <= after <= 100 and png.stat().st_size > 10_000, out


def test_dlc_transients_runs_both_transients_on_every_shaft_model():
    out = run_tool(ROOT / "tools/dlc_transients.py", MODEL, "--start-s", "15", "--stop-s", "10", "--json")
    rows = json.loads(out[out.index("["):])
    assert {(r["kind"], r["method"]) for r in rows} == {(k, m) for k in ("start-up", "shutdown")
                                                        for m in ("lumped", "sde", "cm", "static")}
    for r in rows:
        w, b = r["whole"], r["band"]
        assert w["duration_s"] > 0 and 0 <= b["duration_s"] <= w["duration_s"] + 1e-9, r
        assert w["fx_peak_n"] > 0 and w["del_fx_n"] > 0 and w["fx_peak_n"] >= b["fx_peak_n"], r


def test_sweep_scaling_times_one_and_two_workers_on_the_same_cases():
    out = run_tool(ROOT / "tools/bench/sweep_scaling.py", "--repeats", "1", "--wind-speeds", "8", "--seeds", "2",
                   "--duration", "20")
    lines = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    runs, summary = lines[:-1], lines[-1]
    assert sorted(r["workers"] for r in runs) == [1, 2]
    assert all(r["wall_s"] > 0 and r["case_s"] > 0 for r in runs)
    assert summary["tables_identical"] is True and 0 < summary["efficiency"] < 1.5
