"""One-sided wave spectra S(ω) of a sea state, in m²·s/rad, from Hs and Tp (docs/deck.md).

- Pierson-Moskowitz in the two-parameter form of Bretschneider (the "modified PM" of
  ITTC and DNV-RP-C205 §3.5.5):
  S_PM(ω) = 5/16 · Hs² · ωp⁴ · ω⁻⁵ · exp(−5/4 · (ωp/ω)⁴), ωp = 2π/Tp.
  Its zeroth moment m0 = ∫S dω is exactly Hs²/16 (substitute u = 5/4 (ωp/ω)⁴), its
  cumulative energy below ω is exactly exp(−5/4 (ωp/ω)⁴), and it peaks at ωp.
- JONSWAP: S_J(ω) = S_PM(ω) · γ^r(ω) / C(γ), r = exp(−(ω − ωp)² / (2 σ² ωp²)),
  σ = 0.07 below ωp and 0.09 above. C(γ) is the exact normalization that keeps
  m0 = Hs²/16 (integrated once per γ; DNV's approximation 1/C ≈ 1 − 0.287 ln γ is within
  a few per cent of it). γ = 1 is Pierson-Moskowitz; γ = 3.3 the mean JONSWAP peak.

The sea is long-crested (no directional spreading): one heading for all components.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

__all__ = ["SPECTRA", "jonswap", "jonswap_normalization", "pierson_moskowitz", "spectrum"]

#: The spectrum names a sea state may use (``Sea.spectrum``).
SPECTRA = ("jonswap", "pierson-moskowitz")
#: JONSWAP's peak widths below and above ωp.
SIGMA_LOW, SIGMA_HIGH = 0.07, 0.09


def pierson_moskowitz(omega: ArrayLike, hs: float, tp: float) -> NDArray[np.float64]:
    """Bretschneider's S(ω) (m²·s/rad) at ``omega`` (rad/s) for Hs (m) and Tp (s); 0 at ω ≤ 0."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    out = np.zeros_like(w)
    pos = w > 0.0
    x = wp / w[pos]
    out[pos] = 5.0 / 16.0 * hs**2 / wp * x**5 * np.exp(-1.25 * x**4)
    return out


def _peak_shape(x: NDArray[np.float64], gamma: float) -> NDArray[np.float64]:
    """γ^r at x = ω/ωp."""
    sigma = np.where(x <= 1.0, SIGMA_LOW, SIGMA_HIGH)
    return gamma ** np.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2))


@functools.lru_cache(maxsize=64)
def jonswap_normalization(gamma: float) -> float:
    """C(γ) = 16 ∫ ŝ(x) γ^r(x) dx with ŝ the unit-Hs PM shape in x = ω/ωp: S_J = S_PM γ^r / C."""
    if gamma == 1.0:
        return 1.0

    def f(x: float) -> float:
        xa = np.array([x])
        return float(5.0 / 16.0 * x**-5 * math.exp(-1.25 * x**-4) * _peak_shape(xa, gamma)[0])

    # The peak (width ~0.1 around x = 1) is split off so quad resolves it; below x = 0.2
    # the shape is below e^-780.
    parts = [integrate.quad(f, a, b, epsabs=0.0, epsrel=1e-12, limit=200)[0]
             for a, b in ((0.2, 0.8), (0.8, 1.0), (1.0, 1.3), (1.3, 3.0))]
    tail = integrate.quad(f, 3.0, np.inf, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    return 16.0 * (sum(parts) + tail)


def jonswap(omega: ArrayLike, hs: float, tp: float, gamma: float = 3.3) -> NDArray[np.float64]:
    """JONSWAP S(ω) (m²·s/rad) with peak enhancement γ, normalized to m0 = Hs²/16."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    return (pierson_moskowitz(w, hs, tp) * _peak_shape(w / wp, gamma)
            / jonswap_normalization(float(gamma)))


def spectrum(name: str, omega: ArrayLike, hs: float, tp: float,
             gamma: float = 3.3) -> NDArray[np.float64]:
    """S(ω) of the named spectrum (one of :data:`SPECTRA`); ``gamma`` is used by JONSWAP only."""
    if name == "jonswap":
        return jonswap(omega, hs, tp, gamma)
    if name == "pierson-moskowitz":
        return pierson_moskowitz(omega, hs, tp)
    raise ValueError(f"unknown spectrum {name!r}; known: {', '.join(SPECTRA)}")
