"""Load-case sweeps: IEC 61400-1 normal turbulence, cases as Dask tasks, lifetime DEL and damage.

- :mod:`.wind`: NTM hub-height wind (Kaimal), the Rayleigh distribution;
- :mod:`.cases`: one case (wind -> driveline -> shaft -> peaks, DELs, damage), model built once
  per process (on Dask: once, by the client);
- :mod:`.run`: serial, LocalCluster or an existing Dask scheduler; :mod:`.plugin`: the worker
  plugin that hands every worker the client's prepared model (imported only on Dask);
- :mod:`.lifetime`: Rayleigh-weighted lifetime DEL and Miner damage;
- :mod:`.report`: Parquet / CSV table, ``sweep.json`` and plots; :mod:`.cli`: ``rotor-twin sweep``;
- the fatigue DLC set (``sweep --dlc``): :mod:`.dlc` (cases from the table, occurrence weights,
  lifetime per DLC group), :mod:`.spectra` (load-duration, load-revolution and range-mean counts),
  :mod:`.dlc_report` (Parquet, ``dlc.json``, plots) and :mod:`.dlc_cli` (the command).
"""
from .cases import SweepSettings, run_case
from .lifetime import lifetime
from .run import case_list, run_sweep
from .wind import ntm_sigma_m_s, ntm_wind, rayleigh_bin_probabilities

__all__ = ["SweepSettings", "run_case", "case_list", "run_sweep", "lifetime", "ntm_wind", "ntm_sigma_m_s",
           "rayleigh_bin_probabilities"]
