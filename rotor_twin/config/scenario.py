"""Scenario files: a wind time series and run settings, from YAML (points) or CSV.

A scenario YAML names the run length, the step, and the wind, either as points::

    name: paper_ramp
    t_end_s: 100.0
    dt_s: 0.001
    wind:
      filter_time_constant_s: 5.0       # the rotor sees V through 1/(5 s + 1)
      time_s:   [0, 30, 60, 90, 100]
      wind_m_s: [0, 20, 20, 0, 0]

or as ``wind: {csv: gusts.csv, filter_time_constant_s: 5.0}`` (path relative to the YAML file).
A wind CSV has a header row naming the columns ``time_s`` and ``wind_m_s`` (others are ignored;
lines starting with ``#`` and blank lines are skipped).  Every problem raises
:class:`ConfigError` with one line naming the file, the line and the column.
"""
import csv
import math
from dataclasses import dataclass
from pathlib import Path

from . import read_yaml
from ._checks import ConfigError, Node

__all__ = ["ScenarioSpec", "parse_scenario", "load_scenario", "read_wind_csv", "MAX_WIND_M_S",
           "WIND_FILTER_TIME_CONSTANT_S"]

MAX_WIND_M_S = 80.0
"""Largest believable wind speed [m/s]: above the IEC 61400-1 class I 50-year extreme gust (70 m/s).

The limit of the scenario files and of the live twin's wind input
(:data:`rotor_twin.monitor.inputs.MAX_WIND_SPEED_M_S` is this value)."""
WIND_FILTER_TIME_CONSTANT_S = 5.0
"""The paper's rotor-effective wind filter 1/(tau s + 1): the default tau of every run [s]."""

WIND_COLUMNS = ("time_s", "wind_m_s")


@dataclass(frozen=True)
class ScenarioSpec:
    """A wind scenario: piecewise-linear wind through (times_s, wind_m_s), held outside.

    Attributes
    ----------
    name : str
    times_s : tuple of float
        Strictly increasing breakpoint times [s].
    wind_m_s : tuple of float
        Raw wind speed at the breakpoints [m/s].
    filter_time_constant_s : float
        The rotor sees the wind through 1/(tau s + 1) [s]; 0 for none.
    t_end_s : float
        Simulated end time [s] (the run starts at 0).
    dt_s : float
        Suggested fixed step [s].
    wind_file : str
        The CSV the wind came from ("" for inline points).
    """

    name: str
    times_s: tuple
    wind_m_s: tuple
    filter_time_constant_s: float
    t_end_s: float
    dt_s: float = 1e-3
    wind_file: str = ""
    description: str = ""
    source: str = ""


def _csv_error(path, line, message, column=None):
    where = f"line {line}" + (f", column {column[0] + 1} ({column[1]})" if column is not None else "")
    return ConfigError(f"{path}: {where}: {message}")


def read_wind_csv(path):
    """Read a wind CSV with the columns ``time_s`` and ``wind_m_s``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    times_s, wind_m_s : tuple of float
        Strictly increasing times [s] and wind speeds in [0, MAX_WIND_M_S] [m/s].

    Raises
    ------
    ConfigError
        Missing file, missing header or column, a value that is not a finite number, a time that
        does not increase, or a wind speed out of range; the message names file, line and column.
    """
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    header = None
    cols = None
    times, winds = [], []
    last_line = 0
    for row in csv.reader(text.splitlines()):
        last_line += 1
        line = last_line
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in row]
        if header is None:
            header = cells
            missing = [c for c in WIND_COLUMNS if c not in header]
            if missing:
                raise _csv_error(path, line, f"header must name the columns {', '.join(WIND_COLUMNS)}; missing "
                                             f"{', '.join(missing)} (found: {', '.join(header)})")
            cols = [(header.index(c), c) for c in WIND_COLUMNS]
            continue
        if len(cells) < len(header):
            raise _csv_error(path, line, f"expected {len(header)} columns as in the header, got {len(cells)}")
        values = []
        for idx, name in cols:
            cell = cells[idx]
            try:
                v = float(cell)
            except ValueError:
                raise _csv_error(path, line, f"{cell!r} is not a number", (idx, name)) from None
            if not math.isfinite(v):
                raise _csv_error(path, line, f"{cell} is not a finite number", (idx, name))
            values.append(v)
        t, v = values
        if times and t <= times[-1]:
            raise _csv_error(path, line, f"time {t:g} s is not greater than the previous time {times[-1]:g} s",
                             cols[0])
        if not 0.0 <= v <= MAX_WIND_M_S:
            raise _csv_error(path, line, f"{v:g} is outside the allowed range [0, {MAX_WIND_M_S:g}] m/s", cols[1])
        times.append(t)
        winds.append(v)
    if header is None:
        raise ConfigError(f"{path}: line 1: expected a header row naming the columns {', '.join(WIND_COLUMNS)}")
    if not times:
        raise ConfigError(f"{path}: no data rows after the header")
    return tuple(times), tuple(winds)


def parse_scenario(data, source="", base_dir=None) -> ScenarioSpec:
    """Validate parsed scenario YAML (a mapping); CSV paths resolve against ``base_dir``."""
    prefix = f"{source}: " if source else ""
    top = Node(data if data is not None else {}, "", prefix)
    wind = top.child("wind")
    tau = wind.number("filter_time_constant_s", 0.0, lo=0.0, hi=3600.0)
    if wind.has("csv"):
        if wind.has("time_s") or wind.has("wind_m_s"):
            raise wind.err("csv", "give either csv or time_s/wind_m_s, not both")
        rel = wind.text("csv")
        path = Path(rel) if Path(rel).is_absolute() or base_dir is None else Path(base_dir) / rel
        times, winds = read_wind_csv(path)
        wind_file = str(path)
    else:
        times = wind.numbers("time_s", increasing=True)
        winds = wind.numbers("wind_m_s", lo=0.0, hi=MAX_WIND_M_S, length=len(times), length_of="time_s")
        wind_file = ""
    wind.reject_unknown(("filter_time_constant_s", "time_s", "wind_m_s", "csv"))
    spec = ScenarioSpec(
        name=top.text("name", Path(source).stem if source else "scenario"),
        times_s=tuple(times), wind_m_s=tuple(winds), filter_time_constant_s=tau,
        t_end_s=top.number("t_end_s", lo=0.0, lo_open=True, hi=1e7),
        dt_s=top.number("dt_s", 1e-3, lo=0.0, lo_open=True, hi=10.0),
        wind_file=wind_file, description=top.text("description", ""), source=source)
    top.reject_unknown(("name", "description", "t_end_s", "dt_s", "wind"))
    return spec


def load_scenario(path) -> ScenarioSpec:
    """Load and validate a scenario YAML file.  Raises ConfigError with a one-line message."""
    data, _ = read_yaml(path)
    return parse_scenario(data, source=str(path), base_dir=Path(path).parent)
