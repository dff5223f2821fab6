"""Issue 14's acceptance on the 7×7 (x0, ẋ0) grid: phase-locked landings on plates that move
as a sum of harmonics, through the basin executors (all six motions: bench_harmonics.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz import basin, pipeline
from orbitland_viz.scenario import Control, Platform, Scenario, Task

PH = math.pi / 4
A = 0.5


@pytest.mark.slow
@pytest.mark.parametrize("harmonics, symmetric, goal", [
    (((3, 0.1 * A, 3 * PH + math.pi),), True, 0.01),      # A_3 = 0.1·A_λ, in phase
    (((2, 0.15 * A, 0.3),), False, 0.02),                 # A_2 = 0.15·A_λ, asymmetric
], ids=["A3=0.1A", "A2=0.15A"])
def test_phase_locked_lands_on_the_true_plate(harmonics, symmetric, goal):
    s = Scenario(platform=Platform(harmonics=harmonics), control=Control(landing="phase-locked"),
                 task=Task(duration=90.0))
    d = pipeline.design(s)
    assert d.diagnostics["symmetric"] == symmetric
    res = basin.sweep(s, grid=7, duration=90.0, workers=1, stop_at_touchdown=True,
                      design_result=d)
    assert res.landed_fraction >= 0.90
    assert res.median_offset <= goal
    assert res.nan_runs == 0
    # the offsets are against the true plate: re-check one landed start in full
    i, j = np.argwhere(res.status == basin.LANDED)[0]
    import dataclasses
    init = dataclasses.replace(s.initial_state, x=float(res.x0[i]), xdot=float(res.xdot0[j]))
    run = pipeline.run(s.replace(initial_state=init))
    td = run.metrics.touchdown
    assert td.landed and abs(td.offset_x - res.offset_x[i, j]) < 1e-9
