"""The hardening probe as processes: every broken model file, bad CLI call and bad twin parameter.

    .venv/bin/python test/probe_hardening.py [--pythonpath OTHER_CHECKOUT] [--only model,cli,twin]

Each case is run as a real ``rotor-twin`` / ``twin_node`` process (4 at a time, 8 GB of address
space each); it is *good* when it exits with status 2 after one stderr line
``<prog>: error: ...`` that names the key, with no traceback, within 120 s.  The table at the end
counts the good and bad cases per kind.  ``--pythonpath`` runs another checkout's code (e.g. main,
to count "before" on the same cases).  Not a test: it takes a few minutes.
"""
import argparse
import os
import resource
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hardening_cases import TWIN_CASES, cli_cases, model_cases, release  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _limit():
    resource.setrlimit(resource.RLIMIT_AS, (8 * 10**9, 8 * 10**9))


def run(cmd, env):
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env, cwd=ROOT, preexec_fn=_limit)
    except subprocess.TimeoutExpired:
        return None
    return r


def verdict(r, prog, key):
    if r is None:
        return "timeout after 120 s"
    lines = r.stderr.splitlines()
    if r.returncode != 2:
        return f"exit {r.returncode}" + (f": {lines[-1][:160]}" if lines else "")
    if len(lines) != 1 or "Traceback" in r.stderr:
        return f"{len(lines)} stderr lines: {lines[-1][:160] if lines else ''}"
    if not lines[0].startswith(f"{prog}: error: ") or key not in lines[0]:
        return f"does not name {key!r}: {lines[0][:160]}"
    return ""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pythonpath", default=None, help="run this checkout's rotor_twin instead")
    ap.add_argument("--only", default="model,cli,twin")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every bad case")
    args = ap.parse_args(argv)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", "80")
    if args.pythonpath:
        env["PYTHONPATH"] = args.pythonpath
    cli = [sys.executable, "-m", "rotor_twin"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        jobs = {}
        if "model" in args.only:
            cases = []
            for i, (name, text, key) in enumerate(model_cases()):
                p = d / f"model_{i}.yaml"
                p.write_text(text, encoding="utf-8", errors="surrogateescape")
                cases.append((name, [*cli, "campbell", str(p), "--speeds-rpm", "5", "--modes", "4"], "rotor-twin", key))
            jobs["model files"] = cases
        if "cli" in args.only:
            jobs["CLI arguments and scenarios"] = [(" ".join(map(str, a[:1] + a[2:])), [*cli, *map(str, a)],
                                                    "rotor-twin", key) for a, key in cli_cases(d)]
        if "twin" in args.only:
            node = [sys.executable, "-m", "rotor_twin.entry", "twin_node", "--ros-args", "-p"]
            jobs["twin parameters"] = [(a, [*node, a], "twin_node", key) for a, key, _ in TWIN_CASES]
        try:
            for category, cases in jobs.items():
                with ThreadPoolExecutor(4) as pool:
                    results = list(pool.map(lambda c: run(c[1], env), cases))
                bad = [(c[0], v) for c, r in zip(cases, results) if (v := verdict(r, c[2], c[3]))]
                rows.append((category, len(cases), len(cases) - len(bad), len(bad)))
                print(f"{category}: {len(cases)} cases, {len(cases) - len(bad)} good, {len(bad)} bad", flush=True)
                if args.verbose:
                    for name, why in bad:
                        print(f"  BAD {name}: {why}")
        finally:
            release(d)
    print("\n| category | cases tried | good | bad |\n|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
