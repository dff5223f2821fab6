"""The ``estimation`` group wired into the run: samples, first guess, design family.

With ``estimation.enabled`` the compiled loop receives a
:class:`~orbitland_viz.loop.plate_belief.PlateModel` (built by
:func:`orbitland_viz.loop.build.plate_model`):

- the plate's positions as the sensor gives them, λ*(t_j) + n_j at t_j = j/f_m, with
  n_j ~ N(0, σ²) from ``noise.seed`` (a stream of its own, so the state noise of
  ``noise`` is unchanged). They are computed ahead, but the loop takes sample j only from
  t_j on, so the controller is causal;
- the filter's first guess (T(1 + e_T), A(1 + e_A), ϑ + e_ϑ) and tuning
  (:class:`~orbitland_viz.plate_estimator.EstimatorParams`);
- a family of designs over a grid of (T, A) covering the first guess and the plate's
  whole drift: the loop reads its gains bilinearly at (T̂, Â). This is the re-design rule
  (docs/estimation.md): a design per grid node, solved up front, instead of re-solving (21)
  inside the loop, which would leave the compiled loop.

Disabled, :func:`orbitland_viz.loop.build.disabled_plate_model` gives the loop empty
arrays and it runs the paper's
controller exactly.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import deck_motion, plate_motion, plate_shape
from .scenario import (
    MAX_TILT_DEG,
    Scenario,
    guessed_harmonics,
    guessed_platform,
    nu_from_period,
    replace_unvalidated,
)

#: The family's grid: geometric nodes in T and in A, neighbours at most this far apart
#: (relative). The gains vary far less with T than with A: at these steps the bilinear
#: read-out is within ~1 % of the design solved at the point (docs/estimation.md).
FAMILY_PERIOD_STEP = 0.10
FAMILY_AMPLITUDE_STEP = 0.25
#: The family covers [min, max] of the first guess and the true drift, widened by this.
FAMILY_MARGIN = 0.05
#: seeds the sensor's own noise stream next to noise.seed
SENSOR_STREAM = 13


def first_guess(scenario: Scenario) -> tuple[float, float, float]:
    """(A, T, ϑ) the estimator starts from."""
    p, e = scenario.platform, scenario.estimation
    return (p.amplitude * (1.0 + e.initial_amplitude_error),
            p.period * (1.0 + e.initial_period_error), p.phase + e.initial_phase_error)


def first_guess_rows(rows, amplitude: float, phase: float, scenario: Scenario) -> np.ndarray:
    """(m, 3) the estimator's first guess (k, A_k, ϑ_k) of the harmonic ``rows`` of an axis
    whose fundamental is A_λ = ``amplitude`` at ϑ_λ = ``phase``: the scenario's harmonics
    with the first guess's errors, A_k(1 + e_A)(1 + e_H) and ϑ_k + k·e_ϑ (the guess of the
    whole plate shifted in time by e_ϑ/ω, so that only e_H changes its shape); (0, 3)
    without."""
    e = scenario.estimation
    out = np.array(rows, dtype=float).reshape(-1, 3)
    out[:, 1] *= (1.0 + e.initial_amplitude_error) * (1.0 + e.initial_harmonics_error)
    out[:, 2] += out[:, 0] * e.initial_phase_error
    return out


def shape_rows(rows, amplitude: float, phase: float, scenario: Scenario) -> np.ndarray:
    """(m, 5) what the loop's estimator reads of the harmonics of x: its first guess
    (:func:`first_guess_rows`) and the shape the constraint is designed for,
    c_k = (ρ_k cos χ_k, ρ_k sin χ_k) with ρ_k = A_k(1 + e_H)/A_λ (the guessed shape,
    :func:`~orbitland_viz.scenario.guessed_platform`) and χ_k = ϑ_k − kϑ_λ. The loop flies
    the estimated shape as offsets from c_k (docs/estimation.md)."""
    c = plate_shape.coordinates(amplitude, phase, guessed_harmonics(
        rows, scenario.estimation.initial_harmonics_error)).reshape(-1, 2)
    return np.column_stack([first_guess_rows(rows, amplitude, phase, scenario), c])


def sensor_samples(scenario: Scenario, truth: Callable[[np.ndarray], np.ndarray],
                   stream: int) -> tuple[np.ndarray, float]:
    """(samples, h): a sensor's ``truth(t_j)`` + n_j, t_j = j·h, h = 1/f_m, over the task,
    σ = ``estimation.measurement_noise``, the noise drawn from ``[noise.seed, stream]``
    (each axis its own stream, so that adding one leaves the others' draws alone)."""
    e = scenario.estimation
    h = 1.0 / e.measurement_rate
    n = math.floor(scenario.task.duration / h + 1e-9) + 1
    clean = truth(np.arange(n) * h)
    rng = np.random.default_rng([scenario.noise.seed, stream])
    return clean + e.measurement_noise * rng.standard_normal(n), h


def measurements(scenario: Scenario) -> tuple[np.ndarray, float]:
    """(samples, h): the sensor's λ*(t_j) + n_j (:func:`sensor_samples`) of the deck's true
    x (:func:`~orbitland_viz.deck_motion.true_x`: the harmonics, the drift and a sea's
    surge; the sensor sees the deck as it moves)."""
    return sensor_samples(scenario, lambda t: deck_motion.true_x(scenario, t).position,
                          SENSOR_STREAM)


def _no_shape_tables() -> np.ndarray:
    """(0, 1, 1): no harmonics along x, no shape for the gains to follow."""
    return np.zeros((0, 1, 1))


@dataclass(frozen=True)
class DesignFamily:
    """Gain tables over a (T, A) grid, all for the orbit phase ``phase``; with harmonics
    along x, ``shape_tables`` (2m, n, cols): the start node's ∂R/∂c_j along each shape
    coordinate (:func:`shape_gain_tables`), which the loop adds at the estimated shape."""

    periods: np.ndarray          # (nT,) increasing
    amplitudes: np.ndarray       # (nA,) increasing
    tables: np.ndarray           # (nT, nA, n, cols)
    phase: float
    elapsed: float               # s spent designing (cache hits count nothing)
    shape_tables: np.ndarray = field(default_factory=_no_shape_tables)


def family_ranges(scenario: Scenario) -> tuple[tuple[float, float], tuple[float, float]]:
    """The (T, A) ranges the family covers: the first guess and the plate over the task."""
    p = scenario.platform
    a0, t0, _ = first_guess(scenario)
    dur = scenario.task.duration
    ts = [p.period, float(plate_motion.period_at(p, dur)), t0]
    amps = [p.amplitude, float(plate_motion.amplitude_at(p, dur)), a0]
    t_lo, t_hi = min(ts) * (1 - FAMILY_MARGIN), max(ts) * (1 + FAMILY_MARGIN)
    a_lo, a_hi = min(amps) * (1 - 4 * FAMILY_MARGIN), max(amps) * (1 + 4 * FAMILY_MARGIN)
    return (t_lo, t_hi), (a_lo, a_hi)


def family_grid(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The nodes: geometric in T and A (FAMILY_PERIOD_STEP, FAMILY_AMPLITUDE_STEP), with A
    kept inside the tilt cap of the shortest period (and its ε_max for phase-locked)."""
    (t_lo, t_hi), (a_lo, a_hi) = family_ranges(scenario)
    periods = _geometric(t_lo, t_hi, FAMILY_PERIOD_STEP)
    eps = (scenario.control.lock_max_modulation
           if scenario.control.landing == "phase-locked" else 0.0)
    p = guessed_platform(scenario)          # the nodes' shape
    # the tilt's slope per metre of A_λ at the shortest period: ν for a sine, max|λ̈*|/(g A_λ)
    # with harmonics (all scaled with A_λ)
    per_metre = (nu_from_period(t_lo) if not p.harmonics else plate_motion.max_tilt_slope(
        p.amplitude, t_lo, p.phase, p.harmonics) / p.amplitude)
    cap = 0.999 * math.tan(math.radians(MAX_TILT_DEG)) / (per_metre * (1 + eps))
    a_hi = min(a_hi, cap)
    a_lo = min(a_lo, 0.5 * a_hi)
    return periods, _geometric(a_lo, a_hi, FAMILY_AMPLITUDE_STEP)


def _geometric(lo: float, hi: float, step: float) -> np.ndarray:
    """Nodes from lo to hi, neighbours at most a factor 1 + step apart (at least 2)."""
    n = max(2, math.ceil(math.log(hi / lo) / math.log1p(step) - 1e-9) + 1)
    return np.geomspace(lo, hi, n)


def scaled_harmonics(p, amplitude: float, rows: str = "harmonics"
                     ) -> tuple[tuple[int, float, float], ...]:
    """``platform.<rows>`` (``harmonics`` or ``harmonics_z``) of a plate whose fundamental
    is ``amplitude``: every A_k scaled with it, the phases kept (the drift's family of
    motions: docs/deck.md)."""
    s = amplitude / p.amplitude
    return tuple((k, a * s, ph) for k, a, ph in getattr(p, rows))


def scaled_platform(p, period: float, amplitude: float):
    """The family node's plate (T, A): the start plate with every amplitude scaled by
    A/A_λ, as the drift scales them (x, its harmonics and the heave, which enters the
    design on a heaving deck), without drift."""
    s = amplitude / p.amplitude
    return dataclasses.replace(p, period=float(period), amplitude=float(amplitude),
                               period_rate=0.0, amplitude_rate=0.0,
                               harmonics=scaled_harmonics(p, amplitude),
                               amplitude_z=p.amplitude_z * s,
                               harmonics_z=scaled_harmonics(p, amplitude, "harmonics_z"))


def _node(scenario: Scenario, platform) -> Scenario:
    """The scenario of a family node: the user's with the node's plate, not validated as a
    whole. A node is a design, never a run: the task's clearance over a deck whose heave
    is scaled up to the family's largest A would refuse a node that no run flies. Each
    field of the plate is checked by its own group (``dataclasses.replace``)."""
    return replace_unvalidated(scenario, platform=platform)


def design_family(scenario: Scenario, design: Callable[[Scenario], object]) -> DesignFamily:
    """One design per (T, A) node, by ``design`` (pipeline.design, cached), each of the
    guessed shape (:func:`~orbitland_viz.scenario.guessed_platform`)."""
    import time

    periods, amps = family_grid(scenario)
    plate = guessed_platform(scenario)      # the shape the controller designs for
    t0 = time.perf_counter()
    tables = []
    for T in periods:
        row = []
        for A in amps:
            row.append(design(_node(scenario, scaled_platform(plate, T, A))).gain_table)
        tables.append(row)
    shape_tables = shape_gain_tables(scenario, design)
    return DesignFamily(periods, amps, np.array(tables), scenario.platform.phase,
                        time.perf_counter() - t0, shape_tables)


#: The gains' central differences along the shape step by this fraction of ρ_k (at least
#: of plate_shape.STEP_FLOOR): the Riccati solution (21) is converged to ~6e-8 of R
#: (pipeline.RICCATI_RTOL's note), so a step of 0.05ρ keeps its noise near 1e-5 of R, and
#: the O(h²) truncation is below the first order's own O(δc²) error.
GAIN_SHAPE_STEP = 0.05


def shape_gain_tables(scenario: Scenario, design: Callable[[Scenario], object]
                      ) -> np.ndarray:
    """(2m, n, cols): ∂R/∂c_j of the gain table along each shape coordinate c_j of x's
    harmonics (:mod:`~orbitland_viz.plate_shape`) at the start plate of the guessed shape,
    a central difference of two designs (``design``: pipeline.design, cached);
    (0, 1, 1) without harmonics along x. The same derivative serves every
    (T, A) of the family, to first order in both (docs/estimation.md)."""
    p = guessed_platform(scenario)
    if not p.harmonics:
        return _no_shape_tables()
    still = dataclasses.replace(p, period_rate=0.0, amplitude_rate=0.0)
    out = []
    for h, plus, minus in plate_shape.central_steps(p.amplitude, p.phase, p.harmonics,
                                                    GAIN_SHAPE_STEP):
        r_plus, r_minus = (design(_node(scenario, dataclasses.replace(still, harmonics=rows)))
                           .gain_table for rows in (plus, minus))
        out.append((r_plus - r_minus) / (2.0 * h))
    return np.array(out)


def truth(scenario: Scenario, t: np.ndarray) -> np.ndarray:
    """(N, 3) the true A(t), T(t), φ(t) wrapped to [−π, π), to compare with the estimate."""
    tr = plate_motion.truth(scenario.platform, t)
    tr[:, 2] = (tr[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return tr


def belief(scenario: Scenario, t: np.ndarray, estimate: np.ndarray | None) -> np.ndarray:
    """(N, 3) what the controller flew as the plate: the estimate, or without estimation
    the exact start values (A_λ, T, ωt + ϑ_λ wrapped) it was designed for."""
    if estimate is not None:
        return estimate
    p = scenario.platform
    t = np.asarray(t, dtype=float)
    return np.column_stack([np.full(t.shape, p.amplitude), np.full(t.shape, p.period),
                            (p.omega * t + p.phase + math.pi) % (2 * math.pi) - math.pi])


def errors(scenario: Scenario, t: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """(N, 3) estimate − truth: A (m), T (s), phase (rad, wrapped)."""
    tr = truth(scenario, t)
    err = estimate - tr
    err[:, 2] = (err[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return err

