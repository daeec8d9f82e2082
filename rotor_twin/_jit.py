"""Optional numba JIT: ``njit`` compiles with numba when it is installed, else returns the function.

Kernels written for numba are plain Python loops over floats and numpy arrays, so they stay
correct (only slower) without numba.  ``HAVE_NUMBA`` tells which one is in use; set the
environment variable ``ROTOR_TWIN_NO_JIT=1`` to force the pure-Python path (for debugging).

Compiled kernels are cached on disk so start-up pays compilation once.  numba's own cache checks
only the source file of the compiled function, not the functions it inlines from other modules,
so an edit to a helper could run stale machine code.  Unless ``NUMBA_CACHE_DIR`` is set, the cache
therefore lives in a directory named by a hash of all rotor_twin sources and the numba version
(``$XDG_CACHE_HOME/rotor_twin/numba/<hash>``): any source change starts a fresh cache.
"""
import hashlib
import os
import tempfile
from pathlib import Path

__all__ = ["njit", "HAVE_NUMBA", "cache_dir"]

try:
    if os.environ.get("ROTOR_TWIN_NO_JIT"):
        raise ImportError("disabled by ROTOR_TWIN_NO_JIT")
    import numba as _numba
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None
    HAVE_NUMBA = False

_CACHE_DIR = None


def _source_hash():
    h = hashlib.sha256(getattr(_numba, "__version__", "").encode())
    root = Path(__file__).resolve().parent
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def cache_dir():
    """The numba cache directory in use (None without numba)."""
    global _CACHE_DIR
    if _numba is None:
        return None
    if _CACHE_DIR is None:
        if os.environ.get("NUMBA_CACHE_DIR"):
            _CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
        else:
            base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
            for root in (base, Path(tempfile.gettempdir())):
                d = root / "rotor_twin" / "numba" / _source_hash()
                try:
                    d.mkdir(parents=True, exist_ok=True)
                    probe = d / ".write_test"
                    probe.write_text("")
                    probe.unlink()
                except OSError:
                    continue
                _CACHE_DIR = str(d)
                break
            else:  # no writable place: compile without an on-disk cache
                _CACHE_DIR = ""
        _numba.config.CACHE_DIR = _CACHE_DIR
    return _CACHE_DIR


def njit(*args, **kwargs):
    """``numba.njit(cache=True, ...)`` if numba is available, else a no-op decorator."""
    if _numba is None:
        if args and callable(args[0]):
            return args[0]
        return lambda f: f
    kwargs.setdefault("cache", bool(cache_dir()))
    if args and callable(args[0]):
        return _numba.njit(**kwargs)(args[0])
    return _numba.njit(*args, **kwargs)
