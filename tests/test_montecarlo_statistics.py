"""Monte-Carlo statistics on full, partial and cancelled sweeps (issue 33).

The results are built by hand (no simulation) with known outcomes, and every figure is
checked against an independent computation: the landing probability against the count,
its interval against scipy's Wilson interval over the runs that ran (not the runs asked
for), the quantiles against numpy's over the runs that touched down, the summary, the
summary line, the worst runs and the sensitivity of a sweep that never ran.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binomtest, spearmanr

from orbitland_viz import basin, montecarlo
from orbitland_viz.scenario import Scenario

L, M, NT, D, NR = (basin.LANDED, basin.MISSED, basin.NO_TOUCHDOWN, basin.DIVERGED,
                   basin.NOT_RUN)
#: a run whose sea state the Scenario refused: ran, not landed, nothing to replay
REF = basin.REFUSED


def _result(status: list[int], complete: bool) -> montecarlo.MonteCarloResult:
    n = len(status)
    st = np.array(status, dtype=np.int8)
    rng = np.random.default_rng(5)
    touched = np.isin(st, (L, M))
    offset = np.where(touched, rng.uniform(0.0, 0.2, n), np.nan)
    offset[st == M] += 0.5                               # the missed ones are off the plate
    speed = np.where(touched, rng.uniform(0.0, 0.3, n), np.nan)
    values = np.column_stack([np.linspace(-0.1, 0.1, n), rng.integers(0, 20, n) / 1000])
    sim = np.where(st == NR, -1, np.where(st == D, 1, 0)).astype(np.int8)
    return montecarlo.MonteCarloResult(
        Scenario(), ("mass_error", "measurement_delay"), values,
        np.arange(2 * n, dtype=np.int64).reshape(n, 2), st, offset, speed,
        np.where(touched, 40.0, np.nan), sim, np.zeros(n, bool), 1.5, complete, seed=3)


def _wilson(k: int, n: int) -> tuple[float, float]:
    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return ci.low, ci.high


FULL = [L] * 17 + [M] * 2 + [NT, D]                            # 21 runs, all ran
#: 8 of 20 ran, cancelled; the chunks finish out of order, so the runs that ran are spread
PARTIAL = [L, NR, L, NR, M, L, NR, NR, D, L, NR, L, NR, NR, L, NR, NR, NR, NR, NR]


@pytest.mark.parametrize(("status", "complete", "landed", "ran"),
                         [(FULL, True, 17, 21), (PARTIAL, False, 6, 8),
                          ([L] * 5 + [NR] * 3, False, 5, 5), ([M, D, NT, M], True, 0, 4),
                          ([L, REF, L, L, REF, NR], False, 3, 5)])
def test_the_landing_probability_and_its_interval_count_the_runs_that_ran(
        status, complete, landed, ran):
    res = _result(status, complete)
    p, lo, hi = res.landing_probability()
    assert p == landed / ran
    want_lo, want_hi = _wilson(landed, ran)
    assert lo == pytest.approx(want_lo, abs=1e-12) and hi == pytest.approx(want_hi, abs=1e-12)
    assert 0.0 <= lo <= p <= hi <= 1.0
    # a narrower interval at a lower confidence, the same centre rule
    _, lo90, hi90 = res.landing_probability(0.90)
    ci90 = binomtest(landed, ran).proportion_ci(0.90, method="wilson")
    assert (lo90, hi90) == pytest.approx((ci90.low, ci90.high), abs=1e-12)
    assert hi90 - lo90 < hi - lo
    counts = res.counts()
    assert counts == {"landed": status.count(L), "missed": status.count(M),
                      "no touchdown": status.count(NT), "diverged": status.count(D),
                      "refused": status.count(REF), "not run": status.count(NR)}
    s = res.summary()
    assert s["runs"] == len(status) and s["complete"] is complete
    assert s["landing_probability"] == p and s["ci95_wilson"] == [lo, hi]


def test_the_quantiles_are_over_the_runs_that_touched_down():
    res = _result(PARTIAL, False)
    touched = np.isin(res.status, (L, M))
    q = res.quantiles((0.05, 0.5, 1.0))
    for name, x in (("offset_m", res.offset), ("rel_speed_m_s", res.rel_speed)):
        for key, level in (("q5", 0.05), ("q50", 0.5), ("q100", 1.0)):
            assert q[name][key] == pytest.approx(np.quantile(x[touched], level), rel=1e-12)


def test_the_summary_line_of_a_partial_sweep_says_what_did_not_run():
    full, part = _result(FULL, True), _result(PARTIAL, False)
    line = part.summary_line()
    p, lo, hi = part.landing_probability()
    assert "20 runs, landed 6" in line
    assert f"p = {100 * p:.1f}%, 95% Wilson [{100 * lo:.1f}%, {100 * hi:.1f}%]" in line
    assert "missed 1, no touchdown 0, diverged 1, not run 12 (cancelled)" in line
    med = np.median(part.offset[np.isin(part.status, (L, M))])
    assert f"median offset {1e3 * med:.1f} mm" in line
    assert "not run" not in full.summary_line() and "cancelled" not in full.summary_line()


def test_the_worst_runs_are_the_failures_first_and_never_one_that_did_not_run():
    res = _result(PARTIAL, False)
    worst = res.worst(20)
    assert [w["outcome"] for w in worst] == ["diverged", "missed"] + ["landed"] * 6
    offsets = [w["offset_m"] for w in worst[2:]]
    assert offsets == sorted(offsets, reverse=True)
    assert all(res.status[w["run"]] != NR for w in worst)  # the 12 not run are not listed


def test_the_sensitivity_of_a_partial_sweep_ranks_only_the_runs_that_ran():
    res = _result(PARTIAL, False)
    ran = res.status != NR
    fail = (res.status[ran] != L).astype(float)
    sens = res.sensitivity()
    for j, f in enumerate(res.factors):
        assert sens[f]["failure"] == pytest.approx(spearmanr(res.values[ran, j], fail)[0],
                                                   abs=1e-12)
        landed = res.status == L
        assert sens[f]["offset"] == pytest.approx(
            spearmanr(res.values[landed, j], res.offset[landed])[0], abs=1e-12)


def test_a_sweep_cancelled_before_any_run_has_no_probability_and_says_so():
    res = _result([NR] * 6, False)
    p, lo, hi = res.landing_probability()
    assert math.isnan(p) and math.isnan(lo) and math.isnan(hi)
    assert res.worst(5) == []
    assert all(math.isnan(v) for s in res.sensitivity().values() for v in s.values())
    assert res.most_sensitive() is None
    q = res.quantiles()
    assert all(math.isnan(v) for d in q.values() for v in d.values())
    line = res.summary_line()
    assert "6 runs, landed 0" in line and "not run 6 (cancelled)" in line
    assert "median offset n/a" in line
