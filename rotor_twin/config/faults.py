"""Faults a truth run injects (issue 17, item 3): a ``faults`` list in a YAML file.

Each entry changes the machine from ``time_s`` on, stepped (``ramp_s`` 0) or ramped linearly over
``ramp_s`` seconds::

    faults:
      - {kind: bearing_stiffness, target: bearing_3, factor: 0.8, time_s: 300.0}
      - {kind: bearing_damping, target: bearing_3, factor: 1.1, time_s: 300.0}
      - {kind: excitation_amplitude, target: excitation, factor: 1.2, time_s: 300.0, ramp_s: 10.0}
      - {kind: excitation_phase, target: excitation, offset_rad: 0.785, time_s: 300.0}

``bearing_stiffness`` / ``bearing_damping`` multiply every stiffness (kxx, kxy, kyx, kyy) or
damping (dxx, ...) coefficient of the named bearing's table (tilt terms unchanged; a table
bearing only); ``excitation_amplitude`` multiplies a source's amplitude and ``excitation_phase``
adds to its phase.  The bearing faults of one run share one ``time_s`` and ``ramp_s`` (the truth
run switches once from the healthy tables to the faulty ones, blending them over the ramp).
"""
from dataclasses import dataclass

from ._checks import ConfigError, Node

__all__ = ["FaultSpec", "parse_faults", "load_faults", "FAULT_KINDS"]

FAULT_KINDS = ("bearing_stiffness", "bearing_damping", "excitation_amplitude", "excitation_phase")


@dataclass(frozen=True)
class FaultSpec:
    """One fault: kind, target (bearing or source name), factor [-] or phase offset [rad], onset [s], ramp [s]."""

    kind: str
    target: str
    time_s: float
    ramp_s: float = 0.0
    factor: float = 1.0
    offset_rad: float = 0.0

    def fraction(self, t_s):
        """How far the fault has developed at time(s) ``t_s`` [s]: 0 before, 1 after the ramp."""
        import numpy as np
        t = np.asarray(t_s, dtype=float)
        if self.ramp_s == 0.0:
            return (t >= self.time_s).astype(float)
        return np.clip((t - self.time_s) / self.ramp_s, 0.0, 1.0)


def parse_faults(nodes: list, spec) -> tuple:
    """The ``faults`` list of a file, checked against the model ``spec`` (its bearings and sources)."""
    bearings = {b.name: b for b in spec.bearings}
    sources = [e.name for e in spec.excitation]
    out = []
    for f in nodes:
        kind = f.text("kind", choices=FAULT_KINDS)
        names = list(bearings) if kind.startswith("bearing") else sources
        target = f.text("target", choices=names)
        if kind.startswith("bearing") and bearings[target].model != "table":
            raise f.err("target", f"{target} is a {bearings[target].model} bearing; faults apply to table bearings")
        phase = kind == "excitation_phase"
        out.append(FaultSpec(
            kind=kind, target=target, time_s=f.number("time_s", lo=0.0, hi=1e7),
            ramp_s=f.number("ramp_s", 0.0, lo=0.0, hi=1e7),
            factor=1.0 if phase else f.number("factor", lo=0.0, hi=1e3, lo_open=kind.startswith("bearing")),
            offset_rad=f.number("offset_rad", lo=-1e3, hi=1e3) if phase else 0.0))
        f.reject_unknown()
    timing = {(o.time_s, o.ramp_s) for o in out if o.kind.startswith("bearing")}
    if len(timing) > 1:
        raise ConfigError(f"faults: the bearing faults of one run need one time_s and ramp_s, got {sorted(timing)}")
    return tuple(out)


def load_faults(path, spec) -> tuple:
    """The faults of a YAML file with a top-level ``faults`` list."""
    from . import read_yaml
    data, _ = read_yaml(path)
    top = Node(data if data is not None else {}, "", f"{path}: ")
    faults = parse_faults(top.children("faults"), spec)
    top.reject_unknown(["faults"])
    return faults
