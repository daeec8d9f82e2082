"""TurbSim full-field wind (``.bts``) through ``openfast-io``: the hub-point or the rotor-averaged wind.

``openfast_io.turbsim_file.TurbSimFile`` reads the file: the velocity field ``u`` of shape
(3, nt, ny, nz) (longitudinal, lateral, vertical), the grid ``y`` (centred on 0), ``z``, the
times ``t`` and the hub height ``zRef``.  The twin takes the longitudinal component on the rotor
axis (y = 0, z = hub height) as the wind at the rotor at the grid's time t (Taylor's frozen
turbulence, the grid's first slice at the rotor at t = 0; InflowWind's offset of a non-periodic
grid by half its width is not applied):

- ``hub``: u at the hub point, bilinear between the four grid points around it (the grid point
  itself when the hub is on the grid, as TurbSim puts it for an odd number of points);
- ``rotor``: the arithmetic mean of u over the grid points inside the rotor disk,
  y^2 + (z - z_hub)^2 <= R^2 (equal weights: the grid is uniform), a rotor-effective wind.  The
  disk must lie inside the grid.
"""
import numpy as np

from ..config import ConfigError
from ..config.scenario import MAX_WIND_M_S
from .series import BTS_WIND_CHOICES, ToolchainSeries, times_ns_from_s

__all__ = ["read_turbsim", "hub_wind", "rotor_wind", "load_turbsim_file"]


def load_turbsim_file():
    """The ``openfast_io.turbsim_file.TurbSimFile`` class, or ConfigError naming the extra to install."""
    try:
        from openfast_io.turbsim_file import TurbSimFile
    except ImportError:
        raise ConfigError("reading OpenFAST and TurbSim files needs openfast-io: "
                          "pip install 'rotor_twin[openfast]'") from None
    return TurbSimFile


def _bracket(grid, x):
    """(i, w): x = (1 - w) grid[i] + w grid[i + 1], 0 <= w <= 1; one point: (0, 0)."""
    if grid.size == 1:
        return 0, 0.0
    i = int(np.clip(np.searchsorted(grid, x) - 1, 0, grid.size - 2))
    return i, float((x - grid[i]) / (grid[i + 1] - grid[i]))


def hub_wind(u, y, z, z_hub):
    """Longitudinal wind at (y = 0, z = z_hub), bilinear on the grid [m/s], shape (nt,).

    ``u``: (nt, ny, nz) longitudinal component; ``y``, ``z``: increasing grid coordinates [m].
    """
    iy, wy = _bracket(y, 0.0)
    iz, wz = _bracket(z, z_hub)
    jy, jz = min(iy + 1, y.size - 1), min(iz + 1, z.size - 1)
    return ((1 - wy) * (1 - wz) * u[:, iy, iz] + wy * (1 - wz) * u[:, jy, iz]
            + (1 - wy) * wz * u[:, iy, jz] + wy * wz * u[:, jy, jz])


def rotor_wind(u, y, z, z_hub, radius_m):
    """Mean longitudinal wind over the grid points inside the rotor disk [m/s], shape (nt,), and their count."""
    yy, zz = np.meshgrid(y, z, indexing="ij")
    spacing = max(abs(y[1] - y[0]) if y.size > 1 else 0.0, abs(z[1] - z[0]) if z.size > 1 else 0.0)
    inside = yy ** 2 + (zz - z_hub) ** 2 <= radius_m ** 2 * (1.0 + 1e-9)
    return u[:, inside].mean(axis=1), int(inside.sum()), spacing


def read_turbsim(path, bts_wind="hub", rotor_radius_m=None) -> ToolchainSeries:
    """Read a TurbSim ``.bts`` file as a :class:`ToolchainSeries` holding only ``wind_m_s``.

    Parameters
    ----------
    path : str or Path
    bts_wind : str
        ``hub`` or ``rotor`` (see the module docstring).
    rotor_radius_m : float, optional
        Radius of the rotor disk for ``rotor`` [m].
    """
    if bts_wind not in BTS_WIND_CHOICES:
        raise ConfigError(f"--bts-wind: {bts_wind!r} is not one of {', '.join(BTS_WIND_CHOICES)}")
    reader = load_turbsim_file()
    try:
        ts = reader(str(path))
    except Exception as exc:    # openfast-io raises struct.error, ValueError or its own EmptyFileError
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{path}: truncated, or not a TurbSim binary file (openfast-io: {reason})") from None
    u = np.asarray(ts["u"][0], dtype=float)           # (nt, ny, nz) longitudinal
    y, z = np.asarray(ts["y"], dtype=float), np.asarray(ts["z"], dtype=float)
    z_hub = float(ts["zRef"])
    if u.ndim != 3 or u.shape[0] < 2 or u.shape[1:] != (y.size, z.size):
        raise ConfigError(f"{path}: needs a grid of at least 2 time steps, got a field of shape {u.shape}")
    if not (np.isfinite(z_hub) and z[0] <= z_hub <= z[-1]):
        raise ConfigError(f"{path}: the hub height {z_hub:g} m lies outside the grid's z range "
                          f"[{z[0]:g}, {z[-1]:g}] m")
    if bts_wind == "hub":
        wind = hub_wind(u, y, z, z_hub)
        what = f"the hub point (y = 0, z = {z_hub:g} m)"
    else:
        if rotor_radius_m is None or not (np.isfinite(rotor_radius_m) and rotor_radius_m > 0):
            raise ConfigError(f"{path}: rotor-averaged wind needs the rotor radius (> 0 m), got {rotor_radius_m!r}")
        wind, count, spacing = rotor_wind(u, y, z, z_hub, float(rotor_radius_m))
        half = 0.5 * spacing
        if (rotor_radius_m > -y[0] + half or rotor_radius_m > y[-1] + half
                or z_hub - rotor_radius_m < z[0] - half or z_hub + rotor_radius_m > z[-1] + half):
            raise ConfigError(f"{path}: the rotor disk (radius {rotor_radius_m:g} m at z = {z_hub:g} m) does not fit "
                              f"the grid (y [{y[0]:g}, {y[-1]:g}] m, z [{z[0]:g}, {z[-1]:g}] m); use --bts-wind hub")
        what = f"the mean over {count} grid points inside the rotor disk (radius {rotor_radius_m:g} m)"
    bad = ~np.isfinite(wind) | (wind < 0.0) | (wind > MAX_WIND_M_S)
    if bad.any():
        k = int(np.argmax(bad))
        raise ConfigError(f"{path}: the wind at {what} leaves the allowed range [0, {MAX_WIND_M_S:g}] m/s at time "
                          f"{float(ts['t'][k]):g} s ({wind[k]:g} m/s)")
    return ToolchainSeries(source=str(path), kind="turbsim", times_ns=times_ns_from_s(path, ts["t"]),
                           t0_s=0.0, wind_m_s=np.ascontiguousarray(wind), description=f"{ts['info']}; wind: {what}")
