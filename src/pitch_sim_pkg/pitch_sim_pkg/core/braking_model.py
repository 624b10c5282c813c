"""The 7-DOF pitch-plane braking model of the paper (Eq. 20, Fig. 11) as a pure function.

Degrees of freedom: longitudinal position x, sprung-mass bounce zs and pitch φ, unsprung
(axle) bounce zuf, zur, and the spin speeds ωf, ωr of the front and rear wheels. Conventions
(MODEL.md): SI units, x forward, z up, φ positive **nose-down** (the paper writes Eq. 20
nose-up positive; same physics with φ → −φ). Vertical displacements are deviations from static
equilibrium; the suspension and tire forces below are totals (static + dynamic).

With the suspension compressions δf = zuf − (zs − Lf·φ), δr = zur − (zs + Lr·φ) (positive =
compressed, 0 at static equilibrium)::

    ff  = ms·g·Lr/L + ksf·δf + csf·δ̇f          fr  = ms·g·Lf/L + ksr·δr + csr·δ̇r
    Fzi = max(0, Fzi,static + kti·(z0i − zui) + cti·(ż0i − żui))   (a tire cannot pull the road)
    ms·z̈s   = ff + fr − ms·g
    Is·φ̈    = −ff·Lf + fr·Lr + fxf·(h + zs − z0f) + fxr·(h + zs − z0r)
    muf·z̈uf = −ff + Fzf − muf·g            mur·z̈ur = −fr + Fzr − mur·g
    M·ẍ     = −(fxf + fxr)  [+ ms·g·φ with ``gravity_term``],   M = ms + muf + mur
    Iwi·ω̇i  = fxi·ri − Tbi
    si      = (V − ωi·ri)/max(V, v_floor)     fxi = μ·Fzi·sin(C·atan(B·si − E·(B·si − atan(B·si))))

fxi ≥ 0 pushes the vehicle rearward, so braking pitches the nose down (φ > 0). The static parts
cancel exactly, so the code works with the dynamic parts (ksf·δf + ...) and the state stays at
equilibrium to rounding with no brake on a flat road.

Low speed (documented in docs/BRAKING.md): slip is singular at V = 0 and the wheel-spin mode has
the eigenvalue λ ≈ −μ·B·C·Fz·r²/(Iw·V), stiff at low speed (at 1 ms and static load, λ·dt is
−0.42 at 100 km/h, −2.35 at 5 m/s and −11.8 at 1 m/s for the front axle of configuration III;
RK4 is stable only for λ·dt > −2.785). The remedy is *slip regularization*: below the floor speed
``v_floor`` the slip denominator is held at ``v_floor``, so |λ| ≤ μ·B·C·Fz·r²/(Iw·v_floor) and
the explicit fixed-step integrator stays stable down to standstill; above ``v_floor`` the
equations are exactly Eq. 20. ``v_floor = 0`` gives plain Eq. 20 (for reference solvers).
Two friction rules keep standstill physical: a brake cannot turn a wheel backwards (a stopped
wheel stays stopped while the tire torque is below the brake torque), and a vehicle at rest
with the brake on stays at rest (no creep in either direction).

Names: "MF" = Pacejka's Magic Formula (longitudinal, pure slip) with factors B (stiffness),
C (shape), E (curvature) and peak μ.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from pitch_sim_pkg.core.params import (FieldRange, ParameterError, VehicleParams, check_fields,
                                      field_meta)

# --- state layout (12 floats): positions and rates of the 7 DOF; wheel angles are not needed ---
IX = 0  # x: distance travelled (m)
IV = 1  # V = ẋ: forward speed (m/s)
IZS = 2  # zs: sprung c.g. bounce, up positive (m)
IVZS = 3  # żs (m/s)
IPHI = 4  # φ: pitch, nose-down positive (rad)
IVPHI = 5  # φ̇ (rad/s)
IZUF = 6  # zuf: front axle bounce (m)
IVZUF = 7  # żuf (m/s)
IZUR = 8  # zur: rear axle bounce (m)
IVZUR = 9  # żur (m/s)
IWF = 10  # ωf: front wheel spin speed (rad/s)
IWR = 11  # ωr: rear wheel spin speed (rad/s)
N_STATE = 12
STATE_NAMES: tuple[str, ...] = ("x", "V", "zs", "zs_dot", "phi", "phi_dot", "zuf", "zuf_dot",
                                "zur", "zur_dot", "omega_f", "omega_r")

# --- input layout (6 floats) ---
IN_TBF = 0  # front brake torque Tbf (N m), >= 0
IN_TBR = 1  # rear brake torque Tbr (N m), >= 0
IN_Z0F = 2  # road elevation under the front axle z0f (m)
IN_SLOPE_F = 3  # road slope dz0/dx under the front axle (-): ż0f = slope·V
IN_Z0R = 4  # road elevation under the rear axle z0r (m)
IN_SLOPE_R = 5  # road slope under the rear axle (-)
N_INPUT = 6

# --- extra outputs of the scalar right-hand side, after the 12 derivatives ---
OUT_FZF, OUT_FZR, OUT_FXF, OUT_FXR, OUT_SF, OUT_SR = range(12, 18)


@dataclass(frozen=True)
class BrakingOptions:
    """Modelling and numerical options of the braking model (validated on construction).

    Parameters
    ----------
    gravity_term : add ms·g·φ to the longitudinal equation (the term the extracted Eq. 20 shows;
        on a level road it is not a horizontal force, so off by default, MODEL.md).
    slip_floor_mps : v_floor, the speed below which the slip denominator is held (m/s), >= 0;
        ``None`` (default) = automatic: the smallest floor that keeps the wheel mode inside the
        fixed-step integrator's stability region with margin (:func:`auto_slip_floor`), at least
        ``min_slip_floor_mps``. 0 = plain Eq. 20 (singular at V = 0; for adaptive solvers only).
    min_slip_floor_mps : lower bound of the automatic floor (m/s), >= 0.
    stop_speed_mps : a stop ends at the first sample with V below this (m/s), > 0.
    standstill_speed_mps : with a brake torque on, a speed below this is snapped to rest and the
        wheels are locked (m/s), >= 0; it ends the exponential creep of a regularized slip.
    """

    gravity_term: bool = field(default=False, metadata={
        "doc": "add ms*g*phi to the longitudinal equation (MODEL.md)"})
    slip_floor_mps: float | None = field(default=None, metadata=field_meta(
        "slip-regularization floor speed v_floor", FieldRange(
            "m/s", 0.0, True, absent="automatic (auto_slip_floor)")))
    min_slip_floor_mps: float = field(default=1.0, metadata=field_meta(
        "lower bound of the automatic slip floor", FieldRange("m/s", 0.0, True)))
    stop_speed_mps: float = field(default=1.0, metadata=field_meta(
        "a stop ends at the first sample below this speed", FieldRange("m/s", 0.0, False)))
    standstill_speed_mps: float = field(default=1e-3, metadata=field_meta(
        "with a brake torque on, a speed below this is snapped to rest", FieldRange("m/s", 0.0, True)))

    def __post_init__(self) -> None:
        if not isinstance(self.gravity_term, bool):
            raise ParameterError(f"gravity_term = {self.gravity_term!r} must be true or false")
        check_fields(self)


# RK4's stability interval on the negative real axis is (−2.785, 0); the automatic floor keeps
# |λ|·dt at or below this, so a disturbed wheel mode still decays quickly.
STABLE_LAMBDA_DT = 2.0
# Load margin of the automatic floor: the axle load may rise this much above static (braking
# load transfer, road input) before |λ|·dt exceeds STABLE_LAMBDA_DT.
LOAD_MARGIN = 1.5


def slip_stiffness_per_load(params: VehicleParams) -> float:
    """dfx/ds at s = 0 per unit normal load, μ·B·C (-): the MF's initial slope."""
    return params.tire_mu * params.tire_B * params.tire_C


def auto_slip_floor(params: VehicleParams, dt_s: float, min_floor_mps: float = 1.0) -> float:
    """Smallest slip floor (m/s) keeping |λ|·dt <= 2 for the wheel-spin mode of both axles.

    λ = −μ·B·C·Fz·r²/(Iw·v) at the floor v with Fz = 1.5 × the static tire load (room for load
    transfer); at least ``min_floor_mps``.
    """
    cs = slip_stiffness_per_load(params) * LOAD_MARGIN
    front = cs * params.static_tire_front * params.rf ** 2 / params.Iwf
    rear = cs * params.static_tire_rear * params.rr ** 2 / params.Iwr
    return max(min_floor_mps, max(front, rear) * dt_s / STABLE_LAMBDA_DT)


def magic_formula(slip: float | np.ndarray, fz: float | np.ndarray,
                  params: VehicleParams) -> float | np.ndarray:
    """Longitudinal MF force μ·Fz·sin(C·atan(B·s − E·(B·s − atan(B·s)))) (N), >= 0 for s >= 0."""
    bs = params.tire_B * np.asarray(slip, float)
    f = params.tire_mu * np.asarray(fz, float) * np.sin(
        params.tire_C * np.arctan(bs - params.tire_E * (bs - np.arctan(bs))))
    return float(f) if np.ndim(f) == 0 else f


#: Signature of the scalar right-hand side made by :func:`make_rhs`: 12 state floats, then
#: Tbf, Tbr, z0f, slope_f, z0r, slope_r → (12 derivatives, Fzf, Fzr, fxf, fxr, sf, sr).
ScalarRhs = Callable[..., tuple]


def make_rhs(params: VehicleParams, options: BrakingOptions = BrakingOptions(),
             slip_floor_mps: float = 0.0) -> ScalarRhs:
    """Eq. 20 as a fast scalar function with the parameters bound (the integrator's hot path).

    Returns ``rhs(x, V, zs, zs_dot, phi, phi_dot, zuf, zuf_dot, zur, zur_dot, wf, wr,
    Tbf, Tbr, z0f, slope_f, z0r, slope_r)`` → an 18-tuple: the 12 state derivatives in the
    layout of this module, then the total tire loads Fzf, Fzr (N), the longitudinal tire forces
    fxf, fxr (N, positive rearward) and the slips sf, sr (-). ``slip_floor_mps`` is v_floor
    (0 = plain Eq. 20). Pure: no state, floats in, floats out.
    """
    # Every constant a local of the closure: attribute look-ups per call cost more than the math.
    Lf, Lr, h = params.Lf, params.Lr, params.h
    ksf, ksr = params.ksf, params.ksr
    csf, csr = params.damping_front, params.damping_rear
    ktf, ktr, ctf, ctr = params.ktf, params.ktr, params.ctf, params.ctr
    fzf0, fzr0 = params.static_tire_front, params.static_tire_rear
    rf, rr = params.rf, params.rr
    inv_ms, inv_is = 1.0 / params.ms, 1.0 / params.Is
    inv_muf, inv_mur = 1.0 / params.muf, 1.0 / params.mur
    inv_m = 1.0 / params.total_mass
    inv_iwf, inv_iwr = 1.0 / params.Iwf, 1.0 / params.Iwr
    B, C, E, mu = params.tire_B, params.tire_C, params.tire_E, params.tire_mu
    gphi = params.ms * params.g * inv_m if options.gravity_term else 0.0
    vfloor = float(slip_floor_mps)
    atan, sin = math.atan, math.sin

    def rhs(x, V, zs, vzs, phi, vphi, zuf, vuf, zur, vur, wf, wr,
            tbf, tbr, z0f, slope_f, z0r, slope_r):
        # Dynamic suspension forces (static parts cancel the weights exactly).
        ff = ksf * (zuf - zs + Lf * phi) + csf * (vuf - vzs + Lf * vphi)
        fr = ksr * (zur - zs - Lr * phi) + csr * (vur - vzs - Lr * vphi)
        # Total tire loads; a tire cannot pull the road.
        fzf = fzf0 + ktf * (z0f - zuf) + ctf * (slope_f * V - vuf)
        if fzf < 0.0:
            fzf = 0.0
        fzr = fzr0 + ktr * (z0r - zur) + ctr * (slope_r * V - vur)
        if fzr < 0.0:
            fzr = 0.0
        # Slip with the regularized denominator, then the MF.
        den = V if V > vfloor else vfloor
        if den > 0.0:
            sf = (V - wf * rf) / den
            sr = (V - wr * rr) / den
        else:  # V = 0 with no floor: at rest, no slip
            sf = sr = 0.0
        bs = B * sf
        fxf = mu * fzf * sin(C * atan(bs - E * (bs - atan(bs))))
        bs = B * sr
        fxr = mu * fzr * sin(C * atan(bs - E * (bs - atan(bs))))
        # Wheels: brake friction holds a stopped wheel unless the tire torque overcomes it.
        dwf = (fxf * rf - tbf) * inv_iwf
        if wf <= 0.0 and dwf < 0.0:
            dwf = 0.0
        dwr = (fxr * rr - tbr) * inv_iwr
        if wr <= 0.0 and dwr < 0.0:
            dwr = 0.0
        ax = gphi * phi - (fxf + fxr) * inv_m
        if V <= 0.0 and (ax < 0.0 or tbf + tbr > 0.0):
            ax = 0.0  # at rest: no creep backwards, and the brake holds the vehicle
        return (V, ax,
                vzs, (ff + fr) * inv_ms,
                vphi, (Lr * fr - Lf * ff + fxf * (h + zs - z0f) + fxr * (h + zs - z0r)) * inv_is,
                vuf, (fzf - fzf0 - ff) * inv_muf,
                vur, (fzr - fzr0 - fr) * inv_mur,
                dwf, dwr,
                fzf, fzr, fxf, fxr, sf, sr)

    return rhs


@functools.lru_cache(maxsize=64)
def _cached_rhs(params: VehicleParams, options: BrakingOptions, slip_floor_mps: float) -> ScalarRhs:
    return make_rhs(params, options, slip_floor_mps)


def effective_slip_floor(params: VehicleParams, options: BrakingOptions, dt_s: float | None) -> float:
    """v_floor used with step ``dt_s`` (m/s): the explicit option, or :func:`auto_slip_floor`;
    0 when ``dt_s`` is None and no explicit floor is set (an adaptive solver needs none)."""
    if options.slip_floor_mps is not None:
        return float(options.slip_floor_mps)
    if dt_s is None:
        return 0.0
    return auto_slip_floor(params, dt_s, options.min_slip_floor_mps)


def eq20_rhs(state: np.ndarray, inputs: np.ndarray, params: VehicleParams,
             options: BrakingOptions = BrakingOptions(), dt_s: float | None = 1e-3) -> np.ndarray:
    """Eq. 20: d(state)/dt for ``state`` (12, layout IX..IWR) and ``inputs`` (6, IN_TBF..IN_SLOPE_R).

    ``dt_s`` only selects the automatic slip floor (the one the fixed-step integrator with that
    step uses); ``dt_s=None`` with the default options gives plain Eq. 20. Units: SI.
    """
    s = [float(v) for v in np.asarray(state, float).reshape(N_STATE)]
    u = [float(v) for v in np.asarray(inputs, float).reshape(N_INPUT)]
    rhs = _cached_rhs(params, options, effective_slip_floor(params, options, dt_s))
    return np.array(rhs(*s, *u)[:N_STATE])


def eq20_outputs(state: np.ndarray, inputs: np.ndarray, params: VehicleParams,
                 options: BrakingOptions = BrakingOptions(), dt_s: float | None = 1e-3) -> dict[str, float]:
    """Tire loads Fzf, Fzr (N), tire forces fxf, fxr (N, rearward positive), slips sf, sr (-)."""
    s = [float(v) for v in np.asarray(state, float).reshape(N_STATE)]
    u = [float(v) for v in np.asarray(inputs, float).reshape(N_INPUT)]
    rhs = _cached_rhs(params, options, effective_slip_floor(params, options, dt_s))
    out = rhs(*s, *u)
    return dict(zip(("fzf", "fzr", "fxf", "fxr", "sf", "sr"), out[N_STATE:]))


def initial_state(params: VehicleParams, speed_mps: float, distance_m: float = 0.0) -> np.ndarray:
    """Static equilibrium at forward speed ``speed_mps`` (m/s, >= 0) with free-rolling wheels."""
    v = float(speed_mps)
    if not (math.isfinite(v) and v >= 0.0):
        raise ParameterError(f"speed = {v:g} m/s is out of range: must be finite and >= 0")
    y = np.zeros(N_STATE)
    y[IX] = distance_m
    y[IV] = v
    y[IWF] = v / params.rf
    y[IWR] = v / params.rr
    return y


def suspension_compressions(state: np.ndarray, params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """(δf, δr) = (zuf − (zs − Lf·φ), zur − (zs + Lr·φ)) (m), positive = compressed (vectorized
    over a trailing state axis: ``state[..., IZS]``)."""
    s = np.asarray(state, float)
    zs, phi = s[..., IZS], s[..., IPHI]
    return s[..., IZUF] - (zs - params.Lf * phi), s[..., IZUR] - (zs + params.Lr * phi)


def tire_series_stiffness(ks: float, kt: float) -> float:
    """Suspension spring ks and tire kt in series, ks·kt/(ks + kt) (N/m)."""
    return ks * kt / (ks + kt)


def quasi_static_pitch(params: VehicleParams, brake_force_n: float, tire_correction: bool = True) -> float:
    """Steady nose-down pitch (rad) under a constant total braking force ``brake_force_n`` (N).

    ``tire_correction=False``: MODEL.md's rigid-tire value Fx·h/kp, kp = L²·ksf·ksr/kb.

    ``tire_correction=True`` (default): the model's own steady state, with two corrections.
    (1) Tires: each body mount sits on its suspension spring and tire in series,
    k_i = ks_i·kt_i/(ks_i + kt_i), so kp' = L²·k_f·k_r/(k_f + k_r). (2) Arm: the moment is
    Fx·(h + zs) and a pitch moment also bounces the body when the suspension is not
    pitch-decoupled (PM ≠ 0): zs = −a'·M/kp' with a' = (k_r·Lr − k_f·Lf)/(k_f + k_r). Solving
    both gives φ = Fx·h / (kp'·(1 + a'·Fx/kp')).
    """
    if not tire_correction:
        kp = params.wheelbase ** 2 * params.ksf * params.ksr / params.kb
        return brake_force_n * params.h / kp
    kf = tire_series_stiffness(params.ksf, params.ktf)
    kr = tire_series_stiffness(params.ksr, params.ktr)
    kb = kf + kr
    kp = params.wheelbase ** 2 * kf * kr / kb
    a = (kr * params.Lr - kf * params.Lf) / kb
    return brake_force_n * params.h / (kp * (1.0 + a * brake_force_n / kp))


def steady_brake_force(params: VehicleParams, torque_front_nm: float, torque_rear_nm: float) -> float:
    """Total tire braking force (N) under constant brake torques, wheels rolling at small slip.

    The wheels decelerate with the vehicle (ω̇ = −a/r), so part of each torque goes to the wheel
    inertia: fx_i = (Tb_i − Iw_i·a/r_i)/r_i with a = Σfx/M, which solves to
    Σfx = M·(Tbf/rf + Tbr/rr)/(M + Iwf/rf² + Iwr/rr²).
    """
    m = params.total_mass
    drive = torque_front_nm / params.rf + torque_rear_nm / params.rr
    return m * drive / (m + params.Iwf / params.rf ** 2 + params.Iwr / params.rr ** 2)
