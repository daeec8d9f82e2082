"""Read any toolchain file: the reader by its suffix (OpenFAST ``.out``/``.outb``, TurbSim ``.bts``)."""
from pathlib import Path

from ..config import ConfigError
from .openfast import read_openfast
from .series import SUFFIXES, ToolchainSeries
from .turbsim import read_turbsim

__all__ = ["is_toolchain_file", "read_toolchain_file"]


def is_toolchain_file(path):
    """Whether ``path`` names an OpenFAST output or a TurbSim file (by its suffix)."""
    return Path(path).suffix.lower() in SUFFIXES


def read_toolchain_file(path, bts_wind="hub", rotor_radius_m=None) -> ToolchainSeries:
    """Read an OpenFAST ``.out``/``.outb`` or a TurbSim ``.bts`` file as a :class:`ToolchainSeries`.

    Parameters
    ----------
    path : str or Path
    bts_wind : str
        TurbSim only: ``hub`` (the hub point) or ``rotor`` (the mean over the rotor disk).
    rotor_radius_m : float, optional
        TurbSim ``rotor`` wind: the disk's radius [m].

    Raises
    ------
    ConfigError
        One line naming the file and what is wrong (missing, unreadable, truncated, a bad unit,
        time not increasing, values out of range).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise ConfigError(f"{p}: not an OpenFAST output (.out, .outb) or a TurbSim file (.bts)")
    if not p.is_file():
        raise ConfigError(f"{p}: file not found")
    if suffix == ".bts":
        return read_turbsim(p, bts_wind, rotor_radius_m)
    return read_openfast(p)
