"""Mode shapes at a speed (paper Fig. 7) and the bearing-coefficient report."""
from dataclasses import dataclass

import numpy as np

from ..modal import undamped_modes
from ..model import RotorModel, short_bearing_point
from ..units import RAD_S_TO_RPM

__all__ = ["ModeShapes", "mode_shapes", "bearing_report"]


@dataclass(frozen=True)
class ModeShapes:
    """Undamped mode shapes along the shaft.

    Attributes
    ----------
    speed_rad_s : float
    z_m : ndarray, shape (N+1,)
    frequencies_hz : ndarray, shape (m,)
    x, y : ndarray, shape (m, N+1)
        Horizontal and vertical displacement of each mode, scaled so max(|x|, |y|) = 1.
    """

    speed_rad_s: float
    z_m: np.ndarray
    frequencies_hz: np.ndarray
    x: np.ndarray
    y: np.ndarray

    def dominant_axis(self):
        """'x' or 'y' per mode: the direction with the larger amplitude (planar modes, paper Fig. 7)."""
        return ["x" if np.abs(a).max() >= np.abs(b).max() else "y" for a, b in zip(self.x, self.y)]

    def to_json(self):
        return {"speed_rpm": self.speed_rad_s * RAD_S_TO_RPM, "z_m": self.z_m.tolist(),
                "frequencies_hz": self.frequencies_hz.tolist(), "dominant_axis": self.dominant_axis(),
                "x": self.x.tolist(), "y": self.y.tolist()}


def mode_shapes(rotor: RotorModel, omega_rad_s, n_modes=8) -> ModeShapes:
    """The ``n_modes`` lowest undamped modes of (K(Omega), M) at a speed, as x(z), y(z)."""
    m = undamped_modes(rotor.stiffness(omega_rad_s), rotor.M, n_modes)
    x = m.R[0::4].T
    y = m.R[1::4].T
    scale = np.maximum(np.abs(x).max(axis=1), np.abs(y).max(axis=1))
    return ModeShapes(float(omega_rad_s), rotor.z_m.copy(), m.frequencies_hz, x / scale[:, None], y / scale[:, None])


def bearing_report(rotor: RotorModel, speeds_rad_s):
    """Bearing coefficients at each speed, as a JSON-ready dict.

    For short bearings also the Sommerfeld number, eccentricity ratio, minimum film thickness and
    the static load from the static solve.
    """
    speeds = np.asarray(speeds_rad_s, dtype=float)
    out = {"speeds_rpm": (speeds * RAD_S_TO_RPM).tolist(), "bearings": []}
    for i, (spec, coef) in enumerate(zip(rotor.spec.bearings, rotor.bearings)):
        entry = {"name": spec.name, "z_m": spec.z_m, "model": spec.model}
        ks, ds = zip(*(coef.at(w) for w in speeds))
        for a, (r, c) in zip(("xx", "xy", "yx", "yy"), ((0, 0), (0, 1), (1, 0), (1, 1))):
            entry["k" + a + "_n_m"] = [float(k[r, c]) for k in ks]
            entry["d" + a + "_n_s_m"] = [float(d[r, c]) for d in ds]
        if spec.model == "short_bearing":
            load = abs(spec.short.static_load_n or rotor.static_loads_n[i])
            pts = [short_bearing_point(spec.short, load, max(w, 1e-6)) for w in speeds]
            entry.update({
                "static_load_n": load,
                "static_reaction_up_n": rotor.static_loads_n[i] if rotor.static_loads_n else None,
                "sommerfeld_number": [p.sommerfeld_number for p in pts],
                "eccentricity_ratio": [p.eccentricity_ratio for p in pts],
                "min_film_thickness_m": [p.min_film_thickness_m for p in pts],
                "note": "coefficients are used at the table speeds short_bearing.speeds_rpm and interpolated "
                        "linearly between them; the extra fields are the closed form at the listed speeds"})
        out["bearings"].append(entry)
    return out
