"""Broken model files for issue 8's probe: each a YAML text and the key its error must name.

Built from the shipped ``config/turbine_10mw.yaml`` by mutation (a key removed, set to a string,
a negative number, NaN or infinity) plus structural breakage (duplicate keys, deep nesting, an
oversized file, wrong shapes and orders, physically inconsistent values, a model too big for the
machine).  Used by ``test_hardening_model.py`` (in-process) and ``probe_hardening.py`` (processes).
"""
import copy
import os
import shutil
import subprocess
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "config/turbine_10mw.yaml"

# (dotted path, index path into the parsed data)
LEAVES = [
    ("shaft.length_m", ("shaft", "length_m")),
    ("shaft.n_elements", ("shaft", "n_elements")),
    ("shaft.material.density_kg_m3", ("shaft", "material", "density_kg_m3")),
    ("shaft.material.youngs_modulus_pa", ("shaft", "material", "youngs_modulus_pa")),
    ("disks[0].mass_kg", ("disks", 0, "mass_kg")),
    ("disks[1].z_m", ("disks", 1, "z_m")),
    ("bearings[1].z_m", ("bearings", 1, "z_m")),
    ("bearings[2].tilt_stiffness_n_m_rad", ("bearings", 2, "tilt_stiffness_n_m_rad")),
    ("damping.alpha_1_s", ("damping", "alpha_1_s")),
    ("damping.beta_s", ("damping", "beta_s")),
    ("excitation.amplitude_n", ("excitation", "amplitude_n")),
    ("excitation.pole_multiple", ("excitation", "pole_multiple")),
    ("reductions.static_nominal_speed_rpm", ("reductions", "static_nominal_speed_rpm")),
    ("driveline.aero.radius_m", ("driveline", "aero", "radius_m")),
    ("driveline.rating.rated_wind_m_s", ("driveline", "rating", "rated_wind_m_s")),
]
OPTIONAL = ("bearings[2].tilt_stiffness_n_m_rad",)      # has a default: leaving it out is fine
MUTATIONS = {"missing": None, "string": "abc", "negative": -1.0, "nan": float("nan"), "inf": float("inf")}


def _set(data, path, value):
    node = data
    for k in path[:-1]:
        node = node[k]
    if value is None:
        del node[path[-1]]
    else:
        node[path[-1]] = value


def _dump(data):
    return yaml.safe_dump(data, sort_keys=False)


def model_cases():
    """[(name, yaml_text, key_in_message)] of broken model files (about 90)."""
    text = MODEL.read_text()
    base = yaml.safe_load(text)
    out = []
    for key, path in LEAVES:
        for mname, value in MUTATIONS.items():
            if mname == "missing" and key in OPTIONAL:
                continue
            d = copy.deepcopy(base)
            _set(d, path, value)
            out.append((f"{key}={mname}", _dump(d), key.split("[")[0] if mname == "missing" and "[" in key else key))

    def variant(name, key, fn):
        d = copy.deepcopy(base)
        fn(d)
        out.append((name, _dump(d), key))

    def repl(name, key, old, new):
        assert old in text, old
        out.append((name, text.replace(old, new, 1), key))

    repl("duplicate key", "duplicate key 'length_m'", "  length_m: 10.0\n", "  length_m: 10.0\n  length_m: 20.0\n")
    repl("duplicate top key", "duplicate key 'damping'", "damping:\n", "damping: {alpha_1_s: 1.0, beta_s: 0.0}\n"
         "damping:\n")
    out.append(("nested 5000 deep", "x: " + "[" * 5000 + "]" * 5000 + "\n", "nesting deeper than"))
    out.append(("nested mappings 200 deep", "".join("  " * i + f"k{i}:\n" for i in range(200)) + "  " * 200 + "v: 1\n",
                "nesting deeper than"))
    out.append(("file of 5 MB", "# padding\n" * 500_000, "MiB"))
    out.append(("empty file", "", "shaft"))
    out.append(("a list, not a mapping", "- 1\n- 2\n", "top level"))
    out.append(("invalid YAML", "shaft: {length_m: 10\n", "not valid YAML"))
    out.append(("tab indentation", "shaft:\n\tlength_m: 10\n", "not valid YAML"))
    out.append(("binary garbage", "\x00\x01\x02\xff", "not valid YAML"))
    repl("unknown top key", "unknown key(s) shaftt", "shaft:\n", "shaftt: 1\nshaft:\n")
    repl("unknown nested key", "unknown key(s) lenght_m", "  length_m: 10.0\n", "  length_m: 10.0\n  lenght_m: 1.0\n")
    repl("n_elements 1.5", "shaft.n_elements", "n_elements: 50 ", "n_elements: 1.5 ")
    repl("n_elements 0", "shaft.n_elements", "n_elements: 50 ", "n_elements: 0 ")
    repl("n_elements 100000", "shaft.n_elements", "n_elements: 50 ", "n_elements: 100000 ")
    repl("n_elements 2000 (memory)", "shaft.n_elements: 2000 elements", "n_elements: 50 ", "n_elements: 2000 ")
    repl("cut-out below rated", "cut_out_wind_m_s", "cut_out_wind_m_s: 25.0", "cut_out_wind_m_s: 8.0")
    repl("cut-out equal to rated", "cut_out_wind_m_s", "cut_out_wind_m_s: 25.0", "cut_out_wind_m_s: 10.7")
    repl("kinetic above static friction", "kinetic_friction", "kinetic_friction: 0.7", "kinetic_friction: 0.95")
    repl("pitch max below min", "max_deg", "    max_deg: 90.0", "    max_deg: -10.0")
    repl("Cp above Betz", "cp[0][8]", "0.4738, 0.4826", "0.7, 0.4826")
    variant("cp row too short", "cp[1]", lambda d: d["driveline"]["aero"]["cp"][1].pop())
    variant("bearing table speeds not increasing", "speed_rpm",
            lambda d: d["bearings"][0]["table"].__setitem__("speed_rpm", [1.0, 5.0, 2.5, 10.0]))
    variant("bearing table column too short", "kxx",
            lambda d: d["bearings"][0]["table"].__setitem__("kxx", [1.0e10]))
    variant("bearings out of order", "increasing z_m",
            lambda d: d["bearings"].reverse())
    variant("no bearings", "bearings", lambda d: d.__setitem__("bearings", []))
    variant("bearing outside the shaft", "bearings[3].z_m", lambda d: d["bearings"][3].__setitem__("z_m", 12.0))
    variant("unknown bearing model", "bearings[0].model", lambda d: d["bearings"][0].__setitem__("model", "magnetic"))
    variant("inner diameter above outer", "inner_diameter_m",
            lambda d: d["shaft"].__setitem__("inner_diameter_m", 2.0))
    variant("region2 end above rated", "region2_end_rpm",
            lambda d: d["driveline"]["generator"].__setitem__("region2_end_rpm", 20.0))
    variant("SDE speeds not increasing", "sde_reference_speeds_rpm",
            lambda d: d["reductions"].__setitem__("sde_reference_speeds_rpm", [5.0, 1.0]))
    variant("excitation law unknown", "excitation.law", lambda d: d["excitation"].__setitem__("law", "cubic"))
    variant("boolean for a number", "damping.alpha_1_s", lambda d: d["damping"].__setitem__("alpha_1_s", True))
    variant("number for a boolean", "damping.beta_on_bearings",
            lambda d: d["damping"].__setitem__("beta_on_bearings", 1))
    variant("list for a mapping", "shaft", lambda d: d.__setitem__("shaft", [1, 2]))
    return out


def _model_with(d, name, old, new):
    text = MODEL.read_text()
    assert old in text
    p = d / name
    p.write_text(text.replace(old, new, 1))
    return p


def cli_cases(d):
    """[(arguments, key the one line must name)] of bad CLI calls; their input files are made in ``d``."""
    d = Path(d)
    (d / "one_row.csv").write_text("time_s,wind_m_s\n0,10\n")
    (d / "far.csv").write_text("time_s,wind_m_s\n0,10\n1e12,10\n")
    (d / "deep.yaml").write_text("x: " + "[" * 5000 + "]" * 5000 + "\n")
    (d / "big.yaml").write_text("# padding\n" * 500_000)
    (d / "a_file").write_text("not a directory\n")
    (d / "dir.csv").mkdir(exist_ok=True)
    locked = d / "locked.csv"
    locked.write_text("old\n")
    if os.geteuid() == 0 and shutil.which("chattr"):
        subprocess.run(["chattr", "+i", str(locked)], check=True)     # root ignores file modes; not this flag
    else:
        locked.chmod(0o444)
    m = {"dup": _model_with(d, "dup.yaml", "  length_m: 10.0\n", "  length_m: 10.0\n  length_m: 20.0\n"),
         "n2000": _model_with(d, "n2000.yaml", "n_elements: 50 ", "n_elements: 2000 "),
         "cutout": _model_with(d, "cutout.yaml", "cut_out_wind_m_s: 25.0", "cut_out_wind_m_s: 8.0")}
    model = str(MODEL)
    sim = ("simulate", model, "--method", "sde", "--dof", "8")
    return [
        (("campbell", model, "--range-rpm", "1:inf:5"), "--range-rpm"),
        (("campbell", model, "--range-rpm", "5:1:3"), "--range-rpm"),
        (("campbell", model, "--speeds-rpm", ""), "--speeds-rpm"),
        (("campbell", model, "--speeds-rpm", "1,,5"), "--speeds-rpm"),
        (("campbell", model, "--speeds-rpm", "5,1"), "--speeds-rpm"),
        (("harmonic", model, "--speeds-rpm", "-1,2"), "--speeds-rpm"),
        (("harmonic", model, "--speeds-rpm", "1,abc"), "--speeds-rpm"),
        (("harmonic", model, "--method", "fem"), "--method"),
        (("modes", model, "--speed-rpm", "nan"), "--speed-rpm:"),
        (("modes", model, "--speed-rpm", "1,2"), "--speed-rpm:"),
        (("campbell", model, "--modes", "100000"), "--modes"),
        (("campbell", model, "--modes", "0"), "--modes"),
        (("campbell", model, "--png", d / "plot.jpg"), "--png"),
        (("campbell", m["n2000"]), "shaft.n_elements: 2000 elements"),
        (("bearings", d / "deep.yaml"), "nesting deeper than 64"),
        (("bearings", d / "big.yaml"), "allowed at most 4 MiB"),
        (("bearings", d / "missing.yaml"), "file not found"),
        (("bearings", m["dup"]), "duplicate key 'length_m' (first at line 10, again at line 11)"),
        (("simulate", m["cutout"], "--method", "sde"), "rating.cut_out_wind_m_s"),
        ((*sim, "--t-end", "inf"), "--t-end"),
        ((*sim, "--t-end", "nan"), "--t-end"),
        ((*sim, "--t-end", "-1"), "--t-end"),
        ((*sim, "--t-end", "1e9"), "--t-end"),
        ((*sim, "--t-end", "abc"), "--t-end"),
        ((*sim, "--scenario", d / "far.csv"), "far.csv: its end time"),
        ((*sim, "--scenario", d / "one_row.csv"), "one_row.csv: its end time"),
        ((*sim, "--scenario", d / "wind.txt"), "--scenario"),
        ((*sim, "--wind-filter-s", "-5"), "--wind-filter-s"),
        ((*sim, "--wind-filter-s", "nan"), "--wind-filter-s"),
        ((*sim, "--dt", "nan"), "--dt"),
        ((*sim, "--dt", "1"), "--dt"),
        ((*sim, "--decimate", "0"), "--decimate"),
        ((*sim, "--set", "driveline.nope=1"), "driveline: unknown key(s) nope"),
        ((*sim, "--set", "novalue"), "--set"),
        (("simulate", model, "--method", "sde", "--dof", "10000"), "--dof: 10000 modes"),
        (("simulate", model, "--method", "lumped", "--dof", "10000"), "--dof: 10000 is 2500 elements"),
        (("simulate", model, "--method", "lumped", "--dof", "42"), "--dof"),
        (("simulate", model, "--method", "lumped", "--dof", "8000"), "--dof: the lumped model with 8000 DOF"),
        (("simulate", model, "--method", "sde", "--dof", "-3"), "--dof"),
        ((*sim, "--out", "run.txt"), "--out"),
        ((*sim, "--out", "/dev/full"), "--out"),
        ((*sim, "--out", d / "a_file" / "run.csv"), "is not a directory"),
        ((*sim, "--out", d / "locked.csv"), "cannot be overwritten"),
        ((*sim, "--out", d / "dir.csv"), "is a directory"),
        ((*sim, "--out", "/proc/rotor_twin_run.csv"), "cannot write in /proc"),
        (("harmonic", model, "--no-such-option"), "unrecognized arguments"),
        (("reduce", model, "--repeat", "0"), "--repeat"),
        (("benchmark", model, "--out", d / "a_file" / "bench"), "is not a directory"),
        (("benchmark", model, "--repeats", "0"), "--repeats"),
    ]


def release(d):
    """Undo what :func:`cli_cases` made that the test directory's clean-up cannot remove."""
    if os.geteuid() == 0 and shutil.which("chattr"):
        subprocess.run(["chattr", "-i", str(Path(d) / "locked.csv")], check=False)


TWIN_CASES = [
    # (-p argument, the parameter named, a part of the message)
    ("dt_s:=0.0", "dt_s", "outside the allowed range [1e-05, 0.01] s"),
    ("dt_s:=-0.001", "dt_s", "outside the allowed range"),
    ("dt_s:=1.0", "dt_s", "outside the allowed range"),
    ("dt_s:=nan", "dt_s", "must be finite"),
    ("dt_s:=1", "dt_s", "write 1.0, not 1"),
    ("publish_rate_hz:=0.0", "publish_rate_hz", "[1, 1000] Hz"),
    ("publish_rate_hz:=1e6", "publish_rate_hz", "[1, 1000] Hz"),
    ("publish_rate_hz:=nan", "publish_rate_hz", "must be finite"),
    ("dof:=-1", "dof", "outside the allowed range [0, 2000]"),
    ("dof:=abc", "dof", "expected an integer, got the string 'abc'"),
    ("max_speed_rpm:=nan", "max_speed_rpm", "must be finite"),
    ("envelope_window_s:=inf", "envelope_window_s", "must be finite"),
    ("record_file:=/nonexistent_dir_rotor_twin/rec.mcap", "record_file", "does not exist"),
    ("record_file:=/tmp", "record_file", "is a directory"),
    ("record_file:=/proc/rotor_twin_rec.mcap", "record_file", "cannot write in /proc"),
    ("unknwon_param:=5", "unknwon_param", "not a parameter of twin_node"),
    ("publsh_rate_hz:=50.0", "publsh_rate_hz", "did you mean publish_rate_hz?"),
    ("cache_dir:=/dev/full/x", "cache_dir", "/dev/full is not a directory"),
    ("mode:=drive", "mode", "'drive' is not one of follow, plant"),
    ("method:=fem", "method", "'fem' is not one of"),
    ("alarm.warn_force_n:=[1,2]", "alarm.warn_force_n", "expected a list of floating-point numbers"),
    ("alarm.error_force_n:=[10.0]", "alarm.error_force_n", "below alarm.warn_force_n"),
    ("predict.enabled:=maybe", "predict.enabled", "expected true or false"),
    ("dof:=300", "dof", "300 modes asked, but the model has 204"),
    ("model_file:=/nonexistent_model.yaml", "/nonexistent_model.yaml", "file not found"),
]
