"""A real Monte-Carlo sweep, serial and in this process (issue 33: mutmut's survivors of
``montecarlo.run`` and ``_run_chunk``, docs/mutation_testing.md): every run's recorded
outcome is the outcome of ``ov.run`` on the scenario rebuilt from its recorded factors and
seeds, with gusts and measurement noise on so that a run's seeds change its trajectory.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import basin, montecarlo

N = 5


@pytest.fixture(scope="module")
def sweep(case1):
    """Phase-locked case 1 swept as ``paper`` over 50 s: seed 15 gives two runs without
    touchdown, two that miss and one that lands."""
    locked = case1.with_values("control.landing", "phase-locked")
    gusty = locked.replace(
        uncertainty=dataclasses.replace(case1.uncertainty, wind_gust_intensity=0.3),
        noise=dataclasses.replace(case1.noise, enabled=True))
    res = montecarlo.run(gusty, {"thrust_gain_error": 0.3}, N, strategy="paper",
                         duration=50.0, seed=15, workers=1, chunk_size=3)
    return gusty, res


def test_each_runs_outcome_is_the_replay_of_its_factors_and_seeds(sweep):
    _, res = sweep
    assert res.complete
    for k in range(N):
        r = ov.run(res.scenario_of(k))
        td = r.metrics.touchdown
        assert res.sim_status[k] == basin.SIM_STATUS.index(r.status), k
        assert not res.nonfinite[k]
        if td is None:
            assert res.status[k] == basin.NO_TOUCHDOWN, k
            assert math.isnan(res.offset[k]) and math.isnan(res.touchdown_time[k])
            assert math.isnan(res.rel_speed[k])
            continue
        assert res.status[k] == (basin.LANDED if td.landed else basin.MISSED), k
        assert res.offset[k] == pytest.approx(math.hypot(td.offset_x, td.offset_y), abs=1e-12)
        assert res.rel_speed[k] == pytest.approx(td.rel_speed, abs=1e-12)
        assert res.touchdown_time[k] == pytest.approx(td.time, abs=1e-12)


def test_the_sweep_is_its_strategy_its_duration_and_distinct_seeds(sweep):
    _, res = sweep
    assert res.scenario.control.landing == "paper"
    assert res.scenario.task.duration == 50.0
    assert res.seed == 15 and res.sea_seeds is None
    names, values, seeds = montecarlo.draw(res.scenario, {"thrust_gain_error": 0.3}, N, 15)
    assert res.factors == names == ("thrust_gain_error",)
    np.testing.assert_array_equal(res.values, values)
    np.testing.assert_array_equal(res.seeds, seeds)
    # the seeds matter: the same factors with the seeds of run 0 give another trajectory
    s1 = res.scenario_of(1)
    s1_other = s1.replace(uncertainty=dataclasses.replace(
        s1.uncertainty, gust_seed=int(res.seeds[0, 0])))
    assert np.abs(ov.run(s1).state - ov.run(s1_other).state).max() > 1e-3
    # every outcome is there, and no two runs alike (identical rows would hide a mixed-up row)
    assert set(res.status) == {basin.LANDED, basin.MISSED, basin.NO_TOUCHDOWN}
    assert len(set(np.round(res.offset[np.isfinite(res.offset)], 9))) == 3


def test_a_cancelled_sweep_keeps_what_ran_and_leaves_the_rest_not_run(case1):
    """Cancelled after its first chunk of two: those two runs are there (a code, a
    simulation status), the other two are NOT_RUN with NaN figures, simulation status −1
    and not non-finite; progress was told 0 and 2 of 4; the sweep says it is incomplete,
    and its elapsed time is the call's."""
    stop = threading.Event()
    told = []

    def progress(done, total):
        told.append((done, total))
        if done >= 2:
            stop.set()

    t0 = time.perf_counter()
    res = montecarlo.run(case1, {"thrust_gain_error": 0.2}, 4, duration=10.0, seed=3,
                         workers=1, chunk_size=2, progress=progress, cancel=stop)
    wall = time.perf_counter() - t0
    assert not res.complete and told == [(0, 4), (2, 4)]
    assert 0.0 < res.elapsed <= wall
    ran, rest = slice(0, 2), slice(2, 4)
    assert set(res.status[ran]) <= {basin.LANDED, basin.MISSED, basin.NO_TOUCHDOWN}
    assert np.all(res.sim_status[ran] == basin.SIM_STATUS.index("ok"))
    assert np.all(res.status[rest] == basin.NOT_RUN)
    for name in ("offset", "rel_speed", "touchdown_time"):
        assert np.isnan(getattr(res, name)[rest]).all(), name
    assert np.all(res.sim_status[rest] == -1) and not res.nonfinite.any()


class _Recording(ThreadPoolExecutor):
    """An executor that counts the chunks handed to it."""

    def __init__(self):
        super().__init__(max_workers=1)
        self.chunks = 0

    def submit(self, fn, *args, **kwargs):
        self.chunks += 1
        return super().submit(fn, *args, **kwargs)


def test_a_sweep_given_an_executor_runs_on_it_with_the_same_outcomes(case1):
    """The runs go to the executor given (a Dask client's, say), one task per chunk, and
    come back as the serial sweep's."""
    spread = {"thrust_gain_error": 0.2}
    serial = montecarlo.run(case1, spread, 2, duration=10.0, seed=4, workers=1)
    with _Recording() as pool:
        res = montecarlo.run(case1, spread, 2, duration=10.0, seed=4, executor=pool,
                             chunk_size=1)
    assert pool.chunks == 2 and res.complete
    for name in ("status", "sim_status", "offset", "rel_speed", "touchdown_time"):
        np.testing.assert_array_equal(getattr(res, name), getattr(serial, name), name)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_a_bad_worker_count_is_refused_before_any_run(case1, workers):
    with pytest.raises(ov.ScenarioError) as err:
        montecarlo.run(case1, {"thrust_gain_error": 0.2}, 2, duration=10.0, workers=workers)
    assert err.value.path == "workers"
