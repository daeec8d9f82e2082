"""What fits on this machine: memory needs of the dense solves, checked before they start.

A request that passes the model file's ranges can still ask for matrices that do not fit
(``shaft.n_elements: 2000`` is 8004 DOF; a damped Campbell eigen-solve of its 16008-state matrix
needs about 20 GB).  Each command estimates what it will allocate and is refused, with one line
giving the need against what is available, before anything is computed.

The estimates are bytes per n^2 (n = physical DOF, 4 x (elements + 1)), measured as peak RSS of
``rotor-twin`` on the 10 MW model at 100-300 elements (slope between sizes, so the interpreter's
own ~60 MB is excluded) and rounded up:

=====================  ==========  =========================================================
operation              bytes/n^2   what dominates
=====================  ==========  =========================================================
damped eigen-solve     320         QZ of the 2n x 2n pencil with complex eigenvectors
undamped eigen-solve   80          QZ of (K, M) with left and right vectors
harmonic response      240         complex n x n solve per speed
lumped tables          24 s + 40   C, K, G at s table speeds, plus projection temporaries
=====================  ==========  =========================================================
"""
import math
import os
import resource
from pathlib import Path

from .config import ConfigError

__all__ = ["available_bytes", "format_bytes", "require_memory", "physical_dof", "need_bytes",
           "check_dof", "check_rotor_memory", "USABLE_FRACTION", "EXPM_COPIES", "PER_N2"]

USABLE_FRACTION = 0.8
"""A request may use at most this fraction of the available memory (the rest: OS, other twins)."""

PER_N2 = {"damped_eig": 320.0, "undamped_eig": 80.0, "harmonic": 240.0, "build": 40.0}
"""Bytes per n^2 of each dense operation (see the module docstring)."""


def _read_int(path):
    try:
        text = Path(path).read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _vm_size_bytes():
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def available_bytes():
    """Memory this process can still allocate [bytes]: MemAvailable, bounded by cgroup and rlimits."""
    candidates = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                candidates.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    limit, used = _read_int("/sys/fs/cgroup/memory.max"), _read_int("/sys/fs/cgroup/memory.current")
    if limit is not None and used is not None:
        candidates.append(max(limit - used, 0))
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:                 # what is left of the address space
        candidates.append(max(soft - _vm_size_bytes(), 0))
    if not candidates:
        try:
            candidates.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError):
            return math.inf
    return min(candidates)


def format_bytes(b):
    """'1.9 GB', '340 MB', '7.3 TB' (decimal units)."""
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if b >= scale:
            return f"{b / scale:.3g} {unit}"
    return f"{b / 1e3:.3g} kB"


def require_memory(key, need, what, hint="", available=None):
    """Raise ConfigError naming ``key`` when ``need`` bytes exceed the usable memory.

    Parameters
    ----------
    key : str
        The key or option that set the size (``shaft.n_elements``, ``--dof``).
    need : float
        Estimated peak allocation [bytes].
    what : str
        What needs it, e.g. "the damped Campbell eigen-solve of 8004 DOF".
    hint : str
        What to do instead.
    available : float, optional
        Override of :func:`available_bytes` (tests).
    """
    avail = available_bytes() if available is None else available
    if need > USABLE_FRACTION * avail:
        tail = f"; {hint}" if hint else ""
        raise ConfigError(f"{key}: {what} needs about {format_bytes(need)} of memory, but "
                          f"{format_bytes(avail)} is available (at most {USABLE_FRACTION:.0%} may be used){tail}")


def physical_dof(spec, n_elements=None):
    """Physical DOF 4 x (elements + 1) of a model spec's lumped-mass model."""
    return 4 * ((spec.shaft.n_elements if n_elements is None else int(n_elements)) + 1)


def need_bytes(operation, n, speeds=4):
    """Estimated peak bytes of ``operation`` on n physical DOF (see :data:`PER_N2`)."""
    if operation == "lumped":
        return (24.0 * speeds + 40.0) * n * n
    return PER_N2[operation] * n * n


EXPM_COPIES = 24
"""Matrices of the augmented state size (2n + 2)^2 alive while the one-step maps are tabulated
(scipy's batched ``expm`` over 16 speeds and the table rows): measured 17 for the lumped model
with 800 DOF (peak RSS 564 MB, 220 MB of it the interpreter), rounded up."""


def check_dof(spec, method, dof, key="--dof", discretize=False):
    """Refuse a DOF request the model cannot give or the machine cannot hold; returns ``dof``.

    ``lumped``: dof = 4 x elements, elements within the model file's range, memory for its tables
    (and, with ``discretize``, for the exact one-step maps of a time-stepping run); ``static``/
    ``sde``/``cb``: at most the physical DOF (never silently fewer modes).
    """
    from .config.rotor import MAX_ELEMENTS
    if dof is None:
        return None
    if isinstance(dof, bool) or not isinstance(dof, int) or dof < 1:
        raise ConfigError(f"{key}: must be a positive integer, got {dof!r}")
    if method == "lumped":
        if dof % 4:
            raise ConfigError(f"{key}: for lumped must be 4 x elements (a positive multiple of 4), got {dof}")
        n_el = dof // 4
        if n_el > MAX_ELEMENTS:
            raise ConfigError(f"{key}: {dof} is {n_el} elements; allowed at most {4 * MAX_ELEMENTS} "
                              f"({MAX_ELEMENTS} elements, the model file's limit)")
        n = physical_dof(spec, n_el)
        speeds = max(len(b.table.speed_rpm) if b.table else len(b.short.speeds_rpm) for b in spec.bearings)
        need = need_bytes("lumped", n, speeds) + (EXPM_COPIES * 8.0 * (2 * n + 2) ** 2 if discretize else 0.0)
        require_memory(key, need, f"the lumped model with {dof} DOF ({n} physical)"
                       + (" and its one-step maps" if discretize else ""), "use fewer DOF or a reduction (sde)")
        return dof
    n = physical_dof(spec)
    if dof > n:
        raise ConfigError(f"{key}: {dof} {'modes' if method in ('sde', 'static') else 'DOF'} asked, but the model has "
                          f"{n} physical DOF (4 x {spec.shaft.n_elements + 1} nodes); allowed 1 to {n}")
    return dof


def check_rotor_memory(spec, operation, what, hint=""):
    """Refuse ``operation`` (a :data:`PER_N2` key) on the model file's lumped-mass model if it would not fit."""
    n = physical_dof(spec)
    require_memory("shaft.n_elements", need_bytes(operation, n),
                   f"{spec.shaft.n_elements} elements ({n} DOF): {what}", hint)
