"""Chunk consumers that stream a transient run to .csv, .npz or .mcap with bounded memory.

Each writer is a callable taking a :class:`~rotor_twin.sim.stream.Chunk`; ``start(stats)`` is
called once the model is known (labels), ``close(stats)`` at the end (the NPZ gets its peaks).
The columns and arrays are those :func:`rotor_twin.sim.io.save_result` writes from a whole
in-memory result, so either path gives the same file.

:class:`GuardedWriter` wraps a writer so that a write error (disk full, file removed) stops the
writing but not the run: the run's summary is still computed, and the error, with what was
written so far, is reported at the end.
"""
import math
import os
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["make_writer", "CsvWriter", "NpzWriter", "McapWriter", "GuardedWriter", "OUT_SUFFIXES",
           "bytes_per_row"]

OUT_SUFFIXES = (".csv", ".npz", ".mcap")
SERIES = ("t_s", "omega_rad_s", "theta_rad", "pitch_rad", "gen_torque_n_m", "power_w", "wind_m_s")


def force_labels(bearing_labels):
    return [lab.replace(".", "_") + "_n" for lab in bearing_labels]


def bytes_per_row(suffix, n_forces):
    """Upper estimate of the file size per output row [bytes] (to check the free disk space)."""
    if suffix == ".csv":
        return 17 * (len(SERIES) + n_forces)
    if suffix == ".npz":
        return 8 * (len(SERIES) + n_forces)
    return 180 * (2 + n_forces // 2)          # .mcap: one message per topic and row, with the record framing


class CsvWriter:
    """Header ``t_s, omega_rad_s, ..., <bearing>_fx_n, ...``, one row per output step (%.9g)."""

    def __init__(self, path):
        self.f = open(path, "w", encoding="utf-8", newline="")  # noqa: SIM115 - closed in close()

    def start(self, stats):
        self.f.write(",".join([*SERIES, *force_labels(stats.bearing_labels)]) + "\n")

    def __call__(self, chunk):
        cols = np.column_stack([getattr(chunk, k) for k in SERIES] + [chunk.forces_n])
        np.savetxt(self.f, cols, delimiter=",", fmt="%.9g")

    def close(self, stats=None):
        self.f.close()


class NpzWriter:
    """Arrays as :func:`~rotor_twin.sim.io.save_result` writes them; rows spooled to raw files first.

    The .npy headers need the final shapes, so each array's rows go to a raw spool file beside
    the output while the run streams; ``close`` writes the compressed zip from the spools.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.spool = {}
        self.shape = {}

    def _append(self, name, a):
        a = np.ascontiguousarray(a, dtype=np.float64)
        f = self.spool.get(name)
        if f is None:
            f = self.spool[name] = open(f"{self.path}.{name}.raw", "wb")  # noqa: SIM115 - closed in close()
            self.shape[name] = [0, *a.shape[1:]]
        f.write(a.tobytes())
        self.shape[name][0] += a.shape[0]

    def start(self, stats):
        self.labels = np.array(force_labels(stats.bearing_labels))
        self.dof_labels = np.array(stats.dof_labels)
        self.n_state = 2 * len(stats.dof_labels)
        self.m = len(stats.bearing_labels)

    def __call__(self, chunk):
        for k in (*SERIES, "forces_n", "states_t_s", "states"):
            self._append(k, getattr(chunk, k))

    def close(self, stats=None):
        for f in self.spool.values():
            f.close()
        try:
            if stats is None:
                return
            with zipfile.ZipFile(self.path, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
                for k in (*SERIES, "forces_n"):
                    self._member(zf, k, (0, self.m) if k == "forces_n" else (0,))
                self._small(zf, "force_labels", self.labels)
                self._small(zf, "peak_max_n", stats.peak_max_n)
                self._member(zf, "states_t_s", (0,))
                self._member(zf, "states", (0, self.n_state))
                self._small(zf, "dof_labels", self.dof_labels)
        finally:
            for k in self.spool:
                Path(f"{self.path}.{k}.raw").unlink(missing_ok=True)

    def _member(self, zf, name, empty_shape):
        shape = tuple(self.shape.get(name, empty_shape))
        with zf.open(name + ".npy", "w", force_zip64=True) as out:
            np.lib.format.write_array_header_1_0(out, {"descr": "<f8", "fortran_order": False, "shape": shape})
            raw = f"{self.path}.{name}.raw"
            if os.path.exists(raw):
                with open(raw, "rb") as f:
                    while block := f.read(1 << 22):
                        out.write(block)

    @staticmethod
    def _small(zf, name, a):
        with zf.open(name + ".npy", "w", force_zip64=True) as out:
            np.lib.format.write_array(out, np.asarray(a), allow_pickle=False)


class McapWriter:
    """``/shaft_speed``, ``/wind_speed`` (Float64) and ``/bearing_forces/<bearing>`` (WrenchStamped) per row."""

    def __init__(self, path):
        from ..replay import BagWriter
        self.bag = BagWriter(path)

    def start(self, stats):
        self.names = [stats.bearing_labels[2 * b].split(".")[0] for b in range(len(stats.bearing_z_m))]

    def __call__(self, chunk):
        from ..replay.types import FLOAT64, WRENCH_STAMPED
        for k, t in enumerate(chunk.t_s):
            ns = int(round(t * 1e9))
            stamp = {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}
            self.bag.write("/shaft_speed", FLOAT64, {"data": float(chunk.omega_rad_s[k])}, ns)
            wind = float(chunk.wind_m_s[k])
            if math.isfinite(wind):                    # follow mode without a recorded wind: none
                self.bag.write("/wind_speed", FLOAT64, {"data": wind}, ns)
            for b, name in enumerate(self.names):
                self.bag.write(f"/bearing_forces/{name}", WRENCH_STAMPED,
                               {"header": {"stamp": stamp, "frame_id": name},
                                "wrench": {"force": {"x": float(chunk.forces_n[k, 2 * b]),
                                                     "y": float(chunk.forces_n[k, 2 * b + 1]), "z": 0.0},
                                           "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}, ns)

    def close(self, stats=None):
        self.bag.close()


def make_writer(path, suffix):
    """The writer for ``suffix`` (one of :data:`OUT_SUFFIXES`), writing to ``path``."""
    return {".csv": CsvWriter, ".npz": NpzWriter, ".mcap": McapWriter}[suffix](path)


class GuardedWriter:
    """Run a writer until it fails; keep the first OSError in ``error`` and stop writing."""

    def __init__(self, writer):
        self.writer = writer
        self.error = None
        self.rows = 0

    def _guard(self, fn, *args):
        if self.error is not None:
            return
        try:
            fn(*args)
        except OSError as exc:
            self.error = exc

    def start(self, stats):
        self._guard(self.writer.start, stats)

    def __call__(self, chunk):
        before = self.error
        self._guard(self.writer, chunk)
        if self.error is None and before is None:
            self.rows += len(chunk.t_s)

    def close(self, stats=None):
        failed = self.error is not None
        try:
            self.writer.close(None if failed else stats)
        except OSError as exc:
            self.error = self.error or exc
