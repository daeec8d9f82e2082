"""The filter's hot loops (numba when available, see :mod:`rotor_twin._jit`).

Both take the a priori state z (n,) and step it through K samples in place, writing per step the
innovation (m), its NIS, the a posteriori forces (mf) and the a posteriori amplitude states (2S).
Speeds enter as grid blends (j, t): table (1 - t) T[j] + t T[j + 1] (``full``) or the blend of the
two tables' products (``steady``: two matrix-vector products per table, no matrix blended).
A sample with ``have[k]`` False is not used (prediction only).
"""
import numpy as np

from .._jit import njit

__all__ = ["steady_run", "full_run"]


@njit(cache=True)
def steady_run(z, F, K, H, Hf, S_inv, js, ts, Y, have, nu_out, nis_out, f_out, b_out, n_x):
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
        for i in range(n - n_x):
            b_out[k, i] = zp[n_x + i]
        for r in range(n):
            a0 = 0.0
            a1 = 0.0
            for c in range(n):
                a0 += F[j, r, c] * zp[c]
                a1 += F[j + 1, r, c] * zp[c]
            z[r] = s * a0 + t * a1


@njit(cache=True)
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
