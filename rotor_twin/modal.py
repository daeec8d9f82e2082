"""Undamped eigenmodes with left and right vectors, bi-orthonormalisation, MAC and mode tracking.

The shaft-plus-bearing stiffness is not symmetric (K_xy != K_yx), so the undamped problem
``K r = w^2 M r`` needs left vectors ``l^T K = w^2 l^T M`` too (paper eqs. (11)-(12), (19)-(20)).
Both come from one QZ decomposition (:func:`scipy.linalg.eig` with ``left=True``) and are scaled so
that ``L^T M R = I`` and ``L^T K R = diag(w^2)``.
"""
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

__all__ = ["Modes", "undamped_modes", "biorthonormalize", "mac", "match_modes", "TrackedModes", "track_modes"]


@dataclass(frozen=True)
class Modes:
    """Eigenmodes at one speed, sorted by frequency.

    Attributes
    ----------
    omega2 : ndarray, shape (m,)
        Eigenvalues w^2 [rad^2/s^2] (real part).
    R, L : ndarray, shape (n, m)
        Right and left eigenvectors, real, with L^T M R = I.
    """

    omega2: np.ndarray
    R: np.ndarray
    L: np.ndarray

    @property
    def frequencies_hz(self):
        return np.sqrt(np.maximum(self.omega2, 0.0)) / (2 * np.pi)

    def take(self, idx):
        idx = np.asarray(idx)
        return Modes(self.omega2[idx], self.R[:, idx], self.L[:, idx])


def _real_basis(w, v):
    """Real vectors spanning the same space; a complex-conjugate pair becomes (Re v, Im v).

    LAPACK returns exact conjugate pairs for a real matrix, also when the imaginary part of the
    eigenvalue is only rounding (two nearly equal real eigenvalues): their real parts coincide,
    so the pair must become (Re v, Im v), never (Re v, Re v_conj).
    """
    out = np.empty(v.shape)
    j = 0
    while j < len(w):
        pair = (j + 1 < len(w) and w[j].imag != 0.0 and w[j + 1] == np.conj(w[j])
                and np.any(v[:, j].imag != 0.0))
        if pair:
            out[:, j] = v[:, j].real
            out[:, j + 1] = v[:, j].imag
            j += 2
        else:
            out[:, j] = v[:, j].real
            j += 1
    return out


def biorthonormalize(R, L, M):
    """Scale R to unit modal mass (r^T M r = 1) and L so that L^T M R = I exactly.

    Works for a full (non-diagonal) L^T M R, as happens for repeated eigenvalues.
    """
    R = R / np.sqrt(np.abs(np.einsum("ij,ij->j", R, M @ R)))[None, :]
    P = L.T @ M @ R
    L = L @ np.linalg.inv(P).T
    return R, L


def undamped_modes(K, M, n_modes=None):
    """Lowest undamped modes of ``K r = w^2 M r`` with left vectors, bi-orthonormal (L^T M R = I).

    With the Cholesky factor ``M = C C^T`` the problem becomes the standard one
    ``A = C^-1 K C^-T`` (a diagonal scaling for a lumped mass), whose left and right vectors come
    from one QZ/Hessenberg decomposition; ``R = C^-T V``, ``L = C^-T U``.

    Parameters
    ----------
    K, M : ndarray, shape (n, n)
        Stiffness (may be non-symmetric) and symmetric positive-definite mass.
    n_modes : int, optional
        How many of the lowest modes to return (all when None).

    Returns
    -------
    Modes
    """
    if np.count_nonzero(M - np.diag(np.diag(M))) == 0:
        cinv = 1.0 / np.sqrt(np.diag(M))
        A = cinv[:, None] * K * cinv[None, :]
        to_phys = lambda V: cinv[:, None] * V  # noqa: E731
    else:
        C = np.linalg.cholesky(M)
        A = sla.solve_triangular(C, sla.solve_triangular(C, K, lower=True).T, lower=True).T
        to_phys = lambda V: sla.solve_triangular(C.T, V, lower=False)  # noqa: E731
    w, vl, vr = sla.eig(A, left=True, right=True)
    order = np.argsort(w.real, kind="stable")
    w, vl, vr = w[order], vl[:, order], vr[:, order]
    m_out = len(w) if n_modes is None else min(int(n_modes), len(w))
    # Bi-orthonormalise over whole clusters of equal eigenvalues (degenerate x/y pairs of an
    # isotropic rotor, complex-conjugate pairs): cutting a cluster would make L^T M R singular.
    # Any subset of bi-orthonormal vectors stays bi-orthonormal, so truncate afterwards.
    m = m_out
    while m < len(w) and abs(w[m] - w[m - 1]) <= 1e-7 * max(abs(w[m - 1]), 1e-300) + abs(w[m - 1].imag):
        m += 1
    w, vl, vr = w[:m], vl[:, :m], vr[:, :m]
    R = to_phys(_real_basis(w, vr))
    L = to_phys(_real_basis(np.conj(w), vl.conj()))
    R, L = biorthonormalize(R, L, M)
    w, R, L = w[:m_out], R[:, :m_out], L[:, :m_out]
    # orient each mode so that its largest component is positive (a reproducible sign)
    s = np.sign(R[np.argmax(np.abs(R), axis=0), np.arange(R.shape[1])])
    return Modes(omega2=w.real.copy(), R=R * s, L=L * s)


def mac(A, B, M=None):
    """Modal assurance criterion between the columns of A (n, a) and B (n, b), shape (a, b).

    With ``M`` the mass-weighted form ``|a^T M b|^2 / ((a^T M a)(b^T M b))`` is used, which
    balances translations against rotations and separates distinct modes far better than the
    plain form on a shaft whose DOFs mix metres and radians.
    """
    MB = B if M is None else M @ B
    MA = A if M is None else M @ A
    num = np.abs(A.conj().T @ MB) ** 2
    den = np.outer(np.einsum("ij,ij->j", A.conj(), MA).real, np.einsum("ij,ij->j", B.conj(), MB).real)
    return num / den


def match_modes(prev_R, new_R, M=None):
    """Globally optimal assignment of new modes to previous ones by MAC (Hungarian method).

    Returns ``(perm, mac_values)``: ``new_R[:, perm[i]]`` continues ``prev_R[:, i]``, with MAC
    ``mac_values[i]``.  Unlike a greedy nearest-frequency pairing this follows crossings.
    """
    m = mac(prev_R, new_R, M)
    rows, cols = linear_sum_assignment(-m)
    perm = np.empty(prev_R.shape[1], dtype=int)
    perm[rows] = cols
    return perm, m[np.arange(len(perm)), perm]


@dataclass(frozen=True)
class TrackedModes:
    """Modes followed across speeds; column j of every ``modes[i]`` is the same physical mode.

    Attributes
    ----------
    speeds_rad_s : ndarray, shape (s,)
        Speeds, including any inserted where neighbouring matches were weak.
    modes : tuple of Modes
        One per speed, columns in tracked order, signs aligned with the previous speed.
    mac_min : ndarray, shape (s - 1,)
        Smallest MAC of a kept mode between neighbouring speeds.
    inserted_rad_s : tuple of float
        Speeds that were inserted.
    """

    speeds_rad_s: np.ndarray
    modes: tuple
    mac_min: np.ndarray
    inserted_rad_s: tuple

    @property
    def frequencies_hz(self):
        """Tracked frequencies, shape (s, n_kept)."""
        return np.array([m.frequencies_hz for m in self.modes])


def _continue(prev: Modes, new: Modes, n_keep, M):
    perm, macs = match_modes(prev.R, new.R, M)
    nxt = new.take(perm)
    sign = np.sign(np.einsum("ij,ij->j", prev.R, (nxt.R if M is None else M @ nxt.R)))
    sign[sign == 0] = 1.0
    return Modes(nxt.omega2, nxt.R * sign, nxt.L * sign), float(macs[:n_keep].min())


def track_modes(solve, speeds_rad_s, n_keep, n_buffer=None, mac_threshold=0.9, max_inserted=16, M=None):
    """Follow the ``n_keep`` lowest modes of the first speed across a list of speeds.

    Parameters
    ----------
    solve : callable
        ``solve(omega_rad_s, n) -> Modes``: the n lowest modes at a speed.
    speeds_rad_s : sequence of float
        Increasing speeds [rad/s].
    n_keep : int
        Modes to follow (defined at the first speed).
    n_buffer : int, optional
        Extra modes solved at each speed so a kept mode that climbs past others is still found
        (default: max(4, n_keep // 2)).
    mac_threshold : float
        Where a kept mode's MAC to its predecessor is below this, the midpoint speed is inserted;
        refinement goes breadth-first, worst interval first, up to ``max_inserted`` speeds.
    M : ndarray, optional
        Mass matrix for the mass-weighted MAC (recommended).

    Returns
    -------
    TrackedModes
    """
    n_buffer = max(4, n_keep // 2) if n_buffer is None else n_buffer
    n_solve = n_keep + n_buffer
    solved = {float(s): solve(float(s), n_solve) for s in speeds_rad_s}
    inserted = []
    while True:
        speeds = sorted(solved)
        chain = [solved[speeds[0]]]
        macs = []
        for b in speeds[1:]:
            nxt, m = _continue(chain[-1], solved[b], n_keep, M)
            chain.append(nxt)
            macs.append(m)
        budget = max_inserted - len(inserted)
        weak = [i for i in np.argsort(macs) if macs[i] < mac_threshold][:budget]
        if not weak:
            break
        for i in weak:
            mid = 0.5 * (speeds[i] + speeds[i + 1])
            solved[mid] = solve(mid, n_solve)
            inserted.append(mid)
    kept = tuple(m.take(np.arange(min(n_keep, m.R.shape[1]))) for m in chain)
    return TrackedModes(np.array(speeds), kept, np.array(macs), tuple(sorted(inserted)))
