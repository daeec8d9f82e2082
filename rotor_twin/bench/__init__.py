"""The benchmarks the ``rotor-twin bench-*`` commands run, and the live twin's per-tick probes.

The top layer, beside the CLI: it may import every other layer, ``rotor_twin.ros`` and rclpy
included (only this package and ``rotor_twin.ros`` import rclpy).  Every benchmark returns a
structured result that includes the work it did (steps integrated, samples counted, messages
received, rows written), and ``test/test_bench.py`` runs each on a tiny case and checks that work
against what it was asked to do, so a changed API cannot make one silently measure nothing.

================  ===========================================  ======================================
module            what it measures, against what limit          how to run it
================  ===========================================  ======================================
``kernel``        the shaft kernel, ns per step, against the    ``rotor-twin bench-kernel MODEL``
                  minimal loop doing the same product
``memory``        peak RSS of long ``simulate`` runs, with and  ``rotor-twin bench-memory``
                  without ``--out``, longest over shortest
``twin``          twin_node on wall time from outside: rate,    ``rotor-twin bench-twin``
                  late ticks, tick work, CPU (ROS processes)
``floor``         the limit for ``twin``: a ROS process doing   ``rotor-twin bench-twin --with-floor``
                  only the twin's unavoidable work
``core``          one live tick of ``TwinCore.advance`` against ``python -m rotor_twin.bench.core``
                  the bare kernel over the same steps
``fatigue``       the online fatigue update per tick against    ``python -m rotor_twin.bench.fatigue``
                  bare rainflow kernel passes over its samples
``estimator``     the Kalman filter's accuracy against a        ``rotor-twin benchmark-estimator MODEL``
                  lumped-mass truth: force NRMSE and DEL, the
                  identified excitation, NIS, against issue
                  17's targets (tables, plots:
                  ``estimator_report``)
================  ===========================================  ======================================

Developer probes that need files from ``test/`` or that check rather than measure live in
``tools/bench/`` (``kernel_accuracy.py``, ``shutdown_check.py``, ``estimator.py``: the Kalman filter per step
against the shaft kernel, with sensor maps from ``test/``).
"""
__all__ = []
