"""Transient runs of a shaft model: exact step maps, the kernel and streamed runs (no ROS).

| module | what |
|---|---|
| ``discrete`` | exact discretisation on a uniform speed grid (``DiscreteShaft``, ``discretize``) |
| ``kernel`` | the hot loop over many steps (numba) |
| ``extended`` | the kernel's recurrence in extended precision (the accuracy reference) |
| ``stepper`` | one shaft stepper: tables, state and excitation phase (offline runs and the live core) |
| ``shaft`` | the kernel along a given speed trajectory (``run_shaft``, ``warm_up``) |
| ``stream`` | transient runs in chunks, memory bounded by the chunk |
| ``transient`` | the paper's transient run: the driveline's speed drives a shaft model |
| ``writers``, ``io`` | streaming results to CSV / NPZ / MCAP; wind sources and result files |
| ``reference`` | the solve_ivp reference solution (Radau / BDF) |
"""
