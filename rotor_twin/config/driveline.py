"""Driveline specification: rigid-body rotation, aerodynamics, generator, pitch and brake.

The parsed, validated ``driveline:`` section of a model file (see ``config/turbine_10mw.yaml``).
All values are SI except keys whose names carry ``_rpm`` or ``_deg``; the derived quantities
(rated speed, rated torque, loss damping) are properties computed from the stated inputs, as
the published model's parameter script computes them.
"""
import math
from dataclasses import dataclass

from ._checks import ConfigError, Node, check_number

__all__ = [
    "DrivelineSpec", "AeroSpec", "RatingSpec", "GeneratorSpec", "PitchSpec", "BrakeSpec",
    "parse_driveline", "BETZ_LIMIT",
]

BETZ_LIMIT = 16.0 / 27.0
"""Largest physically possible power coefficient [-]."""


@dataclass(frozen=True)
class AeroSpec:
    """Rotor aerodynamics: P = 0.5 rho pi R^2 V^3 Cp(lambda, beta), lambda = Omega R / V.

    ``cp[i][j]`` is Cp at pitch ``cp_pitch_deg[i]`` and tip-speed ratio ``cp_tsr[j]``; the lookup
    is bilinear and clamped at the table edges.  ``tsr_floor`` [-] is the smallest tip-speed
    ratio used in the torque form T = 0.5 rho pi R^3 V^2 Cp / lambda, which keeps the standstill
    torque finite (the table's Cp(0) = 1e-4 would otherwise make Cp/lambda diverge at lambda -> 0).
    """

    radius_m: float
    air_density_kg_m3: float
    cp_pitch_deg: tuple
    cp_tsr: tuple
    cp: tuple
    tsr_floor: float = 0.01


@dataclass(frozen=True)
class RatingSpec:
    """Turbine rating and operating envelope (published model / paper Table 1).

    The supervisor (:mod:`rotor_twin.driveline.supervisor`) cuts out when the filtered wind exceeds
    ``cut_out_wind_m_s`` and cuts back in once it has stayed at or below ``restart_wind_m_s`` for
    ``restart_delay_s``.  Without the two keys (None, 0) it restarts as soon as the filtered wind is
    back at or below cut-out: the published model's stateless cut-out.
    """

    rated_power_w: float
    efficiency: float
    optimal_tsr: float
    optimal_cp: float
    rated_wind_m_s: float
    cut_in_speed_rpm: float
    cut_out_wind_m_s: float
    restart_wind_m_s: float | None = None
    restart_delay_s: float = 0.0

    @property
    def restart_wind(self):
        """The cut-back-in wind [m/s]: ``restart_wind_m_s``, or the cut-out wind when it is not given."""
        return self.cut_out_wind_m_s if self.restart_wind_m_s is None else self.restart_wind_m_s

    @property
    def mechanical_power_w(self):
        """Rated mechanical power P_mech = P_rated / eta [W]."""
        return self.rated_power_w / self.efficiency


@dataclass(frozen=True)
class GeneratorSpec:
    """Generator torque controller (NREL 5 MW baseline scaled to 10 MW).

    The lookup on filtered speed has 0 N m up to cut-in, ``region2_points`` points of K Omega^2
    from ``region2_start_rpm`` to ``region2_end_rpm``, ``region3_points`` points of P_mech / Omega
    from rated to ``region3_end_ratio`` x rated, linear in between (regions 1.5 and 2.5).
    """

    speed_filter_time_constant_s: float
    region2_start_rpm: float
    region2_end_rpm: float
    region2_points: int
    region3_end_ratio: float
    region3_points: int
    constant_power_min_pitch_deg: float
    torque_rate_limit_n_m_s: float


@dataclass(frozen=True)
class PitchSpec:
    """Gain-scheduled PI pitch controller on the speed error (rpm in, degrees out).

    Kp0 = kp_factor I Omega_r zeta wn / |dP/dtheta| [deg/rpm] and Ki0 = ki_factor I Omega_r wn^2 /
    |dP/dtheta| [deg/(rpm s)], with I = ``design_inertia_kg_m2``, Omega_r in rad/s and dP/dtheta in
    W/deg.  Both are multiplied by the gain-correction factor looked up at the filtered pitch.
    """

    design_inertia_kg_m2: float
    natural_frequency_rad_s: float
    damping_ratio: float
    power_sensitivity_w_deg: float
    kp_factor: float
    ki_factor: float
    min_deg: float
    max_deg: float
    rate_limit_deg_s: float
    feather_deg: float
    pitch_filter_time_constant_s: float
    gain_correction_pitch_deg: tuple
    gain_correction_factor: tuple


@dataclass(frozen=True)
class BrakeSpec:
    """Disc brake engaged above cut-out wind: torque capacity = mu n_pads F r_mean [N m]."""

    mean_radius_m: float
    pads: int
    static_friction: float
    kinetic_friction: float
    clamp_force_n: float

    @property
    def static_torque_n_m(self):
        """Holding capacity at standstill [N m]."""
        return self.static_friction * self.pads * self.clamp_force_n * self.mean_radius_m

    @property
    def kinetic_torque_n_m(self):
        """Sliding friction torque [N m]."""
        return self.kinetic_friction * self.pads * self.clamp_force_n * self.mean_radius_m


@dataclass(frozen=True)
class DrivelineSpec:
    """The rigid driveline: one rotating inertia driven by the rotor and braked by the generator.

    ``rotor_inertia_kg_m2`` is the rotor+hub inertia block of the published model's rotational
    network and ``shaft_inertia_kg_m2`` the rigid-shaft inertia inside its shaft subsystem
    (shaft polar inertia plus both disks' Ip).  Both sit on the same node, so the plant inertia
    is their sum (:attr:`inertia_kg_m2`).
    """

    rotor_inertia_kg_m2: float
    shaft_inertia_kg_m2: float
    aero: AeroSpec
    rating: RatingSpec
    generator: GeneratorSpec
    pitch: PitchSpec
    brake: BrakeSpec

    @property
    def inertia_kg_m2(self):
        """Plant inertia J [kg m^2] in J dOmega/dt = T_aero - T_gen - T_loss - T_brake."""
        return self.rotor_inertia_kg_m2 + self.shaft_inertia_kg_m2

    @property
    def rated_speed_rad_s(self):
        """Rated rotor speed Omega_r = lambda_opt V_rated / R [rad/s]."""
        return self.rating.optimal_tsr * self.rating.rated_wind_m_s / self.aero.radius_m

    @property
    def rated_torque_n_m(self):
        """Rated (mechanical) torque P_mech / Omega_r [N m]."""
        return self.rating.mechanical_power_w / self.rated_speed_rad_s

    @property
    def loss_damping_n_m_s(self):
        """Drivetrain-loss damper c = P_mech (1 - eta) / Omega_r^2 [N m s/rad]."""
        return self.rating.mechanical_power_w * (1.0 - self.rating.efficiency) / self.rated_speed_rad_s ** 2

    @property
    def optimal_mode_gain(self):
        """Region-2 gain K = pi rho R^5 Cp_opt / (2 lambda_opt^3) [N m s^2/rad^2]."""
        a, r = self.aero, self.rating
        return math.pi * a.air_density_kg_m3 * a.radius_m ** 5 * r.optimal_cp / (2.0 * r.optimal_tsr ** 3)


def _parse_aero(a: Node) -> AeroSpec:
    pitch = a.numbers("cp_pitch_deg", lo=-90.0, hi=90.0, min_len=1, increasing=True)
    tsr = a.numbers("cp_tsr", lo=-50.0, hi=100.0, min_len=2, increasing=True)
    rows = a.raw("cp")
    if not isinstance(rows, (list, tuple)) or len(rows) != len(pitch):
        raise a.err("cp", f"expected {len(pitch)} rows (one per cp_pitch_deg entry)")
    cp = []
    for i, row in enumerate(rows):
        where = f"{a.path}.cp[{i}]" if a.path else f"cp[{i}]"
        if not isinstance(row, (list, tuple)) or len(row) != len(tsr):
            raise ConfigError(f"{a.source}{where}: expected a list of {len(tsr)} numbers (one per cp_tsr entry)")
        cp.append(tuple(check_number(v, f"{where}[{j}]", a.source, lo=0.0, hi=BETZ_LIMIT) for j, v in enumerate(row)))
    spec = AeroSpec(
        radius_m=a.number("radius_m", lo=0.0, lo_open=True, hi=500.0),
        air_density_kg_m3=a.number("air_density_kg_m3", lo=0.0, lo_open=True, hi=10.0),
        cp_pitch_deg=pitch, cp_tsr=tsr, cp=tuple(cp),
        tsr_floor=a.number("tsr_floor", 0.01, lo=0.0, lo_open=True, hi=1.0))
    a.reject_unknown()
    return spec


def _parse_rating(r: Node) -> RatingSpec:
    spec = RatingSpec(
        rated_power_w=r.number("rated_power_w", lo=0.0, lo_open=True, hi=1e9),
        efficiency=r.number("efficiency", lo=0.0, lo_open=True, hi=1.0),
        optimal_tsr=r.number("optimal_tsr", lo=0.0, lo_open=True, hi=50.0),
        optimal_cp=r.number("optimal_cp", lo=0.0, lo_open=True, hi=BETZ_LIMIT),
        rated_wind_m_s=r.number("rated_wind_m_s", lo=0.0, lo_open=True, hi=100.0),
        cut_in_speed_rpm=r.number("cut_in_speed_rpm", lo=0.0, hi=1e4),
        cut_out_wind_m_s=r.number("cut_out_wind_m_s", lo=0.0, lo_open=True, hi=200.0),
        restart_wind_m_s=(r.number("restart_wind_m_s", lo=0.0, lo_open=True, hi=200.0)
                          if r.has("restart_wind_m_s") else None),
        restart_delay_s=r.number("restart_delay_s", 0.0, lo=0.0, hi=86400.0))
    r.reject_unknown()
    # a cut-out wind not above rated is reported first, by the check of the whole driveline
    if (spec.restart_wind_m_s is not None and spec.cut_out_wind_m_s > spec.rated_wind_m_s
            and spec.restart_wind_m_s > spec.cut_out_wind_m_s):
        raise r.err("restart_wind_m_s", f"{spec.restart_wind_m_s:g} m/s is above cut_out_wind_m_s; allowed range "
                                        f"(0, {spec.cut_out_wind_m_s:g}] m/s")
    return spec


def _parse_generator(g: Node) -> GeneratorSpec:
    spec = GeneratorSpec(
        speed_filter_time_constant_s=g.number("speed_filter_time_constant_s", lo=0.0, hi=100.0),
        region2_start_rpm=g.number("region2_start_rpm", lo=0.0, lo_open=True, hi=1e4),
        region2_end_rpm=g.number("region2_end_rpm", lo=0.0, lo_open=True, hi=1e4),
        region2_points=g.number("region2_points", 5, lo=2, hi=1000, integer=True),
        region3_end_ratio=g.number("region3_end_ratio", 1.1, lo=1.0, lo_open=True, hi=10.0),
        region3_points=g.number("region3_points", 5, lo=2, hi=1000, integer=True),
        constant_power_min_pitch_deg=g.number("constant_power_min_pitch_deg", 1.0, lo=0.0, hi=90.0),
        torque_rate_limit_n_m_s=g.number("torque_rate_limit_n_m_s", lo=0.0, lo_open=True, hi=1e12))
    g.reject_unknown()
    return spec


def _parse_pitch(p: Node) -> PitchSpec:
    gk = p.child("gain_correction")
    gk_pitch = gk.numbers("pitch_deg", lo=-90.0, hi=180.0, increasing=True)
    gk_factor = gk.numbers("factor", lo=0.0, lo_open=True, hi=100.0, length=len(gk_pitch), length_of="pitch_deg")
    gk.reject_unknown()
    spec = PitchSpec(
        design_inertia_kg_m2=p.number("design_inertia_kg_m2", lo=0.0, lo_open=True, hi=1e12),
        natural_frequency_rad_s=p.number("natural_frequency_rad_s", lo=0.0, lo_open=True, hi=100.0),
        damping_ratio=p.number("damping_ratio", lo=0.0, lo_open=True, hi=10.0),
        power_sensitivity_w_deg=p.number("power_sensitivity_w_deg", lo=-1e12, hi=0.0, hi_open=True),
        kp_factor=p.number("kp_factor", lo=0.0, hi=1e6),
        ki_factor=p.number("ki_factor", lo=0.0, hi=1e6),
        min_deg=p.number("min_deg", lo=-90.0, hi=90.0),
        max_deg=p.number("max_deg", lo=-90.0, hi=90.0),
        rate_limit_deg_s=p.number("rate_limit_deg_s", lo=0.0, lo_open=True, hi=1e4),
        feather_deg=p.number("feather_deg", lo=-90.0, hi=90.0),
        pitch_filter_time_constant_s=p.number("pitch_filter_time_constant_s", lo=0.0, hi=100.0),
        gain_correction_pitch_deg=gk_pitch, gain_correction_factor=gk_factor)
    p.reject_unknown()
    if spec.max_deg <= spec.min_deg:
        raise p.err("max_deg", f"{spec.max_deg:g} must be greater than min_deg ({spec.min_deg:g})")
    if not spec.min_deg <= spec.feather_deg <= spec.max_deg:
        raise p.err("feather_deg", f"{spec.feather_deg:g} is outside the allowed range "
                                   f"[min_deg, max_deg] = [{spec.min_deg:g}, {spec.max_deg:g}]")
    return spec


def _parse_brake(b: Node) -> BrakeSpec:
    spec = BrakeSpec(
        mean_radius_m=b.number("mean_radius_m", lo=0.0, lo_open=True, hi=100.0),
        pads=b.number("pads", lo=1, hi=100, integer=True),
        static_friction=b.number("static_friction", lo=0.0, hi=5.0),
        kinetic_friction=b.number("kinetic_friction", lo=0.0, hi=5.0),
        clamp_force_n=b.number("clamp_force_n", lo=0.0, hi=1e10))
    b.reject_unknown()
    if spec.kinetic_friction > spec.static_friction:
        raise b.err("kinetic_friction", f"{spec.kinetic_friction:g} exceeds static_friction "
                                        f"({spec.static_friction:g}); allowed range [0, static_friction]")
    return spec


def parse_driveline(node: Node) -> DrivelineSpec:
    """Validate the ``driveline:`` mapping and return a :class:`DrivelineSpec`.

    Raises
    ------
    ConfigError
        One line naming the key (dotted path) and the allowed range or values.
    """
    spec = DrivelineSpec(
        rotor_inertia_kg_m2=node.number("rotor_inertia_kg_m2", lo=0.0, hi=1e12),
        shaft_inertia_kg_m2=node.number("shaft_inertia_kg_m2", lo=0.0, hi=1e12),
        aero=_parse_aero(node.child("aero")), rating=_parse_rating(node.child("rating")),
        generator=_parse_generator(node.child("generator")), pitch=_parse_pitch(node.child("pitch")),
        brake=_parse_brake(node.child("brake")))
    node.reject_unknown()
    if spec.inertia_kg_m2 <= 0.0:
        raise node.err("shaft_inertia_kg_m2", "rotor_inertia_kg_m2 + shaft_inertia_kg_m2 must be > 0")
    _check_speeds(node, spec)
    return spec


def _check_speeds(node: Node, spec: DrivelineSpec):
    """Rated wind < cut-out wind; the generator lookup needs cut-in < region-2 start < region-2 end < rated speed."""
    g, r = spec.generator, spec.rating
    if not r.cut_out_wind_m_s > r.rated_wind_m_s:
        where_r = f"{node.source}{node.path + '.' if node.path else ''}rating"
        raise ConfigError(f"{where_r}.cut_out_wind_m_s: {r.cut_out_wind_m_s:g} m/s is not above rated_wind_m_s "
                          f"({r.rated_wind_m_s:g} m/s); allowed range ({r.rated_wind_m_s:g}, 200] m/s")
    rated_rpm = spec.rated_speed_rad_s * 30.0 / math.pi
    where = f"{node.source}{node.path + '.' if node.path else ''}generator"
    if not spec.rating.cut_in_speed_rpm < g.region2_start_rpm:
        raise ConfigError(f"{where}.region2_start_rpm: {g.region2_start_rpm:g} must be "
                          f"greater than rating.cut_in_speed_rpm ({spec.rating.cut_in_speed_rpm:g})")
    if not g.region2_start_rpm < g.region2_end_rpm < rated_rpm:
        raise ConfigError(f"{where}.region2_end_rpm: {g.region2_end_rpm:g} is outside the "
                          f"allowed range ({g.region2_start_rpm:g}, {rated_rpm:.4g}) (region2_start_rpm, rated "
                          f"speed = optimal_tsr rated_wind_m_s / radius_m)")
