"""OpenFAST output files written as OpenFAST writes them, for tests (no library here writes them).

Text (``.out``): the header lines of OpenFAST's ``FAST_InitOutput`` (FAST_Subs.f90): a blank line,
"Predictions were generated on ...", " linked with ...", a blank line, "Description from the FAST
input file: ...", a blank line, the tab-separated channel names (Time first), the units in
parentheses, then rows in OpenFAST's default ``OutFmt`` ES10.3E2 (time in F10.4; ``OutFmt_t``).

Binary (``.outb``): ``WrBinFAST`` of the NWTC Subroutine Library (NWTC_IO.f90), Fortran stream
output, little-endian: int16 FileFmtID; [int16 channel-name length, FileFmtID 4 only]; int32
NumOutChans; int32 NT; float64 TimeScl, TimeOff (FileFmtID 1) or TimeOut1, TimeIncr (others);
float32 ColScl(NumOutChans), ColOff(NumOutChans) (not for FileFmtID 3); int32 LenDesc; the
description; names and units of Time and every channel, LenName characters each (10 unless
FileFmtID 4); [int32 packed times, FileFmtID 1]; the data row by row, int16
NINT(ColScl x + ColOff) (float64 for FileFmtID 3).  The scales map each channel's [min, max] onto
[-32768, 32767] (IntRng / (max - min), IntRng = 65535; a constant channel: IntRng / sqrt(eps32));
times onto the int32 range.
"""
import math
import struct

import numpy as np

INT16_MIN, INT16_RNG = -32768.0, 65535.0
INT32_MIN, INT32_RNG = -2147483648.0, 4294967295.0
EPS32 = float(np.finfo(np.float32).eps)

DESCRIPTION = ["Predictions were generated on 02-Jan-2026 at 10:00:00 using OpenFAST, compiled as a 64-bit "
               "application using double precision at commit v4.0.0",
               "linked with  NWTC Subroutine Library; ElastoDyn; InflowWind; AeroDyn; ServoDyn",
               "Description from the FAST input file: rotor_twin test run (10 MW direct drive)"]


def example_channels(duration_s=12.0, dt_s=0.05, max_rpm=8.0, wind0=6.0):
    """A start-up-like run: RotSpeed rising through the twin's resonances, wind, GenTq, BldPitch1.

    Returns (names, units, columns) with Time first, in OpenFAST's units (s, rpm, m/s, kN-m, deg).
    """
    t = np.arange(int(round(duration_s / dt_s)) + 1) * dt_s
    rpm = max_rpm * (1.0 - np.cos(np.pi * np.minimum(t / duration_s, 1.0))) / 2.0
    wind = wind0 + 2.0 * np.sin(2 * np.pi * t / 7.0)
    gentq = 4000.0 * (rpm / max_rpm) ** 2
    pitch = np.where(t > duration_s / 2, 0.5 * (t - duration_s / 2), 0.0)
    names = ["Time", "Wind1VelX", "RotSpeed", "GenTq", "BldPitch1"]
    units = ["(s)", "(m/s)", "(rpm)", "(kN-m)", "(deg)"]
    return names, units, [t, wind, rpm, gentq, pitch]


def write_text_out(path, names, units, columns, delim="\t"):
    """An OpenFAST text output (OutFileFmt 1)."""
    rows = np.column_stack(columns)
    lines = ["", DESCRIPTION[0], " " + DESCRIPTION[1], "", DESCRIPTION[2], "", delim.join(names), delim.join(units)]
    for r in rows:
        lines.append(delim.join([f"{r[0]:10.4f}"] + [f"{v:10.3E}" for v in r[1:]]))
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def _nint(x):
    return np.where(x >= 0, np.floor(x + 0.5), np.ceil(x - 0.5))


def write_binary_outb(path, names, units, columns, file_id=2):
    """An OpenFAST binary output with FileFmtID ``file_id`` (1, 2, 3 or 4), as WrBinFAST writes it."""
    t = np.asarray(columns[0], dtype=float)
    data = np.column_stack(columns[1:]).astype(float)             # (NT, NumOutChans)
    nt, nch = data.shape
    len_name = max(max(len(n) for n in names), max(len(u) for u in units), 1) if file_id == 4 else 10
    desc = " ".join(DESCRIPTION).encode("ascii")
    out = [struct.pack("<h", file_id)]
    if file_id == 4:
        out.append(struct.pack("<h", len_name))
    out.append(struct.pack("<ii", nch, nt))
    if file_id == 1:
        tmin, tmax = float(t.min()), float(t.max())
        tscl = 1.0 if tmax == tmin else INT32_RNG / (tmax - tmin)
        toff = INT32_MIN - tscl * tmin
        out.append(struct.pack("<dd", tscl, toff))
    else:
        out.append(struct.pack("<dd", float(t[0]), float(t[1] - t[0])))
    if file_id != 3:
        cmin = data.min(axis=0).astype(np.float32)
        cmax = data.max(axis=0).astype(np.float32)
        span = (cmax - cmin).astype(np.float32)
        scl = np.where(span == 0, np.float32(INT16_RNG / math.sqrt(EPS32)),
                       np.float32(INT16_RNG) / np.where(span == 0, 1, span)).astype(np.float32)
        off = (np.float32(INT16_MIN) - scl * cmin).astype(np.float32)
        out.append(scl.astype("<f4").tobytes() + off.astype("<f4").tobytes())
    out.append(struct.pack("<i", len(desc)) + desc)
    out.append(b"".join(n.ljust(len_name)[:len_name].encode("ascii") for n in names))
    out.append(b"".join(u.ljust(len_name)[:len_name].encode("ascii") for u in units))
    if file_id == 1:
        packed_t = _nint(np.clip(tscl * t + toff, INT32_MIN, INT32_MIN + INT32_RNG))
        out.append(packed_t.astype("<i4").tobytes())
    if file_id == 3:
        out.append(data.astype("<f8").tobytes())
    else:
        packed = _nint(np.clip((scl * data.astype(np.float32) + off).astype(np.float32), -32768, 32767))
        out.append(packed.astype("<i2").tobytes())
    with open(path, "wb") as f:
        f.write(b"".join(out))


def write_bts(path, duration_s=12.0, dt_s=0.05, ny=5, nz=5, width_m=200.0, z_hub_m=119.0, u_hub_m_s=9.0, seed=3):
    """A small TurbSim file written by openfast-io's own writer (``TurbSimFile.write``).

    The field: a power-law shear (alpha 0.2) about ``u_hub_m_s`` at the hub, a gust travelling
    through in time and a seeded random part; v and w small.  Returns the TurbSimFile written.
    """
    from openfast_io.turbsim_file import TurbSimFile
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s / dt_s)) + 1) * dt_s
    y = np.linspace(-width_m / 2, width_m / 2, ny)
    z = z_hub_m + np.linspace(-width_m / 2, width_m / 2, nz)
    shear = (z / z_hub_m) ** 0.2
    gust = 1.0 + 0.15 * np.sin(2 * np.pi * t / 6.0)
    u = np.zeros((3, t.size, ny, nz))
    u[0] = u_hub_m_s * gust[:, None, None] * shear[None, None, :] + 0.3 * rng.standard_normal((t.size, ny, nz))
    u[1] = 0.2 * rng.standard_normal((t.size, ny, nz))
    u[2] = 0.1 * rng.standard_normal((t.size, ny, nz))
    ts = TurbSimFile()
    ts["u"], ts["t"], ts["y"], ts["z"] = u, t, y, z
    ts["zRef"], ts["uRef"] = z_hub_m, u_hub_m_s
    ts.write(str(path))
    return ts
