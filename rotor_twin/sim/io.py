"""Wind sources for transient runs (YAML scenario, CSV, rosbag2 bag) and result files (CSV, NPZ, MCAP)."""
from pathlib import Path

import numpy as np

from ..config import ConfigError
from ..driveline import WindSeries, load_wind_scenario

__all__ = ["load_wind_source", "save_result", "PAPER_WIND_FILTER_S"]

PAPER_WIND_FILTER_S = 5.0   # the paper's rotor-effective wind filter 1/(5 s + 1)


def load_wind_source(path, filter_time_constant_s=None, topic="/wind_speed"):
    """Wind series and default end time from a scenario YAML, a CSV or an MCAP bag.

    Parameters
    ----------
    path : str or Path
        ``.yaml``/``.yml``: a scenario (its own filter and ``t_end_s``); ``.csv``: columns
        ``time_s, wind_m_s``; a rosbag2 bag (a bag directory, ``.mcap`` or ``.db3``): a
        ``std_msgs/msg/Float64`` wind topic, every payload checked (times from the bag start).
    filter_time_constant_s : float, optional
        Rotor-effective wind filter for CSV/MCAP sources (default 5 s, as in the paper) or an
        override for a YAML scenario.

    Returns
    -------
    (WindSeries, t_end_s)
    """
    p = Path(path)
    suffix = p.suffix.lower()
    tau = PAPER_WIND_FILTER_S if filter_time_constant_s is None else float(filter_time_constant_s)
    if suffix in (".yaml", ".yml"):
        spec, wind = load_wind_scenario(p)
        if filter_time_constant_s is not None:
            wind = WindSeries(wind.times_s, wind.wind_m_s, tau)
        return wind, float(spec.t_end_s)
    if suffix == ".csv":
        wind = WindSeries.from_csv(p, tau)
        return wind, float(wind.times_s[-1])
    if suffix in (".mcap", ".db3") or p.is_dir():
        from ..replay import BagError, read_float64_series
        try:
            t, v = read_float64_series(p, topic, hint="simulate needs a complete bag: repair it with "
                                       "`mcap recover`, or replay what is readable with replay_node -p recover:=true")
        except BagError as exc:
            raise ConfigError(str(exc)) from None
        if t.size == 0:
            raise ConfigError(f"{p}: topic {topic} holds no messages")
        keep = np.concatenate([[True], np.diff(t) > 0])      # drop duplicate stamps
        bad = ~np.isfinite(v[keep]) | (v[keep] < 0)
        if np.any(bad):
            raise ConfigError(f"{p}: topic {topic} has {int(bad.sum())} wind samples that are NaN, inf or negative")
        wind = WindSeries(t[keep], v[keep], tau)
        return wind, float(wind.times_s[-1])
    if not p.exists():
        raise ConfigError(f"--scenario: {p} not found")
    raise ConfigError(f"--scenario: {p} must be a .yaml scenario, a .csv (time_s, wind_m_s) or a rosbag2 bag "
                      "(a bag directory, .mcap or .db3)")


def save_result(result, path):
    """Write a :class:`~rotor_twin.sim.transient.TransientResult` as .csv, .npz or .mcap.

    The result goes through the same writers as a streamed run (:mod:`rotor_twin.sim.writers`):
    it carries the labels and peaks a writer starts and ends with, and the rows of one chunk.
    """
    from .writers import OUT_SUFFIXES, make_writer
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in OUT_SUFFIXES:
        raise ConfigError(f"--out: {p} must end in .csv, .npz or .mcap")
    p.parent.mkdir(parents=True, exist_ok=True)
    writer = make_writer(p, suffix)
    writer.start(result)
    writer(result)
    writer.close(result)
