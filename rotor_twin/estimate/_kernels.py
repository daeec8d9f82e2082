"""The filter's hot loops (numba when available, see :mod:`rotor_twin._jit`).

Both take the a priori state z (n,) and step it through K samples in place, writing per step the
innovation (m), its NIS, the a posteriori forces (mf) and the a posteriori amplitude states (2S).
Speeds enter as grid blends (j, t): table (1 - t) T[j] + t T[j + 1] (``full``) or the blend of the
two tables' products (``steady``: two matrix-vector products per table, no matrix blended).
A sample with ``have[k]`` False is not used (prediction only).
"""
import numpy as np

from .._jit import njit

__all__ = ["steady_run", "full_run", "readout", "blends", "run_all"]


@njit
def steady_run(z, F, K, H, Hf, S_inv, fvar_tab, Pb_tab, js, ts, Y, have, nu_out, nis_out, f_out, fvar_out, b_out,
               Pb_out, n_x, sparse, Fs, rowptr, cols):
    """``F`` is the transposed transition (G, n, n), F[j, c, r] = Phi_aug[r, c], taken column by column.

    With ``sparse``, the transition is taken from its nonzeros ``Fs`` (G, nnz) in rows ``rowptr``
    (n + 1,), columns ``cols`` (nnz,) (a block-diagonal ``cm`` model: O(n) instead of O(n^2) a step).
    ``fvar_tab`` (G, mf) and ``Pb_tab`` (G, 2S, 2S): the steady-state force variances and amplitude
    covariances of the grid speeds, blended into ``fvar_out`` and ``Pb_out``."""
    n = z.shape[0]
    m = H.shape[1]
    mf = Hf.shape[1]
    nu = np.zeros(m)
    zp = np.zeros(n)
    for k in range(js.shape[0]):
        j = js[k]
        t = ts[k]
        s = 1.0 - t
        for i in range(n):
            zp[i] = z[i]
        nis = np.nan
        if have[k]:
            for i in range(m):
                a0 = 0.0
                a1 = 0.0
                for c in range(n):
                    a0 += H[j, i, c] * z[c]
                    a1 += H[j + 1, i, c] * z[c]
                nu[i] = Y[k, i] - (s * a0 + t * a1)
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
            for i in range(m):
                nu_out[k, i] = nu[i]
        else:
            for i in range(m):
                nu_out[k, i] = np.nan
        nis_out[k] = nis
        for i in range(mf):
            a0 = 0.0
            a1 = 0.0
            for c in range(n):
                a0 += Hf[j, i, c] * zp[c]
                a1 += Hf[j + 1, i, c] * zp[c]
            f_out[k, i] = s * a0 + t * a1
        for i in range(mf):
            fvar_out[k, i] = s * fvar_tab[j, i] + t * fvar_tab[j + 1, i]
        for i in range(n - n_x):
            b_out[k, i] = zp[n_x + i]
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
def full_run(z, P, F, H, Hf, Q, R, hold, js, ts, Y, have, nu_out, nis_out, f_out, fvar_out, b_out, Pb_out, n_x):
    """``hold[j]`` (n,) bool: amplitude states not updated at grid speed j (gain rows zeroed, Joseph form)."""
    n = z.shape[0]
    m = H.shape[1]
    nb = n - n_x
    for k in range(js.shape[0]):
        j = js[k]
        t = ts[k]
        s = 1.0 - t
        Fb = s * F[j] + t * F[j + 1]
        Hb = s * H[j] + t * H[j + 1]
        Hfb = s * Hf[j] + t * Hf[j + 1]
        Qb = s * Q[j] + t * Q[j + 1]
        if have[k]:
            PHt = np.dot(P, Hb.T)
            S = np.dot(Hb, PHt) + R
            Kt = np.linalg.solve(S, PHt.T)          # (m, n): K^T
            held = False
            for r in range(n):
                if hold[j, r] or hold[j + 1, r]:
                    held = True
                    for i in range(m):
                        Kt[i, r] = 0.0
            nu = Y[k] - np.dot(Hb, z)
            z += np.dot(Kt.T, nu)
            if held:
                IKH = np.eye(n) - np.dot(Kt.T, Hb)
                P = np.dot(np.dot(IKH, P), IKH.T) + np.dot(np.dot(Kt.T, R), Kt)
            else:
                P = P - np.dot(PHt, Kt)
            P = 0.5 * (P + P.T)
            x = np.linalg.solve(S, nu)
            nis_out[k] = np.dot(nu, x)
            nu_out[k] = nu
        else:
            nis_out[k] = np.nan
            nu_out[k] = np.nan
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
            cols):
    """One call per batch: blends, the variant's loop, the amplitude/phase read-out (amp: F_s(Omega) blended).

    ``F``: the transposed transition for ``steady`` (see :func:`steady_run`), the transition itself for ``full``.
    """
    n_steps = omega.shape[0]
    js = np.empty(n_steps, dtype=np.int64)
    ts = np.empty(n_steps)
    blends(omega, start, step, F.shape[0], js, ts)
    have = np.empty(n_steps, dtype=np.bool_)
    for k in range(n_steps):
        ok = True
        for i in range(Y.shape[1]):
            if not np.isfinite(Y[k, i]):
                ok = False
        have[k] = ok
        for s in range(amp.shape[1]):
            amp[k, s] = (1.0 - ts[k]) * amp_tab[js[k], s] + ts[k] * amp_tab[js[k] + 1, s]
    if steady:
        steady_run(z, F, K, H, Hf, S_inv, fvar_tab, Pb_tab, js, ts, Y, have, nu, nis, f, fvar, b, Pb, n_x, sparse, Fs,
                   rowptr, cols)
    else:
        P = full_run(z, P, F, H, Hf, Q, R, hold, js, ts, Y, have, nu, nis, f, fvar, b, Pb, n_x)
    readout(b, Pb, theta, orders, phases, amp, a, alpha, phase, s_alpha, s_phase)
    for k in range(n_steps):
        for s in range(amp.shape[1]):
            x = phases[s] + phase[k, s]
            phase[k, s] = np.arctan2(np.sin(x), np.cos(x))
    return P
