"""The random-road study: cases, normalization (NCA/NCD/NCST), both methods, the PM sweep."""

import numpy as np
import pytest

from pitch_sim_pkg.core.measures import pitch_margin
from pitch_sim_pkg.core.params import ParameterError, vehicle
from pitch_sim_pkg.core.road import PAPER_ROADS, road_spec, synthesize
from pitch_sim_pkg.core.study import (DEFAULT_SEED, RIDE_KEYS, SPEEDS_KMH, case_indices,
                                      normalized_cumulative, paper_cases, pm_sweep, ride_rows,
                                      run_tables, study_road_params, study_roads, tables_rows)


def test_paper_cases_count_and_order():
    cases = paper_cases()
    assert len(cases) == 225
    assert (cases[0][0].config, cases[0][0].tuning, cases[0][1], cases[0][2]) == ("I", "S1", "smooth", 30.0)
    assert (cases[-1][0].config, cases[-1][0].tuning, cases[-1][1], cases[-1][2]) == ("III", "S5", "rough", 110.0)
    with pytest.raises(ParameterError, match="speed"):
        paper_cases(speeds_kmh=[-5])
    with pytest.raises(ParameterError, match="unknown road"):
        paper_cases(roads=["gravel"])


def test_normalization_by_hand():
    rows = []
    for t, scale in (("S1", 1.0), ("S2", 2.0)):
        for v in (30.0, 50.0):
            rows.append({"config": "I", "tuning": t, "road": "smooth", "speed_kmh": v,
                         "rms_vertical": scale * v, "rms_pitch_accel": 1.0, "dlc_front": 0.1 * scale,
                         "dlc_rear": 0.1, "travel_front": 1.0, "travel_rear": 3.0 * scale})
    n = {r["tuning"]: r for r in normalized_cumulative(rows)}
    assert n["S1"]["nca_vertical"] == 1.0
    assert n["S2"]["nca_vertical"] == pytest.approx(2.0)
    assert n["S2"]["nca_pitch"] == pytest.approx(1.0)
    assert n["S2"]["ncd"] == pytest.approx(0.6 / 0.4)
    assert n["S2"]["ncst"] == pytest.approx(14.0 / 8.0)
    with pytest.raises(ParameterError, match="S1"):
        normalized_cumulative([r for r in rows if r["tuning"] == "S2"])


def test_frequency_tables_have_the_keys_and_s1_is_one():
    rows, tables = run_tables("freq")
    assert len(rows) == 225 and len(tables) == 15
    for k in ("config", "tuning", "road", "speed_kmh", *RIDE_KEYS):
        assert k in rows[0]
    for t in tables:
        for k in ("config", "tuning", "nca_vertical", "nca_pitch", "ncd", "ncst", "paper_nca_pitch"):
            assert k in t
        if t["tuning"] == "S1":
            assert (t["nca_vertical"], t["nca_pitch"], t["ncd"], t["ncst"]) == (1.0, 1.0, 1.0, 1.0)
    # A trend the paper reports for every configuration: positive PM lowers the pitch NCA.
    for t in tables:
        if t["pm"] > 0.05:
            assert t["nca_pitch"] < 1.0, t


def test_time_method_agrees_with_frequency_method():
    cases = paper_cases(configs=["I"], tunings=["S1", "S3"], roads=["medium"], speeds_kmh=[50, 90])
    f = ride_rows(cases, "freq")
    t = ride_rows(cases, "time", record_s=30.0, warmup_s=5.0)
    for a, b in zip(f, t):
        for k in RIDE_KEYS:
            assert b[k] == pytest.approx(a[k], rel=0.03), k
    with pytest.raises(ParameterError, match="method"):
        ride_rows(cases, "magic")


def test_tables_from_a_subset_report_paper_values():
    rows = ride_rows(paper_cases(configs=["II"], speeds_kmh=[70]), "freq")
    tab = tables_rows(rows)
    s2 = next(r for r in tab if r["tuning"] == "S2")
    assert s2["paper_nca_vertical"] == 1.072 and s2["pm"] == pytest.approx(0.144, abs=5e-4)


def test_pm_sweep_interior_and_consistent_with_tunings():
    base = vehicle("I", "S1")
    sw = pm_sweep(base, 9)
    pms = np.array([r["pm"] for r in sw])
    assert pms.min() > -(1 + base.D) / 2 and pms.max() < (1 - base.D) / 2
    assert np.all(np.diff(pms) > 0)
    for r in sw:
        assert r["ksf"] + r["ksr"] == pytest.approx(base.kb)
        assert pitch_margin(r["ksf"], r["ksr"], base.D) == pytest.approx(r["pm"], abs=1e-12)
        assert r["psr"] == pytest.approx(1 - (2 * r["pm"] + base.D) ** 2, abs=1e-12)
    # The sweep at a paper tuning's PM reproduces that tuning's NCA (same physics, other path).
    one = pm_sweep(base, 1, roads=["medium"], speeds_kmh=[70])  # the midpoint of the PM range
    mid = one[0]["pm"]
    from pitch_sim_pkg.core.measures import spring_rates_for_pm
    ksf, ksr = spring_rates_for_pm(base.kb, base.D, mid)
    p = base.replace(ksf=float(ksf), ksr=float(ksr), tuning="X")
    rows = ride_rows([(vehicle("I", "S1"), "medium", 70.0), (p, "medium", 70.0)])
    rows[1]["config"] = "I"
    n = {r["tuning"]: r for r in normalized_cumulative(rows)}
    assert one[0]["nca_pitch"] == pytest.approx(n["X"]["nca_pitch"], rel=1e-12)
    with pytest.raises(ParameterError):
        pm_sweep(base, 0)


def test_study_road_params_are_what_study_roads_synthesizes():
    fs, record, warm = 6.0, 10.0, 2.0
    roads = study_roads(PAPER_ROADS, SPEEDS_KMH, fs, record, warm, seed=11)
    for ri, r in enumerate(PAPER_ROADS):
        for si, v in enumerate(SPEEDS_KMH):
            c = study_road_params(r, v, fs, record, warm, seed=11)
            assert c.seed == 11 + 100 * ri + si  # the paper's order: the full study unchanged
            assert (c.period_m, c.spacing_m, c.duration_s) == (v / 3.6 * record, 0.01, record + warm)
            want = synthesize(road_spec(r), c.length_m, c.spacing_m, c.seed, 0.0, period_m=c.period_m)
            got = roads[(r, v)]
            assert got.spacing == want.spacing and np.array_equal(got.elevation, want.elevation)
            assert got.covers(0.0, fs + v / 3.6 * (record + warm))


def test_a_case_drives_the_same_road_alone_as_in_the_whole_study():
    alone = study_roads(["rough"], [90.0], 5.5, 4.0, 1.0)[("rough", 90.0)]
    full = study_roads(PAPER_ROADS, SPEEDS_KMH, 5.5, 4.0, 1.0)[("rough", 90.0)]
    assert alone.seed == full.seed == DEFAULT_SEED + 203
    assert np.array_equal(alone.elevation, full.elevation)
    assert study_road_params("C", 90.0, 5.5).seed == study_road_params("rough", 90.0, 5.5).seed
    assert case_indices("medium", 60.0) == (1, 65)  # another speed: past the study's 5
    cases = paper_cases(configs=["I"], tunings=["S2"], roads=["smooth", "rough"], speeds_kmh=[50, 90])
    rows = ride_rows(cases, "time", record_s=2.0, warmup_s=1.0)
    (one,) = ride_rows([cases[-1]], "time", record_s=2.0, warmup_s=1.0)
    for k in RIDE_KEYS:
        assert one[k] == pytest.approx(rows[-1][k], rel=1e-12), k


@pytest.mark.parametrize("kw, match", [(dict(record_s=0.0), "record_s"), (dict(warmup_s=-1.0), "warmup_s"),
                                       (dict(record_s=float("nan")), "record_s"), (dict(seed=-1), "seed"),
                                       (dict(road="gravel"), "unknown road"), (dict(speed_kmh=0.0), "speed")])
def test_study_road_params_reject_bad_values(kw, match):
    args = dict(road="medium", speed_kmh=70.0, front_start=5.5)
    args.update(kw)
    with pytest.raises(ParameterError, match=match):
        study_road_params(**args)
