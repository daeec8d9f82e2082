"""``rotor-twin forecast-score`` on a tiny case: it does the work it reports, and bad input is one line."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _run(*args):
    return subprocess.run([sys.executable, "-m", "rotor_twin", "forecast-score", *args], capture_output=True,
                          text=True, cwd=ROOT)


def test_a_short_turbulent_run_is_scored_with_the_work_it_reports(tmp_path):
    png = tmp_path / "rel.png"
    r = _run("--no-paper", "--turbulent", "1", "--duration-s", "40", "--wind-m-s", "12:12", "--members", "2",
             "--png", str(png), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    (run,) = out["runs"]
    assert run["look_aheads"] == 41 and run["output_instants"] == 4001        # 1 Hz and 100 Hz over 40 s
    assert "[1/1] turb_12.0ms_A_s1000" in r.stderr
    for key, rate_hz in (("steady-state (today)", 10), ("look-ahead ensemble", 1)):
        s = out["scores"][key]
        assert 0 < s["pairs"] <= (10 * rate_hz + 1) * 8   # the forecasts at 0 .. 10 s have their horizon inside
        assert len(s["reliability"]) == 10 and sum(b["count"] for b in s["reliability"]) == s["pairs"]
    assert png.stat().st_size > 10_000


def test_bad_options_are_one_line():
    for args, key in ((["--turbulent", "-1"], "--turbulent"), (["--wind-m-s", "3"], "--wind-m-s"),
                      (["--classes", "D"], "--classes"), (["--members", "0"], "--members")):
        r = _run(*args)
        assert r.returncode == 2 and r.stderr.startswith(f"rotor-twin: error: {key}: "), r.stderr
        assert r.stderr.count("\n") == 1
