"""Issue 29's sweep (benchmarks/bench_harmonics_sweep.py), a fast subset: on the paper's
plate, the sweep's own 8 amplitudes of the harmonic the issue found failing, k = 3 at
3ϑ_λ, where it flattens the turning points (a phase on the sweep's grid of 8). Each motion
is refused for a reason the sweep names, or it lands from every start of the 3×3 map
(the benchmark runs the 7×7 one). On the code before issue 29 (e8e5771) this test fails:
the Scenario accepted A_3 = 0.031 m at 3ϑ_λ (6 % of A_λ), which landed from 6 of the 9
starts. (k = 5 at 5ϑ_λ + π takes 20 s
more: the benchmark's.)"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_harmonics_sweep.py"
_SPEC = importlib.util.spec_from_file_location("bench_harmonics_sweep", _PATH)
sweep = importlib.util.module_from_spec(_SPEC)
sys.modules.setdefault(_SPEC.name, sweep)     # its dataclasses look their module up
_SPEC.loader.exec_module(sweep)

T = 5.0
FLATTENING = 3 * sweep.PH


def test_every_flattening_motion_of_the_sweep_lands_or_is_refused_in_words():
    motions = [h for h in sweep.single_motions([3], 8, 8, T)
               if math.isclose(h[0][2], FLATTENING, abs_tol=1e-12)]
    assert len(motions) == 8                      # the phase is on the sweep's grid
    outcomes = [sweep.judge(h, T, grid=3) for h in motions]
    for o in outcomes:
        if o.verdict == sweep.REFUSED:
            assert sweep.refusal_kind(o) != "other", o.reason
        else:
            assert o.verdict == sweep.LANDS, (o.harmonics, o.landed, o.median_offset)
            assert o.landed == 1.0 and o.median_offset <= sweep.OFFSET_GOAL
    verdicts = [o.verdict for o in outcomes]
    # the small ones land (A_3 = 6 % of A_λ among them), the large ones are refused
    assert verdicts[:4] == [sweep.LANDS] * 4 and verdicts[-1] == sweep.REFUSED, verdicts
    assert math.isclose(motions[3][0][1], 0.031, abs_tol=5e-4)


def test_the_long_period_motion_that_locked_too_late_lands_within_the_locks_bound():
    """T = 8 s, A_2 = 0.0675 m at π (the sweep's 4th amplitude of k = 2, on its phase grid),
    the issue's 7×7 map for 90 s. Before the pull-in's wrap hysteresis
    (loop.supervisor.pull_error) it landed from 46 of 49 starts (94 %): three starts half a
    period out of phase stalled near δ = π, locked at 72-87 s, after the lock's own bound
    (landing.lock_time_bound, 59 s at T = 8 s), and did not touch down in time. Now every
    start locks within that bound."""
    from orbitland_viz import basin, landing
    from orbitland_viz.scenario import Control, Platform, Scenario, Task

    period = 8.0
    (h,) = [h for h in sweep.single_motions([2], 8, 8, period)
            if math.isclose(h[0][2], math.pi, abs_tol=1e-12)][3:4]
    assert math.isclose(h[0][1], 0.0675, abs_tol=1e-4)
    s = Scenario(platform=Platform(period=period, harmonics=h),
                 control=Control(landing="phase-locked"), task=Task(duration=90.0))
    res = basin.sweep(s, grid=7, duration=90.0, workers=1, stop_at_touchdown=True)
    assert res.landed_fraction >= sweep.LANDED_GOAL, res.counts()
    assert res.median_offset <= sweep.OFFSET_GOAL
    bound = landing.lock_time_bound(landing.PhaseLockParams.from_scenario(s))
    assert 55.0 < bound < 60.0
    assert np.nanmax(res.lock_time) <= bound, np.nanmax(res.lock_time)
