"""The detectors' compiled loops (rotor_twin/estimate/_detect_kernels.py) against plain Python loops of the
same statements, bit for bit: TrackedTest (decorrelated CUSUMs) over random streams in random chunks
with NaN, inf and zero stds; and the band filter's second-order sections against
scipy.signal.sosfilt, state carried across chunks, to 1e-12."""
import copy

import numpy as np
from scipy import signal

from rotor_twin.estimate.tracked import TrackedSettings, TrackedTest


def tracked_reference(test, t, a, sd):
    """TrackedTest.run's loop in plain Python (every sample visited) on a state dict."""
    s, r = test.settings, test.ref
    d, both = float(s.shift_sigma), s.direction == "both"
    step_ns, settle_ns = int(round(s.decorrelation_s * 1e9)), int(round(s.settle_s * 1e9))
    z_out, g_out, new = np.full(len(t), np.nan), np.empty(len(t)), []
    for k, (tk, ak, sk) in enumerate(zip(t.tolist(), a.tolist(), sd.tolist())):
        if not (ak - ak == 0.0 and sk - sk == 0.0 and sk > 0.0):
            g_out[k] = r["up"]
            continue
        if r["t0"] is None:
            r["t0"] = r["next"] = r["zu"] = r["zd"] = tk
        if tk < r["next"]:
            g_out[k] = r["up"]
            continue
        r["next"] = tk + step_ns
        if r["base"] is None:
            if tk - r["t0"] < settle_ns:
                r["acc"][0] += ak
                r["acc"][1] += sk * sk
                r["acc"][2] += 1
                g_out[k] = r["up"]
                r["zu"] = r["zd"] = tk
                continue
            n = r["acc"][2]
            r["base"], r["bstd"] = r["acc"][0] / n, (r["acc"][1] / n / n) ** 0.5
        z = z_out[k] = (ak - r["base"]) / (sk * sk + r["bstd"] ** 2) ** 0.5
        r["up"] = max(0.0, r["up"] + d * z - 0.5 * d * d)
        if r["up"] == 0.0:
            r["zu"] = tk
        elif r["up"] >= test.height:
            new.append(("growth", tk, r["zu"], r["up"]))
            r["up"], r["zu"] = 0.0, tk
        if both:
            r["dn"] = max(0.0, r["dn"] - d * z - 0.5 * d * d)
            if r["dn"] == 0.0:
                r["zd"] = tk
            elif r["dn"] >= test.height:
                new.append(("decrease", tk, r["zd"], r["dn"]))
                r["dn"], r["zd"] = 0.0, tk
        g_out[k] = r["up"]
    return z_out, g_out, new


def test_the_tracked_test_judges_as_the_python_loop_bit_for_bit():
    rng = np.random.default_rng(2)
    alarms = 0
    for dec, settle, base, direction in [(0.01, 0.5, None, "up"), (0.05, 0.0, 1.0, "both"),
                                         (0.002, 1.0, None, "both"), (0.01, 0.2, 1.02, "up")]:
        proto = TrackedTest(TrackedSettings(50.0, 500.0, decorrelation_s=dec, settle_s=settle, baseline=base,
                                            direction=direction))
        for _ in range(25):
            test = copy.deepcopy(proto)
            test.ref = {"t0": None, "next": None, "zu": None, "zd": None, "base": base, "bstd": 0.0,
                        "acc": [0.0, 0.0, 0], "up": 0.0, "dn": 0.0}
            t, drift = 0, float(rng.choice([0.0, 0.2, -0.3]))
            for _ in range(int(rng.integers(1, 6))):
                K = int(rng.integers(0, 400))
                tt = t + np.cumsum(rng.integers(1, 3, K)) * 500_000
                t = int(tt[-1]) if K else t
                al = 1.0 + drift * (tt * 1e-9) + 0.01 * rng.standard_normal(K)
                sd = np.abs(0.01 * (1 + 0.1 * rng.standard_normal(K)))
                al[rng.random(K) < 0.05] = np.nan
                sd[rng.random(K) < 0.03] = 0.0
                sd[rng.random(K) < 0.02] = np.inf
                got, ref = test.run(tt, al, sd), tracked_reference(test, tt, al, sd)
                assert np.array_equal(got[0], ref[0], equal_nan=True) and np.array_equal(got[1], ref[1])
                assert [tuple(a) for a in got[2]] == ref[2]
                assert (test.g_up, test.g_dn, test.next_ns) == (test.ref["up"], test.ref["dn"], test.ref["next"])
                alarms += len(ref[2])
    assert alarms > 10                                     # the alarm paths ran


def test_the_sections_are_scipys_sosfilt_across_chunks():
    from rotor_twin.estimate._detect_kernels import sos_cascade
    from rotor_twin.estimate.iso20816 import acceleration_filter, velocity_filter
    rng = np.random.default_rng(3)
    for sos in (velocity_filter(2000.0, 10.0, 1000.0 * 0.9, 4), acceleration_filter(2000.0, 0.1, 10.0, 4)):
        x = rng.standard_normal((5000, 3)) * 1e-3
        zi0 = signal.sosfilt_zi(sos)[:, :, None] * x[0][None, None, :]
        ref, _ = signal.sosfilt(sos, x, axis=0, zi=zi0)
        zi, out, k = zi0.copy(), [], 0
        while k < len(x):
            n = int(rng.integers(1, 400))
            y = np.empty((len(x[k:k + n]), 3))
            sos_cascade(np.ascontiguousarray(sos), np.ascontiguousarray(x[k:k + n]), zi, y)
            out.append(y)
            k += n
        got = np.concatenate(out)
        assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
