"""rotor_twin: real-time digital twin of wind-turbine drive-shaft bending vibration.

The numerical core (``config``, ``model``, ``modal``, ``reduction``, ``driveline``, ``sim``,
``analysis``, ``replay``) imports no ROS package; only ``rotor_twin.ros`` does.
"""
__all__ = ["__version__"]
__version__ = "0.1.0"
