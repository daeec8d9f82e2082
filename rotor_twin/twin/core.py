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

from ..driveline import DrivelineParams
from ..driveline.layout import X_OMEGA, X_THETA, X_TIME, Y_GEN_TORQUE, Y_OMEGA, Y_PITCH, Y_POWER, Y_THETA, Y_WIND_F
from ..driveline.plant import run_driveline
from ..reduction import ReducedModel
from ..sim.discrete import discretize
from ..sim.kernel import locate, shaft_steps
from ..sim.transient import warm_up

__all__ = ["TickOutput", "TwinCore"]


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
        Model coordinates and their rates.
    plant : dict or None
        Plant mode: pitch_rad, gen_torque_n_m, power_w, wind_filtered_m_s.
    step_forces_n : ndarray, shape (steps, m), or None
        With ``record_steps``: the bearing forces of every step of the tick (the states before
        each step; the next tick starts with ``forces_n``).  A view, valid until the next tick.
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
    mode : str
        'follow' or 'plant'.
    max_catch_up_s : float
        A larger jump of the target time is not integrated step by step: the twin restarts its
        clock at the target (and reports it) instead of stalling.
    """

    def __init__(self, model: ReducedModel, dt_s, max_speed_rad_s, driveline=None, mode="follow",
                 wind_filter_time_constant_s=5.0, max_catch_up_s=10.0, initial_speed_rad_s=0.0):
        self.model = model
        self.dt_ns = int(round(float(dt_s) * 1e9))
        if self.dt_ns < 1 or abs(self.dt_ns * 1e-9 - float(dt_s)) > 1e-15:
            raise ValueError(f"dt_s: {dt_s!r} s is not a whole number of nanoseconds >= 1 ns")
        self.dt_s = self.dt_ns * 1e-9
        self.mode = mode
        self.disc = discretize(model, self.dt_s, max_speed_rad_s, 0.0)
        warm_up(self.disc)
        self.n = self.disc.n
        self.m = self.disc.m
        self.max_steps = max(int(np.ceil(max_catch_up_s / self.dt_s)), 1)
        self._p = model.excitation.pole_multiple
        self._buf = {k: np.empty(self.max_steps) for k in ("omega", "phase", "amp")}
        self._none = np.empty(0)
        self._y0 = np.zeros((0, self.m))
        self._q0 = np.zeros((0, 2 * self.n))
        self.params = None
        if mode == "plant":
            if driveline is None:
                raise ValueError("plant mode needs the model file's driveline section")
            spec = getattr(driveline, "driveline", driveline)
            self.params = DrivelineParams.from_spec(spec, wind_filter_time_constant_s)
            self._cmd = {k: np.empty(self.max_steps) for k in ("torque", "pitch", "wind")}
            run_driveline(self.params.initial_state(0.0, 0.0, 0.0, 0.0), np.zeros(2), self.dt_s, self.params.p,
                          self.params.tables, self._none, self._none)            # compile
        self.resets = 0
        self.epoch_ns = 0
        self.record_steps = False           # keep every step's forces (fatigue counting)
        self._ysteps = np.empty((self.max_steps, self.m))
        self.reset(0, initial_speed_rad_s)

    # -- state -----------------------------------------------------------------------------
    def anchor(self, t_ns, omega_rad_s=0.0, wind_m_s=0.0):
        """Start the twin's time at ``t_ns`` [ns]: its epoch (``t_s`` = 0) and a rest state there."""
        self.epoch_ns = int(t_ns)
        self.reset(t_ns, omega_rad_s, wind_m_s)

    def reset(self, t_ns, omega_rad_s=0.0, wind_m_s=0.0):
        """Rest state at time ``t_ns`` [ns] (and, in plant mode, a steady driveline at that speed)."""
        self.t0_ns = int(t_ns)          # time of step 0; the state is at t0 + k dt exactly
        self.k = 0
        self.x = np.zeros(2 * self.n)
        self.phase = 0.0
        self.omega_rad_s = float(omega_rad_s)
        self.theta_rad = 0.0
        self.plant_out = None
        if self.mode == "plant":
            self.xd = self.params.initial_state(self.omega_rad_s, wind_m_s, 0.0, self.t_s)

    def outputs(self):
        """Bearing forces [N] of the current state, shape (m,)."""
        d = self.disc
        i, t = locate(self.omega_rad_s, d.grid_start_rad_s, d.grid_step_rad_s, d.n_grid)
        n2 = 2 * self.n
        a = float(self.model.excitation_amplitude(self.omega_rad_s))
        z = np.concatenate([self.x, [a * np.cos(self.phase), a * np.sin(self.phase)]])   # D u: cm's residual
        ya = d.W[i, n2:, :] @ z
        return ya if t == 0.0 else (1.0 - t) * ya + t * (d.W[i + 1, n2:, :] @ z)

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
            self.t0_ns += (n - self.max_steps) * self.dt_ns      # skip ahead on the same grid
            n = self.max_steps
            if self.mode == "plant":
                self.xd[X_TIME] = self.t_s
        peak = np.zeros(self.m)
        if n > 0:
            om, ph, amp = self._buf["omega"][:n], self._buf["phase"][:n], self._buf["amp"][:n]
            if self.mode == "plant":
                om[:] = self._run_plant(n, wind_m_s, gen_torque_cmd_n_m, pitch_cmd_rad, ph)
            else:
                w = float(omega_rad_s if omega_rad_s is not None else self.omega_rad_s)
                om[:] = w
                ph[:] = self.phase + (self._p * w * self.dt_s) * np.arange(n)
                self.phase = (self.phase + self._p * w * self.dt_s * n) % (2 * np.pi)
                self.theta_rad = (self.theta_rad + w * self.dt_s * n) % (2 * np.pi)
                self.omega_rad_s = w
            np.remainder(ph, 2 * np.pi, out=ph)
            amp[:] = self.model.excitation_amplitude(om)
            ymax = np.full(self.m, -np.inf)
            ymin = np.full(self.m, np.inf)
            ys = self._ysteps[:n] if self.record_steps else self._y0
            shaft_steps(self.disc.W, self.disc.grid_start_rad_s, self.disc.grid_step_rad_s, self.x, om, ph, amp,
                        ys, self._q0, 1, 1, ymax, ymin, peak)
            self.k += n
        forces = self.outputs()
        np.maximum(peak, np.abs(forces), out=peak)
        return TickOutput(t_ns=self.t_ns, t_s=self.t_s, steps=n, omega_rad_s=self.omega_rad_s,
                          theta_rad=self.theta_rad,
                          forces_n=forces, peak_abs_n=peak, q=self.x[:self.n].copy(), qdot=self.x[self.n:].copy(),
                          plant=self.plant_out,
                          step_forces_n=self._ysteps[:max(n, 0)] if self.record_steps else None)

    def _run_plant(self, n, wind, torque, pitch, phase_out):
        c = self._cmd
        if isinstance(wind, tuple):
            w0, w1 = wind
            np.multiply(np.arange(n), (w1 - w0) / n, out=c["wind"][:n])
            c["wind"][:n] += w0
        else:
            c["wind"][:n] = wind
        g = self._none
        if torque is not None:
            c["torque"][:n] = torque
            g = c["torque"][:n]
        b = self._none
        if pitch is not None:
            c["pitch"][:n] = pitch
            b = c["pitch"][:n]
        out, xd = run_driveline(self.xd, c["wind"][:n], self.dt_s, self.params.p, self.params.tables, g, b)
        theta0 = out[Y_THETA, 0]
        phase_out[:] = self.phase + self._p * (out[Y_THETA] - theta0)
        self.phase = (self.phase + self._p * (xd[X_THETA] - theta0)) % (2 * np.pi)
        self.xd = xd
        self.omega_rad_s = float(xd[X_OMEGA])
        self.theta_rad = float(xd[X_THETA]) % (2 * np.pi)
        self.plant_out = {"pitch_rad": float(out[Y_PITCH, -1]), "gen_torque_n_m": float(out[Y_GEN_TORQUE, -1]),
                          "power_w": float(out[Y_POWER, -1]), "wind_filtered_m_s": float(out[Y_WIND_F, -1])}
        return out[Y_OMEGA]
