"""The records the loop's driver takes: one per stage, bundled. Each is a NamedTuple, which
numba reads by field; :mod:`orbitland_viz.loop.build` is the one place that makes them."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .constraint_shape import ConstraintShape
from .exits import LoopTask
from .lateral_axis import LateralAxis
from .measurement import Measurement
from .observer import DisturbanceObserver
from .plant import Plant
from .plate_belief import DesignPlate, PlateModel
from .supervisor import PhaseLock, Plan


class Controller(NamedTuple):
    """The control law's own data: the model the feedback (14) inverts and the design's
    gains (22)-(23)."""

    #: the model's mass, kg
    mass: float
    #: Γ⁻¹ of (22), one per input
    gamma_inv: np.ndarray
    #: the tilt row of the constraint family (1 φ, 2 θ, 3 ψ) and the constant angles
    tilt: int
    ref_angles: np.ndarray
    #: the design's gain table (simulate.gain_table): R's rows and their derivatives
    table: np.ndarray
    #: ẏ1 = ż − ż* (ERRATA 8) instead of ż
    feedforward: bool
    #: R on the orbital phase instead of time (ERRATA 9)
    phase_schedule: bool
    lateral: LateralAxis
    observer: DisturbanceObserver


class LoopRecords(NamedTuple):
    """Everything one run of the loop reads, stage by stage (docs/architecture.md)."""

    task: LoopTask
    sensor: Measurement
    design: DesignPlate
    plate: PlateModel
    shape: ConstraintShape
    lock: PhaseLock
    plan: Plan
    controller: Controller
    plant: Plant
