"""Wind sources for transient runs (YAML scenario, CSV, rosbag2 bag) and result files (CSV, NPZ, MCAP)."""
from pathlib import Path

import numpy as np

from ..config import ConfigError
from ..driveline import WindSeries, load_wind_scenario

__all__ = ["load_wind_source", "save_result", "PAPER_WIND_FILTER_S"]

PAPER_WIND_FILTER_S = 5.0   # the paper's rotor-effective wind filter 1/(5 s + 1)


def load_wind_source(path, filter_time_constant_s=None, topic="/wind_speed"):
    """Wind series and default end time from a scenario YAML, a CSV or an MCAP bag.

    Parameters
    ----------
    path : str or Path
        ``.yaml``/``.yml``: a scenario (its own filter and ``t_end_s``); ``.csv``: columns
        ``time_s, wind_m_s``; a rosbag2 bag (a bag directory, ``.mcap`` or ``.db3``): a
        ``std_msgs/msg/Float64`` wind topic, every payload checked (times from the bag start).
    filter_time_constant_s : float, optional
        Rotor-effective wind filter for CSV/MCAP sources (default 5 s, as in the paper) or an
        override for a YAML scenario.

    Returns
    -------
    (WindSeries, t_end_s)
    """
    p = Path(path)
    suffix = p.suffix.lower()
    tau = PAPER_WIND_FILTER_S if filter_time_constant_s is None else float(filter_time_constant_s)
    if suffix in (".yaml", ".yml"):
        spec, wind = load_wind_scenario(p)
        if filter_time_constant_s is not None:
            wind = WindSeries(wind.times_s, wind.wind_m_s, tau)
        return wind, float(spec.t_end_s)
    if suffix == ".csv":
        wind = WindSeries.from_csv(p, tau)
        return wind, float(wind.times_s[-1])
    if suffix in (".mcap", ".db3") or p.is_dir():
        from ..replay import BagError, read_float64_series
        try:
            t, v = read_float64_series(p, topic, hint="simulate needs a complete bag: repair it with "
                                       "`mcap recover`, or replay what is readable with replay_node -p recover:=true")
        except BagError as exc:
            raise ConfigError(str(exc)) from None
        if t.size == 0:
            raise ConfigError(f"{p}: topic {topic} holds no messages")
        keep = np.concatenate([[True], np.diff(t) > 0])      # drop duplicate stamps
        bad = ~np.isfinite(v[keep]) | (v[keep] < 0)
        if np.any(bad):
            raise ConfigError(f"{p}: topic {topic} has {int(bad.sum())} wind samples that are NaN, inf or negative")
        wind = WindSeries(t[keep], v[keep], tau)
        return wind, float(wind.times_s[-1])
    if not p.exists():
        raise ConfigError(f"--scenario: {p} not found")
    raise ConfigError(f"--scenario: {p} must be a .yaml scenario, a .csv (time_s, wind_m_s) or a rosbag2 bag "
                      "(a bag directory, .mcap or .db3)")


def save_result(result, path):
    """Write a :class:`~rotor_twin.sim.transient.TransientResult` as .csv, .npz or .mcap."""
    p = Path(path)
    suffix = p.suffix.lower()
    p.parent.mkdir(parents=True, exist_ok=True)
    labels = [lab.replace(".", "_") + "_n" for lab in result.bearing_labels]
    if suffix == ".csv":
        cols = [result.t_s, result.omega_rad_s, result.theta_rad, result.pitch_rad, result.gen_torque_n_m,
                result.power_w, result.wind_m_s, *result.forces_n.T]
        header = ["t_s", "omega_rad_s", "theta_rad", "pitch_rad", "gen_torque_n_m", "power_w", "wind_m_s", *labels]
        np.savetxt(p, np.column_stack(cols), delimiter=",", header=",".join(header), comments="", fmt="%.9g")
    elif suffix == ".npz":
        np.savez_compressed(p, t_s=result.t_s, omega_rad_s=result.omega_rad_s, theta_rad=result.theta_rad,
                            pitch_rad=result.pitch_rad, gen_torque_n_m=result.gen_torque_n_m, power_w=result.power_w,
                            wind_m_s=result.wind_m_s, forces_n=result.forces_n, force_labels=np.array(labels),
                            peak_max_n=result.peak_max_n, states_t_s=result.states_t_s, states=result.states,
                            dof_labels=np.array(result.dof_labels))
    elif suffix == ".mcap":
        from ..replay import BagWriter
        from ..replay.types import FLOAT64, WRENCH_STAMPED
        names = [result.bearing_labels[2 * b].split(".")[0] for b in range(len(result.bearing_z_m))]
        with BagWriter(p) as bag:
            for k, t in enumerate(result.t_s):
                ns = int(round(t * 1e9))
                stamp = {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}
                bag.write("/shaft_speed", FLOAT64, {"data": float(result.omega_rad_s[k])}, ns)
                bag.write("/wind_speed", FLOAT64, {"data": float(result.wind_m_s[k])}, ns)
                for b, name in enumerate(names):
                    bag.write(f"/bearing_forces/{name}", WRENCH_STAMPED,
                              {"header": {"stamp": stamp, "frame_id": name},
                               "wrench": {"force": {"x": float(result.forces_n[k, 2 * b]),
                                                    "y": float(result.forces_n[k, 2 * b + 1]), "z": 0.0},
                                          "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}, ns)
    else:
        raise ConfigError(f"--out: {p} must end in .csv, .npz or .mcap")
