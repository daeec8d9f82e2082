"""The lumped-mass rotor model: global M, K(Omega), B(Omega), G and the excitation (paper section 2.1).

Equation of motion (paper eq. (2)), n = 4 (elements + 1) physical DOFs ordered node by node as
``[x, y, theta, phi]`` (see :mod:`rotor_twin.model.elements` for signs)::

    M q'' + (B(Omega) + Omega G) q' + (K(Omega) + Omega' G) q = F_u [cos(p theta + xi), sin(p theta + xi)] F(Omega)

with ``K(Omega) = K_shaft + K_bearings(Omega)``, ``B(Omega) = alpha M + beta K_shaft +
(beta K_bearings + D_bearings)(Omega)`` (the ``beta K_bearings`` part only when
``beta_on_bearings``), ``F_u`` the (n, 2) map of a unit force (F_x, F_y) at the forced node and
theta the shaft angle.  Gravity is not in the dynamic model (it is linearised about the static
equilibrium); it only sets the short-bearing loads.

Bearing force output: the force the shaft exerts on bearing b (equal and opposite to the support
force on the shaft), ``f_b = K_b q_b + (D_b + beta K_b) q_b'`` for its x and y DOFs.
"""
from dataclasses import dataclass, field

import numpy as np

from ..config import ConfigError, ModelSpec
from .bearings import bearing_coefficients
from .elements import beam_stiffness, consistent_mass, disk_gyroscopic, disk_mass, lumped_mass, section_properties

__all__ = ["RotorModel", "build_rotor", "node_positions", "static_bearing_loads"]

DOF_NAMES = ("x", "y", "theta", "phi")


def node_positions(length_m, n_elements, features_m):
    """Uniform node grid with the nearest node moved onto each feature position (disk, bearing, force).

    Raises ConfigError when two features would share one node (too few elements to resolve them).
    """
    z = np.linspace(0.0, length_m, n_elements + 1)
    owner = {}
    for zf in sorted(set(float(f) for f in features_m)):
        i = int(np.argmin(np.abs(z - zf)))
        if i in owner and abs(owner[i] - zf) > 1e-9:
            raise ConfigError(f"shaft.n_elements: {n_elements} elements cannot place features at z = {owner[i]:g} m "
                              f"and z = {zf:g} m on separate nodes; use more elements")
        owner[i] = zf
        z[i] = zf
    if np.any(np.diff(z) <= 0):
        raise ConfigError(f"shaft.n_elements: {n_elements} elements are too few for the feature positions")
    return z


@dataclass(frozen=True)
class RotorModel:
    """Assembled lumped-mass model (arrays are read-only by convention; build with :func:`build_rotor`).

    Attributes
    ----------
    z_m : ndarray, shape (N+1,)
        Node positions [m].
    M, K_shaft, G : ndarray, shape (n, n)
        Mass [kg, kg m^2], shaft stiffness (no bearings), gyroscopic matrix per unit speed.
    force_map : ndarray, shape (n, 2 S)
        Generalised force of a unit (F_x, F_y) of each of the S excitation sources at its node
        (columns 2 s, 2 s + 1 for source s).
    forced_nodes : tuple of int
        Node of each source; ``forced_node`` is the first's.
    bearing_nodes : tuple of int
        Node index of each bearing, in z order.
    bearings : tuple of BearingCoefficients
    """

    spec: ModelSpec
    z_m: np.ndarray
    M: np.ndarray
    K_shaft: np.ndarray
    G: np.ndarray
    force_map: np.ndarray
    forced_node: int
    bearing_nodes: tuple
    bearings: tuple
    static_loads_n: tuple = field(default=())
    forced_nodes: tuple = field(default=())

    @property
    def n_dof(self):
        """Number of physical DOFs, 4 (elements + 1)."""
        return self.M.shape[0]

    @property
    def n_elements(self):
        return len(self.z_m) - 1

    @property
    def alpha(self):
        return self.spec.damping.alpha_1_s

    @property
    def beta(self):
        return self.spec.damping.beta_s

    def dof(self, node, name):
        """Global index of DOF ``name`` ('x', 'y', 'theta', 'phi') at ``node``."""
        return 4 * node + DOF_NAMES.index(name)

    def speed_knots_rad_s(self):
        """Speeds [rad/s] where some bearing table has a row: K(Omega), B(Omega) are linear in between."""
        return np.unique(np.concatenate([b.speeds_rad_s for b in self.bearings]))

    def bearing_matrices(self, omega_rad_s):
        """Global bearing stiffness and damping (including tilt terms) at a speed, each (n, n)."""
        n = self.n_dof
        kb = np.zeros((n, n))
        db = np.zeros((n, n))
        for node, b in zip(self.bearing_nodes, self.bearings):
            k, d = b.at(omega_rad_s)
            i = slice(4 * node, 4 * node + 2)
            kb[i, i] += k
            db[i, i] += d
            for j in (2, 3):
                kb[4 * node + j, 4 * node + j] += b.tilt_stiffness_n_m_rad
                db[4 * node + j, 4 * node + j] += b.tilt_damping_n_m_s_rad
        return kb, db

    def stiffness(self, omega_rad_s):
        """K(Omega) = K_shaft + K_bearings(Omega), (n, n)."""
        return self.K_shaft + self.bearing_matrices(omega_rad_s)[0]

    def damping(self, omega_rad_s):
        """B(Omega) = alpha M + beta K_shaft + beta' K_bearings + D_bearings (paper eq. (9)), (n, n)."""
        kb, db = self.bearing_matrices(omega_rad_s)
        beta_b = self.beta if self.spec.damping.beta_on_bearings else 0.0
        return self.alpha * self.M + self.beta * self.K_shaft + beta_b * kb + db

    def bearing_output_maps(self, omega_rad_s):
        """Maps from (q, q') to bearing forces [N], each (2 n_bearings, n): rows (b1 x, b1 y, b2 x, ...)."""
        n = self.n_dof
        nb = len(self.bearings)
        yq = np.zeros((2 * nb, n))
        yv = np.zeros((2 * nb, n))
        beta_b = self.beta if self.spec.damping.beta_on_bearings else 0.0
        for r, (node, b) in enumerate(zip(self.bearing_nodes, self.bearings)):
            k, d = b.at(omega_rad_s)
            cols = slice(4 * node, 4 * node + 2)
            yq[2 * r:2 * r + 2, cols] = k
            yv[2 * r:2 * r + 2, cols] = d + beta_b * k
        return yq, yv

    def bearing_labels(self):
        """Row labels of the bearing-force output, e.g. 'bearing_2.fx'."""
        return [f"{b.name}.{a}" for b in self.bearings for a in ("fx", "fy")]

    def excitation_amplitude(self, omega_rad_s):
        """Force amplitude of each source F_s(Omega) [N], shape omega's + (S,)."""
        return np.stack([e.amplitude_at(omega_rad_s) for e in self.spec.excitation], axis=-1)


def _assemble(spec: ModelSpec, z):
    sh = spec.shaft
    n_nodes = len(z)
    n = 4 * n_nodes
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    G = np.zeros((n, n))
    rho = sh.material.density_kg_m3
    E = sh.material.youngs_modulus_pa
    for e in range(n_nodes - 1):
        l = z[e + 1] - z[e]
        zs = z[e + 1] if sh.section_sampling == "right_end" else 0.5 * (z[e] + z[e + 1])
        area, inertia, r2 = section_properties(sh.outer_diameter_m(zs), sh.inner_diameter_m(zs))
        idx = slice(4 * e, 4 * e + 8)
        K[idx, idx] += beam_stiffness(E * inertia, l)
        if sh.mass_matrix == "lumped":
            M[idx, idx] += lumped_mass(rho * area * l, r2, l)
        else:
            M[idx, idx] += consistent_mass(rho * area, rho * inertia, l)
    for d in spec.disks:
        i = int(np.argmin(np.abs(z - d.z_m)))
        s = slice(4 * i, 4 * i + 4)
        M[s, s] += disk_mass(d.mass_kg, d.id_kg_m2)
        G[s, s] += disk_gyroscopic(d.ip_kg_m2)
    return M, K, G


def static_bearing_loads(spec: ModelSpec, z, M, K_shaft, bearing_nodes, tilt_k):
    """Vertical static reaction [N] at each bearing for the shaft on rigid supports under gravity.

    Solves the yz-plane statics with the bearings' vertical DOFs held (and their tilt springs),
    returning the upward support force at each bearing (= the bearing's static load W).
    """
    n = M.shape[0]
    plane = np.sort(np.concatenate([np.arange(1, n, 4), np.arange(2, n, 4)]))   # y and theta DOFs
    ydof = np.zeros(n)
    ydof[1::4] = 1.0
    f = -spec.gravity_m_s2 * (M @ ydof)
    Kp = K_shaft.copy()
    for node, kt in zip(bearing_nodes, tilt_k):
        Kp[4 * node + 2, 4 * node + 2] += kt
    held = [4 * node + 1 for node in bearing_nodes]
    free = np.array([i for i in plane if i not in held])
    u = np.zeros(n)
    try:
        u[free] = np.linalg.solve(Kp[np.ix_(free, free)], f[free])
    except np.linalg.LinAlgError:
        raise ConfigError("bearings: the shaft is not statically supported (singular static solve); "
                          "short bearings need at least two bearings or a tilt stiffness") from None
    reaction = Kp @ u - f
    return tuple(float(reaction[i]) for i in held)


def build_rotor(spec: ModelSpec, n_elements=None) -> RotorModel:
    """Assemble the lumped-mass model of a model spec (optionally with another element count)."""
    if n_elements is not None and n_elements != spec.shaft.n_elements:
        from dataclasses import replace
        spec = replace(spec, shaft=replace(spec.shaft, n_elements=int(n_elements)))
    feats = [d.z_m for d in spec.disks] + [b.z_m for b in spec.bearings] + [e.z_m for e in spec.excitation]
    z = node_positions(spec.shaft.length_m, spec.shaft.n_elements, feats)
    M, K, G = _assemble(spec, z)
    bnodes = tuple(int(np.argmin(np.abs(z - b.z_m))) for b in spec.bearings)
    loads = ()
    if any(b.model == "short_bearing" for b in spec.bearings):
        loads = static_bearing_loads(spec, z, M, K, bnodes, [b.tilt_stiffness_n_m_rad for b in spec.bearings])
    bearings = tuple(bearing_coefficients(b, loads[i] if loads else None) for i, b in enumerate(spec.bearings))
    fnodes = tuple(int(np.argmin(np.abs(z - e.z_m))) for e in spec.excitation)
    fmap = np.zeros((4 * len(z), 2 * len(fnodes)))
    for s, fnode in enumerate(fnodes):
        fmap[4 * fnode, 2 * s] = 1.0
        fmap[4 * fnode + 1, 2 * s + 1] = 1.0
    return RotorModel(spec=spec, z_m=z, M=M, K_shaft=K, G=G, force_map=fmap, forced_node=fnodes[0],
                      bearing_nodes=bnodes, bearings=bearings, static_loads_n=loads, forced_nodes=fnodes)

