"""twin_node's publishers: the live loop's sink (outputs to messages, topics and the recording).

:class:`TwinPublishers` creates every output topic of a twin and implements the sink interface of
:class:`rotor_twin.twin.loop.LiveLoop` (``output``, ``damage``, ``input``, ``clock``, ``ack``,
``warn``).  The per-tick outputs are serialized once and only their numbers are written per tick
(:mod:`rotor_twin.ros.cdr`); each message published is also handed to the recorder, when there is
one, as the same bytes with its stamp.
"""
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from .cdr import RawMessage
from .convert import MODAL_LAYOUT, STATUS_FIELDS
from .qos import CLOCK_QOS, DIAGNOSTICS_QOS, INPUT_QOS, OUTPUT_QOS, STATUS_QOS

__all__ = ["TwinPublishers", "PLANT_TOPICS", "wrench_raw", "modal_raw", "status_raw", "drain", "fill_wrenches"]

PLANT_TOPICS = (("speed", None), ("pitch", "driveline/pitch"), ("torque", "driveline/generator_torque"),
                ("power", "driveline/power"))
"""Plant mode's Float64 outputs: key and topic (the speed goes out on ``shaft_speed_topic``)."""


def drain(subscriptions):
    """Deliver the messages the subscriptions' readers already hold, now (sim time, before a /clock).

    A replay publishes a time's data, then its /clock; both can be waiting when the executor
    wakes, and it may hand over the /clock first.  Taking what the input readers hold makes
    every input belong to its own /clock, so a lock-step run is the same on every try.
    """
    for sub in subscriptions:
        try:
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    sub.callback(*taken)
        except Exception:  # noqa: BLE001 - rclpy internals moved: the executor delivers them instead
            return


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


def status_raw():
    """twin/status: Float64MultiArray of STATUS_FIELDS (the label of dim 0 lists them)."""
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label=",".join(STATUS_FIELDS), size=len(STATUS_FIELDS), stride=1)]
    m.data = [0.0] * len(STATUS_FIELDS)
    return RawMessage(m, len(STATUS_FIELDS))


class TwinPublishers:
    """The output side of one twin node.

    Parameters
    ----------
    node : rclpy.node.Node
    settings : TwinSettings
    bearing_names : sequence of str
    loop : LiveLoop
        Asked for the status numbers (set after construction: ``pubs.loop = loop``).
    recorder : Recorder, optional
    """

    def __init__(self, node, settings, bearing_names, n_states, recorder=None):
        s = settings
        self.node, self.recorder, self.loop = node, recorder, None
        self.log = node.get_logger()
        self.force = [node.create_publisher(WrenchStamped, f"{s.bearing_forces_topic}/{n}", OUTPUT_QOS)
                      for n in bearing_names]
        self.peak = [node.create_publisher(WrenchStamped, f"{s.bearing_peaks_topic}/{n}", OUTPUT_QOS)
                     for n in bearing_names]
        self.modal = node.create_publisher(Float64MultiArray, s.modal_states_topic, OUTPUT_QOS)
        self.diag = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.force_m = [wrench_raw(n) for n in bearing_names]
        self.peak_m = [wrench_raw(n) for n in bearing_names]
        self.modal_m, self.status_m = modal_raw(n_states), status_raw()
        self.plant = None
        if s.mode == "plant":
            self.plant = [(node.create_publisher(Float64, topic or s.shaft_speed_topic, OUTPUT_QOS),
                           RawMessage(Float64(), 1)) for _, topic in PLANT_TOPICS]
        self.damage_pub = self.damage_m = None
        self.status_pub = None            # created last: its appearance means "ready" (see TwinNode)
        self.status_topic = s.status_topic
        self.input_subs = []
        self.clock_msg = None
        self.first_output = True

    def make_damage_publisher(self, topic):
        self.damage_pub = self.node.create_publisher(Float64MultiArray, topic, OUTPUT_QOS)

    def make_status_publisher(self):
        self.status_pub = self.node.create_publisher(Float64MultiArray, self.status_topic, STATUS_QOS)

    def record(self, topic, msg, t_ns, qos=OUTPUT_QOS):
        if self.recorder is not None:
            self.recorder.write(topic, msg, t_ns, qos)

    def _send(self, pub, raw, t_ns, qos=OUTPUT_QOS):
        data = raw.data()
        pub.publish(data)
        if self.recorder is not None:
            self.recorder.write_serialized(pub.topic_name, raw.type_name, data, t_ns, qos)

    # -- the sink --------------------------------------------------------------------------
    def output(self, t_ns, out, peaks):
        for pubs, msgs, values in ((self.force, self.force_m, out.forces_n), (self.peak, self.peak_m, peaks)):
            if values is not None:
                fill_wrenches(msgs, t_ns, values)
                for pub, m in zip(pubs, msgs):
                    self._send(pub, m, t_ns)
        n = len(out.q)
        self.modal_m.values[:n], self.modal_m.values[n:] = out.q, out.qdot
        self._send(self.modal, self.modal_m, t_ns)
        if self.plant is not None and out.plant is not None:
            p = out.plant
            for (pub, m), value in zip(self.plant, (out.omega_rad_s, p["pitch_rad"], p["gen_torque_n_m"],
                                                    p["power_w"])):
                m.values[0] = value
                self._send(pub, m, t_ns)
        if self.first_output:
            self.first_output = False
            self.log.info(f"first output published (sim time {t_ns * 1e-9:.9f} s)")

    def damage(self, t_ns, report):
        from .fatigue_msg import damage_msg
        self.damage_m = damage_msg(report, self.loop.fatigue.channels, self.damage_m)
        self.damage_pub.publish(self.damage_m)
        self.record(self.damage_pub.topic_name, self.damage_m, t_ns)

    def input(self, item, t_ns):
        topic, msg = item
        self.record(topic, msg, t_ns, INPUT_QOS)

    def clock(self, t_ns):
        if self.clock_msg is not None:
            self.record("/clock", self.clock_msg, t_ns, CLOCK_QOS)

    def ack(self, t_ns, record):
        self.status(t_ns, record)

    def warn(self, message):
        self.log.warning(message)

    # -- status ------------------------------------------------------------------------------
    def matched_inputs(self):
        return sum(1 for sub in self.input_subs if sub.get_publisher_count() > 0)

    def status(self, t_ns, record=False, idle=False):
        """twin/status for time ``t_ns`` [ns]; ``idle``: before the first /clock, sim time -1 s."""
        self.status_m.values[:] = self.loop.status_values(t_ns, self.matched_inputs(), idle)
        data = self.status_m.data()
        self.status_pub.publish(data)
        if record and self.recorder is not None:
            self.recorder.write_serialized(self.status_pub.topic_name, self.status_m.type_name, data, t_ns, STATUS_QOS)
