"""Diagnostic levels, the result object every monitor returns, and number formatting for its text.

The levels are the integer values of ``diagnostic_msgs/DiagnosticStatus`` (OK = 0, WARN = 1,
ERROR = 2, STALE = 3), defined here without importing ROS so that the monitor stays ROS-free.  The
ROS adapter copies a :class:`Status` into a DiagnosticStatus: ``level`` to ``level``, ``message``
to ``message`` and ``values`` to the list of KeyValue pairs.
"""
import math
from dataclasses import dataclass, field

__all__ = ["OK", "WARN", "ERROR", "STALE", "LEVEL_NAMES", "level_name", "worst", "Status", "fmt_num", "fmt_value",
           "fmt_force"]

OK = 0
WARN = 1
ERROR = 2
STALE = 3

LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def level_name(level):
    """The name of a level ('OK', 'WARN', 'ERROR', 'STALE')."""
    return LEVEL_NAMES[int(level)]


def worst(levels):
    """The most severe of ``levels`` (their maximum, so STALE ranks above ERROR); OK when empty.

    This is the numeric maximum.  ``diagnostic_aggregator`` ranks a group with some stale members
    differently (it reports ERROR unless all are stale); that is the aggregator's business.
    """
    return max(levels, default=OK)


@dataclass(frozen=True)
class Status:
    """One diagnostic result, ready to be copied into a DiagnosticStatus.

    Attributes
    ----------
    level : int
        OK, WARN, ERROR or STALE.
    message : str
        One human-readable line (SI units; rpm allowed in text).
    values : dict of str to str
        Machine-readable key/value pairs (numbers formatted by :func:`fmt_value`).
    """
    level: int
    message: str
    values: dict = field(default_factory=dict)


def fmt_num(x, sig=3):
    """A number for a message: ``sig`` significant digits, at least one decimal, no exponent if avoidable.

    Examples: 3.1 -> '3.1', 2.6913 -> '2.69', -1 -> '-1.0', 25.69 -> '25.7', 12345.6 -> '12346',
    NaN -> 'nan'.
    """
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0.0:
        return "0.0"
    mag = math.floor(math.log10(abs(x)))
    if mag < -4 or mag > 14:
        return f"{x:.{sig}g}"
    decimals = max(sig - 1 - mag, 0)
    s = f"{x:.{decimals}f}"
    if "." in s:
        s = s.rstrip("0")
        if s.endswith("."):
            s += "0"
    return s


def fmt_value(x):
    """A number for a ``values`` entry: 6 significant digits ('28500', '0.0123', 'nan', 'inf')."""
    return f"{float(x):.6g}"


def fmt_force(f_n):
    """A force for a message, in kN with one decimal ('30.0 kN'), or in N below 1 kN ('850 N')."""
    f_n = float(f_n)
    if not math.isfinite(f_n):
        return f"{f_n} N"
    if abs(f_n) >= 999.95:
        return f"{f_n / 1000.0:.1f} kN"
    return f"{f_n:.0f} N"
