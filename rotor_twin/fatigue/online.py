"""The live twin's fatigue monitor, without ROS: every step's bearing forces in, damage out.

Per tick, :meth:`FatigueMonitor.update` feeds the tick's per-step forces (every integration step,
so no cycle is lost between publications) to three streaming rainflow counters over all channels
(b1 fx, b1 fy, b2 fx, ...):

- **life**: the accumulated damage, persisted to the state file with its residue
  (:mod:`.state`), so a restart continues the count;
- **run**: since this monitor started: ``del_run_n`` is the DEL at f_eq over the run, the
  quantity ``rotor-twin simulate --json`` reports as ``del_fx_n`` / ``del_fy_n``;
- **window**: the moving window of ``window_s``, kept as ``blocks`` consecutive blocks counted
  separately (each closed with its residue as half cycles; cycles longer than a block are cut):
  ``del_window_n`` and the damage rate per hour, from which the remaining life at the current
  rate follows: (1 - D) / rate [h] (inf while the rate is zero).

Residue half cycles count in every figure as if the series ended now (ASTM E1049, see
:mod:`.rainflow`).  :meth:`FatigueMonitor.report` (at the publish rate) and :meth:`statuses`
(at the diagnostics rate) do the O(residue) work; the per-tick work is three kernel calls.
Times are sim or wall seconds passed in by the caller.
"""
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..monitor.levels import ERROR, OK, WARN, fmt_num
from .damage import damage_equivalent_load
from .rainflow import StreamingRainflow
from .settings import FatigueSettings
from .state import FatigueStateFile

__all__ = ["FatigueSettings", "FatigueReport", "FatigueMonitor", "QUANTITIES"]

QUANTITIES = ("del_window_n", "del_run_n", "damage", "damage_rate_1_h", "remaining_life_h")


@dataclass(frozen=True, eq=False)
class FatigueReport:
    """Per channel (shape (m,)): the :data:`QUANTITIES` at time ``t_s``; ``values`` stacks them (5, m)."""

    t_s: float
    del_window_n: np.ndarray
    del_run_n: np.ndarray
    damage: np.ndarray
    damage_rate_1_h: np.ndarray
    remaining_life_h: np.ndarray
    run_s: float
    window_covered_s: float

    @property
    def values(self):
        return np.vstack([getattr(self, q) for q in QUANTITIES])


class FatigueMonitor:
    """Online rainflow, DEL, damage and remaining life of every bearing and axis.

    Parameters
    ----------
    bearing_names : sequence of str
    fatigue_spec : FatigueSpec
        S-N curves and f_eq (model file ``fatigue`` section).
    settings : FatigueSettings
    dt_s : float
        Step of the samples [s]: the first call's k samples started k dt before its time.
    """

    def __init__(self, bearing_names, fatigue_spec, settings: FatigueSettings, dt_s=0.0):
        self.dt_s = float(dt_s)
        self.names = tuple(bearing_names)
        self.channels = tuple(f"{b}.{a}" for b in self.names for a in ("fx", "fy"))
        nb = len(self.names)
        self.spec = fatigue_spec
        self.settings = settings
        self.m = np.repeat([fatigue_spec.curve(b).wohler_m for b in range(nb)], 2)
        self.capacity = np.repeat([c.n_ref_cycles * c.s_ref_n ** c.wohler_m
                                   for c in (fatigue_spec.curve(b) for b in range(nb))], 2)
        c = len(self.channels)
        # one counter of 3 c channels (life, run, block side by side): one kernel call per tick
        self.rf = StreamingRainflow(3 * c, np.tile(self.m, 3))
        self._was_flat = False            # the last update changed nothing in the counter
        self.life, self.run, self.block = slice(0, c), slice(c, 2 * c), slice(2 * c, 3 * c)
        self.block_s = settings.window_s / settings.blocks
        self.done_blocks = deque(maxlen=settings.blocks - 1)      # + the current block = the window
        self.t0_s = None
        self.t_s = None
        self.block_t0_s = None
        self.operating0_s = 0.0
        self.last_save_s = None
        self.store = None
        if settings.state_file:
            self.store = FatigueStateFile(settings.state_file, self.channels, self.m)
            doc = self.store.load()
            if doc is not None:
                try:
                    self.rf.load_state(doc["counter"], self.life)
                    self.operating0_s = float(doc["operating_s"])
                except (ValueError, TypeError, KeyError) as exc:
                    self.rf.reset()
                    self.store.reject(exc)

    # -- per tick ------------------------------------------------------------------------------
    def update(self, t_s, step_forces_n, repeated=False):
        """Feed the forces [N] of every step since the last call, shape (k, m); ``t_s`` [s] is the time
        after the last of them.  ``repeated``: every one of them equals the previous call's last
        sample (a twin at a fixed point), so when the previous call changed nothing, neither does
        this one, without comparing."""
        t_s = float(t_s)
        if self.t0_s is None:
            k = 0 if step_forces_n is None else len(step_forces_n)
            self.t0_s = self.block_t0_s = self.last_save_s = t_s - k * self.dt_s
        elif t_s < self.t_s:            # the caller's clock restarted (a looped bag): durations carry on
            shift = t_s - self.t_s
            self.t0_s += shift
            self.block_t0_s += shift
            self.last_save_s += shift
        self.t_s = t_s
        if step_forces_n is not None and len(step_forces_n):
            flat = (repeated and self._was_flat) or self._flat(step_forces_n)
            if not flat:
                self.rf.feed(np.tile(step_forces_n, 3))
            self._was_flat = flat
        if self.t_s - self.block_t0_s >= self.block_s - 1e-9:
            self.done_blocks.append((self.rf.finish_sums(self.block), self.t_s - self.block_t0_s))
            self.rf.reset(self.block)
            self._was_flat = False
            self.block_t0_s = self.t_s
        if self.store is not None and self.t_s - self.last_save_s >= self.settings.save_period_s:
            self.save()

    def _flat(self, step_forces_n):
        """Whether feeding these samples would change nothing: every channel started and every sample
        equal to its current value (a twin at rest), so the counter skips them anyway (rainflow:
        a repeated value is no reversal)."""
        rf = self.rf
        c = step_forces_n.shape[1]
        return bool(rf.started.all()) and bool((step_forces_n == rf.cand[:c]).all()) and bool(
            (rf.cand[:c] == rf.cand[c:2 * c]).all() and (rf.cand[:c] == rf.cand[2 * c:]).all())

    def save(self):
        """Write the state file now (no-op without one); returns True when written."""
        if self.store is None or self.t_s is None:
            return False
        self.last_save_s = self.t_s
        damage = (self.rf.finish_sums(self.life) / self.capacity).tolist()
        return self.store.save(self.rf.state(self.life), self.operating_s, {"damage": damage})

    @property
    def operating_s(self):
        """Operating time accumulated over all runs, this one included [s]."""
        return self.operating0_s + (0.0 if self.t0_s is None else self.t_s - self.t0_s)

    # -- at the publish rate ------------------------------------------------------------------
    def report(self) -> FatigueReport:
        """The current figures (no NaN: zero before any data, inf remaining life at zero rate)."""
        f_eq = self.spec.f_eq_hz
        run_s = 0.0 if self.t0_s is None else self.t_s - self.t0_s
        del_run = damage_equivalent_load(self.rf.finish_sums(self.run), self.m, run_s, f_eq)
        win = self.rf.finish_sums(self.block)
        covered = 0.0 if self.t0_s is None else self.t_s - self.block_t0_s
        for sums, dur in self.done_blocks:
            win = win + sums
            covered += dur
        del_win = damage_equivalent_load(win, self.m, covered, f_eq)
        damage = self.rf.finish_sums(self.life) / self.capacity
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(covered > 0, win / self.capacity / (covered / 3600.0), 0.0)
            remaining = np.where(rate > 0, np.maximum(1.0 - damage, 0.0) / rate, np.inf)
        return FatigueReport(self.t_s or 0.0, np.asarray(del_win, float), np.asarray(del_run, float), damage, rate,
                             remaining, run_s, covered)

    def statuses(self, prefix="rotor_twin: "):
        """Diagnostics: one ``fatigue <bearing>`` entry each, plus ``fatigue state``:
        list of (name, level, message, values)."""
        r = self.report()
        s = self.settings
        out = []
        for b, name in enumerate(self.names):
            ch = slice(2 * b, 2 * b + 2)
            life_h = float(np.min(r.remaining_life_h[ch]))
            dmg = float(np.max(r.damage[ch]))
            if dmg >= 1.0 or life_h < s.error_remaining_life_h:
                level = ERROR
            elif life_h < s.warn_remaining_life_h:
                level = WARN
            else:
                level = OK
            life_txt = ("no damage accumulating" if not np.isfinite(life_h)
                        else f"{fmt_num(life_h)} h left at the current rate")
            msg = f"damage {dmg:.3g}, {life_txt}"
            if level != OK:
                limit = s.error_remaining_life_h if level == ERROR else s.warn_remaining_life_h
                msg += f" (limit {fmt_num(limit)} h)" if dmg < 1.0 else " (life used up)"
            values = {}
            for j, axis in enumerate(("fx", "fy")):
                k = 2 * b + j
                values.update({f"del_window_{axis}_n": f"{r.del_window_n[k]:.6g}",
                               f"del_run_{axis}_n": f"{r.del_run_n[k]:.6g}", f"damage_{axis}": f"{r.damage[k]:.6g}",
                               f"damage_rate_{axis}_1_h": f"{r.damage_rate_1_h[k]:.6g}",
                               f"remaining_life_{axis}_h": f"{r.remaining_life_h[k]:.6g}"})
            values.update({"wohler_m": f"{self.m[2 * b]:g}", "window_s": f"{r.window_covered_s:.6g}",
                           "run_s": f"{r.run_s:.6g}"})
            out.append((f"{prefix}fatigue {name}", level, msg, values))
        if self.store is None:
            out.append((prefix + "fatigue state", OK, "accumulated damage is not persisted (fatigue.state_file "
                        "is empty)", {"operating_s": f"{self.operating_s:.6g}"}))
        else:
            level, msg = self.store.status()
            out.append((prefix + "fatigue state", level, msg,
                        {"state_file": str(self.store.path), "saves": str(self.store.saves),
                         "save_errors": str(self.store.save_errors), "operating_s": f"{self.operating_s:.6g}",
                         **({"moved_to": str(self.store.moved_to)} if self.store.moved_to else {})}))
        return out
