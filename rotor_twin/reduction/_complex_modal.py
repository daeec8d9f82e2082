"""State-space (complex) eigenmodes of the damped, gyroscopic model, tracked across speed in clusters.

With x = [q, q'] the full model (paper eq. (2), Omega' G left out) is ``E x' = A_hat x + b_hat u``,
``E = diag(I, M)``, ``A_hat = [[0, I], [-K(Omega), -(B(Omega) + Omega G)]]``.  Its eigenvalues are
complex-conjugate pairs (damped whirl modes) and real roots (overdamped motion: strong bearing
damping makes some pairs overdamped over part of the speed range, and they come back).  The right
vectors v and the left vectors y (rows, ``y A = lam y`` for ``A = E^-1 A_hat``, scaled ``y v = 1``)
come from one QZ decomposition (:func:`scipy.linalg.eig` with ``left=True``).

Tracking follows each kept eigenvalue from speed to speed by an energy-weighted MAC on the whole
state vector (the velocity half ``lam q`` separates a mode from its conjugate) with a global
(Hungarian) assignment, as for the undamped modes.  Tracks that are ever conjugate partners form
one *cluster*; a cluster's right invariant subspace is real and changes smoothly with speed even
where its individual eigenvectors do not (an exceptional point, where a pair turns into two real
roots, has coalescing eigenvectors but a smooth 2-D subspace).  Each cluster therefore gets a real
basis P_c(Omega), orthonormal in the energy metric ``W = diag(K_sym(Omega), M)`` (``P^T W P = I``,
so the norm of the modal coordinates is the vibration energy) and carried continuously across
speeds by an orthogonal Procrustes alignment to its predecessor.
"""
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

__all__ = ["StateModes", "state_modes", "energy_metric", "select_lowest", "match_tracks", "clusters_of",
           "subspace_mac", "ClusterTables", "track_clusters", "continue_to"]


@dataclass(frozen=True)
class StateModes:
    """All eigenpairs of the first-order model at one speed.

    Attributes
    ----------
    omega_rad_s : float
    lam : ndarray, shape (2n,), complex
        Eigenvalues [1/s], sorted by modulus.
    V : ndarray, shape (2n, 2n), complex
        Right vectors (columns), unit energy norm.
    Y : ndarray, shape (2n, 2n), complex
        Left vectors (rows) of A = E^-1 A_hat, with ``Y[k] @ V[:, k] = 1``.
    W : ndarray, shape (2n, 2n)
        The energy metric diag(K_sym, M) at this speed.
    A : ndarray, shape (2n, 2n)
        The state matrix E^-1 A_hat.
    conj : ndarray of int, shape (2n,)
        Index of each eigenvalue's conjugate partner (itself for a real root).
    W_chol : ndarray, shape (2n, 2n)
        Lower Cholesky factor of W.
    """

    omega_rad_s: float
    lam: np.ndarray
    V: np.ndarray
    Y: np.ndarray
    W: np.ndarray
    A: np.ndarray
    conj: np.ndarray
    W_chol: np.ndarray


def energy_metric(K, M):
    """diag(K_sym, M): the vibration energy 2 T + 2 U of a state [q, q'] as x^T W x."""
    n = M.shape[0]
    W = np.zeros((2 * n, 2 * n))
    W[:n, :n] = 0.5 * (K + K.T)
    W[n:, n:] = M
    return W


def state_modes(rotor, omega_rad_s) -> StateModes:
    """Eigenvalues with left and right vectors of the full first-order model at one speed.

    The state is scaled to energy units first, ``x = S x_s`` with S = diag(K_ii^-1/2, M_ii^-1/2):
    the norm of the scaled state matrix is then the highest local frequency (about 3e5 1/s here)
    instead of its square (1e11 for A itself), which keeps the lowest roots accurate to ~1e-12.
    A non-diagonal (consistent) mass falls back to the QZ pencil (E, A_hat).
    """
    w = float(omega_rad_s)
    n = rotor.n_dof
    K = rotor.stiffness(w)
    Bt = rotor.damping(w) + w * rotor.G
    M = rotor.M
    Wm = energy_metric(K, M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    if np.count_nonzero(M - np.diag(np.diag(M))) == 0:
        m = np.diag(M)
        A[n:, :n] = -K / m[:, None]
        A[n:, n:] = -Bt / m[:, None]
        sc = np.concatenate([1.0 / np.sqrt(np.abs(np.diag(K))), 1.0 / np.sqrt(m)])
        lam, U, Vs = sla.eig(A * (1.0 / sc)[:, None] * sc[None, :], left=True, right=True)
        V = sc[:, None] * Vs
        Y = U.conj().T / sc[None, :]
    else:
        Z, I = np.zeros((n, n)), np.eye(n)
        E = np.block([[I, Z], [Z, M]])
        Ahat = np.block([[Z, I], [-K, -Bt]])
        A = np.linalg.solve(E, Ahat)
        lam, U, V = sla.eig(Ahat, E, left=True, right=True)
        Y = U.conj().T @ E                               # u^H A_hat = lam u^H E  =>  (u^H E) A = lam (u^H E)
    if not np.all(np.isfinite(lam)):
        raise ValueError("complex modes: the first-order model has infinite eigenvalues (singular mass matrix)")
    order = np.argsort(np.abs(lam), kind="stable")
    lam, V, Y = lam[order], V[:, order], Y[order]
    V = V / np.sqrt(np.einsum("ij,ij->j", V.conj(), Wm @ V).real)[None, :]
    Y = Y / np.einsum("ij,ji->i", Y, V)[:, None]
    return StateModes(w, lam, V, Y, Wm, A, _conjugates(lam), np.linalg.cholesky(Wm))


def _conjugates(lam):
    """Index of each eigenvalue's conjugate (LAPACK returns real-matrix pairs as exact conjugates)."""
    out = np.arange(len(lam))
    tol = 1e-9 * np.maximum(np.abs(lam), 1e-300)
    for k in np.nonzero(np.abs(lam.imag) > tol)[0]:
        d = np.abs(lam - np.conj(lam[k]))
        d[k] = np.inf
        out[k] = int(np.argmin(d))
    return out


def _is_real(modes: StateModes, k):
    return modes.conj[k] == k


def select_lowest(modes: StateModes, n_states):
    """Indices of the lowest eigenvalues (by modulus) filling at most ``n_states`` states, pairs whole.

    A conjugate pair counts 2 and a real root 1; the count is made even (so the state splits into
    two halves like [q, q'] for consumers that expect that) by dropping the last real root if needed.
    """
    picked, count, last_real = [], 0, None
    seen = set()
    for k in range(len(modes.lam)):
        if k in seen:
            continue
        group = [k] if _is_real(modes, k) else [k, int(modes.conj[k])]
        seen.update(group)
        if count + len(group) > n_states:
            continue
        picked.extend(group)
        count += len(group)
        if len(group) == 1:
            last_real = k
        if count == n_states:
            break
    if count % 2 and last_real is not None:
        picked.remove(last_real)
    return np.array(picked, dtype=int)


def _mac(Va, Vb, W):
    """Energy-weighted MAC between complex state vectors (columns), shape (a, b)."""
    num = np.abs(Va.conj().T @ W @ Vb) ** 2
    da = np.einsum("ij,ij->j", Va.conj(), W @ Va).real
    db = np.einsum("ij,ij->j", Vb.conj(), W @ Vb).real
    return num / np.outer(da, db)


def match_tracks(prev: StateModes, idx_prev, new: StateModes, window=4.0):
    """Globally optimal continuation of eigenvalues ``idx_prev`` of ``prev`` among those of ``new``.

    Candidates are the eigenvalues of ``new`` up to ``window`` times the largest kept modulus.
    Returns (indices into ``new``, MAC of each match).
    """
    lim = window * np.abs(prev.lam[idx_prev]).max()
    cand = np.nonzero(np.abs(new.lam) <= lim)[0]
    if len(cand) < len(idx_prev):
        cand = np.arange(min(len(new.lam), max(len(idx_prev), 2 * len(idx_prev))))
    W = 0.5 * (prev.W + new.W)
    m = _mac(prev.V[:, idx_prev], new.V[:, cand], W)
    # a complex root never continues as the conjugate of its continuation: the MAC of v and
    # conj(v) is small for a lightly damped mode but not for a planar one, so forbid it outright
    lp, ln = prev.lam[idx_prev], new.lam[cand]
    opposite = (lp.imag[:, None] * ln.imag[None, :] < 0) & (np.abs(lp.imag)[:, None] > 1e-9 * np.abs(lp)[:, None]) \
        & (np.abs(ln.imag)[None, :] > 1e-9 * np.abs(ln)[None, :])
    score = np.where(opposite, m - 2.0, m)
    # make the scores exactly symmetric under conjugation (track i -> root k  ==  conj track ->
    # conj root): the two are equal in exact arithmetic, and rounding must not let a near-tie
    # between crossing modes be broken one way for a root and the other way for its conjugate
    pos = {int(k): j for j, k in enumerate(idx_prev)}
    tc = np.array([pos.get(int(prev.conj[k]), j) for j, k in enumerate(idx_prev)])
    cpos = {int(k): j for j, k in enumerate(cand)}
    cc = np.array([cpos.get(int(new.conj[k]), j) for j, k in enumerate(cand)])
    score = 0.5 * (score + score[np.ix_(tc, cc)])
    rows, cols = linear_sum_assignment(-score)
    out = np.empty(len(idx_prev), dtype=int)
    out[rows] = cand[cols]
    return out, m[np.arange(len(idx_prev)), np.searchsorted(cand, out)]


def clusters_of(tracks, chain, gap=0.01):
    """Connected components of the "conjugate partners, or nearly equal, at some speed" relation.

    Nearly equal roots (within ``gap`` relative: the x/y twins of a high mode) exchange their
    eigenvectors within their joint subspace from one speed to the next, so they are integrated
    together too; only the joint subspace is smooth.

    ``tracks[s]`` holds, per track, its eigenvalue index at speed s; ``chain[s]`` the StateModes.
    Returns a list of sorted track-index lists, ordered by their smallest member.
    """
    n = len(tracks[0])
    parent = list(range(n))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for idx, modes in zip(tracks, chain):
        where = {int(k): j for j, k in enumerate(idx)}
        for j, k in enumerate(idx):
            c = int(modes.conj[k])
            if c == k:
                continue
            if c not in where:
                raise ValueError(f"complex modes: at {modes.omega_rad_s:.4g} rad/s a tracked root's conjugate is "
                                 "not tracked; solve more modes or refine the speed table")
            parent[root(j)] = root(where[c])
        lam = modes.lam[idx]
        close = np.abs(lam[:, None] - lam[None, :]) <= gap * np.abs(lam)[:, None]
        for i, j in zip(*np.nonzero(np.triu(close, 1))):
            parent[root(int(i))] = root(int(j))
    groups = {}
    for j in range(n):
        groups.setdefault(root(j), []).append(j)
    return sorted(groups.values(), key=min)


@dataclass(frozen=True)
class ClusterTables:
    """Real cluster bases over the speed table.

    Attributes
    ----------
    speeds_rad_s : ndarray, shape (s,)
    clusters : tuple of tuple of int
        Track indices of each cluster (block order).
    P : ndarray, shape (s, 2n, N)
        Right bases, columns grouped by cluster, ``P[s, :, c]^T W_s P[s, :, c] = I`` per cluster.
    Q : ndarray, shape (s, N, 2n)
        Dual left bases, ``Q[s] P[s] = I`` (rows span the left invariant subspaces).
    Lam : ndarray, shape (s, N, N)
        Block-diagonal real state matrices, ``A P = P Lam``.
    lam : ndarray, shape (s, N), complex
        Tracked eigenvalues (block order).
    mac_min : ndarray, shape (s - 1,)
        Smallest subspace MAC of a cluster between neighbouring speeds.
    tracks : tuple of ndarray
        Per speed, the eigenvalue index of each track (track order).
    chain : tuple of StateModes
        The eigen-solutions at the table speeds.
    """

    speeds_rad_s: np.ndarray
    clusters: tuple
    P: np.ndarray
    Q: np.ndarray
    Lam: np.ndarray
    lam: np.ndarray
    mac_min: np.ndarray
    tracks: tuple = ()
    chain: tuple = ()


def _cluster_basis(modes: StateModes, idx, prev_P=None):
    """Real energy-orthonormal basis P (2n, d) of the invariant subspace of eigenvalues ``idx``.

    Returns (P, Q, Lam): the dual rows Q (Q P = I, spanning the left invariant subspace) and the
    real block Lam = S^-1 diag(lam) S, S = Y_c P, so that A P = P Lam with the eigenvalues exact
    (a Rayleigh quotient Q A P would carry the rounding of the stiff, light DOFs).
    """
    V = modes.V[:, idx]
    # a real basis of a conjugation-closed complex span: the d most significant directions (in
    # the energy metric) of its real and imaginary parts
    R = np.hstack([V.real, V.imag])
    L = modes.W_chol
    Uw, _, _ = np.linalg.svd(L.T @ R, full_matrices=False)
    d = len(idx)
    P = sla.solve_triangular(L.T, Uw[:, :d], lower=False)    # P^T W P = I
    if prev_P is not None:                                   # orthogonal Procrustes: closest to predecessor
        u, _, vt = np.linalg.svd(P.T @ modes.W @ prev_P)
        P = P @ (u @ vt)
    S = modes.Y[idx] @ P
    Q = np.linalg.solve(S, modes.Y[idx])
    Lam = np.linalg.solve(S, modes.lam[idx][:, None] * S)
    if np.abs(Q.imag).max() > 1e-6 * np.abs(Q).max() or np.abs(Lam.imag).max() > 1e-6 * np.abs(Lam).max():
        raise ValueError("complex modes: a cluster's left basis is not real (cluster not closed under conjugation)")
    return P, Q.real, Lam.real


def subspace_mac(P_a, P_b, W):
    """cos^2 of the largest principal angle between two W-orthonormal bases (1: same subspace)."""
    s = np.linalg.svd(P_a.T @ W @ P_b, compute_uv=False)
    return float(s.min() ** 2)


def track_clusters(solve, speeds_rad_s, n_states, mac_threshold=0.9, max_inserted=32, eig_tol=None):
    """Follow the lowest ``n_states`` states of the first speed across the speeds, in real clusters.

    Parameters
    ----------
    solve : callable
        ``solve(omega_rad_s) -> StateModes``.
    speeds_rad_s : sequence of float
        Increasing table speeds [rad/s].
    n_states : int
        First-order states to keep (a pair counts 2).
    mac_threshold : float
        Insert the midpoint speed where a track's MAC to its predecessor is below this.
    max_inserted : int
        Refinement budget (speeds), worst interval first.
    eig_tol : float, optional
        Also insert the midpoint where the blocks interpolated linearly from the neighbours put
        an eigenvalue further than ``eig_tol`` (relative) from the true one there.

    Returns
    -------
    ClusterTables
    """
    solved = {float(s): solve(float(s)) for s in speeds_rad_s}
    inserted = 0
    keep0 = select_lowest(solved[min(solved)], n_states)
    while True:
        speeds = sorted(solved)
        chain = [solved[s] for s in speeds]
        tracks, closed = [keep0], []
        for a, b in zip(chain[:-1], chain[1:]):
            idx, _ = match_tracks(a, tracks[-1], b)
            tracks.append(idx)
            closed.append(_closed(b, idx))
        budget = max_inserted - inserted
        tables = None
        if all(closed):
            tables = _bases(speeds, chain, tracks, clusters_of(tracks, chain))
            score = list(tables.mac_min)
        else:               # a set of tracks that is not closed under conjugation: refine there
            score = [1.0 if c else 0.0 for c in closed]
        bad = [i for i in np.argsort(score) if score[i] < mac_threshold]
        if tables is not None and eig_tol is not None and budget > len(bad):
            bad += [i for i in _eig_errors(tables, solve, eig_tol) if i not in bad]
        bad = bad[:budget]
        if not bad:
            if tables is None:
                raise ValueError("complex modes: tracking failed (a tracked root's conjugate is not tracked) and "
                                 "the refinement budget is spent; raise max_inserted")
            return tables
        for i in bad:
            mid = 0.5 * (speeds[i] + speeds[i + 1])
            solved[mid] = solve(mid)
            inserted += 1


def _closed(modes: StateModes, idx):
    s = set(int(k) for k in idx)
    return all(int(modes.conj[k]) in s for k in idx)


def _bases(speeds, chain, tracks, clusters):
    N = len(tracks[0])
    n2 = chain[0].V.shape[0]
    P = np.zeros((len(speeds), n2, N))
    Q = np.zeros((len(speeds), N, n2))
    Lam = np.zeros((len(speeds), N, N))
    macs = np.ones(max(len(speeds) - 1, 0))
    for s, (modes, idx) in enumerate(zip(chain, tracks)):
        col = 0
        for c in clusters:
            d = len(c)
            b = slice(col, col + d)
            prev = P[s - 1, :, b] if s else None
            P[s, :, b], Q[s, b], Lam[s, b, b] = _cluster_basis(modes, idx[list(c)], prev)
            if s:
                macs[s - 1] = min(macs[s - 1], subspace_mac(P[s, :, b], prev, 0.5 * (modes.W + chain[s - 1].W)))
            col += d
    order = [j for c in clusters for j in c]
    lam = np.array([m.lam[idx] for m, idx in zip(chain, tracks)])[:, order]
    return ClusterTables(np.array(speeds), tuple(tuple(c) for c in clusters), P, Q, Lam, lam, macs,
                         tuple(np.asarray(t) for t in tracks), tuple(chain))


def continue_to(tables: ClusterTables, s, modes: StateModes):
    """Bases (P, Q, Lam) at another speed, continued from table speed ``s`` (tracking and alignment)."""
    idx, _ = match_tracks_from(tables, s, modes)
    N = tables.P.shape[2]
    P = np.zeros((modes.V.shape[0], N))
    Q = np.zeros((N, modes.V.shape[0]))
    Lam = np.zeros((N, N))
    col = 0
    for c in tables.clusters:
        b = slice(col, col + len(c))
        P[:, b], Q[b], Lam[b, b] = _cluster_basis(modes, idx[list(c)], tables.P[s, :, b])
        col += len(c)
    return P, Q, Lam


def match_tracks_from(tables: ClusterTables, s, modes: StateModes):
    """Continuation of the tracks of table speed ``s`` among the roots of ``modes``."""
    return match_tracks(tables.chain[s], tables.tracks[s], modes)


def _eig_errors(tables, solve, tol):
    """Intervals whose linearly interpolated blocks miss the true midpoint eigenvalues by more than ``tol``."""
    speeds = tables.speeds_rad_s
    errs = []
    for i in range(len(speeds) - 1):
        true = solve(0.5 * (speeds[i] + speeds[i + 1]))
        lam_i = np.linalg.eigvals(0.5 * (tables.Lam[i] + tables.Lam[i + 1]))
        near = true.lam[np.abs(true.lam) <= 4.0 * np.abs(tables.lam[i]).max()]
        errs.append(max(np.min(np.abs(near - z)) / abs(z) for z in lam_i))
    return [i for i in np.argsort(errs)[::-1] if errs[i] > tol]
