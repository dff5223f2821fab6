"""Monte-Carlo's inputs and helpers at their edges, without a simulation (issue 33: the
survivors of mutmut on montecarlo.py): every refusal names its field and carries the
value given; the edges of each range are accepted; the delay's range is snapped onto
whole steps; the seeds each run gets; Spearman's and Wilson's small cases; no warning
reaches the user for a sweep with nothing to rank."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from scipy.stats import binomtest, spearmanr

from orbitland_viz import montecarlo
from orbitland_viz.scenario import Scenario, ScenarioError, Uncertainty

BASE = Scenario()


def _refused(call, path: str, value, needle: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as err:
        call()
    assert err.value.path == path
    if isinstance(value, float) and math.isnan(value):
        assert math.isnan(err.value.value)
    else:
        assert err.value.value == value
    assert needle in str(err.value)
    return err.value


@pytest.mark.parametrize(("text", "path", "value", "needle"), [
    (5, "spread", 5, "name=value pairs"),
    (None, "spread", None, "name=value pairs"),
    ("  ", "spread", "  ", "name=value pairs"),
    ("mass_error", "spread", "mass_error", "must be name=value"),
    ("mass=0.1", "spread.mass", "0.1", "unknown factor"),
    ("mass_error=0.1,mass_error=0.2", "spread.mass_error", "0.2", "given twice"),
    ("mass_error=abc", "spread.mass_error", "abc", "a number ≥ 0"),
    ("mass_error=-0.5", "spread.mass_error", "-0.5", "finite number ≥ 0"),
    ("mass_error=inf", "spread.mass_error", "inf", "finite number ≥ 0"),
])
def test_parse_spread_refusals_carry_the_item(text, path, value, needle):
    _refused(lambda: montecarlo.parse_spread(text), path, value, needle)


def test_parse_spread_gives_floats_and_accepts_zero():
    out = montecarlo.parse_spread("mass_error=0, wind_x = 1.5")
    assert out == {"mass_error": 0.0, "wind_x": 1.5}
    assert all(type(v) is float for v in out.values())


@pytest.mark.parametrize(("spread", "path", "value", "needle"), [
    ({}, "spread", {}, "at least one factor (or be empty for a sea scenario"),
    ("mass_error=0.1", "spread", "mass_error=0.1", "at least one factor"),
    ({"mass": 0.1}, "spread.mass", 0.1, "unknown factor; allowed: mass_error"),
    ({"mass_error": True}, "spread.mass_error", True, "finite number ≥ 0"),
    ({"mass_error": "0.1"}, "spread.mass_error", "0.1", "finite number ≥ 0"),
    ({"mass_error": math.nan}, "spread.mass_error", math.nan, "finite number ≥ 0"),
    ({"mass_error": -0.1}, "spread.mass_error", -0.1, "finite number ≥ 0"),
    ({"mass_error": 2.0}, "spread.mass_error", 2.0, "takes mass_error to -2"),
    ({"wind_y": 100.0}, "spread.wind_y", 100.0, "takes wind_mean to"),
])
def test_the_spread_refusals_name_the_factor_and_its_value(spread, path, value, needle):
    _refused(lambda: montecarlo.validate(BASE, spread, 10, 0), path, value, needle)


def test_the_edges_of_the_counts_and_a_zero_spread_are_accepted():
    assert montecarlo.validate(BASE, {"mass_error": 0.0}, 1, 0) == BASE
    assert montecarlo.validate(BASE, {"mass_error": 0.1}, montecarlo.MAX_RUNS, 0) == BASE
    for n in (0, montecarlo.MAX_RUNS + 1, 2.0, True, "5"):
        _refused(lambda n=n: montecarlo.validate(BASE, {"mass_error": 0.1}, n, 0), "n", n,
                 f"[1, {montecarlo.MAX_RUNS}]")
    for seed in (-1, 1.5, "3", False):
        _refused(lambda seed=seed: montecarlo.validate(BASE, {"mass_error": 0.1}, 4, seed),
                 "seed", seed, "whole number ≥ 0")


def test_validate_applies_the_strategy_and_duration_and_checks_the_workers():
    s = montecarlo.validate(BASE, {"mass_error": 0.1}, 4, 0, strategy="phase-locked",
                            duration=30.0)
    assert s.control.landing == "phase-locked" and s.task.duration == 30.0
    with pytest.raises(ScenarioError) as err:
        montecarlo.validate(BASE, {"mass_error": 0.1}, 4, 0, workers=0)
    assert err.value.path == "workers"


def test_the_delays_range_is_snapped_onto_whole_steps():
    """A delay spread whose end is not a whole control step (10.5 ms at 1 kHz) is
    accepted: the ends are snapped (10 ms); the draws are whole steps in [base, base +
    spread] (here from a base of 10 ms: never below it)."""
    base = BASE.replace(uncertainty=Uncertainty(measurement_delay=0.01))
    montecarlo.validate(BASE, {"measurement_delay": 0.0105}, 4, 0)
    _, values, _ = montecarlo.draw(base, {"measurement_delay": 0.0055}, 400, seed=2)
    steps = values[:, 0] * 1000
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert steps.min() == 10 and steps.max() == 15
    with pytest.raises(ScenarioError):   # unsnapped, the same value is refused
        montecarlo._with_factors(BASE, {"measurement_delay": 0.0105})


def test_the_seeds_of_each_run_reach_its_scenario():
    noisy = BASE.replace(noise=dataclasses.replace(BASE.noise, enabled=True))
    names, values, seeds = montecarlo.draw(noisy, {"mass_error": 0.1}, 50, seed=4)
    assert seeds.shape == (50, 2) and seeds.dtype == np.int64
    assert seeds.min() >= 0 and seeds.max() < 2**32
    assert len(np.unique(seeds)) == 100
    s = montecarlo._with_factors(noisy, {"mass_error": 0.05}, gust_seed=7, noise_seed=9)
    assert s.uncertainty.gust_seed == 7 and s.noise.seed == 9
    assert s.uncertainty.mass_error == 0.05
    quiet = montecarlo._with_factors(BASE, {"mass_error": 0.05}, gust_seed=7, noise_seed=9)
    assert quiet.noise == BASE.noise                     # noise off: its seed is left alone
    assert montecarlo._with_factors(noisy, {}, noise_seed=None).noise == noisy.noise
    n = len(seeds)
    res = montecarlo.MonteCarloResult(
        noisy, names, values, seeds, np.zeros(n, np.int8), np.zeros(n), np.zeros(n),
        np.zeros(n), np.zeros(n, np.int8), np.zeros(n, bool), 0.0, True)
    for i in (0, 17, 49):
        si = res.scenario_of(i)
        assert si.uncertainty.gust_seed == seeds[i, 0] and si.noise.seed == seeds[i, 1]
        assert si.uncertainty.mass_error == pytest.approx(values[i, 0])


def test_spearman_at_its_smallest_and_its_edges():
    assert montecarlo.spearman([1, 2, 3], [1, 3, 2]) == pytest.approx(0.5)
    assert montecarlo.spearman([0.0, 0.5, 1.0], [3.0, 1.0, 2.0]) == pytest.approx(
        spearmanr([0.0, 0.5, 1.0], [3.0, 1.0, 2.0])[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # no "invalid value" on the way
        assert math.isnan(montecarlo.spearman([1, 1, 1, 1], [1, 2, 3, 4]))
        assert math.isnan(montecarlo.spearman([1, 2, 3, 4], [5, 5, 5, 5]))
        assert math.isnan(montecarlo.spearman([1, 2], [2, 1]))


def test_wilson_for_one_run_and_none():
    for k in (0, 1):
        ci = binomtest(k, 1).proportion_ci(0.95, method="wilson")
        assert montecarlo.wilson_interval(k, 1) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert all(math.isnan(v) for v in montecarlo.wilson_interval(0, 0))


def test_nothing_ran_gives_nan_without_a_warning():
    n = 4
    res = montecarlo.MonteCarloResult(
        BASE, ("mass_error",), np.zeros((n, 1)), np.zeros((n, 2), np.int64),
        np.full(n, montecarlo.basin.NOT_RUN, np.int8), np.full(n, np.nan),
        np.full(n, np.nan), np.full(n, np.nan), np.full(n, -1, np.int8),
        np.zeros(n, bool), 0.0, False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # "Mean of empty slice" would show
        p, lo, hi = res.landing_probability()
        assert math.isnan(p) and math.isnan(lo) and math.isnan(hi)
