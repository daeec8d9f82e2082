"""Cost and agreement of the estimator's two variants on the 10 MW shaft.

    python tools/bench/estimator.py config/turbine_10mw.yaml [--cases sde:20,cm:40] [--seconds 10] [--rounds 5]

For each twin model (built with table speeds 8.5 and 8.75 rpm only, so it builds in seconds; the
cost per step does not depend on the number of table speeds), with accelerometers x and y at
bearings 2 and 3 (the interim map of ``test/estimate_util.py``) and the filter tables on a two-point
grid around 8.6 rpm, it filters ``--seconds`` of 0.5 ms samples of the lumped-mass truth
(excitation x 1.3, + 45 deg, noise 1e-4 m/s^2) with both variants and prints:

- ns per step of the compiled loop alone (update + prediction + outputs), min and median of rounds;
- ns per step through :meth:`KalmanEstimator.run` in batches of 20 steps (one twin tick of 0.5 ms
  steps at 100 Hz: the node's call), including the amplitude/phase read-out;
- the variants' largest difference in forces (relative to each channel's RMS), amplitude factor
  and phase over the run, and each one's final identification;
- the same over the second half, settled, without and with the per-sample gate (``GATE_SIGMA``)
  (:func:`time_gate`), and the samples it rejected;
- the share of one core at 2000 steps per second;
- with ``--stale``: each sensor silent over the second half (:func:`stale_sensors`).

Not part of the package (it needs the interim sensor map from ``test/``).
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "test"))

DT = 5e-4
TICK_STEPS = 20
GATE_SIGMA = 5.0


def build_twin(rotor, method, dof):
    from rotor_twin.reduction import cm_model, sde_model
    from rotor_twin.units import RPM_TO_RAD_S
    speeds = [8.5 * RPM_TO_RAD_S, 8.75 * RPM_TO_RAD_S]
    if method == "sde":
        return sde_model(rotor, dof, speeds)
    if method == "cm":
        return cm_model(rotor, dof, speeds, speeds_rad_s=speeds, force_tol=None, max_inserted=0)
    raise SystemExit(f"--cases: method must be sde or cm, got {method!r}")


def data(rotor, sensors, seconds, seed=1):
    from estimate_util import harmonic_truth

    from rotor_twin.reduction import lumped_model
    from rotor_twin.units import RPM_TO_RAD_S
    omega = 8.6 * RPM_TO_RAD_S
    y_ph, f_ph = harmonic_truth(lumped_model(rotor), sensors, omega, 1.3, np.pi / 4)
    n = int(round(seconds / DT))
    theta = omega * DT * np.arange(n)
    phi = 200 * theta + rotor.spec.excitation[0].phase_rad
    Y = np.real(y_ph[None, :] * np.exp(1j * phi)[:, None])
    Y += 1e-4 * np.random.default_rng(seed).standard_normal(Y.shape)
    return np.full(n, omega), theta, Y


def time_kernel(est, omega, theta, Y, rounds):
    """ns per step of the compiled loop alone (a fresh copy of the state each round), full sample rows."""
    from rotor_twin.estimate._kernels import full_run, steady_run
    c, tb, st = est._c, est.tables, est._sel[1]
    js, ts = est.blends(omega)
    n, m, mf, nb = len(omega), Y.shape[1], tb.Hf.shape[1], 2 * tb.n_sources
    have = np.ones((n, m), dtype=bool)
    nu, nis, f, fv, b, Pb = (np.empty((n, m)), np.empty(n), np.empty((n, mf)), np.empty((n, mf)), np.empty((n, nb)),
                             np.empty((n, nb, nb)))
    used, rej, dof = np.empty((n, m), dtype=bool), np.empty((n, m), dtype=bool), np.empty(n, dtype=np.int64)
    out = []
    for _ in range(rounds + 1):                 # the first round compiles / loads the cache
        z, P = est.z.copy(), est.P.copy()
        t0 = time.perf_counter_ns()
        if est.variant == "steady":
            steady_run(z, est._Ft, st["K"], c["H"], c["Hf"], st["S_inv"], st["fvar"], st["Pb"], js, ts, Y, have, nu,
                       nis, f, fv, b, Pb, tb.n_x, est.sparse, est._Fs, est._rowptr, est._cols, st["Pm"], c["R"],
                       est._hold, st["sdiag"], est._gate2, m, used, rej, dof)
        else:
            full_run(z, P, c["F"], c["H"], c["Hf"], c["Q"], c["R"], est._hold, js, ts, Y, have, nu, nis, f, fv, b, Pb,
                     tb.n_x, est._gate2, used, rej, dof)
        out.append((time.perf_counter_ns() - t0) / n)
    return np.array(out[1:]), n


def time_shaft_kernel(model, omega, theta, rounds):
    """ns per step of the twin's own shaft kernel (sim.kernel.shaft_steps) on the same model, in the same run."""
    from rotor_twin.sim.discrete import discretize
    from rotor_twin.sim.kernel import shaft_steps
    disc = discretize(model, DT, omega.max() + 0.01, omega.min() - 0.01)
    n = len(omega)
    phase = model.excitation[0].pole_multiple * theta + model.excitation[0].phase_rad
    amp = model.excitation[0].amplitude_at(omega)
    m = disc.m
    out = []
    for _ in range(rounds + 1):
        x = np.zeros(disc.n_state)
        y_out, q_out = np.empty((n, m)), np.empty((1, disc.n_state))
        mx, mn, am = np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)
        t0 = time.perf_counter_ns()
        shaft_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, x, omega, phase, amp, y_out, q_out, 1, n,
                    mx, mn, am, band=disc.band)
        out.append((time.perf_counter_ns() - t0) / n)
    return np.array(out[1:])


def time_ticks(est_factory, omega, theta, Y):
    """ns per step through run() in ticks of 20 steps, and the batches' outputs concatenated."""
    est = est_factory()
    est.run(omega[:TICK_STEPS], theta[:TICK_STEPS], Y[:TICK_STEPS])      # warm
    est = est_factory()
    outs = []
    t0 = time.perf_counter_ns()
    for k in range(0, len(omega) - TICK_STEPS + 1, TICK_STEPS):
        sl = slice(k, k + TICK_STEPS)
        outs.append(est.run(omega[sl], theta[sl], Y[sl]))
    steps = TICK_STEPS * len(outs)
    return (time.perf_counter_ns() - t0) / steps, steps, outs




def time_gate(est_factory, omega, theta, Y):
    """ns per step through run() in ticks over the second half of the data, without and with the gate
    (``GATE_SIGMA``), each estimator first run over the first half with 1 s of full updates
    (``settle_steps``, as the live twin starts), and the samples the gate rejected in the timed half."""
    half = len(omega) // 2
    out = []
    for gate in (None, GATE_SIGMA):
        est = est_factory(gate=gate)
        est.settle_left = min(int(round(1.0 / DT)), half) if est.variant == "steady" else 0
        est.run(omega[:half], theta[:half], Y[:half])
        outs = []
        t0 = time.perf_counter_ns()
        for k in range(half, len(omega) - TICK_STEPS + 1, TICK_STEPS):
            sl = slice(k, k + TICK_STEPS)
            outs.append(est.run(omega[sl], theta[sl], Y[sl]))
        out.append((time.perf_counter_ns() - t0) / max(TICK_STEPS * len(outs), 1))
    return out[0], out[1], int(sum(o.rejected.sum() for o in outs))
def measure(model_file, cases, seconds, rounds, stale=False):
    """Rows of the table (one per case and variant) as dicts, with the steps each timing ran."""
    from estimate_util import accelerometer_map

    from rotor_twin.config import load_model
    from rotor_twin.estimate import KalmanEstimator, ReducedPlant, build_tables, speed_grid
    from rotor_twin.model import build_rotor
    from rotor_twin.units import RPM_TO_RAD_S
    rotor = build_rotor(load_model(model_file))
    sensors, labels = accelerometer_map(rotor)
    rows = []
    for case in cases:
        method, dof = case.split(":")
        t0 = time.perf_counter()
        model = build_twin(rotor, method, int(dof))
        plant = ReducedPlant(model, sensors, labels, [1e-4] * len(labels))
        build_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        omega0 = 8.6 * RPM_TO_RAD_S
        tb = build_tables(plant, DT, speed_grid(omega0 - 0.01, omega0 + 0.01, 0.25 * RPM_TO_RAD_S))
        tables_s = time.perf_counter() - t0
        omega, theta, Y = data(rotor, sensors, seconds)
        res = {}
        shaft_ns = time_shaft_kernel(model, omega, theta, rounds)
        for variant in ("steady", "full"):
            def fresh(variant=variant, tb=tb, w0=omega[0], th0=theta[0], gate=None):
                return KalmanEstimator(tb, variant, w0, th0, gate_sigma=gate)
            k_ns, k_steps = time_kernel(fresh(), omega, theta, Y, rounds)
            t_ns, t_steps, outs = time_ticks(fresh, omega, theta, Y)
            u_ns, g_ns, g_rejected = time_gate(fresh, omega, theta, Y)
            cat = {k: np.concatenate([getattr(o, k) for o in outs]) for k in ("forces_n", "amplitude_factor",
                                                                              "phase_rad")}
            res[variant] = cat
            rows.append(dict(case=case, variant=variant, n_aug=tb.n_aug, build_s=build_s, tables_s=tables_s,
                             shaft_ns_min=float(shaft_ns.min()), sparse=bool(fresh().sparse),
                             kernel_ns_min=float(k_ns.min()), kernel_ns_median=float(np.median(k_ns)),
                             kernel_steps=k_steps * rounds, tick_ns=t_ns, tick_steps=t_steps,
                             tick_ns_settled=u_ns, tick_ns_gate=g_ns, gate_rejected=g_rejected,
                             alpha=float(cat["amplitude_factor"][-1, 0]),
                             dphase_deg=float(np.degrees(cat["phase_rad"][-1, 0])),
                             core_share=t_ns * 2000 / 1e9))
        a, b = res["steady"], res["full"]
        rms = np.sqrt(np.mean(b["forces_n"] ** 2, axis=0))
        rows[-1]["diff_force_rel"] = float(np.max(np.abs(a["forces_n"] - b["forces_n"]) / rms))
        rows[-1]["diff_alpha"] = float(np.max(np.abs(a["amplitude_factor"] - b["amplitude_factor"])))
        rows[-1]["diff_phase_deg"] = float(np.degrees(np.max(np.abs(a["phase_rad"] - b["phase_rad"]))))
        half = len(omega) // 2
        rows[-1]["diff_force_rel_2nd_half"] = float(np.max(np.abs(a["forces_n"][half:] - b["forces_n"][half:]) / rms))
        if stale:
            rows[-1]["stale"] = stale_sensors(tb, omega, theta, Y)
    return rows


def stale_sensors(tb, omega, theta, Y):
    """Each sensor in turn goes silent at half time: the steady variant's force stds and estimates (partial
    rows alone, and after ``set_active``) against ``full`` without it, and the time ``set_active`` takes.

    All start with 1 s of full updates (``settle_steps``), as the live twin does.  Returns one dict per
    sensor: per force channel the std ratios to ``full`` at the end and to the subset's Riccati limit,
    the largest estimate difference over the stale half relative to the channel's RMS, and the seconds
    that building the subset tables took (per grid speed)."""
    from rotor_twin.estimate import KalmanEstimator
    from rotor_twin.estimate.tables import subset_tables
    n, m = Y.shape
    half = n // 2
    settle = int(round(1.0 / DT))
    j, t = tb.weights(omega[0])
    out = []
    for i in range(m):
        Ys = Y.copy()
        Ys[half:, i] = np.nan
        mask = np.ones(m, dtype=bool)
        mask[i] = False
        runs = {}
        for name in ("full", "steady", "set_active"):
            est = KalmanEstimator(tb, "full" if name == "full" else "steady", omega[0], theta[0],
                                  settle_steps=0 if name == "full" else settle)
            a = est.run(omega[:half], theta[:half], Ys[:half])
            t0 = time.perf_counter()
            if name == "set_active":
                est.set_active(mask)
            build_s = time.perf_counter() - t0
            runs[name] = (a, est.run(omega[half:], theta[half:], Ys[half:]))
        sub = subset_tables(tb, mask)
        Pp = (1 - t) * sub.P_post[j] + t * sub.P_post[j + 1]
        Hf = (1 - t) * tb.Hf[j] + t * tb.Hf[j + 1]
        limit = np.sqrt(np.einsum("ij,jk,ik->i", Hf, Pp, Hf))
        ref = runs["full"][1]
        rms = np.sqrt(np.mean(np.concatenate([runs["full"][0].forces_n, ref.forces_n]) ** 2, axis=0))
        row = dict(sensor=tb.sensor_labels[i], build_s=build_s, build_s_per_speed=build_s / tb.n_grid,
                   full_vs_limit=ref.force_std_n[-1] / limit)
        for name in ("steady", "set_active"):
            r = runs[name][1]
            row[f"{name}_std_ratio"] = r.force_std_n[-1] / ref.force_std_n[-1]
            row[f"{name}_diff_rel"] = np.max(np.abs(r.forces_n - ref.forces_n), axis=0) / rms
            row[f"{name}_diff_rel_last_s"] = np.max(np.abs(r.forces_n[-settle:] - ref.forces_n[-settle:]), axis=0) / rms
        out.append(row)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--cases", default="sde:20,cm:40")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--stale", action="store_true", help="also each sensor silent over the second half (stale_sensors)")
    a = ap.parse_args(argv)
    rows = measure(a.model, a.cases.split(","), a.seconds, a.rounds, a.stale)
    print(f"{'case':8} {'variant':7} {'n':>3} {'kernel ns/step min/med':>23} {'run() ns/step':>14} "
          f"{'settled/gated ns':>16} {'core @2kHz':>10} {'alpha':>7} {'phase deg':>9} {'shaft kernel ns':>15}")
    for r in rows:
        print(f"{r['case']:8} {r['variant']:7} {r['n_aug']:3d} {r['kernel_ns_min']:11.0f} "
              f"{r['kernel_ns_median']:11.0f} "
              f"{r['tick_ns']:14.0f} {r['tick_ns_settled']:7.0f}/{r['tick_ns_gate']:<8.0f} "
              f"{100 * r['core_share']:9.2f}% {r['alpha']:7.4f} {r['dphase_deg']:9.3f} "
              f"{r['shaft_ns_min']:15.0f}")
        if "diff_force_rel" in r:
            print(f"  {r['case']}: steady vs full: forces {r['diff_force_rel']:.2e} of RMS (second half "
                  f"{r['diff_force_rel_2nd_half']:.2e}), alpha {r['diff_alpha']:.2e}, "
                  f"phase {r['diff_phase_deg']:.3f} deg;"
                  f" model {r['build_s']:.1f} s, tables {r['tables_s']:.1f} s; gate {GATE_SIGMA:g} sigma rejected "
                  f"{r['gate_rejected']} samples")
        for st in r.get("stale", ()):
            def fmt(v):
                return " ".join(f"{x:.3f}" for x in v)
            print(f"  stale {st['sensor']}: force std / full's (per force channel):"
                  f" steady {fmt(st['steady_std_ratio'])} | set_active {fmt(st['set_active_std_ratio'])}"
                  f" | full / Riccati limit {fmt(st['full_vs_limit'])}")
            print(f"    estimate diff / RMS (stale half, last 1 s): steady {st['steady_diff_rel'].max():.2e}, "
                  f"{st['steady_diff_rel_last_s'].max():.2e}; set_active {st['set_active_diff_rel'].max():.2e}, "
                  f"{st['set_active_diff_rel_last_s'].max():.2e}; set_active took {1e3 * st['build_s']:.1f} ms "
                  f"({1e3 * st['build_s_per_speed']:.1f} ms per grid speed)")
    return rows


if __name__ == "__main__":
    main()
