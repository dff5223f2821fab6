"""Small vessels and their response amplitude operators (RAOs), in closed form (docs/deck.md).

Each vessel of :data:`VESSELS` is described by its main dimensions; :func:`rao` turns
them into the complex RAOs of the landing pad (the *deck point*): surge, sway and heave
of the pad in metres per metre of wave amplitude, roll and pitch of the hull in radians
per metre, at each wave frequency ω (rad/s) for a long-crested sea from ``heading``.

The model (derived in docs/deck.md, "Vessel response"):

- the hull is a box of length L, beam B and draft T (waterplane L × B) carrying the
  displacement ∇ = C_b L B T; deep water, k = ω²/g; zero forward speed, so the
  encounter frequency is the wave frequency;
- each of heave, roll and pitch is a damped one-degree-of-freedom oscillator,
  H_j = X_j / (1 − (ω/ω_j)² + 2iζ_j ω/ω_j), with its natural frequency ω_j from the
  hydrostatic stiffness and the mass plus added mass: ω_3² = g / (C_b T (1 + a_33)),
  ω_4² = g GM_T / (k_xx² (1 + a_44)), ω_5² = g L² / (12 C_b T k_yy² (1 + a_55));
- X_j is the Froude-Krylov excitation on the box bottom divided by the stiffness:
  X_3 = e^{−kT} s(u_L) s(u_B), X_4 = −i k sin μ e^{−kT} s(u_L) q(u_B),
  X_5 = i k cos μ e^{−kT} q(u_L) s(u_B), with u_L = k L cos μ / 2, u_B = k B sin μ / 2,
  s(u) = sin u / u and q(u) = 3 (sin u − u cos u) / u³ (both → 1 as u → 0). In long
  waves the hull therefore follows the water surface: heave → 1, roll and pitch → the
  wave slope;
- surge and sway have no restoring force: the hull moves with the water particles,
  attenuated over its length, beam and draft:
  ξ_1 = −i cos μ · A(k), ξ_2 = −i sin μ · A(k), A = (1 − e^{−kT})/(kT) · s(u_L) s(u_B);
- the pad at (x_d, y_d, z_d) from the centre of gravity moves with the rigid hull (small
  angles): surge + z_d θ, sway − z_d φ, heave + y_d φ − x_d θ.

Frames: x forward, y to port, z up (right-handed); roll φ about +x (positive: port side
up), pitch θ about +y (positive: bow down). The wave heading μ is the direction the
waves travel towards, measured from the bow counter-clockwise seen from above:
μ = 180° is head seas (waves meet the bow), 90° beam seas from starboard, 0° following.
A wave of amplitude a at the centre of gravity is η = Re(a e^{iωt}); a response is
Re(a H e^{iωt}).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .physics import G

__all__ = ["VESSELS", "Vessel", "VesselRAO", "get", "names", "rao"]


@dataclass(frozen=True)
class Vessel:
    """A small vessel's main dimensions (m), hydrostatics and the pad's place on deck."""

    name: str
    description: str
    length: float            #: L, waterline length
    beam: float              #: B
    draft: float             #: T
    block_coefficient: float  #: C_b = ∇ / (L B T)
    gm_transverse: float     #: GM_T, transverse metacentric height
    kg: float                #: height of the centre of gravity above the keel
    depth: float             #: moulded depth, keel to the main deck
    roll_gyration: float     #: k_xx / B
    pitch_gyration: float    #: k_yy / L
    added_heave: float       #: a_33 = A_33 / M
    added_roll: float        #: a_44 = A_44 / I_44
    added_pitch: float       #: a_55 = A_55 / I_55
    damping_heave: float     #: ζ_3, fraction of critical
    damping_roll: float      #: ζ_4
    damping_pitch: float     #: ζ_5
    pad_x: float             #: the pad's centre from midships, forward positive
    pad_y: float             #: the pad's centre from the centreline, to port positive
    pad_size: float          #: side of the square landing pad

    @property
    def displacement(self) -> float:
        """∇ = C_b L B T (m³)."""
        return self.block_coefficient * self.length * self.beam * self.draft

    @property
    def freeboard(self) -> float:
        """Height of the main deck above the waterline (m): depth − draft."""
        return self.depth - self.draft

    @property
    def deck_point(self) -> tuple[float, float, float]:
        """The pad centre (x_d, y_d, z_d) from the centre of gravity, m (z_d: deck above G)."""
        return (self.pad_x, self.pad_y, self.depth - self.kg)

    @property
    def natural_frequencies(self) -> tuple[float, float, float]:
        """(ω_3, ω_4, ω_5), rad/s: heave, roll, pitch."""
        cbt = self.block_coefficient * self.draft
        w3 = math.sqrt(G / (cbt * (1.0 + self.added_heave)))
        kxx = self.roll_gyration * self.beam
        w4 = math.sqrt(G * self.gm_transverse / (kxx**2 * (1.0 + self.added_roll)))
        kyy = self.pitch_gyration * self.length
        w5 = math.sqrt(G * self.length**2 / (12.0 * cbt * kyy**2 * (1.0 + self.added_pitch)))
        return (w3, w4, w5)

    @property
    def natural_periods(self) -> tuple[float, float, float]:
        """(T_3, T_4, T_5), s: heave, roll, pitch."""
        return tuple(2.0 * math.pi / w for w in self.natural_frequencies)


# The numbers are typical of the class (gyration radii 0.35-0.40 B and 0.25 L, radiation
# damping of heave and pitch a fifth to a third of critical, roll lightly damped), chosen
# so that the natural periods land where such hulls have them (docs/deck.md lists them).
VESSELS: dict[str, Vessel] = {v.name: v for v in (
    Vessel(name="patrol-30",
           description="30 m patrol boat, pad on the aft deck",
           length=30.0, beam=6.5, draft=1.8, block_coefficient=0.45, gm_transverse=1.0,
           kg=2.7, depth=3.8, roll_gyration=0.38, pitch_gyration=0.25,
           added_heave=1.3, added_roll=0.2, added_pitch=1.3,
           damping_heave=0.25, damping_roll=0.06, damping_pitch=0.25,
           pad_x=-9.0, pad_y=0.0, pad_size=4.0),
    Vessel(name="osv-60",
           description="60 m offshore supply vessel, pad on the aft cargo deck",
           length=60.0, beam=14.0, draft=5.0, block_coefficient=0.72, gm_transverse=1.6,
           kg=5.6, depth=6.5, roll_gyration=0.37, pitch_gyration=0.25,
           added_heave=1.0, added_roll=0.2, added_pitch=1.0,
           damping_heave=0.2, damping_roll=0.05, damping_pitch=0.2,
           pad_x=-20.0, pad_y=0.0, pad_size=8.0),
)}


def names() -> tuple[str, ...]:
    """The catalogue's vessel names, for ``Sea.vessel``."""
    return tuple(VESSELS)


def get(name: str) -> Vessel:
    """The catalogue vessel ``name``; KeyError naming the known ones otherwise."""
    try:
        return VESSELS[name]
    except KeyError:
        raise KeyError(f"unknown vessel {name!r}; known: {', '.join(VESSELS)}") from None


class VesselRAO(NamedTuple):
    """Complex RAOs at each ω: the pad's surge, sway, heave (m/m); the hull's roll, pitch
    (rad/m)."""

    surge: NDArray[np.complex128]
    sway: NDArray[np.complex128]
    heave: NDArray[np.complex128]
    roll: NDArray[np.complex128]
    pitch: NDArray[np.complex128]


def _sinc(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """sin u / u (np.sinc is sin(πx)/(πx))."""
    return np.sinc(u / math.pi)


def _slope_sinc(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """q(u) = 3 (sin u − u cos u) / u³ = −3 s'(u)/u, the moment's attenuation; q(0) = 1."""
    u = np.abs(u)
    small = u < 1e-3
    us = np.where(small, 1.0, u)
    exact = 3.0 * (np.sin(us) - us * np.cos(us)) / us**3
    return np.where(small, 1.0 - u**2 / 10.0, exact)


def _oscillator(omega: NDArray[np.float64], wn: float, zeta: float) -> NDArray[np.complex128]:
    r = omega / wn
    return 1.0 / (1.0 - r**2 + 2j * zeta * r)


def _surge_attenuation(k: NDArray[np.float64], draft: float) -> NDArray[np.float64]:
    """(1 − e^{−kT})/(kT), the depth average of e^{kz} over the draft; → 1 as k → 0."""
    kt = k * draft
    small = kt < 1e-6
    return np.where(small, 1.0 - kt / 2.0, -np.expm1(-kt) / np.where(small, 1.0, kt))


def rao(vessel: Vessel, omega: ArrayLike, heading_deg: float) -> VesselRAO:
    """The deck point's RAOs at ``omega`` (rad/s, > 0) for waves travelling towards
    ``heading_deg`` (180 = head seas); see the module docstring for the model and frames."""
    w = np.asarray(omega, dtype=float)
    mu = math.radians(heading_deg)
    cos_mu, sin_mu = math.cos(mu), math.sin(mu)
    k = w**2 / G
    u_l = k * vessel.length * cos_mu / 2.0
    u_b = k * vessel.beam * sin_mu / 2.0
    depth = np.exp(-k * vessel.draft)
    s_l, s_b = _sinc(u_l), _sinc(u_b)
    w3, w4, w5 = vessel.natural_frequencies
    heave_g = depth * s_l * s_b * _oscillator(w, w3, vessel.damping_heave)
    roll = -1j * k * sin_mu * depth * s_l * _slope_sinc(u_b) * _oscillator(
        w, w4, vessel.damping_roll)
    pitch = 1j * k * cos_mu * depth * _slope_sinc(u_l) * s_b * _oscillator(
        w, w5, vessel.damping_pitch)
    drift = -1j * _surge_attenuation(k, vessel.draft) * s_l * s_b
    xd, yd, zd = vessel.deck_point
    return VesselRAO(
        surge=cos_mu * drift + zd * pitch,
        sway=sin_mu * drift - zd * roll,
        heave=heave_g + yd * roll - xd * pitch,
        roll=roll,
        pitch=pitch,
    )
