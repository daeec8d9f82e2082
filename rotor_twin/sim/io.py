"""Inputs of transient runs (YAML scenario, CSV, rosbag2 bag, OpenFAST output, TurbSim file) and
result files (CSV, NPZ, MCAP)."""
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError
from ..driveline import WindSeries, load_wind_scenario
from ..toolchain import is_toolchain_file, read_toolchain_file
from .follow import HeldSpeed

__all__ = ["load_wind_source", "load_run_inputs", "RunInputs", "save_result", "PAPER_WIND_FILTER_S", "DRIVES"]

PAPER_WIND_FILTER_S = 5.0   # the paper's rotor-effective wind filter 1/(5 s + 1)

DRIVES = ("auto", "follow", "plant")
"""How a run is driven: ``follow`` a recorded shaft speed, ``plant`` (the driveline on the wind), or
``auto``: follow when the input records a speed (an OpenFAST output with ``RotSpeed``), else plant."""


@dataclass(frozen=True, eq=False)
class RunInputs:
    """What drives a transient run.

    Attributes
    ----------
    wind : WindSeries or None
        The wind (plant mode; in follow mode only carried to the output rows, None when not recorded).
    speed : HeldSpeed or None
        Follow mode: the recorded shaft speed.
    t_end_s : float
        The input's end time (the default end of the run) [s].
    """

    wind: WindSeries | None
    speed: HeldSpeed | None
    t_end_s: float

    @property
    def mode(self):
        """``follow`` or ``plant``."""
        return "plant" if self.speed is None else "follow"


def _toolchain_wind(series, tau):
    if series.wind_m_s is None:
        raise ConfigError(f"{series.source}: has no Wind1VelX channel, which plant mode needs "
                          f"(channels read: {', '.join(series.channels())})")
    return WindSeries(series.times_s, series.wind_m_s, tau)


def load_run_inputs(path, filter_time_constant_s=None, drive="auto", bts_wind="hub", rotor_radius_m=None):
    """The inputs of a run from any scenario source (see :func:`load_wind_source`).

    An OpenFAST output with ``RotSpeed`` drives the shaft in follow mode (``drive`` ``auto`` or
    ``follow``): the speed is held from row to row as twin_node holds ``/shaft_speed``
    (:mod:`rotor_twin.sim.follow`), its wind, torque and pitch carried to the output rows.  Every
    other source, or ``drive="plant"``, drives the driveline with the wind.

    Returns
    -------
    RunInputs
    """
    if drive not in DRIVES:
        raise ConfigError(f"--drive: {drive!r} is not one of {', '.join(DRIVES)}")
    tau = PAPER_WIND_FILTER_S if filter_time_constant_s is None else float(filter_time_constant_s)
    if is_toolchain_file(path):
        series = read_toolchain_file(path, bts_wind, rotor_radius_m)
        if drive == "follow" and series.shaft_speed_rad_s is None:
            raise ConfigError(f"{path}: has no RotSpeed channel, which --drive follow needs "
                              f"(channels read: {', '.join(series.channels())})")
        if drive != "plant" and series.shaft_speed_rad_s is not None:
            extras = {k: getattr(series, k) for k in ("wind_m_s", "gen_torque_n_m", "pitch_rad")
                      if getattr(series, k) is not None}
            wind = WindSeries(series.times_s, series.wind_m_s, tau) if series.wind_m_s is not None else None
            return RunInputs(wind, HeldSpeed(series.times_ns, series.shaft_speed_rad_s, extras), series.duration_s)
        return RunInputs(_toolchain_wind(series, tau), None, series.duration_s)
    if drive == "follow":
        raise ConfigError(f"--drive follow: {path} records no shaft speed; follow mode needs an OpenFAST output "
                          f"(.out, .outb) with a RotSpeed channel")
    wind, t_end = load_wind_source(path, filter_time_constant_s)
    return RunInputs(wind, None, t_end)


def load_wind_source(path, filter_time_constant_s=None, topic="/wind_speed", bts_wind="hub", rotor_radius_m=None):
    """Wind series and default end time from a scenario YAML, a CSV, a bag, an OpenFAST or a TurbSim file.

    Parameters
    ----------
    path : str or Path
        ``.yaml``/``.yml``: a scenario (its own filter and ``t_end_s``); ``.csv``: columns
        ``time_s, wind_m_s``; a rosbag2 bag (a bag directory, ``.mcap`` or ``.db3``): a
        ``std_msgs/msg/Float64`` wind topic, every payload checked (times from the bag start);
        ``.out``/``.outb``: an OpenFAST output's ``Wind1VelX``; ``.bts``: a TurbSim file's wind
        (:mod:`rotor_twin.toolchain`; times from the first row).
    filter_time_constant_s : float, optional
        Rotor-effective wind filter for CSV, bag, OpenFAST and TurbSim sources (default 5 s, as in
        the paper) or an override for a YAML scenario.
    bts_wind, rotor_radius_m
        TurbSim: the hub point (``hub``) or the mean over the rotor disk of this radius [m] (``rotor``).

    Returns
    -------
    (WindSeries, t_end_s)
    """
    p = Path(path)
    suffix = p.suffix.lower()
    tau = PAPER_WIND_FILTER_S if filter_time_constant_s is None else float(filter_time_constant_s)
    if is_toolchain_file(p):
        series = read_toolchain_file(p, bts_wind, rotor_radius_m)
        return _toolchain_wind(series, tau), series.duration_s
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
    raise ConfigError(f"--scenario: {p} must be a .yaml scenario, a .csv (time_s, wind_m_s), a rosbag2 bag "
                      "(a bag directory, .mcap or .db3), an OpenFAST output (.out, .outb) or a TurbSim file (.bts)")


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
