"""The shaft kernel along a given trajectory: :func:`run_shaft` and its result :class:`ShaftRun`.

A whole transient run (:func:`rotor_twin.sim.stream.run_transient`, and through it
:func:`rotor_twin.sim.transient.simulate`), the twin's core, the sweep and the benchmark all
integrate a discretised shaft model (:class:`~rotor_twin.sim.discrete.DiscreteShaft`) along
samples of speed and shaft angle through this one function; :func:`warm_up` compiles its kernel
before the first timed call.
"""
import time
from dataclasses import dataclass

import numpy as np

from .discrete import DiscreteShaft
from .stepper import ShaftStepper, excitation_phases

__all__ = ["ShaftRun", "run_shaft", "warm_up"]


@dataclass(frozen=True, eq=False)
class ShaftRun:
    """Output of the shaft kernel along a trajectory.

    Attributes
    ----------
    forces_n : ndarray, shape (k_out, m)
        Bearing forces every ``decimate`` steps (rows b1 fx, b1 fy, ...).
    states : ndarray, shape (k_q, 2 n)
        [q, q'] every ``decimate_states`` steps (0 rows if not kept).
    peak_max_n, peak_min_n, peak_abs_n : ndarray, shape (m,)
        Maximum, minimum and largest magnitude of each force over every step.
    wall_s : float
        Kernel wall time.
    """

    forces_n: np.ndarray
    states: np.ndarray
    peak_max_n: np.ndarray
    peak_min_n: np.ndarray
    peak_abs_n: np.ndarray
    final_state: np.ndarray
    wall_s: float


def run_shaft(disc: DiscreteShaft, omega_rad_s, theta_rad, x0=None, decimate=1, decimate_states=0,
              levels=128, progress=None, stepper: ShaftStepper = None) -> ShaftRun:
    """Integrate a discretised shaft model along (omega_k, theta_k) samples on its time step.

    ``theta_rad`` is the absolute shaft angle (each source's phase is p_s theta + xi_s,
    :func:`~rotor_twin.sim.stepper.excitation_phases`).  ``progress`` (a
    :class:`~rotor_twin.progress.Progress` over 100) runs the kernel in 50 chunks and reports
    between them; the result is the same (the chunks hand over the state).  A ``stepper``
    continues from its state (give no ``x0``) and keeps its running peaks, so a run in
    chunks hands it from one to the next.
    """
    om = np.ascontiguousarray(omega_rad_s, dtype=float)
    ph = excitation_phases(disc.model.excitation, theta_rad)
    k = om.shape[0]
    if stepper is None:
        stepper = ShaftStepper(disc)
        if x0 is not None:
            stepper.reset(np.array(x0, dtype=float))
    elif x0 is not None:
        raise ValueError("run_shaft: give x0 or a stepper, not both")
    y = np.zeros(((k + decimate - 1) // decimate if decimate else 0, disc.m))
    q = np.zeros(((k + decimate_states - 1) // decimate_states, 2 * disc.n) if decimate_states else (0, 2 * disc.n))
    dy, dq = max(decimate, 1), max(decimate_states, 1)
    t0 = time.perf_counter()
    if progress is None:
        stepper.integrate(om, ph, y, q, dy, dq, levels)
    else:
        step = -(-k // 50)
        step = -(-step // (dy * dq)) * dy * dq          # chunk boundaries on both output grids
        for a in range(0, k, step):
            b = min(a + step, k)
            stepper.integrate(om[a:b], ph[a:b], y[a // dy:] if y.shape[0] else y, q[a // dq:] if q.shape[0] else q,
                              dy, dq, levels)
            progress.update(int(100 * b / k))
    wall = time.perf_counter() - t0
    return ShaftRun(y, q, stepper.peak_max_n, stepper.peak_min_n, stepper.peak_abs_n, stepper.x, wall)


def warm_up(disc: DiscreteShaft):
    """Compile (or load from cache) the shaft kernel with this model's array types."""
    run_shaft(disc, np.zeros(3), np.zeros(3), decimate=1, decimate_states=1)
