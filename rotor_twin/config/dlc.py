"""The fatigue design-load-case table (``config/dlc_fatigue.yaml``) as a frozen, validated specification.

IEC 61400-1 (ed. 3 Table 2, ed. 4 Table 2) lists the fatigue (F) load cases of a turbine's life;
this file says which of them a sweep runs and how often each happens:

- ``production`` (DLC 1.2, NTM, V_in < V_hub < V_out) and ``idling`` (DLC 6.4, NTM, parked or
  idling below V_in and above V_out): turbulent runs whose occurrence is **hours a year** in each
  wind-speed bin, from the Rayleigh or Weibull distribution of the 10-min mean wind;
- ``start-up`` (DLC 3.1) and ``shutdown`` (DLC 4.1): transients of the driveline's controller
  sequence in steady wind (the normal wind profile at hub height), counted in **events a year**.

The numbers of events are the design's to give (the standard asks for "the number of events" and
leaves it to the design); the shipped file states where its values come from.
"""
import math
from dataclasses import dataclass

from . import read_yaml
from ._checks import Node

__all__ = ["DLC_KINDS", "WindDistributionSpec", "DlcCaseSpec", "LoadBinsSpec", "DlcSpec", "parse_dlc", "load_dlc"]

DLC_KINDS = ("production", "idling", "start-up", "shutdown")
"""Kinds of a case: the first two are counted in hours a year, the last two in events a year."""

HOURS_PER_YEAR = 365.25 * 24.0


@dataclass(frozen=True)
class WindDistributionSpec:
    """Distribution of the 10-min mean wind at hub height.

    ``rayleigh``: P(V < v) = 1 - exp(-pi (v / (2 V_ave))^2) (IEC 61400-1 eq. 8), ``v_ave_m_s``;
    ``weibull``: P(V < v) = 1 - exp(-(v / C)^k), ``scale_m_s`` C and ``shape`` k (Rayleigh is
    k = 2, C = 2 V_ave / sqrt(pi)).
    """

    kind: str
    v_ave_m_s: float = 0.0
    scale_m_s: float = 0.0
    shape: float = 2.0

    def cdf(self, v_m_s):
        """P(V < v) for a wind speed ``v_m_s`` >= 0 [m/s] (a float)."""
        v = max(float(v_m_s), 0.0)
        if self.kind == "rayleigh":
            return 1.0 - math.exp(-math.pi * (v / (2.0 * self.v_ave_m_s)) ** 2)
        return 1.0 - math.exp(-((v / self.scale_m_s) ** self.shape))


@dataclass(frozen=True)
class DlcCaseSpec:
    """One row of the table: a kind, its wind speeds, seeds, timing and occurrence.

    Attributes
    ----------
    name, group : str
        Case name (unique) and DLC group (e.g. ``"6.4"``; the lifetime sums by group).
    kind : str
        One of :data:`DLC_KINDS`.
    wind_speeds_m_s : tuple of float
        Hub-height mean (or steady) winds [m/s].
    bin_edges_m_s : tuple of float
        Production and idling: the edges of each speed's bin, len(wind_speeds) + 1, increasing,
        each speed inside its bin [m/s]; empty for transients.
    events_per_year : tuple of float
        Start-up and shutdown: events a year at each wind speed; empty otherwise.
    seeds : int
        Turbulence seeds per speed (transients in steady wind: 1).
    duration_s, lead_in_s : float
        Analysed time and the simulated time before it that is discarded [s].
    stop_after_s : float
        Shutdown: the stop command comes this long into the analysed window [s].
    """

    name: str
    group: str
    kind: str
    wind_speeds_m_s: tuple
    bin_edges_m_s: tuple = ()
    events_per_year: tuple = ()
    seeds: int = 1
    duration_s: float = 600.0
    lead_in_s: float = 60.0
    stop_after_s: float = 0.0

    @property
    def transient(self):
        """True for start-up and shutdown (steady wind, counted in events)."""
        return self.kind in ("start-up", "shutdown")


@dataclass(frozen=True)
class LoadBinsSpec:
    """Bin widths of the load outputs [N]: load-duration force bins, rainflow range and mean bins."""

    force_n: float = 1000.0
    range_n: float = 1000.0
    mean_n: float = 1000.0


@dataclass(frozen=True)
class DlcSpec:
    """The whole table: distribution, design life, turbulence, the cases and the load-output bins."""

    wind: WindDistributionSpec
    years: float
    turbulence_class: str
    cases: tuple
    load_bins: LoadBinsSpec
    source: str = ""

    def hours_per_year(self, case: DlcCaseSpec):
        """Hours a year in each wind bin of a production or idling case, shape (len(wind_speeds),) [h]."""
        e = case.bin_edges_m_s
        return tuple(HOURS_PER_YEAR * (self.wind.cdf(b) - self.wind.cdf(a)) for a, b in zip(e[:-1], e[1:]))


def _wind(n: Node) -> WindDistributionSpec:
    kind = n.text("kind", choices=("rayleigh", "weibull"))
    if kind == "rayleigh":
        spec = WindDistributionSpec(kind, v_ave_m_s=n.number("v_ave_m_s", lo=0.0, lo_open=True, hi=50.0))
    else:
        spec = WindDistributionSpec(kind, scale_m_s=n.number("scale_m_s", lo=0.0, lo_open=True, hi=60.0),
                                    shape=n.number("shape", lo=0.5, hi=10.0))
    n.reject_unknown()
    return spec


def _case(n: Node) -> DlcCaseSpec:
    kind = n.text("kind", choices=DLC_KINDS)
    transient = kind in ("start-up", "shutdown")
    speeds = n.numbers("wind_speeds_m_s", lo=0.0, lo_open=True, hi=50.0, increasing=True)
    edges, events = (), ()
    if transient:
        events = n.numbers("events_per_year", lo=0.0, hi=1e6)
        if len(events) == 1:
            events = events * len(speeds)
        if len(events) != len(speeds):
            raise n.err("events_per_year", f"expected 1 or {len(speeds)} values (one per wind_speeds_m_s entry), "
                                           f"got {len(events)}")
    else:
        edges = n.numbers("bin_edges_m_s", lo=0.0, hi=100.0, increasing=True, length=len(speeds) + 1,
                          length_of="wind_speeds_m_s entry, plus 1")
        for i, v in enumerate(speeds):
            if not edges[i] <= v <= edges[i + 1]:
                raise n.err("bin_edges_m_s", f"wind speed {v:g} m/s lies outside its bin [{edges[i]:g}, "
                                             f"{edges[i + 1]:g}] m/s")
    spec = DlcCaseSpec(
        name=n.text("name"), group=str(n.raw("group")), kind=kind, wind_speeds_m_s=speeds, bin_edges_m_s=edges,
        events_per_year=events, seeds=n.number("seeds", 1, lo=1, hi=1000, integer=True),
        duration_s=n.number("duration_s", lo=1.0, hi=36000.0),
        lead_in_s=n.number("lead_in_s", 0.0 if kind == "start-up" else 60.0, lo=0.0, hi=3600.0),
        stop_after_s=n.number("stop_after_s", 5.0, lo=0.0, hi=3600.0) if kind == "shutdown" else 0.0)
    n.reject_unknown()
    if spec.stop_after_s >= spec.duration_s and kind == "shutdown":
        raise n.err("stop_after_s", f"{spec.stop_after_s:g} s must be less than duration_s ({spec.duration_s:g} s)")
    return spec


def parse_dlc(data, source="") -> DlcSpec:
    """Validate a parsed DLC table (a mapping).  Raises ConfigError with a one-line message naming the key."""
    prefix = f"{source}: " if source else ""
    top = Node(data if data is not None else {}, "", prefix)
    cases = tuple(_case(c) for c in top.children("cases"))
    if not cases:
        raise top.err("cases", "expected at least one case")
    names = [c.name for c in cases]
    for name in names:
        if names.count(name) > 1:
            raise top.err("cases", f"case name {name!r} is used twice; names must be unique")
    b = top.child("load_bins", {})
    bins = LoadBinsSpec(force_n=b.number("force_n", 1000.0, lo=0.0, lo_open=True, hi=1e9),
                        range_n=b.number("range_n", 1000.0, lo=0.0, lo_open=True, hi=1e9),
                        mean_n=b.number("mean_n", 1000.0, lo=0.0, lo_open=True, hi=1e9))
    b.reject_unknown()
    spec = DlcSpec(wind=_wind(top.child("wind_distribution")), years=top.number("years", 20.0, lo=0.1, hi=100.0),
                   turbulence_class=top.text("turbulence_class", "A", choices=("A+", "A", "B", "C")),
                   cases=cases, load_bins=bins, source=source)
    top.reject_unknown()
    return spec


def load_dlc(path) -> DlcSpec:
    """Load and validate a DLC table file."""
    data, _ = read_yaml(path)
    return parse_dlc(data, source=str(path))
