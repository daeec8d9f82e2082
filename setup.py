"""Packaging for rotor_twin: an ament_python package that also installs with plain pip.

``colcon build`` puts the executables in ``<prefix>/lib/rotor_twin/`` (see setup.cfg), where
``ros2 run rotor_twin twin_node`` finds them; ``pip install .`` puts them on PATH.  The ROS
client libraries are not in ``install_requires``: a ROS 2 installation (apt, Jazzy or Kilted)
provides them, and on a machine without ROS the ``ros`` extra pulls the PyPI wheels.
"""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "rotor_twin"


def _files(pattern):
    """Regular files matching ``pattern`` (relative to this directory), sorted: data_files takes no directories."""
    return sorted(p for p in glob(pattern) if os.path.isfile(p))


ROS_WHEELS = [
    "ros-rclpy",
    "ros-rmw-fastrtps-cpp",
    "ros-std-msgs",
    "ros-geometry-msgs",
    "ros-sensor-msgs",
    "ros-trajectory-msgs",
    "ros-diagnostic-msgs",
    "ros-lifecycle-msgs",
]

# load-case sweeps (rotor-twin sweep): tasks on dask.distributed, results as Parquet
SWEEP = ["dask[distributed]>=2024.1", "pyarrow>=14"]
# OpenFAST outputs (.out, .outb) and TurbSim files (.bts): NREL's readers (pulls in pandas, ~90 MB)
OPENFAST = ["openfast-io>=5.0"]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["data/*.csv"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", _files("config/*.yaml")),
        ("share/" + PACKAGE + "/config/scenarios", _files("config/scenarios/*")),
        ("share/" + PACKAGE + "/msg_examples", _files("msg_examples/*.*")),
    ],
    python_requires=">=3.10",
    install_requires=["numpy>=1.24", "scipy>=1.10", "PyYAML>=6", "mcap>=1.1", "mcap-ros2-support>=0.5", "rosbags>=0.10",
                      "matplotlib>=3.6", "numba>=0.58"],
    extras_require={
        "ros": ROS_WHEELS,
        # the tests also build the package with colcon (test_packaging.py), so they need it too
        # rainflow: an independent ASTM E1049 count the tests check ours against
        # pytest-xdist: the suite on both cores (README, dependencies)
        "test": ["pytest>=7", "pytest-xdist>=3", "ruff>=0.4", "colcon-core", "colcon-ros", "ros-ament-package",
                 "rainflow>=3.2", *SWEEP, *OPENFAST],
        "sweep": SWEEP,
        "openfast": OPENFAST,
        "colcon": ["colcon-core", "colcon-ros", "ros-ament-package"],
    },
    zip_safe=True,
    maintainer="rotor_twin developers",
    maintainer_email="dev@rotor-twin.org",
    description="Real-time digital twin of wind-turbine drive-shaft bending vibration (SDE reduction, ROS 2 nodes)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rotor-twin = rotor_twin.entry:cli",
            "twin_node = rotor_twin.entry:twin_node",
            "twin_lifecycle_node = rotor_twin.entry:twin_lifecycle_node",
            "twin_farm = rotor_twin.entry:twin_farm",
            "replay_node = rotor_twin.entry:replay_node",
            "controller_node = rotor_twin.entry:controller_node",
        ],
    },
)
