"""Exact frequency-domain rms of the ride outputs on a random road, with the wheelbase delay.

For a vehicle at constant speed V on a road with displacement PSD Gd(n) (one profile for both
axles, rear input delayed by L/V), every linear output y with transfer functions H_f, H_r from
the front and rear road inputs has (MODEL.md)::

    rms² = ∫ |H_f(ω) + H_r(ω)·e^(−j·2π·n·L)|² · Gd(n) dn,   ω = 2π·V·n,

over the road band [n_min, n_max] — the temporal form ∫ … G(f) df with G(f) = Gd(f/V)/V,
written in spatial frequency n = f/V so that one grid serves all speeds. The integral is
evaluated by composite Gauss–Legendre quadrature in ln n (``n_panels`` panels of ``order``
nodes), converged to ~1e-10 relative at the defaults for the paper's vehicles (tested against
adaptive quadrature of an independently built state-space response).

Vectorized: many (vehicle, speed, road) cases are solved in one batched linear solve.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .params import ParameterError, VehicleParams
from .ride_model import OUTPUT_NAMES, stacked
from .road import RoadSpec


def _gauss_log_grid(n_min: np.ndarray, n_max: np.ndarray, n_panels: int, order: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Nodes n (cases, q) and weights w with ∫ f(n) dn ≈ Σ w·f(n) over [n_min, n_max]."""
    x, wx = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, 1.0, n_panels + 1)
    mid = 0.5 * (edges[:-1] + edges[1:])
    half = 0.5 * (edges[1:] - edges[:-1])
    t = (mid[:, None] + half[:, None] * x[None, :]).ravel()  # in [0, 1]
    wt = (half[:, None] * wx[None, :]).ravel()
    lo, hi = np.log(n_min)[:, None], np.log(n_max)[:, None]
    n = np.exp(lo + (hi - lo) * t[None, :])
    w = (hi - lo) * wt[None, :] * n  # dn = n d(ln n)
    return n, w


def _broadcast_cases(params, speeds_mps, specs) -> tuple[list, np.ndarray, list]:
    params = [params] if isinstance(params, VehicleParams) else list(params)
    specs = [specs] if isinstance(specs, RoadSpec) else list(specs)
    speeds = np.atleast_1d(np.asarray(speeds_mps, dtype=float))
    n = max(len(params), len(specs), speeds.size)
    for name, seq in (("params", params), ("specs", specs), ("speeds", speeds)):
        if len(seq) not in (1, n):
            raise ParameterError(f"{name} has {len(seq)} entries; expected 1 or {n}")
    params = params * n if len(params) == 1 else params
    specs = specs * n if len(specs) == 1 else specs
    speeds = np.broadcast_to(speeds, (n,)).copy()
    bad = ~(np.isfinite(speeds) & (speeds > 0))
    if bad.any():
        raise ParameterError(f"speed = {speeds[bad][0]:g} m/s is out of range: must be > 0 "
                             "for a random-road response")
    return params, speeds, specs


def transfer_functions(params: Sequence[VehicleParams], omega: np.ndarray) -> np.ndarray:
    """Complex H (cases, q, outputs, 2) from [z0f, z0r] to every output at ω (cases, q) rad/s."""
    s = stacked(params)
    w = omega[..., None, None]
    Z = s["K"][:, None] - w ** 2 * s["M"][:, None] + 1j * w * s["C"][:, None]
    Q = np.linalg.solve(Z, np.broadcast_to(s["Kin"][:, None].astype(complex), Z.shape[:-1] + (2,)))
    H = (s["Yq"][:, None] - w ** 2 * s["Ya"][:, None]) @ Q + s["Yu"][:, None]
    return H


def rms_frequency(params: Sequence[VehicleParams] | VehicleParams, speeds_mps, specs,
                  n_panels: int = 48, order: int = 12, chunk: int = 16) -> np.ndarray:
    """rms of every output (cases, len(OUTPUT_NAMES)) in SI units, by the exact integral.

    ``params``, ``speeds_mps`` (m/s, > 0) and ``specs`` are sequences of one common length
    (or length 1, broadcast): case i is vehicle params[i] at speeds_mps[i] on specs[i].
    """
    params, speeds, specs = _broadcast_cases(params, speeds_mps, specs)
    # Cases that differ only in the road class share their transfer functions (same vehicle,
    # speed and band): solve each unique one once.
    keys = [(p, float(v), sp.n_min, sp.n_max) for p, v, sp in zip(params, speeds, specs)]
    unique: dict = {}
    for k in keys:
        unique.setdefault(k, len(unique))
    ukeys = list(unique)
    up = [k[0] for k in ukeys]
    uv = np.array([k[1] for k in ukeys])
    n, w = _gauss_log_grid(np.array([k[2] for k in ukeys]), np.array([k[3] for k in ukeys]),
                           n_panels, order)
    G2 = np.empty((len(ukeys), n.shape[1], len(OUTPUT_NAMES)))
    for a in range(0, len(ukeys), chunk):  # chunks keep the batched solve in cache
        b = min(a + chunk, len(ukeys))
        H = transfer_functions(up[a:b], 2 * np.pi * uv[a:b, None] * n[a:b])
        wheelbase = np.array([p.wheelbase for p in up[a:b]])
        delay = np.exp(-2j * np.pi * n[a:b] * wheelbase[:, None])
        G = H[..., 0] + H[..., 1] * delay[..., None]
        G2[a:b] = G.real ** 2 + G.imag ** 2
    idx = np.array([unique[k] for k in keys])
    gd = np.stack([sp.psd(n[i]) for i, sp in zip(idx, specs)])
    ms = np.einsum("cq,cqo->co", w[idx] * gd, G2[idx])
    return np.sqrt(ms)


def rms_frequency_dict(params: Sequence[VehicleParams] | VehicleParams, speeds_mps, specs,
                       **kw) -> list[dict[str, float]]:
    """:func:`rms_frequency` as one dict per case, keyed by OUTPUT_NAMES."""
    r = rms_frequency(params, speeds_mps, specs, **kw)
    return [dict(zip(OUTPUT_NAMES, map(float, row))) for row in r]
