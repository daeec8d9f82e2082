"""Locate the files shipped with rotor_twin (model files, scenarios, example bags).

Looks in the source tree first (a clone or an editable install), then in the installed share
directory: ``<prefix>/share/rotor_twin`` for a pip or colcon install (found through
ament_index_python when it is available).
"""
import sys
from pathlib import Path

__all__ = ["share_dir", "config_path", "example_path", "default_model_path", "DEFAULT_MODEL_FILE"]

_SRC = Path(__file__).resolve().parent.parent

DEFAULT_MODEL_FILE = "turbine_10mw.yaml"
"""The packaged model every command and node uses when none is given (the published 10 MW case study)."""


def share_dir() -> Path:
    """The directory holding ``config/`` and ``msg_examples/``."""
    if (_SRC / "config" / DEFAULT_MODEL_FILE).is_file():
        return _SRC
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("rotor_twin"))
    except Exception:  # noqa: BLE001 - ament_index is optional; fall through to the prefix
        pass
    for prefix in (sys.prefix, sys.base_prefix):
        cand = Path(prefix) / "share" / "rotor_twin"
        if cand.is_dir():
            return cand
    return _SRC


def config_path(name) -> Path:
    """Path of a shipped config file, e.g. ``config_path('turbine_10mw.yaml')``."""
    return share_dir() / "config" / name


def example_path(name) -> Path:
    """Path of a shipped example in ``msg_examples/``."""
    return share_dir() / "msg_examples" / name


def default_model_path() -> Path:
    """Path of the packaged default model, ``config/turbine_10mw.yaml``."""
    return config_path(DEFAULT_MODEL_FILE)
