"""The 4-DOF pitch-plane ride model of the paper (Eq. 1): matrices, state space, outputs.

Coordinates q = [zs, φ, zuf, zur] (m, rad, m, m), deviations from static equilibrium; φ positive
nose-down, so the front mount moves zs − Lf·φ and the rear mount zs + Lr·φ (MODEL.md). Road
inputs u = [z0f, z0r] (m). The tires are linear springs with point contact and no damping
(the paper's ride model)::

    M q̈ + C q̇ + K q = Kin u

State-space form: state x = [q, q̇] = [zs, φ, zuf, zur, żs, φ̇, żuf, żur] (8), input u (2),
ẋ = A x + B u, outputs y = Cy x + Dy u in the order of :data:`OUTPUT_NAMES`:

====  ==================  ===============================================================
 0-4  acc_point_0..4      vertical acceleration z̈s − xp·φ̈ (m/s²) at 5 points evenly spaced
                          from the front mount (xp = Lf) to the rear mount (xp = −Lr)
   5  pitch_accel         φ̈ (rad/s²)
   6  tire_force_front    dynamic front tire load ktf·(z0f − zuf) (N, more load positive)
   7  tire_force_rear     dynamic rear tire load ktr·(z0r − zur) (N)
   8  travel_front        front suspension deflection δf = zuf − (zs − Lf·φ) (m, compression +)
   9  travel_rear         rear suspension deflection δr = zur − (zs + Lr·φ) (m)
  10  bounce_accel        z̈s at the c.g. (m/s²)
====  ==================  ===============================================================

Every output is written as y = Yq·q + Ya·q̈ + Yu·u (:func:`output_matrices`), so a
frequency response needs only the dynamic stiffness and the time domain only Cy, Dy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .params import VehicleParams

N_POINTS = 5
OUTPUT_NAMES: tuple[str, ...] = tuple(f"acc_point_{i}" for i in range(N_POINTS)) + (
    "pitch_accel", "tire_force_front", "tire_force_rear", "travel_front", "travel_rear",
    "bounce_accel")
OUT = {name: i for i, name in enumerate(OUTPUT_NAMES)}
STATE_NAMES: tuple[str, ...] = ("zs", "phi", "zuf", "zur", "zs_dot", "phi_dot", "zuf_dot", "zur_dot")


@dataclass(frozen=True, eq=False)
class RideMatrices:
    """M, C, K (4×4) and Kin (4×2) of Eq. 1 for one vehicle (SI)."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Kin: np.ndarray


def _body_coupled(k_f: float, k_r: float, Lf: float, Lr: float, kt_f: float, kt_r: float) -> np.ndarray:
    """Symmetric 4×4 matrix of two suspension elements (k_f, k_r) plus tire elements."""
    return np.array([
        [k_f + k_r, -k_f * Lf + k_r * Lr, -k_f, -k_r],
        [-k_f * Lf + k_r * Lr, k_f * Lf ** 2 + k_r * Lr ** 2, k_f * Lf, -k_r * Lr],
        [-k_f, k_f * Lf, k_f + kt_f, 0.0],
        [-k_r, -k_r * Lr, 0.0, k_r + kt_r],
    ])


def matrices(p: VehicleParams) -> RideMatrices:
    """Mass, damping, stiffness and input matrices of Eq. 1 (suspension damping from ``p``)."""
    M = np.diag([p.ms, p.Is, p.muf, p.mur])
    C = _body_coupled(p.damping_front, p.damping_rear, p.Lf, p.Lr, 0.0, 0.0)
    K = _body_coupled(p.ksf, p.ksr, p.Lf, p.Lr, p.ktf, p.ktr)
    Kin = np.array([[0.0, 0.0], [0.0, 0.0], [p.ktf, 0.0], [0.0, p.ktr]])
    return RideMatrices(M, C, K, Kin)


def point_positions(p: VehicleParams, n_points: int = N_POINTS) -> np.ndarray:
    """xp (m, forward of the c.g.) of the evenly spaced body points, front mount first."""
    return np.linspace(p.Lf, -p.Lr, n_points)


def output_matrices(p: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Yq 11×4, Ya 11×4, Yu 11×2) with y = Yq·q + Ya·q̈ + Yu·u, rows as OUTPUT_NAMES."""
    n = len(OUTPUT_NAMES)
    Yq, Ya, Yu = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 2))
    for i, xp in enumerate(point_positions(p)):
        Ya[i, 0], Ya[i, 1] = 1.0, -xp
    Ya[OUT["pitch_accel"], 1] = 1.0
    Yq[OUT["tire_force_front"], 2], Yu[OUT["tire_force_front"], 0] = -p.ktf, p.ktf
    Yq[OUT["tire_force_rear"], 3], Yu[OUT["tire_force_rear"], 1] = -p.ktr, p.ktr
    Yq[OUT["travel_front"]] = [-1.0, p.Lf, 1.0, 0.0]
    Yq[OUT["travel_rear"]] = [-1.0, -p.Lr, 0.0, 1.0]
    Ya[OUT["bounce_accel"], 0] = 1.0
    return Yq, Ya, Yu


@dataclass(frozen=True, eq=False)
class StateSpace:
    """ẋ = A x + B u, y = Cy x + Dy u (state, input, output order: module docstring)."""

    A: np.ndarray
    B: np.ndarray
    Cy: np.ndarray
    Dy: np.ndarray


def state_space(p: VehicleParams) -> StateSpace:
    """State-space form of Eq. 1 with the outputs of OUTPUT_NAMES."""
    m = matrices(p)
    Minv = np.diag(1.0 / np.diag(m.M))
    A = np.zeros((8, 8))
    A[:4, 4:] = np.eye(4)
    A[4:, :4] = -Minv @ m.K
    A[4:, 4:] = -Minv @ m.C
    B = np.zeros((8, 2))
    B[4:] = Minv @ m.Kin
    Yq, Ya, Yu = output_matrices(p)
    Cy = np.hstack([Yq, np.zeros((len(OUTPUT_NAMES), 4))]) + Ya @ A[4:]
    Dy = Yu + Ya @ B[4:]
    return StateSpace(A, B, Cy, Dy)


def natural_frequencies(p: VehicleParams, damped: bool = False) -> np.ndarray:
    """The 4 natural frequencies (Hz), ascending: undamped √eig(M⁻¹K)/2π, or with ``damped``
    the imaginary parts of the eigenvalues of A (an overdamped mode shows as 0)."""
    if damped:
        lam = np.linalg.eigvals(state_space(p).A)
        im = np.sort(np.abs(lam.imag))[::2]  # conjugate pairs
        return np.sort(im) / (2 * np.pi)
    m = matrices(p)
    Minv_sqrt = np.diag(1.0 / np.sqrt(np.diag(m.M)))
    w2 = np.linalg.eigvalsh(Minv_sqrt @ m.K @ Minv_sqrt)
    return np.sqrt(np.sort(w2)) / (2 * np.pi)


def damping_ratios(p: VehicleParams) -> np.ndarray:
    """Modal damping ratios −Re λ/|λ| of the 4 modes, ordered like the damped frequencies."""
    lam = np.linalg.eigvals(state_space(p).A)
    lam = lam[np.argsort(np.abs(lam.imag))][::2]
    return -lam.real / np.abs(lam)


def static_response(p: VehicleParams, u: Sequence[float]) -> np.ndarray:
    """Equilibrium state x (8) for constant road heights u = [z0f, z0r] (m): K q = Kin u, q̇ = 0."""
    m = matrices(p)
    x = np.zeros(8)
    x[:4] = np.linalg.solve(m.K, m.Kin @ np.asarray(u, dtype=float))
    return x


def stacked(params: Sequence[VehicleParams]) -> dict[str, np.ndarray]:
    """Eq. 1 and output matrices of many vehicles stacked along a leading axis:
    M, C, K (n,4,4), Kin (n,4,2), Yq, Ya (n,11,4), Yu (n,11,2)."""
    mats = [matrices(p) for p in params]
    outs = [output_matrices(p) for p in params]
    return {
        "M": np.stack([m.M for m in mats]), "C": np.stack([m.C for m in mats]),
        "K": np.stack([m.K for m in mats]), "Kin": np.stack([m.Kin for m in mats]),
        "Yq": np.stack([o[0] for o in outs]), "Ya": np.stack([o[1] for o in outs]),
        "Yu": np.stack([o[2] for o in outs]),
    }
