"""Packaging: ``colcon build`` installs what ``ros2 run`` needs, and pip keeps the scripts on PATH.

The colcon test builds a copy of the package (this checkout's working tree) in a temporary
workspace with colcon-core + colcon-ros + ament_package from PyPI, checks the install tree, finds
the package the way ``ros2 run`` does (ament_index_python's ``get_package_prefix`` on
``AMENT_PREFIX_PATH``, then ``<prefix>/lib/<package>/<executable>``) and starts ``replay_node``
from there, with PYTHONPATH and AMENT_PREFIX_PATH computed for that install (no setup.bash).
"""
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_util import Peer, fresh_domain_id, ros_env, start_replay, wait_until

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "rotor_twin"
EXECUTABLES = ("twin_node", "replay_node", "controller_node", "rotor-twin")
COLCON_BUDGET_S = 60.0
_IGNORE = shutil.ignore_patterns("__pycache__", ".*", "build", "install", "log", "out", "*.egg-info", "test")


def _copy_package(dest: Path) -> Path:
    """Copy the package sources (not the venv, caches or tests) to ``dest``; builds never write into the checkout."""
    shutil.copytree(ROOT, dest, ignore=_IGNORE)
    return dest


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory):
    """Build the package with colcon once; yields (install base, seconds the build took)."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    _copy_package(ws / "src" / PACKAGE)
    cmd = [sys.executable, "-m", "colcon", "--log-base", str(ws / "log"), "build", "--base-paths", str(ws / "src"),
           "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
           "--event-handlers", "console_direct-"]
    t0 = time.monotonic()
    r = subprocess.run(cmd, cwd=ws, capture_output=True, text=True, timeout=300)
    seconds = time.monotonic() - t0
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    print(f"\ncolcon build of {PACKAGE}: {seconds:.1f} s")
    return ws / "install", seconds


def test_colcon_build_installs_what_ros2_run_needs(colcon_install):
    install, seconds = colcon_install
    prefix = install / PACKAGE                 # colcon's default isolated layout
    for exe in EXECUTABLES:
        path = prefix / "lib" / PACKAGE / exe
        assert path.is_file() and path.stat().st_mode & 0o111, path
    assert (prefix / "share/ament_index/resource_index/packages" / PACKAGE).is_file()
    share = prefix / "share" / PACKAGE
    assert (share / "package.xml").read_text() == (ROOT / "package.xml").read_text()
    for rel in ("config/turbine_10mw.yaml", "config/paper_table1.yaml", "config/scenarios/paper_ramp.yaml",
                "msg_examples/paper_wind.mcap", "msg_examples/wind_speed.yaml"):
        assert (share / rel).read_bytes() == (ROOT / rel).read_bytes(), rel
    assert not (prefix / "bin").exists()       # ros2 run looks in lib/<package>, not bin
    assert seconds < COLCON_BUDGET_S


def _site_packages(prefix: Path) -> Path:
    (site,) = prefix.glob("lib/python3*/site-packages")
    return site


def test_ros2_run_lookup_starts_the_installed_replay_node(colcon_install, monkeypatch):
    from ament_index_python.packages import get_package_prefix

    install, _ = colcon_install
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(install / PACKAGE))
    prefix = Path(get_package_prefix(PACKAGE))
    assert prefix == install / PACKAGE
    exe = prefix / "lib" / PACKAGE / "replay_node"
    domain_id = fresh_domain_id()
    env = ros_env(domain_id, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(_site_packages(prefix)))
    where = subprocess.run([sys.executable, "-c", "import rotor_twin.resources as r; print(r.__file__); "
                            "print(r.example_path('paper_wind.mcap'))"], env=env, capture_output=True, text=True,
                           cwd=install)
    module, bag = where.stdout.split()
    assert Path(module).is_relative_to(_site_packages(prefix)), where.stdout + where.stderr
    assert Path(bag) == prefix / "share" / PACKAGE / "msg_examples" / "paper_wind.mcap"

    from std_msgs.msg import Float64
    with Peer(domain_id) as peer:
        got = []
        peer.node.create_subscription(Float64, "/wind_speed", lambda m: got.append(m.data), 1000)
        proc = start_replay(domain_id, {"rate": 20.0, "start_offset_s": 30.0, "duration_s": 2.0,
                                        "topics": ["/wind_speed"]}, exe=exe, env=env)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        wait_until(lambda: len(got) >= 201, 10.0, "the replayed messages")
    assert got == [20.0] * 201
    assert f"replaying {bag}: /wind_speed, 201 messages" in err    # the installed default bag


@pytest.mark.parametrize("editable", [False, True], ids=["install", "editable"])
def test_pip_puts_the_scripts_on_path(tmp_path, editable):
    """setup.cfg sends colcon's scripts to lib/rotor_twin; pip (wheel or PEP 660 editable) still puts them in bin/.

    Into a throwaway venv (``pip --python``): ``pip install --prefix`` would first uninstall the
    package from the venv running the tests.
    """
    src = _copy_package(tmp_path / "src")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=60)
    cmd = [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "-q", "--no-deps"]
    r = subprocess.run(cmd + (["-e", str(src)] if editable else [str(src)]), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    for exe in EXECUTABLES:
        assert (venv / "bin" / exe).is_file(), exe
    assert not (venv / "lib" / PACKAGE).exists()
    if not editable:   # an editable install leaves data_files out; rotor_twin.resources reads the source tree
        assert (venv / "share" / PACKAGE / "msg_examples" / "paper_wind.mcap").is_file()
    assert "tests_require" not in r.stderr


def test_this_environment_has_the_scripts_on_path():
    """The Quick start installs with ``pip install -e .``: its scripts sit next to the interpreter."""
    for exe in EXECUTABLES:
        assert Path(sys.executable).with_name(exe).is_file(), exe
