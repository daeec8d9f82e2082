"""A disk cache of built shaft models and forecast tables, keyed by what they are built from.

The key hashes the model file's validated content (``ModelSpec.sha256``), the method, the DOF and
the rotor_twin sources, so an edited model file or a code change never loads a stale model.
"""
import hashlib
import os
import pickle
from pathlib import Path

__all__ = ["ModelCache", "default_cache_dir"]


def default_cache_dir():
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rotor_twin" / "models"


class ModelCache:
    """``get_or_build(key_parts, build)``: the cached object, or ``build()`` stored for next time.

    ``directory`` None or 'off' disables the cache.  Unreadable entries are rebuilt.
    """

    def __init__(self, directory=None):
        if directory in ("off", "none"):
            self.dir = None
        else:
            self.dir = Path(directory) if directory else default_cache_dir()
        self.hits = 0
        self.misses = 0
        self.write_error = None       # why the last store failed (reported in the start-up note), or None

    @staticmethod
    def key(*parts):
        from .._jit import _source_hash
        h = hashlib.sha256(_source_hash().encode())
        for p in parts:
            h.update(repr(p).encode())
        return h.hexdigest()[:24]

    def get_or_build(self, parts, build):
        if self.dir is None:
            self.misses += 1
            return build()
        path = self.dir / f"{self.key(*parts)}.pkl"
        try:
            with open(path, "rb") as f:
                obj = pickle.load(f)
            self.hits += 1
            return obj
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
            pass
        obj = build()
        self.misses += 1
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".tmp{os.getpid()}")
            with open(tmp, "wb") as f:
                pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except OSError as exc:        # a full or read-only disk: the twin runs, without a stored model
            self.write_error = f"cannot store in {self.dir} ({exc.strerror})"
        return obj
