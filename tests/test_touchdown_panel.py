"""The Touchdown panel's account of the phase-locked landing (issue 18), headless: when the
lock was reached, whether the plan waited at its hold altitude, how long the landing took."""

from __future__ import annotations

import dataclasses

import pytest

import orbitland_viz as ov
from orbitland_viz.dashboard.touchdown import strategy_text, touchdown_text


def _late(case1, duration: float) -> ov.Scenario:
    """Half a period out of phase, the hold 1 m above the plate (1.75 m, reached at 13 s):
    the lock comes at ~28 s, after the plan has reached the hold."""
    s = case1.replace(control=ov.Control(landing="phase-locked", lock_hold_height=1.0),
                      initial_state=dataclasses.replace(case1.initial_state, x=-0.35,
                                                        xdot=-0.44))
    return s.with_values("task.duration", duration)


def test_late_lock_says_when_it_locked_how_long_it_waited_and_how_long_it_took(case1,
                                                                               design1):
    run = ov.run(_late(case1, 90.0), design_result=design1)
    td = run.metrics.touchdown
    assert run.lock_time is not None and td is not None and td.landed
    text = touchdown_text(run)
    assert f"locked at t = {run.lock_time:.2f} s" in text
    # the plan reached 1.75 m at 5 + 0.25 / (1.25 / 40) = 13 s and waited until the lock
    assert ("waited at the hold altitude (1.00 m above the plate) from t = 13.00 s to "
            f"{run.lock_time:.2f} s") in text
    assert f"The landing took {td.time:.2f} s" in text
    assert f"{td.time - run.lock_time:.2f} s after the lock" in text
    assert td.time == pytest.approx(run.lock_time + 0.99 / (1.25 / 40), abs=0.5)


def test_never_locked_says_it_waited_and_did_not_touch_down(case1, design1):
    run = ov.run(_late(case1, 20.0), design_result=design1)    # too short to lock
    assert run.lock_time is None and run.metrics.touchdown is None
    text = strategy_text(run)
    assert "never locked within the run" in text
    assert "waited at the hold altitude, 1.00 m above the plate, and did not touch down" in text


def test_paper_strategy_text_is_unchanged(case1, design1):
    run = ov.run(case1, design_result=design1)
    assert strategy_text(run) == ("**Strategy: paper**: the descent follows the time plan, "
                                  "from t = 5 s to 45 s.")
