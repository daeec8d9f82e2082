"""Fatigue of the bearing-force channels, without ROS: rainflow counting, DEL, Miner damage.

- :mod:`.rainflow`: ASTM E1049 rainflow counting, batch (:func:`count_cycles`) and streaming
  (:class:`StreamingRainflow`, many channels, block by block, the same cycles);
- :mod:`.damage`: damage-equivalent load and Miner damage against an S-N curve;
- :mod:`.offline`: DELs of a whole run, fed chunk by chunk (simulate, saved runs, bags);
- :mod:`.online`: the live twin's fatigue monitor (time passed in): moving-window DEL,
  accumulated damage, damage rate and remaining life, with levels;
- :mod:`.state`: the monitor's state file (atomic writes; a corrupt or missing file is reported);
- :mod:`.settings`: :class:`~.settings.FatigueSettings`, the live monitor's settings and their
  defaults (the twin's ``fatigue.*`` parameters take their defaults from it).

The S-N curves come from the model file's ``fatigue`` section (:mod:`rotor_twin.config.fatigue`).
"""
import importlib

__all__ = ["Cycles", "turning_points", "count_cycles", "StreamingRainflow", "SNCurve", "damage_equivalent_load",
           "miner_damage", "DEFAULT_F_EQ_HZ"]

_FROM = {"DEFAULT_F_EQ_HZ": "damage", "SNCurve": "damage", "damage_equivalent_load": "damage",
         "miner_damage": "damage", "Cycles": "rainflow", "StreamingRainflow": "rainflow",
         "count_cycles": "rainflow", "turning_points": "rainflow"}


def __getattr__(name):
    # Imported on first use (PEP 562): the twin's parameter table reads .settings without paying
    # for numpy kernels and their JIT here.
    if name in _FROM:
        return getattr(importlib.import_module(f".{_FROM[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
