"""Driveline specification (placeholder until the driveline lands)."""
from dataclasses import dataclass

__all__ = ["DrivelineSpec", "parse_driveline"]


@dataclass(frozen=True)
class DrivelineSpec:
    """Placeholder."""


def parse_driveline(node):
    return None
