"""Stop twin_node, replay_node and controller_node with SIGINT / SIGTERM, many times, and check each stop.

Each try starts the three nodes on their own ROS_DOMAIN_ID (twin_node on sim time in plant mode
with an external controller and a recording, replay_node in lock-step on the packaged
``paper_wind.mcap``, controller_node), waits until the replay is under way (or, every third try,
signals the nodes during start-up, 0.2-2 s after launch), then sends the try's signal to all three.
A stop is clean when the process exits with status 0 within 20 s, prints no traceback, and the
twin's recording is a complete bag (``metadata.yaml`` written, the MCAP closed: it opens without
``recover``).  Usage::

    python tools/bench/shutdown_check.py --tries 20 [--domain 20] [--out out/shutdown]

Prints one line per try and a summary; exit status 0 when every stop was clean.  Nothing here
imports rclpy: the nodes are separate processes.
"""
import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from rotor_twin.replay import BagError, BagReader

__all__ = ["NODES", "one_try", "main"]

NODES = ("twin_node", "replay_node", "controller_node")


def _env(domain_id):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id),
               OPENBLAS_NUM_THREADS="1", PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    return env


def _start(name, params, env, log_path):
    args = []
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    log = open(log_path, "w")  # noqa: SIM115 - closed after the process ends
    proc = subprocess.Popen([sys.executable, "-m", "rotor_twin.entry", name, "--ros-args", *args], env=env,
                            stdout=log, stderr=subprocess.STDOUT, text=True)
    proc.log_file = log
    return proc


def one_try(k, signum, out_dir, domain_id, during_start=False, rng=random):
    """One try: start the nodes, signal them, check; returns a dict (``clean`` True when all is well)."""
    d = Path(out_dir) / f"try_{k:02d}"
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    env = _env(domain_id)
    rec = d / "twin_bag"
    procs = {
        "twin_node": _start("twin_node", {"use_sim_time": "true", "mode": "plant", "controller": "external",
                                          "dof": "20", "record_file": str(rec)}, env, d / "twin_node.log"),
        "controller_node": _start("controller_node", {"use_sim_time": "true"}, env, d / "controller_node.log"),
        "replay_node": _start("replay_node", {"rate": "0.0", "topics": "[/wind_speed]"}, env,
                              d / "replay_node.log"),
    }
    t0 = time.monotonic()
    if during_start:
        time.sleep(rng.uniform(0.2, 2.0))
    else:
        while time.monotonic() - t0 < 120:
            if "progress 10%" in (d / "replay_node.log").read_text() or procs["replay_node"].poll() is not None:
                break
            time.sleep(0.1)
    when_s = time.monotonic() - t0
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signum)
    result = {"try": k, "signal": signal.Signals(signum).name, "after_s": round(when_s, 2),
              "during_start": during_start, "nodes": {}}
    clean = True
    for name, proc in procs.items():
        try:
            rc = proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            rc = f"killed (no exit within 20 s of {result['signal']})"
        proc.log_file.close()
        text = (d / f"{name}.log").read_text()
        ok = rc == 0 and "Traceback" not in text
        clean &= ok
        result["nodes"][name] = {"status": rc, "traceback": "Traceback" in text}
    try:
        if rec.exists():
            with BagReader(rec) as bag:          # no recover: the recording must be complete
                result["recorded_messages"] = bag.message_count
            result["recording"] = "complete" if (rec / "metadata.yaml").is_file() else "no metadata.yaml"
            clean &= result["recording"] == "complete"
        else:
            result["recording"] = "none (stopped before the twin created it)"
    except BagError as exc:
        result["recording"] = f"damaged: {exc}"
        clean = False
    result["clean"] = bool(clean)
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tries", type=int, default=20)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    ap.add_argument("--out", default="out/shutdown")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    results = []
    for k in range(args.tries):
        signum = (signal.SIGINT, signal.SIGTERM)[k % 2]
        r = one_try(k, signum, args.out, args.domain, during_start=(k % 3 == 2), rng=rng)
        results.append(r)
        statuses = ", ".join(f"{n} {v['status']}" for n, v in r["nodes"].items())
        print(f"try {k + 1:2d}: {r['signal']:7s} after {r['after_s']:5.2f} s"
              f"{' (start-up)' if r['during_start'] else ''}: {statuses}; recording {r['recording']}"
              f" -> {'clean' if r['clean'] else 'NOT CLEAN'}", flush=True)
    n_clean = sum(r["clean"] for r in results)
    print(f"{n_clean} of {len(results)} stops clean (status 0, no traceback, recording complete)")
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "shutdown.json").write_text(json.dumps(results, indent=1))
    return 0 if n_clean == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
