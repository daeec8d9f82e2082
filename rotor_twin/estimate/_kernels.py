"""The filter's hot loops (numba when available, see :mod:`rotor_twin._jit`).

Both take the a priori state z (n,) and step it through K samples in place, writing per step the
innovation (m), its NIS, the a posteriori forces (mf) and the a posteriori amplitude states (2S).
Speeds enter as grid blends (j, t): table (1 - t) T[j] + t T[j + 1] (``full``) or the blend of the
two tables' products (``steady``: two matrix-vector products per table, no matrix blended).

Samples per sensor: ``have[k, i]`` says sensor i has a finite sample at step k (and is active).
With ``gate2`` > 0 each such sample's innovation is tested first, nu_i^2 > gate2 S_ii (S the a
priori innovation covariance) rejects it; the step then updates with the samples used (d of them):
all of the active ones take the tables' gains as before, a subset its own gain (``full``: H_s,
R_s of the step's P; ``steady``: of the blended steady-state prior, :func:`subset_update`), none is
prediction only.
"""
import numpy as np

from .._jit import njit

__all__ = ["steady_run", "full_run", "readout", "blends", "run_all", "subset_update", "gate_samples"]


@njit(inline="always")
def gate_samples(k, have, nu, sdiag, gate2, used_out, rej_out, idx):
    """Mark step k's samples used or rejected (nu_i^2 > gate2 sdiag_i with gate2 > 0); fill ``idx`` with
    the used sensors in order and return their number."""
    d = 0
    for i in range(have.shape[1]):
        ok = have[k, i]
        rej = False
        if ok and gate2 > 0.0 and nu[i] * nu[i] > gate2 * sdiag[i]:
            ok = False
            rej = True
        used_out[k, i] = ok
        rej_out[k, i] = rej
        if ok:
            idx[d] = i
            d += 1
    return d


@njit
def subset_update(z, Pw, Hs, Rs, nu_s, hold_r, Hfb, n_x, fvar_k, Pb_k):
    """Update z with d samples by the gain of prior ``Pw`` (n, n): K = P H_s^T (H_s P H_s^T + R_s)^-1 (rows
    with ``hold_r`` zeroed), and write the posterior (Joseph form) force variances and amplitude covariance.

    Returns the NIS nu^T S^-1 nu [-]."""
    n = z.shape[0]
    d = Hs.shape[0]
    PHt = np.dot(Pw, Hs.T)                         # (n, d)
    S = np.dot(Hs, PHt) + Rs
    Si = np.linalg.inv(S)
    Kg = np.dot(PHt, Si)
    for r in range(n):
        if hold_r[r]:
            for i in range(d):
                Kg[r, i] = 0.0
    z += np.dot(Kg, nu_s)
    A = np.dot(Kg, PHt.T)                          # K H P
    Pp = Pw - A - A.T + np.dot(np.dot(Kg, S), Kg.T)
    HP = np.dot(Hfb, Pp)
    for i in range(Hfb.shape[0]):
        fvar_k[i] = np.dot(HP[i], Hfb[i])
    nb = n - n_x
    for i in range(nb):
        for c in range(nb):
            Pb_k[i, c] = Pp[n_x + i, n_x + c]
    return np.dot(nu_s, np.dot(Si, nu_s))


@njit
def steady_run(z, F, K, H, Hf, S_inv, fvar_tab, Pb_tab, js, ts, Y, have, nu_out, nis_out, f_out, fvar_out, b_out,
               Pb_out, n_x, sparse, Fs, rowptr, cols, Pm, R, hold, sdiag_tab, gate2, n_active, used_out, rej_out,
               dof_out):
    """``F`` is the transposed transition (G, n, n), F[j, c, r] = Phi_aug[r, c], taken column by column.

    With ``sparse``, the transition is taken from its nonzeros ``Fs`` (G, nnz) in rows ``rowptr``
    (n + 1,), columns ``cols`` (nnz,) (a block-diagonal ``cm`` model: O(n) instead of O(n^2) a step).
    ``fvar_tab`` (G, mf) and ``Pb_tab`` (G, 2S, 2S): the steady-state force variances and amplitude
    covariances of the grid speeds, blended into ``fvar_out`` and ``Pb_out``.  ``K`` and ``S_inv``
    are those of the ``n_active`` active sensors (zero elsewhere); a step using all of them takes
    them, a step using fewer the gain of the blended prior ``Pm`` (G, n, n) (:func:`subset_update`,
    ``hold`` (G, n) the held states, ``sdiag_tab`` (G, m) the prior innovation variances)."""
    n = z.shape[0]
    m = H.shape[1]
    mf = Hf.shape[1]
    nu = np.zeros(m)
    zp = np.zeros(n)
    idx = np.zeros(m, dtype=np.int64)
    sd = np.zeros(m)
    for k in range(js.shape[0]):
        j = js[k]
        t = ts[k]
        s = 1.0 - t
        for i in range(n):
            zp[i] = z[i]
        nis = np.nan
        for i in range(m):
            nu_out[k, i] = np.nan
            if have[k, i]:
                a0 = 0.0
                a1 = 0.0
                for c in range(n):
                    a0 += H[j, i, c] * z[c]
                    a1 += H[j + 1, i, c] * z[c]
                nu[i] = Y[k, i] - (s * a0 + t * a1)
                nu_out[k, i] = nu[i]
                if gate2 > 0.0:
                    sd[i] = s * sdiag_tab[j, i] + t * sdiag_tab[j + 1, i]
        d = gate_samples(k, have, nu, sd, gate2, used_out, rej_out, idx)
        dof_out[k] = d
        partial = 0 < d < n_active
        if d == m:                          # every sensor: the tables' gain (as before partial rows)
            for r in range(n):
                a0 = 0.0
                a1 = 0.0
                for i in range(m):
                    a0 += K[j, r, i] * nu[i]
                    a1 += K[j + 1, r, i] * nu[i]
                zp[r] += s * a0 + t * a1
            nis = 0.0
            for i in range(m):
                acc = 0.0
                for c in range(m):
                    acc += (s * S_inv[j, i, c] + t * S_inv[j + 1, i, c]) * nu[c]
                nis += nu[i] * acc
        elif d == n_active and d > 0:       # every active sensor: the subset tables' gain
            for r in range(n):
                a0 = 0.0
                a1 = 0.0
                for ii in range(d):
                    i = idx[ii]
                    a0 += K[j, r, i] * nu[i]
                    a1 += K[j + 1, r, i] * nu[i]
                zp[r] += s * a0 + t * a1
            nis = 0.0
            for ii in range(d):
                i = idx[ii]
                acc = 0.0
                for cc in range(d):
                    c = idx[cc]
                    acc += (s * S_inv[j, i, c] + t * S_inv[j + 1, i, c]) * nu[c]
                nis += nu[i] * acc
        elif partial:
            Pw = s * Pm[j] + t * Pm[j + 1]
            Hs = np.empty((d, n))
            Rs = np.empty((d, d))
            nu_s = np.empty(d)
            for ii in range(d):
                i = idx[ii]
                nu_s[ii] = nu[i]
                for c in range(n):
                    Hs[ii, c] = s * H[j, i, c] + t * H[j + 1, i, c]
                for cc in range(d):
                    Rs[ii, cc] = R[i, idx[cc]]
            hold_r = np.empty(n, dtype=np.bool_)
            for r in range(n):
                hold_r[r] = hold[j, r] or hold[j + 1, r]
            Hfb = s * Hf[j] + t * Hf[j + 1]
            nis = subset_update(zp, Pw, Hs, Rs, nu_s, hold_r, Hfb, n_x, fvar_out[k], Pb_out[k])
        nis_out[k] = nis
        for i in range(mf):
            a0 = 0.0
            a1 = 0.0
            for c in range(n):
                a0 += Hf[j, i, c] * zp[c]
                a1 += Hf[j + 1, i, c] * zp[c]
            f_out[k, i] = s * a0 + t * a1
        if not partial:
            for i in range(mf):
                fvar_out[k, i] = s * fvar_tab[j, i] + t * fvar_tab[j + 1, i]
        for i in range(n - n_x):
            b_out[k, i] = zp[n_x + i]
            if not partial:
                for c in range(n - n_x):
                    Pb_out[k, i, c] = s * Pb_tab[j, i, c] + t * Pb_tab[j + 1, i, c]
        if sparse:
            for r in range(n):
                a0 = 0.0
                a1 = 0.0
                for e in range(rowptr[r], rowptr[r + 1]):
                    c = cols[e]
                    a0 += Fs[j, e] * zp[c]
                    a1 += Fs[j + 1, e] * zp[c]
                z[r] = s * a0 + t * a1
        else:                               # column (axpy) form over Ft = F^T: contiguous, no reduction
            for r in range(n):
                z[r] = 0.0
            for c in range(n):
                wa = s * zp[c]
                wb = t * zp[c]
                for r in range(n):
                    z[r] += wa * F[j, c, r] + wb * F[j + 1, c, r]


@njit
def full_run(z, P, F, H, Hf, Q, R, hold, js, ts, Y, have, nu_out, nis_out, f_out, fvar_out, b_out, Pb_out, n_x,
             gate2, used_out, rej_out, dof_out):
    """``hold[j]`` (n,) bool: amplitude states not updated at grid speed j (gain rows zeroed, Joseph form).

    A step using every sensor is the update of all m; one using d < m the exact update with the
    rows H_s and the block R_s of the sensors used."""
    n = z.shape[0]
    m = H.shape[1]
    nb = n - n_x
    idx = np.zeros(m, dtype=np.int64)
    sd = np.zeros(m)
    for k in range(js.shape[0]):
        j = js[k]
        t = ts[k]
        s = 1.0 - t
        Fb = s * F[j] + t * F[j + 1]
        Hb = s * H[j] + t * H[j + 1]
        Hfb = s * Hf[j] + t * Hf[j + 1]
        Qb = s * Q[j] + t * Q[j + 1]
        avail = False
        for i in range(m):
            avail = avail or have[k, i]
        d = 0
        if avail:
            PHt = np.dot(P, Hb.T)
            S = np.dot(Hb, PHt) + R
            nu = Y[k] - np.dot(Hb, z)
            for i in range(m):
                sd[i] = S[i, i]
            d = gate_samples(k, have, nu, sd, gate2, used_out, rej_out, idx)
            for i in range(m):
                nu_out[k, i] = nu[i] if have[k, i] else np.nan
        else:
            for i in range(m):
                used_out[k, i] = False
                rej_out[k, i] = False
                nu_out[k, i] = np.nan
        dof_out[k] = d
        if d > 0:
            if d < m:                                 # the rows and block of the sensors used
                Sd = np.empty((d, d))
                PHd = np.empty((n, d))
                Hd = np.empty((d, n))
                Rd = np.empty((d, d))
                nud = np.empty(d)
                for ii in range(d):
                    i = idx[ii]
                    nud[ii] = nu[i]
                    for c in range(n):
                        PHd[c, ii] = PHt[c, i]
                        Hd[ii, c] = Hb[i, c]
                    for cc in range(d):
                        Sd[ii, cc] = S[i, idx[cc]]
                        Rd[ii, cc] = R[i, idx[cc]]
                S, PHt, Hu, Ru, nu = Sd, PHd, Hd, Rd, nud
            else:
                Hu, Ru = Hb, R
            Kt = np.linalg.solve(S, PHt.T)          # (d, n): K^T
            held = False
            for r in range(n):
                if hold[j, r] or hold[j + 1, r]:
                    held = True
                    for i in range(d):
                        Kt[i, r] = 0.0
            z += np.dot(Kt.T, nu)
            if held:
                IKH = np.eye(n) - np.dot(Kt.T, Hu)
                P = np.dot(np.dot(IKH, P), IKH.T) + np.dot(np.dot(Kt.T, Ru), Kt)
            else:
                P = P - np.dot(PHt, Kt)
            P = 0.5 * (P + P.T)
            x = np.linalg.solve(S, nu)
            nis_out[k] = np.dot(nu, x)
        else:
            nis_out[k] = np.nan
        f_out[k] = np.dot(Hfb, z)
        HP = np.dot(Hfb, P)
        for i in range(Hfb.shape[0]):
            fvar_out[k, i] = np.dot(HP[i], Hfb[i])
        for i in range(nb):
            b_out[k, i] = z[n_x + i]
            for c in range(nb):
                Pb_out[k, i, c] = P[n_x + i, n_x + c]
        z[:] = np.dot(Fb, z)
        P = np.dot(np.dot(Fb, P), Fb.T) + Qb
    return P


@njit
def readout(b, Pb, theta, orders, phases, amp, a_out, alpha_out, delta_out, s_alpha_out, s_delta_out):
    """Per step and source: a = R(-phi) b, alpha = |a|, delta = atan2(a_s, a_c), and their standard deviations
    from the radial and tangential variances of P_bb (alpha's std as a factor, delta's in rad)."""
    for k in range(b.shape[0]):
        for s in range(orders.shape[0]):
            phi = orders[s] * theta[k] + phases[s]
            c = np.cos(phi)
            sn = np.sin(phi)
            bc = b[k, 2 * s]
            bs = b[k, 2 * s + 1]
            ac = c * bc + sn * bs
            as_ = -sn * bc + c * bs
            a_out[k, s, 0] = ac
            a_out[k, s, 1] = as_
            al = np.hypot(ac, as_)
            de = np.arctan2(as_, ac)
            alpha_out[k, s] = al
            delta_out[k, s] = de
            er0 = np.cos(phi + de)
            er1 = np.sin(phi + de)
            i0 = 2 * s
            i1 = 2 * s + 1
            p00 = Pb[k, i0, i0]
            p01 = 0.5 * (Pb[k, i0, i1] + Pb[k, i1, i0])
            p11 = Pb[k, i1, i1]
            vr = er0 * er0 * p00 + 2.0 * er0 * er1 * p01 + er1 * er1 * p11
            vt = er1 * er1 * p00 - 2.0 * er0 * er1 * p01 + er0 * er0 * p11
            s_alpha_out[k, s] = np.sqrt(max(vr, 0.0))
            s_delta_out[k, s] = np.sqrt(max(vt, 0.0)) / max(al, 1e-300)


@njit
def blends(omega, start, step, n_grid, js, ts):
    """Grid blends (j, t) of speeds [rad/s], clamped at the grid ends."""
    for k in range(omega.shape[0]):
        g = (omega[k] - start) / step
        if g <= 0.0:
            g = 0.0
        if g >= n_grid - 1:
            g = n_grid - 1.0
        j = min(int(g), n_grid - 2)
        js[k] = j
        ts[k] = g - j


@njit
def run_all(steady, z, P, F, K, H, Hf, S_inv, Q, R, hold, fvar_tab, Pb_tab, amp_tab, start, step, orders, phases,
            omega, theta, Y, n_x, nu, nis, f, fvar, b, Pb, a, alpha, phase, s_alpha, s_phase, amp, sparse, Fs, rowptr,
            cols, Pm, sdiag_tab, active, gate2, used, rejected, dof):
    """One call per batch: blends, the variant's loop, the amplitude/phase read-out (amp: F_s(Omega) blended).

    ``F``: the transposed transition for ``steady`` (see :func:`steady_run`), the transition itself for ``full``.
    ``active`` (m,) bool: the sensors whose finite samples are taken; ``gate2``: gate_sigma^2 (0: no gate).
    """
    n_steps = omega.shape[0]
    m = Y.shape[1]
    js = np.empty(n_steps, dtype=np.int64)
    ts = np.empty(n_steps)
    blends(omega, start, step, F.shape[0], js, ts)
    have = np.empty((n_steps, m), dtype=np.bool_)
    n_active = 0
    for i in range(m):
        if active[i]:
            n_active += 1
    for k in range(n_steps):
        for i in range(m):
            have[k, i] = active[i] and np.isfinite(Y[k, i])
        for s in range(amp.shape[1]):
            amp[k, s] = (1.0 - ts[k]) * amp_tab[js[k], s] + ts[k] * amp_tab[js[k] + 1, s]
    if steady:
        steady_run(z, F, K, H, Hf, S_inv, fvar_tab, Pb_tab, js, ts, Y, have, nu, nis, f, fvar, b, Pb, n_x, sparse, Fs,
                   rowptr, cols, Pm, R, hold, sdiag_tab, gate2, n_active, used, rejected, dof)
    else:
        P = full_run(z, P, F, H, Hf, Q, R, hold, js, ts, Y, have, nu, nis, f, fvar, b, Pb, n_x, gate2, used, rejected,
                     dof)
    readout(b, Pb, theta, orders, phases, amp, a, alpha, phase, s_alpha, s_phase)
    for k in range(n_steps):
        for s in range(amp.shape[1]):
            x = phases[s] + phase[k, s]
            phase[k, s] = np.arctan2(np.sin(x), np.cos(x))
    return P
