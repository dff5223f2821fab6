"""The records the loop's driver takes: one per stage, bundled. Each is a NamedTuple, which
numba reads by field; :mod:`orbitland_viz.loop.build` is the one place that makes them."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .constraint_shape import ConstraintShape
from .deck_heave import DeckHeave
from .exits import LoopTask
from .lateral_axis import LateralAxis
from .measurement import Measurement
from .observer import DisturbanceObserver
from .plant import Plant
from .plate_belief import DesignPlate, PlateEstimator
from .supervisor import PhaseLock, Plan


class Controller(NamedTuple):
    """The control law's own data: the model the feedback (14) inverts and the design's
    gains (22)-(23)."""

    #: the model's mass, kg
    mass: float
    #: Γ⁻¹ of (22), one per input
    gamma_inv: tuple[float, float, float, float]
    #: the tilt row of the constraint family (1 φ, 2 θ, 3 ψ) and the constant angles
    tilt: int
    ref_angles: tuple[float, float, float]
    #: ẏ1 = ż − ż* (ERRATA 8) instead of ż
    feedforward: bool
    #: R on the orbital phase instead of time (ERRATA 9)
    phase_schedule: bool
    lateral: LateralAxis
    observer: DisturbanceObserver


class Workspace(NamedTuple):
    """The loop's working arrays, made before it (the driver allocates nothing: it is
    compiled without numba's reference counting, see docs/architecture.md)."""

    #: the true state, the measured one, ζ (9 or 11), v of (22)
    state: np.ndarray
    meas: np.ndarray
    zeta: np.ndarray
    v: np.ndarray
    #: R's rows at t_s, and one family node's (estimation)
    rows: np.ndarray
    tmp_rows: np.ndarray
    #: the measurement's delay ring (delay + 1, 12)
    ring: np.ndarray
    #: the observer's v̂, d̂ and its thrust ring (delay + 1, 2)
    v_hat: np.ndarray
    d_hat: np.ndarray
    thrusts: np.ndarray
    #: the rigid body's RK4 stages (4, 12) and intermediate state
    rk: np.ndarray
    rk_state: np.ndarray
    #: the plate estimator's filter (plate_estimator.STATE_SIZE, or harmonic_size)
    filter: np.ndarray
    #: (constraint_shape.MAX_TERMS,) the estimated shape's offsets δc from the guessed one
    #: (plate_estimator.shape_offsets), written at each step with harmonics estimated
    shape_offsets: np.ndarray


class LoopRecords(NamedTuple):
    """Everything one run of the loop reads, stage by stage (docs/architecture.md).

    The records hold numbers and flags only; the arrays travel beside them and the
    driver takes them out once, before the loop: an array read out of a record inside the
    step costs numba a reference count each time (measured 1.5-2.5x on the whole loop).
    """

    task: LoopTask
    sensor: Measurement
    design: DesignPlate
    estimator: PlateEstimator
    shape: ConstraintShape
    lock: PhaseLock
    plan: Plan
    controller: Controller
    plant: Plant
    deck: DeckHeave
    #: (n_steps + 1, 12) the measurement noise, or (0, 12)
    noise: np.ndarray
    #: the design's gain table (simulate.gain_table): R's rows and their derivatives
    table: np.ndarray
    #: the constraint shape's series (7, n)
    series: np.ndarray
    #: the estimated plate's samples, its design family's grid and tables, its output
    samples: np.ndarray
    #: the harmonics along x the estimator reads (PlateModel.rows), or (0, 5)
    plate_rows: np.ndarray
    periods: np.ndarray
    amplitudes: np.ndarray
    tables: np.ndarray
    #: (2m, n, cols) the gains' derivative along the shape (PlateModel.shape_gains)
    shape_gains: np.ndarray
    estimate_out: np.ndarray
    #: (n_steps + 1, 3) the air's velocity, or (0, 3) without wind
    wind: np.ndarray
    #: (n_steps + 1, 5) the deck's believed heave and the truth (deck_belief), or (0, 5)
    deck_table: np.ndarray
    #: (n_steps + 1, 5) the tilted deck's plane (deck_belief.surface), or (0, 5)
    deck_surface: np.ndarray
    #: (n, 3) the rows (k, A_k, ϑ_k) of platform.harmonics_y, or (0, 3)
    lateral_rows: np.ndarray
    #: (n_steps + 1, 2 + 2n) the estimated sideways motion (lateral_belief), or (0, 2)
    lateral_belief: np.ndarray
