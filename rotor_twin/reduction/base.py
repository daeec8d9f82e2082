"""The one interface every shaft model offers: the linear system at a speed, as a speed table.

The four second-order methods (lumped mass, static eigenmodes, speed-dependent eigenmodes,
Craig-Bampton) give a second-order system in their own coordinates q (n of them)::

    M q'' + (C(Omega) + Omega G(Omega)) q' + (K(Omega) + Omega' G(Omega)) q = F(Omega) u,
    u = [u_1, ..., u_S],  u_s = F_s(Omega) [cos(p_s theta + xi_s), sin(p_s theta + xi_s)]
    bearing forces = Yq(Omega) q + Yv(Omega) q'          (rows: b1 fx, b1 fy, b2 fx, ...)

with one pair of inputs per excitation source s (:attr:`ReducedModel.excitation`, in model-file
order; F has 2 S columns), where C, K, G, F, Yq, Yv are tabulated at speeds ``speeds_rad_s`` and
interpolated linearly in speed, held constant outside the table (paper eq. (30)).  For the lumped-mass and Craig-Bampton
models the table speeds are the bearing-table speeds, where linear interpolation is exact (the
bearing coefficients are themselves linear in between); for the static-eigenmode model the table
has one speed (the nominal one); for the SDE model it holds the reference speeds.  The integrator
and the ROS node never ask which method they hold.

Every model also offers the first-order form (:meth:`ReducedModel.state_space`), which is what the
integrator, the harmonic solve and the reference solver use::

    x' = A(Omega) x + B(Omega) u,   bearing forces = C(Omega) x + D(Omega) u,   elastic part = Ce x + De u

For the second-order methods x = [q, q'], C = [Yq, Yv], Ce = [Yq, 0] and D = De = 0.  The
complex-mode model (``cm``) exists only in this form: its states are real modal coordinates of
speed-dependent state-space modes, and D carries the quasi-static residual of the truncated ones.
"""
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..config import ExcitationSpec

__all__ = ["ReducedModel", "SystemAtSpeed", "StateSpace", "interp_weights", "project"]


@dataclass(frozen=True, kw_only=True)
class SystemAtSpeed:
    """The reduced system at one speed (see module docstring for the equation).

    Built by name only (K and G have the same shape, so a swap by position would pass silently);
    the fields follow :class:`ReducedModel`'s order.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    G: np.ndarray
    F: np.ndarray
    Yq: np.ndarray
    Yv: np.ndarray


@dataclass(frozen=True)
class StateSpace:
    """The first-order system at one speed (see module docstring).

    Attributes
    ----------
    A : (N, N), B : (N, 2 S)
        State and input matrices; u = [u_1 .. u_S], u_s = F_s [cos(p_s theta + xi_s), sin(...)] [N].
    C, D : (m, N), (m, 2 S)
        Total bearing forces [N].
    Ce, De : (m, N), (m, 2 S)
        Their elastic part (bearing stiffness times displacement) [N].
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Ce: np.ndarray
    De: np.ndarray


def project(rotor, omega_rad_s, R, L):
    """The physical model at one speed on a basis: L^T (B, K, G) R, L^T F and the bearing maps times R.

    Eigenmode reductions use left and right vectors (paper eqs. (14)-(18)); a Galerkin projection
    (lumped mass with R = L = I, Craig-Bampton with R = L = T) uses one basis for both.
    """
    yq, yv = rotor.bearing_output_maps(omega_rad_s)
    return (L.T @ rotor.damping(omega_rad_s) @ R, L.T @ rotor.stiffness(omega_rad_s) @ R, L.T @ rotor.G @ R,
            L.T @ rotor.force_map, yq @ R, yv @ R)


def interp_weights(speeds, omega):
    """(i, t): omega lies between speeds[i] and speeds[i+1] at fraction t; clamped outside."""
    k = len(speeds)
    if k == 1 or omega <= speeds[0]:
        return 0, 0.0
    if omega >= speeds[-1]:
        return k - 2, 1.0
    i = int(np.searchsorted(speeds, omega, side="right")) - 1
    return i, float((omega - speeds[i]) / (speeds[i + 1] - speeds[i]))


@dataclass(frozen=True)
class ReducedModel:
    """A shaft model in reduced (or physical) coordinates, tabulated over speed.

    Attributes
    ----------
    method : str
        One of :data:`rotor_twin.reduction.METHODS`.
    speeds_rad_s : ndarray, shape (k,)
        Table speeds [rad/s].
    M : ndarray, shape (n, n)
        Constant mass matrix (identity for the eigenmode methods, whose modes are bi-orthonormal).
    C, K, G : ndarray, shape (k, n, n)
        Damping without gyroscopics, stiffness, gyroscopic matrix per unit speed.
    F : ndarray, shape (k, n, 2 S)
        Input map of a unit force (F_x, F_y) of each source at its node (columns 2 s, 2 s + 1).
    Yq, Yv : ndarray, shape (k, 2 n_bearings, n)
        Bearing-force output maps [N per unit q, N per unit q'].
    dof_count : int
        DOF as the paper counts them (4 x elements for lumped mass, modes otherwise).
    excitation : tuple of ExcitationSpec
        The S sources, in input order.
    """

    method: str
    speeds_rad_s: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    G: np.ndarray
    F: np.ndarray
    Yq: np.ndarray
    Yv: np.ndarray
    excitation: ExcitationSpec
    bearing_labels: tuple
    bearing_z_m: tuple
    dof_labels: tuple
    dof_count: int
    info: dict = field(default_factory=dict, compare=False)

    @classmethod
    def from_rotor(cls, rotor, **fields):
        """A model of ``rotor`` (a RotorModel): its excitation and bearings filled in; see :meth:`build`."""
        return cls.build(excitation=rotor.spec.excitation, bearings=[(b.name, b.z_m) for b in rotor.bearings],
                         **fields)

    @classmethod
    def build(cls, *, method, excitation, bearings, dof_labels, dof_count=None, info=None, **tables):
        """A model from its tables, by name, with the bearing labels and positions derived once.

        Parameters
        ----------
        method : str
            One of :data:`rotor_twin.reduction.METHODS`.
        excitation : tuple of ExcitationSpec
            The sources, one pair of input columns each.
        bearings : sequence of (str, float)
            (name, z [m]) of each bearing in output order; the output rows are labelled
            ``name.fx``, ``name.fy``.
        dof_labels : sequence of str
            One label per coordinate (per first-order state for ``cm``).
        dof_count : int, optional
            DOF as the paper counts them (default: the number of labels).
        info : dict, optional
        **tables
            ``speeds_rad_s``, ``M``, ``C``, ``K``, ``G``, ``F``, ``Yq``, ``Yv`` (and a subclass's
            own fields).
        """
        labels = tuple(dof_labels)
        return cls(method=method, excitation=tuple(excitation),
                   bearing_labels=tuple(f"{name}.{a}" for name, _ in bearings for a in ("fx", "fy")),
                   bearing_z_m=tuple(float(z) for _, z in bearings), dof_labels=labels,
                   dof_count=len(labels) if dof_count is None else int(dof_count), info={} if info is None else info,
                   **tables)

    @property
    def n(self):
        """Number of coordinates q."""
        return self.M.shape[0]

    @property
    def n_outputs(self):
        return self.Yq.shape[1]

    @property
    def n_sources(self):
        """Number of excitation sources S (the model has 2 S inputs)."""
        return len(self.excitation)

    @property
    def pole_multiples(self):
        """Order p_s of each source, shape (S,)."""
        return np.array([e.pole_multiple for e in self.excitation], dtype=float)

    @property
    def n_states(self):
        """First-order states (2 n for the second-order methods)."""
        return 2 * self.n

    @property
    def state_blocks(self):
        """Block structure of A: None (dense) or ((start, size), ...) of a block-diagonal A."""
        return None

    def at(self, omega_rad_s) -> SystemAtSpeed:
        """The system at shaft speed ``omega_rad_s`` [rad/s], by linear interpolation of the table."""
        i, t = interp_weights(self.speeds_rad_s, float(omega_rad_s))

        def lerp(a):
            if a.shape[0] == 1:
                return a[0]
            return a[i] if t == 0.0 else (1.0 - t) * a[i] + t * a[i + 1]

        return SystemAtSpeed(M=self.M, C=lerp(self.C), K=lerp(self.K), G=lerp(self.G), F=lerp(self.F),
                             Yq=lerp(self.Yq), Yv=lerp(self.Yv))

    @cached_property
    def M_inv(self):
        """Inverse of the (constant) mass matrix, computed once."""
        return np.linalg.inv(self.M)

    def excitation_amplitude(self, omega_rad_s):
        """F_s(Omega) of each source [N], shape omega's + (S,) (one ufunc per source)."""
        return np.stack([e.amplitude_at(omega_rad_s) for e in self.excitation], axis=-1)

    def first_order(self, omega_rad_s, omega_dot_rad_s2=0.0):
        """State-space matrices (A, B) of x = [q, q'] at a speed: x' = A x + B u, shapes (2n, 2n), (2n, 2 S)."""
        s = self.at(omega_rad_s)
        n = self.n
        Minv = self.M_inv
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv @ (s.K + omega_dot_rad_s2 * s.G)
        A[n:, n:] = -Minv @ (s.C + omega_rad_s * s.G)
        B = np.zeros((2 * n, s.F.shape[1]))
        B[n:] = Minv @ s.F
        return A, B

    def state_space(self, omega_rad_s) -> StateSpace:
        """The first-order system (A, B, C, D, Ce, De) at a speed [rad/s] (Omega' G left out)."""
        A, B = self.first_order(omega_rad_s)
        s = self.at(omega_rad_s)
        z = np.zeros_like(s.Yq)
        d = np.zeros((s.Yq.shape[0], s.F.shape[1]))
        return StateSpace(A, B, np.hstack([s.Yq, s.Yv]), d, np.hstack([s.Yq, z]), d.copy())
