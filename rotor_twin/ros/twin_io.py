"""twin_node's publishers: the live loop's sink (outputs to messages, topics and the recording).

:class:`TwinPublishers` creates every output topic of a twin and implements
:class:`rotor_twin.twin.sink.LoopSink` (``output``, ``damage``, ``input``, ``clock``, ``status``,
``warn``): plain values in, messages out; it holds publishers, their messages and the recorder,
and calls nothing back in the loop.  The per-tick outputs are serialized once and only their
numbers are written per tick (:mod:`rotor_twin.ros.cdr`); each message published is also handed
to the recorder, when there is one, as the same bytes with its stamp.
"""
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from ..twin.estimation import IDENTIFIED_FIELDS
from ..twin.modes import Mode
from ..twin.sink import STATUS_FIELDS
from .cdr import RawMessage
from .convert import MODAL_LAYOUT
from .qos import CLOCK_QOS, DIAGNOSTICS_QOS, INPUT_QOS, OUTPUT_QOS, STATUS_QOS

__all__ = ["TwinPublishers", "PLANT_TOPICS", "wrench_raw", "modal_raw", "status_raw", "fill_wrenches", "array_raw",
           "IDENTIFIED_FIELDS"]

PLANT_TOPICS = (("speed", None), ("pitch", "driveline/pitch"), ("torque", "driveline/generator_torque"),
                ("power", "driveline/power"))
"""Plant mode's Float64 outputs: key and topic (the speed goes out on ``shaft_speed_topic``)."""


def fill_wrenches(msgs, t_ns, values):
    """Stamp each bearing's serialized WrenchStamped and set its force x, y from ``values``
    (b1 fx, b1 fy, b2 fx, ...) [N]."""
    for b, m in enumerate(msgs):
        m.stamp(t_ns)
        m.values[0], m.values[1] = values[2 * b], values[2 * b + 1]


def wrench_raw(frame_id):
    """A WrenchStamped of frame ``frame_id``; ``values`` = force x, y, z, torque x, y, z [N, N m]."""
    m = WrenchStamped()
    m.header.frame_id = frame_id
    return RawMessage(m, 6, stamped=True)


def modal_raw(n):
    """modal_states: Float64MultiArray 2 x n (dims ``q_qdot``, ``mode``); ``values`` = q then qdot."""
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label=MODAL_LAYOUT, size=2, stride=2 * n),
                    MultiArrayDimension(label="mode", size=n, stride=n)]
    m.data = [0.0] * (2 * n)
    return RawMessage(m, 2 * n)


def array_raw(fields, columns=None):
    """Float64MultiArray of ``fields`` (the label of dim 0 lists them) or, with ``columns``, fields x
    columns (dim 1's label lists the columns)."""
    m = Float64MultiArray()
    n = len(fields) * (len(columns) if columns else 1)
    m.layout.dim = [MultiArrayDimension(label=",".join(fields), size=len(fields), stride=n)]
    if columns:
        m.layout.dim.append(MultiArrayDimension(label=",".join(columns), size=len(columns), stride=len(columns)))
    m.data = [0.0] * n
    return RawMessage(m, n)


def status_raw():
    """twin/status: Float64MultiArray of STATUS_FIELDS (the label of dim 0 lists them)."""
    return array_raw(STATUS_FIELDS)


class TwinPublishers:
    """The output side of one twin node: a :class:`~rotor_twin.twin.sink.LoopSink`.

    Parameters
    ----------
    node : rclpy.node.Node
    settings : TwinSettings
    bearing_names : sequence of str
    n_states : int
        Model coordinates n (modal_states is 2 x n).
    recorder : Recorder, optional
        Every message published is also written to it.
    create_publisher : callable, optional
        ``create_publisher(msg_type, topic, qos)`` for the output topics (default
        ``node.create_publisher``; a managed node passes ``node.create_lifecycle_publisher``).  The
        status publisher is always a plain one, made by :meth:`make_status_publisher`: its
        appearance means "ready".
    """

    def __init__(self, node, settings, bearing_names, n_states, recorder=None, create_publisher=None,
                 source_names=()):
        s = settings
        make = create_publisher or node.create_publisher
        self.node, self.recorder = node, recorder
        self.log = node.get_logger()
        self.force = [make(WrenchStamped, f"{s.bearing_forces_topic}/{n}", OUTPUT_QOS) for n in bearing_names]
        self.peak = [make(WrenchStamped, f"{s.bearing_peaks_topic}/{n}", OUTPUT_QOS) for n in bearing_names]
        self.modal = make(Float64MultiArray, s.modal_states_topic, OUTPUT_QOS)
        self.diag = make(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.force_m = [wrench_raw(n) for n in bearing_names]
        self.peak_m = [wrench_raw(n) for n in bearing_names]
        self.modal_m, self.status_m = modal_raw(n_states), status_raw()
        self.plant = None
        if s.mode == Mode.PLANT:
            self.plant = [(make(Float64, topic or s.shaft_speed_topic, OUTPUT_QOS), RawMessage(Float64(), 1))
                          for _, topic in PLANT_TOPICS]
        self.damage_pub = self.damage_m = None
        if s.fatigue_enabled:
            self.damage_pub = make(Float64MultiArray, s.fatigue_topic, OUTPUT_QOS)
        self.std = self.exc = []
        self.identified = self.est_status = None
        if s.estimator_enabled:                     # the estimator's stds, identified excitation and numbers
            from ..twin.estimation import ESTIMATOR_STATUS_FIELDS
            self.std = [make(WrenchStamped, f"{s.estimator_force_std_topic}/{n}", OUTPUT_QOS) for n in bearing_names]
            self.std_m = [wrench_raw(n) for n in bearing_names]
            self.exc = [make(WrenchStamped, f"{s.estimator_excitation_topic}/{n}", OUTPUT_QOS) for n in source_names]
            self.exc_m = [wrench_raw(n) for n in source_names]
            self.identified = make(Float64MultiArray, f"{s.estimator_excitation_topic}_identified", OUTPUT_QOS)
            self.identified_m = array_raw(IDENTIFIED_FIELDS, tuple(source_names))
            self.est_status = make(Float64MultiArray, s.estimator_status_topic, OUTPUT_QOS)
            self.est_status_m = array_raw(ESTIMATOR_STATUS_FIELDS)
        self.status_pub = None            # made last: its appearance means "ready" (see TwinNode)
        self.status_topic = s.status_topic
        self.first_output = True

    def make_status_publisher(self):
        """Create twin/status: announces that the twin is ready (replay_node waits for it)."""
        self.status_pub = self.node.create_publisher(Float64MultiArray, self.status_topic, STATUS_QOS)

    def destroy_status_publisher(self):
        """Withdraw twin/status (a managed twin leaving the active state): no longer ready."""
        if self.status_pub is not None:
            self.node.destroy_publisher(self.status_pub)
            self.status_pub = None

    def destroy(self):
        """Destroy every publisher (a managed twin's cleanup); the recorder is the caller's."""
        self.destroy_status_publisher()
        pubs = [*self.force, *self.peak, self.modal, self.diag, self.damage_pub, *(p for p, _ in self.plant or ()),
                *self.std, *self.exc, self.identified, self.est_status]
        for pub in pubs:
            if pub is not None:
                getattr(self.node, "destroy_lifecycle_publisher", self.node.destroy_publisher)(pub)
        self.force = self.peak = self.std = self.exc = []
        self.plant = self.damage_pub = self.identified = self.est_status = None

    def record(self, topic, msg, t_ns, qos=OUTPUT_QOS):
        if self.recorder is not None:
            self.recorder.write(topic, msg, t_ns, qos)

    def _send(self, pub, raw, t_ns, qos=OUTPUT_QOS):
        data = raw.data()
        pub.publish(data)
        if self.recorder is not None:
            self.recorder.write_serialized(pub.topic_name, raw.type_name, data, t_ns, qos)

    def diagnostics(self, t_ns, arr):
        """Publish (and record) a DiagnosticArray stamped ``t_ns`` [ns]."""
        self.diag.publish(arr)
        self.record("/diagnostics", arr, t_ns, DIAGNOSTICS_QOS)

    # -- the sink --------------------------------------------------------------------------
    def output(self, stamp_ns, out, peaks):
        for pubs, msgs, values in ((self.force, self.force_m, out.forces_n), (self.peak, self.peak_m, peaks)):
            if values is not None:
                fill_wrenches(msgs, stamp_ns, values)
                for pub, m in zip(pubs, msgs):
                    self._send(pub, m, stamp_ns)
        n = len(out.q)
        self.modal_m.values[:n], self.modal_m.values[n:] = out.q, out.qdot
        self._send(self.modal, self.modal_m, stamp_ns)
        if self.plant is not None and out.plant is not None:
            p = out.plant
            for (pub, m), value in zip(self.plant, (out.omega_rad_s, p["pitch_rad"], p["gen_torque_n_m"],
                                                    p["power_w"])):
                m.values[0] = value
                self._send(pub, m, stamp_ns)
        if self.first_output:
            self.first_output = False
            self.log.info(f"first output published (sim time {stamp_ns * 1e-9:.9f} s)")

    def estimate(self, stamp_ns, report, values):
        """The estimate's stds, each source's identified force and amplitude/phase, the estimator's numbers."""
        fill_wrenches(self.std_m, stamp_ns, report.force_std_n)
        for pub, m in zip(self.std, self.std_m):
            self._send(pub, m, stamp_ns)
        for s, (pub, m) in enumerate(zip(self.exc, self.exc_m)):
            m.stamp(stamp_ns)
            m.values[0], m.values[1] = report.excitation_n[s]
            self._send(pub, m, stamp_ns)
        v, S = self.identified_m.values, len(self.exc)
        for r, key in enumerate(IDENTIFIED_FIELDS):
            v[r * S:(r + 1) * S] = getattr(report, key)
        self._send(self.identified, self.identified_m, stamp_ns)
        self.est_status_m.values[:] = values
        self._send(self.est_status, self.est_status_m, stamp_ns)

    def damage(self, stamp_ns, report, channels):
        from .fatigue_msg import damage_msg
        self.damage_m = damage_msg(report, channels, self.damage_m)
        self.damage_pub.publish(self.damage_m)
        self.record(self.damage_pub.topic_name, self.damage_m, stamp_ns)

    def input(self, item, stamp_ns):
        topic, msg = item
        self.record(topic, msg, stamp_ns, INPUT_QOS)

    def clock(self, item, stamp_ns):
        if item is not None:
            self.record("/clock", item, stamp_ns, CLOCK_QOS)

    def status(self, stamp_ns, values, record):
        """twin/status ``values`` (:data:`~rotor_twin.twin.sink.STATUS_FIELDS`) for ``stamp_ns`` [ns]."""
        if self.status_pub is None:
            return
        self.status_m.values[:] = values
        data = self.status_m.data()
        self.status_pub.publish(data)
        if record and self.recorder is not None:
            self.recorder.write_serialized(self.status_pub.topic_name, self.status_m.type_name, data, stamp_ns,
                                           STATUS_QOS)

    def warn(self, message):
        self.log.warning(message)
