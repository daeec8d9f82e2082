"""The limit for bench-twin: a minimal ROS process doing only the live twin's unavoidable work.

Per 10 ms tick (by default) it integrates the same shaft model over the steps due
(``TwinCore.advance``, which at rest holds a proven fixed point as the twin does) and publishes
the bearing forces (one WrenchStamped per bearing) and the modal states, serialized once, with the
speed from a subscription: no input checks, monitors, alarm, forecast, fatigue, status, diagnostics
or recording.  ``rotor-twin bench-twin --with-floor`` runs it beside the twin, fed the same speed,
so the twin's CPU is quoted as a ratio to this one, measured in the same run.
"""
import signal
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64, Float64MultiArray

from ..config import load_model
from ..resources import default_model_path
from ..ros.qos import INPUT_QOS, OUTPUT_QOS
from ..ros.spin import make_executor, spin_until
from ..ros.twin_io import fill_wrenches, modal_raw, wrench_raw
from ..twin.build import build_twin
from ..twin.settings import validate

__all__ = ["main"]


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(prog="python -m rotor_twin.bench.floor", description=__doc__.splitlines()[0])
    ap.add_argument("--namespace", default="/floor")
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--method", default="sde")
    a = ap.parse_args(argv)
    settings = validate({"method": a.method, "dt_s": a.dt, "publish_rate_hz": a.rate})
    twin = build_twin(load_model(default_model_path()), settings)         # the twin's model (cached)
    core = twin.core
    core.advance(3 * core.dt_ns, omega_rad_s=1.0)                  # compile
    core.anchor(0, 0.0)
    rclpy.init()
    node = rclpy.create_node("floor", namespace=a.namespace)
    pubs = [node.create_publisher(WrenchStamped, f"bearing_forces/{b}", OUTPUT_QOS) for b in twin.bearing_names]
    msgs = [wrench_raw(b) for b in twin.bearing_names]
    modal_pub, modal = node.create_publisher(Float64MultiArray, "modal_states", OUTPUT_QOS), modal_raw(core.n)
    speed = [0.0]
    node.create_subscription(Float64, "shaft_speed", lambda m: speed.__setitem__(0, m.data), INPUT_QOS)
    ex = make_executor()
    ex.add_node(node)
    n = core.n

    class Floor:                     # a ticker for run_nodes' deadline loop (rotor_twin.ros.spin)
        tick_period_ns = settings.tick_period_ns
        t0_ns = time.monotonic_ns()
        ticks = 0                    # published since bearing_2's publisher matched a subscriber (the bench)
        matched = False
        target_ns = 0

        def on_tick(self):
            self.target_ns = time.monotonic_ns() - self.t0_ns
            out = core.advance(self.target_ns, omega_rad_s=speed[0])
            fill_wrenches(msgs, time.time_ns(), out.forces_n)
            for pub, m in zip(pubs, msgs):
                pub.publish(m.data())
            if not self.matched:
                self.matched = pubs[1].get_subscription_count() > 0
            self.ticks += self.matched
            modal.values[:n], modal.values[n:] = out.q, out.qdot
            modal_pub.publish(modal.data())

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    floor = Floor()
    spin_until(ex, [floor], stop)
    ex.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    # the work, for bench-twin: ticks published to a matched subscriber, steps integrated, to which time
    print(f"bench_floor: published {floor.ticks} ticks, integrated {core.k} steps to {floor.target_ns} ns "
          f"(dt {core.dt_ns} ns)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
