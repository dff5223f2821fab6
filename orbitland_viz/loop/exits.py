"""How a run ends, judged on the true state after each step, and what each step records.

Status codes: 0 ok, 1 diverged (non-finite or runaway state), 2 flipped (|φ| or |θ| past
the limit), 3 ground (altitude below zero before touchdown). Non-finite first, then the
flip limit, then a runaway: an attitude that leaps past 80° in one step is reported as the
flip it is.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .jit import stage

OK, DIVERGED, FLIPPED, GROUND = 0, 1, 2, 3
STATUS_NAMES = {OK: "ok", DIVERGED: "diverged", FLIPPED: "flipped", GROUND: "ground"}
RUNAWAY = 1e4  # m, m/s or rad: far outside anything the controller can bring back
#: touched down within this of the deck, m (metrics.TOUCHDOWN_TOLERANCE)
TOUCHDOWN_BAND = 0.01


class LoopTask(NamedTuple):
    """The run's length and its end conditions. Built by :func:`orbitland_viz.loop.build.task`."""

    n_steps: int
    dt: float
    g: float
    #: |φ| or |θ| past this, rad: flipped
    flip_limit: float
    #: the plate's altitude: touched down within 1 cm of it
    landing_altitude: float
    #: end (ok) once touched down and the plan has reached the plate: a sweep has its answer
    stop_at_touchdown: bool


class Outputs(NamedTuple):
    """The arrays each step fills (n_steps + 1 rows)."""

    t: np.ndarray
    state: np.ndarray
    zeta: np.ndarray
    inputs: np.ndarray
    z_ref: np.ndarray
    #: [δ, ε, locked, ν'] per step
    landing: np.ndarray


@stage
def record(t_out, state_out, zeta_out, input_out, zref_out, landing_out, k, t, s, zeta,
           inputs, guide, lock_state):
    """Row k of every output (the arrays of :class:`Outputs`); ``inputs`` = (u, τ̄)."""
    t_out[k] = t
    zref_out[k] = -(guide.altitude + guide.heave) if guide.heaving else -guide.altitude
    for j in range(12):
        state_out[k, j] = s[j]
    for j in range(zeta.shape[0]):
        zeta_out[k, j] = zeta[j]
    for j in range(4):
        input_out[k, j] = inputs[j]
    landing_out[k, 0] = guide.delta
    landing_out[k, 1] = lock_state.eps
    landing_out[k, 2] = 1.0 if lock_state.locked else 0.0
    landing_out[k, 3] = guide.nu_p


@stage
def check(task, s, u, touched, altitude_ref, deck_altitude):
    """(status, stop, touched) after a step's record: stop with a failure's status, or (ok)
    at touchdown when ``task.stop_at_touchdown``. ``altitude_ref`` is the plan's altitude
    above the deck's mean, ``deck_altitude`` where the deck truly is."""
    finite = math.isfinite(u)
    runaway = False
    for j in range(12):
        if not math.isfinite(s[j]):
            finite = False
        elif abs(s[j]) > RUNAWAY:
            runaway = True
    if not finite:
        return DIVERGED, True, touched
    if abs(s[3]) > task.flip_limit or abs(s[4]) > task.flip_limit:
        return FLIPPED, True, touched
    if runaway:
        return DIVERGED, True, touched
    altitude = -s[2]
    if abs(altitude - deck_altitude) <= TOUCHDOWN_BAND:
        touched = True
    if task.stop_at_touchdown and touched and altitude_ref == task.landing_altitude:
        return OK, True, touched
    if altitude < 0.0 and not touched:
        return GROUND, True, touched
    return OK, False, touched
