"""The rotor-twin CLI: JSON keys and shapes, plots written (issue 2)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MODEL = str(ROOT / "config/turbine_10mw.yaml")


def run(*args):
    r = subprocess.run([sys.executable, "-m", "rotor_twin", *args], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return r.stdout


def is_png(path):
    return Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and Path(path).stat().st_size > 20000


def test_campbell_undamped_json_and_png(tmp_path):
    png = tmp_path / "campbell.png"
    out = json.loads(run("campbell", MODEL, "--speeds-rpm", "1,2.5,5,10", "--modes", "8", "--undamped", "--json",
                         "--png", str(png)))
    assert out["speeds_rpm"] == [1.0, 2.5, 5.0, 10.0]
    f = np.array(out["frequencies_hz"])
    assert f.shape == (4, 8) and "damping_ratio" not in out
    # the CLI reports the undamped frequencies of the model's own K(Omega), M (checked with a
    # plain generalised eigen-solve here; the physics is checked in test_model_closed_form.py)
    import scipy.linalg as sla

    from rotor_twin.config import load_model
    from rotor_twin.model import build_rotor
    rotor = build_rotor(load_model(MODEL))
    for i, rpm in enumerate(out["speeds_rpm"]):
        f_all = np.sqrt(np.sort(sla.eigvals(rotor.stiffness(rpm * np.pi / 30), rotor.M).real)[:16]) / (2 * np.pi)
        # tracked modes follow crossings, so above 1 rpm they need not be the 8 lowest
        assert all(np.min(np.abs(f_all / v - 1)) < 1e-7 for v in f[i])
    np.testing.assert_allclose(f[0], f_all_at(rotor, 1.0)[:8], rtol=1e-7)
    assert is_png(png)


def f_all_at(rotor, rpm):
    import scipy.linalg as sla
    return np.sqrt(np.sort(sla.eigvals(rotor.stiffness(rpm * np.pi / 30), rotor.M).real)) / (2 * np.pi)


def test_campbell_damped_range(tmp_path):
    out = json.loads(run("campbell", MODEL, "--range-rpm", "0.5:11:8", "--modes", "6", "--json"))
    assert len(out["speeds_rpm"]) == 8
    assert np.array(out["frequencies_hz"]).shape == (8, 6)
    z = np.array(out["damping_ratio"], dtype=float)
    assert z.shape == (8, 6) and np.all((z[np.isfinite(z)] > 0) & (z[np.isfinite(z)] < 1))
    assert {c["mode"] for c in out["crossings"]} >= {1, 2}


def test_modes_json_and_png(tmp_path):
    png = tmp_path / "modes.png"
    out = json.loads(run("modes", MODEL, "--speed-rpm", "8.6", "--modes", "8", "--json", "--png", str(png)))
    assert len(out["frequencies_hz"]) == 8 and len(out["x"]) == 8 and len(out["x"][0]) == 51
    # paper Fig. 7: the modes are nearly planar; the first two are one x and one y mode
    assert sorted(out["dominant_axis"][:2]) == ["x", "y"]
    assert is_png(png)


def test_harmonic_json():
    out = json.loads(run("harmonic", MODEL, "--speeds-rpm", "5,8.6,10", "--json"))
    assert out["speeds_rpm"] == [5.0, 8.6, 10.0]
    assert [b["z_m"] for b in out["bearings"]] == [0.0, 5.0, 8.0, 10.0]
    for b in out["bearings"]:
        assert len(b["fx_amplitude_n"]) == 3 and len(b["fy_amplitude_n"]) == 3


def test_bearings_json():
    out = json.loads(run("bearings", MODEL, "--speeds-rpm", "1,7.5", "--json"))
    b2 = out["bearings"][1]
    assert b2["z_m"] == 5.0 and b2["kxx_n_m"][0] == 1.019e10
    assert abs(b2["kxx_n_m"][1] - 0.5 * (6.401e10 + 7.2011e10)) < 1.0


def test_bad_speed_list_is_one_line():
    r = subprocess.run([sys.executable, "-m", "rotor_twin", "harmonic", MODEL, "--speeds-rpm", "5,abc"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--speeds-rpm" in r.stderr
