"""Frequency-domain rms: against adaptive quadrature of an independent state-space response, and
against a Lyapunov solution for a white-velocity road with the wheelbase delay (Sylvester)."""

import numpy as np
import pytest
import scipy.integrate as si
import scipy.linalg as sl

from pitch_sim_pkg.core.frequency import rms_frequency, transfer_functions
from pitch_sim_pkg.core.params import ParameterError, all_paper_vehicles, vehicle
from pitch_sim_pkg.core.ride_model import OUTPUT_NAMES, matrices, state_space
from pitch_sim_pkg.core.road import N0, PAPER_ROADS, RoadSpec, road_spec


@pytest.mark.parametrize("config,tuning,kmh,road", [("I", "S3", 70, "medium"), ("III", "S5", 30, "rough")])
def test_against_adaptive_quadrature(config, tuning, kmh, road):
    p, V, spec = vehicle(config, tuning), kmh / 3.6, road_spec(road)
    ss = state_space(p)

    def G(n):
        h = ss.Cy @ np.linalg.solve(2j * np.pi * V * n * np.eye(8) - ss.A, ss.B) + ss.Dy
        return h[:, 0] + h[:, 1] * np.exp(-2j * np.pi * n * p.wheelbase)

    edges = np.geomspace(spec.n_min, spec.n_max, 40)
    ref = np.zeros(len(OUTPUT_NAMES))
    for o in range(len(OUTPUT_NAMES)):
        for a, b in zip(edges[:-1], edges[1:]):
            ref[o] += si.quad(lambda n: abs(G(n)[o]) ** 2 * float(spec.psd(n)), a, b,
                              epsabs=0, epsrel=1e-11, limit=200)[0]
    got = rms_frequency([p], [V], [spec])[0]
    assert np.allclose(got, np.sqrt(ref), rtol=1e-10, atol=0)  # measured 1.1e-12; quad asked for 1e-11


@pytest.mark.parametrize("config,tuning,kmh", [("I", "S2", 50), ("II", "S5", 110), ("III", "S1", 30)])
def test_against_lyapunov_white_velocity_with_delay(config, tuning, kmh):
    # Gd ∝ n⁻² is a white road velocity. With r = q − K⁻¹Kin·u as state the input is u̇ and the
    # outputs are Cy·[r, q̇]; the delayed rear input gives the cross term e^(Aτ)·X (Sylvester).
    p, V, gd = vehicle(config, tuning), kmh / 3.6, 64e-6
    ss, m = state_space(p), matrices(p)
    B = np.zeros((8, 2))
    B[:4] = -np.linalg.solve(m.K, m.Kin)
    q = V * (2 * np.pi * N0) ** 2 * gd / 2.0  # two-sided intensity of u̇
    bf, br = B[:, :1], B[:, 1:]
    P = sl.solve_continuous_lyapunov(ss.A, -q * bf @ bf.T) + sl.solve_continuous_lyapunov(ss.A, -q * br @ br.T)
    Pfr = sl.expm(ss.A * p.wheelbase / V) @ sl.solve_sylvester(ss.A, ss.A.T, -q * bf @ br.T)
    P += Pfr + Pfr.T
    ref = np.sqrt(np.diag(ss.Cy @ P @ ss.Cy.T))
    # A band wide enough that the truncated tails are < 1e-7 of every output.
    got = rms_frequency([p], [V], [RoadSpec(gd, 2.0, 1e-5, 1e6)], n_panels=20000, order=12)[0]
    assert np.allclose(got, ref, rtol=1e-6, atol=0)


def test_vectorized_equals_one_by_one_and_roads_scale():
    ps = all_paper_vehicles()[:4]
    speeds = np.array([30, 50, 70, 90]) / 3.6
    specs = [road_spec(r) for r in ("smooth", "medium", "rough", "medium")]
    batch = rms_frequency(ps, speeds, specs)
    for i in range(4):
        assert np.allclose(batch[i], rms_frequency([ps[i]], [speeds[i]], [specs[i]])[0], rtol=1e-12)
    # rms ∝ √Gd(n0): each ISO class doubles every rms.
    a, b = rms_frequency([ps[0]] * 2, [20.0] * 2, [road_spec("A"), road_spec("B")])
    assert np.allclose(b / a, 2.0, rtol=1e-12)


def test_equal_inputs_at_low_frequency_lift_the_truck_rigidly():
    p = vehicle("II", "S1")
    n = np.array([[1e-4, 1e-3]])
    H = transfer_functions([p], 2 * np.pi * 20.0 * n)
    assert H.shape == (1, 2, len(OUTPUT_NAMES), 2)
    lift = H[0, 0, :, 0] + H[0, 0, :, 1]  # z0f = z0r = 1 m, far below every mode
    for name in ("travel_front", "travel_rear"):
        assert abs(lift[OUTPUT_NAMES.index(name)]) < 1e-3
    assert abs(lift[OUTPUT_NAMES.index("tire_force_front")]) < 1.0  # N per m of lift


def test_bad_speed():
    with pytest.raises(ParameterError, match="speed"):
        rms_frequency([vehicle()], [0.0], [road_spec("A")])
    with pytest.raises(ParameterError, match="speed"):
        rms_frequency([vehicle()], [-1.0], [road_spec("A")])


def test_rms_grows_with_roughness_and_tire_load_with_speed():
    p = vehicle("I", "S1")
    r = rms_frequency([p] * 3, [70 / 3.6] * 3, [road_spec(x) for x in PAPER_ROADS])
    assert np.all(np.diff(r, axis=0) > 0)
    s = rms_frequency([p] * 2, [30 / 3.6, 110 / 3.6], [road_spec("medium")] * 2)
    assert np.all(s[1, 6:8] > s[0, 6:8])
