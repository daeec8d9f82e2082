"""``rotor-twin bench-kernel``: the shaft kernel against the minimal loop doing the same work, in one run.

For each model, along the paper scenario's speed trajectory (100 000 steps of 1 ms):

- ``kernel``: :func:`rotor_twin.sim.kernel.shaft_steps_c` as the transient runs call it (speed
  lookup, excitation, weight quantisation and table blending, the product, peak tracking);
- ``minimal``: :func:`rotor_twin.sim.kernel.minimal_steps`, the same product with one fixed
  table (on a cache line, as the kernel's) and nothing else, the state fed back so the steps stay
  sequential: the unavoidable work;
- ``row_dot``: for reference, a fixed-size loop of row dot products (the form the kernel had
  before), and ``numpy_dot``: ``W @ z`` in a numba loop (BLAS dgemv).

Load on a shared machine: the loops are timed in ``repeats`` rounds, each round running every loop
once back to back.  Reported per loop: the minimum and the median over the rounds.  The figure of
merit is the median over the rounds of the ratio kernel / minimal within a round (both measured
within the same second), with the ratio of the minima beside it (the issue's target: at most 2).
"""
import os
import time

import numpy as np

from .._jit import njit
from ..driveline import simulate_driveline
from ..reduction import build_reduced
from ..sim.discrete import discretize
from ..sim.kernel import aligned_copy, band_arrays, minimal_steps, shaft_steps_c
from ..sim.stepper import excitation_phases

__all__ = ["bench_kernel", "DEFAULT_CASES"]

DEFAULT_CASES = (("sde", 20), ("cm", 40), ("lumped", 200))


@njit
def _row_dot_steps(W, z0, n_steps):
    rows, cols = W.shape
    n2 = cols - 2
    z = z0.copy()
    new = np.zeros(rows)
    for _ in range(n_steps):
        for r in range(rows):
            a = 0.0
            for c in range(cols):
                a += W[r, c] * z[c]
            new[r] = a
        for c in range(n2):
            z[c] = new[c]
    return z


@njit
def _numpy_dot_steps(W, z0, n_steps):
    n2 = W.shape[1] - 2
    z = z0.copy()
    for _ in range(n_steps):
        new = W @ z
        for c in range(n2):
            z[c] = new[c]
    return z


def _timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _work(loops, k, m, n_state):
    """The work the loops did, from what they computed (untimed calls with the timed arguments).

    ``kernel_steps_done``: steps the kernel wrote outputs for, in a call with an output buffer that
    ends in the same state as a call without one (else 0); ``minimal_vs_numpy_dot`` and
    ``row_dot_vs_numpy_dot``: the largest difference of the final states from the BLAS loop's,
    relative to its largest entry (the three do the same product over the same ``k`` steps);
    ``state_max``: that largest entry (0 would mean no forcing reached the state).
    """
    y = np.full((k, m), np.nan)
    same = np.array_equal(loops["kernel"](), loops["kernel"](y))
    ref = loops["numpy_dot"]()[:n_state]
    scale = float(np.abs(ref).max())
    rel = {name: float(np.abs(loops[name]()[:n_state] - ref).max() / scale) if scale > 0 else float("nan")
           for name in ("minimal", "row_dot")}
    return {"kernel_steps_done": int(np.isfinite(y).all(axis=1).sum()) if same else 0,
            "minimal_vs_numpy_dot": rel["minimal"], "row_dot_vs_numpy_dot": rel["row_dot"], "state_max": scale}


def bench_kernel(spec, wind, t_end_s, cases=DEFAULT_CASES, dt_s=1e-3, repeats=5, elastic=True, progress=None):
    """Measure ns per step of the kernel and of the minimal loop for each (method, dof).

    Returns a dict with ``rows`` (one per case: method, dof, states, rows x columns, the median and
    minimum ns per step of each loop over the rounds, ``ratio`` = median over the rounds of kernel /
    minimal in the same round, ``ratio_of_min``, and the work done, see :func:`_work`), ``steps``
    (per loop call), ``load`` and ``load_after`` (os.getloadavg before and after).
    """
    load0 = list(os.getloadavg())
    dl = simulate_driveline(spec, wind, dt_s, t_end_s)
    om = np.ascontiguousarray(dl.omega_rad_s)
    k = om.shape[0]
    out = []
    for method, dof in cases:
        model = build_reduced(spec, method, dof)
        disc = discretize(model, dt_s, float(om.max()), float(om.min()), elastic=elastic)
        ph = excitation_phases(model.excitation, dl.theta_rad)
        amp = np.ascontiguousarray(model.excitation_amplitude(om), dtype=float)
        lo, hi = band_arrays(disc.band, disc.n_state, disc.n_inputs)
        Wc = disc.Wc
        T = aligned_copy(Wc[Wc.shape[0] // 2])           # as the kernel's blended table
        Wrow = np.ascontiguousarray(T.T)
        z0 = np.zeros(T.shape[0])
        z0[disc.n_state:] = 1.0e4
        m = disc.m

        def kernel(y=None, disc=disc, Wc=Wc, ph=ph, amp=amp, m=m, lo=lo, hi=hi):
            x = np.zeros(disc.n_state)
            shaft_steps_c(Wc, disc.grid_start_rad_s, disc.grid_step_rad_s, x, om, ph, amp,
                          np.zeros((0, m)) if y is None else y, np.zeros((0, disc.n_state)), 1, 1,
                          np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m), 128, lo, hi)
            return x

        loops = {"kernel": kernel,
                 "minimal": lambda T=T, z0=z0, lo=lo, hi=hi, ni=disc.n_inputs: minimal_steps(T, z0, k, lo, hi, ni),
                 "row_dot": lambda W=Wrow, z0=z0: _row_dot_steps(W, z0, k),
                 "numpy_dot": lambda W=Wrow, z0=z0: _numpy_dot_steps(W, z0, k)}
        for f in loops.values():                 # compile / load from cache
            f()
        times = {name: [] for name in loops}
        for _ in range(repeats):
            for name, f in loops.items():
                times[name].append(_timed(f))
        ns = {name: np.array(v) * 1e9 / k for name, v in times.items()}
        row = {"method": method, "dof": dof, "states": disc.n_state, "rows": T.shape[1], "columns": T.shape[0],
               "blocks": None if disc.band is None else [d for _, d in disc.band], "repeats": repeats}
        for name, v in ns.items():
            row[f"{name}_ns_per_step"] = float(np.median(v))
            row[f"{name}_min_ns_per_step"] = float(v.min())
        row["ratio"] = float(np.median(ns["kernel"] / ns["minimal"]))
        row["ratio_of_min"] = float(ns["kernel"].min() / ns["minimal"].min())
        row.update(_work(loops, k, m, disc.n_state))
        out.append(row)
        if progress:
            progress(out[-1])
    return {"rows": out, "steps": k, "dt_s": dt_s, "elastic": elastic, "load": load0,
            "load_after": list(os.getloadavg())}


def format_table(report):
    """Markdown table of a :func:`bench_kernel` report."""
    lines = ["| model | states | table rows x cols | kernel ns/step (min / median) | minimal ns/step (min / median) | "
             "kernel / minimal (median of rounds; of minima) | row-dot ns/step | numpy dot ns/step |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in report["rows"]:
        lines.append(f"| {r['method']} {r['dof']} | {r['states']} | {r['rows']} x {r['columns']} | "
                     f"{r['kernel_min_ns_per_step']:.0f} / {r['kernel_ns_per_step']:.0f} | "
                     f"{r['minimal_min_ns_per_step']:.0f} / {r['minimal_ns_per_step']:.0f} | "
                     f"**{r['ratio']:.2f}**; {r['ratio_of_min']:.2f} | "
                     f"{r['row_dot_ns_per_step']:.0f} | {r['numpy_dot_ns_per_step']:.0f} |")
    la, lb = report["load"], report.get("load_after", report["load"])
    n = report["rows"][0]["repeats"] if report["rows"] else 0
    lines.append("")
    lines.append(f"{report['steps']} steps of {report['dt_s'] * 1e3:g} ms along the scenario's speed; {n} rounds, "
                 "each running every loop once back to back; times are the minimum / median over the rounds; "
                 "kernel / minimal is the median over the rounds of the ratio within a round (then the ratio of "
                 f"the minima). Load average before {la[0]:.2f} / {la[1]:.2f} / {la[2]:.2f}, after "
                 f"{lb[0]:.2f} / {lb[1]:.2f} / {lb[2]:.2f} (1/5/15 min). For cm, 'states' counts first-order states "
                 "(a conjugate pair is 2).")
    return "\n".join(lines)
