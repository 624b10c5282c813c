"""ISO 8608 roads: spec, synthesis (reproducible, PSD), lookup, CSV loading."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate, signal

from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.core.road import (N0, ROAD_ALIASES, ROAD_CLASSES, FlatRoad, RoadRangeError, RoadSpec,
                                     SampledRoad, axle_positions, load_csv, psd_check, road_class,
                                     road_for_run, road_spec, synthesize)


def test_classes_and_aliases():
    assert ROAD_CLASSES["A"] == pytest.approx(16e-6)
    for a, b in zip("ABCDEFG", "BCDEFGH"):
        assert ROAD_CLASSES[b] == pytest.approx(4 * ROAD_CLASSES[a])
    assert ROAD_ALIASES == {"smooth": "A", "medium": "B", "rough": "C"}
    assert road_spec("medium").gd_n0 == ROAD_CLASSES["B"]
    assert road_spec("c").gd_n0 == ROAD_CLASSES["C"]
    assert road_spec("H").gd_n0 == pytest.approx(16e-6 * 4 ** 7)


def test_unknown_road_names_allowed_values():
    with pytest.raises(ParameterError, match="allowed: smooth, medium, rough, A"):
        road_spec("bumpy")
    with pytest.raises(ParameterError, match="allowed: smooth, medium, rough, A"):
        road_class("bumpy")


def test_road_class_of_names():
    assert [road_class(n) for n in ("smooth", "Medium", "rough", "b", "H")] == ["A", "B", "C", "B", "H"]


@pytest.mark.parametrize("kw", [dict(gd_n0=-1e-6), dict(gd_n0=float("nan")), dict(gd_n0=1e-6, waviness=0),
                                dict(gd_n0=1e-6, n_min=3.0, n_max=2.0), dict(gd_n0=1e-6, n_max=float("inf"))])
def test_spec_validation(kw):
    with pytest.raises(ParameterError):
        RoadSpec(**kw)


@pytest.mark.parametrize("w", [1.0, 2.0, 2.5])
def test_variance_closed_form_against_quadrature(w):
    spec = RoadSpec(64e-6, waviness=w)
    ref = integrate.quad(lambda n: spec.gd_n0 * (n / N0) ** -w, spec.n_min, spec.n_max, epsrel=1e-12)[0]
    assert spec.variance() == pytest.approx(ref, rel=1e-10)
    assert spec.variance(0.0, 1.0) + spec.variance(1.0, 10.0) == pytest.approx(spec.variance(), rel=1e-12)


def test_same_seed_same_road_bit_for_bit_and_other_seed_differs():
    spec = road_spec("rough")
    a = synthesize(spec, 500.0, 0.05, seed=7)
    b = synthesize(spec, 500.0, 0.05, seed=7)
    c = synthesize(spec, 500.0, 0.05, seed=8)
    assert a.elevation.tobytes() == b.elevation.tobytes()
    assert not np.array_equal(a.elevation, c.elevation)
    assert a.end_distance >= 500.0 and a.seed == 7


def test_synthesized_variance_and_octave_psd_match_target():
    spec = road_spec("medium")
    road = synthesize(spec, 3000.0, 0.05, seed=1)
    assert float(np.var(road.elevation)) == pytest.approx(spec.variance(), rel=1e-9)
    chk = psd_check(road, spec)
    assert chk.variance_measured == pytest.approx(chk.variance_target, rel=1e-9)
    # Interior octaves hold their exact share; the edge octaves may move half a bin.
    assert np.all(np.abs(chk.ratio[1:-1] - 1) < 0.02)
    assert chk.max_db_error < 0.2


def test_psd_check_flags_a_wrong_spec():
    road = synthesize(road_spec("A"), 2000.0, 0.05, seed=3)
    chk = psd_check(road, road_spec("B"))
    assert np.allclose(chk.ratio[1:-1], 0.25, rtol=0.03)
    assert chk.max_db_error > 5.0


def test_welch_estimate_of_synthesized_road_matches_gd():
    # An independent estimator (Welch, Hann window) at a few frequencies inside the band.
    spec = road_spec("B")
    road = synthesize(spec, 20000.0, 0.05, seed=11)
    f, pxx = signal.welch(road.elevation, fs=1 / road.spacing, nperseg=8192)
    for n in (0.05, 0.1, 0.3, 1.0):
        i = int(np.argmin(abs(f - n)))
        band = slice(i - 3, i + 4)
        assert np.mean(pxx[band] * f[band] ** 2) / (spec.gd_n0 * N0 ** 2) == pytest.approx(1.0, rel=0.15)


def test_periodic_synthesis():
    spec = road_spec("A")
    road = synthesize(spec, 300.0, 0.05, seed=2, period_m=123.4)
    n = int(round(123.4 / road.spacing))
    assert n * road.spacing == pytest.approx(123.4, rel=1e-12)
    assert road.spacing <= 0.05
    assert np.array_equal(road.elevation[n:2 * n], road.elevation[:n])
    assert road.end_distance >= 300.0


def test_height_is_linear_interpolation_and_slope():
    road = SampledRoad(10.0, 0.5, np.array([0.0, 1.0, 3.0, 2.0]))
    assert road.end_distance == 11.5
    assert np.allclose(road.height([10.0, 10.25, 10.5, 11.25, 11.5]), [0, 0.5, 1.0, 2.5, 2.0])
    assert road.height_slope(10.75) == pytest.approx((2.0, 4.0))
    assert road.height_slope(11.5) == pytest.approx((2.0, -2.0))  # end: the left segment
    assert road.covers(10.0, 11.5) and not road.covers(9.99, 11) and not road.covers(10, 11.6)
    with pytest.raises(RoadRangeError, match="outside the covered range"):
        road.height_slope(12.0)
    with pytest.raises(RoadRangeError):
        road.height(np.array([10.0, 9.0]))


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 99.9), st.integers(0, 5))
def test_scalar_and_vector_paths_agree(x, seed):
    road = synthesize(road_spec("C"), 100.0, 0.05, seed=seed)
    z, _ = road.height_slope(x)
    grid = road.start_distance + road.spacing * np.arange(road.elevation.size)
    assert z == pytest.approx(float(np.interp(x, grid, road.elevation)), abs=1e-15)
    assert z == pytest.approx(float(road.height(x)), abs=1e-15)


def test_road_is_immutable():
    road = synthesize(road_spec("A"), 10.0)
    with pytest.raises(ValueError):
        road.elevation[0] = 1.0


def test_flat_road_protocol():
    flat = FlatRoad()
    assert flat.height_slope(123.0) == (0.0, 0.0)
    assert np.array_equal(flat.height([1.0, 2.0]), [0.0, 0.0])
    assert flat.covers(-1e9, 1e9)


def test_position_convention_helpers():
    xf, xr = axle_positions(np.array([0.0, 10.0]), 5.5)
    assert np.allclose(xf, [5.5, 15.5]) and np.allclose(xr, [0.0, 10.0])
    road = road_for_run("medium", 100.0, 5.5)
    assert road.covers(0.0, 105.5)


def test_load_csv_resamples_and_errors(tmp_path):
    good = tmp_path / "road.csv"
    good.write_text("distance,elevation\n0,0\n1,0.01\n3,0.03\n4,0.02\n")
    road = load_csv(str(good), spacing_m=0.5)
    assert road.spacing == 0.5 and road.end_distance == 4.0
    assert road.height(2.0) == pytest.approx(0.02)
    assert load_csv(str(good)).spacing == 1.0  # median spacing
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n2,1\n1,2\n")
    with pytest.raises(ParameterError, match="strictly increasing"):
        load_csv(str(bad))
    bad.write_text("0,0\n1,x\n")
    with pytest.raises(ParameterError, match="line 2"):
        load_csv(str(bad))
    bad.write_text("0\n")
    with pytest.raises(ParameterError, match="2 columns"):
        load_csv(str(bad))
    with pytest.raises(ParameterError, match="cannot read"):
        load_csv(str(tmp_path / "missing.csv"))


def test_synthesize_rejects_bad_arguments():
    spec = road_spec("A")
    for kw in (dict(length_m=-1), dict(length_m=10, spacing_m=0.5), dict(length_m=10, seed=-1),
               dict(length_m=math.nan)):
        with pytest.raises(ParameterError):
            synthesize(spec, **kw)
