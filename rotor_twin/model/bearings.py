"""Fluid-film bearing coefficients: speed tables and the short-bearing (Ocvirk) closed form.

Sign convention: the bearing acts on the shaft with ``f = -K [x, y] - D [xdot, ydot]``; the first
index of ``K[i, j]`` is the force direction, the second the displacement direction.
"""
from dataclasses import dataclass

import numpy as np

from ..config import BearingSpec, ConfigError, ShortBearingSpec
from ..units import RPM_TO_RAD_S

__all__ = ["BearingCoefficients", "ShortBearingPoint", "short_bearing_point", "solve_eccentricity",
           "bearing_coefficients"]


@dataclass(frozen=True)
class BearingCoefficients:
    """Speed table of a bearing's translational coefficients plus constant tilt terms.

    Attributes
    ----------
    speeds_rad_s : ndarray, shape (k,)
        Table speeds [rad/s], strictly increasing.
    stiffness_n_m : ndarray, shape (k, 2, 2)
        K at each table speed [N/m].
    damping_n_s_m : ndarray, shape (k, 2, 2)
        D at each table speed [N s/m].
    tilt_stiffness_n_m_rad, tilt_damping_n_m_s_rad : float
        About both x and y.
    """

    name: str
    z_m: float
    speeds_rad_s: np.ndarray
    stiffness_n_m: np.ndarray
    damping_n_s_m: np.ndarray
    tilt_stiffness_n_m_rad: float
    tilt_damping_n_m_s_rad: float

    def weights(self, omega_rad_s):
        """Linear-interpolation weights of each table row at a speed (clamped outside), shape (k,)."""
        s = self.speeds_rad_s
        w = np.zeros(len(s))
        if len(s) == 1 or omega_rad_s <= s[0]:
            w[0] = 1.0
        elif omega_rad_s >= s[-1]:
            w[-1] = 1.0
        else:
            i = int(np.searchsorted(s, omega_rad_s, side="right")) - 1
            t = (omega_rad_s - s[i]) / (s[i + 1] - s[i])
            w[i], w[i + 1] = 1.0 - t, t
        return w

    def at(self, omega_rad_s):
        """(K, D), each 2x2, at shaft speed ``omega_rad_s`` [rad/s]: linear in speed, constant outside."""
        w = self.weights(omega_rad_s)
        return np.tensordot(w, self.stiffness_n_m, 1), np.tensordot(w, self.damping_n_s_m, 1)


@dataclass(frozen=True)
class ShortBearingPoint:
    """Short-bearing operating point at one speed and load (Friswell et al. 2010, short-bearing theory)."""

    speed_rad_s: float
    load_n: float
    eccentricity_ratio: float
    sommerfeld_number: float          # S = (eta N L D / W) (R / c)^2, N in rev/s (Raimondi-Boyd form)
    min_film_thickness_m: float       # c (1 - eps)
    attitude_angle_rad: float         # tan(psi) = pi sqrt(1 - eps^2) / (4 eps)
    stiffness_n_m: np.ndarray         # (2, 2)
    damping_n_s_m: np.ndarray         # (2, 2)


def solve_eccentricity(ocvirk_number):
    """Eccentricity ratio of a short bearing from S_s = D Omega eta L^3 / (8 W c^2).

    Solves the short-bearing load equation (Friswell et al. 2010), a quartic in e = eps^2:
    e^4 - 4 e^3 + (6 - S_s^2 (16 - pi^2)) e^2 - (4 + pi^2 S_s^2) e + 1 = 0, for the root in (0, 1).
    """
    s2 = float(ocvirk_number) ** 2
    pi2 = np.pi**2

    def f(e):
        return e**4 - 4 * e**3 + (6 - s2 * (16 - pi2)) * e**2 - (4 + pi2 * s2) * e + 1

    # f(0) = 1 > 0 and f(1) = -pi^2 s2 - 16 s2 + pi^2 s2 = -16 s2 < 0: bisection is safe and exact.
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0:
            lo = mid
        else:
            hi = mid
    return float(np.sqrt(0.5 * (lo + hi)))


def short_bearing_point(spec: ShortBearingSpec, load_n, omega_rad_s) -> ShortBearingPoint:
    """Linearised coefficients of a plain short journal bearing (Ocvirk closed form).

    Coefficients follow Friswell et al., Dynamics of Rotating Machines (2010), short-bearing theory:
    ``K = (W/c) a(eps)``, ``D = (W/(c Omega)) b(eps)``, in axes (x horizontal, y vertical) with the
    shaft spinning about +z.  Checked against the book's worked example on p. 177.
    """
    if load_n <= 0 or omega_rad_s <= 0:
        raise ValueError("short bearing needs a positive load and speed")
    d = 2.0 * spec.radius_m
    c = spec.radial_clearance_m
    eta = spec.dynamic_viscosity_pa_s
    L = spec.length_m
    ss = d * omega_rad_s * eta * L**3 / (8.0 * load_n * c**2)
    e = solve_eccentricity(ss)
    e = min(max(e, 1e-9), 1.0 - 1e-12)
    pi, pi2 = np.pi, np.pi**2
    e2 = e * e
    h0 = 1.0 / (pi2 * (1 - e2) + 16 * e2) ** 1.5
    s = np.sqrt(1 - e2)
    a = h0 * np.array([
        [4 * (pi2 * (2 - e2) + 16 * e2), pi * (pi2 * (1 - e2) ** 2 - 16 * e2**2) / (e * s)],
        [-pi * (pi2 * (1 - e2) * (1 + 2 * e2) + 32 * e2 * (1 + e2)) / (e * s),
         4 * (pi2 * (1 + 2 * e2) + 32 * e2 * (1 + e2) / (1 - e2))],
    ])
    b_off = -8 * (pi2 * (1 + 2 * e2) - 16 * e2)
    b = h0 * np.array([
        [2 * pi * s * (pi2 * (1 + 2 * e2) - 16 * e2) / e, b_off],
        [b_off, 2 * pi * (pi2 * (1 - e2) ** 2 + 48 * e2) / (e * s)],
    ])
    n_rev_s = omega_rad_s / (2 * pi)
    sommerfeld = eta * n_rev_s * L * d / load_n * (spec.radius_m / c) ** 2
    return ShortBearingPoint(
        speed_rad_s=float(omega_rad_s), load_n=float(load_n), eccentricity_ratio=e, sommerfeld_number=sommerfeld,
        min_film_thickness_m=c * (1 - e), attitude_angle_rad=float(np.arctan2(pi * s, 4 * e)),
        stiffness_n_m=(load_n / c) * a, damping_n_s_m=(load_n / (c * omega_rad_s)) * b)


def bearing_coefficients(spec: BearingSpec, static_load_n=None) -> BearingCoefficients:
    """Build the coefficient table of one bearing from its spec.

    ``static_load_n`` is the bearing's share of the static load (for ``short_bearing`` without an
    explicit ``static_load_n``).
    """
    if spec.model == "table":
        t = spec.table
        speeds = np.asarray(t.speed_rpm) * RPM_TO_RAD_S
        k = np.stack([np.array([[a, b], [c, d]]) for a, b, c, d in zip(t.kxx, t.kxy, t.kyx, t.kyy)])
        dd = np.stack([np.array([[a, b], [c, d]]) for a, b, c, d in zip(t.dxx, t.dxy, t.dyx, t.dyy)])
    elif spec.model == "short_bearing":
        sb = spec.short
        load = sb.static_load_n if sb.static_load_n is not None else static_load_n
        # A load pointing up instead of down turns the bearing's frame by 180 degrees about z,
        # which leaves both 2x2 coefficient tensors unchanged (R = -I): only |W| matters.
        if load is None or not abs(load) > 0:
            raise ConfigError(f"bearings ({spec.name}): no static load for the short-bearing model; "
                              "give short_bearing.static_load_n")
        load = abs(load)
        speeds = np.asarray(sb.speeds_rpm) * RPM_TO_RAD_S
        pts = [short_bearing_point(sb, load, w) for w in speeds]
        k = np.stack([p.stiffness_n_m for p in pts])
        dd = np.stack([p.damping_n_s_m for p in pts])
    else:  # pragma: no cover - the loader rejects other models
        raise ConfigError(f"bearings ({spec.name}): unknown model {spec.model!r}")
    return BearingCoefficients(name=spec.name, z_m=spec.z_m, speeds_rad_s=speeds, stiffness_n_m=k,
                               damping_n_s_m=dd, tilt_stiffness_n_m_rad=spec.tilt_stiffness_n_m_rad,
                               tilt_damping_n_m_s_rad=spec.tilt_damping_n_m_s_rad)
