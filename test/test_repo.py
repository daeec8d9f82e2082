"""Repository hygiene: CI runs the README's test command; the numerical core imports without ROS."""
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def quick_start_commands():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1]
    block = re.search(r"```(?:bash|sh)?\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip() and not line.startswith("#")]


def test_quick_start_has_two_commands_and_ci_runs_the_test_one():
    cmds = quick_start_commands()
    assert len(cmds) == 2
    assert "pytest" in cmds[1] and "demo" in cmds[0]
    assert cmds[1] in (ROOT / ".ci/run").read_text()


def test_core_imports_without_ros():
    """Every module outside rotor_twin/ros and the ROS benchmarks (rotor_twin.bench.twin, .floor) imports with
    rclpy and the *_msgs packages unavailable."""
    code = (
        "import sys, importlib, pkgutil\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        root = name.split('.')[0]\n"
        "        if root in ('rclpy', 'std_msgs', 'geometry_msgs', 'diagnostic_msgs', 'rosgraph_msgs',\n"
        "                    'sensor_msgs'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import rotor_twin\n"
        "for m in pkgutil.walk_packages(rotor_twin.__path__, 'rotor_twin.'):\n"
        "    if not m.name.startswith(('rotor_twin.ros', 'rotor_twin.bench.twin', 'rotor_twin.bench.floor')):\n"
        "        importlib.import_module(m.name)\n"
        "print('ok')\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
