"""The twin's operating modes and controller choices, named once.

Both are ``str`` enums, so a member compares equal to its parameter value (``Mode.FOLLOW ==
"follow"``) and the parameter table's choices are generated from them.
"""
from enum import Enum

__all__ = ["Mode", "Controller", "choices"]


class Mode(str, Enum):
    """Where the shaft speed comes from."""

    FOLLOW = "follow"
    """The speed comes in on a topic (``shaft_speed``)."""
    PLANT = "plant"
    """The twin integrates the driveline itself and publishes the speed."""


class Controller(str, Enum):
    """Plant mode: who commands generator torque and pitch."""

    BUILTIN = "builtin"
    """The model file's controllers, inside the twin."""
    EXTERNAL = "external"
    """The last commands received on the command topics (built-in until the first one)."""
    EXTERNAL_WITH_FALLBACK = "external_with_fallback"
    """External, falling back to built-in when a command is older than ``command_timeout_s``."""


def choices(enum_cls) -> tuple:
    """The parameter values of an enum's members, in definition order."""
    return tuple(m.value for m in enum_cls)
