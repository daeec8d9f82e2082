"""The Quick-start demo: the paper's wind scenario replayed through the live twin, then a report.

1. start ``twin_node`` on sim time (plant mode: it integrates the driveline with its built-in
   controllers and the SDE shaft model, and records its inputs and outputs to a rosbag2 bag);
2. start ``replay_node`` on the bundled ``msg_examples/paper_wind.mcap`` (or ``--bag``: any rosbag2
   bag with a ``/wind_speed`` Float64 topic) in lock-step (rate 0: as fast as the twin
   integrates).  The replay waits until the twin says it is ready (model built, kernels
   compiled: 10-30 s from cold); meanwhile the demo prints what the twin is doing every 5 s;
3. read the recording back and write ``summary.json``, ``summary.md`` and ``demo.png`` (speed,
   bearing forces and their moving-window peaks, and the diagnostics timeline).

Both nodes are separate processes talking over DDS; discovery is kept on this machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) and the domain is picked at random unless
ROS_DOMAIN_ID is set.  Nothing here imports rclpy: this module only starts and reads.
"""
import json
import os
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .progress import Progress
from .replay import BagReader
from .resources import example_path
from .twin.modes import Mode
from .units import RAD_S_TO_RPM

__all__ = ["run_demo", "demo_env", "read_recording"]

LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def demo_env():
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(10, 99)))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    return env


def _start(name, params, env, log):
    args = []
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return subprocess.Popen([sys.executable, "-m", "rotor_twin.entry", name, "--ros-args", *args], env=env,
                            stdout=log, stderr=subprocess.STDOUT, text=True)


def read_recording(path):
    """Arrays from a twin recording: time, speed, forces and peaks per bearing, diagnostics."""
    bag = BagReader(path, recover=True)      # complete after a clean stop; recover reads a killed twin's too
    topics = bag.topics()
    t0 = bag.start_ns or 0                   # times from the recording's start: a bag may be wall-clock stamped
    names = sorted(t.rsplit("/", 1)[1] for t in topics if t.startswith("/bearing_forces/"))
    out = {"bearings": names, "forces": {}, "peaks": {}, "diagnostics": []}
    speed = [((m.log_time_ns - t0) * 1e-9, m.message.data) for m in bag.messages(["/shaft_speed"])] if (
        "/shaft_speed" in topics) else []
    out["speed"] = np.array(speed) if speed else np.zeros((0, 2))
    for b in names:
        for key, prefix in (("forces", "/bearing_forces/"), ("peaks", "/bearing_force_peaks/")):
            rows = [((m.log_time_ns - t0) * 1e-9, m.message.wrench.force.x, m.message.wrench.force.y)
                    for m in bag.messages([prefix + b])]
            out[key][b] = np.array(rows)
    for m in bag.messages(["/diagnostics"]):
        rows = {s.name: (s.level[0] if isinstance(s.level, bytes) else int(s.level), s.message)
                for s in m.message.status}
        out["diagnostics"].append(((m.log_time_ns - t0) * 1e-9, rows))
    return out


def _timeline(diag):
    """Level changes per diagnostic name: {name: [(t, level, message), ...]}."""
    changes = {}
    for t, rows in diag:
        for name, (level, message) in rows.items():
            seq = changes.setdefault(name, [])
            if not seq or seq[-1][1] != level:
                seq.append((t, level, message))
    return changes


def _plot(rec, timeline, path, what="the paper's wind scenario"):
    from .analysis.plots import new_figure, save
    from .twin.settings import validate
    defaults = validate()
    limits = (defaults.alarm_warn_force_n[0], defaults.alarm_error_force_n[0])
    names = rec["bearings"]
    fig, ax = new_figure(4, 1, figsize=(11, 12), sharex=True,
                         gridspec_kw={"height_ratios": [1, 1.4, 1.4, 1.2]})
    if len(rec["speed"]):
        ax[0].plot(rec["speed"][:, 0], rec["speed"][:, 1] * RAD_S_TO_RPM, color="k")
    ax[0].set_ylabel("shaft speed [rpm]")
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for j, axis in enumerate(("x", "y")):
        a = ax[1 + j]
        for b, c in zip(names, colors):
            f, p = rec["forces"][b], rec["peaks"][b]
            if len(f):
                a.plot(f[:, 0], f[:, 1 + j] / 1e3, color=c, lw=0.3, alpha=0.35)
                a.plot(p[:, 0], p[:, 1 + j] / 1e3, color=c, lw=1.4, label=f"{b}: peak |f{axis}| (1 s window)")
        for lim, style in ((limits[0], "--"), (limits[1], ":")):
            a.axhline(lim / 1e3, color="k", lw=0.8, ls=style)
            a.axhline(-lim / 1e3, color="k", lw=0.8, ls=style)
        a.set_ylabel(f"bearing force f{axis} [kN]")
        a.legend(fontsize=7, loc="upper right", title_fontsize=7,
                 title=f"--- warn {limits[0] / 1e3:g} kN, ... error {limits[1] / 1e3:g} kN")
    rows = [n for n in timeline if "exceedance" in n or "forecast" in n]
    level_color = {0: "tab:green", 1: "gold", 2: "tab:red", 3: "tab:gray"}
    t_end = rec["diagnostics"][-1][0] if rec["diagnostics"] else 1.0
    for i, name in enumerate(rows):
        seq = timeline[name] + [(t_end, None, "")]
        for (t0, lv, _), (t1, _, _) in zip(seq, seq[1:]):
            ax[3].barh(i, t1 - t0, left=t0, color=level_color.get(lv, "w"), edgecolor="none")
    ax[3].set_yticks(range(len(rows)), [n.replace("rotor_twin: ", "") for n in rows], fontsize=8)
    ax[3].set_xlabel("time [s]")
    ax[3].set_title("diagnostics: green OK, yellow WARN, red ERROR, grey STALE", fontsize=9)
    for a in ax[:3]:
        a.grid(alpha=0.3)
    fig.suptitle(f"rotor_twin demo: {what} replayed through twin_node (lock-step)")
    save(fig, path)


def _last_line(log_path, words):
    """The last line of a log that contains one of ``words`` (without the ROS prefix), or ''."""
    try:
        lines = Path(log_path).read_text().splitlines()
    except OSError:
        return ""
    for line in reversed(lines):
        if any(w in line for w in words):
            return line.rsplit("]: ", 1)[-1].strip()
    return ""


def _wait_until_ready(twin, replay, t0, out, timeout_s):
    """Print what the twin does every 5 s until the replay reports it ready; returns the seconds waited."""
    next_report = t0 + 5.0
    while not _last_line(out / "replay_node.log", ["the twin is ready"]):
        now = time.monotonic()
        if twin.poll() is not None:
            raise RuntimeError(f"twin_node exited ({twin.returncode}) before it was ready; see "
                               f"{out / 'twin_node.log'}")
        if replay.poll() is not None:
            return now - t0
        if now - t0 > timeout_s:
            raise RuntimeError(f"twin_node was not ready within {timeout_s:g} s; see {out / 'twin_node.log'}")
        if now >= next_report:
            next_report += 5.0
            doing = _last_line(out / "twin_node.log", ["building", "compiling", "kernels ready", "built", "ready in"])
            print(f"demo: waiting for twin_node to be ready, {now - t0:.0f} s: {doing or 'starting Python and rclpy'}",
                  flush=True)
        time.sleep(0.2)
    return time.monotonic() - t0


def run_demo(out_dir="out/demo", bag=None, timeout_s=900.0):
    """Run the demo; returns the summary dict (also written to out_dir/summary.json)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec = out / "twin_bag"
    if rec.exists():
        shutil.rmtree(rec)
    env = demo_env()
    bag = str(bag or example_path("paper_wind.mcap"))
    print(f"demo: ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, discovery on localhost; logs in {out}/")
    t0 = time.monotonic()
    with open(out / "twin_node.log", "w") as tlog, open(out / "replay_node.log", "w") as rlog:
        twin = _start("twin_node", {"use_sim_time": "true", "mode": Mode.PLANT.value, "record_file": str(rec),
                                    "dof": "20"}, env, tlog)
        replay = _start("replay_node", {"bag": bag, "rate": "0.0", "topics": "[/wind_speed]",
                                        "wait_for_twin_s": str(float(timeout_s))}, env, rlog)
        try:
            ready_s = _wait_until_ready(twin, replay, t0, out, timeout_s)
            if replay.poll() is None or _last_line(out / "replay_node.log", ["the twin is ready"]):
                print(f"demo: twin_node ready after {ready_s:.1f} s "
                      f"({_last_line(out / 'twin_node.log', ['kernels ready']) or 'kernels compiled'})", flush=True)
            reported = 0
            with Progress(100, "demo: replaying the wind through the twin") as bar:
                while replay.poll() is None:
                    if twin.poll() is not None:
                        raise RuntimeError(f"twin_node exited early; see {out / 'twin_node.log'}")
                    if time.monotonic() - t0 > timeout_s:
                        raise RuntimeError(f"demo did not finish within {timeout_s:g} s")
                    done = min(_progress(out / "replay_node.log"), 99)
                    bar.update(done)
                    if not bar.enabled and done >= reported + 20:
                        reported = done - done % 20
                        print(f"demo: {reported}% replayed, {time.monotonic() - t0:.0f} s", flush=True)
                    time.sleep(0.2)
                bar.update(100)
        finally:
            if replay.poll() is None:
                replay.terminate()
            twin.send_signal(2)
            try:
                twin.wait(30)
            except subprocess.TimeoutExpired:
                twin.kill()
                twin.wait()
    wall = time.monotonic() - t0
    if replay.returncode != 0:
        why = _last_line(out / "replay_node.log", ["error"])
        raise RuntimeError(f"replay_node failed ({replay.returncode}){': ' + why if why else ''}; see "
                           f"{out / 'replay_node.log'}")
    if twin.returncode != 0:
        raise RuntimeError(f"twin_node exited with status {twin.returncode}; see {out / 'twin_node.log'}")
    rec_data = read_recording(rec)
    timeline = _timeline(rec_data["diagnostics"])
    _plot(rec_data, timeline, out / "demo.png",
          "the paper's wind scenario" if bag == str(example_path("paper_wind.mcap")) else Path(bag).name)
    summary = _summary(rec_data, timeline, wall)
    summary["twin_ready_s"] = ready_s
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    (out / "summary.md").write_text(_markdown(summary))
    print(_markdown(summary))
    print(f"wrote {out / 'demo.png'}, {out / 'summary.md'}, {out / 'summary.json'}, {rec}")
    return summary


def _progress(log_path):
    """Percent of the bag replayed, from the twin's acknowledgements logged by replay_node (best effort)."""
    try:
        text = Path(log_path).read_text()
    except OSError:
        return 0
    marks = [line for line in text.splitlines() if "progress" in line]
    if not marks:
        return 0
    try:
        return int(float(marks[-1].rsplit("progress", 1)[1].split("%")[0].strip(" :")))
    except ValueError:
        return 0


def _summary(rec, timeline, wall_s):
    sim_s = float(rec["speed"][-1, 0]) if len(rec["speed"]) else 0.0
    bearings = []
    for b in rec["bearings"]:
        p = rec["peaks"][b]
        bearings.append({"name": b, "fx_peak_n": float(p[:, 1].max()), "fy_peak_n": float(p[:, 2].max()),
                         "t_fy_peak_s": float(p[np.argmax(p[:, 2]), 0])})
    events = []
    for name, seq in timeline.items():
        for t, level, message in seq[1:]:
            events.append({"t_s": t, "diagnostic": name, "level": LEVELS.get(level, str(level)), "message": message})
    events.sort(key=lambda e: e["t_s"])
    return {"sim_s": sim_s, "wall_s": wall_s, "speedup": sim_s / wall_s if wall_s > 0 else None,
            "peak_speed_rpm": float(rec["speed"][:, 1].max() * RAD_S_TO_RPM) if len(rec["speed"]) else None,
            "bearings": bearings, "events": events}


def _markdown(s):
    lines = ["# rotor_twin demo\n",
             f"{s['sim_s']:.1f} s of wind in {s['wall_s']:.1f} s wall time "
             f"({s['speedup']:.1f}x real time, lock-step replay, sim time; twin_node was ready after "
             f"{s.get('twin_ready_s', 0.0):.1f} s of it), peak speed {s['peak_speed_rpm']:.2f} rpm.\n",
             "| bearing | peak fx [kN] | peak fy [kN] | fy peak at [s] |", "|---|---:|---:|---:|"]
    lines += [f"| {b['name']} | {b['fx_peak_n'] / 1e3:.2f} | {b['fy_peak_n'] / 1e3:.2f} | {b['t_fy_peak_s']:.2f} |"
              for b in s["bearings"]]
    lines += ["", "Alarm and forecast events (level changes):", ""]
    interesting = [e for e in s["events"] if "exceedance" in e["diagnostic"] or "forecast" in e["diagnostic"]]
    lines += [f"- t = {e['t_s']:6.2f} s  {e['level']:5s} {e['diagnostic'].replace('rotor_twin: ', '')}: "
              f"{e['message']}" for e in interesting[:20]] or ["- none"]
    return "\n".join(lines) + "\n"
