"""Damage-equivalent load and Miner damage from rainflow sums.

Both need only sum_i n_i S_i^m of the counted cycles (ranges S_i [N], counts n_i):

- damage-equivalent load (DEL), the constant range that does the same damage in N_eq = f_eq T
  cycles:  DEL = (sum_i n_i S_i^m / N_eq)^(1/m)  [N]  (as in NREL MLife and pCrunch);
- Miner damage against the S-N curve N(S) = N_ref (S_ref / S)^m:
  D = sum_i n_i / N(S_i) = sum_i n_i S_i^m / (N_ref S_ref^m)  [-].

For a sine of amplitude A and frequency f over T (f T whole cycles of range 2A),
DEL = 2A (f T / N_eq)^(1/m).
"""
from dataclasses import dataclass

import numpy as np

__all__ = ["SNCurve", "damage_equivalent_load", "miner_damage", "DEFAULT_F_EQ_HZ"]

DEFAULT_F_EQ_HZ = 1.0        # 1 Hz: N_eq = T in seconds, the usual convention for DELs


@dataclass(frozen=True)
class SNCurve:
    """An S-N (Woehler) curve N(S) = n_ref_cycles (s_ref_n / S)^wohler_m.

    Attributes
    ----------
    wohler_m : float
        Woehler exponent m [-].
    s_ref_n : float
        Reference load range S_ref [N].
    n_ref_cycles : float
        Cycles to failure at S_ref [-].
    """

    wohler_m: float
    s_ref_n: float
    n_ref_cycles: float

    def cycles_to_failure(self, s_n):
        """N(S) [-] for load ranges ``s_n`` [N] (inf at S = 0)."""
        s = np.asarray(s_n, dtype=float)
        with np.errstate(divide="ignore"):
            return self.n_ref_cycles * (self.s_ref_n / s) ** self.wohler_m

    @property
    def capacity(self):
        """N_ref S_ref^m: the sum n S^m [N^m] that uses up the whole life (D = 1)."""
        return self.n_ref_cycles * self.s_ref_n ** self.wohler_m


def damage_equivalent_load(sum_n_s_m, wohler_m, duration_s, f_eq_hz=DEFAULT_F_EQ_HZ):
    """DEL = (sum n S^m / (f_eq T))^(1/m) [N]; 0 for a zero duration.

    Parameters
    ----------
    sum_n_s_m : float or ndarray
        sum_i n_i S_i^m [N^m].
    wohler_m : float or ndarray
        Exponent m [-].
    duration_s : float
        T [s].
    f_eq_hz : float
        Equivalent-load frequency [Hz].
    """
    n_eq = f_eq_hz * duration_s
    if n_eq <= 0.0:
        return np.zeros_like(np.asarray(sum_n_s_m, dtype=float)) + 0.0
    return (np.asarray(sum_n_s_m, dtype=float) / n_eq) ** (1.0 / np.asarray(wohler_m, dtype=float))


def miner_damage(sum_n_s_m, curve: SNCurve):
    """Miner damage sum n_i / N(S_i) [-] from sum n S^m [N^m] (same m as ``curve``)."""
    return np.asarray(sum_n_s_m, dtype=float) / curve.capacity
