"""twin_lifecycle_node: twin_node as a managed (lifecycle) node, driven through ``<node>/change_state``.

The same twin as :mod:`rotor_twin.ros.twin_node` (node name ``twin_node``, the same parameters,
topics and parameter file section), taken through the ROS 2 lifecycle states by a lifecycle
client (``ros2 lifecycle set /twin_node configure``, launch_ros' ``LifecycleNode``, a lifecycle
manager):

- **unconfigured** (at start): parameters declared and checked; no model, no topics of the twin.
- **configure**: build the model (from the cache when possible), the loop, the fatigue counter
  and the recording; create the output publishers (lifecycle publishers, silent until active)
  and the input and /clock subscriptions; compile the tick kernels.  Bad start-up parameters or
  model files are refused before the node exists (exit 2, no DDS participant, as every node);
  what fails while building (a model file changed since) fails the transition with one line in
  the log, and the node stays unconfigured.
- **activate**: start ticking and publishing; ``twin/status`` appears last.  *Ready* is mapped
  onto the states this way: the status publisher exists exactly while the node is active, so
  replay_node (which waits for it) starts replaying only into an active twin.  On wall time the
  twin's time 0 is the first activation.
- **deactivate**: ``twin/status`` is withdrawn first (not ready), then ticking stops and the
  output publishers fall silent; inputs and /clock arriving while inactive are ignored.  Activated
  again, the twin holds its state and skips the pause (wall time) or continues at the next /clock
  (sim time; a jump as any other).
- **cleanup**: the subscriptions and publishers are destroyed, the fatigue state saved, the
  recording completed and the model dropped (back to unconfigured; configure builds it again and
  the recording starts over in the same ``record_file``).
- **shutdown** (from any state): as cleanup, then the process exits with status 0.  SIGINT or
  SIGTERM in any state also exits cleanly.

A separate executable rather than a start-up option, as ROS 2 does it (``lifecycle_talker``
beside ``talker``, launch_ros' ``LifecycleNode`` action): the node's class must be chosen before
its parameters can be read, and ``twin_node`` stays what it was, ready on its own.
"""
import signal
import sys

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from ..config import ConfigError
from .spin import run_nodes
from .twin_node import TwinWiring, check_start

__all__ = ["TwinLifecycleNode", "main"]

_BAD_CONFIG = (ConfigError, ValueError, OSError)


class TwinLifecycleNode(TwinWiring, LifecycleNode):
    """twin_node as a managed node (see the module docstring for what each transition does).

    Parameters
    ----------
    external_ticks : bool
        On wall time, no rclpy timer: the caller calls :meth:`on_tick` every ``tick_period_ns``
        (:func:`rotor_twin.ros.spin.run_nodes` does); inactive, a tick does nothing.
    on_finalized : callable, optional
        Called after the shutdown transition (the executable: stop spinning and exit); a node
        hosted in someone else's process stays finalized.
    """

    def __init__(self, external_ticks=False, on_finalized=None, **kwargs):
        LifecycleNode.__init__(self, kwargs.pop("node_name", "twin_node"), **kwargs)
        self._init_twin(external_ticks)
        self._on_finalized = on_finalized

    def _transition(self, name, step):
        """Run one transition's work; a failure is one line in the log and FAILURE (or ERROR)."""
        try:
            step()
        except _BAD_CONFIG as exc:
            self.get_logger().error(f"{name}: {exc}")
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:  # noqa: BLE001 - rclpy would swallow it without a word
            self.get_logger().error(f"{name}: {type(exc).__name__}: {exc}")
            return TransitionCallbackReturn.ERROR
        return TransitionCallbackReturn.SUCCESS

    def on_configure(self, state):
        ret = self._transition("configure", lambda: self._build(self.create_lifecycle_publisher))
        if ret != TransitionCallbackReturn.SUCCESS:
            self._transition("cleanup after a failed configure", self._drop)
        return ret

    def on_activate(self, state):
        ret = LifecycleNode.on_activate(self, state)          # the lifecycle publishers: enabled
        return ret if ret != TransitionCallbackReturn.SUCCESS else self._transition("activate", self._start)

    def on_deactivate(self, state):
        ret = self._transition("deactivate", self._stop)
        LifecycleNode.on_deactivate(self, state)              # the lifecycle publishers: disabled
        return ret

    def on_cleanup(self, state):
        return self._transition("cleanup", self._drop)

    def on_shutdown(self, state):
        ret = self._transition("shutdown", self._drop)
        if self._on_finalized is not None:
            self._on_finalized()
        return ret

    def on_error(self, state):
        self._transition("error processing", self._drop)
        return TransitionCallbackReturn.SUCCESS                # back to unconfigured


def _stop_spinning():
    """After the shutdown transition: ask :func:`run_nodes` to stop, as SIGTERM does.  It checks
    its stop flag between callbacks, so the transition's service response goes out first."""
    signal.raise_signal(signal.SIGTERM)


def main(args=None):
    """Entry point of ``twin_lifecycle_node`` (``ros2 run rotor_twin twin_lifecycle_node``); the exit status."""
    return run_nodes("twin_lifecycle_node", lambda nodes: nodes.append(
        TwinLifecycleNode(external_ticks=True, on_finalized=_stop_spinning)), args, check=check_start)


if __name__ == "__main__":
    sys.exit(main())
