"""Time-domain simulation of the ride model (Eq. 1) on a road, at a fixed step (1 ms default).

Discretization: exact for inputs linear between steps (first-order hold, FOH). With Φ = e^(A·h)
and the hold integrals Γ0, Γ1 (from one matrix exponential of an augmented matrix)::

    x[k+1] = Φ·x[k] + Γ0·u[k] + Γ1·u[k+1]
    y[k]   = Cy·x[k] + Dy·u[k]

where u[k] = [z0f, z0r] are the road heights under the axles at step k. The road profile is
linear between its samples and the axle positions advance by V·h per step, so the FOH is the
natural, exact choice at constant speed while the axle stays within one road segment per step.

Input sampling (the contract that :class:`RideStepper` and :func:`simulate_batch` share):
the distance travelled after k steps is d[k] (d[0] = the start distance, d[k+1] = d[k] + V·h),
the front axle is at road distance front_start + d[k] and the rear at that minus the wheelbase
(``road.py``'s position convention, front_start = wheelbase by default), and
u[k] = [road(x_front[k]), road(x_rear[k])]. The initial state is the static equilibrium on u[0]
(``settle=True``), so a record starts without the step transient of dropping the vehicle on the
road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import mul
from typing import Callable, Sequence

import numpy as np
from scipy.linalg import expm

from .params import ParameterError, VehicleParams
from .ride_model import OUTPUT_NAMES, state_space, static_response
from .road import FlatRoad, Road

DT_DEFAULT = 1e-3  # s


@dataclass(frozen=True, eq=False)
class Discrete:
    """FOH discretization of the ride model at step ``dt`` (s): x⁺ = Φx + Γ0·u + Γ1·u⁺, y = Cy·x + Dy·u."""

    dt: float
    Phi: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    Cy: np.ndarray
    Dy: np.ndarray


def discretize(p: VehicleParams, dt_s: float = DT_DEFAULT) -> Discrete:
    """Exact FOH discretization of :func:`ride_model.state_space` at step ``dt_s`` (s)."""
    if not (math.isfinite(dt_s) and 0.0 < dt_s <= 0.1):
        raise ParameterError(f"dt_s = {dt_s!r} s is out of range: must be in (0, 0.1]")
    ss = state_space(p)
    n, m = ss.B.shape
    # ẋ = Ax + Bu, u̇ = w/h, ẇ = 0: e^(Mh) maps (x, u, w) over one step; u(t) = u0 + (t/h)·w.
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = ss.A
    big[:n, n:n + m] = ss.B
    big[n:n + m, n + m:] = np.eye(m) / dt_s
    E = expm(big * dt_s)
    Phi = E[:n, :n]
    Psi0 = E[:n, n:n + m]      # response to a held u0
    Psi1 = E[:n, n + m:]       # response to a ramp 0 → w over the step
    # u(t) = u[k] + (t/h)(u[k+1] − u[k]):  Γ0 = Ψ0 − Ψ1, Γ1 = Ψ1.
    return Discrete(dt_s, Phi, Psi0 - Psi1, Psi1, ss.Cy, ss.Dy)


def _axle_inputs(road: Road, distance: np.ndarray, wheelbase: float, front_start: float) -> np.ndarray:
    xf = front_start + distance
    return np.stack([road.height(xf), road.height(xf - wheelbase)], axis=-1)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Result of :func:`simulate_batch`: ``rms`` (cases, outputs) over the record, ``mean``
    (cases, outputs), ``record_s`` the recorded duration and ``steps`` the number of steps run."""

    rms: np.ndarray
    mean: np.ndarray
    record_s: float
    steps: int


# The 6 base signals from which all 11 outputs' mean squares follow: z̈s, φ̈, the two dynamic
# tire forces and the two deflections (a point acceleration z̈s − xp·φ̈ needs E[z̈s·φ̈] too).
_BASE = ("bounce_accel", "pitch_accel", "tire_force_front", "tire_force_rear",
         "travel_front", "travel_rear")


def _modal_form(disc: Discrete) -> tuple[np.ndarray, ...] | None:
    """(λ (4,), V (8,4), W0 = V⁻¹Γ0, W1 = V⁻¹Γ1 (4,2), V⁻¹ (4,8)) over the 4 modes with Im λ > 0, so that
    x = 2·Re(V z) for z⁺ = λz + W0·u + W1·u⁺; None if Φ is not 4 well-conditioned pairs."""
    lam, V = np.linalg.eig(disc.Phi)
    up = lam.imag > 0
    if up.sum() != 4 or np.linalg.cond(V) > 1e8:
        return None
    Vinv = np.linalg.inv(V)
    return lam[up], V[:, up], Vinv[up] @ disc.G0, Vinv[up] @ disc.G1, Vinv[up]


def simulate_batch(params: Sequence[VehicleParams], speeds_mps: Sequence[float], roads: Sequence[Road],
                   duration_s: float, dt_s: float = DT_DEFAULT, warmup_s: float = 0.0,
                   front_start: float | None = None, chunk_steps: int = 1000,
                   progress: Callable[[int], None] | None = None) -> BatchResult:
    """Simulate many cases at once and return the rms of every output (OUTPUT_NAMES order).

    Case i is params[i] at constant speed speeds_mps[i] (m/s, ≥ 0) on roads[i]. Each runs
    warmup_s + duration_s of simulated time at step dt_s; statistics cover the last duration_s
    (samples k = warmup_s/dt .. (warmup_s + duration_s)/dt − 1). ``progress(n)`` is called with
    the number of steps done after each chunk. The roads must cover every axle position.

    The recursion is the FOH one of the module docstring, run in modal coordinates of Φ
    (z⁺ = λ·z + V⁻¹(Γ0·u + Γ1·u⁺), x = 2·Re(V·z) over the 4 oscillatory modes): mathematically
    the same sequence x[k] as :class:`RideStepper` and :func:`simulate`, evaluated as 2 numpy
    operations per step for all cases together (a test checks the three agree).
    """
    n = len(params)
    if not (len(speeds_mps) == n and len(roads) == n):
        raise ParameterError("params, speeds_mps and roads must have the same length")
    speeds = np.asarray(speeds_mps, dtype=float)
    ok = np.isfinite(speeds) & (speeds >= 0)
    if not np.all(ok):
        raise ParameterError(f"speed = {speeds[~ok][0]:g} m/s is out of range: must be >= 0")
    for name, v in (("duration_s", duration_s), ("warmup_s", warmup_s)):
        if not (math.isfinite(v) and v >= 0):
            raise ParameterError(f"{name} = {v!r} s is out of range: must be >= 0")
    discs: dict = {}
    for p in params:
        if p not in discs:
            d = discretize(p, dt_s)
            discs[p] = (d, _modal_form(d))
    for p, (d, modal) in discs.items():
        if modal is None:
            raise ParameterError(f"vehicle {p.config}/{p.tuning}: ride modes not all oscillatory "
                                 "at this damping; the batched modal simulation does not apply "
                                 "(use simulate() per case)")
    lam = np.stack([discs[p][1][0] for p in params])            # (c, 4)
    W0 = np.stack([discs[p][1][2] for p in params])             # (c, 4, 2)
    W1 = np.stack([discs[p][1][3] for p in params])
    # Base signals b = 2·Re(Cb·V·z) + Db·u. With z viewed as interleaved floats
    # [Re z0, Im z0, Re z1, ...] that is b = Mz·z_f + Db·u, Mz = [2 Re CV, −2 Im CV] interleaved.
    names = list(OUTPUT_NAMES)
    rows = [names.index(b) for b in _BASE]
    MzT = np.empty((n, 8, len(_BASE)))
    DbT = np.empty((n, 2, len(_BASE)))
    for i, p in enumerate(params):
        d, (_, V, _, _, _) = discs[p]
        CV = d.Cy[rows] @ V                                      # (6, 4) complex
        MzT[i, 0::2] = 2.0 * CV.real.T
        MzT[i, 1::2] = -2.0 * CV.imag.T
        DbT[i] = d.Dy[rows].T
    wb = np.array([p.wheelbase for p in params])
    fs = wb if front_start is None else np.full(n, float(front_start))
    n_warm = int(round(warmup_s / dt_s))
    n_rec = int(round(duration_s / dt_s))
    total = n_warm + n_rec
    groups: dict[int, list[int]] = {}
    for i, r in enumerate(roads):
        groups.setdefault(id(r), []).append(i)

    def inputs(k0: int, k1: int) -> np.ndarray:
        k = np.arange(k0, k1)
        out = np.empty((k.size, n, 2))
        for idx in groups.values():
            d = k[:, None] * (speeds[idx] * dt_s)[None, :]
            out[:, idx] = _axle_inputs(roads[idx[0]], d, wb[idx], fs[idx])
        return out

    u_next = inputs(0, 1)
    x0 = np.stack([static_response(p, u_next[0, i]) for i, p in enumerate(params)])
    # z0 = V⁻¹ x0 restricted to the upper modes.
    z = np.stack([discs[p][1][4] @ x0[i] for i, p in enumerate(params)])
    nb = len(_BASE)
    s1 = np.zeros((n, nb))
    s2 = np.zeros((n, nb))
    s_ap = np.zeros(n)  # Σ z̈s·φ̈
    # [u[k], u[k+1]] (4 inputs) → V⁻¹(Γ0u + Γ1u⁺) as interleaved [Re, Im] floats (8): a real
    # matmul whose result views as complex without a copy.
    Win = np.concatenate([W0, W1], axis=2)                      # (c, 4 modes, 4 inputs) complex
    WinT = np.empty((n, 4, 8))
    WinT[:, :, 0::2] = Win.real.swapaxes(1, 2)
    WinT[:, :, 1::2] = Win.imag.swapaxes(1, 2)
    mul_, add_ = np.multiply, np.add
    k = 0
    while k < total:
        m = min(chunk_steps, total - k)
        U = np.concatenate([u_next, inputs(k + 1, k + m + 1)])  # u[k .. k+m], (m+1, c, 2)
        Uc = np.concatenate([U[:-1], U[1:]], axis=2).transpose(1, 0, 2).copy()  # (c, m, 4)
        Wm = np.matmul(Uc, WinT).view(complex).transpose(1, 0, 2).copy()     # (m, c, 4)
        Zs = np.empty((m + 1, n, 4), dtype=complex)
        Zs[0] = z
        for j in range(m):  # z[k+1] = λ·z[k] + w[k], in place: 2 numpy calls per step
            nxt = Zs[j + 1]
            mul_(lam, Zs[j], out=nxt)
            add_(nxt, Wm[j], out=nxt)
        z = Zs[m].copy()
        u_next = U[-1:]
        lo = max(0, n_warm - k)
        if lo < m:
            Zf = Zs[lo:m].transpose(1, 0, 2).copy().view(float)               # (c, k, 8)
            B = np.matmul(Zf, MzT) + np.matmul(Uc[:, lo:, :2], DbT)          # (c, k, 6)
            s1 += B.sum(axis=1)
            s2 += np.einsum("cki,cki->ci", B, B)
            s_ap += np.einsum("ck,ck->c", B[:, :, 0], B[:, :, 1])
        k += m
        if progress is not None:
            progress(m)
    cnt = max(n_rec, 1)
    ms = np.zeros((n, len(OUTPUT_NAMES)))
    mean = np.zeros_like(ms)
    base_ms, base_mean, e_ap = s2 / cnt, s1 / cnt, s_ap / cnt
    for j, name in enumerate(_BASE):
        ms[:, names.index(name)] = base_ms[:, j]
        mean[:, names.index(name)] = base_mean[:, j]
    for i, p in enumerate(params):
        for pt, xp in enumerate(np.linspace(p.Lf, -p.Lr, 5)):
            ms[i, pt] = base_ms[i, 0] - 2 * xp * e_ap[i] + xp ** 2 * base_ms[i, 1]
            mean[i, pt] = base_mean[i, 0] - xp * base_mean[i, 1]
    return BatchResult(np.sqrt(np.maximum(ms, 0.0)), mean, n_rec * dt_s, total)


def simulate(p: VehicleParams, speed_mps: float, road: Road, duration_s: float,
             dt_s: float = DT_DEFAULT, front_start: float | None = None) -> dict[str, np.ndarray]:
    """One case with full time histories: ``t`` (s), ``distance`` (m), ``u`` (k, 2) road heights,
    ``x`` (k, 8) states and ``y`` (k, 11) outputs for k = 0 .. duration_s/dt_s (inclusive)."""
    disc = discretize(p, dt_s)
    n_steps = int(round(duration_s / dt_s))
    fs = p.wheelbase if front_start is None else float(front_start)
    k = np.arange(n_steps + 1)
    d = k * (float(speed_mps) * dt_s)
    u = _axle_inputs(road, d, p.wheelbase, fs)
    x = np.empty((n_steps + 1, 8))
    x[0] = static_response(p, u[0])
    w = u[:-1] @ disc.G0.T + u[1:] @ disc.G1.T
    PhiT = disc.Phi.T
    xi = x[0]
    for j in range(n_steps):
        xi = xi @ PhiT + w[j]
        x[j + 1] = xi
    y = x @ disc.Cy.T + u @ disc.Dy.T
    return {"t": k * dt_s, "distance": d, "u": u, "x": x, "y": y}


class RideStepper:
    """Per-step ride simulation for a 1 kHz node: one :meth:`step` = one dt_s of Eq. 1.

    ``RideStepper(params, dt_s=1e-3, road=FlatRoad(), speed_mps=0.0, front_start=None)``.
    ``speed`` (m/s, ≥ 0) may be changed between steps. Each :meth:`step`:

    1. d ← d + speed·dt_s (``distance``, m; starts at ``distance0``, default 0);
    2. u⁺ = [road(front_start + d), road(front_start + d − wheelbase)] via ``road.height_slope``
       (raises the road's RoadRangeError if an axle leaves a sampled road; ask ``road.covers``);
    3. x ← Φ·x + Γ0·u + Γ1·u⁺ (exact FOH, same matrices as :func:`simulate_batch`); u ← u⁺.

    Construction samples u[0] at d = distance0 and, with ``settle`` (default), starts at the
    static equilibrium on it. After n steps the fields equal sample n of :func:`simulate` for the
    same inputs (to floating-point rounding: distance is accumulated, not multiplied).

    Fields (SI): bounce zs, bounce_rate, bounce_accel; pitch φ (nose-down +), pitch_rate,
    pitch_accel; unsprung_front/rear; deflection_front/rear (compression +, MODEL.md's δ);
    tire_load_front/rear TOTAL (static + dynamic, N); road_front/rear; distance; speed; ``steps``
    (steps taken) and ``time_s`` (steps·dt_s, s); ``stopped`` (always False: no brakes). It
    satisfies :class:`pitch_sim_pkg.core.stepper.Stepper` with the braking stepper.
    Pure Python floats in the hot path (no numpy per step); denormal-range state values are
    flushed to 0 every 1024 steps (a decaying state would otherwise slow the step down).
    """

    __slots__ = ("params", "dt", "road", "speed", "front_start", "wheelbase", "distance", "time_s",
                 "steps", "_x", "_uf", "_ur", "_rows", "_acc_rows", "_Lf", "_Lr", "_ktf", "_ktr",
                 "_tire0_f", "_tire0_r", "_zsdd", "_phidd")

    def __init__(self, params: VehicleParams, dt_s: float = DT_DEFAULT, road: Road | None = None,
                 speed_mps: float = 0.0, front_start: float | None = None, distance0: float = 0.0,
                 settle: bool = True) -> None:
        if not (math.isfinite(speed_mps) and speed_mps >= 0):
            raise ParameterError(f"speed_mps = {speed_mps!r} m/s is out of range: must be >= 0")
        self.params = params
        self.dt = float(dt_s)
        self.road = FlatRoad() if road is None else road
        self.speed = float(speed_mps)
        self.wheelbase = params.wheelbase
        self.front_start = params.wheelbase if front_start is None else float(front_start)
        self.distance = float(distance0)
        self.time_s = 0.0
        self.steps = 0
        disc = discretize(params, self.dt)
        ss = state_space(params)
        # Row i: (Φ[i, :], Γ0[i, 0], Γ0[i, 1], Γ1[i, 0], Γ1[i, 1]) as Python floats.
        self._rows = tuple((tuple(disc.Phi[i].tolist()), *disc.G0[i].tolist(), *disc.G1[i].tolist())
                           for i in range(8))
        # Accelerations z̈s and φ̈ from (x, u): rows 4 and 5 of A and B.
        self._acc_rows = tuple((tuple(ss.A[i].tolist()), *ss.B[i].tolist()) for i in (4, 5))
        self._Lf, self._Lr = params.Lf, params.Lr
        self._ktf, self._ktr = params.ktf, params.ktr
        self._tire0_f, self._tire0_r = params.static_tire_front, params.static_tire_rear
        self._uf, self._ur = self._road_at(self.distance)
        self._x = (static_response(params, [self._uf, self._ur]).tolist() if settle else [0.0] * 8)
        self._update_acc()

    def _road_at(self, d: float) -> tuple[float, float]:
        xf = self.front_start + d
        return self.road.height_slope(xf)[0], self.road.height_slope(xf - self.wheelbase)[0]

    def _update_acc(self) -> None:
        x, uf, ur = self._x, self._uf, self._ur
        (a, b0, b1), (c, d0, d1) = self._acc_rows
        self._zsdd = sum(map(mul, a, x)) + b0 * uf + b1 * ur
        self._phidd = sum(map(mul, c, x)) + d0 * uf + d1 * ur

    def step(self, torque_front_nm: float = 0.0, torque_rear_nm: float = 0.0) -> None:
        """Advance one step of dt_s (see the class docstring for the exact sampling).

        The torques are those of the :class:`~pitch_sim_pkg.core.stepper.Stepper` protocol; the
        ride model has no brakes, so anything but 0 N m is an error, never silently ignored."""
        if torque_front_nm or torque_rear_nm:
            raise ParameterError(f"brake torques ({torque_front_nm:g}, {torque_rear_nm:g}) N m: the "
                                 "ride model (Eq. 1) has no brakes, only 0 is allowed")
        d = self.distance + self.speed * self.dt
        uf1, ur1 = self._road_at(d)
        x, uf, ur = self._x, self._uf, self._ur
        self._x = [sum(map(mul, phi, x)) + g00 * uf + g01 * ur + g10 * uf1 + g11 * ur1
                   for phi, g00, g01, g10, g11 in self._rows]
        self._uf, self._ur = uf1, ur1
        self.distance = d
        self.steps += 1
        self.time_s = self.steps * self.dt
        if not self.steps & 1023:
            self._x = [v if abs(v) > 1e-200 else 0.0 for v in self._x]
        self._update_acc()

    def run(self, n_steps: int) -> None:
        """Call :meth:`step` n_steps times."""
        for _ in range(int(n_steps)):
            self.step()

    # --- fields published by the vehicle node ---
    @property
    def stopped(self) -> bool:
        """Always False: at constant speed the ride model never stops."""
        return False

    @property
    def state(self) -> tuple[float, ...]:
        """[zs, φ, zuf, zur, żs, φ̇, żuf, żur] (SI)."""
        return tuple(self._x)

    bounce = property(lambda self: self._x[0], doc="zs (m)")
    pitch = property(lambda self: self._x[1], doc="φ, nose-down positive (rad)")
    unsprung_front = property(lambda self: self._x[2], doc="zuf (m)")
    unsprung_rear = property(lambda self: self._x[3], doc="zur (m)")
    bounce_rate = property(lambda self: self._x[4], doc="żs (m/s)")
    pitch_rate = property(lambda self: self._x[5], doc="φ̇ (rad/s)")
    bounce_accel = property(lambda self: self._zsdd, doc="z̈s (m/s²)")
    pitch_accel = property(lambda self: self._phidd, doc="φ̈ (rad/s²)")
    road_front = property(lambda self: self._uf, doc="road height under the front axle (m)")
    road_rear = property(lambda self: self._ur, doc="road height under the rear axle (m)")

    @property
    def deflection_front(self) -> float:
        """δf = zuf − (zs − Lf·φ), compression positive (m)."""
        x = self._x
        return x[2] - (x[0] - self._Lf * x[1])

    @property
    def deflection_rear(self) -> float:
        """δr = zur − (zs + Lr·φ), compression positive (m)."""
        x = self._x
        return x[3] - (x[0] + self._Lr * x[1])

    @property
    def tire_load_front(self) -> float:
        """Total front tire load static + ktf·(z0f − zuf) (N); may go negative (linear model)."""
        return self._tire0_f + self._ktf * (self._uf - self._x[2])

    @property
    def tire_load_rear(self) -> float:
        """Total rear tire load static + ktr·(z0r − zur) (N)."""
        return self._tire0_r + self._ktr * (self._ur - self._x[3])

    def outputs(self) -> list[float]:
        """The current values of ride_model.OUTPUT_NAMES (dynamic tire forces, not totals)."""
        x = self._x
        zsdd, phidd = self._zsdd, self._phidd
        L = self._Lf + self._Lr
        pts = [zsdd - (self._Lf - i * L / 4.0) * phidd for i in range(5)]
        return pts + [phidd, self._ktf * (self._uf - x[2]), self._ktr * (self._ur - x[3]),
                      self.deflection_front, self.deflection_rear, zsdd]
