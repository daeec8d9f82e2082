"""The fatigue DLC set: cases from the table, each weighted by its occurrence, summed over the life.

A case of the table (:class:`~rotor_twin.config.dlc.DlcCaseSpec`) at wind speed j and seed s is run
once; over a life of T_life = ``years`` years it stands for

- production and idling: w = h_j 3600 years / (T_case n_seeds) repetitions, h_j the hours a year in
  its wind bin (:meth:`~rotor_twin.config.dlc.DlcSpec.hours_per_year`), T_case the analysed time;
- start-up and shutdown: w = e_j years events (steady wind: one run per speed, seeds do not apply).

The lifetime sums are S_g = sum_cases w sum n S^m per DLC group g and S = sum_g S_g in total, so
DEL_g = (S_g / (f_eq T_life))^(1/m) (the group's share in DEL form; the total's m-th power is the
sum of the groups') and D = S / (N_ref S_ref^m).  The load spectra add the same way: lifetime hours
and revolutions per force bin, lifetime cycles per (range, mean) bin (:mod:`.spectra`).
"""
from ..config import ConfigError
from ..config.dlc import DlcSpec
from ..config.fatigue import default_fatigue
from .cases import CaseRun
from .lifetime import SECONDS_PER_YEAR
from .spectra import merge_weighted

__all__ = ["dlc_cases", "dlc_weights", "dlc_lifetime", "dlc_spectra"]


def dlc_cases(dlc: DlcSpec, spec, base_seed=1):
    """The runs of a DLC table: [(wind_m_s, seed, None, CaseRun)] in table order (speed-major, then seed).

    Raises ConfigError when a case cannot run on this turbine: a start-up above the restart wind
    (the supervisor would keep it parked) or a shutdown above cut-out wind (it would not be running).
    """
    r = spec.driveline.rating
    out = []
    for i, c in enumerate(dlc.cases):
        where = f"{dlc.source}: cases[{i}].wind_speeds_m_s"
        if c.kind == "start-up" and max(c.wind_speeds_m_s) > r.restart_wind:
            raise ConfigError(f"{where}: a start-up at {max(c.wind_speeds_m_s):g} m/s is above the model's restart "
                              f"wind; allowed (0, {r.restart_wind:g}] m/s (driveline.rating.restart_wind_m_s)")
        if c.kind == "shutdown" and max(c.wind_speeds_m_s) > r.cut_out_wind_m_s:
            raise ConfigError(f"{where}: a shutdown at {max(c.wind_speeds_m_s):g} m/s is above cut-out wind; allowed "
                              f"(0, {r.cut_out_wind_m_s:g}] m/s")
        run = CaseRun(kind=c.kind, lead_in_s=c.lead_in_s, duration_s=c.duration_s, stop_after_s=c.stop_after_s,
                      force_bin_n=dlc.load_bins.force_n, range_bin_n=dlc.load_bins.range_n,
                      mean_bin_n=dlc.load_bins.mean_n, name=c.name, group=c.group)
        seeds = 1 if c.transient else c.seeds
        out += [(float(v), int(base_seed + s), None, run) for v in c.wind_speeds_m_s for s in range(seeds)]
    return out


def dlc_weights(dlc: DlcSpec, results):
    """Lifetime repetitions w of each result (same order), and the occurrence table.

    Returns
    -------
    weights : list of float
    occurrence : list of dict
        Per case and wind speed: ``name``, ``group``, ``kind``, ``wind_m_s``, ``hours_per_year`` or
        ``events_per_year``, ``runs`` and ``weight`` (lifetime repetitions of each run).
    """
    by_name = {c.name: c for c in dlc.cases}
    occ, table = {}, []
    for c in dlc.cases:
        runs = 1 if c.transient else c.seeds
        per_year = c.events_per_year if c.transient else dlc.hours_per_year(c)
        for v, q in zip(c.wind_speeds_m_s, per_year):
            w = q * dlc.years / runs if c.transient else q * 3600.0 * dlc.years / (c.duration_s * runs)
            occ[(c.name, float(v))] = w
            table.append({"name": c.name, "group": c.group, "kind": c.kind, "wind_m_s": float(v),
                          ("events_per_year" if c.transient else "hours_per_year"): float(q), "runs": runs,
                          "weight": w})
    weights = []
    for r in results:
        if r["name"] not in by_name:
            raise ValueError(f"result of case {r['name']!r} is not in the DLC table")
        weights.append(occ[(r["name"], r["wind_m_s"])])
    return weights, table


def dlc_lifetime(results, dlc: DlcSpec, spec):
    """Lifetime DEL and damage per bearing and axis, per DLC group and in total.

    Returns
    -------
    dict
        ``groups``: the group names in table order; ``bearings``: [{``name``, ``z_m``, ``fx``: {``total``:
        {``del_n``, ``damage``}, ``groups``: {group: {``del_n``, ``damage``, ``share``}}}, ``fy``: ...}];
        ``occurrence`` (see :func:`dlc_weights`); ``years``, ``f_eq_hz``, ``t_life_s``.
    """
    fat = spec.fatigue or default_fatigue(len(spec.bearings))
    weights, table = dlc_weights(dlc, results)
    groups = list(dict.fromkeys(c.group for c in dlc.cases))
    t_life = dlc.years * SECONDS_PER_YEAR
    bearings = []
    for b in range(len(results[0]["bearings"])):
        c = fat.curve(b)
        row = {"name": results[0]["bearings"][b]["name"], "z_m": results[0]["bearings"][b]["z_m"]}
        for axis in ("fx", "fy"):
            per = {g: 0.0 for g in groups}
            for w, r in zip(weights, results):
                per[r["group"]] += w * r["bearings"][b][f"sum_{axis}_n_m"]
            total = sum(per.values())

            def entry(s_sum, c=c):
                return {"del_n": (s_sum / (fat.f_eq_hz * t_life)) ** (1.0 / c.wohler_m),
                        "damage": s_sum / (c.n_ref_cycles * c.s_ref_n ** c.wohler_m)}
            row[axis] = {"total": entry(total),
                         "groups": {g: {**entry(s_g), "share": s_g / total if total > 0 else 0.0}
                                    for g, s_g in per.items()}}
        bearings.append(row)
    return {"groups": groups, "bearings": bearings, "occurrence": table, "years": dlc.years,
            "f_eq_hz": fat.f_eq_hz, "t_life_s": t_life}


def dlc_spectra(results, dlc: DlcSpec):
    """Lifetime load spectra per channel, per DLC group and in total (scope ``"total"``).

    Returns
    -------
    dict
        ``channels``; ``duration``: {scope: [per channel {``bin``, ``hours``, ``revs``}]} (lifetime hours
        and revolutions in each force bin); ``range_mean``: {scope: [per channel {``range_bin``,
        ``mean_bin``, ``cycles``}]} (lifetime cycles); ``force_bin_n``, ``range_bin_n``, ``mean_bin_n``.
    """
    weights, _ = dlc_weights(dlc, results)
    channels = results[0]["spectra"]["channels"]
    scopes = {"total": list(range(len(results)))}
    for i, r in enumerate(results):
        scopes.setdefault(r["group"], []).append(i)
    duration, range_mean = {}, {}
    for scope, idx in scopes.items():
        duration[scope], range_mean[scope] = [], []
        for c in range(len(channels)):
            d = merge_weighted([(weights[i] / 3600.0, results[i]["spectra"]["duration"][c]) for i in idx],
                               ("bin",), ("time_s", "revs"))
            # the time weight is in hours; the revolutions were scaled by the same 1/3600, undo it
            duration[scope].append({"bin": d["bin"], "hours": d["time_s"], "revs": [x * 3600.0 for x in d["revs"]]})
            range_mean[scope].append(merge_weighted([(weights[i], results[i]["spectra"]["range_mean"][c])
                                                     for i in idx], ("range_bin", "mean_bin"), ("cycles",)))
    b = dlc.load_bins
    return {"channels": channels, "duration": duration, "range_mean": range_mean, "force_bin_n": b.force_n,
            "range_bin_n": b.range_n, "mean_bin_n": b.mean_n}
