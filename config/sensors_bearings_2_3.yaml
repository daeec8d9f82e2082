# Example sensors for `rotor-twin simulate MODEL --sensors config/sensors_bearings_2_3.yaml`
# (the same list may stand as a `sensors:` section in a model file).  Seismic accelerometers,
# x and y, at bearings 2 and 3, where the 200x excitation shows (about 4 and 1 mm/s^2 at
# 8.6 rpm, against 0.01-0.3 at bearings 1 and 4).  Noise 1e-4 m/s^2 RMS, a good accelerometer's
# over 1 kHz; sampled at 2 kHz to carry that 1 kHz band (the upper edge of ISO 20816-21's
# velocity band).  A run's --dt must divide the sample period: --dt 0.0005 (or 0.00025, ...).
sensors:
  - {name: bearing_2_ax, z_m: 5.0, axis: x, quantity: acceleration, noise_std: 1.0e-4, sample_rate_hz: 2000.0}
  - {name: bearing_2_ay, z_m: 5.0, axis: y, quantity: acceleration, noise_std: 1.0e-4, sample_rate_hz: 2000.0}
  - {name: bearing_3_ax, z_m: 8.0, axis: x, quantity: acceleration, noise_std: 1.0e-4, sample_rate_hz: 2000.0}
  - {name: bearing_3_ay, z_m: 8.0, axis: y, quantity: acceleration, noise_std: 1.0e-4, sample_rate_hz: 2000.0}
