"""The fault detector: one budget over both tests, and the attribution rule that names the cause.

Synthetic streams, drawn from the hypotheses the tests are built on: a healthy NIS is chi-square with m
dof (Bar-Shalom et al. 2001, section 5.4); an identified amplitude factor is its value plus Gaussian
noise of the reported std.  The faults are shaped as the 10 MW shaft shows them in turbulence
(tools/bench/fault_detection.py, docs/validation.md): an excitation step moves the amplitude and
spikes the NIS for about a second; a bearing change leaves the NIS raised for good.
"""
import numpy as np
import pytest

from rotor_twin.estimate.detect import DetectorSettings, FaultDetector
from rotor_twin.estimate.thresholds import AlarmLog

M, RATE, AMP_RATE = 4, 200.0, 20.0
STD = 0.002
FAST = dict(settle_s=20.0, amplitude_settle_s=30.0, decorrelation_s=1.0, start_s=2.0, attribution_s=5.0)


def streams(seconds, rng, nis_scale=None, alpha=None):
    """(t_ns, nis, amplitude stamps, alpha, std) with optional per-sample NIS scale and true alpha (callables of t)."""
    n, j = int(seconds * RATE), int(seconds * AMP_RATE)
    t = np.arange(n) / RATE
    ta = np.arange(j) / AMP_RATE
    nis = rng.chisquare(M, n) * (1.0 if nis_scale is None else nis_scale(t))
    a = (1.0 if alpha is None else alpha(ta)) + STD * rng.standard_normal(j)
    return (np.round(t * 1e9).astype(np.int64), nis, np.round(ta * 1e9).astype(np.int64), a, np.full(j, STD))


def run(settings, data, chunks=1):
    det = FaultDetector(settings, M, RATE)
    t, x, ta, a, s = data
    for c in range(chunks):
        i0, i1 = len(t) * c // chunks, len(t) * (c + 1) // chunks
        j0, j1 = len(ta) * c // chunks, len(ta) * (c + 1) // chunks
        det.run(t[i0:i1], x[i0:i1], ta[j0:j1], a[j0:j1], s[j0:j1])
    det.flush()
    return det


def test_one_budget_is_split_between_the_residual_and_each_source():
    s = DetectorSettings(alarms_per_day=2.0, warn_per_day=8.0, residual_share=0.25)
    r, t = s.residual(M, RATE), s.tracked(2)
    assert (r.alarms_per_day, r.warn_per_day) == (0.5, 2.0)
    assert (t.alarms_per_day, t.warn_per_day) == (0.75, 3.0)
    det = FaultDetector(s, M, RATE, sources=("a", "b"))
    assert [x.name for x in det.tracked] == ["a", "b"] and det.tracked[0].settings == t


def test_an_excitation_step_that_spikes_the_nis_is_named_the_excitation():
    step = 60.0
    data = streams(100.0, np.random.default_rng(1),
                   nis_scale=lambda t: np.where((t >= step) & (t < step + 1), 30.0, 1.0),
                   alpha=lambda t: np.where(t >= step, 1.2, 1.0))
    det = run(DetectorSettings(**FAST), data)
    assert det.alarms, det.status().message
    assert {a.cause for a in det.alarms} == {"excitation"}
    assert {a.test for a in det.alarms} == {"residual", "amplitude"}   # the spike tripped the residual too
    first = min(det.alarms, key=lambda a: a.t_ns)
    assert step <= first.t_ns * 1e-9 < step + 2.0
    assert det.status().level == 2 and "excitation change" in det.status().message


@pytest.mark.parametrize("persists", [True, False])
def test_a_nis_rise_without_an_amplitude_change_is_a_model_change(persists):
    step = 60.0
    data = streams(100.0, np.random.default_rng(2),
                   nis_scale=lambda t: np.where(t >= step, 1.3, 1.0) if persists else
                   np.where((t >= step) & (t < step + 1), 30.0, 1.0))
    det = run(DetectorSettings(**FAST), data)
    assert det.alarms and {a.cause for a in det.alarms} == {"model"}
    a = det.alarms[0]
    assert step <= a.t_ns * 1e-9 < step + 12.0
    assert a.named_ns - a.t_ns == pytest.approx(FAST["attribution_s"] * 1e9)      # it waited for a claim
    assert "model change" in det.status().message


def test_a_model_change_that_also_moves_the_amplitude_is_named_again_after_the_restart():
    step = 60.0
    data = streams(120.0, np.random.default_rng(3), nis_scale=lambda t: np.where(t >= step, 1.3, 1.0),
                   alpha=lambda t: np.where(t >= step, 1.05, 1.0))
    det = run(DetectorSettings(**FAST), data)
    causes = [a.cause for a in sorted(det.alarms, key=lambda a: a.named_ns)]
    assert causes[0] == "excitation" and "model" in causes
    first_model = min(a.t_ns for a in det.alarms if a.cause == "model") * 1e-9
    amp = min(a.t_ns for a in det.alarms if a.test == "amplitude") * 1e-9
    assert first_model >= amp + FAST["attribution_s"]       # judged afresh after the interval


def test_healthy_streams_raise_nothing_and_the_tails_stay_below_one():
    det = run(DetectorSettings(**FAST), streams(600.0, np.random.default_rng(4)))
    assert det.alarms == [] and det.status().level == 0
    assert all(0.0 < v < 1.0 for v in det.tails.values()), det.tails
    assert det.baselines["nis_mean"] == pytest.approx(M, rel=0.02)


def test_chunks_give_the_batch_result_and_the_start_is_not_learned():
    step = 60.0
    data = streams(100.0, np.random.default_rng(5), nis_scale=lambda t: np.where(t >= step, 1.3, 1.0))
    data[3][:int(FAST["start_s"] * AMP_RATE)] = 0.2          # the filter's initial guess before it locks on
    one, many = run(DetectorSettings(**FAST), data), run(DetectorSettings(**FAST), data, chunks=7)
    assert one.alarms == many.alarms and one.tails == many.tails
    assert one.baselines["excitation.amplitude_factor"] == pytest.approx(1.0, abs=0.002)


def test_a_lasting_fault_is_one_episode_and_the_log_stays_bounded():
    """A NIS raised x2 for 20 min alarms again after every restart: one episode per kind counts them all."""
    step = 60.0
    data = streams(1260.0, np.random.default_rng(6), nis_scale=lambda t: np.where(t >= step, 2.0, 1.0))
    det = run(DetectorSettings(**FAST), data, chunks=3)
    assert det.alarm_count > 100                                   # the residual test alarms again and again
    assert len(det.alarms) == det.alarms.count == 2 and {a.kind for a in det.alarms} == {"cusum", "window"}
    assert {a.cause for a in det.alarms} == {"model"} and sum(a.count for a in det.alarms) == det.alarm_count
    for ep in det.alarms:
        assert step <= ep.t_ns * 1e-9 < step + 12.0 and ep.last_ns * 1e-9 > 1200.0
    assert det.residual.alarms.count == det.alarm_count and len(det.residual.alarms) <= 2 * det.alarms.keep
    st = det.status()
    assert st.level == 2 and st.values["alarms"] == str(det.alarm_count) and st.values["episodes"] == "2"
    apart = run(DetectorSettings(**FAST, merge_s=0.0), data)       # no merging: one episode an alarm, bounded
    assert apart.alarm_count == det.alarm_count and apart.alarms.count == det.alarm_count
    assert len(apart.alarms) == 2 * apart.alarms.keep and apart.alarms.dropped == det.alarm_count - len(apart.alarms)
    assert apart.alarms[0] == det.alarms[0]._replace(count=1, last_ns=det.alarms[0].t_ns, value=apart.alarms[0].value)
    assert all(a.count == 1 for a in apart.alarms)


def test_the_alarm_log_keeps_the_first_and_the_latest():
    log = AlarmLog(keep=3)
    assert log == [] and not log and log.last is None
    log.extend(range(10))
    assert list(log) == [0, 1, 2, 7, 8, 9] and log.count == 10 and log.dropped == 4 and log.last == 9
    assert log != list(range(10)) and log[3] == 7
    log.merge(-8, key=lambda a: a % 2, extend=lambda e, a: -e)       # into the latest even one, 8
    assert list(log) == [0, 1, 2, 7, -8, 9] and log.count == 10
    log.merge(11, key=lambda a: a % 2, extend=lambda e, a: None)     # not the same episode: appended
    assert list(log) == [0, 1, 2, -8, 9, 11] and log.count == 11
    with pytest.raises(ValueError, match="^keep: "):
        AlarmLog(keep=0)


@pytest.mark.parametrize("kw, key", [({"alarms_per_day": 0.0}, "alarms_per_day"),
                                     ({"residual_share": 1.0}, "residual_share"),
                                     ({"attribution_s": 0.0}, "attribution_s"), ({"start_s": -1.0}, "start_s"),
                                     ({"direction": "down"}, "direction"), ({"window_s": 0.0}, "window_s"),
                                     ({"baseline_shape": (1.0,)}, "baseline_shape"), ({"merge_s": -1.0}, "merge_s")])
def test_bad_settings_name_their_key(kw, key):
    with pytest.raises(ValueError, match=f"^{key}: "):
        DetectorSettings(**kw)
