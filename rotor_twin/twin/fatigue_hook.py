"""The live twin's fatigue counting: what twin_node calls per tick, without ROS.

:class:`TwinFatigue` turns :class:`~rotor_twin.twin.settings.TwinSettings` ``fatigue.*`` and the
model file's ``fatigue`` section into a :class:`~rotor_twin.fatigue.online.FatigueMonitor`, feeds
it every integration step of each tick (``TickOutput.step_forces_n``) and says when a
``bearing_damage`` report is due (on a grid of the publish period, so the last one of a run falls
on its end).
"""
import dataclasses
import math

from ..config.fatigue import default_fatigue
from ..fatigue.online import FatigueMonitor, FatigueSettings
from ..fatigue.rainflow import warm_up
from .settings import TwinSettings

__all__ = ["TwinFatigue", "fatigue_settings"]


def fatigue_settings(s: TwinSettings) -> FatigueSettings:
    return FatigueSettings(window_s=s.fatigue_window_s, blocks=s.fatigue_window_blocks,
                           warn_remaining_life_h=s.fatigue_warn_remaining_life_h,
                           error_remaining_life_h=s.fatigue_error_remaining_life_h,
                           state_file=s.fatigue_state_file, save_period_s=s.fatigue_save_period_s)


class TwinFatigue:
    """Fatigue monitor of one twin.

    Parameters
    ----------
    spec : ModelSpec
    settings : TwinSettings
    bearing_names : sequence of str
    dt_s : float
        The twin's integration step [s].
    """

    def __init__(self, spec, settings: TwinSettings, bearing_names, dt_s):
        fat = spec.fatigue or default_fatigue(len(spec.bearings))
        warm_up()                   # compile before the first tick, not during it
        self.monitor = FatigueMonitor(bearing_names, fat, fatigue_settings(settings), dt_s)
        self.channels = self.monitor.channels
        self.nb2 = len(self.channels)
        self.period_s = 1.0 / settings.fatigue_publish_rate_hz
        self.next_k = None

    def after_tick(self, out):
        """Feed one tick; returns a :class:`~rotor_twin.fatigue.online.FatigueReport` when one is due, else None."""
        steps = out.step_forces_n
        self.monitor.update(out.t_s, None if steps is None else steps[:, :self.nb2], repeated=out.at_rest)
        k = math.floor(out.t_s / self.period_s + 1e-6)
        if self.next_k is None:
            self.next_k = k + 1
            return None
        if k >= self.next_k or k < self.next_k - 1:       # due, or the clock went back
            self.next_k = k + 1
            return self.monitor.report()
        return None

    def statuses(self):
        return self.monitor.statuses()

    def update_settings(self, s: TwinSettings):
        """Apply live-changeable thresholds."""
        self.monitor.settings = dataclasses.replace(self.monitor.settings,
                                                    warn_remaining_life_h=s.fatigue_warn_remaining_life_h,
                                                    error_remaining_life_h=s.fatigue_error_remaining_life_h)

    def close(self):
        """Save the accumulated damage (on shutdown)."""
        return self.monitor.save()
