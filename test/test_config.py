"""Model files: the two shipped configurations load; bad files give one clear line (issue 2)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rotor_twin.config import ConfigError, load_model

ROOT = Path(__file__).resolve().parent.parent


def test_shipped_models_load():
    a = load_model(ROOT / "config/turbine_10mw.yaml")
    b = load_model(ROOT / "config/paper_table1.yaml")
    assert a.shaft.n_elements == 50 and len(a.bearings) == 4 and a.excitation[0].law == "speed_squared"
    assert b.excitation[0].law == "constant" and all(x.model == "short_bearing" for x in b.bearings)
    assert a.reductions.static_nominal_speed_rpm == 4.3
    assert len(a.sha256) == 64 and a.sha256 != b.sha256


def mutate(tmp_path, edit, name="bad.yaml"):
    data = json.loads(json.dumps(yaml.safe_load((ROOT / "config/turbine_10mw.yaml").read_text())))  # unshare anchors
    edit(data)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


BAD = {
    "missing key": (lambda d: d["shaft"].pop("length_m"), "shaft.length_m: missing required key"),
    "negative length": (lambda d: d["shaft"].__setitem__("length_m", -3.0), "shaft.length_m: -3 is outside"),
    "non-increasing speeds": (lambda d: d["bearings"][1]["table"].__setitem__("speed_rpm", [1.0, 5.0, 2.5, 10.0]),
                              "bearings[1].table.speed_rpm: values must be strictly increasing"),
    "bearing outside shaft": (lambda d: d["bearings"][3].__setitem__("z_m", 12.0),
                              "bearings[3].z_m: 12 m lies outside the shaft; allowed range [0, 10] m"),
    "unknown bearing model": (lambda d: d["bearings"][0].__setitem__("model", "magnetic"),
                              "bearings[0].model: 'magnetic' is not one of table, short_bearing"),
    "wrong table length": (lambda d: d["bearings"][2]["table"].__setitem__("kxx", [1.0, 2.0]),
                           "bearings[2].table.kxx: expected 4 values (one per speed_rpm entry), got 2"),
    "misspelled key": (lambda d: d["damping"].__setitem__("alpah_1_s", 3.0), "damping: unknown key(s) alpah_1_s"),
    "bad law": (lambda d: d["excitation"].__setitem__("law", "cubic"),
                "excitation.law: 'cubic' is not one of constant, speed_squared"),
    "text for number": (lambda d: d["disks"][0].__setitem__("mass_kg", "heavy"),
                        "disks[0].mass_kg: expected a number, got 'heavy'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_model_files_give_clear_errors(tmp_path, case):
    edit, message = BAD[case]
    p = mutate(tmp_path, edit)
    with pytest.raises(ConfigError) as exc:
        load_model(p)
    text = str(exc.value)
    assert message in text and "\n" not in text and str(p) in text


@pytest.mark.parametrize("case", ["bearing outside shaft", "unknown bearing model", "missing key"])
def test_cli_prints_one_line_and_no_traceback(tmp_path, case):
    p = mutate(tmp_path, BAD[case][0])
    r = subprocess.run([sys.executable, "-m", "rotor_twin", "campbell", str(p), "--undamped"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rotor-twin: error: ") and BAD[case][1] in lines[0]
    assert "Traceback" not in r.stderr


def test_missing_file_and_broken_yaml(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_model(tmp_path / "nope.yaml")
    p = tmp_path / "broken.yaml"
    p.write_text("shaft: {length_m: 10\n  n_elements: [")
    with pytest.raises(ConfigError, match="not valid YAML at line"):
        load_model(p)


def test_yaml_12_floats_are_numbers():
    from rotor_twin.config import yaml_load
    assert yaml_load("a: 2.0e11\nb: 1e10\nc: -3E-2") == {"a": 2.0e11, "b": 1e10, "c": -3e-2}
