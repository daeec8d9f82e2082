"""Issue 8: a bad start-up parameter of twin_node / controller_node is one line and exit 2.

Each case starts the real node process (``python -m rotor_twin.entry twin_node --ros-args -p ...``),
which exits at once on a bad parameter, before it builds a model and before it creates a DDS
participant (issue 18, ``test_startup.py``), so the cases run 8 at once; exit status and the whole
stderr are checked.  At run time the same validation answers set-parameters requests
(``test_twin_params_live.py``).
"""
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest
from hardening_cases import TWIN_CASES
from ros_util import ros_env

from rotor_twin.config import ConfigError
from rotor_twin.config.params import check_overrides
from rotor_twin.twin.settings import PARAMS


def start_and_fail(node, domain_id, args):
    cmd = [sys.executable, "-m", "rotor_twin.entry", node, "--ros-args", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=ros_env(domain_id))


def start_all(node, domain_id, arg_lists, parallel=8):
    """Start one process per argument list, ``parallel`` at once; the results in order."""
    with ThreadPoolExecutor(parallel) as pool:
        return list(pool.map(lambda args: start_and_fail(node, domain_id, args), arg_lists))


def check_one_line(r, node, key):
    lines = r.stderr.splitlines()
    if r.returncode != 2:
        return f"exit {r.returncode}; stderr: {r.stderr[-600:]}"
    if len(lines) != 1 or "Traceback" in r.stderr:
        return f"{len(lines)} lines: {r.stderr[-600:]}"
    if not lines[0].startswith(f"{node}: error: {key}: "):
        return f"not '{node}: error: {key}: ...': {lines[0]}"
    return ""


def quiet_domain():
    """The run's own ROS_DOMAIN_ID, which no test's peer uses: these nodes exit before they talk."""
    return int(os.environ["ROS_DOMAIN_ID"])


def test_bad_twin_node_parameters_are_one_line_and_exit_2():
    results = start_all("twin_node", quiet_domain(), [["-p", c[0]] for c in TWIN_CASES])
    problems = []
    for (arg, key, part), r in zip(TWIN_CASES, results):
        p = check_one_line(r, "twin_node", key) or ("" if part in r.stderr else f"no {part!r}: {r.stderr}")
        if p:
            problems.append(f"{arg}: {p}")
    assert not problems, "\n".join(problems)


def test_bad_controller_node_parameters_are_one_line_and_exit_2():
    domain = quiet_domain()
    cases = [("max_step_s:=0.0", "max_step_s"), ("wind_filter_time_constant_s:=5", "wind_filter_time_constant_s"),
             ("max_stp_s:=0.1", "max_stp_s")]
    results = start_all("controller_node", domain, [["-p", c[0]] for c in cases])
    problems = [f"{a}: {p}" for (a, k), r in zip(cases, results) if (p := check_one_line(r, "controller_node", k))]
    assert not problems, "\n".join(problems)


def test_overrides_are_checked_like_the_yaml_file():
    check_overrides({"dt_s": 1e-3, "alarm.warn_force_n": [1.0, 2.0, 3.0, 4.0], "use_sim_time": True,
                     "qos_overrides./clock.subscription.depth": 5}, PARAMS, "twin_node")
    for values, message in [({"dt_s": 1}, "dt_s: expected a floating-point number (write 1.0, not 1)"),
                            ({"alarm.warn_force_n": [1, 2]}, "alarm.warn_force_n: expected a list of floating"),
                            ({"predict.enabled": "yes"}, "predict.enabled: expected true or false"),
                            ({"envelope_window_s": float("inf")}, "envelope_window_s: must be finite")]:
        with pytest.raises(ConfigError) as exc:
            check_overrides(values, PARAMS, "twin_node")
        assert str(exc.value).startswith(message), str(exc.value)
    assert {p.name for p in PARAMS} >= {"dt_s", "record_file", "cache_dir"}
