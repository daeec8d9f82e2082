"""Model files: load a YAML file into frozen, validated specifications.

>>> from rotor_twin.config import load_model
>>> spec = load_model("config/turbine_10mw.yaml")   # doctest: +SKIP

Every problem raises :class:`ConfigError` with a one-line message naming the key and what is
allowed; the CLI prints that line and exits with status 2.
"""
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from ._checks import ConfigError, Node
from .driveline import DrivelineSpec, parse_driveline
from .fatigue import FatigueSpec, SNCurveSpec, default_fatigue, parse_fatigue
from .rotor import (
    BearingSpec,
    BearingTableSpec,
    DampingSpec,
    DiskSpec,
    ExcitationSpec,
    MaterialSpec,
    Profile,
    ReductionSpec,
    ShaftSpec,
    ShortBearingSpec,
    parse_bearings,
    parse_damping,
    parse_disks,
    parse_excitations,
    parse_reductions,
    parse_shaft,
)
from .sensors import SensorSpec, parse_sensors

__all__ = [
    "ConfigError", "ModelSpec", "load_model", "MAX_FILE_BYTES", "MAX_DEPTH",
    "parse_model", "read_yaml", "yaml_load", "apply_overrides",
    "Profile", "MaterialSpec", "ShaftSpec", "DiskSpec", "BearingTableSpec", "ShortBearingSpec", "BearingSpec",
    "DampingSpec", "ExcitationSpec", "ReductionSpec", "DrivelineSpec", "FatigueSpec", "SNCurveSpec", "SensorSpec",
]

TOP_KEYS = ("name", "description", "shaft", "disks", "bearings", "damping", "excitation", "reductions",
            "driveline", "gravity_m_s2", "tables", "fatigue", "sensors")


@dataclass(frozen=True)
class ModelSpec:
    """Everything a model file describes.  ``sha256`` identifies the file's content (for caches)."""

    name: str
    shaft: ShaftSpec
    disks: tuple
    bearings: tuple
    damping: DampingSpec
    excitation: tuple               # of ExcitationSpec, one per source, in file order
    reductions: ReductionSpec
    driveline: DrivelineSpec | None
    gravity_m_s2: float = 9.81
    sha256: str = ""
    source: str = ""
    fatigue: FatigueSpec | None = None     # None only when built by hand; load_model fills the defaults
    sensors: tuple = ()                    # of SensorSpec (config/sensors.py); none unless the file has some


MAX_FILE_BYTES = 4 * 1024 * 1024
"""Largest YAML file read [bytes]: model, scenario and parameter files are a few kB."""

MAX_DEPTH = 64
"""Deepest nesting of mappings and lists accepted in a YAML file."""


class _LimitError(yaml.YAMLError):
    """A structural limit of the rotor_twin loader (nesting depth, duplicate key)."""

    def __init__(self, problem, mark):
        super().__init__(problem)
        self.problem, self.problem_mark = problem, mark


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads YAML 1.2 floats such as ``2.0e11`` and ``1e10`` as numbers, refuses
    duplicate keys (YAML says keys are unique; PyYAML would silently keep the last) and bounds
    the nesting depth (PyYAML's composer recurses, so a 5000-deep file would exhaust the stack)."""

    _depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LimitError(f"nesting deeper than {MAX_DEPTH} levels; allowed at most {MAX_DEPTH}",
                                  self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    first = seen.get(key)
                except TypeError:          # an unhashable key: SafeConstructor reports it
                    continue
                if first is not None:
                    raise _LimitError(f"duplicate key {key!r} (first at line {first}, again at line {line}); "
                                      "each key may appear once in a mapping", key_node.start_mark)
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


_FLOAT_12 = re.compile(r"""^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$""")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def yaml_load(text):
    """Parse YAML text with the rotor_twin loader (safe, YAML 1.2 floats, unique keys, bounded depth)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader derives from SafeLoader


def read_yaml(path):
    """Read a YAML file into Python data; raise ConfigError for a missing, oversized or malformed file."""
    p = Path(path)
    try:
        if p.is_file() and p.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError(f"{path}: file is {p.stat().st_size / 2**20:.1f} MiB; allowed at most "
                              f"{MAX_FILE_BYTES // 2**20} MiB")
        with open(p, "rb") as f:
            text = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a YAML file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    if len(text) > MAX_FILE_BYTES:
        raise ConfigError(f"{path}: file is larger than {MAX_FILE_BYTES // 2**20} MiB; allowed at most "
                          f"{MAX_FILE_BYTES // 2**20} MiB")
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if isinstance(exc, _LimitError):
            raise ConfigError(f"{path}: line {mark.line + 1}, column {mark.column + 1}: {problem}") from None
        raise ConfigError(f"{path}: not valid YAML{where}: {problem}") from None
    except RecursionError:
        raise ConfigError(f"{path}: nesting too deep; allowed at most {MAX_DEPTH} levels") from None
    return data, text


def parse_model(data, source="", sha256="") -> ModelSpec:
    """Validate parsed YAML data (a mapping) and return a :class:`ModelSpec`."""
    prefix = f"{source}: " if source else ""
    top = Node(data if data is not None else {}, "", prefix)
    shaft = parse_shaft(top.child("shaft"))
    length = shaft.length_m
    disks = parse_disks(top.children("disks") if top.has("disks") else [], length)
    bearings = parse_bearings(top.children("bearings"), length)
    damping = parse_damping(top.child("damping"))
    excitation = parse_excitations(top, length)
    reductions = parse_reductions(top.child("reductions"))
    driveline = parse_driveline(top.child("driveline")) if top.has("driveline") else None
    fatigue = (parse_fatigue(top.child("fatigue"), len(bearings)) if top.has("fatigue")
               else default_fatigue(len(bearings)))
    sensors = parse_sensors(top.children("sensors"), length) if top.has("sensors") else ()
    top.raw("tables", None)          # a free-form place for YAML anchors (&bearing_table) to live
    top.raw("description", None)
    spec = ModelSpec(name=top.text("name", "unnamed model"), shaft=shaft, disks=disks, bearings=bearings,
                     damping=damping, excitation=excitation, reductions=reductions, driveline=driveline,
                     gravity_m_s2=top.number("gravity_m_s2", 9.81, lo=0.0, hi=100.0), sha256=sha256,
                     source=source, fatigue=fatigue, sensors=sensors)
    top.reject_unknown(TOP_KEYS)
    return spec


_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def apply_overrides(data, overrides):
    """Set values in parsed YAML data by dotted key, e.g. ``{"bearings[1].z_m": 5.5}``.

    String values are parsed as YAML (so ``"5.9e7"``, ``"true"`` and ``"[1, 2]"`` work).  The
    data is copied first, so YAML anchors shared by several keys are not changed behind the user's
    back.  Raises ConfigError naming the key when the path does not exist.
    """
    import copy
    import json
    data = json.loads(json.dumps(data))   # unshare anchors: an override changes one place only
    for key, value in (overrides or {}).items():
        if isinstance(value, str):
            value = yaml_load(value)
        parts = key.split(".")
        node = data
        for depth, part in enumerate(parts):
            m = _PART.match(part)
            if not m:
                raise ConfigError(f"--set {key}: {part!r} is not a key name (use name or name[index])")
            name, idx = m.group(1), [int(i) for i in re.findall(r"\d+", m.group(2))]
            last = depth == len(parts) - 1 and not idx
            if not isinstance(node, dict) or (name not in node and not last):
                raise ConfigError(f"--set {key}: no key {'.'.join(parts[:depth + 1])} in the model file")
            if last:
                node[name] = copy.deepcopy(value)
                break
            node = node[name]
            for j, i in enumerate(idx):
                if not isinstance(node, list) or i >= len(node):
                    raise ConfigError(f"--set {key}: index [{i}] is out of range")
                if depth == len(parts) - 1 and j == len(idx) - 1:
                    node[i] = copy.deepcopy(value)
                else:
                    node = node[i]
    return data


def load_model(path, overrides=None) -> ModelSpec:
    """Load and validate a model file (YAML), optionally with ``overrides`` (see :func:`apply_overrides`).

    Raises ConfigError with a one-line message.  ``sha256`` covers the file and the overrides.
    """
    data, text = read_yaml(path)
    if overrides:
        data = apply_overrides(data, overrides)
        text = text + repr(sorted(overrides.items())).encode()
    return parse_model(data, source=str(path), sha256=hashlib.sha256(text).hexdigest())
