"""The deck's true motion on every axis: along x and y, in heave, roll and pitch
(docs/deck.md).

Every axis a is a fundamental and its harmonics on one shared phase,

    q_a(t) = e(t) [A_a sin(ψ(t) + ϑ_a) + Σ_k A_k sin(kψ(t) + ϑ_k)],

with ψ(t) = φ(t) − ϑ_λ the plate's phase from its start (ωt without drift;
:func:`orbitland_viz.plate_motion.phase_at`) and the envelope e(t) = A(t)/A_λ: the drift
of ``platform.amplitude_rate`` scales every amplitude of the deck together, as a sea
that grows or calms does. Derivatives, with ψ̇ = 2π/T(t), ψ̈ = −2πṪ/T(t)² and ë = 0:

    q̇ = ė S + e ψ̇ C,          q̈ = 2 ė ψ̇ C + e (ψ̈ C − ψ̇² S₂),

S = Σ A sin, C = Σ k A cos, S₂ = Σ k² A sin (k = 1 for the fundamental). The deck's
altitude is ``task.landing_altitude`` + q_z; roll and pitch (rad) turn the deck about its
centre (the pad's centre stays where x, y and z put it). With every new field zero the
deck is the paper's plate: x and y come from :mod:`orbitland_viz.plate_motion` unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import plate_motion, sea_state
from .physics import G

Harmonic = plate_motion.Harmonic


class Axis(NamedTuple):
    """One axis of the deck's motion over time: position, velocity, acceleration."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def axis(p, t: ArrayLike, amplitude: float, phase: float,
         harmonics: Sequence[Harmonic] = ()) -> Axis:
    """q_a(t), q̇_a(t), q̈_a(t) of one axis (formulas above) of the platform ``p``."""
    t = np.asarray(t, dtype=float)
    if amplitude == 0.0 and not harmonics:
        # an axis that does not move (the paper's deck in heave, roll and pitch): zeros,
        # without the ~2 ms of sines per axis over a run's 60 001 samples
        return Axis(*(np.zeros(np.shape(t)) for _ in range(3)))
    if plate_motion.drifts(p):
        psi = plate_motion.phase_at(p, t) - p.phase
        psid = 2 * np.pi / plate_motion.period_at(p, t)
        psidd = -2 * np.pi * p.period_rate / plate_motion.period_at(p, t) ** 2
        env = plate_motion.amplitude_at(p, t) / p.amplitude
        envd = p.amplitude_rate / p.amplitude
    else:
        psi = p.omega * t
        psid, psidd, env, envd = p.omega, 0.0, 1.0, 0.0
    s = amplitude * np.sin(psi + phase)
    c = amplitude * np.cos(psi + phase)
    s2 = s.copy() if isinstance(s, np.ndarray) else s
    for k, a, ph in harmonics:
        sk = a * np.sin(k * psi + ph)
        s = s + sk
        c = c + k * a * np.cos(k * psi + ph)
        s2 = s2 + k * k * sk
    pos = env * s
    vel = envd * s + env * psid * c
    acc = 2 * envd * psid * c + env * (psidd * c - psid * psid * s2)
    shape = np.shape(t)
    return Axis(*(np.broadcast_to(np.asarray(v, dtype=float), shape).copy()
                  for v in (pos, vel, acc)))


def x_axis(p, t: ArrayLike) -> Axis:
    """λ*(t) along x; bit for bit :mod:`~orbitland_viz.plate_motion` unless harmonics
    drift."""
    t = np.asarray(t, dtype=float)
    if not plate_motion.drifts(p):
        return Axis(*plate_motion.motion(t, p.amplitude, p.period, p.phase, p.harmonics))
    if p.harmonics:
        return axis(p, t, p.amplitude, p.phase, p.harmonics)
    lam, lamd = plate_motion.position(p, t)
    return Axis(lam, lamd, axis(p, t, p.amplitude, p.phase).acceleration)


def y_axis(p, t: ArrayLike) -> Axis:
    """λ_y*(t) sideways; bit for bit :func:`plate_motion.lateral_position` without
    ``harmonics_y``."""
    if p.harmonics_y:
        return axis(p, t, p.amplitude_y, p.phase_y, p.harmonics_y)
    lam, lamd = plate_motion.lateral_position(p, t)
    return Axis(lam, lamd, axis(p, t, p.amplitude_y, p.phase_y).acceleration)


def heave(p, t: ArrayLike) -> Axis:
    """λ_z*(t): the deck's altitude above ``task.landing_altitude``, m (up positive)."""
    return axis(p, t, p.amplitude_z, p.phase_z, p.harmonics_z)


def attitude(p, t: ArrayLike) -> np.ndarray:
    """(N, 2) the deck's roll and pitch, rad."""
    if not tilts(p):              # the paper's deck: zeros, without six arrays of them
        return np.zeros((np.atleast_1d(np.asarray(t)).size, 2))
    roll = axis(p, t, p.roll_amplitude, p.roll_phase).position
    pitch = axis(p, t, p.pitch_amplitude, p.pitch_phase).position
    return np.column_stack([np.atleast_1d(roll), np.atleast_1d(pitch)])


def attitude_rates(p, t: ArrayLike) -> np.ndarray:
    """(N, 2) the deck's roll and pitch rates, rad/s."""
    roll = axis(p, t, p.roll_amplitude, p.roll_phase).velocity
    pitch = axis(p, t, p.pitch_amplitude, p.pitch_phase).velocity
    return np.column_stack([np.atleast_1d(roll), np.atleast_1d(pitch)])


def centre(p, landing_altitude: float, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """((N, 3), (N, 3)): the pad centre's position (x, y, altitude up) and velocity."""
    ax, ay, az = x_axis(p, t), y_axis(p, t), heave(p, t)
    pos = np.column_stack([np.atleast_1d(ax.position), np.atleast_1d(ay.position),
                           landing_altitude + np.atleast_1d(az.position)])
    vel = np.column_stack([np.atleast_1d(ax.velocity), np.atleast_1d(ay.velocity),
                           np.atleast_1d(az.velocity)])
    return pos, vel


def nominal_heave(p, t: ArrayLike) -> Axis:
    """The periodic heave of the platform's start values, without its drift: the heave
    the design (docs/deck.md) and the nominal belief fly."""
    return axis(_still(p), t, p.amplitude_z, p.phase_z, p.harmonics_z)


def heaves(p) -> bool:
    """True when the deck moves vertically."""
    return p.amplitude_z > 0.0 or bool(p.harmonics_z)


def tilts(p) -> bool:
    """True when the deck rolls or pitches."""
    return p.roll_amplitude > 0.0 or p.pitch_amplitude > 0.0


def rotation(roll: float, pitch: float) -> np.ndarray:
    """R = R_y(θ_d) R_x(φ_d): the deck's axes in the world frame (x, y, z down, the
    vehicle's frame), as the vehicle's ZYX angles with ψ = 0."""
    cr, sr, cq, sq = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([[cq, sq * sr, sq * cr], [0.0, cr, -sr], [-sq, cq * sr, cq * cr]])


def normal(roll: ArrayLike, pitch: ArrayLike) -> np.ndarray:
    """(..., 3) the deck's upward unit normal as (x, y, altitude up) components: −R e_z
    with the z axis flipped, (−sin θ_d cos φ_d, sin φ_d, cos θ_d cos φ_d)."""
    r, q = np.asarray(roll, dtype=float), np.asarray(pitch, dtype=float)
    return np.stack([-np.sin(q) * np.cos(r), np.sin(r), np.cos(q) * np.cos(r)], axis=-1)


def tilt_angle(roll: ArrayLike, pitch: ArrayLike) -> np.ndarray:
    """The deck's tilt from the horizontal, rad: the angle of its normal from the vertical,
    cos(tilt) = cos φ_d cos θ_d."""
    return np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))


def surface_altitude(centre: float, dx: float, dy: float, roll: float, pitch: float) -> float:
    """The altitude of the deck's plane straight below the horizontal offset (dx, dy) from
    its centre at altitude ``centre``: n·(p − c) = 0 solved for the altitude."""
    n = normal(roll, pitch)
    return float(centre - (n[0] * dx + n[1] * dy) / n[2])


def deck_frame(offset: ArrayLike, roll: float, pitch: float) -> np.ndarray:
    """An offset from the pad's centre (x, y, z down) in the deck's own axes: Rᵀ d. Its
    third entry is minus the height above the deck's plane, measured along the normal."""
    return rotation(roll, pitch).T @ np.asarray(offset, dtype=float)


def max_heave(p, samples: int = plate_motion.CHECK_SAMPLES) -> tuple[float, float]:
    """(max λ_z*, max −λ_z*) over one period at the start values, m."""
    t = np.arange(samples) * (p.period / samples)
    z = axis(_still(p), t, p.amplitude_z, p.phase_z, p.harmonics_z).position
    return float(np.max(z)), float(np.max(-z))


def max_heave_acceleration(p, samples: int = plate_motion.CHECK_SAMPLES) -> float:
    """max |λ̈_z*| over one period at the start values, m/s²."""
    t = np.arange(samples) * (p.period / samples)
    return float(np.max(np.abs(axis(_still(p), t, p.amplitude_z, p.phase_z,
                                    p.harmonics_z).acceleration)))


def max_lateral_slope(p, samples: int = plate_motion.CHECK_SAMPLES) -> float:
    """max |λ̈_y*|/g over one period: the tangent of the largest lateral feed-forward tilt."""
    t = np.arange(samples) * (p.period / samples)
    return float(np.max(np.abs(axis(_still(p), t, p.amplitude_y, p.phase_y,
                                    p.harmonics_y).acceleration))) / G


class _Still(NamedTuple):
    period: float
    phase: float
    amplitude: float
    omega: float
    period_rate: float = 0.0
    amplitude_rate: float = 0.0


def _still(p) -> _Still:
    """The platform at its start values, without drift (duck-typed for :func:`axis`)."""
    return _Still(p.period, p.phase, p.amplitude, 2 * math.pi / p.period)


# --- The scenario's truth: the periodic platform plus the sea (docs/deck.md §4) -------------
#
# Every reader of the deck's true motion (the run's platform columns, the sensors, the
# belief table's truth, the touchdown) goes through these functions, so the sea's surge,
# sway, heave, roll and pitch add to the platform's in one place. With ``sea.enabled``
# false they return what the platform functions above return, bit for bit.

def sea_on(scenario) -> bool:
    """True when the scenario's deck carries a sea state (``sea.enabled``)."""
    return bool(scenario.sea.enabled)


def moves(scenario) -> bool:
    """True when the deck does more than slide along x and y: it heaves, tilts or sits on
    a ship in a sea."""
    p = scenario.platform
    return heaves(p) or tilts(p) or sea_on(scenario)


def heaving(scenario) -> bool:
    """True when the true deck moves vertically (the platform's heave or a sea)."""
    return heaves(scenario.platform) or sea_on(scenario)


def tilting(scenario) -> bool:
    """True when the true deck rolls or pitches (the platform's or a sea's)."""
    return tilts(scenario.platform) or sea_on(scenario)


_SEA_CACHE: dict = {}
_SEA_CACHE_SIZE = 8


def sea_motion(scenario, t: ArrayLike):
    """The sea's :class:`~orbitland_viz.sea_state.SeaMotion` at ``t`` (s), or None without a
    sea. Cached on the sea and the times: a run reads it for x, y, heave and attitude."""
    if not sea_on(scenario):
        return None
    arr = np.asarray(t, dtype=float)
    key = (scenario.sea, arr.shape, hash(arr.tobytes()))
    hit = _SEA_CACHE.get(key)
    if hit is None:
        hit = sea_state.deck_motion(scenario.sea, arr)
        if len(_SEA_CACHE) >= _SEA_CACHE_SIZE:
            _SEA_CACHE.pop(next(iter(_SEA_CACHE)))
        _SEA_CACHE[key] = hit
    return hit


def _plus(a: Axis, sea, name: str) -> Axis:
    if sea is None:
        return a
    return Axis(a.position + getattr(sea, name), a.velocity + getattr(sea, name + "_rate"),
                a.acceleration + getattr(sea, name + "_acceleration"))


def true_x(scenario, t: ArrayLike) -> Axis:
    """The deck's true x: λ*(t) (:func:`x_axis`) plus the sea's surge."""
    return _plus(x_axis(scenario.platform, t), sea_motion(scenario, t), "surge")


def true_y(scenario, t: ArrayLike) -> Axis:
    """The deck's true y: λ_y*(t) (:func:`y_axis`) plus the sea's sway."""
    return _plus(y_axis(scenario.platform, t), sea_motion(scenario, t), "sway")


def true_heave(scenario, t: ArrayLike) -> Axis:
    """The deck's true altitude above ``task.landing_altitude``: λ_z*(t) plus the sea's
    heave, m."""
    return _plus(heave(scenario.platform, t), sea_motion(scenario, t), "heave")


def true_attitude(scenario, t: ArrayLike) -> np.ndarray:
    """(N, 2) the deck's true roll and pitch, rad: the platform's plus the sea's."""
    out = attitude(scenario.platform, t)
    sea = sea_motion(scenario, t)
    if sea is not None:
        out = out + np.column_stack([np.atleast_1d(sea.roll), np.atleast_1d(sea.pitch)])
    return out


def true_centre(scenario, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """((N, 3), (N, 3)): the pad centre's true position (x, y, altitude up) and velocity,
    :func:`centre` plus the sea's surge, sway and heave."""
    if not sea_on(scenario):
        return centre(scenario.platform, scenario.task.landing_altitude, t)
    ax, ay, az = true_x(scenario, t), true_y(scenario, t), true_heave(scenario, t)
    pos = np.column_stack([np.atleast_1d(ax.position), np.atleast_1d(ay.position),
                           scenario.task.landing_altitude + np.atleast_1d(az.position)])
    vel = np.column_stack([np.atleast_1d(ax.velocity), np.atleast_1d(ay.velocity),
                           np.atleast_1d(az.velocity)])
    return pos, vel
