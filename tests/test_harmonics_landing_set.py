"""Issue 29: every harmonic motion the Scenario accepts lands with ``phase-locked``; the ones
that cannot are refused at validation, in the user's terms (docs/harmonics.md §6).

The full sweep is benchmarks/bench_harmonics_sweep.py; here a fast subset: the motions of
the issue that the Scenario accepted and that never locked (no touchdown from any start),
now landing, and the refusals by their words."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from orbitland_viz import basin, inverse_constraint, turning_points
from orbitland_viz.scenario import Control, Platform, Scenario, ScenarioError, Task

A, T, PH = 0.5, 5.0, math.pi / 4


def _flat(k: int, fraction: float) -> tuple:
    """The k-th odd harmonic whose peaks oppose the fundamental's at the turning points."""
    phase = k * PH if k % 4 == 3 else k * PH - math.pi
    return ((k, fraction * A, phase % (2 * math.pi)),)


def test_the_continuation_keeps_the_sign_of_s_past_a_flat_turning_point():
    """s(λ) past the edges of A_3 = 6 % at 3ϑ_λ: a fixed blend width crossed zero 5 cm out
    (a saddle of (3) beside the orbit and a second orbit with I = 0 at 2 m)."""
    tilt = inverse_constraint.realize(A, T, PH, _flat(3, 0.06)).tilt
    out = np.concatenate([np.linspace(tilt.hi, tilt.hi + 2.0, 2001)[1:],
                          np.linspace(tilt.lo - 2.0, tilt.lo, 2001)[:-1]])
    s = tilt.slope(out)[0]
    assert np.all(np.sign(s) == np.sign(out - tilt.centre))
    # h decreases away from the orbit: no level set I = 0 outside it
    assert np.max(tilt.energy(out)) < 0.0


def test_isochrony_is_zero_for_a_sine_and_the_period_is_kept():
    real = inverse_constraint.realize(A, T, PH, ((3, 0.0, 0.0),))
    e = 9.80665 * (2 * math.pi / T) ** 2 / 9.80665 * A * A
    assert abs(inverse_constraint.period_at_energy(real.tilt, 0.0) - T) < 1e-6
    assert abs(inverse_constraint.period_at_energy(real.tilt, 0.1 * e) - T) < 1e-6
    assert abs(inverse_constraint.isochrony(real.tilt, e)) < 1e-8
    # flattened turning points: longer periods at higher energy, by several % per %
    flat = inverse_constraint.realize(A, T, PH, _flat(3, 0.08)).tilt
    assert inverse_constraint.isochrony(flat, e) > 5.0


def _refusal(harmonics) -> str:
    with pytest.raises(ScenarioError) as exc:
        Platform(harmonics=harmonics)
    return str(exc.value)


def test_a_too_flat_motion_is_refused_with_what_to_change():
    msg = _refusal(_flat(3, 0.08))
    assert msg.startswith("platform.harmonics[0].amplitude = 0.04: the plate's turning "
                          "points are too flat: its acceleration there is 30% of a sine's")
    assert "per 1 % of its energy (a sine's: 0 %" in msg
    assert "shift ϑ_3 by π so that it sharpens them" in msg
    keep = float(re.search(r"keep A_3 below ([0-9.]+) m at this phase", msg).group(1))
    # the advice is right: just below it is accepted, the refused value's phase kept
    Platform(harmonics=((3, 0.99 * keep, _flat(3, 0.08)[0][2]),))
    with pytest.raises(ScenarioError, match="too flat"):
        Platform(harmonics=((3, 1.05 * keep, _flat(3, 0.08)[0][2]),))
    # the shifted phase the message suggests is accepted
    Platform(harmonics=((3, 0.04, (_flat(3, 0.08)[0][2] + math.pi) % (2 * math.pi)),))


def test_the_uncontrollable_case_is_refused_at_validation_not_by_17():
    """k = 5 at 4 % of A_λ: λ̈* = 0 at the turning points (the design said (17) is not
    controllable); now the Scenario refuses it."""
    msg = _refusal(_flat(5, 0.04))
    assert "(17)" not in msg and "Gramian" not in msg
    assert "too flat: its acceleration there is 0% of a sine's" in msg
    assert "is not defined (a turning point is an equilibrium of the limit system" in msg
    assert re.search(r"keep A_5 below 0\.00[0-9]+ m at this phase", msg)


def test_an_even_harmonic_gets_no_phase_advice():
    msg = _refusal(((2, 0.1, 2 * PH + math.pi / 2),))
    assert "too flat: its acceleration there is 20% of a sine's" in msg
    assert "keep A_2 below 0.0" in msg and "shift" not in msg


def test_sharpness_of_a_sine_and_of_a_flattened_one():
    assert abs(turning_points.sharpness(A, T, PH, ()) - 1.0) < 1e-9
    # λ = A sin θ − a sin 3θ about θ = π/2: |λ̈| = ω²(A − 9a), half stroke A − a
    a = 0.04
    assert abs(turning_points.sharpness(A, T, PH, _flat(3, a / A)) - (A - 9 * a) / (A - a)) \
        < 1e-9


@pytest.mark.parametrize("harmonics", [_flat(3, 0.06), _flat(5, 0.015), _flat(7, 0.006)],
                         ids=["k3-6%", "k5-1.5%", "k7-0.6%"])
def test_accepted_flat_motions_land(harmonics):
    """Accepted by the Scenario, so they must land: 3×3 starts over [−1, 1]², 90 s. Before
    the fix the first never touched down from any start (the vehicle wandered to x = −2 m)."""
    s = Scenario(platform=Platform(harmonics=harmonics), control=Control(landing="phase-locked"),
                 task=Task(duration=90.0))
    res = basin.sweep(s, grid=3, duration=90.0, workers=1, stop_at_touchdown=True)
    assert res.landed_fraction == 1.0, res.counts()
    assert res.median_offset < 0.01
