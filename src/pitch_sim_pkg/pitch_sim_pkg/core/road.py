"""Road profiles: the ISO 8608 displacement PSD, synthesis of distance-indexed profiles, lookup.

ISO 8608 classes the roughness of a road by its one-sided displacement PSD in spatial frequency
n (cycle/m)::

    Gd(n) = Gd(n0) · (n / n0)^(−w),   n0 = 0.1 cycle/m,  w = 2 (waviness)

over the band 0.011–2.83 cycle/m. Class A has Gd(n0) = 16e-6 m³ and each next class (B, C, ...)
four times more. The paper (Sec. 3, Fig. 4) names three roads, smooth / medium / rough, without
coefficients; MODEL.md maps them to classes A / B / C.

A road is indexed by **distance**, not time, so the vehicle may change speed (braking).
Position convention used by every part of pitch_sim: the front axle is at road distance
``x_front = front_start + x`` where ``x`` is the distance travelled and ``front_start`` defaults
to the wheelbase (so the rear axle starts at road distance 0); the rear axle is at
``x_front − wheelbase``. One profile feeds both axles; at constant speed V this is the wheelbase
delay L/V of MODEL.md.

Outside the distances a :class:`SampledRoad` covers, :meth:`SampledRoad.height` and
:meth:`SampledRoad.height_slope` raise :class:`RoadRangeError` (a ``ValueError``): silently
clamping would feed a flat road into a simulation that believes it is rough. Ask
:meth:`SampledRoad.covers` first.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from typing import Union

import numpy as np

from .params import ParameterError

#: Reference spatial frequency of ISO 8608 (cycle/m).
N0 = 0.1
#: ISO 8608 band (cycle/m).
N_MIN = 0.011
N_MAX = 2.83
#: Gd(n0) in m³ of the ISO 8608 classes (lower bound of the class's geometric mean; A = 16e-6,
#: each next class ×4).
ROAD_CLASSES: dict[str, float] = {c: 16e-6 * 4.0 ** i for i, c in enumerate("ABCDEFGH")}
#: The paper's road names (Sec. 3) → ISO classes (MODEL.md's choice).
ROAD_ALIASES: dict[str, str] = {"smooth": "A", "medium": "B", "rough": "C"}
#: The three roads of the study, in the paper's order.
PAPER_ROADS: tuple[str, ...] = ("smooth", "medium", "rough")


class RoadRangeError(ValueError):
    """A distance outside the range a sampled road covers."""


def _finite_positive(name: str, value: float, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a number ({unit})") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(f"{name} = {v:g} {unit} is out of range: must be > 0 and finite")
    return v


@dataclass(frozen=True)
class RoadSpec:
    """An ISO 8608-type displacement PSD Gd(n) = gd_n0·(n/N0)^(−waviness) on [n_min, n_max].

    Attributes: ``gd_n0`` Gd(n0) (m³), ``waviness`` w (-, in (0, 5]), ``n_min``/``n_max`` band
    limits (cycle/m, 0 < n_min < n_max), ``name`` a label ("A", "medium", ...).
    """

    gd_n0: float
    waviness: float = 2.0
    n_min: float = N_MIN
    n_max: float = N_MAX
    name: str = ""

    def __post_init__(self) -> None:
        _finite_positive("gd_n0", self.gd_n0, "m^3")
        w = _finite_positive("waviness", self.waviness, "-")
        if w > 5.0:
            raise ParameterError(f"waviness = {w:g} is out of range: must be in (0, 5]")
        lo = _finite_positive("n_min", self.n_min, "cycle/m")
        hi = _finite_positive("n_max", self.n_max, "cycle/m")
        if not lo < hi:
            raise ParameterError(f"road band n_min = {lo:g} .. n_max = {hi:g} cycle/m is empty: "
                                 "need n_min < n_max")

    def psd(self, n: np.ndarray | float) -> np.ndarray:
        """Gd(n) in m³ (m²/(cycle/m)) at spatial frequencies ``n`` (cycle/m); 0 outside the band."""
        n = np.asarray(n, dtype=float)
        inside = (n >= self.n_min) & (n <= self.n_max)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = self.gd_n0 * (np.where(inside, n, N0) / N0) ** (-self.waviness)
        return np.where(inside, g, 0.0)

    def variance(self, a: np.ndarray | float | None = None,
                 b: np.ndarray | float | None = None) -> np.ndarray | float:
        """Exact elevation variance ∫ Gd(n) dn (m²) over the band, or over [a, b] ∩ band
        (vectorized over arrays ``a``, ``b`` in cycle/m)."""
        if a is None and b is None:
            a, b = self.n_min, self.n_max
            scalar = True
        else:
            scalar = np.ndim(a) == 0 and np.ndim(b) == 0
        lo = np.clip(np.asarray(a, dtype=float), self.n_min, self.n_max)
        hi = np.clip(np.asarray(b, dtype=float), self.n_min, self.n_max)
        hi = np.maximum(hi, lo)
        w = self.waviness
        if abs(w - 1.0) < 1e-12:
            v = self.gd_n0 * N0 * np.log(hi / lo)
        else:
            v = self.gd_n0 * N0 ** w * (lo ** (1.0 - w) - hi ** (1.0 - w)) / (w - 1.0)
        return float(v) if scalar else v


def road_class(name: str) -> str:
    """The ISO 8608 class letter of a road name: "smooth"/"medium"/"rough" -> "A"/"B"/"C",
    "a".."h" -> "A".."H"; ParameterError naming the allowed names otherwise."""
    key = str(name)
    cls = ROAD_ALIASES.get(key.lower(), key.upper() if len(key) == 1 else key)
    if cls not in ROAD_CLASSES:
        allowed = ", ".join(list(ROAD_ALIASES) + list(ROAD_CLASSES))
        raise ParameterError(f"unknown road {name!r}; allowed: {allowed}")
    return cls


def road_spec(name: str) -> RoadSpec:
    """The ISO 8608 spec named ``name``: "smooth"/"medium"/"rough" or a class "A".."H"."""
    return RoadSpec(gd_n0=ROAD_CLASSES[road_class(name)], name=str(name))


@dataclass(frozen=True, eq=False)
class SampledRoad:
    """A road profile sampled at uniform ``spacing`` (m) from ``start_distance`` (m).

    ``elevation[i]`` (m) is the height at ``start_distance + i·spacing``; between samples the
    profile is linear. ``seed`` records how a synthesized road was made (0 for measured roads).
    """

    start_distance: float
    spacing: float
    elevation: np.ndarray
    name: str = ""
    seed: int = 0
    _values: list = field(default=None, init=False, repr=False, compare=False)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        elev = np.array(self.elevation, dtype=float)  # a private copy: the road stays immutable
        if elev.ndim != 1 or elev.size < 2:
            raise ParameterError(f"road elevation must be a 1-D array of >= 2 samples, got shape {elev.shape}")
        if not np.all(np.isfinite(elev)):
            raise ParameterError("road elevation holds NaN or inf")
        _finite_positive("spacing", self.spacing, "m")
        if not math.isfinite(float(self.start_distance)):
            raise ParameterError(f"start_distance = {self.start_distance!r} m must be finite")
        elev.setflags(write=False)
        object.__setattr__(self, "elevation", elev)
        object.__setattr__(self, "start_distance", float(self.start_distance))
        object.__setattr__(self, "spacing", float(self.spacing))
        # Python floats for the scalar hot path (indexing a list is ~5× faster than an ndarray).
        object.__setattr__(self, "_values", elev.tolist())

    @property
    def end_distance(self) -> float:
        """Last covered road distance (m)."""
        return self.start_distance + (self.elevation.size - 1) * self.spacing

    @property
    def length(self) -> float:
        """Covered length end_distance − start_distance (m)."""
        return (self.elevation.size - 1) * self.spacing

    def covers(self, x0: float, x1: float | None = None) -> bool:
        """True if every road distance in [min(x0, x1), max(x0, x1)] (m) is covered."""
        if x1 is None:
            x1 = x0
        lo, hi = (x0, x1) if x0 <= x1 else (x1, x0)
        tol = 1e-9 * self.spacing
        return lo >= self.start_distance - tol and hi <= self.end_distance + tol

    def _range_error(self, x: float) -> RoadRangeError:
        return RoadRangeError(f"road distance {x:.6g} m is outside the covered range "
                              f"[{self.start_distance:.6g}, {self.end_distance:.6g}] m")

    def height(self, x: np.ndarray | float) -> np.ndarray:
        """Elevation (m) at road distances ``x`` (m), linear between samples (vectorized)."""
        xa = np.asarray(x, dtype=float)
        s = (xa - self.start_distance) / self.spacing
        last = self.elevation.size - 1
        if xa.size:
            smin, smax = float(np.min(s)), float(np.max(s))
            if not (smin >= -1e-9 and smax <= last + 1e-9):
                bad = float(np.min(xa)) if smin < -1e-9 else float(np.max(xa))
                raise self._range_error(bad)
        i = np.clip(np.floor(s).astype(np.int64), 0, last - 1)
        frac = s - i
        e = self.elevation
        return e[i] + frac * (e[i + 1] - e[i])

    def height_slope(self, x: float) -> tuple[float, float]:
        """(elevation m, slope dz/dx) at one road distance ``x`` (m): the per-step scalar path.

        The slope is that of the segment right of ``x`` (left of it at the very end).
        """
        s = (x - self.start_distance) / self.spacing
        v = self._values
        last = len(v) - 1
        if not (-1e-9 <= s <= last + 1e-9):
            raise self._range_error(x)
        i = int(s)
        if i >= last:
            i = last - 1
        elif i < 0:
            i = 0
        z0 = v[i]
        dz = v[i + 1] - z0
        return z0 + (s - i) * dz, dz / self.spacing


@dataclass(frozen=True)
class FlatRoad:
    """A level road at elevation 0 everywhere: same protocol as :class:`SampledRoad`."""

    name: str = "flat"
    seed: int = 0
    start_distance: float = -math.inf
    end_distance: float = math.inf

    def covers(self, x0: float, x1: float | None = None) -> bool:  # noqa: ARG002 - protocol
        """Always True: a flat road is everywhere."""
        return True

    def height(self, x: np.ndarray | float) -> np.ndarray:
        """Zeros shaped like ``x`` (m)."""
        return np.zeros_like(np.asarray(x, dtype=float))

    def height_slope(self, x: float) -> tuple[float, float]:  # noqa: ARG002 - protocol
        """(0.0, 0.0)."""
        return 0.0, 0.0


Road = Union[SampledRoad, FlatRoad]


def synthesize(spec: RoadSpec, length_m: float, spacing_m: float = 0.05, seed: int = 0,
               start_distance: float = 0.0, period_m: float | None = None) -> SampledRoad:
    """A random profile with PSD ``spec`` covering ``length_m`` metres from ``start_distance``.

    Method: the profile is a sum of cosines on the FFT grid n_k = k/(N·spacing) with
    deterministic amplitudes √(2·∫Gd over the bin's cell) and phases uniform on [0, 2π) from
    ``numpy.random.default_rng(seed)``, summed by one inverse real FFT. Its periodogram equals
    the target in every bin of the band (no spectral scatter; Gaussian by the central limit
    theorem) and its variance equals ``spec.variance()``. Same seed (and numpy) → same road,
    bit for bit.

    The profile is periodic. By default its period N·spacing just exceeds ``length_m`` (the N
    samples cover (N − 1)·spacing ≥ length_m). With ``period_m`` the period is exactly
    ``period_m`` (spacing reduced to period_m/N, N = ⌈period_m/spacing_m⌉) and the period is
    repeated to cover ``length_m``: a record that spans exactly one period then holds every
    frequency bin exactly once, so time averages over it carry no sampling scatter.
    """
    length = _finite_positive("length_m", length_m, "m")
    dx = _finite_positive("spacing_m", spacing_m, "m")
    if dx > 0.5 / spec.n_max:
        raise ParameterError(f"spacing_m = {dx:g} m is too coarse for n_max = {spec.n_max:g} cycle/m: "
                             f"must be <= {0.5 / spec.n_max:g} m (Nyquist)")
    seed = int(seed)
    if seed < 0:
        raise ParameterError(f"seed = {seed} is out of range: must be >= 0")
    if period_m is None:
        n_period = int(math.ceil(length / dx - 1e-9)) + 1
        n_total = n_period
    else:
        period = _finite_positive("period_m", period_m, "m")
        n_period = int(math.ceil(period / dx - 1e-9))
        dx = period / n_period
        n_total = int(math.ceil(length / dx - 1e-9)) + 1
    if n_period < 2:
        raise ParameterError(f"road length {length:g} m holds fewer than 2 samples at {dx:g} m spacing")
    dn = 1.0 / (n_period * dx)
    n = np.arange(n_period // 2 + 1) * dn
    # Each bin carries the exact PSD integral over its cell [n_k − Δn/2, n_k + Δn/2] ∩ band, so
    # the record's variance equals spec.variance() and the band edges are not smeared by a bin.
    power = spec.variance(n - 0.5 * dn, n + 0.5 * dn)
    power[0] = 0.0
    if n_period % 2 == 0:
        power[-1] = 0.0  # the Nyquist bin has no phase freedom; the band is far below it anyway
    amp = np.sqrt(2.0 * power)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=n.size)
    spectrum = (0.5 * n_period) * amp * np.exp(1j * phase)
    z = np.fft.irfft(spectrum, n=n_period)
    if n_total != n_period:
        z = np.resize(z, n_total)  # repeats the period
    return SampledRoad(start_distance=float(start_distance), spacing=dx, elevation=z,
                       name=spec.name, seed=seed)


def road_for_run(spec: RoadSpec | str, travel_m: float, wheelbase_m: float,
                 spacing_m: float = 0.05, seed: int = 0, front_start: float | None = None) -> SampledRoad:
    """A synthesized road long enough for ``travel_m`` metres of travel with the position convention.

    Covers road distances [0, front_start + travel_m] (front_start defaults to the wheelbase), so
    both axles stay on it (the rear axle starts at front_start − wheelbase ≥ 0).
    """
    if isinstance(spec, str):
        spec = road_spec(spec)
    fs = wheelbase_m if front_start is None else front_start
    if fs < wheelbase_m:
        raise ParameterError(f"front_start = {fs:g} m must be >= the wheelbase {wheelbase_m:g} m "
                             "(the rear axle must start on the road)")
    return synthesize(spec, fs + travel_m + 2.0 * spacing_m, spacing_m, seed, 0.0)


def load_csv(path: str, spacing_m: float | None = None) -> SampledRoad:
    """A measured road from a CSV file of ``distance,elevation`` rows (m, m; header optional).

    Distances must be strictly increasing; the profile is resampled linearly to a uniform
    spacing (``spacing_m``, default the median spacing of the file). Errors: ParameterError.
    """
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except OSError as exc:
        raise ParameterError(f"cannot read road file {path!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ParameterError(f"road file {path!r} is not a text CSV file") from None
    data = []
    for lineno, row in enumerate(rows, start=1):
        if len(row) < 2:
            raise ParameterError(f"road file {path!r} line {lineno}: need 2 columns distance,elevation")
        try:
            data.append((float(row[0]), float(row[1])))
        except ValueError:
            if lineno == 1 and not data:
                continue  # header
            raise ParameterError(f"road file {path!r} line {lineno}: {row[0]!r},{row[1]!r} "
                                 "is not a pair of numbers") from None
    if len(data) < 2:
        raise ParameterError(f"road file {path!r} holds fewer than 2 samples")
    arr = np.array(data)
    x, z = arr[:, 0], arr[:, 1]
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"road file {path!r} holds NaN or inf")
    if not np.all(np.diff(x) > 0):
        k = int(np.argmax(np.diff(x) <= 0)) + 2
        raise ParameterError(f"road file {path!r}: distances must be strictly increasing (row {k})")
    dx = float(np.median(np.diff(x))) if spacing_m is None else _finite_positive("spacing_m", spacing_m, "m")
    n_points = int(math.floor((x[-1] - x[0]) / dx + 1e-9)) + 1
    if n_points < 2:
        raise ParameterError(f"spacing_m = {dx:g} m is longer than the road in {path!r}")
    xs = x[0] + np.arange(n_points) * dx
    name = str(path).rsplit("/", 1)[-1]
    return SampledRoad(start_distance=float(x[0]), spacing=dx, elevation=np.interp(xs, x, z),
                       name=name, seed=0)


@dataclass(frozen=True, eq=False)
class PsdCheck:
    """Synthesized (or measured) PSD against a target, in octave bands of the target's band.

    Arrays per band: ``band_lo``/``band_hi`` (cycle/m), ``measured``/``target`` band variance
    (m²), ``ratio`` measured/target. ``variance_measured``/``variance_target`` over the whole
    band (m²); ``max_db_error`` the largest |10·log10(ratio)|.
    """

    band_lo: np.ndarray
    band_hi: np.ndarray
    measured: np.ndarray
    target: np.ndarray
    ratio: np.ndarray
    variance_measured: float
    variance_target: float
    max_db_error: float


def psd_check(road: SampledRoad, spec: RoadSpec) -> PsdCheck:
    """Compare the periodogram of ``road`` with ``spec`` in octave bands over spec's band.

    The periodogram of the whole (mean-removed) record is summed over each band, so a road
    synthesized by :func:`synthesize` matches to rounding; a measured road shows its own
    spread. Bands are octaves from n_min (the last one ends at n_max).
    """
    z = np.asarray(road.elevation, dtype=float)
    z = z - z.mean()
    n_fft = z.size
    dn = 1.0 / (n_fft * road.spacing)
    spec_z = np.fft.rfft(z)
    n = np.arange(spec_z.size) * dn
    # One-sided variance per bin: 2|Z_k|²/N² (the DC and Nyquist bins once).
    var_bin = 2.0 * np.abs(spec_z) ** 2 / n_fft ** 2
    var_bin[0] /= 2.0
    if n_fft % 2 == 0:
        var_bin[-1] /= 2.0
    edges = [spec.n_min]
    while edges[-1] * 2.0 < spec.n_max * (1 - 1e-9):
        edges.append(edges[-1] * 2.0)
    edges.append(spec.n_max)
    lo, hi = np.array(edges[:-1]), np.array(edges[1:])
    measured = np.empty(lo.size)
    target = np.empty(lo.size)
    for b, (a, c) in enumerate(zip(lo, hi)):
        # A bin belongs to the band holding most of its cell [n − Δn/2, n + Δn/2]; each once.
        sel = (n >= a - 0.5 * dn) & ((n < c - 0.5 * dn) if b < lo.size - 1 else (n <= c + 0.5 * dn))
        measured[b] = var_bin[sel].sum()
        target[b] = spec.variance(a, c)
    ratio = np.divide(measured, target, out=np.full(lo.size, np.nan), where=target > 0)
    finite = ratio[np.isfinite(ratio) & (ratio > 0)]
    max_db = float(np.max(np.abs(10.0 * np.log10(finite)))) if finite.size else math.inf
    sel = (n >= spec.n_min - 0.5 * dn) & (n <= spec.n_max + 0.5 * dn)
    return PsdCheck(lo, hi, measured, target, ratio, float(var_bin[sel].sum()), spec.variance(), max_db)


def axle_positions(distance: np.ndarray | float, wheelbase: float,
                   front_start: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Road distances (m) of the front and rear axles after ``distance`` metres of travel.

    The module's position convention: x_front = front_start + distance (front_start defaults to
    the wheelbase), x_rear = x_front − wheelbase.
    """
    fs = wheelbase if front_start is None else front_start
    xf = np.asarray(distance, dtype=float) + fs
    return xf, xf - wheelbase
