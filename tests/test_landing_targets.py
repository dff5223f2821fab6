"""Issue 18's targets for ``phase-locked``, on its maps: land within the preset's 60 s task,
land from the larger box in 90 s, never touch down unlocked.

The maps are those of the issue (21×21 over [−1, 1]², 11×11 over [−2, 2]²), run to the end
of the task as :func:`orbitland_viz.run` classifies them. The thresholds are the issue's
targets; the maps measure 100 % landed, so a regression of more than 5 % of the starts fails
them. The scheme before issue 18 (hold at the start altitude until locked, then the whole
ramp) is measured on the same grid as the contrast: it fails the first target.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz import basin, landing


@pytest.fixture(scope="module")
def locked(case1):
    return case1.with_values("control.landing", "phase-locked")


def _never_unlocked_at_touchdown(res: basin.BasinResult) -> None:
    """Every landing happened locked, in phase and at the descent's speed."""
    down = np.isfinite(res.touchdown_time)
    assert np.all(res.touchdown_locked[down])
    tol = res.scenario.control.lock_tolerance_deg
    # locked means the filtered |δ| < UNLOCK_FACTOR × tolerance; the raw δ at touchdown
    # (measured with ω, not ω') stays inside that too
    assert np.nanmax(np.abs(res.touchdown_phase_error[down])) < landing.UNLOCK_FACTOR * tol
    # the plan's descent rate (1.25 m / 40 s) and a horizontal speed of a few mm/s
    rate = landing.descent_rate(res.scenario.task)
    assert np.nanmax(res.touchdown_rel_speed[down]) < rate + 0.01
    assert np.nanmin(res.touchdown_rel_speed[down]) > rate - 0.005


def test_lands_within_the_presets_60_s_task(locked, design1):
    res = basin.sweep(locked, grid=21, workers=2, design_result=design1)
    assert res.scenario.task.duration == 60.0 and res.complete
    c = res.counts()
    assert res.landed_fraction >= 0.95, res.ascii()
    assert c["diverged"] == 0 and res.nan_runs == 0
    assert res.median_offset <= 0.01
    _never_unlocked_at_touchdown(res)
    times = res.landing_times()
    # the ramp covers the pull-in: the median landing is the paper's (45 s, 1 cm early)
    assert times["median_s"] == pytest.approx(locked.task.ramp_end, abs=0.5)
    assert times["p95_s"] <= landing.recommended_duration(locked) <= 60.0
    # ε stayed inside its bound, so ω' = ω√(1 + ε) within +9.5 % / −10.6 %
    assert np.max(res.max_modulation) <= locked.control.lock_max_modulation


def test_the_scheme_before_issue_18_fails_the_60_s_target(locked, design1):
    """Holding at the start altitude until locked (lock_hold_height up to the start
    altitude) needs the whole 40 s ramp after the lock: ~half the map never descends."""
    before = locked.with_values("control.lock_hold_height", 1.25)
    res = basin.sweep(before, grid=11, workers=2, design_result=design1)
    assert res.landed_fraction < 0.7
    assert res.counts()["no touchdown"] == res.n_starts - res.counts()["landed"]
    assert math.isinf(res.landing_times()["p95_s"])


def test_lands_from_the_larger_box_within_90_s(locked, design1):
    res = basin.sweep(locked, grid=11, x_range=(-2.0, 2.0), xdot_range=(-2.0, 2.0),
                      duration=90.0, workers=2, design_result=design1)
    c = res.counts()
    assert res.landed_fraction >= 0.95, res.ascii()
    assert c["diverged"] == 0 and res.nan_runs == 0
    assert res.median_offset <= 0.01
    _never_unlocked_at_touchdown(res)
    assert res.landing_times()["p95_s"] <= landing.recommended_duration(locked)
    # the largest tilt is the constraint's own at the widest swing (|x| ≈ 3 m), below the
    # 30° the platform's nominal tilt is held to, far from the 80° flip limit
    assert np.max(res.max_tilt) < 30.0
