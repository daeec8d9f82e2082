"""The fatigue monitor's state file: accumulated damage that survives restarts.

The file is JSON (``format: rotor_twin.fatigue_state``, ``version: 1``) holding the channel
labels, their Woehler exponents, the operating time and the lifetime rainflow counter (its sums
and its residue stack, so a restart continues the count as if the series had not stopped).  It is
written atomically: a temporary file in the same directory, flushed and fsynced, then
``os.replace``.  A reader therefore sees the old file or the new one, never half of one.

Loading never silently resets: a missing file is reported (WARN: damage starts from zero), and a
file that cannot be used (not JSON, another format or version, other channels or exponents,
non-finite numbers) is moved aside to ``<file>.corrupt-<n>`` and reported (ERROR: damage
restarted from zero; the old file kept for inspection).
"""
import json
import math
import os
from pathlib import Path

from ..monitor.levels import ERROR, OK, WARN

__all__ = ["FatigueStateFile", "FORMAT", "VERSION"]

FORMAT = "rotor_twin.fatigue_state"
VERSION = 1


class FatigueStateFile:
    """Load and save the state of one twin's fatigue monitor.

    Parameters
    ----------
    path : str or Path
    channels : sequence of str
        Channel labels the file must hold (``bearing_1.fx``, ...).
    wohler_m : sequence of float
        Their exponents (a file counted with other exponents is not used).
    """

    def __init__(self, path, channels, wohler_m):
        self.path = Path(path)
        self.channels = list(channels)
        self.wohler_m = [float(m) for m in wohler_m]
        self.load_level, self.load_message = OK, f"state file {self.path} not read yet"
        self.write_error = None
        self.saves = 0
        self.save_errors = 0
        self.moved_to = None

    def load(self):
        """The saved state (dict) or None; ``load_level`` and ``load_message`` say what happened."""
        if not self.path.exists():
            self.load_level = WARN
            self.load_message = (f"no state file {self.path}: accumulated damage started from 0 "
                            "(expected on a first start only)")
            return None
        try:
            doc = json.loads(self.path.read_text())
            self._check(doc)
            self.load_level = OK
            self.load_message = f"accumulated damage restored from {self.path} ({doc['operating_s']:.6g} s operated)"
            return doc
        except (OSError, ValueError, TypeError, KeyError) as exc:
            self.reject(exc)
            return None

    def reject(self, exc):
        """The loaded file cannot be used (``exc`` says why): move it aside and report ERROR."""
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        self.moved_to = self._move_aside()
        kept = f"kept as {self.moved_to}" if self.moved_to else "could not be moved aside"
        self.load_level = ERROR
        self.load_message = (f"state file {self.path} is unusable ({reason}); {kept}; accumulated damage "
                             "restarted from 0")

    def _check(self, doc):
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise ValueError(f"not a {FORMAT} file")
        if doc.get("version") != VERSION:
            raise ValueError(f"version {doc.get('version')!r}, expected {VERSION}")
        if doc.get("channels") != self.channels:
            raise ValueError(f"channels {doc.get('channels')} differ from this twin's {self.channels}")
        if [float(m) for m in doc.get("wohler_m", [])] != self.wohler_m:
            raise ValueError(f"Woehler exponents {doc.get('wohler_m')} differ from the model's {self.wohler_m}")
        op = doc.get("operating_s")
        if not isinstance(op, (int, float)) or not math.isfinite(op) or op < 0:
            raise ValueError(f"operating_s {op!r} is not a finite time >= 0")
        if not isinstance(doc.get("counter"), dict):
            raise ValueError("no counter")

    def _move_aside(self):
        for i in range(1, 1000):
            target = self.path.with_name(f"{self.path.name}.corrupt-{i}")
            if not target.exists():
                try:
                    os.replace(self.path, target)
                    return target
                except OSError:
                    return None
        return None

    def save(self, counter_state, operating_s, extra=None):
        """Write the state atomically; returns True, or False (and reports why) when it failed."""
        doc = {"format": FORMAT, "version": VERSION, "channels": self.channels, "wohler_m": self.wohler_m,
               "operating_s": float(operating_s), "counter": counter_state, **(extra or {})}
        tmp = self.path.with_name(f".{self.path.name}.tmp-{os.getpid()}")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(tmp, "w") as fh:
                json.dump(doc, fh)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.path)
            try:
                fd = os.open(self.path.parent, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
            except OSError:
                pass
        except OSError as exc:
            self.save_errors += 1
            self.write_error = f"cannot write state file {self.path}: {exc.strerror or exc}"
            return False
        self.saves += 1
        self.write_error = None
        return True

    def status(self):
        """(level, message): the load's outcome, or ERROR while the last write failed."""
        if self.write_error:
            return ERROR, self.write_error
        return self.load_level, self.load_message
