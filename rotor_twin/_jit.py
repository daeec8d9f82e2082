"""Optional numba JIT: ``njit`` compiles with numba when it is installed, else returns the function.

Kernels written for numba are plain Python loops over floats and numpy arrays, so they stay
correct (only slower) without numba.  ``HAVE_NUMBA`` tells which one is in use; set the
environment variable ``ROTOR_TWIN_NO_JIT=1`` to force the pure-Python path (for debugging).
Compiled kernels are cached on disk (numba ``cache=True``) so start-up pays compilation once.
"""
import os

__all__ = ["njit", "HAVE_NUMBA"]

try:
    if os.environ.get("ROTOR_TWIN_NO_JIT"):
        raise ImportError("disabled by ROTOR_TWIN_NO_JIT")
    import numba as _numba
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None
    HAVE_NUMBA = False


def njit(*args, **kwargs):
    """``numba.njit(cache=True, ...)`` if numba is available, else a no-op decorator."""
    if _numba is None:
        if args and callable(args[0]):
            return args[0]
        return lambda f: f
    kwargs.setdefault("cache", True)
    if args and callable(args[0]):
        return _numba.njit(**kwargs)(args[0])
    return _numba.njit(*args, **kwargs)
