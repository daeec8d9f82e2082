"""The shaft's response as complex envelopes: the same model on steps of tens of milliseconds.

With one excitation source of phase phi = p theta + xi and u = F(Omega) [cos phi, sin phi] =
Re(F (1, -i) e^{i phi}), write the state as x = Re(z e^{i phi}).  Then

    z' = (A(Omega) - i phi' I) z + B(Omega) (1, -i) F(Omega)

gives a solution of x' = A x + B u for *any* speed history: the substitution is exact, not an
averaging.  In the steady state at a constant speed z is constant, z* = -(A - i p Omega)^-1 B U,
and |C z*| is the harmonic amplitude of each bearing force; a passage through a resonance builds
z up at the rate the mode's damping allows.  Because z varies on the time scale of the speed and
the modes' decay (seconds), not of the 200x excitation (20 Hz at 6.6 rpm), it can be stepped at
h = tens of milliseconds: in the modal coordinates c of A(Omega_g) = V diag(lambda) V^-1 at the
nearest grid speed Omega_g, over a step with the speed held and the excitation phase advancing by
the exact d_phi,

    c_j <- e^{lambda_j h - i d_phi} c_j + (e^{lambda_j h - i d_phi} - 1) / (lambda_j - i d_phi / h) b_j F,

exact for a speed constant over the step.  The eigenvalues are those of the nearest grid speed,
but the detuning p Omega is the exact one, so a resonance sits where Im lambda_j(Omega_g) = p
Omega: with p = 200 and mode frequencies that change slowly with speed, the grid step (0.25 rpm)
moves it by well under 0.01 rpm.  When the speed crosses into another grid cell, c is carried
over through the state, c' = V_g'^-1 V_g c (no mode tracking is needed).

The *envelope* of a bearing force is |w|, w = C V c + D (1, -i) F: the amplitude the force
reaches over an excitation cycle (exact in the steady state; a transient's free vibration adds
to it as a beat).  Which complex z represents a given real state x0 is a choice (z and z + i r
e^{-i phi} with real r give the same x); the start takes the analytic one: each mode pair's
positive-frequency half, doubled, for the state less its steady response at the current speed
(:meth:`EnvelopeTables.start`), so that a free vibration's envelope is its amplitude, not its
instantaneous value, and the steady part's is the harmonic amplitude from the first step on.
Several sources add their envelopes (an upper bound of the total; exact for one source, the
models shipped).

:func:`envelope_steps` is the numba kernel (``nogil``: a worker thread runs it beside the twin's
ticks); :class:`EnvelopeTables` builds the tables once per model.
"""
import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit
from ..reduction import ReducedModel
from ..units import RPM_TO_RAD_S

__all__ = ["EnvelopeTables", "build_envelope_tables", "envelope_steps", "envelope_step", "rebase",
           "ENVELOPE_GRID_STEP_RPM"]

ENVELOPE_GRID_STEP_RPM = 0.25
"""Speed grid of the modal tables [rpm] (the eigenvalues change slowly with speed; the detuning is exact)."""


@dataclass(frozen=True, eq=False)
class EnvelopeTables:
    """Modal decomposition of a shaft model on a uniform speed grid, for :func:`envelope_steps`.

    Attributes
    ----------
    grid_start_rad_s, grid_step_rad_s : float
        Grid speeds ``start + g step``, g = 0 .. G-1 [rad/s].
    lam : ndarray, complex, shape (G, N)
        Eigenvalues of A at each grid speed [1/s].
    V, Vinv : ndarray, complex, shape (G, N, N)
        Right eigenvectors (columns) and their inverse.
    b : ndarray, complex, shape (G, S, N)
        V^-1 B (1, -i) of each source per newton of its amplitude.
    CV : ndarray, complex, shape (G, m, N)
        The bearing forces' map C V.
    d : ndarray, complex, shape (G, S, m)
        D (1, -i) per newton (the feed-through; zero for the second-order models).
    pole_multiples : ndarray, shape (S,)
        p_s of each source.
    amp_coef : ndarray, shape (S, 2)
        F_s(Omega) = amp_coef[s, 0] + amp_coef[s, 1] Omega^2 [N] (the ``constant`` and
        ``speed_squared`` laws, exactly).
    """

    grid_start_rad_s: float
    grid_step_rad_s: float
    lam: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    b: np.ndarray
    CV: np.ndarray
    d: np.ndarray
    pole_multiples: np.ndarray
    amp_coef: np.ndarray

    @property
    def n_grid(self):
        return self.lam.shape[0]

    @property
    def n_state(self):
        return self.lam.shape[1]

    @property
    def m(self):
        return self.CV.shape[1]

    @property
    def nbytes(self):
        return sum(a.nbytes for a in (self.lam, self.V, self.Vinv, self.b, self.CV, self.d))

    def grid_index(self, omega_rad_s):
        """Nearest grid point of a speed [rad/s] (clamped to the grid)."""
        g = int(round((float(omega_rad_s) - self.grid_start_rad_s) / self.grid_step_rad_s))
        return min(max(g, 0), self.n_grid - 1)

    def decay(self, h_s):
        """exp(lambda h) of every mode at every grid speed for a step ``h_s`` [s], shape (G, N)."""
        return np.exp(self.lam * float(h_s))

    def start(self, x0, phase_rad, omega_rad_s):
        """Envelope coordinates (S, N) complex and the grid index of a real state ``x0`` (N,).

        ``phase_rad`` (S,) is each source's excitation phase at ``x0`` [rad].  The state is split
        into the steady response at ``omega_rad_s`` (each source's c* = -b F / (lambda - i p
        Omega), exactly what :func:`envelope_step` holds at that speed) and the rest, a free
        vibration, which goes into source 0's envelope as the analytic signal of its modes (each
        oscillating pair's positive-frequency half doubled, real modes as they are).  Either way
        Re(sum_s V c_s e^{i phi_s}) = x0 exactly; the split makes |C V c| each force's amplitude
        from the first step on, where putting all of x0 into the analytic signal would leave the
        negative-frequency half of the steady response beating in the envelope until it decays.
        """
        g = self.grid_index(omega_rad_s)
        w = float(omega_rad_s)
        S = len(self.pole_multiples)
        lam = self.lam[g]
        c = np.zeros((S, self.n_state), dtype=complex)
        rest = np.asarray(x0, dtype=float).astype(complex)
        for s in range(S):
            f = self.amp_coef[s, 0] + self.amp_coef[s, 1] * w * w
            nu = lam - 1j * self.pole_multiples[s] * w
            c[s] = -self.b[g, s] * f / nu
            rest -= (self.V[g] @ c[s] * np.exp(1j * float(phase_rad[s]))).real
        m0 = self.Vinv[g] @ rest.real
        im = lam.imag
        tol = 1e-9 * np.abs(lam).max()
        c[0] += np.where(im > tol, 2.0 * m0, np.where(im < -tol, 0.0, m0)) * np.exp(-1j * float(phase_rad[0]))
        return c, g


def _amp_coef(model: ReducedModel):
    coef = np.zeros((model.n_sources, 2))
    for s, e in enumerate(model.excitation):
        if e.law == "constant":
            coef[s, 0] = e.amplitude_n
        else:
            coef[s, 1] = e.amplitude_n / (e.reference_speed_rpm * RPM_TO_RAD_S) ** 2
        probe = np.array([0.3, 1.1])                  # the law as the model evaluates it, checked once
        if not np.allclose(coef[s, 0] + coef[s, 1] * probe ** 2, e.amplitude_at(probe), rtol=1e-12, atol=0.0):
            raise ValueError(f"excitation {e.name!r}: law {e.law!r} is not a + b Omega^2")
    return coef


def build_envelope_tables(model: ReducedModel, max_speed_rad_s, grid_step_rad_s=None) -> EnvelopeTables:
    """Eigen-decompose the model's A(Omega) on a grid 0 .. ``max_speed_rad_s`` [rad/s].

    ``grid_step_rad_s`` None: :data:`ENVELOPE_GRID_STEP_RPM`.  About 0.2 s and 7 MB for the
    default 24-mode SDE model up to 25.7 rpm.
    """
    h = float(grid_step_rad_s or ENVELOPE_GRID_STEP_RPM * RPM_TO_RAD_S)
    speeds = h * np.arange(int(math.ceil(max(float(max_speed_rad_s), h) / h - 1e-9)) + 1)
    S = model.n_sources
    N = model.n_states
    units = np.zeros((2 * S, S), dtype=complex)
    for s in range(S):
        units[2 * s, s], units[2 * s + 1, s] = 1.0, -1.0j
    G = len(speeds)
    lam = np.empty((G, N), dtype=complex)
    V = np.empty((G, N, N), dtype=complex)
    Vinv = np.empty((G, N, N), dtype=complex)
    b = np.empty((G, S, N), dtype=complex)
    CV = np.empty((G, model.n_outputs, N), dtype=complex)
    d = np.empty((G, S, model.n_outputs), dtype=complex)
    for g, w in enumerate(speeds):
        ss = model.state_space(w)
        lam[g], V[g] = np.linalg.eig(ss.A)
        Vinv[g] = np.linalg.inv(V[g])
        b[g] = (Vinv[g] @ (ss.B @ units)).T
        CV[g] = ss.C @ V[g]
        d[g] = (ss.D @ units).T
    return EnvelopeTables(0.0, h, lam, V, Vinv, b, CV, d, model.pole_multiples.copy(), _amp_coef(model))


@njit(nogil=True)
def rebase(c, V, Vinv, g_from, g_to, tmp):
    """Carry envelope coordinates c (S, N) from grid point ``g_from``'s modes to ``g_to``'s, in place."""
    S, N = c.shape
    for s in range(S):
        for i in range(N):
            acc = 0j
            for j in range(N):
                acc += V[g_from, i, j] * c[s, j]
            tmp[i] = acc
        for i in range(N):
            acc = 0j
            for j in range(N):
                acc += Vinv[g_to, i, j] * tmp[j]
            c[s, i] = acc


@njit(nogil=True)
def envelope_step(c, g, lam, decay, b, CV, d, p, amp_coef, h, omega, dtheta, env):
    """One step of length ``h`` [s] at the held speed ``omega`` [rad/s] with the shaft angle advancing
    ``dtheta`` [rad], in grid point ``g``'s modes; ``decay`` (G, N) is exp(lam h) (:meth:`EnvelopeTables.decay`).
    ``env`` (m,) receives each force's envelope [N] after the step."""
    S, N = c.shape
    m = env.shape[0]
    env[:] = 0.0
    for s in range(S):
        dphi = p[s] * dtheta
        f = amp_coef[s, 0] + amp_coef[s, 1] * omega * omega
        nu_im = dphi / h
        rot = complex(math.cos(dphi), -math.sin(dphi))
        for j in range(N):
            lj = lam[g, j]
            e = decay[g, j] * rot
            nu = complex(lj.real, lj.imag - nu_im)
            if abs(nu) * h > 1e-8:
                gain = (e - 1.0) / nu
            else:
                gain = complex(h, 0.0)
            c[s, j] = e * c[s, j] + gain * b[g, s, j] * f
        for r in range(m):
            acc = d[g, s, r] * f
            for j in range(N):
                acc += CV[g, r, j] * c[s, j]
            env[r] += abs(acc)


@njit(nogil=True)
def envelope_steps(c, g, lam, decay, V, Vinv, b, CV, d, p, amp_coef, grid_start, grid_step, h, omega, dtheta, env_out):
    """Advance envelope coordinates ``c`` (S, N) over ``k = len(omega)`` steps of ``h`` [s], in place.

    ``omega`` (k,) is the speed held over each step [rad/s] and ``dtheta`` (k,) the angle each step
    advances [rad]; ``env_out`` (k, m) receives each bearing force's envelope after each step [N].
    ``g`` is the grid point whose modes ``c`` is in; ``decay`` = :meth:`EnvelopeTables.decay` of ``h``.
    Returns the grid point after the last step.
    """
    n_grid = lam.shape[0]
    tmp = np.empty(c.shape[1], dtype=np.complex128)
    for k in range(omega.shape[0]):
        gk = int(round((omega[k] - grid_start) / grid_step))
        gk = min(max(gk, 0), n_grid - 1)
        if gk != g:
            rebase(c, V, Vinv, g, gk, tmp)
            g = gk
        envelope_step(c, g, lam, decay, b, CV, d, p, amp_coef, h, omega[k], dtheta[k], env_out[k])
    return g
