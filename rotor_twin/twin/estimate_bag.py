"""A :class:`~rotor_twin.twin.sink.LoopSink` that writes the estimates to a bag as twin_node publishes them.

``rotor-twin estimate --out est.mcap``: the topics, types, layouts and stamps of twin_node's
estimator outputs (:mod:`rotor_twin.ros.twin_io`), through :class:`~rotor_twin.replay.BagWriter`
(no ROS needed), each message logged at its stamp:

- ``/<bearing_forces_topic>/<bearing>`` (WrenchStamped, force x, y [N]): the estimated forces;
- ``/<estimator.force_std_topic>/<bearing>`` (WrenchStamped): their standard deviations [N];
- ``/<estimator.excitation_topic>/<source>`` (WrenchStamped): each source's identified F_x, F_y [N];
- ``/<estimator.excitation_topic>_identified`` (Float64MultiArray, :data:`IDENTIFIED_FIELDS` x sources);
- ``/<estimator.status_topic>`` (Float64MultiArray, :data:`ESTIMATOR_STATUS_FIELDS`).
"""
from ..replay import BagWriter
from ..replay.types import FLOAT64_MULTI_ARRAY, WRENCH_STAMPED
from .estimation import ESTIMATOR_STATUS_FIELDS, IDENTIFIED_FIELDS
from .sink import NullSink

__all__ = ["EstimateBag"]


def _topic(name):
    return name if name.startswith("/") else "/" + name


def _wrench(frame, t_ns, fx, fy):
    return {"header": {"stamp": {"sec": int(t_ns) // 1_000_000_000, "nanosec": int(t_ns) % 1_000_000_000},
                       "frame_id": frame},
            "wrench": {"force": {"x": float(fx), "y": float(fy), "z": 0.0}, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}


def _layout(fields, columns=None):
    n = len(fields) * (len(columns) if columns else 1)
    dims = [{"label": ",".join(fields), "size": len(fields), "stride": n}]
    if columns:
        dims.append({"label": ",".join(columns), "size": len(columns), "stride": len(columns)})
    return {"dim": dims, "data_offset": 0}


class EstimateBag(NullSink):
    """Writes the estimator's outputs of a :class:`~rotor_twin.twin.loop.LiveLoop` to ``path`` (.mcap or a directory).

    Parameters
    ----------
    path : str
    settings : TwinSettings
        The topic names.
    bearing_names, source_names : sequence of str
    """

    def __init__(self, path, settings, bearing_names, source_names):
        s = settings
        self.bag = BagWriter(path, flush_period_s=None)
        self.bearings, self.sources = tuple(bearing_names), tuple(source_names)
        self.force = [(_topic(f"{s.bearing_forces_topic}/{b}"), b) for b in self.bearings]
        self.std = [(_topic(f"{s.estimator_force_std_topic}/{b}"), b) for b in self.bearings]
        self.exc = [(_topic(f"{s.estimator_excitation_topic}/{n}"), n) for n in self.sources]
        self.identified = _topic(f"{s.estimator_excitation_topic}_identified")
        self.status_topic = _topic(s.estimator_status_topic)
        self.identified_layout = _layout(IDENTIFIED_FIELDS, self.sources)
        self.status_layout = _layout(ESTIMATOR_STATUS_FIELDS)

    def _wrenches(self, topics, t_ns, values):
        for b, (topic, frame) in enumerate(topics):
            self.bag.write(topic, WRENCH_STAMPED, _wrench(frame, t_ns, values[2 * b], values[2 * b + 1]), t_ns)

    def output(self, stamp_ns, out, peaks):
        self._wrenches(self.force, stamp_ns, out.forces_n)

    def estimate(self, stamp_ns, report, values):
        self._wrenches(self.std, stamp_ns, report.force_std_n)
        for s, (topic, frame) in enumerate(self.exc):
            self.bag.write(topic, WRENCH_STAMPED, _wrench(frame, stamp_ns, *report.excitation_n[s]), stamp_ns)
        data = [float(v) for key in IDENTIFIED_FIELDS for v in getattr(report, key)]
        self.bag.write(self.identified, FLOAT64_MULTI_ARRAY, {"layout": self.identified_layout, "data": data},
                       stamp_ns)
        self.bag.write(self.status_topic, FLOAT64_MULTI_ARRAY,
                       {"layout": self.status_layout, "data": [float(v) for v in values]}, stamp_ns)

    def close(self):
        self.bag.close()
