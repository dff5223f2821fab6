"""The Touchdown panel's account in the cases no simulated run of the suite reaches cheaply
(issue 33: mutmut's survivors of ``dashboard/touchdown.py``, docs/mutation_testing.md): a
phase-locked run that loses its lock, one whose hold is the start altitude, one that locks
but never touches down, a failed run that crossed the landing altitude first, offsets over
5 cm and an estimate with a missing value.

The runs are paper case 1's run with the arrays the panel reads (``t``, ``z_ref``,
``locked``, ``lock_time``, the metrics) replaced by hand: the panel is a view of those
arrays, so each expected number below is written from the arrays set here.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz.dashboard.touchdown import TouchdownPanel, strategy_text, touchdown_text
from orbitland_viz.metrics import EstimationErrors

DT = 0.01


def _locked_run(run1, *, hold_height: float, z_alt: np.ndarray, locked: np.ndarray,
                lock_time: float | None, td_time: float | None):
    """run1 as a phase-locked run with the altitude plan ``z_alt`` (m, up) and lock flags."""
    s = run1.scenario.replace(control=ov.Control(landing="phase-locked",
                                                 lock_hold_height=hold_height))
    t = np.arange(z_alt.size) * DT
    m = run1.metrics
    td = None if td_time is None else dataclasses.replace(m.touchdown, time=td_time)
    return dataclasses.replace(run1, scenario=s, t=t, z_ref=-z_alt, locked=locked,
                               lock_time=lock_time,
                               metrics=dataclasses.replace(m, touchdown=td))


def _plan(n: int, pieces: list[tuple[int, float]]) -> np.ndarray:
    """An altitude plan held at the value of each (first index, value) piece."""
    z = np.empty(n)
    for (i0, v), (i1, _) in zip(pieces, [*pieces[1:], (n, 0.0)], strict=True):
        z[i0:i1] = v
    return z


def test_a_lock_lost_twice_waits_climbs_back_and_lands(run1):
    """Hold 1 m above the plate (1.75 m); the plan sits there from 13 s to 28.5 s, locked
    at 28 s, loses the lock twice, touches down at 61.37 s."""
    n = 7000
    z = _plan(n, [(0, 2.0), (1000, 1.9), (1300, 1.75), (2851, 1.2)])
    locked = np.zeros(n, bool)
    locked[2800:3500] = True
    locked[3600:4000] = True
    locked[4100:] = True
    run = _locked_run(run1, hold_height=1.0, z_alt=z, locked=locked, lock_time=28.0,
                      td_time=61.37)
    text = strategy_text(run)
    assert text == (
        "**Strategy: phase-locked**: the descent started on the plan's ramp at t = 5 s while "
        "the phase locked; **locked at t = 28.00 s**; it waited at the hold altitude (1.00 m "
        "above the plate) from t = 13.00 s to 28.50 s; the lock was lost 2× and the plan "
        "climbed back to the hold altitude. **The landing took 61.37 s** (touchdown "
        "56.37 s after the descent began, 33.37 s after the lock).")


def test_a_hold_at_the_start_altitude_counts_only_from_the_ramps_start(run1):
    """lock_hold_height past the start: the hold is the start altitude itself, where the plan
    also sits before the ramp starts (5 s); the wait is from 5 s to the lock."""
    n = 4000
    z = _plan(n, [(0, 2.0), (2001, 1.5)])
    locked = np.zeros(n, bool)
    locked[2000:] = True
    run = _locked_run(run1, hold_height=1.25, z_alt=z, locked=locked, lock_time=20.0,
                      td_time=None)
    text = strategy_text(run)
    assert ("waited at the hold altitude (1.25 m above the plate) from t = 5.00 s to "
            "20.00 s") in text
    assert text.endswith("**locked at t = 20.00 s**; it waited at the hold altitude "
                         "(1.25 m above the plate) from t = 5.00 s to 20.00 s. No "
                         "touchdown within the run.")
    assert "lost" not in text


def test_a_lock_before_the_hold_is_the_papers_plan_and_one_sample_is_no_wait(run1):
    """The plan passes the hold altitude in one sample (no wait: it needs two), locked
    before; without lock flags nothing is said about losing it."""
    n = 3000
    z = np.linspace(2.0, 1.0, n)
    z[1500] = 1.75                              # one sample exactly at the hold
    run = _locked_run(run1, hold_height=1.0, z_alt=z, locked=None, lock_time=7.5,
                      td_time=29.0)
    text = strategy_text(run)
    assert text.startswith("**Strategy: phase-locked**: the descent started on the plan's "
                           "ramp at t = 5 s while the phase locked; **locked at t = 7.50 s** "
                           "(before the ramp reached the hold altitude: the paper's plan). ")
    assert "waited" not in text and "lost" not in text
    z[1501] = 1.75                              # two samples: a wait from 15 s to 15.01 s
    run = dataclasses.replace(run, z_ref=-z)
    assert "from t = 15.00 s to 15.01 s" in strategy_text(run)


def test_a_failed_run_that_crossed_the_landing_altitude_says_it_is_not_a_landing(run1):
    run = dataclasses.replace(run1, status="diverged", reason="|I| grew past 10 at t = 59 s")
    text = touchdown_text(run)
    assert text.startswith("**Status: diverged** — |I| grew past 10 at t = 59 s\n\n### ")
    assert ("The vehicle crossed the landing altitude before the run failed; this is not a "
            "landing, the numbers only say where it crossed.\n\n") in text
    assert "crossed the landing altitude" not in touchdown_text(run1)


def test_offsets_and_errors_over_five_centimetres_are_shown_in_centimetres(run1):
    """Offsets of 12.34 and −24.68 cm, a ramp altitude error of 5.678 cm, on the deck at
    (23.4, −56.7) cm: at 1 % more each would print differently."""
    m = run1.metrics
    td = dataclasses.replace(m.touchdown, offset_x=0.1234, offset_y=-0.2468,
                             deck_position=(0.234, -0.567))
    run = dataclasses.replace(run1, metrics=dataclasses.replace(
        m, touchdown=td, ramp_altitude_error=0.05678))
    text = touchdown_text(run)
    assert "| offset x (vehicle − plate) | +12.3 cm |" in text
    assert "| offset y | -24.7 cm |" in text
    assert "| on the deck (its own axes) | (+23.4, -56.7) cm |" in text
    assert "mean altitude error on the ramp: +5.68 cm" in text


def test_an_estimate_shows_each_error_and_a_dash_for_a_missing_one(run1):
    """Estimate − truth of 6.78 cm, −12.5 ms and 0.1 rad at touchdown; without a touchdown
    each is "—"; the convergence line stays above it."""
    m = run1.metrics
    est = EstimationErrors(0.0678, -0.0125, 0.1, 0.0321, 0.0045, 0.05)
    run = dataclasses.replace(run1, metrics=dataclasses.replace(m, estimation=est))
    text = touchdown_text(run)
    assert ("**Plate estimate − truth** at touchdown: A +6.78 cm, T -12.50 ms, phase "
            f"{math.degrees(0.1):+.2f} °; RMS over the run: A 3.21 cm, T 4.5 ms, phase "
            f"{math.degrees(0.05):.2f}°") in text
    assert f"convergence to the orbit: {m.convergence_time:.2f} s" in text
    none = EstimationErrors(None, None, None, 0.0321, 0.0045, 0.05)
    run = dataclasses.replace(run1, metrics=dataclasses.replace(m, estimation=none))
    assert "at touchdown: A —, T —, phase —; RMS" in touchdown_text(run)


def test_the_panel_shows_a_placeholder_then_the_runs_text(run1):
    made = []

    def add_markdown(content):
        made.append(SimpleNamespace(content=content))
        return made[-1]

    gui = SimpleNamespace(add_markdown=add_markdown)
    empty = TouchdownPanel(gui, None)
    assert empty.text.content == "*no run yet*"
    panel = TouchdownPanel(gui, run1)
    assert panel.text.content == touchdown_text(run1)
    other = dataclasses.replace(run1, scenario=run1.scenario.with_values(
        "control.landing", "phase-locked"))
    empty.show(other, run1)
    assert empty.text.content == touchdown_text(other, run1)
    assert "#### The two strategies, same setting" in empty.text.content
    assert len(made) == 2


@pytest.mark.parametrize("lost", [1, 3])
def test_the_losses_are_counted_from_the_lock_flags(run1, lost):
    n = 2000
    locked = np.zeros(n, bool)
    for i in range(lost):
        locked[100 + 400 * i:300 + 400 * i] = True
    locked[100 + 400 * lost:] = True            # locked at the end: ``lost`` losses
    run = _locked_run(run1, hold_height=1.0, z_alt=np.full(n, 1.9), locked=locked,
                      lock_time=1.0, td_time=None)
    assert f"the lock was lost {lost}×" in strategy_text(run)


def test_a_hard_landing_and_the_wait_above_the_deck_are_shown(run1):
    m = run1.metrics
    hard = dataclasses.replace(m.touchdown, landed=False, hard=True, wait_time=1.234)
    text = touchdown_text(dataclasses.replace(run1, metrics=dataclasses.replace(
        m, touchdown=hard)))
    assert "| on the plate | no, a hard landing |" in text
    assert "| wait above the deck | 1.23 s |" in text
    none = dataclasses.replace(m.touchdown, wait_time=None)
    text = touchdown_text(dataclasses.replace(run1, metrics=dataclasses.replace(
        m, touchdown=none)))
    assert "| wait above the deck | — |" in text
    assert "| on the plate | yes |" in text
