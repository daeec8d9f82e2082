"""Lifetime DEL and Miner damage: the cases weighted by the Rayleigh distribution of the mean wind.

Each wind-speed bin j (centred on a simulated speed, edges halfway to its neighbours) has the
probability P_j of IEC 61400-1 eq. 8 for the wind class's V_ave.  Over a life T_life (20 years)
the bin's cases are repeated P_j T_life / T_case times, and their seeds are averaged:

    S_life = sum_j P_j (T_life / T_case) mean_seeds(sum n S^m),
    DEL_life = (S_life / (f_eq T_life))^(1/m),   D_life = S_life / (N_ref S_ref^m).

Time outside the simulated bins (below the first, above the last, idling) adds no cycles.
"""
import numpy as np

from ..config.fatigue import default_fatigue
from .wind import WIND_CLASS_V_AVE_M_S, rayleigh_bin_probabilities

__all__ = ["lifetime", "SECONDS_PER_YEAR"]

SECONDS_PER_YEAR = 365.25 * 24 * 3600.0


def lifetime(results, spec, duration_s, wind_class="I", years=20.0):
    """Lifetime DEL and damage per bearing and axis, and the bins used.

    Returns
    -------
    dict
        ``bearings``: [{``name``, ``z_m``, ``fx``: {``del_n``, ``damage``}, ``fy``: {...}}];
        ``bins``: [{``wind_m_s``, ``probability``, ``hours``, ``seeds``}]; ``v_ave_m_s``, ``years``.
    """
    fat = spec.fatigue or default_fatigue(len(spec.bearings))
    v_ave = WIND_CLASS_V_AVE_M_S[wind_class]
    speeds = sorted({r["wind_m_s"] for r in results})
    prob = rayleigh_bin_probabilities(speeds, v_ave)
    t_life = years * SECONDS_PER_YEAR
    nb = len(results[0]["bearings"])
    bearings = []
    for b in range(nb):
        c = fat.curve(b)
        row = {"name": results[0]["bearings"][b]["name"], "z_m": results[0]["bearings"][b]["z_m"]}
        for axis in ("fx", "fy"):
            total = 0.0
            for v, p in zip(speeds, prob):
                sums = [r["bearings"][b][f"sum_{axis}_n_m"] for r in results if r["wind_m_s"] == v]
                total += p * (t_life / duration_s) * float(np.mean(sums))
            row[axis] = {"del_n": (total / (fat.f_eq_hz * t_life)) ** (1.0 / c.wohler_m),
                         "damage": total / (c.n_ref_cycles * c.s_ref_n ** c.wohler_m)}
        bearings.append(row)
    bins = [{"wind_m_s": v, "probability": float(p), "hours": float(p * t_life / 3600.0),
             "seeds": sum(1 for r in results if r["wind_m_s"] == v)} for v, p in zip(speeds, prob)]
    return {"bearings": bearings, "bins": bins, "v_ave_m_s": v_ave, "wind_class": wind_class, "years": years,
            "f_eq_hz": fat.f_eq_hz}
