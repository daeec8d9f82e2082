"""rotor_twin: real-time digital twin of wind-turbine drive-shaft bending vibration.

The packages, low layer to high (``docs/architecture.md`` gives the order that
``test/test_repo.py`` enforces):

- ``config``: the model file as frozen dataclasses, strict YAML, one-line ``ConfigError``; the
  parameter machinery every node's settings use (``config.params``);
- ``replay``: rosbag2 bags read and written without rclpy (rosbags, mcap);
- ``model``: elements, bearings, assembly (M, K(Ω), B(Ω), G, forcing); ``modal``: eigen-solves;
- ``reduction``: lumped, static, SDE, Craig-Bampton and complex modes behind ``ReducedModel``;
- ``driveline``: aerodynamics, controllers, brake, wind scenarios;
- ``sim``: exact discretisation, the numba kernel, the stepper, transient runs and writers;
- ``analysis``, ``monitor``, ``fatigue``: Campbell and harmonic analysis, the alarm and forecast,
  rainflow counting;
- ``estimate``: the speed-scheduled Kalman filter on a reduced model (states and excitation);
- ``twin``: the live twin without ROS (settings, core, loop and its sink protocol, health);
- ``sweep``: load-case sweeps on Dask;
- ``ros``: the nodes; ``bench``: the ``rotor-twin bench-*`` benchmarks. Only these two import
  rclpy or a ``*_msgs`` package;
- ``cli*``, ``demo``, ``entry``: the commands.
"""
__all__ = ["__version__"]
__version__ = "0.1.0"
