"""The speed-scheduled Kalman filter on a reduced shaft model, in two variants.

``steady`` (the default): the steady-state gains of each grid speed (:func:`.tables.build_tables`,
discrete Riccati equation), blended at the running speed as the one-step maps are; the force and
amplitude covariances are the grid speeds' steady-state ones, blended.  ``full``: the covariance
P is propagated and updated every step (Joseph form where a source is held), so it is the exact
time-varying Kalman filter of the blended system, and its covariances follow transients (start-up,
speed changes).  The state z = [x, b] and the meaning of b are those of :mod:`.tables`.

Why ``steady`` is the default (``python tools/bench/estimator.py``, 2-core AMD EPYC at load 7-14):
a step (update, prediction, outputs) takes 1.0-2.1 us on SDE 20 and 0.9-1.3 us on cm 40 (dense
column products; the cm transition from its nonzeros), against 27-90 us for ``full``, while the
estimates agree to 1e-4 of each force's RMS and 1e-4 in amplitude once settled (after about 5 s at
8.6 rpm).  ``full`` costs 10-20 % of a core at 2000 steps/s, ``steady`` under 1.5 %.  Its
covariances are the converged ones from the first step, so start it with ``settle_steps``.

Time is passed in: each call gets the speeds, shaft angles and samples of K steps.  Per step the
filter updates with the samples of y_k it has, reports the a posteriori estimates, then predicts to
step k + 1.

**Partial rows and the gate.**  y[k, i] = NaN (or inf) means sensor i has no sample at step k.  A
step updates with the d samples it uses (``EstimateBatch.used``; the NIS is chi-square with d =
``nis_dof`` degrees of freedom): ``full`` by the exact update with the rows H_s and block R_s of
those sensors; ``steady`` by the subset's gain from the blended steady-state prior,
K_s = P H_s^T (H_s P H_s^T + R_s)^-1, with its posterior (Joseph form) for the step's force and
amplitude covariances.  A full row takes the blended steady-state gains as before (bitwise), an
all-absent row is prediction only.  With ``gate_sigma`` each sample is first tested on its own,
nu_i^2 / S_ii against gate_sigma^2 (S the a priori innovation covariance: blended steady-state, or
the step's own in ``full``); one beyond it is rejected (``EstimateBatch.rejected``) and the step
goes on as if it had not come.  The gate waits for ``settle_steps``.  A gate rejects what the model
does not explain, so a fault (a bearing's stiffness) can be gated away as well as a bad sample: the
live twin reports the rejected counts per sensor, and a sensor rejected for long is a model-fit
question, not a sensor one.  The gate costs m comparisons a step.  Interleaved with the loop
before partial rows (80 rounds, load 12-14), a full-row step of the compiled loop takes 1.02-1.04
times as long on SDE 20 and 1.00-1.01 on cm 40, with or without the gate (min and median ratios),
and a ``run()`` call pays about 3 us more Python and argument-dispatch overhead (21 to 24 us for
one step; 1.08 times the per-step cost of a 20-step tick).

**A stale sensor** (one of four silent for long; ``python tools/bench/estimator.py --stale``, 10 MW
shaft, accelerometers x, y at bearings 2 and 3, 8.6 rpm, 1 s settling, each sensor silent over the
last 5 s, load 15-17).  Against ``full`` without that sensor (which reaches the subset's Riccati
limit within 0.2 % by then), the steady variant's partial-row force stds are 0.69-1.00 of the exact
ones (SDE 20: down to 0.76, cm 40: down to 0.69; bearing 2's sensors matter most, and the channels
of their axis), as the prior of all four sensors claims more than three can give, and its estimates
differ by up to 1.4e-2 (SDE 20) and 1.9e-2 (cm 40) of each force's RMS in the last second.  Beyond
the 20 % this is allowed, so :meth:`KalmanEstimator.set_active` gives ``steady`` the steady state
of the subset (:func:`.tables.subset_tables`, cached per mask): the stds are then 0.998-1.002 of
``full``'s and the estimates within 7e-4 of RMS after the switch's transient (within 1.1e-2 over
it).  Building it costs a Riccati solve per grid speed, 5-11 ms on SDE 20 and cm 40 at load 3
(15-21 ms at load 15), i.e. about 0.5 s for a 0-12 rpm grid of 0.25 rpm: the live node calls it
off the tick path (its worker) when a sensor turns STALE, and back with all True when it returns.
Meanwhile, and for short gaps, the partial-row path runs (about 10 times the full-row step: a gain
solved per step; ``set_active`` brings it back to the full-row cost).
"""
from dataclasses import dataclass

import numpy as np

from ._kernels import run_all
from .plant import rotation
from .tables import FilterTables, subset_tables

__all__ = ["KalmanEstimator", "EstimateBatch", "EstimatorSnapshot", "VARIANTS", "SPARSE_BELOW"]

VARIANTS = ("steady", "full")

SPARSE_BELOW = 0.5
"""The steady variant takes the transition from its nonzeros when fewer than this share of it are nonzero
(``cm``'s block-diagonal modal part: the step is then O(n) in the states)."""


@dataclass(frozen=True)
class EstimateBatch:
    """Estimates of K steps (a posteriori, i.e. after the step's sample), S sources, mf forces, m sensors.

    Attributes
    ----------
    forces_n, force_std_n : (K, mf)
        Bearing forces and their standard deviations [N], rows as ``FilterTables.force_labels``.
    amplitude_n, amplitude_std_n : (K, S)
        Each source's force amplitude alpha F_s(Omega) and its std [N].
    amplitude_factor : (K, S)
        alpha, the amplitude relative to the model file's law [-].
    phase_rad, phase_std_rad : (K, S)
        Each source's phase xi_s + delta_s in (-pi, pi] and its std [rad].
    a : (K, S, 2)
        The cos/sin amplitude factors [alpha cos delta, alpha sin delta] [-].
    innovations : (K, m)
        y_k - H z_k^- [sensor units] (NaN where there was no sample; a rejected sample's is the one that
        failed the gate).
    nis : (K,)
        Normalised innovation squared nu^T S^-1 nu over the samples used [-] (NaN where none).
    used : (K, m) bool
        The sample was used in the update.
    rejected : (K, m) bool
        The sample failed the gate (``gate_sigma``); never set for an absent (NaN, inf) one.
    nis_dof : (K,) int
        Samples used: the NIS is chi-square with this many degrees of freedom (0 where NaN).
    """

    forces_n: np.ndarray
    force_std_n: np.ndarray
    amplitude_n: np.ndarray
    amplitude_std_n: np.ndarray
    amplitude_factor: np.ndarray
    phase_rad: np.ndarray
    phase_std_rad: np.ndarray
    a: np.ndarray
    innovations: np.ndarray
    nis: np.ndarray
    used: np.ndarray
    rejected: np.ndarray
    nis_dof: np.ndarray


FIELDS = tuple(EstimateBatch.__dataclass_fields__)


@dataclass(frozen=True)
class EstimatorSnapshot:
    """The mutable state of a :class:`KalmanEstimator` (read-only copies): the a priori state z (n,), its
    covariance P (n, n) (``full``, and ``steady`` while settling) and the settling steps left."""

    z: np.ndarray
    P: np.ndarray
    settle_left: int


class KalmanEstimator:
    """Kalman filter over :class:`FilterTables` (the one small mutable state: z and, for ``full``, P).

    Parameters
    ----------
    tables : FilterTables
    variant : {"steady", "full"}
    omega0_rad_s, theta0_rad : float
        Speed [rad/s] and shaft angle [rad] at the first step, for the initial state: x = 0 and
        the nominal excitation (a = [1, 0]), P = the steady-state x-covariance there with
        ``noise.initial_amplitude_std`` on the amplitude factors.
    settle_steps : int
        ``steady``: run the full covariance update for this many first steps, then the
        steady-state gains (keeping z).  The steady-state gain of a converged filter is slow to pull
        a wrong initial excitation in, and its covariances claim convergence from the first step;
        the full update locks the phase in about 0.2 s and reports honest covariances meanwhile
        (10 MW shaft, 8.6 rpm: both variants agree to 1e-4 of the force RMS after 5 s).
        Both variants: the gate is off during these steps.
    gate_sigma : float or None
        Per-sample Mahalanobis gate, > 0: a sample whose innovation has nu_i^2 > gate_sigma^2 S_ii
        (S the a priori innovation covariance, blended steady-state or the step's own) is rejected,
        i.e. not used in that step (robot_localization's per-sensor rejection threshold).  None: no gate.
        Start with ``settle_steps``: the initial x = 0 is far from a running machine's state (600
        sigma on the 10 MW shaft), and a gate from the first step would reject every sample and keep
        it there.
    """

    def __init__(self, tables: FilterTables, variant="steady", omega0_rad_s=0.0, theta0_rad=0.0, settle_steps=0,
                 gate_sigma=None):
        if variant not in VARIANTS:
            raise ValueError(f"variant: {variant!r} is not one of {', '.join(VARIANTS)}")
        if not (isinstance(settle_steps, (int, np.integer)) and settle_steps >= 0):
            raise ValueError(f"settle_steps: must be an integer >= 0, got {settle_steps!r}")
        if gate_sigma is not None and not (isinstance(gate_sigma, (int, float, np.integer, np.floating))
                                           and np.isfinite(gate_sigma) and gate_sigma > 0):
            raise ValueError(f"gate_sigma: must be None or a finite number > 0, got {gate_sigma!r}")
        self.gate_sigma = None if gate_sigma is None else float(gate_sigma)
        self._gate2 = 0.0 if gate_sigma is None else float(gate_sigma) ** 2
        self.settle_left = int(settle_steps)
        self.tables = tables
        self.variant = variant
        tb = tables
        N, S = tb.n_x, tb.n_sources
        self.z = np.zeros(tb.n_aug)
        for s, (p, xi) in enumerate(zip(tb.orders, tb.phases_rad)):
            self.z[N + 2 * s:N + 2 * s + 2] = rotation(p * theta0_rad + xi) @ np.array([1.0, 0.0])
        j, t = tb.weights(omega0_rad_s)
        P = (1 - t) * tb.P_prior[j] + t * tb.P_prior[j + 1]
        P[N:, :] = 0.0
        P[:, N:] = 0.0
        P[N:, N:] = tb.noise.initial_amplitude_std ** 2 * np.eye(2 * S)
        self.P = np.ascontiguousarray(P)
        self._hold = np.repeat(~tb.identified, 2, axis=1)
        self._hold = np.ascontiguousarray(np.hstack([np.zeros((tb.n_grid, N), dtype=bool), self._hold]))
        self._orders = np.array(tb.orders, dtype=float)
        self._phases = np.array(tb.phases_rad, dtype=float)
        self._amp = np.ascontiguousarray(tb.amplitudes_n, dtype=float)
        nz = np.any(tb.F != 0.0, axis=0)                 # the transition's nonzeros at any grid speed
        self.sparse = bool(nz.mean() < SPARSE_BELOW)
        rows, cols = np.nonzero(nz)
        self._rowptr = np.searchsorted(rows, np.arange(tb.n_aug + 1)).astype(np.int64)
        self._cols = cols.astype(np.int64)
        self._Fs = np.ascontiguousarray(tb.F[:, rows, cols])
        self._Ft = np.ascontiguousarray(tb.F.transpose(0, 2, 1))
        self._c = {k: np.ascontiguousarray(getattr(tb, k)) for k in ("F", "K", "H", "Hf", "S_inv", "Q", "R")}
        every = np.ones(tb.H.shape[1], dtype=bool)
        self._subsets = {every.tobytes(): self._steady_arrays(tb, every)}
        self._sel = (every, self._subsets[every.tobytes()])     # (active mask, steady arrays): swapped as one

    @property
    def active(self):
        """(m,) bool, the sensors taken (:meth:`set_active`); a copy."""
        return self._sel[0].copy()

    def _steady_arrays(self, tb, mask):
        """The steady loop's tables of the sensors in ``mask`` (K and S_inv zero outside them)."""
        m, rows = len(mask), np.flatnonzero(mask)
        K = np.zeros((tb.n_grid, tb.n_aug, m))
        K[:, :, rows] = tb.K
        S_inv = np.zeros((tb.n_grid, m, m))
        S_inv[:, rows[:, None], rows[None, :]] = tb.S_inv
        sdiag = np.zeros((tb.n_grid, m))
        sdiag[:, rows] = np.einsum("gij,gjk,gik->gi", tb.H, tb.P_prior, tb.H) + np.diag(tb.R)
        N = tb.n_x
        return dict(K=np.ascontiguousarray(K), S_inv=np.ascontiguousarray(S_inv), sdiag=np.ascontiguousarray(sdiag),
                    Pm=np.ascontiguousarray(tb.P_prior),
                    fvar=np.ascontiguousarray(np.einsum("gij,gjk,gik->gi", tb.Hf, tb.P_post, tb.Hf)),
                    Pb=np.ascontiguousarray(tb.P_post[:, N:, N:]))

    def set_active(self, mask):
        """Take only the sensors in ``mask`` (m,) bool; the others' samples are treated as absent.

        ``steady``: a step using every active sensor then takes the steady-state gains of that subset
        (:func:`.tables.subset_tables`, built on the first call for a mask and cached): what a
        sensor that stays STALE needs, as the steady-state prior of all m sensors under-states the
        covariances without it (module docstring).  Building costs a Riccati solve per grid speed, so
        call it off the tick path: it may run in another thread than :meth:`run`, as it builds first and
        then swaps the mask and its tables in one assignment (a run sees either the old or the new
        set).  ``full``: only the mask (its covariance is exact anyway).  An all-True mask returns to
        the tables given; an all-False one makes every step prediction only.
        """
        mask = np.asarray(mask, dtype=bool).reshape(-1)
        m = self.tables.H.shape[1]
        if mask.shape != (m,):
            raise ValueError(f"mask: expected {m} booleans (one per sensor), got shape {mask.shape}")
        key = mask.tobytes()
        base = self._subsets[np.ones(m, dtype=bool).tobytes()]
        if self.variant != "steady" or not mask.any():
            arrays = base                                  # not used by full, nor without sensors
        else:
            if key not in self._subsets:
                self._subsets[key] = self._steady_arrays(subset_tables(self.tables, mask), mask)
            arrays = self._subsets[key]
        self._sel = (mask.copy(), arrays)

    def snapshot(self) -> EstimatorSnapshot:
        """A read-only copy of the mutable state, for :meth:`restore` (the active set is not part of it)."""
        z, P = self.z.copy(), self.P.copy()
        z.flags.writeable = False
        P.flags.writeable = False
        return EstimatorSnapshot(z, P, int(self.settle_left))

    def restore(self, snap: EstimatorSnapshot):
        """Go back to a :meth:`snapshot`: the next :meth:`run` continues from it exactly."""
        if snap.z.shape != self.z.shape or snap.P.shape != self.P.shape:
            raise ValueError(f"snap: a snapshot of {snap.z.shape[0]} states for an estimator of {self.z.shape[0]}")
        self.z = np.array(snap.z)
        self.P = np.ascontiguousarray(snap.P).copy()
        self.settle_left = int(snap.settle_left)

    def blends(self, omega_rad_s):
        """(js (K,) int64, ts (K,)) grid blends of the speeds [rad/s]."""
        tb = self.tables
        g = (np.asarray(omega_rad_s, dtype=float) - tb.grid_start_rad_s) / tb.grid_step_rad_s
        g = np.clip(g, 0.0, tb.n_grid - 1)
        js = np.minimum(g.astype(np.int64), tb.n_grid - 2)
        return js, g - js

    def run(self, omega_rad_s, theta_rad, y) -> EstimateBatch:
        """Filter K steps: speeds (K,) [rad/s], shaft angles at the steps (K,) [rad], samples (K, m) [SI], NaN
        where a sensor has none."""
        if self.settle_left:
            omega_rad_s, theta_rad = np.atleast_1d(omega_rad_s), np.atleast_1d(theta_rad)
            y = np.asarray(y, dtype=float).reshape(len(omega_rad_s), -1)
            k = min(self.settle_left, len(omega_rad_s))
            self.settle_left -= k
            first = self._run(omega_rad_s[:k], theta_rad[:k], y[:k], full=True, gate2=0.0)
            if k == len(omega_rad_s):
                return first
            rest = self._run(omega_rad_s[k:], theta_rad[k:], y[k:], full=self.variant == "full")
            return EstimateBatch(*(np.concatenate([getattr(first, f), getattr(rest, f)]) for f in FIELDS))
        return self._run(omega_rad_s, theta_rad, y, full=self.variant == "full")

    def _run(self, omega_rad_s, theta_rad, y, full, gate2=None):
        tb, c = self.tables, self._c
        active, st = self._sel
        omega = np.ascontiguousarray(omega_rad_s, dtype=float).reshape(-1)
        theta = np.ascontiguousarray(theta_rad, dtype=float).reshape(-1)
        Y = np.ascontiguousarray(y, dtype=float)
        Kn, m, S = len(omega), c["H"].shape[1], tb.n_sources
        if Y.shape != (Kn, m) or theta.shape != omega.shape:
            raise ValueError(f"y: expected ({Kn}, {m}) samples and {Kn} angles, got {Y.shape} and {theta.shape}")
        mf = c["Hf"].shape[1]
        nu, f, fvar = np.empty((Kn, m)), np.empty((Kn, mf)), np.empty((Kn, mf))
        nis, b, Pb = np.empty(Kn), np.empty((Kn, 2 * S)), np.empty((Kn, 2 * S, 2 * S))
        a = np.empty((Kn, S, 2))
        used, rejected, dof = np.empty((Kn, m), dtype=bool), np.empty((Kn, m), dtype=bool), np.empty(Kn, dtype=np.int64)
        alpha, phase, s_alpha, s_phase, amp = (np.empty((Kn, S)) for _ in range(5))
        F = c["F"] if full else self._Ft
        self.P = run_all(not full, self.z, self.P, F, st["K"], c["H"], c["Hf"], st["S_inv"], c["Q"],
                         c["R"], self._hold, st["fvar"], st["Pb"], self._amp, tb.grid_start_rad_s, tb.grid_step_rad_s,
                         self._orders, self._phases, omega, theta, Y, tb.n_x, nu, nis, f, fvar, b, Pb, a, alpha, phase,
                         s_alpha, s_phase, amp, self.sparse, self._Fs, self._rowptr, self._cols, st["Pm"], st["sdiag"],
                         active, self._gate2 if gate2 is None else gate2, used, rejected, dof)
        np.sqrt(np.maximum(fvar, 0.0, out=fvar), out=fvar)
        return EstimateBatch(forces_n=f, force_std_n=fvar, amplitude_n=alpha * amp, amplitude_std_n=s_alpha * amp,
                             amplitude_factor=alpha, phase_rad=phase, phase_std_rad=s_phase, a=a, innovations=nu,
                             nis=nis, used=used, rejected=rejected, nis_dof=dof)
