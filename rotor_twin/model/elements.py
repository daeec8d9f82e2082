"""Local matrices of one shaft element and one rigid disk (paper section 2.1).

Degrees of freedom and signs (used everywhere in rotor_twin)
-------------------------------------------------------------
Each node carries four DOFs ``[x, y, theta, phi]``: ``x`` horizontal [m], ``y`` vertical, up
[m], ``theta`` rotation about the x axis [rad], ``phi`` rotation about the y axis [rad], right-handed
with the shaft axis z pointing from the rotor end (z = 0) to the rear.  Small slopes are
``dx/dz = phi`` and ``dy/dz = -theta``.  An element couples nodes i and i+1 in the order
``[x_i, y_i, theta_i, phi_i, x_i+1, y_i+1, theta_i+1, phi_i+1]``.  The shaft spins with speed
Omega about +z.
"""
import numpy as np

__all__ = ["section_properties", "beam_stiffness", "lumped_mass", "consistent_mass", "disk_mass", "disk_gyroscopic"]

# Map of the planar (w, slope) Hermite element onto the 8 element DOFs: the xz plane uses
# (x, phi) = (w, w'), the yz plane uses (y, -theta) = (w, w').
_XZ = np.array([0, 3, 4, 7])
_YZ = np.array([1, 2, 5, 6])
_YZ_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


def section_properties(outer_diameter_m, inner_diameter_m):
    """Area [m^2], second moment of area [m^4] and (ro^2 + ri^2) [m^2] of a tube section."""
    ro = 0.5 * np.asarray(outer_diameter_m, dtype=float)
    ri = 0.5 * np.asarray(inner_diameter_m, dtype=float)
    area = np.pi * (ro**2 - ri**2)
    inertia = 0.25 * np.pi * (ro**4 - ri**4)
    return area, inertia, ro**2 + ri**2


def _planar_to_element(k4):
    """Place a 4x4 planar (w, w') matrix into both bending planes of the 8x8 element matrix."""
    k = np.zeros((8, 8))
    k[np.ix_(_XZ, _XZ)] = k4
    k[np.ix_(_YZ, _YZ)] = _YZ_SIGN[:, None] * k4 * _YZ_SIGN[None, :]
    return k


def beam_stiffness(ei_n_m2, length_m):
    """Euler-Bernoulli element stiffness (paper eq. (6)), 8x8 [N/m, N, N m/rad].

    Parameters
    ----------
    ei_n_m2 : float
        Bending rigidity E I [N m^2].
    length_m : float
        Element length l [m].
    """
    l = length_m
    k4 = (2.0 * ei_n_m2 / l**3) * np.array([
        [6.0, 3.0 * l, -6.0, 3.0 * l],
        [3.0 * l, 2.0 * l * l, -3.0 * l, l * l],
        [-6.0, -3.0 * l, 6.0, -3.0 * l],
        [3.0 * l, l * l, -3.0 * l, 2.0 * l * l],
    ])
    return _planar_to_element(k4)


def lumped_mass(mass_kg, r2_m2, length_m):
    """Lumped element mass (paper eq. (3)): half the mass and diametral inertia at each node, 8x8.

    ``I_d`` of each half element is taken about the half element's own centre of mass:
    ``I_d = (m/2) ((ro^2 + ri^2)/4 + (l/2)^2/12)``; the length term vanishes as elements shrink,
    so the choice only affects how fast the model converges, not what it converges to.

    Parameters
    ----------
    mass_kg : float
        Element mass m = rho A l [kg].
    r2_m2 : float
        ro^2 + ri^2 of the section [m^2].
    length_m : float
        Element length [m].
    """
    mh = 0.5 * mass_kg
    i_d = mh * (r2_m2 / 4.0 + (0.5 * length_m) ** 2 / 12.0)
    return np.diag([mh, mh, i_d, i_d, mh, mh, i_d, i_d])


def consistent_mass(rho_a_kg_m, rho_i_kg_m, length_m):
    """Consistent Euler-Bernoulli mass with consistent rotary inertia, 8x8.

    Parameters
    ----------
    rho_a_kg_m : float
        Mass per length rho A [kg/m].
    rho_i_kg_m : float
        Rotary inertia per length rho I [kg m].
    length_m : float
        Element length [m].
    """
    l = length_m
    mt = (rho_a_kg_m * l / 420.0) * np.array([
        [156.0, 22.0 * l, 54.0, -13.0 * l],
        [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
        [54.0, 13.0 * l, 156.0, -22.0 * l],
        [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l],
    ])
    mr = (rho_i_kg_m / (30.0 * l)) * np.array([
        [36.0, 3.0 * l, -36.0, 3.0 * l],
        [3.0 * l, 4.0 * l * l, -3.0 * l, -l * l],
        [-36.0, -3.0 * l, 36.0, -3.0 * l],
        [3.0 * l, -l * l, -3.0 * l, 4.0 * l * l],
    ])
    return _planar_to_element(mt + mr)


def disk_mass(mass_kg, id_kg_m2):
    """Rigid-disk mass matrix at one node (paper eq. (4)), 4x4."""
    return np.diag([mass_kg, mass_kg, id_kg_m2, id_kg_m2])


def disk_gyroscopic(ip_kg_m2):
    """Rigid-disk gyroscopic matrix per unit spin speed (paper eq. (5)), 4x4 [kg m^2].

    The disk's equations of motion contain ``Omega G qdot``: ``Id theta'' + Ip Omega phi' = M_x``
    and ``Id phi'' - Ip Omega theta' = M_y``, so forward whirl stiffens with speed.
    """
    g = np.zeros((4, 4))
    g[2, 3] = ip_kg_m2
    g[3, 2] = -ip_kg_m2
    return g
