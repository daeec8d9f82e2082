"""The model file's ``sensors`` section: vibration sensors on the shaft (issue 17, item 2).

Each sensor measures one axis (x or y, the model's lateral directions) of one quantity at an axial
position z: the shaft's ``displacement`` [m], ``velocity`` [m/s] or ``acceleration`` [m/s^2] at
the node nearest z (bearings, disks and sources have nodes of their own; a sensor placed at a
bearing measures the journal there).  ``noise_std`` is the standard deviation of its white
measurement noise in the quantity's SI unit; ``sample_rate_hz`` its sampling rate.  The section is
optional: no sensors, no change to anything else the model file describes.

Example (accelerometers at bearings 2 and 3; 1e-4 m/s^2 RMS is a good seismic accelerometer's
noise over 1 kHz, and 2 kHz sampling carries that 1 kHz band, the upper edge of ISO 20816-21's
velocity band)::

    sensors:
      - {name: b2_ax, z_m: 5.0, axis: x, quantity: acceleration, noise_std: 1.0e-4, sample_rate_hz: 2000}
      - {name: b2_ay, z_m: 5.0, axis: y, quantity: acceleration, noise_std: 1.0e-4, sample_rate_hz: 2000}
"""
from dataclasses import dataclass

from ._checks import ConfigError

__all__ = ["SensorSpec", "parse_sensors", "QUANTITIES", "AXES", "UNITS", "MAX_SENSORS", "MAX_SAMPLE_RATE_HZ",
           "MAX_NOISE_STD"]

QUANTITIES = ("displacement", "velocity", "acceleration")
AXES = ("x", "y")
UNITS = {"displacement": "m", "velocity": "m/s", "acceleration": "m/s^2"}
MAX_SENSORS = 256
MAX_SAMPLE_RATE_HZ = 1.0e5
"""Highest sample rate [Hz]; a run's time step must divide the sample period."""
MAX_NOISE_STD = 1.0e3
"""Largest noise standard deviation, in the quantity's SI unit."""


@dataclass(frozen=True)
class SensorSpec:
    """One sensor: name, axial position [m], axis (x, y), quantity, noise std [SI], sample rate [Hz]."""

    name: str
    z_m: float
    axis: str
    quantity: str
    noise_std: float
    sample_rate_hz: float

    @property
    def unit(self):
        """SI unit of the quantity (m, m/s or m/s^2)."""
        return UNITS[self.quantity]


def parse_sensors(nodes: list, length_m: float) -> tuple:
    """The ``sensors`` list (may be empty) as a tuple of :class:`SensorSpec`, names unique."""
    if len(nodes) > MAX_SENSORS:
        raise ConfigError(f"sensors: {len(nodes)} sensors given; allowed at most {MAX_SENSORS}")
    out = []
    for i, s in enumerate(nodes):
        z = s.raw("z_m")
        if isinstance(z, (int, float)) and not isinstance(z, bool) and not (0.0 <= z <= length_m):
            raise s.err("z_m", f"{z:g} m lies outside the shaft; allowed range [0, {length_m:g}] m")
        spec = SensorSpec(
            name=s.text("name", f"sensor_{i + 1}"), z_m=s.number("z_m", lo=0.0, hi=length_m),
            axis=s.text("axis", choices=AXES), quantity=s.text("quantity", choices=QUANTITIES),
            noise_std=s.number("noise_std", lo=0.0, hi=MAX_NOISE_STD),
            sample_rate_hz=s.number("sample_rate_hz", lo=0.0, lo_open=True, hi=MAX_SAMPLE_RATE_HZ))
        s.reject_unknown()
        if spec.name in [o.name for o in out]:
            raise s.err("name", f"{spec.name!r} names two sensors; every sensor needs its own name")
        out.append(spec)
    return tuple(out)
