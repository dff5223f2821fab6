"""Issue 13's acceptance on the basin executors: with estimation and phase-locked the
vehicle lands on a drifting plate from ≥ 95 % of a 7×7 (x0, ẋ0) grid with a median offset
≤ 1.5 cm; the paper's controller, never told of the drift, does not. (About 30 s: 98 runs;
benchmarks/bench_estimation.py runs all four drift cases.)"""

from __future__ import annotations

import pytest

from orbitland_viz import basin
from orbitland_viz.scenario import Control, Estimation, Platform, Scenario, Task


@pytest.mark.parametrize(("t_rate", "a_rate", "e_t"), [(0.01, 0.004, 0.15),
                                                       (-0.01, -0.004, -0.15)])
def test_a_drifting_plate_is_landed_on_from_the_7x7_grid(t_rate, a_rate, e_t):
    def scenario(on: bool) -> Scenario:
        return Scenario(platform=Platform(period_rate=t_rate, amplitude_rate=a_rate),
                        estimation=Estimation(enabled=on, initial_period_error=e_t),
                        control=Control(landing="phase-locked"), task=Task(duration=90.0))

    est = basin.sweep(scenario(True), grid=7, workers=1, stop_at_touchdown=True)
    assert est.landed_fraction >= 0.95, est.summary_line()
    assert est.median_offset <= 0.015, est.summary_line()
    assert est.nan_runs == 0
    blind = basin.sweep(scenario(False), grid=7, workers=1, stop_at_touchdown=True)
    assert blind.landed_fraction < 0.5, blind.summary_line()
