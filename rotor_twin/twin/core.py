"""The live twin without ROS: integrate every step due up to a target time, on a fixed step.

``advance(t_target_ns, ...)`` is the pure step the node calls on each tick with the node's clock
(wall time or /clock): it integrates ``(t_target - t) // dt`` steps, so a late tick never loses
simulated time, and returns the outputs at the new time plus the largest |force| seen during the
tick.  Time is integer nanoseconds (ROS time): the state lies at ``t0_ns + k dt_ns`` exactly, so a
bag stamped with wall-clock time (1.7e18 ns) steps exactly as one starting at 0.  Float seconds
appear only relative to the twin's epoch (``TickOutput.t_s``), for the monitors and for people.

In ``follow`` mode the shaft speed is an input (held over the tick); in
``plant`` mode the driveline (aerodynamics, built-in or external controllers) is integrated on
the same steps and produces the speed.  Tables and buffers are built once at start-up; nothing is
re-reduced or re-discretised per tick.
"""
from dataclasses import dataclass

import numpy as np

from ..driveline import DrivelineBatch, DrivelineParams
from ..reduction import ReducedModel
from ..sim.discrete import discretize
from ..sim.shaft import warm_up
from ..sim.stepper import TWO_PI, ShaftStepper
from ._samples import steps_at
from .modes import Mode

__all__ = ["TickOutput", "TwinCore", "StepHistory", "CoreSnapshot"]


@dataclass(frozen=True, eq=False)
class TickOutput:
    """What one tick produced (all SI).

    Attributes
    ----------
    t_ns : int
        Simulated time reached [ns, ROS time], on the step grid.
    t_s : float
        The same, in seconds since the core's epoch (its first time), for monitors and text.
    steps : int
        Steps integrated in this tick.
    omega_rad_s, theta_rad : float
        Shaft speed and angle at ``t_s`` (the angle is kept modulo 2 pi).
    forces_n : ndarray, shape (m,)
        Bearing forces at ``t_s`` (b1 fx, b1 fy, b2 fx, ...).
    peak_abs_n : ndarray, shape (m,)
        Largest |force| of each output over the tick's steps.
    q, qdot : ndarray, shape (n,)
        Model coordinates and their rates: views of the state, valid until the next tick (copy
        them to keep them).
    plant : dict or None
        Plant mode: pitch_rad, gen_torque_n_m, power_w, wind_filtered_m_s.
    step_forces_n : ndarray, shape (steps, m), or None
        With ``record_steps``: the bearing forces of every step of the tick (the states before
        each step; the next tick starts with ``forces_n``).  A view, valid until the next tick.
    at_rest : bool
        Every step of the tick was taken at a proven fixed point of the shaft held at speed 0
        (:class:`~rotor_twin.sim.stepper.ShaftStepper`): the state, the forces, the peaks and every
        step's forces are those of the previous tick, bit for bit.  ``forces_n`` and
        ``peak_abs_n`` are then shared read-only arrays.
    """

    t_ns: int
    t_s: float
    steps: int
    omega_rad_s: float
    theta_rad: float
    forces_n: np.ndarray
    peak_abs_n: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    plant: dict | None = None
    step_forces_n: np.ndarray | None = None
    at_rest: bool = False


@dataclass(frozen=True, eq=False)
class CoreSnapshot:
    """A copy of a :class:`TwinCore`'s state at one instant (:meth:`TwinCore.snapshot`): what a
    look-ahead starts from, or :meth:`TwinCore.restore` puts back.

    Attributes
    ----------
    t_ns : int
        Time of the state [ns, ROS time].
    t_s : float
        The same, in seconds since the core's epoch.
    x : ndarray, shape (2 n,)
        Shaft state [q, q'].
    phase_rad : ndarray, shape (S,)
        Excitation phase of each source at ``x`` [rad].
    omega_rad_s, theta_rad : float
        Shaft speed [rad/s] and angle (modulo 2 pi) [rad].
    driveline_state : ndarray or None
        Plant mode: the driveline kernel's packed state (the sim layer reads it), controller
        states included; None in follow mode.
    """

    t_ns: int
    t_s: float
    x: np.ndarray
    phase_rad: np.ndarray
    omega_rad_s: float
    theta_rad: float
    driveline_state: np.ndarray | None


class StepHistory:
    """The speed and shaft angle of the last steps a :class:`TwinCore` took, looked up by time.

    Step j starts at ``t_ns[j]`` [ns] with the angle ``theta_rad[j]`` [rad, modulo 2 pi] and is
    integrated at the speed ``omega_rad_s[j]`` [rad/s] (follow mode: the tick's held speed; plant
    mode: the driveline's speed at the step).  Kept in a buffer of twice ``capacity`` that is shifted
    when full (amortised O(1) a step, and the times stay one sorted array).
    """

    def __init__(self, capacity, dt_ns):
        self.capacity, self.dt_ns = int(capacity), int(dt_ns)
        self._t = np.zeros(2 * self.capacity, dtype=np.int64)
        self._w = np.zeros(2 * self.capacity)
        self._th = np.zeros(2 * self.capacity)
        self.n = 0
        self._ramp = np.arange(self.capacity, dtype=np.int64)

    def clear(self):
        self.n = 0

    def _room(self, k):
        if self.n + k > len(self._t):
            keep = min(self.n, self.capacity - k)
            for a in (self._t, self._w, self._th):
                a[:keep] = a[self.n - keep:self.n]
            self.n = keep
        return slice(self.n, self.n + k)

    def add_held(self, t_ns, k, omega_rad_s, theta_rad):
        """``k`` steps from ``t_ns`` at the held speed, from the angle ``theta_rad`` (as the core advances it)."""
        sl = self._room(k)
        self._t[sl] = t_ns + self.dt_ns * self._ramp[:k]
        self._w[sl] = omega_rad_s
        np.multiply(self._ramp[:k], omega_rad_s * self.dt_ns * 1e-9, out=self._th[sl])
        self._th[sl] += theta_rad
        np.mod(self._th[sl], TWO_PI, out=self._th[sl])
        self.n += k

    def add(self, t_ns, omega_rad_s, theta_rad):
        """Steps from ``t_ns`` with per-step speeds and angles (k,) (plant mode)."""
        k = len(omega_rad_s)
        sl = self._room(k)
        self._t[sl] = t_ns + self.dt_ns * self._ramp[:k]
        self._w[sl] = omega_rad_s
        np.mod(theta_rad, TWO_PI, out=self._th[sl])
        self.n += k

    @property
    def first_ns(self):
        """Start of the oldest step kept [ns] (None: none)."""
        return int(self._t[0]) if self.n else None

    @property
    def end_ns(self):
        """End of the newest step kept [ns] (None: none)."""
        return int(self._t[self.n - 1]) + self.dt_ns if self.n else None

    def at(self, t_ns):
        """(omega (K,), theta (K,)) at times (K,) [ns] inside the kept steps: the step's speed and its
        angle carried on at that speed (theta_j + omega_j (t - t_j)); ValueError outside them."""
        t = np.ascontiguousarray(t_ns, dtype=np.int64).reshape(-1)
        w, th = np.empty(len(t)), np.empty(len(t))
        if not steps_at(self._t, self._w, self._th, self.n, self.dt_ns, t, w, th):
            raise ValueError("StepHistory.at: a time outside the kept steps")
        return w, th


class TwinCore:
    """The twin's numerical state and its fixed-step integration.

    Parameters
    ----------
    model : ReducedModel
        The shaft model (built once, e.g. from a cache).
    dt_s : float
        Integration step [s]; a whole number of nanoseconds.
    max_speed_rad_s : float
        Highest speed the tables cover (faster inputs are rejected upstream).
    driveline : DrivelineSpec or ModelSpec, optional
        Needed for plant mode.
    mode : Mode or str
        :class:`~rotor_twin.twin.modes.Mode`: ``follow`` or ``plant``.
    max_catch_up_s : float
        A larger jump of the target time is not integrated step by step: the twin restarts its
        clock at the target (and reports it) instead of stalling.

    Attributes
    ----------
    shaft : ShaftStepper
        The shaft model's state and excitation phase (:mod:`rotor_twin.sim.stepper`).
    driveline_batch : DrivelineBatch or None
        Plant mode: the driveline state, run tick by tick (:class:`rotor_twin.driveline.DrivelineBatch`).
    """

    def __init__(self, model: ReducedModel, dt_s, max_speed_rad_s, driveline=None, mode=Mode.FOLLOW,
                 wind_filter_time_constant_s=5.0, max_catch_up_s=10.0, initial_speed_rad_s=0.0):
        self.model = model
        self.dt_ns = int(round(float(dt_s) * 1e9))
        if self.dt_ns < 1 or abs(self.dt_ns * 1e-9 - float(dt_s)) > 1e-15:
            raise ValueError(f"dt_s: {dt_s!r} s is not a whole number of nanoseconds >= 1 ns")
        self.dt_s = self.dt_ns * 1e-9
        self.mode = Mode(mode)
        self.disc = discretize(model, self.dt_s, max_speed_rad_s, 0.0)
        warm_up(self.disc)
        self.n = self.disc.n
        self.m = self.disc.m
        self.max_steps = max(int(np.ceil(max_catch_up_s / self.dt_s)), 1)
        self.shaft = ShaftStepper(self.disc, self.max_steps)
        self._q = self.shaft.x[:self.n]           # views of the state (TickOutput.q, qdot)
        self._qdot = self.shaft.x[self.n:]
        self.params = None
        self.driveline_batch = None
        if self.mode == Mode.PLANT:
            if driveline is None:
                raise ValueError("plant mode needs the model file's driveline section")
            spec = getattr(driveline, "driveline", driveline)
            self.params = DrivelineParams.from_spec(spec, wind_filter_time_constant_s)
            self.driveline_batch = DrivelineBatch(self.params, self.dt_s)
            self.driveline_batch.warm_up()
            self._cmd = {k: np.empty(self.max_steps) for k in ("torque", "pitch", "wind")}
        self.resets = 0
        self.epoch_ns = 0
        self.record_steps = False           # keep every step's forces (fatigue counting)
        self._ysteps = np.empty((self.max_steps, self.m))
        self._rest_out = None               # at rest: the (forces, peaks) every tick repeats, read-only
        self.history = None                 # StepHistory of the last steps' speed and angle (keep_history)
        self.reset(0, initial_speed_rad_s)

    def keep_history(self, steps):
        """Keep the speed and shaft angle of at least the last ``steps`` steps (:class:`StepHistory`,
        read by the live estimator: it sees exactly the speed the twin integrates)."""
        self.history = StepHistory(max(int(steps), 1) + self.max_steps, self.dt_ns)

    # -- state -----------------------------------------------------------------------------
    def anchor(self, t_ns, omega_rad_s=0.0, wind_m_s=0.0):
        """Start the twin's time at ``t_ns`` [ns]: its epoch (``t_s`` = 0) and a rest state there."""
        self.epoch_ns = int(t_ns)
        self.reset(t_ns, omega_rad_s, wind_m_s)

    def reset(self, t_ns, omega_rad_s=0.0, wind_m_s=0.0):
        """Rest state at time ``t_ns`` [ns] (and, in plant mode, a steady driveline at that speed)."""
        self.t0_ns = int(t_ns)          # time of step 0; the state is at t0 + k dt exactly
        self.k = 0
        self.shaft.reset()
        self._rest_out = None
        self.omega_rad_s = float(omega_rad_s)
        self.theta_rad = 0.0
        self.plant_out = None
        if self.history is not None:
            self.history.clear()
        if self.mode == Mode.PLANT:
            self.driveline_batch.reset(self.omega_rad_s, wind_m_s, 0.0, self.t_s)

    def skip_to(self, t_ns):
        """Move the twin's time to the last step-grid instant at or before ``t_ns`` [ns] without
        integrating: the state is held (a pause, or a jump beyond the catch-up)."""
        n = self.steps_due(t_ns)
        if n > 0:
            self.t0_ns += n * self.dt_ns
            if self.mode == Mode.PLANT:
                self.driveline_batch.time_s = self.t_s

    def snapshot(self) -> CoreSnapshot:
        """A copy of the current state (shaft, excitation phase, speed, angle, driveline): ~1 us."""
        dl = None if self.driveline_batch is None else self.driveline_batch.state.copy()
        return CoreSnapshot(self.t_ns, self.t_s, self.shaft.x.copy(), self.shaft.phase_rad.copy(), self.omega_rad_s,
                            self.theta_rad, dl)

    def restore(self, snap: CoreSnapshot):
        """Put a :meth:`snapshot` back: the state and time it holds (on this core's step grid)."""
        self.t0_ns, self.k = int(snap.t_ns), 0
        self.shaft.reset(snap.x)
        self.shaft.phase_rad = snap.phase_rad.copy()
        self._rest_out = None
        self.omega_rad_s, self.theta_rad = float(snap.omega_rad_s), float(snap.theta_rad)
        if self.history is not None:
            self.history.clear()
        if snap.driveline_state is not None and self.driveline_batch is not None:
            self.driveline_batch.state = snap.driveline_state.copy()

    def outputs(self):
        """Bearing forces [N] of the current state, shape (m,)."""
        return self.shaft.outputs(self.omega_rad_s).copy()

    @property
    def t_ns(self):
        """Time of the current state [ns]."""
        return self.t0_ns + self.k * self.dt_ns

    @property
    def t_s(self):
        """Time of the current state [s] since the epoch (see :meth:`anchor`)."""
        return (self.t_ns - self.epoch_ns) * 1e-9

    def seconds(self, t_ns):
        """A ROS time [ns] as seconds since the epoch (what the monitors are given)."""
        return (int(t_ns) - self.epoch_ns) * 1e-9

    def steps_due(self, t_target_ns):
        """Whole steps between the current time and ``t_target_ns`` [ns]."""
        return (int(t_target_ns) - self.t0_ns) // self.dt_ns - self.k

    # -- the tick ----------------------------------------------------------------------------
    def advance(self, t_target_ns, omega_rad_s=None, wind_m_s=0.0, gen_torque_cmd_n_m=None,
                pitch_cmd_rad=None) -> TickOutput:
        """Integrate every step due up to ``t_target_ns`` [ns] and return the outputs there.

        ``omega_rad_s`` (follow mode) is held over the tick; the commands (plant mode; None:
        built-in controller) likewise.  ``wind_m_s`` is held, or given as ``(w_start, w_end)``
        [m/s] it ramps linearly over the tick: step k (of n) sees w_start + (w_end - w_start) k / n,
        the wind at the step's start, as ``simulate`` interpolates a wind record.  A target more
        than ``max_catch_up_s`` ahead skips ahead on the step grid (``self.resets`` counts it).
        """
        n = self.steps_due(t_target_ns)
        if n > self.max_steps:
            self.resets += 1
            self.skip_to(self.t_ns + (n - self.max_steps) * self.dt_ns)     # ahead on the same grid
            n = self.max_steps
        shaft = self.shaft
        shaft.peak_abs_n.fill(0.0)
        at_rest = (n > 0 and self.mode == Mode.FOLLOW and shaft.at_rest and self.omega_rad_s == 0.0
                   and (omega_rad_s is None or omega_rad_s == 0.0))
        if not at_rest:
            self._rest_out = None
        if n > 0:
            ys = self._ysteps[:n] if self.record_steps else None
            if self.mode == Mode.PLANT:
                self._run_plant(n, wind_m_s, gen_torque_cmd_n_m, pitch_cmd_rad, ys)
            else:
                w = float(omega_rad_s if omega_rad_s is not None else self.omega_rad_s)
                shaft.advance_held(w, n, ys)
                if self.history is not None:
                    self.history.add_held(self.t_ns, n, w, self.theta_rad)
                self.theta_rad = (self.theta_rad + w * self.dt_s * n) % TWO_PI
                self.omega_rad_s = w
            self.k += n
        if at_rest and self._rest_out is not None:
            y, peak = self._rest_out
        else:
            y = shaft.outputs(self.omega_rad_s).copy()
            peak = np.abs(y)
            np.maximum(peak, shaft.peak_abs_n, out=peak)
            if at_rest:
                y.flags.writeable = peak.flags.writeable = False
                self._rest_out = (y, peak)
        return TickOutput(t_ns=self.t_ns, t_s=self.t_s, steps=n, omega_rad_s=self.omega_rad_s,
                          theta_rad=self.theta_rad, forces_n=y, peak_abs_n=peak, q=self._q, qdot=self._qdot,
                          plant=self.plant_out,
                          step_forces_n=self._ysteps[:max(n, 0)] if self.record_steps else None, at_rest=at_rest)

    def _run_plant(self, n, wind, torque, pitch, ys):
        c = self._cmd
        if isinstance(wind, tuple):
            w0, w1 = wind
            np.multiply(np.arange(n), (w1 - w0) / n, out=c["wind"][:n])
            c["wind"][:n] += w0
        else:
            c["wind"][:n] = wind
        g = None
        if torque is not None:
            c["torque"][:n] = torque
            g = c["torque"][:n]
        b = None
        if pitch is not None:
            c["pitch"][:n] = pitch
            b = c["pitch"][:n]
        run = self.driveline_batch.run(c["wind"][:n], g, b)
        if self.history is not None:
            self.history.add(self.t_ns, run.omega_rad_s, run.theta_rad)
        self.shaft.advance(run.omega_rad_s, run.theta_rad, self.driveline_batch.theta_rad, ys)
        self.omega_rad_s = self.driveline_batch.omega_rad_s
        self.theta_rad = self.driveline_batch.theta_rad % TWO_PI
        self.plant_out = {"pitch_rad": float(run.pitch_rad[-1]), "gen_torque_n_m": float(run.gen_torque_n_m[-1]),
                          "power_w": float(run.power_w[-1]), "wind_filtered_m_s": float(run.wind_filtered_m_s[-1])}
