"""The fatigue DLC set: the table file, occurrence (Rayleigh / Weibull hours against scipy's cdf),
lifetime weights, load spectra totals (time = run length, revolutions = integral of speed), the
start-up and shutdown sequences, and a tiny ``sweep --dlc`` end to end.  Tiny runs (seconds)."""
import json
import math
import re

import numpy as np
import pytest
from scipy import stats

from rotor_twin.cli import main
from rotor_twin.config import ConfigError, load_model
from rotor_twin.config.dlc import HOURS_PER_YEAR, load_dlc, parse_dlc
from rotor_twin.fatigue import count_cycles
from rotor_twin.resources import config_path
from rotor_twin.sweep import SweepSettings
from rotor_twin.sweep.cases import CaseRun, run_case
from rotor_twin.sweep.dlc import dlc_cases, dlc_lifetime, dlc_spectra, dlc_weights
from rotor_twin.sweep.lifetime import SECONDS_PER_YEAR
from rotor_twin.sweep.spectra import LoadSpectra, range_mean_counts

ROOT = config_path("turbine_10mw.yaml").parent
TINY = {
    "wind_distribution": {"kind": "weibull", "scale_m_s": 11.0, "shape": 2.2},
    "years": 20,
    "load_bins": {"force_n": 2000.0, "range_n": 2000.0, "mean_n": 2000.0},
    "cases": [
        {"name": "p", "group": "1.2", "kind": "production", "wind_speeds_m_s": [8, 22], "bin_edges_m_s": [3, 13, 25],
         "seeds": 2, "duration_s": 3, "lead_in_s": 1},
        {"name": "i", "group": "6.4", "kind": "idling", "wind_speeds_m_s": [28], "bin_edges_m_s": [25, 31],
         "duration_s": 2, "lead_in_s": 1},
        {"name": "s", "group": "3.1", "kind": "start-up", "wind_speeds_m_s": [10.7], "events_per_year": 50,
         "duration_s": 4},
        {"name": "d", "group": "4.1", "kind": "shutdown", "wind_speeds_m_s": [10.7], "events_per_year": [50],
         "duration_s": 4, "lead_in_s": 1, "stop_after_s": 1},
    ]}


@pytest.fixture(scope="module")
def spec():
    return load_model(config_path("turbine_10mw.yaml"))


@pytest.fixture(scope="module")
def tiny_runs(spec):
    dlc = parse_dlc(TINY, "tiny")
    settings = SweepSettings(spec=spec, dof=8, cache_dir="off")
    cases = dlc_cases(dlc, spec)
    return dlc, cases, [run_case(settings, *c) for c in cases]


def test_the_shipped_table_parses_and_its_hours_come_from_the_rayleigh_cdf():
    dlc = load_dlc(ROOT / "dlc_fatigue.yaml")
    assert [c.kind for c in dlc.cases] == ["production", "idling", "idling", "start-up", "shutdown"]
    prod = dlc.cases[0]
    sigma = 10.0 * math.sqrt(2.0 / math.pi)            # Rayleigh with V_ave = 10 m/s as scipy's scale
    ref = HOURS_PER_YEAR * np.diff(stats.rayleigh.cdf(prod.bin_edges_m_s, scale=sigma))
    np.testing.assert_allclose(dlc.hours_per_year(prod), ref, rtol=1e-12)
    total = sum(sum(dlc.hours_per_year(c)) for c in dlc.cases if not c.transient)
    assert total == pytest.approx(HOURS_PER_YEAR * stats.rayleigh.cdf(31.0, scale=sigma), rel=1e-12)


def test_weibull_hours_against_scipy():
    dlc = parse_dlc(TINY)
    ref = HOURS_PER_YEAR * np.diff(stats.weibull_min.cdf([3, 13, 25], 2.2, scale=11.0))
    np.testing.assert_allclose(dlc.hours_per_year(dlc.cases[0]), ref, rtol=1e-12)


@pytest.mark.parametrize("edit,key", [
    (lambda d: d["cases"][0].update(kind="parked"), "cases[0].kind"),
    (lambda d: d["cases"][0].update(bin_edges_m_s=[3, 13]), "cases[0].bin_edges_m_s"),
    (lambda d: d["cases"][0].update(bin_edges_m_s=[3, 7, 25]), "cases[0].bin_edges_m_s"),
    (lambda d: d["cases"][2].update(events_per_year=[1, 2]), "cases[2].events_per_year"),
    (lambda d: d["cases"][3].update(stop_after_s=9), "cases[3].stop_after_s"),
    (lambda d: d["cases"][1].update(name="p"), "cases"),
    (lambda d: d["wind_distribution"].update(kind="gumbel"), "wind_distribution.kind"),
])
def test_bad_tables_are_refused_naming_the_key(edit, key):
    data = json.loads(json.dumps(TINY))
    edit(data)
    with pytest.raises(ConfigError, match="^t: " + re.escape(key) + r"[:.\[ ]"):
        parse_dlc(data, "t")


def test_a_start_up_above_the_restart_wind_is_refused(spec):
    data = json.loads(json.dumps(TINY))
    data["cases"][2]["wind_speeds_m_s"] = [23.0]
    with pytest.raises(ConfigError, match=r"cases\[2\]\.wind_speeds_m_s: a start-up at 23 m/s is above the model's "
                                          r"restart wind; allowed \(0, 22\]"):
        dlc_cases(parse_dlc(data, "t"), spec)


def test_lifetime_weights_are_hours_over_run_length_and_events(tiny_runs):
    dlc, cases, results = tiny_runs
    weights, table = dlc_weights(dlc, results)
    h = dlc.hours_per_year(dlc.cases[0])
    assert weights[0] == weights[1] == pytest.approx(h[0] * 3600.0 * 20 / (3.0 * 2))
    assert weights[-2] == weights[-1] == 50 * 20                  # events a year x years, one run each
    life = dlc_lifetime(results, dlc, load_model(config_path("turbine_10mw.yaml")))
    b = life["bearings"][1]["fx"]
    s_total = sum(w * r["bearings"][1]["sum_fx_n_m"] for w, r in zip(weights, results))
    assert b["total"]["del_n"] == pytest.approx((s_total / (20 * SECONDS_PER_YEAR)) ** 0.25, rel=1e-12)
    assert sum(g["del_n"] ** 4 for g in b["groups"].values()) == pytest.approx(b["total"]["del_n"] ** 4, rel=1e-12)
    assert sum(g["share"] for g in b["groups"].values()) == pytest.approx(1.0)


def test_load_duration_totals_are_the_run_length_and_the_integral_of_speed():
    rng = np.random.default_rng(1)
    f = rng.normal(0.0, 3000.0, (5000, 2))
    om = np.abs(rng.normal(0.9, 0.1, 5000))
    dt = 1e-3
    s = LoadSpectra(2, 1000.0)
    for a in range(0, 5000, 1234):                      # fed in chunks: the same as at once
        s.feed(f[a:a + 1234], om[a:a + 1234], dt)
    d = s.as_dict()
    for c in range(2):
        assert sum(d[c]["time_s"]) == pytest.approx(5000 * dt, rel=1e-12)
        assert sum(d[c]["revs"]) == pytest.approx(om.sum() * dt / (2 * math.pi), rel=1e-12)
        k = np.floor(f[:, c] / 1000.0)
        j = d[c]["bin"].index(0)
        assert d[c]["time_s"][j] == pytest.approx(np.count_nonzero(k == 0) * dt)


def test_range_mean_counts_match_the_batch_count():
    x = np.array([0.0, 5000.0, -2500.0, 3500.0, -500.0, 4100.0, -3000.0, 1000.0])
    cyc = count_cycles(x)
    m = range_mean_counts(cyc, 1000.0, 1000.0)
    assert sum(m["cycles"]) == pytest.approx(cyc.counts.sum())
    for ri, mi, n in zip(m["range_bin"], m["mean_bin"], m["cycles"]):
        sel = (np.floor(cyc.ranges / 1000.0) == ri) & (np.floor(cyc.means / 1000.0) == mi)
        assert n == pytest.approx(cyc.counts[sel].sum())


def test_each_case_spectrum_covers_its_analysed_time_and_revolutions(tiny_runs):
    dlc, cases, results = tiny_runs
    for (_, _, _, run), r in zip(cases, results):
        for d in r["spectra"]["duration"]:
            assert sum(d["time_s"]) == pytest.approx(run.duration_s + 1e-3, rel=1e-9)   # n + 1 steps of 1 ms
        if run.kind != "idling":                         # parked: no load, no cycles
            assert all(sum(m["cycles"]) > 0 for m in r["spectra"]["range_mean"])
    sp = dlc_spectra(results, dlc)
    weights, _ = dlc_weights(dlc, results)
    hours = sum(w * (run.duration_s + 1e-3) / 3600.0 for w, (_, _, _, run) in zip(weights, cases))
    assert sum(sp["duration"]["total"][2]["hours"]) == pytest.approx(hours, rel=1e-9)
    assert set(sp["duration"]) == {"total", "1.2", "6.4", "3.1", "4.1"}


def test_start_up_leaves_parked_and_shutdown_stops_on_command(spec):
    settings = SweepSettings(spec=spec, dof=8, cache_dir="off")
    up = run_case(settings, 10.7, 1, None, CaseRun("start-up", 0.0, 40.0))
    assert up["restarts"] == 1 and up["stopped_fraction"] == 0.0 and up["max_speed_rpm"] > 3.0   # starts at t = 0
    down = run_case(settings, 10.7, 1, None, CaseRun("shutdown", 10.0, 30.0, stop_after_s=2.0))
    assert down["restarts"] == 0 and down["stopped_fraction"] == pytest.approx(28.0 / 30.0, abs=2e-3)
    idle = run_case(settings, 28.0, 1, None, CaseRun("idling", 1.0, 5.0))
    assert idle["stopped_fraction"] == 1.0 and idle["max_speed_rpm"] == 0.0


def test_cli_dlc_end_to_end(tmp_path, capsys):
    import pyarrow.parquet as pq
    import yaml
    table = tmp_path / "dlc.yaml"
    table.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "o"
    code = main(["sweep", str(config_path("turbine_10mw.yaml")), "--dlc", str(table), "--dof", "8", "--workers", "0",
                 "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "7 runs of 4 DLC cases" in text and "DLC 4.1" in text
    life = pq.read_table(out / "lifetime.parquet").to_pylist()
    assert {r["scope"] for r in life} == {"1.2", "6.4", "3.1", "4.1", "total"}
    ld = pq.read_table(out / "load_duration.parquet").to_pylist()
    rm = pq.read_table(out / "range_mean.parquet").to_pylist()
    assert ld and rm and {"hours", "revolutions", "mean_speed_rpm"} <= set(ld[0])
    cases = pq.read_table(out / "cases.parquet").to_pylist()
    assert [c["kind"] for c in cases] == ["production"] * 4 + ["idling", "start-up", "shutdown"]
    for png in ("load_duration.png", "range_mean.png", "del_by_group.png"):
        assert (out / png).stat().st_size > 10_000
