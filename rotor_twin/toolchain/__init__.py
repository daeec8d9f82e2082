"""Inputs from the wind-energy toolchain: OpenFAST outputs and TurbSim full-field wind, in SI.

The files are read by NREL's ``openfast-io`` (the ``openfast`` extra); this package only adapts
what it returns: it picks the channels the twin takes, converts their units at the boundary (rpm,
deg, kN m) and checks them, each problem one line naming the file and what is wrong::

    from rotor_twin.toolchain import read_toolchain_file

    run = read_toolchain_file("run.outb")          # or run.out, or turb.bts
    run.times_ns, run.shaft_speed_rad_s, run.wind_m_s  # int64 ns from the first row; SI arrays or None

- :mod:`~rotor_twin.toolchain.series`: :class:`ToolchainSeries`, what every reader returns;
- :mod:`~rotor_twin.toolchain.read`: :func:`read_toolchain_file`, the reader by suffix;
- :mod:`~rotor_twin.toolchain.openfast`: OpenFAST ``.out`` (text) and ``.outb`` (binary);
- :mod:`~rotor_twin.toolchain.turbsim`: TurbSim ``.bts``, hub-point or rotor-averaged wind;
- :mod:`~rotor_twin.toolchain.bag`: a series as a rosbag2 bag for replay_node.
"""
from .read import is_toolchain_file, read_toolchain_file
from .series import SUFFIXES, ToolchainSeries

__all__ = ["SUFFIXES", "ToolchainSeries", "is_toolchain_file", "read_toolchain_file"]
