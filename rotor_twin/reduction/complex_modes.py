"""Speed-dependent complex (state-space) modes, ``cm``: the paper's future work (section 4, conclusions).

The SDE reduction projects on *undamped* modes, so the paper had to keep the bearing damping
light.  Here, at each table speed, the first-order eigenproblem of the full damped, gyroscopic
model is solved with left and right vectors (:mod:`rotor_twin.reduction._complex_modal`), the lowest
eigenvalues (by modulus, conjugate pairs whole) are kept and tracked across speeds, and the model
is the exact restriction of the full dynamics to their invariant subspace::

    z' = Lam(Omega) z + Bz(Omega) u,    x ~ P(Omega) z,    y = C P z + D(Omega) u

- Lam is block diagonal: one real 2 x 2 block per damped pair, and one small real block per
  cluster of roots that are conjugate partners at some speed (a pair that turns overdamped and
  back); the integrator costs O(N) per step for the state plus the output map.
- P is orthonormal in the energy metric diag(K_sym, M) and carried smoothly across speeds, so
  each block is expressed in coordinates whose length is the vibration energy; their one-step maps
  are contractive and stay so when blended between grid speeds.
- D is the quasi-static residual of the truncated modes, ``Yq K^-1 F + C P Lam^-1 Bz``: the
  static bearing force of the full model minus that of the kept modes.  With every mode kept it
  vanishes and the model equals the full one (eigenvalues and harmonic response).

Tables are linear in speed between table speeds and held outside, as for the other methods.  The
table speeds are the reference speeds plus 0 and 1.25 x the highest, refined where tracking is
weak (MAC), where the interpolated blocks miss the true eigenvalues at a midpoint, or where the
interpolated tables miss the midpoint's steady-state bearing forces at the excitation frequency.
``--dof N`` counts first-order states (a pair counts 2), so ``cm`` 40 has the state size of
``sde`` 20.
"""
import hashlib
from dataclasses import dataclass, field

import numpy as np

from ..config import ConfigError
from ..model import RotorModel
from ._complex_modal import continue_to, state_modes, track_clusters
from .base import ReducedModel, StateSpace, interp_weights

__all__ = ["ComplexModesModel", "cm_model", "CM_EIG_TOL", "CM_FORCE_TOL"]

CM_EIG_TOL = 1e-2       # refinement: interpolated eigenvalues within 1 % of the true ones at midpoints
CM_FORCE_TOL = 5e-3     # and interpolated steady-state bearing forces within 0.5 % of the exact ones
CM_FORCE_PASSES = 2     # refinement passes for the force criterion (each halves every failing interval)


@dataclass(frozen=True, kw_only=True)
class ComplexModesModel(ReducedModel):
    """A first-order model in modal coordinates (see module docstring); second-order fields are unused.

    Attributes
    ----------
    Lam : ndarray, shape (k, N, N)
        Block-diagonal state matrices at the table speeds [1/s].
    Bz : ndarray, shape (k, N, 2 S)
        Input maps (two columns per excitation source).
    Cz, Dz, Cez, Dez : ndarray, shapes (k, m, N), (k, m, 2 S)
        Total and elastic bearing-force maps and their residual feedthrough [N].
    blocks : tuple of (int, int)
        (start, size) of each diagonal block.
    """

    Lam: np.ndarray
    Bz: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    Cez: np.ndarray
    Dez: np.ndarray
    blocks: tuple
    eig_tables: object = field(default=None, compare=False, repr=False)

    @property
    def n(self):
        """Half the state size (the state is split as [first half, second half] by consumers)."""
        return self.Lam.shape[1] // 2

    @property
    def n_states(self):
        return self.Lam.shape[1]

    @property
    def n_outputs(self):
        return self.Cz.shape[1]

    @property
    def state_blocks(self):
        return self.blocks

    def at(self, omega_rad_s):
        raise TypeError("the cm model has no second-order form; use state_space()")

    def state_space(self, omega_rad_s) -> StateSpace:
        i, t = interp_weights(self.speeds_rad_s, float(omega_rad_s))

        def lerp(a):
            if a.shape[0] == 1:
                return a[0]
            return a[i] if t == 0.0 else (1.0 - t) * a[i] + t * a[i + 1]

        return StateSpace(lerp(self.Lam), lerp(self.Bz), lerp(self.Cz), lerp(self.Dz), lerp(self.Cez),
                          lerp(self.Dez))

    def first_order(self, omega_rad_s, omega_dot_rad_s2=0.0):
        s = self.state_space(omega_rad_s)
        return s.A, s.B


def default_speeds_rad_s(reference_speeds_rad_s):
    """Reference speeds plus 0 and 1.25 x the highest (the running range goes past the last row)."""
    ref = np.asarray(reference_speeds_rad_s, dtype=float)
    return np.unique(np.concatenate([[0.0], ref, [1.25 * ref.max()]]))


_CACHE = {}


def _solver(rotor: RotorModel):
    """``solve(omega) -> StateModes``, cached on the matrices themselves: the eigen-solves are
    shared by every state count of one rotor (a benchmark builds several)."""
    def solve(w):
        w = float(w)
        h = hashlib.sha1(np.float64(w).tobytes())
        for a in (rotor.M, rotor.stiffness(w), rotor.damping(w), rotor.G):
            h.update(np.ascontiguousarray(a).tobytes())
        key = h.hexdigest()
        if key not in _CACHE:
            if len(_CACHE) > 256:
                _CACHE.clear()
            _CACHE[key] = state_modes(rotor, w)
        return _CACHE[key]
    return solve


def _tables(rotor, w, P, Q, L):
    """(Lam, Bz, C, D, Ce, De) at speed ``w`` from a cluster basis (see module docstring)."""
    n = rotor.n_dof
    F = rotor.force_map
    b = np.zeros((2 * n, F.shape[1]))
    b[n:] = np.linalg.solve(rotor.M, F)
    Bs = Q @ b
    yq, yv = rotor.bearing_output_maps(w)
    C = np.hstack([yq, yv]) @ P
    Ce = np.hstack([yq, np.zeros_like(yq)]) @ P
    static_full = yq @ np.linalg.solve(rotor.stiffness(w), F)      # y of x = [K^-1 F, 0]
    z_static = -np.linalg.solve(L, Bs)                               # the kept modes' static state
    return L, Bs, C, static_full - C @ z_static, Ce, static_full - Ce @ z_static


def _response(t, w, excitation, s=0):
    """Bearing-force phasors at the frequency p w of source ``s`` of the tables ``t`` = (Lam, Bz, C, D, ...)."""
    L, B, C, D = t[:4]
    cols = slice(2 * s, 2 * s + 2)
    u = excitation.amplitude_at(w) * np.exp(1j * excitation.phase_rad) * np.array([1.0, -1.0j])
    x = np.linalg.solve(1j * excitation.pole_multiple * w * np.eye(L.shape[0]) - L, B[:, cols] @ u)
    return C @ x + D[:, cols] @ u


def _response_errors(rotor, tab, tables, solve):
    """Per interval: how far the linearly interpolated tables miss the exact ones at the midpoint,
    in steady-state bearing force at each source's frequency (relative, floored at 5 % of the largest;
    the worst source)."""
    errs = []
    for i in range(len(tab.speeds_rad_s) - 1):
        mid = 0.5 * (tab.speeds_rad_s[i] + tab.speeds_rad_s[i + 1])
        exact = _tables(rotor, mid, *continue_to(tab, i, solve(mid)))
        blend = [0.5 * (a + b) for a, b in zip(tables[i], tables[i + 1])]
        worst = 0.0
        for s, e in enumerate(rotor.spec.excitation):
            ye, yi = _response(exact, mid, e, s), _response(blend, mid, e, s)
            scale = np.maximum(np.abs(ye), 0.05 * np.abs(ye).max() + 1e-300)
            worst = max(worst, float(np.max(np.abs(yi - ye) / scale)))
        errs.append(worst)
    return np.array(errs)


def cm_model(rotor: RotorModel, n_states, reference_speeds_rad_s, mac_threshold=0.9, max_inserted=48,
             eig_tol=CM_EIG_TOL, force_tol=CM_FORCE_TOL, speeds_rad_s=None) -> ComplexModesModel:
    """Build the complex-mode model with ``n_states`` first-order states (see module docstring).

    Table speeds are refined (midpoints, worst first, at most ``max_inserted``) where tracking is
    weak (``mac_threshold``), where interpolated blocks miss the midpoint eigenvalues by more
    than ``eig_tol``, and where the interpolated tables miss the midpoint's steady-state bearing
    forces by more than ``force_tol`` (relative).
    """
    n_states = int(n_states)
    if n_states < 2 or n_states > 2 * rotor.n_dof:
        raise ConfigError(f"--dof for cm counts first-order states: must lie in [2, {2 * rotor.n_dof}], "
                          f"got {n_states}")
    speeds = default_speeds_rad_s(reference_speeds_rad_s) if speeds_rad_s is None else np.asarray(speeds_rad_s)
    solve = _solver(rotor)
    budget = int(max_inserted)
    passes = 0
    while True:
        tab = track_clusters(solve, speeds, n_states, mac_threshold=mac_threshold, max_inserted=budget,
                             eig_tol=eig_tol)
        budget -= len(tab.speeds_rad_s) - len(speeds)
        tables = [_tables(rotor, float(w), tab.P[s], tab.Q[s], tab.Lam[s]) for s, w in enumerate(tab.speeds_rad_s)]
        if force_tol is None or budget <= 0 or len(tab.speeds_rad_s) < 2 or passes >= CM_FORCE_PASSES:
            break
        passes += 1
        errs = _response_errors(rotor, tab, tables, solve)
        bad = [i for i in np.argsort(errs)[::-1] if errs[i] > force_tol][:budget]
        if not bad:
            break
        mids = [0.5 * (tab.speeds_rad_s[i] + tab.speeds_rad_s[i + 1]) for i in bad]
        speeds = np.unique(np.concatenate([tab.speeds_rad_s, mids]))
        budget -= len(mids)
    Lam, Bz, Cz, Dz, Cez, Dez = (np.array(t) for t in zip(*tables))
    blocks, col = [], 0
    for c in tab.clusters:
        blocks.append((col, len(c)))
        col += len(c)
    N = tab.P.shape[2]
    k = len(tab.speeds_rad_s)
    empty = np.zeros((k, 0, 0))
    m = Cz.shape[1]
    return ComplexModesModel.from_rotor(
        rotor, method="cm", speeds_rad_s=tab.speeds_rad_s, M=np.eye(N // 2), C=empty, K=empty, G=empty,
        F=np.zeros((k, 0, Bz.shape[2])), Yq=np.zeros((k, m, 0)), Yv=np.zeros((k, m, 0)),
        dof_labels=[f"state_{i + 1}" for i in range(N)],
        info={"eigenvalues": tab.lam, "mac_min": tab.mac_min, "clusters": tab.clusters,
              "cluster_sizes": [len(c) for c in tab.clusters]},
        Lam=Lam, Bz=Bz, Cz=Cz, Dz=Dz, Cez=Cez, Dez=Dez, blocks=tuple(blocks), eig_tables=tab)
