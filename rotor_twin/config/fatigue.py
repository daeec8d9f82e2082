"""The model file's ``fatigue`` section: S-N curves of the bearing-force channels.

The S-N curve of a bearing, N(S) = n_ref_cycles (s_ref_n / S)^wohler_m on the range S of the
total dynamic force the shaft exerts on that bearing (each axis x, y separately), is a **proxy**
for the fatigue of the bearing and its housing under dynamic load: it is not a bearing rating
life (ISO 281 needs the equivalent dynamic load, speed, lubrication and the static preload that
this linear model does not carry).  The parameters are the user's to set from the component's
own S-N data; the shipped values are placeholders that give damage of a plausible order.
"""
from dataclasses import dataclass

from ._checks import ConfigError, Node

__all__ = ["FatigueSpec", "SNCurveSpec", "parse_fatigue", "default_fatigue"]

DEFAULT_WOHLER_M = 4.0          # steel housings and shafts; rolling contact would be 10/3
DEFAULT_S_REF_N = 1.0e6
DEFAULT_N_REF_CYCLES = 2.0e6


@dataclass(frozen=True)
class SNCurveSpec:
    """One bearing's S-N curve: Woehler exponent m [-], reference range [N], cycles at it [-]."""

    wohler_m: float
    s_ref_n: float
    n_ref_cycles: float


@dataclass(frozen=True)
class FatigueSpec:
    """``fatigue``: the DEL reference frequency and one S-N curve per bearing (in z order)."""

    f_eq_hz: float
    sn_curves: tuple
    from_file: bool = True

    def curve(self, bearing_index):
        """The S-N curve of bearing ``bearing_index`` (0-based, z order)."""
        return self.sn_curves[bearing_index]


def _curve(n: Node) -> SNCurveSpec:
    c = SNCurveSpec(wohler_m=n.number("wohler_m", lo=1.0, hi=20.0),
                    s_ref_n=n.number("s_ref_n", lo=0.0, lo_open=True, hi=1e12),
                    n_ref_cycles=n.number("n_ref_cycles", lo=1.0, hi=1e15))
    n.reject_unknown()
    return c


def parse_fatigue(f: Node, n_bearings: int) -> FatigueSpec:
    """Validate a ``fatigue`` mapping; ``sn_curves`` holds one entry (all bearings) or one per bearing."""
    curves = tuple(_curve(c) for c in f.children("sn_curves"))
    if len(curves) == 1:
        curves = curves * n_bearings
    if len(curves) != n_bearings:
        raise ConfigError(f"{f.source}{f.path}.sn_curves: give 1 entry (all bearings) or {n_bearings} "
                          f"(one per bearing, in the order of bearings), got {len(curves)}")
    spec = FatigueSpec(f_eq_hz=f.number("f_eq_hz", 1.0, lo=0.0, lo_open=True, hi=1e6), sn_curves=curves)
    f.reject_unknown()
    return spec


def default_fatigue(n_bearings: int) -> FatigueSpec:
    """The section a model file without one gets: f_eq 1 Hz, m = 4, 1 MN at 2e6 cycles (placeholders)."""
    return FatigueSpec(1.0, (SNCurveSpec(DEFAULT_WOHLER_M, DEFAULT_S_REF_N, DEFAULT_N_REF_CYCLES),) * n_bearings,
                       from_file=False)
