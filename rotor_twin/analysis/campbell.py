"""Campbell diagram: tracked natural frequencies over speed, undamped or damped (paper Fig. 6).

``undamped``: eigenvalues of (K(Omega), M) only — what the eigenmode reductions use.
``damped``: complex eigenvalues of the full state matrix with B(Omega) and Omega G; frequency =
Im(lambda) / 2 pi, damping ratio = -Re(lambda) / |lambda|; overdamped roots are left out.
Modes are followed across speeds by mass-weighted MAC with a global assignment.
"""
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..modal import match_modes, track_modes, undamped_modes
from ..model import RotorModel
from ..progress import Progress
from ..units import RAD_S_TO_RPM

__all__ = ["CampbellResult", "campbell", "damped_modes"]


@dataclass(frozen=True)
class CampbellResult:
    """Tracked frequencies over speed.

    Attributes
    ----------
    speeds_rad_s : ndarray, shape (s,)
    frequencies_hz : ndarray, shape (s, m)
        Column j is the same tracked mode at every speed.
    damping_ratio : ndarray, shape (s, m), or None when undamped
    pole_multiple : int
        The excitation order p (the p x speed line).
    """

    speeds_rad_s: np.ndarray
    frequencies_hz: np.ndarray
    damping_ratio: np.ndarray | None
    pole_multiple: int
    mac_min: np.ndarray | None = None

    @property
    def damped(self):
        return self.damping_ratio is not None

    def crossings(self, multiple=None):
        """Speeds [rad/s] where the ``multiple`` x speed line crosses each tracked mode.

        Returns a list of (mode_number starting at 1, speed_rad_s), sorted by speed; crossings
        are located by linear interpolation between grid speeds.
        """
        p = self.pole_multiple if multiple is None else multiple
        line = p * self.speeds_rad_s / (2 * np.pi)
        out = []
        for j in range(self.frequencies_hz.shape[1]):
            d = self.frequencies_hz[:, j] - line
            for i in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]:
                t = d[i] / (d[i] - d[i + 1])
                out.append((j + 1, float(self.speeds_rad_s[i] + t * (self.speeds_rad_s[i + 1] - self.speeds_rad_s[i]))))
        return sorted(out, key=lambda c: c[1])

    def to_json(self):
        """JSON-ready dict: speeds_rpm, frequencies_hz (per speed, per mode), damping_ratio if damped."""
        out = {"speeds_rpm": (self.speeds_rad_s * RAD_S_TO_RPM).tolist(),
               "frequencies_hz": _nulls(self.frequencies_hz), "pole_multiple": self.pole_multiple,
               "damped": self.damped,
               "crossings": [{"mode": m, "speed_rpm": s * RAD_S_TO_RPM} for m, s in self.crossings()]}
        if self.damped:
            out["damping_ratio"] = _nulls(self.damping_ratio)
        return out


def _nulls(a):
    """Nested lists with NaN as None (JSON null)."""
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in a]


def damped_modes(rotor: RotorModel, omega_rad_s, n_modes):
    """Lowest underdamped modes of the full model at a speed.

    Returns ``(lam, Q)``: eigenvalues with Im > 0 sorted by frequency, shape (m,), and their
    displacement parts, shape (n_dof, m).
    """
    n = rotor.n_dof
    K = rotor.stiffness(omega_rad_s)
    B = rotor.damping(omega_rad_s) + omega_rad_s * rotor.G
    # generalised linearisation [[0, I], [-K, -B]] z = lam [[I, 0], [0, M]] z: no M^-1, which
    # keeps the low roots accurate when the model also has very stiff, very light DOFs
    Z, I = np.zeros((n, n)), np.eye(n)
    lam, V = sla.eig(np.block([[Z, I], [-K, -B]]), np.block([[I, Z], [Z, rotor.M]]))
    ok = np.isfinite(lam)
    lam, V = lam[ok], V[:, ok]
    keep = lam.imag > 1e-9 * np.abs(lam)
    lam, V = lam[keep], V[:n, keep]
    order = np.argsort(lam.imag)[:n_modes]
    return lam[order], V[:, order]


def campbell(rotor: RotorModel, speeds_rad_s, n_modes=20, damped=True, mac_threshold=0.9, progress=False,
             lost_mac=0.5):
    """Campbell diagram of the full (lumped-mass) model.

    Parameters
    ----------
    rotor : RotorModel
    speeds_rad_s : sequence of float
        Increasing speeds [rad/s].
    n_modes : int
        Modes to follow (the lowest at the first speed).
    damped : bool
        Damped (B, G included) or undamped (K(Omega), M only).
    lost_mac : float
        Damped only: a tracked mode whose best MAC falls below this is marked lost (NaN, ``null``
        in JSON) from that speed on: with strong bearing damping some modes become overdamped.

    Returns
    -------
    CampbellResult
    """
    speeds = np.asarray(speeds_rad_s, dtype=float)
    p = rotor.spec.excitation[0].pole_multiple            # the first source's p x speed line
    if not damped:
        with Progress(len(speeds), "campbell", enabled=None if progress else False) as bar:
            def solve(w, n):
                bar.update()
                return undamped_modes(rotor.stiffness(w), rotor.M, n)
            tr = track_modes(solve, speeds, n_modes, mac_threshold=mac_threshold, max_inserted=4 * len(speeds),
                             M=rotor.M)
        pick = np.isin(tr.speeds_rad_s, speeds)
        return CampbellResult(speeds, tr.frequencies_hz[pick], None, p, tr.mac_min)
    freqs, zetas, macs = [], [], []
    prev = None
    with Progress(len(speeds), "campbell (damped)", enabled=None if progress else False) as bar:
        for w in speeds:
            lam, Q = damped_modes(rotor, w, rotor.n_dof)
            if prev is None:
                lam, Q = lam[:n_modes], Q[:, :n_modes]
                ok = np.ones(len(lam), dtype=bool)
            else:
                # every tracked mode against every underdamped root of this speed (rectangular
                # assignment); a mode whose best match is poor has become overdamped or lost
                perm, m = match_modes(prev, Q, rotor.M)
                lam, Q = lam[perm], Q[:, perm]
                ok = m >= lost_mac
                macs.append(float(m[ok].min()) if ok.any() else 0.0)
                Q[:, ~ok] = prev[:, ~ok]
            prev = Q
            f = lam.imag / (2 * np.pi)
            z = -lam.real / np.abs(lam)
            f[~ok] = np.nan
            z[~ok] = np.nan
            if freqs:
                f[np.isnan(freqs[-1])] = np.nan
                z[np.isnan(zetas[-1])] = np.nan
            freqs.append(f)
            zetas.append(z)
            bar.update()
    return CampbellResult(speeds, np.array(freqs), np.array(zetas), p, np.array(macs))
