"""Shared test set-up.

ROS isolation: DDS discovery stays on loopback (Kilted ignores ROS_LOCALHOST_ONLY), every test run
gets its own ROS_DOMAIN_ID, and rclpy checks message field names and types.  These are set
before anything imports rclpy, and child processes inherit them.
"""
import os
import random
from pathlib import Path

import pytest
from ros_util import domain_range

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().choice(domain_range())))
os.environ["ROS_PYTHON_CHECK_FIELDS"] = "1"
os.environ.setdefault("MPLBACKEND", "Agg")
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")   # see rotor_twin/entry.py

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
MODEL = CONFIG / "turbine_10mw.yaml"
TABLE1 = CONFIG / "paper_table1.yaml"


@pytest.fixture(scope="session")
def spec():
    """The default (published-model) configuration."""
    from rotor_twin.config import load_model
    return load_model(MODEL)


@pytest.fixture(scope="session")
def rotor(spec):
    """The default 50-element lumped-mass model."""
    from rotor_twin.model import build_rotor
    return build_rotor(spec)


@pytest.fixture(scope="session")
def sde24(spec):
    """The default SDE model (24 modes at the model file's reference speeds)."""
    from rotor_twin.reduction import build_reduced
    return build_reduced(spec, "sde", 24)
