"""Small validators that turn a YAML mapping into checked Python values.

Every failure raises :class:`ConfigError` with a one-line message that names the key (as a dotted
path, e.g. ``bearings[2].z_m``) and what is allowed.
"""
import math
from collections.abc import Mapping, Sequence

__all__ = ["ConfigError", "Node", "MISSING"]


class ConfigError(ValueError):
    """A model, scenario or parameter file holds a value that is missing or out of range."""


MISSING = object()


def _fmt(x):
    return f"{x:g}" if isinstance(x, float) else repr(x)


class Node:
    """A view of one YAML mapping that knows its dotted path, for error messages."""

    def __init__(self, data, path="", source=""):
        if not isinstance(data, Mapping):
            where = path or "top level"
            raise ConfigError(f"{source}{where}: expected a mapping of keys to values, got {type(data).__name__}")
        self.data = data
        self.path = path
        self.source = source
        self._used = set()

    def _key(self, key):
        return f"{self.path}.{key}" if self.path else key

    def err(self, key, message):
        return ConfigError(f"{self.source}{self._key(key)}: {message}")

    def has(self, key):
        return key in self.data

    def raw(self, key, default=MISSING):
        self._used.add(key)
        if key not in self.data:
            if default is MISSING:
                raise self.err(key, "missing required key")
            return default
        return self.data[key]

    def child(self, key, default=MISSING):
        value = self.raw(key, default)
        if value is None:
            value = {}
        return Node(value, self._key(key), self.source)

    def children(self, key):
        value = self.raw(key)
        if not isinstance(value, Sequence) or isinstance(value, (str, bytes)):
            raise self.err(key, "expected a list of mappings")
        return [Node(v, f"{self._key(key)}[{i}]", self.source) for i, v in enumerate(value)]

    def number(self, key, default=MISSING, *, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
        value = self.raw(key, default)
        return check_number(value, self._key(key), self.source, lo=lo, hi=hi, lo_open=lo_open,
                            hi_open=hi_open, integer=integer)

    def boolean(self, key, default=MISSING):
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.err(key, f"expected true or false, got {value!r}")
        return value

    def text(self, key, default=MISSING, *, choices=None):
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.err(key, f"expected a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.err(key, f"{value!r} is not one of {', '.join(choices)}")
        return value

    def numbers(self, key, default=MISSING, *, lo=None, hi=None, lo_open=False, min_len=1, length=None,
                length_of="", increasing=False):
        value = self.raw(key, default)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value]
        if not isinstance(value, Sequence) or isinstance(value, (str, bytes)):
            raise self.err(key, "expected a list of numbers")
        out = tuple(check_number(v, f"{self._key(key)}[{i}]", self.source, lo=lo, hi=hi, lo_open=lo_open)
                    for i, v in enumerate(value))
        if len(out) < min_len:
            raise self.err(key, f"expected at least {min_len} values, got {len(out)}")
        if length is not None and len(out) != length:
            raise self.err(key, f"expected {length} values (one per {length_of} entry), got {len(out)}")
        if increasing and any(b <= a for a, b in zip(out, out[1:])):
            raise self.err(key, f"values must be strictly increasing, got {list(out)}")
        return out

    def reject_unknown(self, allowed=None):
        """Fail on keys this reader did not ask for (catches misspellings)."""
        known = set(allowed) if allowed is not None else self._used
        extra = sorted(str(k) for k in self.data if k not in known)
        if extra:
            raise ConfigError(f"{self.source}{self.path or 'top level'}: unknown key(s) {', '.join(extra)}; "
                              f"allowed: {', '.join(sorted(known))}")


def check_number(value, where, source="", *, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    """Return ``value`` as float (or int) if it lies in the allowed range, else raise ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{source}{where}: expected a number, got {value!r}")
    if integer and (not float(value).is_integer()):
        raise ConfigError(f"{source}{where}: expected an integer, got {value!r}")
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    rng = f"{left}{_fmt(lo) if lo is not None else '-inf'}, {_fmt(hi) if hi is not None else 'inf'}{right}"
    if not math.isfinite(value):
        raise ConfigError(f"{source}{where}: must be finite, got {value!r}; allowed range {rng}")
    bad = ((lo is not None and (value < lo or (lo_open and value == lo)))
           or (hi is not None and (value > hi or (hi_open and value == hi))))
    if bad:
        raise ConfigError(f"{source}{where}: {_fmt(value)} is outside the allowed range {rng}")
    return int(value) if integer else float(value)
