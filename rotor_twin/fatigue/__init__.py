"""Fatigue of the bearing-force channels, without ROS: rainflow counting, DEL, Miner damage.

- :mod:`.rainflow`: ASTM E1049 rainflow counting, batch (:func:`count_cycles`) and streaming
  (:class:`StreamingRainflow`, many channels, block by block, the same cycles);
- :mod:`.damage`: damage-equivalent load and Miner damage against an S-N curve;
- :mod:`.offline`: DELs of a whole run, fed chunk by chunk (simulate, saved runs, bags);
- :mod:`.online`: the live twin's fatigue monitor (time passed in): moving-window DEL,
  accumulated damage, damage rate and remaining life, with levels;
- :mod:`.state`: the monitor's state file (atomic writes; a corrupt or missing file is reported).

The S-N curves come from the model file's ``fatigue`` section (:mod:`rotor_twin.config.fatigue`).
"""
from .damage import DEFAULT_F_EQ_HZ, SNCurve, damage_equivalent_load, miner_damage
from .rainflow import Cycles, StreamingRainflow, count_cycles, turning_points

__all__ = ["Cycles", "turning_points", "count_cycles", "StreamingRainflow", "SNCurve", "damage_equivalent_load",
           "miner_damage", "DEFAULT_F_EQ_HZ"]
