"""The live loop without ROS: inputs in, ticks, outputs out; every policy of a running twin.

:class:`LiveLoop` owns what happens between a message arriving and a force being published: the
latest inputs and their checks (:class:`~rotor_twin.twin.health.TwinHealth`), the external
command fallback, which /clock an input belongs to on sim time, clock restarts and out-of-order
stamps, recovery from a non-finite state, late ticks, the output instants and the lower-rate peak
envelope.  It reads no clock: the caller passes the twin's time (``now_ns``: sim time, or a steady
clock since start) and a steady wall clock (``wall_ns``, for lateness and loop health) into every
call, so plain tests drive it through silence, bursts, clock jumps and late ticks without DDS.

What it produces goes one way to a *sink* (:class:`~rotor_twin.twin.sink.LoopSink`: the node's
publishers, or a test's recorder) as plain values, during the tick in time order: output instants,
fatigue reports with their channel names, inputs and /clock items to record, the status numbers
(:data:`~rotor_twin.twin.sink.STATUS_FIELDS`) and warnings.  The sink never calls back.  What only
the middleware knows comes in like an input: the number of input topics with a matched publisher
(:meth:`LiveLoop.set_matched_inputs`).

Time is integer nanoseconds of ROS time; ``stamp0_ns`` is the ROS time of the twin's time 0 on
wall time (0 on sim time, where the twin's time is ROS time).
"""
import math
from dataclasses import dataclass

import numpy as np

from .core import TickOutput
from .health import PREFIX
from .modes import Controller, Mode
from .sim_inputs import NEVER_NS, SimTimeInputs, wind_ramp
from .sink import STATUS_FIELDS, LoopSink

__all__ = ["LiveLoop", "TickReport", "COMMAND_KEYS", "LATE_FACTOR", "STATUS_FIELDS"]

COMMAND_KEYS = ("torque", "pitch")
"""External plant commands: generator torque [N m] and collective pitch [rad]."""

LATE_FACTOR = 1.5
"""A wall-time tick is late when it comes more than this many periods after the previous one."""


@dataclass(frozen=True)
class TickReport:
    """What one tick did: steps integrated, outputs emitted, whether it was late, the time reached [ns]."""

    steps: int = 0
    outputs: int = 0
    late: bool = False
    t_ns: int = 0


_NOTHING = TickReport()


def _finite(out):
    """Whether a tick's forces and state are finite: a sum is NaN or inf when any term is (or when
    finite terms overflow it, a state beyond 1e308 that has diverged as surely)."""
    return math.isfinite(out.forces_n.sum()) and math.isfinite(out.q.sum()) and math.isfinite(out.qdot.sum())


class LiveLoop:
    """The running twin: one :class:`TwinCore`, its health monitors, optional fatigue, and a sink.

    Parameters
    ----------
    core : TwinCore
    health : TwinHealth
    settings : TwinSettings
    sink : LoopSink
        Receives the outputs (:class:`~rotor_twin.twin.sink.LoopSink`).
    sim_time : bool
        Ticks come from /clock (each ``tick`` is one /clock stamp); else from a fixed-rate timer.
    fatigue : TwinFatigue, optional
    stamp0_ns : int
        Wall time: ROS time of the twin's time 0 [ns] (the output stamps are ``stamp0_ns + t_ns``).
    twin : Twin, optional
        What was built (model, bearing names, cache note; :func:`~rotor_twin.twin.build.build_loop`
        sets it), for the node's log.
    """

    def __init__(self, core, health, settings, sink: LoopSink, sim_time=False, fatigue=None, stamp0_ns=0,
                 twin=None, estimation=None):
        self.core, self.health, self.sink, self.fatigue = core, health, sink, fatigue
        self.estimation = estimation                  # LiveEstimation, or None: the open-loop twin
        self._shown = self._report = None             # with the estimator: the estimate to emit, its report
        self.settings, self.twin = settings, twin
        self.sim_time = bool(sim_time)
        self.stamp0_ns = 0 if self.sim_time else int(stamp0_ns)
        if core.dt_ns != settings.dt_ns:
            raise ValueError(f"dt_s: the core steps {core.dt_ns} ns, the settings say {settings.dt_ns} ns")
        self.period_ns = settings.tick_period_ns      # output instants lie on the step grid
        self.peaks_every = max(1, int(round(settings.publish_rate_hz / settings.peaks_rate_hz)))
        self.anchored = not self.sim_time             # sim time: the first /clock starts the twin's time
        self.pending = SimTimeInputs()                # sim time: inputs not yet taken by a /clock
        self.clock_source_ns = NEVER_NS
        self.acked_ns = 0
        self.next_publish_ns = 0
        self.last_wall_ns = None
        self.speed = None                             # follow mode: none yet (the twin holds 0)
        self.wind = 0.0
        self.cmd = dict.fromkeys(COMMAND_KEYS)
        self.cmd_t_s = dict.fromkeys(COMMAND_KEYS, -np.inf)
        self.ticks = self.late = self.inputs = self.outputs = 0
        self.matched_inputs = 0                       # input topics with a matched publisher (from the node)
        self._work = (0, 0, False)                    # (wall_ns at the tick's start, steps, late)
        if fatigue is not None:
            core.record_steps = True
        if estimation is not None and core.history is None:
            core.keep_history(estimation.history_steps)

    def warm_up(self):
        """Run the tick path once (compiling, or loading from numba's cache, every kernel), then rewind."""
        core = self.core
        omega = core.omega_rad_s
        if self.settings.mode == Mode.FOLLOW:
            core.advance(3 * core.dt_ns, omega_rad_s=omega)
        else:
            core.advance(3 * core.dt_ns, wind_m_s=10.0, gen_torque_cmd_n_m=None, pitch_cmd_rad=None)
            core.advance(6 * core.dt_ns, wind_m_s=10.0, gen_torque_cmd_n_m=1e6, pitch_cmd_rad=0.0)
        core.anchor(0, omega)
        if self.estimation is not None:
            self.estimation.warm_up()

    # -- inputs ------------------------------------------------------------------------------
    def offer(self, key, value, now_ns=0, source_ns=NEVER_NS, item=None):
        """An input arrived: ``key`` ('speed', 'wind', 'torque', 'pitch'), its value [SI].

        Wall time: checked and used at ``now_ns`` (the twin's time).  Sim time: held until the
        /clock it belongs to, the first one published after it (``source_ns``: the publisher's
        source timestamp).  ``item`` (when not None) is handed back to ``sink.input`` with the
        stamp it is recorded with.
        """
        self.inputs += 1
        if self.sim_time:
            self.pending.add(key, (item, value), source_ns)
            return
        self._use(key, self._check(key, value, now_ns), now_ns)
        if item is not None:
            self.sink.input(item, self.stamp0_ns + int(now_ns))

    def offer_samples(self, name, first_stamp_ns, offsets_ns, values, now_ns=0):
        """A batch of sensor samples arrived: sensor ``name``, the first sample's ROS time [ns], each
        sample's offset from it [ns] and the values [SI] (:meth:`LiveEstimation.offer` checks them).

        ``now_ns``: the twin's time (wall time; on sim time the last /clock is).  Without the
        estimator the batch is ignored.  Returns the number of samples taken.
        """
        if self.estimation is None:
            return 0
        now = self.acked_ns if self.sim_time else int(now_ns)
        return self.estimation.offer(name, int(first_stamp_ns) - self.stamp0_ns, offsets_ns, values, now)

    def set_matched_inputs(self, count):
        """What only the middleware knows: the number of input topics with a matched publisher
        (reported in twin/status; the node updates it on its subscriptions' matched events)."""
        self.matched_inputs = int(count)

    def _check(self, key, value, t_ns):
        """The value to use (range checks, hold-last-good), or None when rejected."""
        if key not in self.health.inputs:
            return None
        return self.health.offer(key, self.core.seconds(t_ns), value)

    def _use(self, key, value, t_ns):
        if value is None:
            return
        if key == "speed":
            self.speed = value
        elif key == "wind":
            self.wind = value
        else:
            self.cmd[key], self.cmd_t_s[key] = value, self.core.seconds(t_ns)

    def _take_pending(self, t_ns):
        """Check and record the inputs that came with /clock(t_ns); {key: last accepted value}."""
        accepted = {}
        late = self.pending.late
        for key, (item, value), stamp_ns in self.pending.due(self.clock_source_ns, t_ns):
            v = self._check(key, value, t_ns)
            if v is not None:
                accepted[key] = v
            if item is not None:
                self.sink.input(item, stamp_ns)              # its original stamp
        if late == 0 and self.pending.late > 0:          # warned once
            self.sink.warn("an input arrived after the /clock it belongs to (delayed in transport); it is recorded "
                           "with its own stamp and used from the next /clock on (warned once)")
        return accepted

    def commands(self, t_ns):
        """(torque, pitch) for the plant at ``t_ns``: external values, or None for the built-in controller.

        ``external`` holds the last command (built-in until one came); ``external_with_fallback``
        falls back to built-in when a command is older than ``command_timeout_s``.
        """
        s = self.settings
        if s.controller == Controller.BUILTIN:
            return None, None
        now_s = self.core.seconds(t_ns)
        out = []
        for key in COMMAND_KEYS:
            stale = now_s - self.cmd_t_s[key] > s.command_timeout_s
            out.append(None if s.controller == Controller.EXTERNAL_WITH_FALLBACK and stale else self.cmd[key])
        return tuple(out)

    # -- ticks ---------------------------------------------------------------------------------
    def tick(self, now_ns, wall_ns, source_ns=NEVER_NS, item=None) -> TickReport:
        """Integrate up to ``now_ns`` [ns] and emit what falls due; ``wall_ns``: steady wall clock [ns].

        Sim time: ``now_ns`` is a /clock stamp, ``source_ns`` its publisher's source timestamp and
        ``item`` (the /clock message to record, or None) is handed to ``sink.clock`` unless the
        stamp is a re-sent one.  Call :meth:`finish` when the tick's work (publishing included) is done.
        """
        now_ns = int(now_ns)
        core = self.core
        if self.sim_time:
            self.clock_source_ns = int(source_ns)
            if self.anchored and now_ns == self.acked_ns:   # a re-sent stamp: the inputs since wait for the next
                self._ack(now_ns, record=False)
                self._work = (wall_ns, 0, False)
                return _NOTHING
            self.sink.clock(item, now_ns)
        if not self.anchored:                              # the first /clock: the twin's time starts here
            wind = [v for _, v in self.pending.peek("wind", self.clock_source_ns)]
            w0 = wind[0] if wind and self.health.wind_ok(wind[0]) else 0.0
            core.anchor(now_ns, core.omega_rad_s, w0)
            self.anchored, self.next_publish_ns, self.acked_ns = True, now_ns, now_ns
        action = self.health.clock_action(core.seconds(now_ns), core.t_s, wall_ns * 1e-9)
        if action == "skip":                               # a stamp out of order: nothing integrated
            for key, value in self._take_pending(core.t_ns).items():
                self._use(key, value, core.t_ns)
            self._ack(self.acked_ns)
            self._work = (wall_ns, 0, False)
            return _NOTHING
        if action == "restart":                            # e.g. a looped bag
            core.reset(now_ns, core.omega_rad_s)
            self.health.reset_signals()
            if self.estimation is not None:
                self.estimation.reset("the clock restarted")
            self.next_publish_ns = now_ns
        late = (not self.sim_time and self.last_wall_ns is not None
                and wall_ns - self.last_wall_ns > LATE_FACTOR * self.period_ns)
        self.last_wall_ns = wall_ns
        self.ticks += 1
        self.late += int(late)
        steps = outputs = 0
        if self.sim_time:
            behind = now_ns - self.next_publish_ns
            if behind > core.max_steps * core.dt_ns:       # a jump: publish on from near the target
                self.next_publish_ns = now_ns - behind % self.period_ns
            new = self._take_pending(now_ns)
            ramp = wind_ramp(self.wind, self.acked_ns, now_ns, new.get("wind"))
            while self.next_publish_ns <= now_ns:
                out = self._advance(self.next_publish_ns, ramp)
                if out is None:
                    break
                steps += out.steps
                outputs += self._publish(out)
                self.next_publish_ns += self.period_ns
            if core.steps_due(now_ns) > 0 and (out := self._advance(now_ns, ramp, publish=False)) is not None:
                steps += out.steps
            for key, value in new.items():                 # from now on (the wind: reached by the ramp)
                self._use(key, value, now_ns)
            self._ack(now_ns)
        else:
            out = self._advance(now_ns)
            if out is not None:
                steps = out.steps
                outputs = self._publish(out)
            if self._due(self.ticks):                      # wall time: the status at the peaks' rate
                self._ack(self.stamp0_ns + core.t_ns)
        self._work = (wall_ns, steps, late)
        return TickReport(steps, outputs, late, core.t_ns)

    def finish(self, wall_ns):
        """The tick's work ended at ``wall_ns`` (steady clock) [ns]: feed the loop health."""
        start_ns, steps, late = self._work
        self.health.loop_tick(wall_ns * 1e-9, self.core.t_s, (wall_ns - start_ns) * 1e-9, steps, late)

    def _advance(self, t_ns, wind=None, publish=True):
        """Integrate to ``t_ns``; the TickOutput, or None after a non-finite state (the twin restarts).

        ``wind(t_ns)`` (plant mode, sim time) gives the wind at each step's start; default: held.
        ``publish`` False (sim time, the steps after the tick's last output instant): the estimator
        takes its steps due at the next output instant instead.
        """
        core = self.core
        if self.settings.mode == Mode.FOLLOW:
            out = core.advance(t_ns, omega_rad_s=self.speed if self.speed is not None else 0.0)
        else:
            torque, pitch = self.commands(t_ns)
            w = self.wind if wind is None else (wind(core.t_ns), wind(max(core.t_ns, t_ns)))
            out = core.advance(t_ns, wind_m_s=w, gen_torque_cmd_n_m=torque, pitch_cmd_rad=pitch)
        if not out.at_rest and not _finite(out):         # at rest: the previous tick's values, checked then
            self.health.report_fault(out.t_s, "non-finite model state: the twin restarted from rest, nothing published")
            core.reset(t_ns, 0.0)
            if self.estimation is not None:
                self.estimation.reset("the model state went non-finite")
            return None
        shown = out
        if self.estimation is not None:
            shown = self._shown = self._estimated(out) if publish else None
        if (shown is not None and self.fatigue is not None
                and (report := self.fatigue.after_tick(shown)) is not None):
            self.sink.damage(shown.t_ns if self.sim_time else self.stamp0_ns + shown.t_ns, report,
                             self.fatigue.channels)
        return out

    def _estimated(self, out):
        """The estimator's steps due by ``out``'s time, as a TickOutput of the estimate (its instant, forces,
        their peak over the steps, every step's forces), or None when no step was due."""
        est = self.estimation.advance(self.core.history, out.t_ns)
        if est is None:
            return None
        f = est.forces_n
        if not math.isfinite(f.sum()):
            self.health.report_fault(out.t_s, "non-finite estimate: the estimator restarted, nothing published")
            self.estimation.reset("the estimate went non-finite")
            return None
        r = self._report = est.last
        return TickOutput(t_ns=r.t_ns, t_s=self.core.seconds(r.t_ns), steps=out.steps, omega_rad_s=r.omega_rad_s,
                          theta_rad=r.theta_rad, forces_n=r.forces_n, peak_abs_n=np.abs(f).max(axis=0), q=out.q,
                          qdot=out.qdot, plant=out.plant, step_forces_n=f)

    def _publish(self, out):
        """Emit the instant ``out`` shows (the estimate with the estimator: none while none is due); 1 or 0."""
        shown = out if self.estimation is None else self._shown
        if shown is None:
            return 0
        self._shown = None
        stamp = shown.t_ns if self.sim_time else self.stamp0_ns + shown.t_ns
        self._emit(shown, stamp)
        if self.estimation is not None:
            self.sink.estimate(stamp, self._report, self.estimation.status_values(self.core.t_ns))
        return 1

    def _emit(self, out, stamp_ns):
        """One output instant: the envelope is fed every time, the peaks go out every ``peaks_every``."""
        self.outputs += 1
        due = self._due(self.outputs)
        if due and self.estimation is not None and self._report is not None:
            self.health.scale_forecast(self._report.amplitude_factor)    # the forecast on the identified excitation
        env = self.health.after_tick(out, forecast=due)
        self.sink.output(stamp_ns, out, env if due else None)

    def _due(self, count):
        """Whether the ``count``-th (from 1) output or tick carries the lower-rate topics (every ``peaks_every``)."""
        return count % self.peaks_every == 1 % self.peaks_every

    def _ack(self, t_ns, record=True):
        self.acked_ns = t_ns
        self.sink.status(t_ns, self.status_values(t_ns, self.matched_inputs), record and self.sim_time)

    def idle_status(self):
        """Sim time, before the first /clock: hand the sink the idle status (sim time -1 s), so a
        replay sees which inputs are matched; returns False (and does nothing) once the twin's
        time has started."""
        if self.anchored:
            return False
        self.sink.status(0, self.status_values(0, self.matched_inputs, idle=True), False)
        return True

    def start(self, stamp0_ns):
        """Wall time: the ROS time [ns] of the twin's time 0, told when ticking starts (the node's
        steady clock counts from then); the output stamps are ``stamp0_ns + t_ns``."""
        if not self.sim_time:
            self.stamp0_ns = int(stamp0_ns)

    def resume(self, now_ns):
        """After a pause (a managed node deactivated, then activated again), before the next tick.

        Wall time: the state is held and the twin's time skips to ``now_ns`` [ns] on the step grid
        without integrating the pause; the next tick is not counted late.  Sim time: nothing to
        do (the next /clock continues, a jump as any other).
        """
        if not self.sim_time:
            self.core.skip_to(now_ns)
            self.last_wall_ns = None

    # -- reports -------------------------------------------------------------------------------
    def status_values(self, t_ns, matched_inputs, idle=False):
        """twin/status's numbers for time ``t_ns`` [ns], in the order of :data:`STATUS_FIELDS`: sim time
        [s], ticks, late ticks, inputs received, sec, nanosec, matched inputs, outputs emitted.
        ``idle`` (sim time, before the first /clock): sim time -1 s, sec -1, nanosec 0."""
        t_s, (sec, nsec) = (-1.0, (-1, 0)) if idle else (t_ns * 1e-9, divmod(int(t_ns), 1_000_000_000))
        return t_s, self.ticks, self.late, self.inputs, sec, nsec, matched_inputs, self.outputs

    def statuses(self, wall_ns):
        """Diagnostics now: (name, level, message, values) tuples of the health and fatigue monitors."""
        out = self.health.statuses(self.core.t_s, wall_ns * 1e-9, self.acked_ns * 1e-9)
        if self.estimation is not None:
            out += self.estimation.statuses(self.core.t_ns, PREFIX)
        if self.fatigue is not None:
            out += self.fatigue.statuses()
        return out

    def update_settings(self, settings):
        """Apply live-changeable settings (alarm, forecast, fatigue thresholds)."""
        self.health.update_settings(settings)
        if self.fatigue is not None:
            self.fatigue.update_settings(settings)
        self.settings = settings
