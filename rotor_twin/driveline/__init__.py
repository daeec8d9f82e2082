"""The driveline: rigid-body rotation, aerodynamics, generator and pitch control, brake, wind.

J dOmega/dt = T_aero - T_gen - T_loss - T_brake on one inertia (the shaft's bending does not feed
back).  The per-step functions are numba kernels on packed float arrays (:mod:`.layout`); this
package's top level is the Python layer:

>>> from rotor_twin.config import load_model                              # doctest: +SKIP
>>> from rotor_twin.driveline import load_wind_scenario, simulate_driveline   # doctest: +SKIP
>>> _, wind = load_wind_scenario("config/scenarios/paper_ramp.yaml")      # doctest: +SKIP
>>> run = simulate_driveline(load_model("config/turbine_10mw.yaml"), wind, 1e-3, 100.0)  # doctest: +SKIP
>>> run.speed_rpm.max()                                                   # doctest: +SKIP
"""
from .params import DrivelineParams
from .scenario import WindSeries, load_wind_scenario
from .simulate import DrivelineBatch, DrivelinePlant, DrivelineResult, DrivelineSample, simulate_driveline

__all__ = ["DrivelineParams", "WindSeries", "load_wind_scenario", "DrivelineBatch", "DrivelinePlant",
           "DrivelineResult", "DrivelineSample", "simulate_driveline"]
