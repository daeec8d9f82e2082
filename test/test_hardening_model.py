"""Issue 8: every broken model file gives one ConfigError line naming the key (in-process probe).

The cases (``hardening_cases.py``) are mutations of the shipped model plus structural breakage; a
model too big for the machine is refused by the memory check the CLI runs before its eigen-solve
(here against 8 GB, so the answer does not depend on this machine).  The same kinds run as real
processes in ``test_hardening_cli.py``.
"""
import pytest
from hardening_cases import model_cases

from rotor_twin.config import ConfigError, load_model
from rotor_twin.limits import need_bytes, physical_dof, require_memory

CASES = model_cases()


def load_as_the_cli_does(path):
    spec = load_model(path)
    n = physical_dof(spec)
    require_memory("shaft.n_elements", need_bytes("damped_eig", n), f"{spec.shaft.n_elements} elements ({n} DOF): "
                   "the damped Campbell eigen-solve", available=8e9)
    return spec


def test_the_probe_is_broad():
    assert len(CASES) >= 72 and len({name for name, _, _ in CASES}) == len(CASES)


@pytest.mark.parametrize("name,text,key", CASES, ids=[c[0] for c in CASES])
def test_broken_model_file_is_one_line_naming_the_key(tmp_path, name, text, key):
    p = tmp_path / "model.yaml"
    p.write_text(text, encoding="utf-8", errors="surrogateescape")
    with pytest.raises(ConfigError) as exc:
        load_as_the_cli_does(p)
    msg = str(exc.value)
    assert "\n" not in msg and key in msg, msg


def test_duplicate_keys_name_both_lines(tmp_path):
    p = tmp_path / "dup.yaml"
    p.write_text("a: 1\nb:\n  c: 2\n  c: 3\n")
    with pytest.raises(ConfigError, match=r"line 4, column 3: duplicate key 'c' \(first at line 3, again at line 4\)"):
        load_model(p)


def test_anchors_and_merge_keys_still_work(tmp_path):
    from rotor_twin.config import yaml_load
    data = yaml_load("base: &b {x: 1, y: 2}\nuse: {<<: *b, y: 3}\n")
    assert data["use"] == {"x": 1, "y": 3}
