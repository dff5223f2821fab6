"""The loop's exits (``loop/exits.py``): how a run ends, judged on the true state after each
step, and the row each step records. Each case is written out by hand from the module's
rules: non-finite first, then the flip limit, then a runaway; touched down within 1 cm of
the deck; a sweep's stop once touched down with the plan at the plate; the ground only
before a touchdown.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pytest

from orbitland_viz.loop import exits

FLIP = math.radians(80.0)
TASK = exits.LoopTask(10, 1e-3, 9.81, FLIP, 0.75, False)
SWEEP = TASK._replace(stop_at_touchdown=True)


def _state(altitude=2.0, phi=0.0, theta=0.0, **entries):
    s = np.zeros(12)
    s[2], s[3], s[4] = -altitude, phi, theta
    for j, v in entries.items():
        s[int(j[1:])] = v
    return s


def _check(s, task=TASK, u=20.0, touched=False, ref=2.0, deck=0.75):
    status, stop, now = exits.check(task, s, u, touched, ref, deck)
    return int(status), bool(stop), bool(now)


def test_a_state_in_bounds_goes_on():
    assert _check(_state()) == (exits.OK, False, False)


@pytest.mark.parametrize("j", range(12))
def test_a_non_finite_entry_or_thrust_is_divergence(j):
    s = _state()
    s[j] = math.nan if j % 2 else math.inf
    assert _check(s) == (exits.DIVERGED, True, False)
    assert _check(_state(), u=math.nan) == (exits.DIVERGED, True, False)
    assert _check(_state(), u=-math.inf) == (exits.DIVERGED, True, False)


@pytest.mark.parametrize("j", [0, 1, 2, 5, 6, 7, 8, 9, 10, 11])
def test_a_runaway_entry_is_divergence_past_its_bound_only(j):
    s = _state()
    s[j] = -exits.RUNAWAY * 1.0001
    assert _check(s) == (exits.DIVERGED, True, False)
    s[j] = exits.RUNAWAY         # at the bound: not yet
    if j == 2:                   # z = 1e4 m down is far below the ground
        assert _check(s)[0] == exits.GROUND
    else:
        assert _check(s) == (exits.OK, False, False)


@pytest.mark.parametrize("axis", ["phi", "theta"])
def test_a_roll_or_pitch_past_the_limit_is_a_flip_and_comes_before_a_runaway(axis):
    assert _check(_state(**{axis: -FLIP * 1.001})) == (exits.FLIPPED, True, False)
    assert _check(_state(**{axis: FLIP})) == (exits.OK, False, False)
    s = _state(**{axis: FLIP * 1.5})
    s[6] = 2 * exits.RUNAWAY                       # the leap is reported as the flip it is
    assert _check(s) == (exits.FLIPPED, True, False)
    s[7] = math.nan                                # non-finite comes first of all
    assert _check(s) == (exits.DIVERGED, True, False)
    assert _check(_state(**{axis: FLIP * 1.5}), u=math.inf) == (exits.DIVERGED, True, False)


def test_touchdown_within_one_centimetre_of_where_the_deck_truly_is():
    deck = 0.9
    assert _check(_state(altitude=deck + 0.0099), deck=deck) == (exits.OK, False, True)
    assert _check(_state(altitude=deck - 0.0099), deck=deck) == (exits.OK, False, True)
    assert _check(_state(altitude=deck + 0.0101), deck=deck) == (exits.OK, False, False)
    assert _check(_state(altitude=deck - 0.0101), deck=deck) == (exits.OK, False, False)
    # the band's edge itself counts (|0.01 − 0| is 0.01 exactly)
    assert _check(_state(altitude=0.01), deck=0.0) == (exits.OK, False, True)
    # once touched, it stays touched
    assert _check(_state(altitude=3.0), touched=True) == (exits.OK, False, True)


def test_a_sweep_stops_at_touchdown_once_the_plan_is_at_the_plate():
    at_plate = _state(altitude=0.755)
    assert _check(at_plate, task=SWEEP, ref=0.75) == (exits.OK, True, True)
    assert _check(at_plate, task=SWEEP, ref=0.76) == (exits.OK, False, True)
    assert _check(at_plate, task=TASK, ref=0.75) == (exits.OK, False, True)
    assert _check(_state(altitude=2.0), task=SWEEP, ref=0.75) == (exits.OK, False, False)
    assert _check(_state(altitude=2.0), task=SWEEP, ref=0.75, touched=True) == (
        exits.OK, True, True)


def test_the_ground_ends_a_run_only_before_a_touchdown():
    assert _check(_state(altitude=-0.001)) == (exits.GROUND, True, False)
    assert _check(_state(altitude=0.0)) == (exits.OK, False, False)
    assert _check(_state(altitude=-0.001), touched=True) == (exits.OK, False, True)
    # a deck at the ground: within 1 cm of it is a touchdown, not a crash
    assert _check(_state(altitude=-0.005), deck=0.0) == (exits.OK, False, True)


class _Guide(NamedTuple):
    altitude: float
    heave: float
    heaving: bool
    delta: float
    nu_p: float


class _Lock(NamedTuple):
    eps: float
    locked: bool


@pytest.mark.parametrize("heaving", [False, True])
def test_record_writes_row_k_of_every_output(heaving):
    n = 4
    t = np.full(n, -1.0)
    state, zeta, inputs = np.full((n, 12), -1.0), np.full((n, 9), -1.0), np.full((n, 4), -1.0)
    z_ref, landing = np.full(n, -1.0), np.full((n, 4), -1.0)
    s = np.arange(12) + 0.5
    z = np.arange(9) * 0.25 - 1.0
    u = np.array([12.0, 0.1, -0.2, 0.3])
    guide = _Guide(1.5, 0.2, heaving, 0.3, 1.7)
    exits.record(t, state, zeta, inputs, z_ref, landing, 2, 0.125, s, z, u, guide,
                 _Lock(-0.04, True))
    assert t[2] == 0.125
    np.testing.assert_array_equal(state[2], s)
    np.testing.assert_array_equal(zeta[2], z)
    np.testing.assert_array_equal(inputs[2], u)
    assert z_ref[2] == (-(1.5 + 0.2) if heaving else -1.5)      # z* (down) of the plan
    np.testing.assert_array_equal(landing[2], [0.3, -0.04, 1.0, 1.7])
    exits.record(t, state, zeta, inputs, z_ref, landing, 1, 0.0, s, z, u, guide,
                 _Lock(0.0, False))
    assert landing[1, 2] == 0.0
    for arr in (t, z_ref):                                       # other rows untouched
        assert arr[0] == -1.0 and arr[3] == -1.0
    for arr in (state, zeta, inputs, landing):
        assert np.all(arr[0] == -1.0) and np.all(arr[3] == -1.0)


def test_the_status_codes_and_the_runaway_bound_are_the_documented_ones():
    """Codes 0-3 travel out of the compiled loop as integers (simulate names them), and the
    runaway bound is 1e4 (m, m/s or rad): a state of 10 000.5 has run away."""
    assert (exits.OK, exits.DIVERGED, exits.FLIPPED, exits.GROUND) == (0, 1, 2, 3)
    assert exits.STATUS_NAMES == {0: "ok", 1: "diverged", 2: "flipped", 3: "ground"}
    assert _check(_state(x6=10000.5)) == (1, True, False)
    assert _check(_state(x6=9999.5)) == (0, False, False)
