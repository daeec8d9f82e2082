"""Frozen specifications of the shaft, disks, bearings, damping, excitation and reductions.

These are the parsed, validated contents of a model file (see ``config/turbine_10mw.yaml`` for a
commented example).  All values are SI except keys whose names carry ``_rpm`` or ``_deg``.
"""
from dataclasses import dataclass

import numpy as np

from ..units import RPM_TO_RAD_S
from ._checks import ConfigError, Node

__all__ = [
    "Profile", "MaterialSpec", "ShaftSpec", "DiskSpec", "BearingTableSpec", "ShortBearingSpec",
    "BearingSpec", "DampingSpec", "ExcitationSpec", "ReductionSpec",
    "MAX_ELEMENTS", "parse_shaft", "parse_disks", "parse_bearings",
    "parse_damping", "parse_excitation", "parse_excitations", "parse_reductions", "MAX_SOURCES",
]

MAX_ELEMENTS = 2000
"""Largest ``shaft.n_elements``; what fits in memory for each analysis is checked by :mod:`rotor_twin.limits`."""

MAX_SOURCES = 64
"""Most excitation sources in one model file (each adds two inputs to every table)."""

TABLE_KEYS = ("kxx", "kxy", "kyx", "kyy", "dxx", "dxy", "dyx", "dyy")


@dataclass(frozen=True)
class Profile:
    """A piecewise-linear function of the axial coordinate z [m], held constant outside its points."""

    z_m: tuple
    value: tuple

    def __call__(self, z_m):
        return np.interp(z_m, self.z_m, self.value)


@dataclass(frozen=True)
class MaterialSpec:
    """Shaft material: density [kg/m^3], Young's modulus [Pa], shear modulus [Pa] (not used in bending)."""

    density_kg_m3: float
    youngs_modulus_pa: float
    shear_modulus_pa: float


@dataclass(frozen=True)
class ShaftSpec:
    """Shaft geometry and discretisation.

    ``section_sampling``: ``right_end`` (each element takes the section at its right-hand end, as the
    published model does) or ``midpoint``.  ``mass_matrix``: ``lumped`` (paper eq. (3): half the
    element's mass and diametral inertia at each node) or ``consistent`` (Euler-Bernoulli cubic
    shape functions, offered for convergence studies).
    """

    length_m: float
    n_elements: int
    outer_diameter_m: Profile
    inner_diameter_m: Profile
    material: MaterialSpec
    section_sampling: str = "right_end"
    mass_matrix: str = "lumped"


@dataclass(frozen=True)
class DiskSpec:
    """A rigid disk at axial position z: mass [kg], diametral and polar inertia [kg m^2]."""

    name: str
    z_m: float
    mass_kg: float
    id_kg_m2: float
    ip_kg_m2: float


@dataclass(frozen=True)
class BearingTableSpec:
    """Linearised bearing coefficients tabulated over speed [rpm]; linear in between, constant outside.

    Stiffness ``k..`` in N/m, damping ``d..`` in N s/m; first index = force direction, second =
    displacement direction (f_x = -(kxx x + kxy y) - (dxx xdot + dxy ydot)).
    """

    speed_rpm: tuple
    kxx: tuple
    kxy: tuple
    kyx: tuple
    kyy: tuple
    dxx: tuple
    dxy: tuple
    dyx: tuple
    dyy: tuple


@dataclass(frozen=True)
class ShortBearingSpec:
    """Plain journal bearing evaluated with the short-bearing (Ocvirk) closed form.

    The coefficients are tabulated at ``speeds_rpm`` and then treated like a table.  The static load
    comes from a static solve of the shaft on rigid supports under gravity, unless
    ``static_load_n`` is given.
    """

    radius_m: float
    length_m: float
    radial_clearance_m: float
    dynamic_viscosity_pa_s: float
    speeds_rpm: tuple
    static_load_n: float | None = None


@dataclass(frozen=True)
class BearingSpec:
    """One bearing: position, coefficient model, and tilt stiffness/damping about x and y."""

    name: str
    z_m: float
    model: str
    table: BearingTableSpec | None
    short: ShortBearingSpec | None
    tilt_stiffness_n_m_rad: float
    tilt_damping_n_m_s_rad: float


@dataclass(frozen=True)
class DampingSpec:
    """Proportional damping B = alpha M + beta K(Omega) + B_support(Omega) (paper eq. (9)).

    ``beta_on_bearings``: whether beta also multiplies the bearing stiffness (the published model
    does: f = K q + (beta K + D) qdot at the bearing).
    """

    alpha_1_s: float
    beta_s: float
    beta_on_bearings: bool = True


@dataclass(frozen=True)
class ExcitationSpec:
    """One excitation source: F_x = F cos(p theta + phase), F_y = F sin(p theta + phase) at node z (eq. (10)).

    ``pole_multiple`` is the order p of the source (1: once-per-revolution unbalance, 3: blade
    passing, 200: the generator's pole passing).  ``law``: ``constant`` (F = amplitude) or
    ``speed_squared`` (F = amplitude (Omega/Omega_ref)^2, as the published model's static
    unbalance turning at p times shaft speed).  A model holds a tuple of them
    (``ModelSpec.excitation``); the forces of all sources add.
    """

    z_m: float
    pole_multiple: int
    amplitude_n: float
    law: str
    reference_speed_rpm: float
    phase_rad: float = 0.0
    name: str = "excitation"

    def amplitude_at(self, omega_rad_s):
        """Force amplitude [N] at shaft speed ``omega_rad_s`` [rad/s] (scalar or array)."""
        if self.law == "constant":
            return self.amplitude_n + 0.0 * np.asarray(omega_rad_s, dtype=float)
        ref = self.reference_speed_rpm * RPM_TO_RAD_S
        return self.amplitude_n * (np.asarray(omega_rad_s, dtype=float) / ref) ** 2


@dataclass(frozen=True)
class ReductionSpec:
    """Settings of the reductions: SDE reference speeds, static nominal speed, CB inner modes."""

    sde_reference_speeds_rpm: tuple
    sde_modes: int
    static_nominal_speed_rpm: float
    craig_bampton_inner_modes: int
    mac_threshold: float = 0.9
    max_inserted_speeds: int = 32


def parse_profile(node: Node, key: str, length_m: float) -> Profile:
    value = node.raw(key)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        p = node.number(key, lo=0.0)
        return Profile((0.0, length_m), (p, p))
    sub = node.child(key)
    z = sub.numbers("z_m", lo=0.0, hi=length_m, increasing=True)
    v = sub.numbers("value", lo=0.0, length=len(z), length_of="z_m")
    sub.reject_unknown()
    return Profile(z, v)


def parse_shaft(node: Node) -> ShaftSpec:
    length = node.number("length_m", lo=0.0, lo_open=True, hi=1e4)
    n_el = node.number("n_elements", lo=1, hi=MAX_ELEMENTS, integer=True)
    outer = parse_profile(node, "outer_diameter_m", length)
    inner = parse_profile(node, "inner_diameter_m", length) if node.has("inner_diameter_m") else Profile((0.0,), (0.0,))
    zz = np.linspace(0.0, length, 201)
    if np.any(outer(zz) <= 0.0):
        raise node.err("outer_diameter_m", "must be positive along the whole shaft")
    if np.any(inner(zz) >= outer(zz)):
        raise node.err("inner_diameter_m", "must be smaller than outer_diameter_m along the whole shaft")
    mat = node.child("material")
    material = MaterialSpec(
        density_kg_m3=mat.number("density_kg_m3", lo=0.0, lo_open=True, hi=1e5),
        youngs_modulus_pa=mat.number("youngs_modulus_pa", lo=0.0, lo_open=True, hi=1e13),
        shear_modulus_pa=mat.number("shear_modulus_pa", 0.0, lo=0.0, hi=1e13),
    )
    mat.reject_unknown()
    spec = ShaftSpec(
        length_m=length, n_elements=n_el, outer_diameter_m=outer, inner_diameter_m=inner, material=material,
        section_sampling=node.text("section_sampling", "right_end", choices=("right_end", "midpoint")),
        mass_matrix=node.text("mass_matrix", "lumped", choices=("lumped", "consistent")),
    )
    node.reject_unknown()
    return spec


def _on_shaft(node: Node, key: str, length_m: float) -> float:
    z = node.raw(key)
    if isinstance(z, (int, float)) and not isinstance(z, bool) and not (0.0 <= z <= length_m):
        raise node.err(key, f"{z:g} m lies outside the shaft; allowed range [0, {length_m:g}] m")
    return node.number(key, lo=0.0, hi=length_m)


def parse_disks(nodes: list, length_m: float) -> tuple:
    disks = []
    for i, d in enumerate(nodes):
        disks.append(DiskSpec(
            name=d.text("name", f"disk_{i + 1}"), z_m=_on_shaft(d, "z_m", length_m),
            mass_kg=d.number("mass_kg", lo=0.0), id_kg_m2=d.number("id_kg_m2", lo=0.0),
            ip_kg_m2=d.number("ip_kg_m2", lo=0.0)))
        d.reject_unknown()
    return tuple(disks)


def _parse_table(t: Node) -> BearingTableSpec:
    speeds = t.numbers("speed_rpm", lo=0.0, increasing=True)
    cols = {k: t.numbers(k, length=len(speeds), length_of="speed_rpm") for k in TABLE_KEYS}
    for k in ("dxx", "dyy", "kxx", "kyy"):
        if any(v < 0 for v in cols[k]):
            raise t.err(k, "direct coefficients must be >= 0")
    t.reject_unknown()
    return BearingTableSpec(speed_rpm=speeds, **cols)


def _parse_short(s: Node) -> ShortBearingSpec:
    if s.has("dynamic_viscosity_pa_s"):
        eta = s.number("dynamic_viscosity_pa_s", lo=0.0, lo_open=True, hi=1e3)
    else:
        nu = s.number("kinematic_viscosity_m2_s", lo=0.0, lo_open=True, hi=1.0)
        rho = s.number("oil_density_kg_m3", lo=0.0, lo_open=True, hi=1e5)
        eta = nu * rho
    load = s.number("static_load_n", None, lo=0.0, lo_open=True) if s.raw("static_load_n", None) is not None else None
    spec = ShortBearingSpec(
        radius_m=s.number("radius_m", lo=0.0, lo_open=True, hi=100.0),
        length_m=s.number("length_m", lo=0.0, lo_open=True, hi=100.0),
        radial_clearance_m=s.number("radial_clearance_m", lo=0.0, lo_open=True, hi=1.0),
        dynamic_viscosity_pa_s=eta,
        speeds_rpm=s.numbers("speeds_rpm", lo=0.0, lo_open=True, increasing=True),
        static_load_n=load,
    )
    s.reject_unknown(["radius_m", "length_m", "radial_clearance_m", "dynamic_viscosity_pa_s",
                      "kinematic_viscosity_m2_s", "oil_density_kg_m3", "speeds_rpm", "static_load_n"])
    return spec


def parse_bearings(nodes: list, length_m: float) -> tuple:
    if not nodes:
        raise ConfigError("bearings: at least one bearing is required (the shaft would be free-free)")
    out = []
    for i, b in enumerate(nodes):
        model = b.text("model", choices=("table", "short_bearing"))
        table = _parse_table(b.child("table")) if model == "table" else None
        short = _parse_short(b.child("short_bearing")) if model == "short_bearing" else None
        out.append(BearingSpec(
            name=b.text("name", f"bearing_{i + 1}"), z_m=_on_shaft(b, "z_m", length_m), model=model,
            table=table, short=short,
            tilt_stiffness_n_m_rad=b.number("tilt_stiffness_n_m_rad", 0.0, lo=0.0),
            tilt_damping_n_m_s_rad=b.number("tilt_damping_n_m_s_rad", 0.0, lo=0.0)))
        b.reject_unknown()
    zs = [b.z_m for b in out]
    if any(b <= a for a, b in zip(zs, zs[1:])):
        raise ConfigError(f"bearings: list them in increasing z_m without duplicates, got {zs}")
    return tuple(out)


def parse_damping(d: Node) -> DampingSpec:
    spec = DampingSpec(alpha_1_s=d.number("alpha_1_s", lo=0.0, hi=1e4), beta_s=d.number("beta_s", lo=0.0, hi=1.0),
                       beta_on_bearings=d.boolean("beta_on_bearings", True))
    d.reject_unknown()
    return spec


def parse_excitation(e: Node, length_m: float, name="excitation") -> ExcitationSpec:
    """One source from a mapping (the keys of :class:`ExcitationSpec`; ``name`` optional)."""
    law = e.text("law", choices=("constant", "speed_squared"))
    spec = ExcitationSpec(
        name=e.text("name", name),
        z_m=_on_shaft(e, "z_m", length_m), pole_multiple=e.number("pole_multiple", lo=1, hi=10000, integer=True),
        amplitude_n=e.number("amplitude_n", lo=0.0), law=law,
        reference_speed_rpm=e.number("reference_speed_rpm", 1.0, lo=0.0, lo_open=True, hi=1e5),
        phase_rad=e.number("phase_rad", 0.0))
    e.reject_unknown()
    return spec


def parse_excitations(top: Node, length_m: float) -> tuple:
    """The ``excitation`` key: a list of sources, or one mapping (the older form, read as one source).

    Returns a tuple of :class:`ExcitationSpec` in file order (the order of the model's inputs).
    """
    if not isinstance(top.raw("excitation"), list):
        return (parse_excitation(top.child("excitation"), length_m),)
    nodes = top.children("excitation")
    if not 1 <= len(nodes) <= MAX_SOURCES:
        raise top.err("excitation", f"{len(nodes)} sources given; allowed 1 to {MAX_SOURCES}")
    out = tuple(parse_excitation(e, length_m, f"source_{i + 1}") for i, e in enumerate(nodes))
    names = [s.name for s in out]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise nodes[i].err("name", f"{n!r} names two sources; every source needs its own name")
    return out


def parse_reductions(r: Node) -> ReductionSpec:
    spec = ReductionSpec(
        sde_reference_speeds_rpm=r.numbers("sde_reference_speeds_rpm", lo=0.0, hi=1e5, increasing=True),
        sde_modes=r.number("sde_modes", 24, lo=1, hi=2000, integer=True),
        static_nominal_speed_rpm=r.number("static_nominal_speed_rpm", lo=0.0, hi=1e5),
        craig_bampton_inner_modes=r.number("craig_bampton_inner_modes", 14, lo=0, hi=8000, integer=True),
        mac_threshold=r.number("mac_threshold", 0.9, lo=0.0, hi=1.0, lo_open=True),
        max_inserted_speeds=r.number("max_inserted_speeds", 32, lo=0, hi=1000, integer=True),
    )
    r.reject_unknown()
    return spec
