"""A sensors list from its own YAML file, or the model file's ``sensors`` section (:mod:`.sensors`)."""
from . import read_yaml
from ._checks import ConfigError, Node
from .sensors import parse_sensors

__all__ = ["load_sensors"]


def load_sensors(path, spec, key="--sensors"):
    """Sensors of a YAML file with a top-level ``sensors`` list (or, ``path`` empty, the model file's).

    ``key`` names the option or parameter that gave ``path`` in the one-line ConfigError.
    """
    if not path:
        if not spec.sensors:
            raise ConfigError(f"{key}: {spec.source or 'the model file'} has no sensors section; give a file "
                              "with one (e.g. config/sensors_bearings_2_3.yaml)")
        return spec.sensors
    data, _ = read_yaml(path)
    top = Node(data if data is not None else {}, "", f"{path}: ")
    sensors = parse_sensors(top.children("sensors"), spec.shaft.length_m)
    top.reject_unknown(["sensors"])
    if not sensors:
        raise ConfigError(f"{path}: sensors: the list is empty; give at least one sensor")
    return sensors
