"""Settings of the live fatigue monitor, and their defaults (light to import: no numpy).

The twin's ``fatigue.*`` parameters (:mod:`rotor_twin.twin.settings`) take their defaults from
:class:`FatigueSettings`, so each default is written here only.
"""
from dataclasses import dataclass

__all__ = ["FatigueSettings"]


@dataclass(frozen=True)
class FatigueSettings:
    """Live fatigue settings (twin_node parameters ``fatigue.*``).

    Attributes
    ----------
    window_s : float
        Moving window of the DEL and the damage rate [s].
    blocks : int
        The window is counted in this many consecutive blocks.
    warn_remaining_life_h, error_remaining_life_h : float
        WARN / ERROR when the remaining life at the current rate falls below these [h] (5 years
        and 1 year of 8766 h).
    state_file : str
        Where accumulated damage persists ('' : not persisted).
    save_period_s : float
        Save at least this often [s of the caller's time].
    """

    window_s: float = 600.0
    blocks: int = 10
    warn_remaining_life_h: float = 5 * 8766.0
    error_remaining_life_h: float = 8766.0
    state_file: str = ""
    save_period_s: float = 10.0
