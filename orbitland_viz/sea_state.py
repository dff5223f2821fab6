"""A sea state and the deck motion it causes: the scenario group ``sea`` (docs/deck.md).

:class:`Sea` is the configuration (validated like every scenario group);
:func:`wave_components` draws the seeded random-phase superposition over its spectrum
(:mod:`orbitland_viz.wave_spectra`); :func:`deck_motion` maps it through the vessel's
RAOs (:mod:`orbitland_viz.vessels`) to the landing pad's surge, sway and heave and the
hull's roll and pitch, with their first and second time derivatives, at any times.

The superposition. The band [0.5 ωp, 6 ωp] is cut into ``n_components`` bins of equal
width Δω; each component sits at a seeded uniform place inside its bin (so no common
period: the record never repeats) with a seeded uniform phase ε_i and the amplitude
a_i = √(2 S(ω_i) Δω). The wave at the centre of gravity is η(t) = Σ a_i cos(ω_i t + ε_i)
and a response with RAO H is Σ a_i |H(ω_i)| cos(ω_i t + ε_i + arg H(ω_i)); its variance
over a long record is Σ a_i² |H(ω_i)|² / 2, a stratified estimate of ∫ |H|² S dω. The
band holds all of Pierson-Moskowitz' energy but exp(−5/4 · 16) ≈ 2·10⁻⁹ below and
1 − exp(−5/4 / 6⁴) ≈ 10⁻³ above (its cumulative energy is exp(−5/4 (ωp/ω)⁴)); JONSWAP is
narrower still, and the hull filters the short waves out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import vessels, wave_spectra
from .physics import G

__all__ = [
    "BAND",
    "MAX_STEEPNESS",
    "MOTION_NAMES",
    "TO_DECK_FRAME",
    "Sea",
    "SeaMotion",
    "WaveComponents",
    "deck_motion",
    "response_coefficients",
    "wave_components",
    "wave_elevation",
]

#: The band of the components, in units of ωp.
BAND = (0.5, 6.0)
#: The largest sea steepness 2π Hs / (g Tp²) (DNV-RP-C205 §3.5.5: steeper seas break).
MAX_STEEPNESS = 1.0 / 15.0
#: The five motions of :class:`SeaMotion`, in its order.
MOTION_NAMES = ("surge", "sway", "heave", "roll", "pitch")


@dataclass(frozen=True)
class Sea:
    """A long-crested sea state and the vessel that carries the landing pad (issue 28 §3).

    ``enabled = false`` (the default) leaves the paper's plate untouched. The spectrum is
    ``"jonswap"`` (with peak enhancement ``gamma``) or ``"pierson-moskowitz"``
    (Bretschneider, γ ignored), of significant height Hs = ``significant_height`` (m) and
    peak period Tp = ``peak_period`` (s). ``heading`` (deg) is the direction the waves
    travel towards, from the bow: 180 = head seas, 90 = beam seas from starboard.
    ``vessel`` names a hull of :data:`orbitland_viz.vessels.VESSELS`. ``seed`` draws the
    components' frequencies and phases; ``n_components`` is their number.
    ``attitude_noise`` (deg) is σ of the deck's measured roll and pitch (a motion reference
    unit's; the heave's σ is ``estimation.measurement_noise``, docs/deck.md).

    The defaults are Bales' North Atlantic sea state 3 (Hs 0.88 m, modal period 7.5 s).
    """

    enabled: bool = False
    significant_height: float = 0.88
    peak_period: float = 7.5
    spectrum: str = "jonswap"
    gamma: float = 3.3
    heading: float = 180.0
    vessel: str = "patrol-30"
    seed: int = 0
    n_components: int = 256
    attitude_noise: float = 0.06

    def __post_init__(self) -> None:
        # scenario imports this module for its group table; its checks are imported here,
        # at validation time, so the import graph stays one-way.
        from .scenario import ScenarioError, _boolean, _choice, _integer, _number, _set

        _set(self, "enabled", _boolean("sea.enabled", self.enabled))
        _set(self, "peak_period", _number("sea.peak_period", self.peak_period, 2.0, 25.0,
                                          why=" s"))
        _set(self, "significant_height", _number(
            "sea.significant_height", self.significant_height, 0.0, 8.0, lo_open=True,
            why=" m"))
        steepness = 2.0 * math.pi * self.significant_height / (G * self.peak_period**2)
        if steepness > MAX_STEEPNESS:
            hs_max = MAX_STEEPNESS * G * self.peak_period**2 / (2.0 * math.pi)
            raise ScenarioError(
                "sea.significant_height", self.significant_height,
                f"with sea.peak_period = {self.peak_period:g} s the sea steepness "
                f"2π·Hs/(g·Tp²) = {steepness:.3f} exceeds 1/15 (such seas break; the linear "
                f"wave model does not hold): Hs must be at most {hs_max:.3g} m, or Tp longer")
        _set(self, "spectrum", _choice("sea.spectrum", self.spectrum, wave_spectra.SPECTRA))
        _set(self, "gamma", _number("sea.gamma", self.gamma, 1.0, 7.0,
                                    why=" (JONSWAP's peak enhancement; 1 is Pierson-Moskowitz)"))
        _set(self, "heading", _number("sea.heading", self.heading, -360.0, 360.0,
                                      why=" deg (180 = head seas)"))
        _set(self, "vessel", _choice("sea.vessel", self.vessel, vessels.names()))
        _set(self, "seed", _integer("sea.seed", self.seed, 0, 2**32 - 1))
        _set(self, "n_components", _integer("sea.n_components", self.n_components, 1, 1024))
        _set(self, "attitude_noise", _number(
            "sea.attitude_noise", self.attitude_noise, 0.0, 5.0,
            why=" deg, σ of the deck's measured roll and pitch"))

    @property
    def peak_frequency(self) -> float:
        """ωp = 2π/Tp, rad/s."""
        return 2.0 * math.pi / self.peak_period

    def spectral_density(self, omega: ArrayLike) -> NDArray[np.float64]:
        """S(ω) of this sea, m²·s/rad."""
        return wave_spectra.spectrum(self.spectrum, omega, self.significant_height,
                                     self.peak_period, self.gamma)


class WaveComponents(NamedTuple):
    """The random-phase superposition: η(t) = Σ amplitude_i cos(omega_i t + phase_i)."""

    omega: NDArray[np.float64]      #: rad/s, increasing, one per bin
    amplitude: NDArray[np.float64]  #: m, √(2 S(ω_i) Δω)
    phase: NDArray[np.float64]      #: rad, in [0, 2π)
    bin_width: float                #: Δω, rad/s


class SeaMotion(NamedTuple):
    """The deck's motion at each time, in the deck's frame of ``platform`` (docs/deck.md §1)
    with the bow along +x: the pad's surge along x, sway along the paper's y (to
    starboard) and heave up (m, about its mean place); the hull's roll, positive raising
    the port side (−y), and pitch, positive raising the bow (+x) (rad, the signs of
    ``platform.roll_amplitude`` and ``platform.pitch_amplitude``); with their rates
    (per s) and accelerations (per s²)."""

    surge: NDArray[np.float64]
    sway: NDArray[np.float64]
    heave: NDArray[np.float64]
    roll: NDArray[np.float64]
    pitch: NDArray[np.float64]
    surge_rate: NDArray[np.float64]
    sway_rate: NDArray[np.float64]
    heave_rate: NDArray[np.float64]
    roll_rate: NDArray[np.float64]
    pitch_rate: NDArray[np.float64]
    surge_acceleration: NDArray[np.float64]
    sway_acceleration: NDArray[np.float64]
    heave_acceleration: NDArray[np.float64]
    roll_acceleration: NDArray[np.float64]
    pitch_acceleration: NDArray[np.float64]


def wave_components(sea: Sea) -> WaveComponents:
    """The seeded components over ``BAND`` (module docstring); the same seed, the same sea."""
    wp = sea.peak_frequency
    lo, hi = BAND[0] * wp, BAND[1] * wp
    n = sea.n_components
    width = (hi - lo) / n
    rng = np.random.default_rng(sea.seed)
    jitter = rng.random(n)
    phase = rng.random(n) * 2.0 * math.pi
    omega = lo + (np.arange(n) + jitter) * width
    amplitude = np.sqrt(2.0 * sea.spectral_density(omega) * width)
    return WaveComponents(omega, amplitude, phase, width)


#: From the seakeeping frame of :mod:`~orbitland_viz.vessels` (y to port, pitch bow down)
#: to the deck's frame of :class:`SeaMotion` (y to starboard, pitch bow up): surge,
#: heave and roll keep their signs.
TO_DECK_FRAME = (1.0, -1.0, 1.0, 1.0, -1.0)


def response_coefficients(sea: Sea) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """(ω (K,), c (5, K)): motion j of :class:`SeaMotion` is Re Σ_i c[j, i] e^{iω_i t}
    (in the order of MOTION_NAMES, in the deck's frame)."""
    comp = wave_components(sea)
    h = vessels.rao(vessels.get(sea.vessel), comp.omega, sea.heading)
    wave = comp.amplitude * np.exp(1j * comp.phase)
    return comp.omega, np.stack([sign * wave * r for sign, r in zip(TO_DECK_FRAME, h,
                                                                    strict=True)])


#: Samples per block of the uniform-grid evaluation, and the bytes one pass may hold.
_BLOCK = 256
_PASS_BYTES = 32 * 2**20


def _synthesize(t: NDArray[np.float64], omega: NDArray[np.float64],
                coeffs: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Re Σ_i coeffs[i, m] e^{iω_i t_n}, (N, M), for coeffs (K, M).

    On a uniform grid t_n = t_0 + n Δt, e^{iω(t_b + τ_j)} = e^{iω t_b} e^{iω τ_j} splits
    into block starts t_b and offsets τ_j inside a block: two small tables of complex
    exponentials and one real matrix product, instead of N·K exponentials (60 s at 1 kHz
    with 256 components: tens of ms against ~0.8 s).
    """
    n, k, m = t.size, omega.size, coeffs.shape[1]
    out = np.empty((n, m))
    if n == 0:
        return out
    dt = (t[-1] - t[0]) / (n - 1) if n > 1 else 0.0
    uniform = n > 2 * _BLOCK and np.allclose(
        t, t[0] + dt * np.arange(n), rtol=0.0, atol=1e-9 * max(1.0, abs(t[-1])))
    if not uniform:
        step = max(1, _PASS_BYTES // (16 * k))
        for a in range(0, n, step):
            e = np.exp(1j * np.outer(t[a:a + step], omega))
            out[a:a + step] = e.real @ coeffs.real - e.imag @ coeffs.imag
        return out
    offsets = np.exp(1j * np.outer(dt * np.arange(_BLOCK), omega))          # (B, K)
    n_blocks = -(-n // _BLOCK)
    per_pass = max(1, _PASS_BYTES // (16 * k * m))
    for b0 in range(0, n_blocks, per_pass):
        b1 = min(n_blocks, b0 + per_pass)
        starts = np.exp(1j * np.outer(t[0] + dt * _BLOCK * np.arange(b0, b1), omega))
        w = starts.T[:, :, None] * coeffs[:, None, :]                       # (K, b, M)
        w = w.reshape(k, -1)
        x = offsets.real @ w.real - offsets.imag @ w.imag                   # (B, b·M)
        x = x.reshape(_BLOCK, b1 - b0, m).transpose(1, 0, 2).reshape(-1, m)
        lo = b0 * _BLOCK
        out[lo:min(n, b1 * _BLOCK)] = x[: min(n, b1 * _BLOCK) - lo]
    return out


def _times(t: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError("t must be finite times (s)")
    return arr.reshape(-1)


def deck_motion(sea: Sea, t: ArrayLike) -> SeaMotion:
    """The pad's surge, sway, heave and the hull's roll, pitch at times ``t`` (s), with their
    first and second derivatives: 15 arrays shaped like ``t`` (a number gives 0-d arrays).
    A uniform 1-D grid is evaluated by a block factorization: 60 s at 1 kHz in tens of ms.

    Exact derivatives of the superposition (iω and −ω² on each component), not finite
    differences. The motion does not depend on ``sea.enabled``: the caller decides."""
    shape = np.shape(t)
    times = _times(t)
    omega, c = response_coefficients(sea)
    iw = 1j * omega
    coeffs = np.concatenate([c, c * iw, c * iw**2]).T                     # (K, 15)
    x = _synthesize(times, omega, coeffs)
    return SeaMotion(*(x[:, j].reshape(shape) for j in range(15)))


def wave_elevation(sea: Sea, t: ArrayLike) -> NDArray[np.float64]:
    """η(t) (m) at the centre of gravity: the undisturbed wave the RAOs respond to."""
    shape = np.shape(t)
    comp = wave_components(sea)
    coeffs = (comp.amplitude * np.exp(1j * comp.phase))[:, None]
    return _synthesize(_times(t), comp.omega, coeffs)[:, 0].reshape(shape)

