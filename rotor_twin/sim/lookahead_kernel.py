"""The look-ahead's plant-mode kernel: ensemble members of the driveline and the shaft envelopes (no GIL).

Each member steps the driveline kernel itself (its controllers and supervisor as the twin runs
them) ``sub`` steps per envelope step, then the shaft's modal envelopes one step at the speed
reached (:mod:`.envelope`).  :class:`rotor_twin.twin.lookahead.LookAhead` calls it from its worker
thread; it lives here, beside the other kernels, because only the sim layer knows the driveline's
array layout.
"""
import numpy as np

from .._jit import njit
from ..driveline.layout import N_OUT, X_THETA, X_TIME
from ..driveline.plant import filter_gains, plant_step
from .envelope import envelope_step, rebase

__all__ = ["plant_envelope_members"]


@njit(nogil=True)
def plant_envelope_members(x0, winds, hold, dt_dl, sub, p, tables, has_g, g_cmd, has_b, b_cmd, c0, g0, lam, decay,
                           V, Vinv, b, CV, d, pm, amp_coef, grid_start, grid_step, h, warn, first_k, peak, speed,
                           env_out):
    """Every member: the driveline ``sub`` steps per envelope step, then the envelope step (no GIL).

    ``winds`` (members, ceil(K / hold)): each member's raw wind, each sample held over ``hold``
    envelope steps [m/s]."""
    n_mem, n_env = speed.shape
    m = warn.shape[0]
    n_grid = lam.shape[0]
    gains = filter_gains(dt_dl, p)
    y = np.empty(N_OUT)
    env = np.empty(m)
    tmp = np.empty(c0.shape[1], dtype=np.complex128)
    keep = env_out.shape[0] > 0
    for i in range(n_mem):
        x = x0.copy()
        t0 = x0[X_TIME]
        c = c0.copy()
        g = g0
        for r in range(m):
            first_k[i, r] = -1
            peak[i, r] = 0.0
        for k in range(n_env):
            th0 = x[X_THETA]
            for j in range(sub):
                x[X_TIME] = t0 + (k * sub + j) * dt_dl
                plant_step(x, winds[i, k // hold], dt_dl, p, tables, gains, has_g, g_cmd, has_b, b_cmd, y)
            dth = x[X_THETA] - th0
            w = dth / h
            speed[i, k] = w
            gk = min(max(int(round((w - grid_start) / grid_step)), 0), n_grid - 1)
            if gk != g:
                rebase(c, V, Vinv, g, gk, tmp)
                g = gk
            envelope_step(c, g, lam, decay, b, CV, d, pm, amp_coef, h, w, dth, env)
            for r in range(m):
                if env[r] > peak[i, r]:
                    peak[i, r] = env[r]
                if first_k[i, r] < 0 and env[r] >= warn[r]:
                    first_k[i, r] = k
            if keep:
                env_out[i, k, :] = env
