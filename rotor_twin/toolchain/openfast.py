"""OpenFAST output files (``.out`` text, ``.outb`` binary) through ``openfast-io``, as SI series.

The files are read by ``openfast_io.FAST_output_reader`` (``load_ascii_output``,
``load_binary_output``), which reads what OpenFAST writes:

- text (``OutFileFmt`` 1): a blank line, "Predictions were generated on ...", " linked with ...",
  a blank line, "Description from the FAST input file: ...", a blank line, the channel names
  (``Time`` first), their units in parentheses, then one row per output time (OpenFAST's
  ``FAST_InitOutput`` writes these header lines);
- binary (``OutFileFmt`` 2): the layout of ``WrBinFAST`` (NWTC Subroutine Library, ``NWTC_IO.f90``):
  an int16 ``FileFmtID`` (1 with time: int32 times with a float64 scale and offset; 2 without time:
  a float64 first time and increment; 3 the same, uncompressed float64 data; 4 as 2 with an int16
  channel-name length first), int32 channel count and row count, float32 scales and offsets per
  channel (not for 3), the description, the names and units (``Time`` first, 10 characters each
  unless given), then the rows, int16 compressed as ``(value * scale + offset)`` (or float64).

What this module adds: it picks the channels the twin takes (names as OpenFAST spells them,
matched without case), converts their units at the boundary (``RotSpeed`` rpm, ``BldPitch1`` deg,
``GenTq`` kN m, ``Wind1VelX`` m/s) and checks them.  ``GenTq`` is the generator's torque; the twin
takes it as the shaft's, which holds for a direct drive (OpenFAST's ``GBRatio`` 1).
"""
import struct

import numpy as np

from ..config import ConfigError
from ..config.scenario import MAX_WIND_M_S
from ..units import DEG_TO_RAD, RPM_TO_RAD_S
from .series import ToolchainSeries, times_ns_from_s

__all__ = ["CHANNELS", "UNITS", "FILE_FORMAT_IDS", "read_openfast", "load_openfast_io"]

CHANNELS = {"shaft_speed_rad_s": "RotSpeed", "wind_m_s": "Wind1VelX", "gen_torque_n_m": "GenTq",
            "pitch_rad": "BldPitch1"}
"""The OpenFAST channel behind each field of :class:`~rotor_twin.toolchain.series.ToolchainSeries`."""

UNITS = {
    "RotSpeed": {"rpm": RPM_TO_RAD_S, "rad/s": 1.0},
    "Wind1VelX": {"m/s": 1.0},
    "GenTq": {"kN-m": 1e3, "kNm": 1e3, "kN.m": 1e3, "N-m": 1.0, "Nm": 1.0, "MN-m": 1e6},
    "BldPitch1": {"deg": DEG_TO_RAD, "rad": 1.0},
    "Time": {"s": 1.0, "sec": 1.0},
}
"""Units each channel may come in (as OpenFAST writes them, without the parentheses) and the factor to SI."""

FILE_FORMAT_IDS = {1: "WithTime", 2: "WithoutTime", 3: "NoCompressWithoutTime", 4: "ChanLen_In"}
"""OpenFAST's binary ``FileFmtID`` values (``NWTC_IO.f90``)."""


def load_openfast_io():
    """The ``openfast_io.FAST_output_reader`` module, or ConfigError naming the extra to install."""
    try:
        from openfast_io import FAST_output_reader
    except ImportError:
        raise ConfigError("reading OpenFAST and TurbSim files needs openfast-io: "
                          "pip install 'rotor_twin[openfast]'") from None
    return FAST_output_reader


def _raw(path, binary):
    """(data (n, 1 + channels), names, units, description) as openfast-io reads them."""
    reader = load_openfast_io()
    if binary:
        with open(path, "rb") as f:
            head = f.read(2)
        file_id = struct.unpack("<h", head)[0] if len(head) == 2 else None
        if file_id not in FILE_FORMAT_IDS:
            raise ConfigError(f"{path}: not an OpenFAST binary output: its FileFmtID is {file_id}, OpenFAST writes "
                              f"{', '.join(f'{k} ({v})' for k, v in FILE_FORMAT_IDS.items())}")
    try:
        if binary:
            data, info, _ = reader.load_binary_output(str(path))
        else:
            data, info = reader.load_ascii_output(str(path))
    except Exception as exc:    # openfast-io raises struct.error, ValueError, IndexError or a bare Exception
        what = "truncated, or not an OpenFAST binary output" if binary else "not an OpenFAST text output"
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{path}: {what} (openfast-io: {reason})") from None
    names = [str(n) for n in info["attribute_names"]]
    units = [str(u) for u in info["attribute_units"]]
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[0] == 0:
        raise ConfigError(f"{path}: holds no data rows")
    if data.shape[1] != len(names) or len(units) != len(names):
        raise ConfigError(f"{path}: {len(names)} channel names, {len(units)} units and {data.shape[1]} columns "
                          f"do not match")
    return data, names, units, str(info.get("description", ""))


def _column(path, data, names, units, channel, required=False):
    """Channel ``channel`` in SI (shape (n,)), or None when absent (ConfigError when ``required``)."""
    lower = [n.lower() for n in names]
    if channel.lower() not in lower:
        if required:
            raise ConfigError(f"{path}: has no {channel} channel (channels: {', '.join(names)})")
        return None
    j = lower.index(channel.lower())
    unit = units[j].strip().strip("()[]")
    factors = UNITS[channel]
    if unit not in factors:
        raise ConfigError(f"{path}: channel {channel} is in ({unit}); expected one of "
                          f"{', '.join(f'({u})' for u in factors)}")
    col = data[:, j] * factors[unit]
    bad = ~np.isfinite(col)
    if bad.any():
        raise ConfigError(f"{path}: channel {channel}: row {int(np.argmax(bad)) + 1} is not a finite number")
    return col


def _check_range(path, channel, values, lo, hi, unit, shown=1.0):
    out = (values < lo) | (values > hi)
    if out.any():
        k = int(np.argmax(out))
        allowed = f">= {lo * shown:g} {unit}" if np.isinf(hi) else f"in [{lo * shown:g}, {hi * shown:g}] {unit}"
        raise ConfigError(f"{path}: channel {channel}: {int(out.sum())} rows outside the allowed range, which is "
                          f"{allowed} (row {k + 1}: {values[k] * shown:g} {unit})")


def read_openfast(path) -> ToolchainSeries:
    """Read an OpenFAST ``.out`` (text) or ``.outb`` (binary) output into a :class:`ToolchainSeries`.

    Needs ``Time`` and at least one of ``RotSpeed`` and ``Wind1VelX``; ``GenTq`` and ``BldPitch1``
    are read when present.  ``RotSpeed`` must be >= 0 (the twin's speed input takes no negative
    speed) and ``Wind1VelX`` in [0, 80] m/s.
    """
    binary = str(path).lower().endswith(".outb")
    data, names, units, description = _raw(path, binary)
    t = _column(path, data, names, units, "Time", required=True)
    if names[0].lower() != "time":
        raise ConfigError(f"{path}: the first channel is {names[0]}, OpenFAST writes Time first")
    cols = {field: _column(path, data, names, units, ch) for field, ch in CHANNELS.items()}
    if cols["shaft_speed_rad_s"] is None and cols["wind_m_s"] is None:
        raise ConfigError(f"{path}: has neither a RotSpeed nor a Wind1VelX channel; the twin needs one "
                          f"(channels: {', '.join(names)})")
    if cols["shaft_speed_rad_s"] is not None:
        _check_range(path, "RotSpeed", cols["shaft_speed_rad_s"], 0.0, np.inf, "rpm", 1.0 / RPM_TO_RAD_S)
    if cols["wind_m_s"] is not None:
        _check_range(path, "Wind1VelX", cols["wind_m_s"], 0.0, MAX_WIND_M_S, "m/s")
    times_ns = times_ns_from_s(path, t)
    return ToolchainSeries(source=str(path), kind="openfast-binary" if binary else "openfast-text",
                           times_ns=times_ns, t0_s=float(t[0]), description=description, **cols)
