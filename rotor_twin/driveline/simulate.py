"""Friendly layer over the kernels: named results instead of the kernels' array layout.

:class:`DrivelineBatch` runs the plant a batch of steps at a time from the state it keeps and
returns a :class:`DrivelineResult`; it is the one way the driveline is run: whole runs
(:func:`simulate_driveline`), the chunks of a transient run
(:func:`rotor_twin.sim.stream.run_transient`) and the live twin's ticks
(:class:`rotor_twin.twin.core.TwinCore`).  :class:`DrivelinePlant` steps it one step at a time
(a caller that needs the outputs of each step as they happen; the tests check it against the
batch run).  All use the same jitted :func:`~rotor_twin.driveline.plant.plant_step`, so they
produce the same numbers.
"""
from typing import NamedTuple

import numpy as np

from ..units import RAD_S_TO_RPM, RAD_TO_DEG
from .layout import (
    N_OUT,
    X_OMEGA,
    X_THETA,
    X_TIME,
    Y_AERO_TORQUE,
    Y_BRAKE_TORQUE,
    Y_CP,
    Y_FLAGS,
    Y_GEN_POWER,
    Y_GEN_TORQUE,
    Y_LOSS_TORQUE,
    Y_OMEGA,
    Y_OMEGA_DOT,
    Y_OMEGA_F,
    Y_PITCH,
    Y_POWER,
    Y_REGION,
    Y_THETA,
    Y_TIME,
    Y_TSR,
    Y_WIND,
    Y_WIND_F,
)
from .params import DrivelineParams
from .plant import ALL_ROWS, command_flags, filter_gains, plant_step, run_driveline, run_driveline_rows

__all__ = ["DrivelineResult", "DrivelineSample", "DrivelineBatch", "DrivelinePlant", "simulate_driveline"]

_FIELDS = (("t_s", Y_TIME), ("omega_rad_s", Y_OMEGA), ("theta_rad", Y_THETA), ("omega_dot_rad_s2", Y_OMEGA_DOT),
           ("omega_filtered_rad_s", Y_OMEGA_F), ("pitch_rad", Y_PITCH), ("gen_torque_n_m", Y_GEN_TORQUE),
           ("aero_torque_n_m", Y_AERO_TORQUE), ("loss_torque_n_m", Y_LOSS_TORQUE),
           ("brake_torque_n_m", Y_BRAKE_TORQUE), ("power_w", Y_POWER), ("gen_power_w", Y_GEN_POWER),
           ("wind_m_s", Y_WIND), ("wind_filtered_m_s", Y_WIND_F), ("tip_speed_ratio", Y_TSR), ("cp", Y_CP),
           ("region", Y_REGION), ("flags", Y_FLAGS))


class DrivelineResult:
    """A driveline run on the fixed grid t_k = t_0 + k dt, k = 0 .. n-1; every array has shape (n,).

    Index k holds the state at t_k and what acts over [t_k, t_k + dt):

    - ``t_s`` [s]; ``omega_rad_s`` Omega_k [rad/s]; ``theta_rad`` shaft angle [rad], integrated
      trapezoidally: theta_{k+1} = theta_k + dt (Omega_k + Omega_{k+1}) / 2;
      ``omega_dot_rad_s2`` = (Omega_{k+1} - Omega_k) / dt [rad/s^2];
      ``omega_filtered_rad_s`` the speed-sensor output the controllers used [rad/s];
    - ``pitch_rad`` blade pitch [rad]; ``gen_torque_n_m``, ``aero_torque_n_m``,
      ``loss_torque_n_m`` (c Omega), ``brake_torque_n_m`` [N m];
    - ``power_w`` electric power eta T_gen Omega [W] (10 MW at rated); ``gen_power_w`` T_gen Omega,
      the mechanical power into the generator (the published model's "generated power") [W];
    - ``wind_m_s`` raw and ``wind_filtered_m_s`` filtered wind (what the rotor sees) [m/s];
      ``tip_speed_ratio`` [-] (0 without wind) and ``cp`` [-];
    - ``region`` generator region code 1, 1.5, 2, 2.5, 3, 4 (cut-out); ``flags`` int bits
      FLAG_* of :mod:`rotor_twin.driveline.layout`.

    ``final_state`` (N_STATE,) is the plant state at t_0 + n dt, to continue a run.  The arrays
    are rows of the kernel's output (views, made on access: wrapping a run costs nothing, which
    the live twin's 100 Hz ticks need).
    """

    __slots__ = ("_out", "final_state", "dt_s")

    def __init__(self, out, final_state, dt_s):
        self._out = out
        self.final_state = final_state
        self.dt_s = float(dt_s)

    @classmethod
    def from_kernel(cls, out, x, dt_s):
        """Wrap the (N_OUT, n) output of :func:`~rotor_twin.driveline.plant.run_driveline`."""
        return cls(out, x, dt_s)

    @property
    def flags(self):
        """FLAG_* bits of each step, int64, shape (n,)."""
        return self._out[Y_FLAGS].astype(np.int64)

    @property
    def speed_rpm(self):
        """Rotor speed [rpm], shape (n,)."""
        return self.omega_rad_s * RAD_S_TO_RPM

    @property
    def pitch_deg(self):
        """Blade pitch [deg], shape (n,)."""
        return self.pitch_rad * RAD_TO_DEG


for _name, _row in _FIELDS[:-1]:                 # the named rows, read-only views of the kernel output
    setattr(DrivelineResult, _name, property(lambda self, _row=_row: self._out[_row],
                                             doc=f"``{_name}``, shape (n,): see :class:`DrivelineResult`."))


class DrivelineSample(NamedTuple):
    """Outputs of one live step; the same quantities as one index of :class:`DrivelineResult`."""

    t_s: float
    omega_rad_s: float
    theta_rad: float
    omega_dot_rad_s2: float
    omega_filtered_rad_s: float
    pitch_rad: float
    gen_torque_n_m: float
    aero_torque_n_m: float
    loss_torque_n_m: float
    brake_torque_n_m: float
    power_w: float
    gen_power_w: float
    wind_m_s: float
    wind_filtered_m_s: float
    tip_speed_ratio: float
    cp: float
    region: float
    flags: int


def _params(spec_or_params, tau_s):
    if isinstance(spec_or_params, DrivelineParams):
        return spec_or_params.with_wind_filter(tau_s)
    spec = getattr(spec_or_params, "driveline", spec_or_params)   # a ModelSpec or a DrivelineSpec
    return DrivelineParams.from_spec(spec, tau_s)


def _commands(cmd, n, name):
    """An external command as an (n,) float array (empty for none)."""
    if cmd is None:
        return np.empty(0)
    a = np.asarray(cmd, dtype=float)
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] != n):
        raise ValueError(f"{name}: expected a number or {n} values (one per step), got shape {a.shape}")
    return np.ascontiguousarray(np.broadcast_to(a, (n,)))


def simulate_driveline(spec, wind, dt_s, t_end_s, *, t0_s=0.0, initial_speed_rad_s=0.0, initial_pitch_rad=0.0,
                       gen_torque_cmd_n_m=None, pitch_cmd_rad=None) -> DrivelineResult:
    """Run the driveline over a wind series on a fixed step.

    Parameters
    ----------
    spec : DrivelineSpec, ModelSpec or DrivelineParams
        The turbine (a ModelSpec's ``driveline``).
    wind : WindSeries
        Raw wind and its filter time constant.
    dt_s : float
        Fixed step [s].
    t_end_s : float
        End time [s]; the grid is t_k = t0 + k dt up to round((t_end - t0) / dt) (inclusive).
    t0_s : float
        Start time [s].
    initial_speed_rad_s, initial_pitch_rad : float
        Initial speed [rad/s] and pitch [rad]; the wind filter starts settled on V(t0).
    gen_torque_cmd_n_m, pitch_cmd_rad : float or array_like (n,), optional
        External commands [N m], [rad] (NaN entries or None: the internal controllers).

    Returns
    -------
    DrivelineResult
    """
    params = _params(spec, wind.filter_time_constant_s)
    t = wind.sample_times(dt_s, t_end_s, t0_s)
    raw = np.ascontiguousarray(wind.at(t), dtype=float).reshape(-1)
    batch = DrivelineBatch(params, dt_s)
    batch.reset(initial_speed_rad_s, raw[0], initial_pitch_rad, t0_s)
    return batch.run(raw, _commands(gen_torque_cmd_n_m, t.size, "gen_torque_cmd_n_m"),
                     _commands(pitch_cmd_rad, t.size, "pitch_cmd_rad"))


class _PlantState:
    """The plant state (layout X_*) and what a caller reads of it; ``params`` is set by the subclass."""

    def reset(self, initial_speed_rad_s=0.0, initial_wind_m_s=0.0, initial_pitch_rad=0.0, t_s=0.0):
        """A steady state at the given speed [rad/s], wind [m/s], pitch [rad] and time [s]."""
        self.state = self.params.initial_state(initial_speed_rad_s, initial_wind_m_s, initial_pitch_rad, t_s)

    @property
    def time_s(self):
        """Time of the current state [s]."""
        return float(self.state[X_TIME])

    @time_s.setter
    def time_s(self, t_s):
        self.state[X_TIME] = t_s

    @property
    def omega_rad_s(self):
        """Current rotor speed [rad/s]."""
        return float(self.state[X_OMEGA])

    @property
    def theta_rad(self):
        """Current shaft angle [rad] (not wrapped)."""
        return float(self.state[X_THETA])


class DrivelineBatch(_PlantState):
    """The driveline run a batch of steps at a time from the state it keeps.

    Parameters
    ----------
    params : DrivelineParams
        The turbine and the wind filter.
    dt_s : float
        Fixed step [s].
    """

    def __init__(self, params: DrivelineParams, dt_s):
        self.params = params
        self.dt_s = float(dt_s)
        self._none = np.empty(0)
        self._no_cmd = command_flags(self._none)         # (values, given) of "no command": empty
        self.reset()

    def warm_up(self):
        """Compile (or load from cache) the kernel; the state is left alone."""
        run_driveline(self.params.initial_state(0.0, 0.0, 0.0, 0.0), np.zeros(2), self.dt_s, self.params.p,
                      self.params.tables, self._none, self._none)

    def run(self, wind_m_s, gen_torque_cmd_n_m=None, pitch_cmd_rad=None) -> DrivelineResult:
        """Run ``n = len(wind_m_s)`` steps from the current state, which then moves to ``time_s + n dt``.

        ``wind_m_s`` (n,) is the raw wind at each step [m/s]; the commands (n,) [N m], [rad] replace
        the internal controllers where given (None, or NaN entries: the controller).  Returns the
        outputs of the steps (views of one kernel array; ``final_state`` is the new state).
        """
        g, g_on = self._no_cmd if gen_torque_cmd_n_m is None else command_flags(gen_torque_cmd_n_m)
        b, b_on = self._no_cmd if pitch_cmd_rad is None else command_flags(pitch_cmd_rad)
        out, self.state = run_driveline_rows(self.state, np.ascontiguousarray(wind_m_s, dtype=float), self.dt_s,
                                             self.params.p, self.params.tables, g, g_on, b, b_on, ALL_ROWS)
        return DrivelineResult.from_kernel(out, self.state, self.dt_s)


class DrivelinePlant(_PlantState):
    """The driveline stepped one step at a time, for a caller that needs each step's outputs as it happens.

    (Whole runs, transient chunks and the live twin's ticks use :class:`DrivelineBatch`; the
    tests check the two against each other.)

    Parameters
    ----------
    spec : DrivelineSpec, ModelSpec or DrivelineParams
    wind_filter_time_constant_s : float
        Filter on the raw wind passed to :meth:`step` [s] (0: the wind is used as given).
    """

    def __init__(self, spec, wind_filter_time_constant_s=0.0):
        self.params = _params(spec, wind_filter_time_constant_s)
        self._y = np.empty(N_OUT)
        self._gains, self._gains_dt = None, None
        self.reset()

    def step(self, wind_m_s, dt_s, gen_torque_cmd_n_m=None, pitch_cmd_rad=None) -> DrivelineSample:
        """Advance by ``dt_s`` [s] with raw wind ``wind_m_s`` [m/s].

        ``gen_torque_cmd_n_m`` [N m] / ``pitch_cmd_rad`` [rad] replace the internal controllers
        for this step when given.  Returns the outputs of the step (values at the start of the
        step, as :class:`DrivelineResult` stores them); the plant is then at ``time_s + dt_s``.
        """
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        has_g = gen_torque_cmd_n_m is not None and not np.isnan(gen_torque_cmd_n_m)
        has_b = pitch_cmd_rad is not None and not np.isnan(pitch_cmd_rad)
        if dt_s != self._gains_dt:
            self._gains, self._gains_dt = filter_gains(float(dt_s), self.params.p), dt_s
        y = self._y
        plant_step(self.state, float(wind_m_s), float(dt_s), self.params.p, self.params.tables, self._gains,
                   has_g, float(gen_torque_cmd_n_m) if has_g else 0.0, has_b, float(pitch_cmd_rad) if has_b else 0.0,
                   y)
        vals = [float(v) for v in y]
        vals[Y_FLAGS] = int(y[Y_FLAGS])
        return DrivelineSample(*vals)
