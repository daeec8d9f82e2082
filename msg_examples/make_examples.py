#!/usr/bin/env python3
"""Regenerate the MCAP examples in msg_examples/ (no ROS install needed).

``paper_wind.mcap`` is the paper's wind scenario as a ROS 2 bag:

* ``/wind_speed`` (std_msgs/msg/Float64, [m/s]) at 100 Hz for 100 s, t = 0, 0.01, ..., 100 s
  (both ends, 10001 samples): piecewise linear through (t, V) = (0, 0), (30, 20), (60, 20),
  (90, 0), (100, 0).  Raw and unfiltered: the wind filter belongs to the turbine model.
* ``/clock`` (rosgraph_msgs/msg/Clock) at the same instants, so a replay can drive sim time.
* ``/shaft_speed`` (std_msgs/msg/Float64, [rad/s]) at the same instants: the driveline simulation of
  the default model (``config/turbine_10mw.yaml``) under ``config/scenarios/paper_ramp.yaml`` (this
  wind through its 5 s filter) at a 1 ms step, every 10th step, so the bag drives the twin in
  follow mode (speed) as well as in plant mode (wind).

Log times are scenario time (ns from t = 0), equal to the ``/clock`` stamps; at each instant
``/clock`` is written first, then ``/wind_speed``, then ``/shaft_speed``.  The file is written as
rosbag2 writes its MCAP storage (message and chunk indexes, statistics, the ``rosbag2`` metadata
record, QoS profiles in the channel metadata), so ``rosbags``, ``ros2 bag play`` and the ``mcap``
tools read it.  It is one ``.mcap`` file rather than a bag directory because package data
(``setup.py`` ``data_files``) holds regular files only; a reader needs no ``metadata.yaml`` for it.
Usage::

    python msg_examples/make_examples.py [--out DIR]
"""
import argparse
import sys
from pathlib import Path

import numpy as np

try:
    from rotor_twin.replay import BagWriter
except ImportError:   # run from a source checkout without the package installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from rotor_twin.replay import BagWriter
from rotor_twin.replay.types import CLOCK, FLOAT64

__all__ = ["WIND_KNOTS_T_S", "WIND_KNOTS_V_M_S", "RATE_HZ", "DURATION_S", "N_SAMPLES", "wind_speed_m_s",
           "SIM_DT_S", "sample_times_ns", "driveline_shaft_speed_rad_s", "write_wind_speed", "write_clock",
           "write_shaft_speed", "make_paper_wind", "main"]

HERE = Path(__file__).resolve().parent
WIND_KNOTS_T_S = (0.0, 30.0, 60.0, 90.0, 100.0)
WIND_KNOTS_V_M_S = (0.0, 20.0, 20.0, 0.0, 0.0)
RATE_HZ = 100
DURATION_S = 100
N_SAMPLES = RATE_HZ * DURATION_S + 1   # 10001: rate x duration intervals, both ends included
SIM_DT_S = 1e-3                        # driveline step; the bag takes every (1 / RATE_HZ) / SIM_DT_S = 10th


def wind_speed_m_s(t_s):
    """Wind speed [m/s] of the paper's scenario at times ``t_s`` [s] (scalar or array)."""
    return np.interp(t_s, WIND_KNOTS_T_S, WIND_KNOTS_V_M_S)


def sample_times_ns(rate_hz=RATE_HZ, duration_s=DURATION_S):
    """Sample instants [ns], int64 array of shape (rate_hz * duration_s + 1,), exact integers."""
    return np.arange(rate_hz * duration_s + 1, dtype=np.int64) * (1_000_000_000 // rate_hz)


def driveline_shaft_speed_rad_s(t_s):
    """Shaft speed [rad/s] of the default model's driveline in the paper's scenario, at ``t_s`` [s].

    Runs ``simulate_driveline`` of ``config/turbine_10mw.yaml`` under
    ``config/scenarios/paper_ramp.yaml`` (the wind of :func:`wind_speed_m_s`, filtered 1/(5 s + 1))
    from rest, with a ``SIM_DT_S`` step to 100 s, and takes every 10th step.

    Parameters
    ----------
    t_s : ndarray, shape (N_SAMPLES,)
        The bag's sample instants [s]; must be 0, 0.01, ..., 100 (checked).

    Returns
    -------
    ndarray of float64, shape (N_SAMPLES,)
    """
    from rotor_twin.config import load_model
    from rotor_twin.driveline import load_wind_scenario, simulate_driveline
    from rotor_twin.resources import config_path

    _, wind = load_wind_scenario(config_path("scenarios/paper_ramp.yaml"))
    run = simulate_driveline(load_model(config_path("turbine_10mw.yaml")), wind, SIM_DT_S, float(DURATION_S))
    step = round(1.0 / (RATE_HZ * SIM_DT_S))
    t_run, omega = run.t_s[::step], run.omega_rad_s[::step]
    if t_run.shape != np.shape(t_s) or not np.allclose(t_run, t_s, rtol=0.0, atol=1e-9):
        raise ValueError(f"driveline samples ({t_run.size}, step {step}) do not fall on the bag's {np.size(t_s)} "
                         "sample instants")
    return np.array(omega, dtype=float)


def write_wind_speed(bag, t_ns, v_m_s):
    """Write one ``/wind_speed`` sample: log time ``t_ns`` [ns], wind speed ``v_m_s`` [m/s]."""
    bag.write("/wind_speed", FLOAT64, {"data": float(v_m_s)}, log_time_ns=t_ns)


def write_clock(bag, t_ns):
    """Write one ``/clock`` message stamped with the log time ``t_ns`` [ns]."""
    bag.write("/clock", CLOCK, {"clock": {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}}, t_ns)


def write_shaft_speed(bag, t_ns, omega_rad_s):
    """Write one ``/shaft_speed`` sample: log time ``t_ns`` [ns], shaft speed ``omega_rad_s`` [rad/s].

    :func:`make_paper_wind` calls it at every instant unless given ``shaft_speed=None``.
    """
    bag.write("/shaft_speed", FLOAT64, {"data": float(omega_rad_s)}, log_time_ns=t_ns)


def make_paper_wind(path, shaft_speed=driveline_shaft_speed_rad_s):
    """Write the paper's wind scenario bag.

    Parameters
    ----------
    path : str or Path
        Output ``.mcap`` file (overwritten), or a bag directory to create.
    shaft_speed : callable or None
        ``shaft_speed(t_s) -> omega_rad_s``, arrays of shape (N_SAMPLES,), written as
        ``/shaft_speed``; default :func:`driveline_shaft_speed_rad_s`; None: no ``/shaft_speed``.

    Returns
    -------
    int
        Number of messages written.
    """
    t_ns = sample_times_ns()
    t_s = t_ns / 1e9
    wind = wind_speed_m_s(t_s)
    omega = None if shaft_speed is None else np.asarray(shaft_speed(t_s), dtype=float)
    # Offline file: no timed flushes and no per-message index keep it small (~0.2 MB) and its
    # layout independent of wall-clock timing; readers find messages through the chunk index.
    with BagWriter(path, flush_period_s=None, compression="zstd") as bag:
        for i, t in enumerate(t_ns.tolist()):
            write_clock(bag, t)
            write_wind_speed(bag, t, wind[i])
            if omega is not None:
                write_shaft_speed(bag, t, omega[i])
        return bag.message_count


def main(argv=None):
    """Command line: regenerate the examples into ``--out`` (default: this directory)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE, help="output directory (default: %(default)s)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "paper_wind.mcap"
    count = make_paper_wind(path)
    print(f"wrote {path}: {count} messages, {path.stat().st_size / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
