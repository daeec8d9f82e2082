"""DELs and damage of a whole run, fed chunk by chunk: ``simulate --json``, saved runs and bags.

:class:`RunFatigue` wraps one :class:`~rotor_twin.fatigue.rainflow.StreamingRainflow` over the
bearing-force channels (b1 fx, b1 fy, b2 fx, ...), so a run that is produced or read in chunks
never needs its whole series in memory; :meth:`RunFatigue.bearings` gives per bearing the DEL at
f_eq over the run and the Miner damage of the run (residue counted as half cycles).
"""
from pathlib import Path

import numpy as np

from ..config import ConfigError
from .damage import SNCurve, damage_equivalent_load, miner_damage
from .rainflow import StreamingRainflow

__all__ = ["RunFatigue", "channel_exponents", "load_force_run", "run_fatigue_of_series"]


def channel_exponents(fatigue_spec, n_bearings, wohler_m=None):
    """Woehler exponent per channel (2 per bearing): ``wohler_m`` if given, else the model's."""
    if wohler_m is not None:
        if not (1.0 <= wohler_m <= 20.0):
            raise ConfigError(f"--wohler-m: {wohler_m:g} is outside the allowed range [1, 20]")
        return np.full(2 * n_bearings, float(wohler_m))
    return np.repeat([fatigue_spec.curve(b).wohler_m for b in range(n_bearings)], 2)


class RunFatigue:
    """Rainflow sums of a run's bearing forces, fed in chunks.

    Parameters
    ----------
    fatigue_spec : FatigueSpec
        S-N curves and f_eq (the model file's ``fatigue`` section).
    n_bearings : int
    wohler_m : float, optional
        Exponent for the DELs instead of the model's (the damage always uses the model's S-N curve,
        so it is only reported when the exponents agree).
    """

    def __init__(self, fatigue_spec, n_bearings, wohler_m=None):
        self.spec = fatigue_spec
        self.nb = int(n_bearings)
        self.m = channel_exponents(fatigue_spec, self.nb, wohler_m)
        self.override = wohler_m is not None
        self.counter = StreamingRainflow(2 * self.nb, self.m)
        self.samples = 0

    def feed(self, forces_n):
        """Feed forces [N] of shape (k, 2 n_bearings)."""
        f = np.asarray(forces_n, dtype=float)
        self.counter.feed(f)
        self.samples += f.shape[0]

    def bearings(self, duration_s, z_m=None):
        """Per bearing: ``z_m``, ``del_fx_n``, ``del_fy_n`` [N], ``wohler_m``, ``damage_fx``, ``damage_fy`` [-]."""
        sums = self.counter.finish_sums()
        dels = damage_equivalent_load(sums, self.m, duration_s, self.spec.f_eq_hz)
        out = []
        for b in range(self.nb):
            c = self.spec.curve(b)
            row = {"del_fx_n": float(dels[2 * b]), "del_fy_n": float(dels[2 * b + 1]),
                   "wohler_m": float(self.m[2 * b]), "f_eq_hz": self.spec.f_eq_hz}
            if z_m is not None:
                row = {"z_m": float(z_m[b]), **row}
            if not self.override or self.m[2 * b] == c.wohler_m:
                curve = SNCurve(c.wohler_m, c.s_ref_n, c.n_ref_cycles)
                row["damage_fx"] = float(miner_damage(sums[2 * b], curve))
                row["damage_fy"] = float(miner_damage(sums[2 * b + 1], curve))
            out.append(row)
        return out


def run_fatigue_of_series(fatigue_spec, forces_n, duration_s, z_m=None, wohler_m=None, chunk=65536):
    """:meth:`RunFatigue.bearings` of a whole force array (k, 2 n_bearings), fed in chunks."""
    f = np.asarray(forces_n)
    rf = RunFatigue(fatigue_spec, f.shape[1] // 2, wohler_m)
    for a in range(0, f.shape[0], chunk):
        rf.feed(f[a:a + chunk])
    return rf.bearings(duration_s, z_m)


def load_force_run(path):
    """Bearing forces of a saved run: (t_s (k,), forces_n (k, 2 nb), bearing names).

    ``.npz`` as written by ``rotor-twin simulate --out``; ``.mcap``: the ``/bearing_forces/<name>``
    WrenchStamped topics of a twin recording or of ``simulate --out run.mcap`` (header stamps;
    every bearing must have the same stamps).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: file not found")
    if p.suffix.lower() == ".npz":
        try:
            d = np.load(p)
            t, f, labels = d["t_s"], d["forces_n"], [str(s) for s in d["force_labels"]]
        except (KeyError, ValueError, OSError) as exc:
            raise ConfigError(f"{p}: not a rotor-twin run (.npz with t_s, forces_n, force_labels): {exc}") from None
        names = [labels[2 * b].rsplit("_", 2)[0] for b in range(len(labels) // 2)]
        return np.asarray(t, dtype=float), np.asarray(f, dtype=float), names
    if p.suffix.lower() == ".mcap":
        return _load_bag(p)
    raise ConfigError(f"{p}: expected a run .npz (rotor-twin simulate --out) or an .mcap bag")


def _load_bag(p):
    from ..replay import BagError, BagReader
    try:
        with BagReader(p) as bag:
            topics = sorted(t for t, ty in bag.topics().items()
                            if t.startswith("/bearing_forces/") and ty.endswith("WrenchStamped"))
            if not topics:
                raise ConfigError(f"{p}: no /bearing_forces/<bearing> geometry_msgs/WrenchStamped topics")
            series = {tp: [] for tp in topics}
            for m in bag.messages(topics):
                st = m.message.header.stamp
                series[m.topic].append((st.sec * 1_000_000_000 + st.nanosec, m.message.wrench.force.x,
                                        m.message.wrench.force.y))
    except BagError as exc:
        raise ConfigError(str(exc)) from None
    arrays = [np.array(series[tp], dtype=float).reshape(-1, 3) for tp in topics]
    n = min(a.shape[0] for a in arrays)
    if n < 2:
        raise ConfigError(f"{p}: fewer than 2 force samples on {topics[0]}")
    t_ns = arrays[0][:n, 0]
    for tp, a in zip(topics, arrays):
        if not np.array_equal(a[:n, 0], t_ns):
            raise ConfigError(f"{p}: {tp} has other stamps than {topics[0]}; bearings must be sampled together")
    forces = np.column_stack([a[:n, 1:] for a in arrays]).reshape(n, -1)
    return (t_ns - t_ns[0]) * 1e-9, forces, [tp.rsplit("/", 1)[1] for tp in topics]
