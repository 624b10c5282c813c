"""Dimensionless measures of the unconnected suspension (Sec. 2.1, Eqs. 5–19).

Names from the paper, explained once here:

- α: load-distribution angle, α = atan(√(Lr/Lf)); Lf = L·cos²α, Lr = L·sin²α.
- D: load distribution, D = cos 2α = (Lf − Lr)/L (−1 < D < 1; 0 = even load).
- β: spring-rate angle, β = atan(√(ksf/ksr)); ksf = kb·sin²β, ksr = kb·cos²β.
- kb: bump (bounce) stiffness ksf + ksr.
- a_k: coupling coordinate (ksr·Lr − ksf·Lf)/kb, the distance from the c.g. to the point where a
  vertical force produces pure bounce; kb·a_k is the bounce–pitch coupling stiffness.
- kp: pitch stiffness of the unconnected suspension about that point, L²·ksf·ksr/kb.
- PM (pitch margin): a_k/L = (cos 2β − cos 2α)/2. PM = 0: bounce and pitch stiffness-decoupled;
  PM > 0: softer front (relative to the load distribution).
- PSR (pitch stiffness ratio): 4·kp/(kb·L²) = sin² 2β = 1 − (2PM + D)².
- CPSR (coupled pitch stiffness ratio): 4·(kp + kb·a_k²)/(kb·L²) = PSR + 4PM² — the pitch
  stiffness about the c.g. relative to that of a balanced suspension.

All functions take scalars or numpy arrays (broadcast) and are SI (N/m, m, rad).
Coordinates: [zs, φ] with φ positive nose-down (MODEL.md): the front mount moves zs − Lf·φ.
"""

from __future__ import annotations

import numpy as np

from .params import ParameterError, VehicleParams


def alpha(Lf: np.ndarray | float, Lr: np.ndarray | float) -> np.ndarray:
    """Load-distribution angle α = atan(√(Lr/Lf)) (rad)."""
    return np.arctan(np.sqrt(np.asarray(Lr, float) / np.asarray(Lf, float)))


def alpha_from_d(D: np.ndarray | float) -> np.ndarray:
    """α from D = cos 2α (rad)."""
    return 0.5 * np.arccos(np.asarray(D, float))


def load_distribution(Lf: np.ndarray | float, Lr: np.ndarray | float) -> np.ndarray:
    """D = (Lf − Lr)/(Lf + Lr) = cos 2α (-)."""
    Lf, Lr = np.asarray(Lf, float), np.asarray(Lr, float)
    return (Lf - Lr) / (Lf + Lr)


def beta(ksf: np.ndarray | float, ksr: np.ndarray | float) -> np.ndarray:
    """Spring-rate angle β = atan(√(ksf/ksr)) (rad)."""
    return np.arctan(np.sqrt(np.asarray(ksf, float) / np.asarray(ksr, float)))


def coupling_coordinate(ksf, ksr, Lf, Lr) -> np.ndarray:
    """a_k = (ksr·Lr − ksf·Lf)/kb (m)."""
    ksf, ksr = np.asarray(ksf, float), np.asarray(ksr, float)
    return (ksr * np.asarray(Lr, float) - ksf * np.asarray(Lf, float)) / (ksf + ksr)


def pitch_stiffness(ksf, ksr, L) -> np.ndarray:
    """kp = L²·ksf·ksr/kb (N m/rad): front and rear springs in series about the a_k point."""
    ksf, ksr = np.asarray(ksf, float), np.asarray(ksr, float)
    return np.asarray(L, float) ** 2 * ksf * ksr / (ksf + ksr)


def pitch_margin(ksf, ksr, D) -> np.ndarray:
    """PM = (cos 2β − D)/2 with cos 2β = (ksr − ksf)/kb (-). Equals a_k/L."""
    ksf, ksr = np.asarray(ksf, float), np.asarray(ksr, float)
    return 0.5 * ((ksr - ksf) / (ksf + ksr) - np.asarray(D, float))


def pm_bounds(D) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) PM for load distribution D: −(1 + D)/2 and (1 − D)/2."""
    D = np.asarray(D, float)
    return -(1.0 + D) / 2.0, (1.0 - D) / 2.0


def psr(ksf, ksr) -> np.ndarray:
    """PSR = 4·ksf·ksr/kb² = sin² 2β ∈ [0, 1] (-)."""
    ksf, ksr = np.asarray(ksf, float), np.asarray(ksr, float)
    return 4.0 * ksf * ksr / (ksf + ksr) ** 2


def psr_from_pm(pm, D) -> np.ndarray:
    """PSR = 1 − (2PM + D)² (-)."""
    return 1.0 - (2.0 * np.asarray(pm, float) + np.asarray(D, float)) ** 2


def cpsr(ksf, ksr, D) -> np.ndarray:
    """CPSR = PSR + 4·PM² (-)."""
    return psr(ksf, ksr) + 4.0 * pitch_margin(ksf, ksr, D) ** 2


def cpsr_from_pm(pm, D) -> np.ndarray:
    """CPSR = 1 − D² − 4·D·PM (-)."""
    pm, D = np.asarray(pm, float), np.asarray(D, float)
    return 1.0 - D ** 2 - 4.0 * D * pm


def cpsr_bounds(D) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) CPSR over the PM range: (1 − |D|)² and (1 + |D|)²."""
    a = np.abs(np.asarray(D, float))
    return (1.0 - a) ** 2, (1.0 + a) ** 2


def spring_rates_for_pm(kb, D, pm) -> tuple[np.ndarray, np.ndarray]:
    """Inverse: (ksf, ksr) in N/m giving pitch margin ``pm`` at bump stiffness kb and load D.

    ksf = kb(1 − D − 2PM)/2, ksr = kb(1 + D + 2PM)/2. PM must lie in the closed interval
    [−(1 + D)/2, (1 − D)/2] (at a bound one spring rate is zero); |D| < 1; kb > 0.
    """
    kb, D, pm = (np.asarray(v, float) for v in (kb, D, pm))
    if not np.all(np.isfinite(kb) & (kb > 0)):
        raise ParameterError(f"kb = {kb} N/m is out of range: must be > 0 and finite")
    if not np.all(np.isfinite(D) & (np.abs(D) < 1)):
        raise ParameterError(f"D = {D} is out of range: must be in (-1, 1)")
    lo, hi = pm_bounds(D)
    tol = 1e-12
    if not np.all(np.isfinite(pm) & (pm >= lo - tol) & (pm <= hi + tol)):
        raise ParameterError(f"PM = {pm} is out of range: must be in [{np.min(lo):g}, {np.max(hi):g}] "
                             f"for D = {D}")
    ksf = kb * (1.0 - D - 2.0 * pm) / 2.0
    ksr = kb * (1.0 + D + 2.0 * pm) / 2.0
    return np.maximum(ksf, 0.0), np.maximum(ksr, 0.0)


def with_pitch_margin(params: VehicleParams, pm: float) -> VehicleParams:
    """``params`` with the spring rates that give pitch margin ``pm`` (-) at the same bump
    stiffness kb and load distribution D (:func:`spring_rates_for_pm`; tuning "custom").

    The one place a "vehicle with this PM" is made (vehicle node, launcher, pitch-tables);
    ParameterError with the allowed interval when ``pm`` is out of bounds."""
    ksf, ksr = spring_rates_for_pm(params.kb, params.D, pm)
    return params.replace(ksf=float(ksf), ksr=float(ksr), tuning="custom")


def unconnected_stiffness_matrix(ksf, ksr, Lf, Lr) -> np.ndarray:
    """Body stiffness matrix (2×2, coordinates [zs, φ]) of two independent springs (Eq. 3).

    [[ksf + ksr, ksr·Lr − ksf·Lf], [ksr·Lr − ksf·Lf, ksf·Lf² + ksr·Lr²]]; vectorized: shape
    (..., 2, 2). The same form gives the damping matrix with (csf, csr).
    """
    ksf, ksr, Lf, Lr = np.broadcast_arrays(*(np.asarray(v, float) for v in (ksf, ksr, Lf, Lr)))
    k = np.empty(ksf.shape + (2, 2))
    k[..., 0, 0] = ksf + ksr
    k[..., 0, 1] = k[..., 1, 0] = ksr * Lr - ksf * Lf
    k[..., 1, 1] = ksf * Lf ** 2 + ksr * Lr ** 2
    return k


def coupled_stiffness_matrix(kb, kp, a_k) -> np.ndarray:
    """Body stiffness matrix (2×2, [zs, φ]) of the coupled-suspension model (Eqs. 2/4).

    A bounce spring kb and a pitch spring kp acting at coordinate a_k from the c.g.:
    [[kb, kb·a_k], [kb·a_k, kp + kb·a_k²]]. It equals :func:`unconnected_stiffness_matrix`
    exactly when kb, kp, a_k are given by Eq. 6 (kb = ksf + ksr, kp = L²ksf·ksr/kb,
    a_k = (ksr·Lr − ksf·Lf)/kb). Same form for damping (cb, cp, a_c).
    """
    kb, kp, a_k = np.broadcast_arrays(*(np.asarray(v, float) for v in (kb, kp, a_k)))
    k = np.empty(kb.shape + (2, 2))
    k[..., 0, 0] = kb
    k[..., 0, 1] = k[..., 1, 0] = kb * a_k
    k[..., 1, 1] = kp + kb * a_k ** 2
    return k


def eq6_coupled_parameters(ksf, ksr, Lf, Lr) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kb, kp, a_k) of the coupled model equivalent to springs ksf, ksr at Lf, Lr (Eq. 6)."""
    ksf, ksr = np.asarray(ksf, float), np.asarray(ksr, float)
    L = np.asarray(Lf, float) + np.asarray(Lr, float)
    return ksf + ksr, pitch_stiffness(ksf, ksr, L), coupling_coordinate(ksf, ksr, Lf, Lr)


def suspension_measures(p: VehicleParams) -> dict[str, float]:
    """All measures of a vehicle as floats: ksf, ksr (N/m), kb, alpha, beta (rad), D, a_k (m),
    kp (N m/rad), pm, pm_min, pm_max, psr, cpsr, and the uncoupled natural frequencies of the
    front and rear suspension √(k/m_axle)/2π (Hz) with the per-axle sprung share."""
    pm_lo, pm_hi = pm_bounds(p.D)
    f_front = np.sqrt(p.ksf / p.sprung_share_front) / (2 * np.pi)
    f_rear = np.sqrt(p.ksr / p.sprung_share_rear) / (2 * np.pi)
    return {
        "ksf": float(p.ksf), "ksr": float(p.ksr), "kb": float(p.kb),
        "alpha": float(alpha(p.Lf, p.Lr)), "beta": float(beta(p.ksf, p.ksr)), "D": float(p.D),
        "a_k": float(coupling_coordinate(p.ksf, p.ksr, p.Lf, p.Lr)),
        "kp": float(pitch_stiffness(p.ksf, p.ksr, p.wheelbase)),
        "pm": float(pitch_margin(p.ksf, p.ksr, p.D)), "pm_min": float(pm_lo), "pm_max": float(pm_hi),
        "psr": float(psr(p.ksf, p.ksr)), "cpsr": float(cpsr(p.ksf, p.ksr, p.D)),
        "f_front_hz": float(f_front), "f_rear_hz": float(f_rear),
    }
