"""core/explore.py: design space, sampling, load cases, uncertainty, the Pareto front and the
recommendation, against closed forms and definitions."""

import math
import os

import numpy as np
import pytest

from pitch_sim_pkg.core import explore as ex
from pitch_sim_pkg.core import study
from pitch_sim_pkg.core.measures import pitch_margin, pm_bounds
from pitch_sim_pkg.core.params import ParameterError, vehicle

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "config", "explore_example.yaml")
V = vehicle("I", "S1")


def _dominates(a, b) -> bool:
    return bool(np.all(a <= b) and np.any(a < b))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pareto_front_is_exact(seed):
    rng = np.random.default_rng(seed)
    F = np.round(rng.random((300, 3)), 1)  # coarse grid: many ties and duplicates
    front = set(ex.pareto_front(F).tolist())
    assert front
    for i in front:
        assert not any(_dominates(F[j], F[i]) for j in range(len(F)))
    for i in set(range(len(F))) - front:
        assert any(_dominates(F[j], F[i]) for j in front)


def test_recommend_knee_and_weights():
    F = np.array([[0.0, 1.0], [0.45, 0.4], [1.0, 0.0]])
    assert ex.recommend(F) == 1
    assert ex.recommend(F, [1.0, 0.0]) == 0
    assert ex.recommend(F, [0.0, 1.0]) == 2


def test_sobol_points_seeded_and_inside_ranges():
    space = ex.design_space({"ksf": [1e5, 4e5], "ksr": [5e5, 7e5], "damping_ratio_front": [0.1, 0.3]}, V)
    a, b, c = (space.points(32, s, V) for s in (4, 4, 5))
    assert a == b and a != c
    ksf = np.array([p.ksf for p in a])
    assert np.all((ksf >= 1e5) & (ksf <= 4e5)) and np.ptp(ksf) > 2e5
    assert all(0.1 <= p.zeta_front <= 0.3 and p.zeta_rear is None for p in a)


def test_pm_kb_space_gives_those_pm_and_kb():
    space = ex.design_space({"pm": [-0.1, 0.2], "kb": 9e5}, V)
    pts = space.points(16, 1, V)
    pm = np.array([float(pitch_margin(p.ksf, p.ksr, V.D)) for p in pts])
    assert np.all((pm >= -0.1 - 1e-12) & (pm <= 0.2 + 1e-12))
    assert all(p.ksf + p.ksr == pytest.approx(9e5, rel=1e-12) for p in pts)


@pytest.mark.parametrize("spec,match", [
    ({}, "empty"),
    ({"ksf": [5e5, 1e5], "ksr": [1e5, 2e5]}, "empty"),
    ({"ksf": [1e5, math.inf], "ksr": [1e5, 2e5]}, "unbounded"),
    ({"ksf": [1e5, 2e5]}, "unbounded: space.ksr is missing"),
    ({"pm": [-0.7, 0.1], "kb": 9e5}, "lower bound -0.653"),
    ({"pm": [-0.1, 0.4], "kb": 9e5}, "upper bound 0.347"),
    ({"ksf": [0, 1e5], "ksr": [1e5, 2e5]}, "must be > 0"),
    ({"ksf": [1e5, 2e5], "ksr": [1e5, 2e5], "kb": 9e5}, "both"),
    ({"ksf": [1e5, 2e5], "ksr": [1e5, 2e5], "mass": 1}, "unknown design variable"),
])
def test_bad_design_spaces_one_line(spec, match):
    with pytest.raises(ParameterError, match=match) as exc:
        ex.design_space(spec, V)
    assert "\n" not in str(exc.value)


def test_pm_bounds_named_match_measures():
    lo, hi = pm_bounds(V.D)
    assert f"{float(lo):.4g}" == "-0.653" and f"{float(hi):.4g}" == "0.347"


def test_payload_closed_forms():
    m = 2000.0
    at_cg = ex.payload_vehicle(V, m)
    assert at_cg.D == pytest.approx(V.D, abs=1e-15) and at_cg.Is == V.Is and at_cg.ms == V.ms + m
    over_front = ex.payload_vehicle(V, m, x_m=V.Lf)  # a load on the front axle goes to the front
    assert over_front.static_suspension_front - V.static_suspension_front == pytest.approx(m * V.g, rel=1e-12)
    assert over_front.static_suspension_rear == pytest.approx(V.static_suspension_rear, rel=1e-12)
    # parallel axes about the new c.g.
    shift = m * V.Lf / (V.ms + m)
    assert over_front.Is == pytest.approx(V.Is + V.ms * shift ** 2 + m * (V.Lf - shift) ** 2, rel=1e-12)
    with pytest.raises(ParameterError, match="outside the wheelbase"):
        ex.payload_vehicle(V, 1e6, x_m=10.0)


def test_uncertainty_seeded_per_case_not_per_call_order():
    u = ex.uncertainty({"draws": 3, "seed": 9, "spread": {"ms": 0.1, "ktf": 0.05}})
    a = [u.vehicle(V, j, m) for j in range(2) for m in range(3)]
    b = [u.vehicle(V, j, m) for j in reversed(range(2)) for m in reversed(range(3))][::-1]
    assert a == b
    assert len({p.ms for p in a}) == 6
    assert all(abs(p.ms / V.ms - 1) <= 0.3 + 1e-12 for p in a)  # clipped at 3 sigma
    assert ex.Uncertainty().vehicle(V, 0, 0) is V
    for bad, match in (({"spread": {"ksf": 0.1}}, "not an uncertain"), ({"spread": {"ms": 0.5}}, "0.333"),
                       ({"draws": -1}, "draws")):
        with pytest.raises(ParameterError, match=match):
            ex.uncertainty(bad)


def test_constraints_and_objectives():
    c = ex.parse_constraint("peak_travel <= 0.08")
    assert (c.name, c.op, c.limit) == ("peak_travel", "<=", 0.08)
    assert c.violation(0.08) == 0.0 and c.violation(0.1) == pytest.approx(0.25)
    assert ex.parse_constraint("psr>0.5").violation(0.4) == pytest.approx(0.2)
    for bad, match in (("ncd", "form"), ("comfort < 1", "unknown quantity"), ("ncd < x", "not a number")):
        with pytest.raises(ParameterError, match=match):
            ex.parse_constraint(bad)
    with pytest.raises(ParameterError, match="unknown objective 'comfort'"):
        ex.check_objectives(["ncd", "comfort"])


def test_case_result_independent_of_its_batch():
    st = ex.Study(vehicle=V, loads=ex.load_cases(None, V), baseline=ex.Point(V.ksf, V.ksr))
    cs = ex.cases(st, ex.design_space({"ksf": [1e5, 4e5], "ksr": [5e5, 7e5]}, V).points(6, 2, V))
    together = ex.evaluate_batch(st, cs)
    alone = [ex.evaluate_batch(st, [c])[0] for c in cs]
    assert together == alone


def test_example_yaml_parses_as_documented():
    spec = ex.read_space_yaml(EXAMPLE)
    space = ex.design_space(spec["space"], V)
    assert space.names == ("ksf", "ksr", "damping_ratio_front", "damping_ratio_rear")
    loads = ex.load_cases(spec["loads"], V)
    assert [lc.name for lc in loads] == ["laden", "rear_heavy"]
    # payload behind the c.g.: the c.g. moves rearward, D = (Lf − Lr)/L rises, the rear carries more
    rear = loads[1].vehicle
    assert rear.D > V.D and rear.static_suspension_rear > V.static_suspension_rear + 1000 * V.g
    assert ex.uncertainty(spec["uncertainty"]).n == 4
    assert ex.braking_scenario(spec["braking"]).initial_speed_mps == pytest.approx(100 / 3.6)
    assert [str(ex.parse_constraint(c)) for c in spec["constraints"]] == ["ncst < 1.1", "peak_travel < 0.08"]


def test_points_csv_errors(tmp_path):
    p = tmp_path / "p.csv"
    p.write_text("ksf,ksr\n3e5,-1\n")
    with pytest.raises(ParameterError, match="line 2: ksr = -1 is out of range"):
        ex.read_points_csv(str(p))
    p.write_text("kf,kr\n1,2\n")
    with pytest.raises(ParameterError, match="needs columns ksf,ksr"):
        ex.read_points_csv(str(p))
    p.write_text("ksf,ksr,csf,csr\n3e5,6e5,1e4,\n")
    assert ex.read_points_csv(str(p)) == [ex.Point(3e5, 6e5, csf=1e4)]


def test_time_domain_road_seeds_are_per_case():
    """Road seed 0 is the study's own road (seed 2008: pitch-study ride --method time); seed 1 is
    another road, so the robustness statistics see two roads."""
    ride = ex.ride_scenario({"method": "time", "roads": ["medium"], "speeds_kmh": [70],
                             "record_s": 2.0, "warmup_s": 0.5, "road_seeds": 2})
    st = ex.Study(vehicle=V, loads=ex.load_cases(None, V), baseline=ex.Point(V.ksf, V.ksr), ride=ride)
    cs = ex.cases(st, [])
    assert [c[3] for c in cs] == [0, 1]
    r0, r1 = ex.evaluate_batch(st, cs)
    row = study.ride_rows([(V, "medium", 70.0)], "time", record_s=2.0, warmup_s=0.5)[0]
    assert r0["sum_pitch"] == pytest.approx(row["rms_pitch_accel"], rel=1e-12)
    assert r0["sum_dlc"] == pytest.approx(row["dlc_front"] + row["dlc_rear"], rel=1e-12)
    assert abs(r1["sum_pitch"] / r0["sum_pitch"] - 1) > 1e-3


@pytest.mark.parametrize("build, words", [
    (lambda: ex.design_space({"ksf": [True, 4e5], "ksr": [4e5, 7e5]}, vehicle("I", "S1")),
     "space.ksf = [True, 400000.0] is not a pair of numbers (N/m)"),
    (lambda: ex.ride_scenario({"record_s": True, "method": "time"}), "ride.record_s = True is not a number (s)"),
    (lambda: ex.ride_scenario({"speeds_kmh": ["70"]}), "speed = '70' is not a number (km/h)"),
    (lambda: ex.braking_scenario({"gravity_term": "no"}),
     "braking.gravity_term = 'no' is not a boolean (true or false)"),
    (lambda: ex.payload_vehicle(vehicle("I", "S1"), True), "payload_kg = True is not a number (kg)"),
    (lambda: ex.uncertainty({"draws": 2, "spread": {"ms": "5%"}}),
     "uncertainty.spread.ms = '5%' is not a number (-)"),
])
def test_a_design_space_value_of_the_wrong_type_is_rejected(build, words):
    """A YAML true or text where a number goes (once float(True) = 1: a 1 s record, 1 kg)."""
    with pytest.raises(ParameterError) as err:
        build()
    assert str(err.value) == words


# --- the optimizer refinement ---------------------------------------------------------------
@pytest.mark.parametrize("spec", [
    {"ksf": [1e5, 4e5], "ksr": [5e5, 7e5]},
    {"pm": [-0.1, 0.2], "kb": [8e5, 1e6], "damping_ratio_front": [0.1, 0.3]},
])
def test_design_vector_inverts_to_points(spec):
    space = ex.design_space(spec, V)
    X = space.sobol(8, 3)
    assert X.shape == (8, len(spec))
    pts = space.to_points(X, V)
    assert pts == space.points(8, 3, V)
    back = np.array([space.vector(p, V) for p in pts])
    assert np.allclose(back, X, rtol=1e-12, atol=1e-15)
    assert np.array_equal(space.sobol(11, 3)[:8], X)  # the sequence continues: the refinement's fill


def test_design_vector_none_outside_the_space():
    space = ex.design_space({"ksf": [1e5, 4e5], "ksr": 6e5}, V)
    assert space.vector(ex.Point(2e5, 6e5), V).tolist() == [2e5]  # fixed ksr: no dimension
    for pt in (ex.Point(5e5, 6e5), ex.Point(2e5, 6.5e5), ex.Point(2e5, 6e5, csf=1e4, csr=2e4),
               ex.Point(2e5, 6e5, zeta_front=0.2)):
        assert space.vector(pt, V) is None, pt


def _row(f1, f2, violation=0.0):
    ok = violation == 0.0 and math.isfinite(f1) and math.isfinite(f2)
    return {"a": f1, "b": f2, "feasible": ok, "violation": violation}


def test_energy_ranks_feasible_then_violation_then_non_finite():
    sc = ex.Score(("a", "b"), (1.0, 2.0), (0.0, 1.0), (2.0, 1.0))
    assert sc.value(_row(1.0, 3.0)) == pytest.approx(0.5 + 4.0)
    rows = [_row(1e6, 1e6), _row(0.0, 1.0), _row(0.0, 1.0, 0.01), _row(0.0, 1.0, 1e6),
            _row(math.nan, 1.0), _row(0.0, 1.0, math.inf)]
    e = [sc.energy(r) for r in rows]
    assert e[1] < e[0] < e[2] < e[3] < e[4] == e[5] == math.pi


def _bowl(calls):
    """evaluate(designs) -> rows of two objectives with one best design, ksf 2.7e5, ksr 6.3e5."""
    def evaluate(pts):
        calls.append(len(pts))
        return [_row(((p.ksf - 2.7e5) / 1e5) ** 2 + ((p.ksr - 6.3e5) / 1e5) ** 2,
                     abs(p.ksf - 2.7e5) / 1e5) for p in pts]
    return evaluate


def test_refine_one_call_per_generation_seeded_and_improving():
    space = ex.design_space({"ksf": [1e5, 4e5], "ksr": [5e5, 7e5]}, V)
    sc = ex.Score(("a", "b"), (1.0, 1.0), (0.0, 0.0), (1.0, 1.0))
    pts = space.points(12, 1, V)
    calls: list[int] = []
    rows = _bowl(calls)(pts)
    calls.clear()
    a = ex.refine(space, V, sc, _bowl(calls), pts, rows, generations=6, popsize=8, seed=4)
    assert a.generations == 6 and calls == [8] * 6  # the start is the sample's best 8: no call
    assert len(a.rows) == len(a.points) == 48
    assert all(space.vector(p, V) is not None for p in a.points)  # inside the bounds
    sample_best = min(map(sc.energy, rows))
    assert min(map(sc.energy, a.rows)) < sample_best
    b = ex.refine(space, V, sc, _bowl([]), pts, rows, generations=6, popsize=8, seed=4)
    assert b.points == a.points
    # fewer designs in the space than a generation: the Sobol sequence fills the start (one call)
    calls.clear()
    c = ex.refine(space, V, sc, _bowl(calls), pts[:3], rows[:3], generations=1, popsize=5, seed=1)
    assert calls == [2, 5] and c.points[:2] == space.points(5, 1, V)[3:]


def test_refine_limits():
    for gens, pop, match in ((1, 4, "refine_popsize = 4 is out of range: must be >= 5"),
                             (10_000, 10_000, "is 100000000 designs: must be at most 10000000")):
        with pytest.raises(ParameterError, match=match):
            ex.check_refine(gens, pop)
    fixed = ex.design_space({"ksf": 2e5, "ksr": 6e5}, V)
    with pytest.raises(ParameterError, match="needs a design variable with a range"):
        ex.refine(fixed, V, None, None, [], [], 1, 5, 1)
    assert ex.default_popsize(ex.design_space({"ksf": [1e5, 4e5], "ksr": 6e5}, V)) == 15
