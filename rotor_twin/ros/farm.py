"""twin_farm: several twins in one process, one executor (a wind farm on one computer).

``twin_farm --count 10 [--prefix turbine_] [--ros-args -p name:=value ...]`` starts twins
``/turbine_01/twin_node`` ... ``/turbine_10/twin_node``, each with its own topics under its
namespace (``/turbine_07/shaft_speed``, ``/turbine_07/bearing_forces/bearing_2``, ...) and the
parameters given (they apply to every twin).  They share the model cache and the compiled kernels,
and one executor serves them all.  Separate ``twin_node`` processes with ``-r __ns:=/turbine_07``
do the same job with one process per turbine; ``rotor-twin bench-twin --twins N`` measures both.
"""
import argparse
import sys

import rclpy

from .spin import run_nodes

__all__ = ["main"]


def _args(argv):
    ap = argparse.ArgumentParser(prog="twin_farm", description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=2, help="number of twins (default 2)")
    ap.add_argument("--prefix", default="turbine_", help="namespace prefix (default turbine_: /turbine_01, ...)")
    a = ap.parse_args(argv)
    if not 1 <= a.count <= 999:
        ap.error(f"--count: {a.count} is outside [1, 999]")
    return a


def main(args=None):
    """Entry point of ``twin_farm``; returns the exit status."""
    argv = list(sys.argv if args is None else args)
    a = _args(rclpy.utilities.remove_ros_args(argv)[1:])
    from .twin_node import TwinNode, check_start
    width = max(2, len(str(a.count)))
    namespaces = [f"/{a.prefix}{k:0{width}d}" for k in range(1, a.count + 1)]

    def check(args):               # every twin's overrides (a parameter file may have a section per turbine)
        models = {}
        for ns in namespaces:
            check_start(args, ns, models)

    def make(nodes):
        for ns in namespaces:
            nodes.append(TwinNode(external_ticks=True, namespace=ns))

    return run_nodes("twin_farm", make, argv, check=check)


if __name__ == "__main__":
    sys.exit(main())
