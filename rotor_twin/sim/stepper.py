"""One shaft stepper: a discretised shaft model, its state and its excitation phase.

Every caller that integrates a shaft model goes through :class:`ShaftStepper`: the offline
transient run (:func:`rotor_twin.sim.shaft.run_shaft`, and through it
:func:`rotor_twin.sim.stream.run_transient`) and the live core
(:class:`rotor_twin.twin.core.TwinCore`).  It holds the tables (:mod:`.discrete`), the state
x = [q, q'], the excitation phase of the current state and the working buffers, and calls the
kernel (:func:`rotor_twin.sim.kernel.shaft_steps`) as it is.

Each excitation source s has the phase phi_s = p_s theta + xi_s (p_s its order, xi_s its phase
offset, paper eq. (10)), kept modulo 2 pi: :func:`excitation_phase` is the only place that formula
is written (:func:`excitation_phases` applies it to every source of a model).  An
offline run applies it to the driveline's absolute shaft angle with xi; the live stepper carries
phi from tick to tick and applies it to the angle travelled since the current state, which stays
small however long the twin runs.

At rest (a held speed of exactly 0, so the phase and the excitation are constant) the step map is
the same at every step; once one step has left the state unchanged, bit for bit, it is a fixed
point and every later step at rest would produce the same state and outputs again.
:meth:`ShaftStepper.advance_held` then takes those steps without running the kernel (a parked
turbine's twin costs almost nothing); the first change of speed or state ends it.  Without
excitation at rest the free vibration decays towards zero, which floating point never reaches:
below :data:`REST_STATE_FLOOR` the state is set to zero, a fixed point (on the default model about
12 s after the shaft stops).
"""
import math

import numpy as np

from .discrete import DiscreteShaft
from .kernel import locate, shaft_steps

__all__ = ["ShaftStepper", "excitation_phase", "excitation_phases", "TWO_PI", "REST_STATE_FLOOR"]

TWO_PI = 2.0 * math.pi

REST_STATE_FLOOR = 1e-30
"""At rest without excitation, a state whose every component is below this (in the model's SI
coordinates) is set to exactly zero: the free decay never reaches zero in floating point (it ends
cycling among subnormal numbers), and an amplitude 20 orders of magnitude below an atom is none."""


def excitation_phase(pole_multiple, theta_rad, phase0_rad, out=None):
    """Excitation phase p theta + phi_0 modulo 2 pi [rad] (array in, array out).

    Parameters
    ----------
    pole_multiple : int or float
        p, the excitation's multiple of the shaft speed (or p omega dt with ``theta_rad`` in steps,
        for a held speed).
    theta_rad : ndarray
        Shaft angle [rad] measured from the angle where the phase is ``phase0_rad``.
    phase0_rad : float
        Phase at theta = 0 [rad] (the model's xi for an absolute angle).
    out : ndarray, optional
        Where to write the result (may be ``theta_rad`` itself).
    """
    if out is None:
        return np.mod(pole_multiple * theta_rad + phase0_rad, TWO_PI)
    np.multiply(theta_rad, pole_multiple, out=out)
    out += phase0_rad
    return np.mod(out, TWO_PI, out=out)


def excitation_phases(sources, theta_rad):
    """Phase p_s theta + xi_s modulo 2 pi of every source [rad], shape theta's + (S,), C-contiguous.

    ``sources``: a model's ``excitation`` (tuple of ExcitationSpec); ``theta_rad`` the absolute
    shaft angle [rad].  Column s is :func:`excitation_phase` of source s.
    """
    theta = np.asarray(theta_rad, dtype=float)
    out = np.empty(theta.shape + (len(sources),))
    for s, e in enumerate(sources):
        out[..., s] = excitation_phase(e.pole_multiple, theta, e.phase_rad)
    return out


class ShaftStepper:
    """A discretised shaft model with its state, advanced any number of steps at a time.

    Parameters
    ----------
    disc : DiscreteShaft
        The tables (:func:`~rotor_twin.sim.discrete.discretize`).
    max_steps : int
        Most steps one :meth:`advance` / :meth:`advance_held` call takes (sizes the buffers);
        :meth:`integrate` takes any number.

    Attributes
    ----------
    x : ndarray, shape (2 n,)
        The state [q, q'] (first-order modal states for ``cm``), advanced in place.
    phase_rad : ndarray, shape (S,)
        Phase of each excitation source at the current state [rad], in [0, 2 pi).
    peak_max_n, peak_min_n, peak_abs_n : ndarray, shape (m,)
        Running maximum, minimum and largest magnitude of each output over the steps taken since
        :meth:`reset_peaks`.
    """

    def __init__(self, disc: DiscreteShaft, max_steps=1):
        self.disc = disc
        self.model = disc.model
        self.n = disc.n
        self.m = disc.m
        self.sources = self.model.excitation
        ns = len(self.sources)
        k = max(int(max_steps), 1)
        self.max_steps = k
        self._W = disc.W                        # (grid, rows, columns) view, fetched once
        n2 = 2 * self.n
        self._Wy = [self._W[g, n2:, :] for g in range(disc.n_grid)]    # output rows [C | D] per grid speed
        self._grid = (disc.grid_start_rad_s, disc.grid_step_rad_s, disc.n_grid)
        self._omega = np.empty(k)
        self._amp = np.empty((k, ns))
        self._theta = np.empty(k + 1)           # angles from the current state to each step and the end
        self._phases = np.empty((k + 1, ns))    # each source's phase at each step and the end
        self._ramp = np.arange(k + 1, dtype=float)
        self._held = (None, np.zeros(ns))       # (speed, amplitudes) of the last held-speed advance
        self._y0 = np.zeros((0, self.m))
        self._q0 = np.zeros((0, 2 * self.n))
        self._z = np.zeros(2 * self.n + 2 * ns)
        self._ya = np.empty(self.m)
        self._yb = np.empty(self.m)
        self.peak_max_n = np.empty(self.m)
        self.peak_min_n = np.empty(self.m)
        self.peak_abs_n = np.empty(self.m)
        self.x = np.zeros(2 * self.n)
        self._x_last = np.empty(2 * self.n)
        self._y_last = np.empty((1, self.m))     # the outputs of the last step at rest
        self._rest = None                       # (outputs, |outputs|) of a proven fixed point at rest, else None
        self.rest_steps = 0                     # steps taken at a proven fixed point (without the kernel)
        self.reset()

    def reset(self, x0=None):
        """State ``x0`` (default rest), phase xi at shaft angle 0, peaks cleared."""
        self._rest = None
        if x0 is None:
            self.x[:] = 0.0
        else:
            self.x[:] = x0
        self.phase_rad = np.array([float(e.phase_rad) for e in self.sources])
        self.reset_peaks()

    @property
    def at_rest(self):
        """Whether the state is a proven fixed point at speed 0 (see the module docstring)."""
        return self._rest is not None

    def reset_peaks(self):
        """Clear the running peaks (maximum -inf, minimum +inf, magnitude 0)."""
        self.peak_max_n.fill(-np.inf)
        self.peak_min_n.fill(np.inf)
        self.peak_abs_n.fill(0.0)

    def integrate(self, omega_rad_s, phase_rad, y_out=None, q_out=None, decimate=1, decimate_states=1, levels=128,
                  amplitude_n=None):
        """Take ``len(omega_rad_s)`` steps with the given speeds [rad/s] and excitation phases [rad].

        ``phase_rad`` is (k, S) (or (k,) for one source).  ``y_out`` (k_out, m) receives the
        outputs of every ``decimate``-th step and ``q_out`` (k_q, 2 n) the states of every
        ``decimate_states``-th step (None: not kept); the peaks are updated.  ``amplitude_n`` (k, S)
        is each source's amplitude at each step [N] (default: from the speeds).  The phase
        attribute is left alone (the caller gave the phases).
        """
        self._rest = None
        d = self.disc
        if amplitude_n is None:
            amplitude_n = np.ascontiguousarray(self.model.excitation_amplitude(omega_rad_s), dtype=float)
        shaft_steps(self._W, d.grid_start_rad_s, d.grid_step_rad_s, self.x, omega_rad_s, phase_rad, amplitude_n,
                    self._y0 if y_out is None else y_out, self._q0 if q_out is None else q_out, decimate,
                    decimate_states, self.peak_max_n, self.peak_min_n, self.peak_abs_n, int(levels), d.band)

    def advance(self, omega_rad_s, theta_rad, theta_end_rad, y_out=None):
        """Take ``k = len(omega_rad_s)`` steps along a speed and shaft-angle trajectory.

        Parameters
        ----------
        omega_rad_s, theta_rad : ndarray, shape (k,)
            Speed [rad/s] and shaft angle [rad] at each step; ``theta_rad[0]`` is the angle of
            the current state (any origin: only differences are used).
        theta_end_rad : float
            Shaft angle after the last step [rad]; the phase is carried on to it.
        y_out : ndarray, shape (k, m), optional
            Receives the outputs of every step.
        """
        k = omega_rad_s.shape[0]
        th = self._theta[:k + 1]
        np.subtract(theta_rad, theta_rad[0], out=th[:k])
        th[k] = theta_end_rad - theta_rad[0]
        ph = self._phases[:k + 1]
        for s, e in enumerate(self.sources):
            excitation_phase(e.pole_multiple, th, self.phase_rad[s], out=ph[:, s])
        self.integrate(omega_rad_s, ph[:k], y_out)
        self.phase_rad = ph[k].copy()

    def advance_held(self, omega_rad_s, k, y_out=None):
        """Take ``k`` steps at the speed ``omega_rad_s`` [rad/s] (held), the angle advancing omega dt per step.

        At a speed of 0 the last step is taken on its own: when it leaves the state unchanged (bit
        for bit), the state is a fixed point, and later calls at 0 take their steps without the
        kernel, with the same outputs and peaks the kernel would give (see the module docstring).
        """
        if k <= 0:
            return
        rest = omega_rad_s == 0.0
        if rest and self._rest is not None:
            y, y_abs = self._rest
            if y_out is not None:
                y_out[:k] = y
            np.maximum(self.peak_max_n, y, out=self.peak_max_n)
            np.minimum(self.peak_min_n, y, out=self.peak_min_n)
            np.maximum(self.peak_abs_n, y_abs, out=self.peak_abs_n)
            self.rest_steps += k
            return
        om = self._omega[:k]
        om.fill(omega_rad_s)
        amp = self._amp[:k]
        amp[:] = self._held_amplitude(omega_rad_s)
        # theta_j = j omega dt, so p theta_j = j (p omega dt): each source's phase step is formed once
        ph = self._phases[:k + 1]
        for s, e in enumerate(self.sources):
            excitation_phase(e.pole_multiple * omega_rad_s * self.disc.dt_s, self._ramp[:k + 1], self.phase_rad[s],
                             out=ph[:, s])
        if not rest:
            self.integrate(om, ph[:k], y_out, amplitude_n=amp)
            self.phase_rad = ph[k].copy()
            return
        if k > 1:                               # at rest: all but the last step, then the last on its own
            self.integrate(om[:k - 1], ph[:k - 1], None if y_out is None else y_out[:k - 1], amplitude_n=amp[:k - 1])
        self._x_last[:] = self.x
        self.integrate(om[k - 1:], ph[k - 1:k], self._y_last, amplitude_n=amp[k - 1:])
        if y_out is not None:
            y_out[k - 1] = self._y_last[0]
        self.phase_rad = ph[k].copy()
        if np.array_equal(self._x_last.view(np.int64), self.x.view(np.int64)):   # bit for bit: a fixed point
            y = self._y_last[0].copy()
            self._rest = (y, np.abs(y))
        elif not amp[0].any() and np.abs(self.x).max() < REST_STATE_FLOOR:          # decayed: zero from the next step
            self.x[:] = 0.0

    def _held_amplitude(self, omega_rad_s):
        """Each source's amplitude (S,) at a held speed, evaluated once per speed (the same ufunc, so the same bits)."""
        w, a = self._held
        if w != omega_rad_s:
            self._omega[0] = omega_rad_s
            a = np.array(self.model.excitation_amplitude(self._omega[:1])[0], dtype=float)
            self._held = (omega_rad_s, a)
        return a

    def outputs(self, omega_rad_s):
        """Outputs (bearing forces, then elastic parts if tabulated) [N] of the current state at a speed.

        Includes the feedthrough D u of the excitation (the ``cm`` model's residual).  Returns an
        internal buffer, shape (m,): valid until the next call.
        """
        start, step, n_grid = self._grid
        i, t = locate(omega_rad_s, start, step, n_grid)
        n2 = 2 * self.n
        a = self._held_amplitude(omega_rad_s)
        z = self._z
        z[:n2] = self.x
        for s in range(len(self.sources)):           # scalar ufuncs per source, as for one source
            ph = float(self.phase_rad[s])
            z[n2 + 2 * s] = a[s] * np.cos(ph)
            z[n2 + 2 * s + 1] = a[s] * np.sin(ph)
        ya = self._ya
        np.matmul(self._Wy[i], z, out=ya)
        if t != 0.0:
            yb = self._yb
            np.matmul(self._Wy[i + 1], z, out=yb)
            ya *= 1.0 - t
            yb *= t
            ya += yb
        return ya
