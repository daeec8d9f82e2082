"""A bag's messages into a :class:`~rotor_twin.twin.loop.LiveLoop` as a lock-step replay hands them to twin_node.

``replay_node`` at rate 0 publishes, for each log time t of the bag in order, the data messages
logged at t, then ``/clock(t)``, and waits for twin_node's acknowledgement before the next time.
twin_node (on sim time) hands each Float64 input to :meth:`LiveLoop.offer` with the publisher's
source timestamp (so it belongs to ``/clock(t)`` whatever order the callbacks run in), each sensor
batch to :meth:`LiveLoop.offer_samples` and each ``/clock`` to :meth:`LiveLoop.tick`.
:class:`LockstepFeed` makes exactly those calls without ROS, so ``rotor-twin estimate`` runs the
node's code on the node's inputs: a lock-step replay of the same bag through twin_node gives the
same estimates (``test/test_twin_node_estimator.py`` checks it to 1e-9).

What the order of callbacks within one time cannot change (and so why the replay is deterministic):
the inputs wait for their /clock (source timestamps), and a sensor batch logged at t (its last
sample's time) is filtered ``estimator.delay_s`` later, whichever of it and ``/clock(t)`` the node
takes first.
"""
import numpy as np

from .loop import LiveLoop

__all__ = ["LockstepFeed"]


class LockstepFeed:
    """Drives a sim-time :class:`LiveLoop` with a bag's messages, time by time, as a lock-step replay does.

    Parameters
    ----------
    loop : LiveLoop
        On sim time (``sim_time=True``).
    inputs : dict
        ``{topic: key}`` of the Float64 inputs (``speed``, ``wind``, ...; :meth:`LiveLoop.offer`).
    sensors : dict
        ``{topic: sensor name}`` of the JointTrajectory batches (:meth:`LiveLoop.offer_samples`).
    """

    def __init__(self, loop: LiveLoop, inputs, sensors):
        if not loop.sim_time:
            raise ValueError("LockstepFeed: the loop must run on sim time (a lock-step replay drives /clock)")
        self.loop, self.inputs, self.sensors = loop, dict(inputs), dict(sensors)
        self.source_ns = 0            # the publishers' source timestamps: one clock, increasing
        self.last_ns = None

    def _source(self):
        self.source_ns += 1
        return self.source_ns

    def time(self, t_ns, messages):
        """The messages logged at ``t_ns`` [ns], then ``/clock(t_ns)``: (topic, what the node reads of it)
        pairs, a Float64 input's value [SI] or a batch's (first stamp [ns], offsets [ns], values [SI])
        (:func:`~rotor_twin.twin.batch_cdr.batch_numbers`)."""
        loop = self.loop
        for topic, item in messages:
            key = self.inputs.get(topic)
            if key is not None:
                loop.offer(key, float(item), source_ns=self._source())
            elif topic in self.sensors:
                loop.offer_samples(self.sensors[topic], *item, now_ns=0)
        self.clock(t_ns)

    def clock(self, t_ns):
        """``/clock(t_ns)`` [ns] alone (and the tick's end)."""
        t_ns = int(t_ns)
        wall = t_ns                    # sim time: the wall clock only feeds the loop's rate diagnostics
        self.loop.tick(t_ns, wall, source_ns=self._source())
        self.loop.finish(wall)
        self.last_ns = t_ns

    def run_on(self, extra_ns):
        """After the bag: ``/clock`` once more, ``extra_ns`` [ns] later rounded up to the next output instant,
        without inputs (so the estimator, ``estimator.delay_s`` behind, takes the bag's last samples too)."""
        if self.last_ns is None:
            return
        p = self.loop.period_ns
        t = self.last_ns + int(extra_ns)
        t0 = self.loop.next_publish_ns
        self.clock(t0 + int(np.ceil(max(t - t0, 0) / p)) * p)
