"""The paper's ride measures (Sec. 3–5) from time histories given as plain arrays.

- Vertical ride: rms of the vertical acceleration z̈s − xp·φ̈ at 5 points evenly spaced from
  the front mount (xp = Lf) to the rear mount (xp = −Lr); the summary ``rms_vertical`` is
  √(Σ rms_n²/5).
- Pitch ride: rms φ̈.
- DLC (dynamic load coefficient) per axle: rms of (tire load − static load)/static load.
- Suspension travel per axle: rms of the deflection (deviation from static).

Used by the offline bag tools on VehicleState fields, so it takes arrays, not simulator objects.
"""

from __future__ import annotations

import numpy as np

from .params import ParameterError, VehicleParams


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def ride_metrics_from_samples(bounce_accel, pitch_accel, tire_load_front, tire_load_rear,
                              deflection_front, deflection_rear, params: VehicleParams) -> dict:
    """Ride measures of equally spaced samples (SI).

    ``bounce_accel`` z̈s (m/s²) and ``pitch_accel`` φ̈ (rad/s², nose-down +) at the c.g.;
    ``tire_load_*`` TOTAL tire loads (N; the static loads of ``params`` are subtracted);
    ``deflection_*`` suspension deflections (m) as deviations from static equilibrium.
    Returns rms_vertical, rms_vertical_points (list of 5, front first), rms_pitch_accel,
    dlc_front, dlc_rear, travel_front, travel_rear, samples.
    """
    arrays = [np.asarray(a, dtype=float).ravel() for a in
              (bounce_accel, pitch_accel, tire_load_front, tire_load_rear, deflection_front, deflection_rear)]
    n = arrays[0].size
    if n == 0:
        raise ParameterError("ride metrics need at least one sample")
    if any(a.size != n for a in arrays):
        raise ParameterError(f"ride metric inputs differ in length: {[a.size for a in arrays]}")
    zdd, pdd, ff, fr, df, dr = arrays
    xp = np.linspace(params.Lf, -params.Lr, 5)
    # Mean squares from three sums, no (n, 5) temporary: E[(a − xp·b)²] = Eaa − 2xp·Eab + xp²·Ebb.
    eaa, ebb, eab = float(np.mean(zdd * zdd)), float(np.mean(pdd * pdd)), float(np.mean(zdd * pdd))
    pts = [float(np.sqrt(max(eaa - 2 * x * eab + x * x * ebb, 0.0))) for x in xp]
    sf, sr = params.static_tire_front, params.static_tire_rear
    return {
        "rms_vertical": float(np.sqrt(np.mean(np.square(pts)))),
        "rms_vertical_points": pts,
        "rms_pitch_accel": _rms(pdd),
        "dlc_front": _rms((ff - sf) / sf),
        "dlc_rear": _rms((fr - sr) / sr),
        "travel_front": _rms(df),
        "travel_rear": _rms(dr),
        "samples": n,
    }


def ride_metrics_from_rms(rms: np.ndarray, params: VehicleParams) -> dict:
    """The same measures from the rms of ride_model.OUTPUT_NAMES (one row): frequency- or
    time-domain results in the same keys as :func:`ride_metrics_from_samples`."""
    from .ride_model import OUT  # local: avoids a cycle at import time

    r = np.asarray(rms, dtype=float)
    pts = [float(r[OUT[f"acc_point_{i}"]]) for i in range(5)]
    return {
        "rms_vertical": float(np.sqrt(np.mean(np.square(pts)))),
        "rms_vertical_points": pts,
        "rms_pitch_accel": float(r[OUT["pitch_accel"]]),
        "dlc_front": float(r[OUT["tire_force_front"]] / params.static_tire_front),
        "dlc_rear": float(r[OUT["tire_force_rear"]] / params.static_tire_rear),
        "travel_front": float(r[OUT["travel_front"]]),
        "travel_rear": float(r[OUT["travel_rear"]]),
    }
