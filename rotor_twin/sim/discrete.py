"""Exact discretisation of a shaft model on a uniform speed grid.

Over one step of length dt the speed is held (zero-order hold) and each excitation source's phase
advances exactly: with x = [q, q'] and u = [u_1, ..., u_S], u_s = F_s(Omega) [cos phi_s, sin phi_s],
phi_s = p_s theta + xi_s,

    d/dt [x; u] = [[A(Omega), B(Omega)], [0, blockdiag(p_1 Omega J, ..., p_S Omega J)]] [x; u],
    J = [[0, -1], [1, 0]],

so ``expm`` of that augmented matrix times dt gives x_{k+1} = Phi x_k + Gamma u_k exactly for a
constant speed over the step: no stability limit from the stiff bearing modes and no phase error
from the 200x excitation, for every order at once (each source's rotation is its own 2 x 2 block;
Gamma has 2 S columns).  Phi and Gamma are tabulated at grid speeds 0, h, 2h, ... and
interpolated linearly in speed; the bearing-force output maps [Yq | Yv] are tabulated alongside
so that one matrix-vector product per grid point gives both the next state and the outputs.
The model enters only through its first-order form (:meth:`ReducedModel.state_space`), so the
complex-mode model, whose state matrix is block diagonal, is discretised the same way; its
one-step map stays block diagonal (``expm`` of a block-diagonal matrix), which the kernel uses.

The tables are stored column-major, ``Wc[g, col, row]`` (the kernel accumulates whole columns);
``W`` is the (grid, row, column) view of the same memory.
Omega' G q (angular acceleration) is left out of the discrete step: it is ~1e-5 of the stiffness
terms in this application (measured against the solve_ivp reference, which keeps it).
"""
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from ..reduction import ReducedModel
from ..units import RPM_TO_RAD_S

__all__ = ["DiscreteShaft", "discretize", "default_grid_step", "without_elastic", "GRID_STEP_RPM",
           "TABLE_BUDGET_BYTES"]

J = np.array([[0.0, -1.0], [1.0, 0.0]])

GRID_STEP_RPM = 0.25
"""Default (finest) step of the speed grid [rpm]; coarsened only to whole multiples of it, to keep the
tables within :data:`TABLE_BUDGET_BYTES`."""

TABLE_BUDGET_BYTES = 64e6
"""Memory the default grid step keeps the tables within [bytes]."""


@dataclass(frozen=True)
class DiscreteShaft:
    """Discrete-time tables of a shaft model.

    Attributes
    ----------
    dt_s : float
        Step length [s].
    grid_start_rad_s, grid_step_rad_s : float
        Grid speeds are ``grid_start + j * grid_step`` for j in range(n_grid) [rad/s].
    Wc : ndarray, shape (n_grid, N + 2 S, N + m), C-contiguous
        Column-major tables (S excitation sources); ``W`` (property) is the (n_grid, N + m, N + 2 S)
        view: rows 0..N-1 are
        [Phi | Gamma]; rows N..N+m-1 the outputs of x_k and u_k: [C | D] (total bearing forces,
        [Yq | Yv | 0 0] for a second-order model) and, with ``elastic``, [Ce | De] (the elastic
        part alone, [Yq | 0 | 0 0]).
    n : int
        Half the state size N = 2 n (the coordinates q of a second-order model).
    m : int
        Output rows: 2 per bearing (fx, fy), doubled with ``elastic``.
    """

    dt_s: float
    grid_start_rad_s: float
    grid_step_rad_s: float
    Wc: np.ndarray
    n: int
    m: int
    model: ReducedModel
    elastic: bool = False
    band: tuple | None = None

    @property
    def W(self):
        """Tables as (n_grid, rows, columns): a transposed view of ``Wc`` (no copy)."""
        return self.Wc.transpose(0, 2, 1)

    @property
    def n_state(self):
        return 2 * self.n

    @property
    def n_grid(self):
        return self.Wc.shape[0]

    @property
    def n_inputs(self):
        """Input columns 2 S (two per excitation source)."""
        return self.Wc.shape[1] - 2 * self.n

    @property
    def nbytes(self):
        return self.Wc.nbytes


def default_grid_step(n_state, n_rows, speed_span_rad_s, budget_bytes=TABLE_BUDGET_BYTES, finest_rpm=GRID_STEP_RPM,
                      n_inputs=2):
    """Grid step [rad/s]: :data:`GRID_STEP_RPM`, coarsened (to multiples of it) to keep the tables within budget.

    The coarsening divides the number of intervals; the two end points stay, so a coarsened grid
    may pass the budget by up to two points' tables (a very large model, 800+ states).

    Parameters
    ----------
    n_state : int
        State size N (the tables have N + ``n_inputs`` columns, 2 per excitation source).
    n_rows : int
        Table rows N + m: the state and the m output rows (2 per bearing, doubled with the elastic
        part: 16 for 4 bearings with ``elastic``).
    speed_span_rad_s : float
        Speed range the grid covers [rad/s].
    """
    per_point = 8.0 * n_rows * (n_state + n_inputs)
    h = finest_rpm * RPM_TO_RAD_S
    points = speed_span_rad_s / h + 2
    if points * per_point > budget_bytes:
        h *= np.ceil(points * per_point / budget_bytes)
    return float(h)


def _augmented(model: ReducedModel, omega):
    ss = model.state_space(omega)
    A, B = ss.A, ss.B
    n2 = A.shape[0]
    ni = B.shape[1]
    aug = np.zeros((n2 + ni, n2 + ni))
    aug[:n2, :n2] = A
    aug[:n2, n2:] = B
    for s, e in enumerate(model.excitation):
        c = n2 + 2 * s
        aug[c:c + 2, c:c + 2] = e.pole_multiple * omega * J
    return aug


def discretize(model: ReducedModel, dt_s, max_speed_rad_s, min_speed_rad_s=0.0, grid_step_rad_s=None,
               batch=16, elastic=False) -> DiscreteShaft:
    """Tabulate the exact one-step maps of ``model`` for speeds in [min, max] [rad/s].

    The grid starts at a multiple of its step at or below ``min_speed_rad_s`` (so bearing-table
    speeds that are multiples of the step, like 1, 2.5, 5, 10 rpm with the default
    :data:`GRID_STEP_RPM` = 0.25 rpm, are grid points) and ends at or above ``max_speed_rad_s``.
    ``grid_step_rad_s`` None: :func:`default_grid_step`.
    """
    if not dt_s > 0:
        raise ValueError("dt_s must be positive")
    n2 = model.n_states
    if n2 % 2:
        raise ValueError(f"{model.method}: the state size must be even, got {n2}")
    nb2 = model.n_outputs
    m = 2 * nb2 if elastic else nb2
    lo = max(float(min_speed_rad_s), 0.0)
    hi = max(float(max_speed_rad_s), lo)
    ni = 2 * model.n_sources
    h = grid_step_rad_s or default_grid_step(n2, n2 + m, hi - lo, n_inputs=ni)
    j0 = int(np.floor(lo / h + 1e-9))
    j1 = max(int(np.ceil(hi / h - 1e-9)), j0 + 1)
    speeds = h * np.arange(j0, j1 + 1)
    W = np.zeros((len(speeds), n2 + m, n2 + ni))
    for s0 in range(0, len(speeds), batch):
        chunk = speeds[s0:s0 + batch]
        E = sla.expm(np.stack([_augmented(model, w) for w in chunk]) * dt_s)
        W[s0:s0 + len(chunk), :n2, :] = E[:, :n2, :]
        for k, w in enumerate(chunk):
            ss = model.state_space(w)
            W[s0 + k, n2:n2 + nb2, :n2] = ss.C
            W[s0 + k, n2:n2 + nb2, n2:] = ss.D
            if elastic:
                W[s0 + k, n2 + nb2:, :n2] = ss.Ce
                W[s0 + k, n2 + nb2:, n2:] = ss.De
    band = model.state_blocks
    if band is not None:                  # exact zeros outside the blocks (expm rounding)
        mask = np.zeros((n2, n2), dtype=bool)
        for a, d in band:
            mask[a:a + d, a:a + d] = True
        W[:, :n2, :n2] *= mask
    Wc = np.ascontiguousarray(W.transpose(0, 2, 1))
    return DiscreteShaft(dt_s=float(dt_s), grid_start_rad_s=float(speeds[0]), grid_step_rad_s=float(h), Wc=Wc,
                         n=n2 // 2, m=m, model=model, elastic=bool(elastic),
                         band=None if band is None else tuple(tuple(b) for b in band))


def without_elastic(disc: DiscreteShaft) -> DiscreteShaft:
    """The same tables without the elastic-part output rows (a copy of the first N + m/2 rows)."""
    if not disc.elastic:
        return disc
    m = disc.m // 2
    Wc = np.ascontiguousarray(disc.Wc[:, :, :disc.n_state + m])
    return replace(disc, Wc=Wc, m=m, elastic=False)
