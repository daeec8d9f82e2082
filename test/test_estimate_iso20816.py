"""ISO 20816-21-style band RMS: sines of known amplitude against closed forms, edges, zones, streaming.

Source: a sine A sin(2 pi f t) has RMS acceleration A / sqrt(2) and RMS velocity A / (2 pi f sqrt(2));
the band-pass is the bilinear image of the analog Butterworth band-pass, whose gain is the closed form
1 / sqrt(1 + ((W^2 - W_lo W_hi) / (W (W_hi - W_lo)))^(2N)) at the prewarped W = tan(pi f / fs)
(Oppenheim and Schafer, Discrete-Time Signal Processing, section 7.1), -3 dB at the edges; the
trapezoidal integrator's gain is (T/2) cot(pi f T).
"""
import math

import numpy as np
import pytest

from rotor_twin.estimate.iso20816 import STALE, BandRms, BandRmsSettings, ZoneLimits, zone_of


def butter_bp_gain(f, lo, hi, fs, order=4):
    w, wl, wh = (math.tan(math.pi * x / fs) for x in (f, lo, hi))
    if hi >= fs / 2:                                # high-pass only
        return 1.0 / math.sqrt(1.0 + (wl / w) ** (2 * order))
    return 1.0 / math.sqrt(1.0 + ((w * w - wl * wh) / (w * (wh - wl))) ** (2 * order))


def sine_rms(f, fs, amp=1.0, seconds=60.0, window_s=20.0, bands=None):
    kw = {} if bands is None else bands
    t = np.arange(int(seconds * fs)) / fs
    x = amp * np.sin(2 * math.pi * f * t + 0.3) + 9.81           # a DC offset (gravity) must not show
    b = BandRms(BandRmsSettings(fs, window_s=window_s, block_s=1.0, **kw), ["s"])
    for chunk in np.array_split(x[:, None], 7):
        b.update(0, chunk)
    return b.rms("velocity")[0], b.rms("acceleration")[0]


@pytest.mark.parametrize("f", [30.0, 100.0, 300.0])
def test_a_sine_inside_the_velocity_band_gives_a_over_2_pi_f_sqrt2(f):
    fs, amp = 10000.0, 0.2
    v, a = sine_rms(f, fs, amp)
    ideal = amp / (2 * math.pi * f * math.sqrt(2))
    warp = (math.pi * f / fs) / math.tan(math.pi * f / fs)       # the trapezoidal integrator's reading
    assert v == pytest.approx(ideal, rel=1e-2)                    # in-band, below fs / 18: the ideal within 1 %
    assert v == pytest.approx(ideal * warp * butter_bp_gain(f, 10, 1000, fs), rel=2e-4)


@pytest.mark.parametrize("f", [2.0, 5.0, 10.0, 1000.0, 2000.0])
def test_the_velocity_band_edges_and_outside_follow_the_butterworth_closed_form(f):
    fs, amp = 10000.0, 0.2
    v, _ = sine_rms(f, fs, amp)
    expect = amp / (2 * math.pi * f * math.sqrt(2)) * (math.pi * f / fs) / math.tan(math.pi * f / fs)
    expect *= butter_bp_gain(f, 10, 1000, fs)
    assert v == pytest.approx(expect, rel=2e-3)
    if f in (10.0, 1000.0):                                       # -3 dB at the edges by design
        assert butter_bp_gain(f, 10, 1000, fs) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


def test_at_two_kilohertz_the_upper_edge_is_the_sensors_and_the_band_still_starts_at_10_hz():
    fs = 2000.0
    v, _ = sine_rms(29.0, fs, 0.004)                              # the 200x pole passing at 8.6 rpm
    ideal = 0.004 / (2 * math.pi * 29.0 * math.sqrt(2))
    assert v == pytest.approx(ideal, rel=1e-2)
    v, _ = sine_rms(10.0, fs, 0.004)
    assert v == pytest.approx(0.004 / (2 * math.pi * 10 * math.sqrt(2)) / math.sqrt(2), rel=1e-2)


@pytest.mark.parametrize("f, gain", [(1.0, None), (0.1, 0.5 ** 0.5), (10.0, 0.5 ** 0.5), (0.02, None), (50.0, None)])
def test_the_acceleration_band(f, gain):
    fs, amp = 1000.0, 0.05
    _, a = sine_rms(f, fs, amp, seconds=600.0, window_s=200.0)
    g = butter_bp_gain(f, 0.1, 10.0, fs)
    if gain is not None:
        assert g == pytest.approx(gain, rel=1e-12)
    if f == 1.0:
        assert a == pytest.approx(amp / math.sqrt(2), rel=1e-3)
    assert a == pytest.approx(amp / math.sqrt(2) * g, rel=5e-3, abs=1e-7)


def test_zones_levels_and_the_stale_window():
    lim = ZoneLimits(1e-3, 2e-3, 4e-3)
    assert [zone_of(x, lim) for x in (0.5e-3, 1e-3, 3e-3, 4e-3)] == ["A", "B", "C", "D"]
    fs, f = 2000.0, 29.0
    s = BandRmsSettings(fs, window_s=10.0, velocity_zones=lim)
    b = BandRms(s, ["b2.ax", "b3.ax"])
    t = np.arange(int(20 * fs)) / fs
    amps = np.array([2 * math.pi * f * math.sqrt(2) * 3e-3, 2 * math.pi * f * math.sqrt(2) * 5e-3])  # 3, 5 mm/s
    x = np.sin(2 * math.pi * f * t)[:, None] * amps
    b.update(0, x[:2000])
    assert [st.level for st in b.status()] == [STALE, STALE]
    b.update(0, x[2000:])
    st = b.status()
    assert [s.level for s in st] == [1, 2] and [s.values["velocity_zone"] for s in st] == ["C", "D"]
    assert "zone D" in st[1].message


def test_streaming_in_chunks_equals_one_batch():
    fs = 2000.0
    rng = np.random.default_rng(4)
    x = rng.standard_normal((30000, 2)) * 1e-3
    s = BandRmsSettings(fs, window_s=5.0, block_s=0.5)
    one, many = BandRms(s, ["a", "b"]), BandRms(s, ["a", "b"])
    one.update(0, x)
    for c in np.array_split(x, 97):
        many.update(0, c)
    for q in ("velocity", "acceleration"):
        assert np.array_equal(one.rms(q), many.rms(q))


@pytest.mark.parametrize("kw, key", [({"sample_rate_hz": 0.0}, "sample_rate_hz"), ({"block_s": 700.0}, "block_s"),
                                     ({"velocity_band_hz": (20.0, 10.0)}, "velocity_band_hz"),
                                     ({"acceleration_band_hz": 5}, "acceleration_band_hz"), ({"order": 0}, "order"),
                                     ({"velocity_zones": (1, 2, 3)}, "velocity_zones")])
def test_bad_settings_name_their_key(kw, key):
    with pytest.raises(ValueError, match=f"^{key}: "):
        BandRmsSettings(**({"sample_rate_hz": 2000.0} | kw))
    with pytest.raises(ValueError, match="^bc, cd: "):
        ZoneLimits(2.0, 1.0, 3.0)
