"""Console-script entry points.

They pin the BLAS thread pools to one thread (unless the user set them) before numpy loads: on a
2-core machine that also runs the twin's own loop, a threaded OpenBLAS makes the small dense
products of this package 5-50x slower under contention (measured: expm of a 170x170 matrix
5 ms single-threaded, 30-470 ms threaded with the other core busy).
"""
import os
import signal
import sys

__all__ = ["cli", "twin_node", "twin_lifecycle_node", "twin_farm", "replay_node", "controller_node"]


def _single_thread_blas():
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def _quiet_exit_on_signals():
    """SIGINT/SIGTERM while a node is still importing: exit with status 0 and no traceback (each node then
    installs its own handlers)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: sys.exit(0))


def cli():
    _single_thread_blas()
    from .cli import main
    sys.exit(main())


_BAD_INPUT = ("RCLError", "ParameterException", "InvalidParameterException", "InvalidParameterValueException",
              "InvalidParameterTypeException", "ParameterNotDeclaredException", "ParameterAlreadyDeclaredException",
              "ParameterImmutableException", "ParameterUninitializedException")


def _one_line(name, main):
    """Run a node's main; an exception that escapes it becomes one line on stderr, not a traceback.

    Bad start-up input that rclpy itself rejects (an unparsable ``--ros-args`` rule, a parameter
    exception) exits with status 2; anything else with 1.  ``ROTOR_TWIN_TRACEBACK=1`` re-raises.
    """
    try:
        return main()
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:
        if os.environ.get("ROTOR_TWIN_TRACEBACK"):
            raise
        text = " ".join(str(exc).split())
        text = text.replace("failed to initialize rcl: ", "cannot parse the ROS arguments: ").split(". Error:")[0]
        kind = type(exc).__name__
        bad_input = kind in _BAD_INPUT
        print(f"{name}: error: {text}" + ("" if bad_input else f" ({kind}; ROTOR_TWIN_TRACEBACK=1 shows where)"),
              file=sys.stderr)
        return 2 if bad_input else 1


def twin_node():
    _quiet_exit_on_signals()
    _single_thread_blas()
    from .ros.twin_node import main
    sys.exit(_one_line("twin_node", main))


def twin_lifecycle_node():
    _quiet_exit_on_signals()
    _single_thread_blas()
    from .ros.twin_lifecycle_node import main
    sys.exit(_one_line("twin_lifecycle_node", main))


def twin_farm():
    _quiet_exit_on_signals()
    _single_thread_blas()
    from .ros.farm import main
    sys.exit(_one_line("twin_farm", main))


def replay_node():
    _quiet_exit_on_signals()
    _single_thread_blas()
    from .ros.replay_node import main
    sys.exit(_one_line("replay_node", main))


def controller_node():
    _quiet_exit_on_signals()
    _single_thread_blas()
    from .ros.controller_node import main
    sys.exit(_one_line("controller_node", main))


_COMMANDS = {"rotor-twin": cli, "twin_node": twin_node, "twin_lifecycle_node": twin_lifecycle_node,
             "twin_farm": twin_farm, "replay_node": replay_node, "controller_node": controller_node}

if __name__ == "__main__":
    # python -m rotor_twin.entry twin_node --ros-args ...  (what the demo and the tests start)
    name = sys.argv.pop(1) if len(sys.argv) > 1 else ""
    if name not in _COMMANDS:
        sys.exit(f"usage: python -m rotor_twin.entry {{{','.join(_COMMANDS)}}} [args]")
    _COMMANDS[name]()
