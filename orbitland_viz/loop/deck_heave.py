"""The heaving deck in the loop (docs/deck.md): the plan flies a clearance above the deck
the controller believes in, the altitude loop (14) gets the deck's motion as feed-forward,
and ``phase-locked`` times its touchdown at a crest of the heave.

The deck's belief is a table made before the loop (:mod:`orbitland_viz.deck_belief`:
the deck's motion never depends on the vehicle), read at row k. With the deck still
(``DeckHeave.enabled`` false) none of this runs and the plan's altitude is the altitude.

- z* = −(altitude* + λ̂_z); ẏ1 = ż − ż* with the whole ż* = −(the plan's rate + λ̂̇_z),
  whatever ``control.altitude_feedforward`` says (a ramp's lag behind the plan would put
  the touchdown late by lag/rate); v1 adds z̈* = −λ̂̈_z: under (14) z̈ = v1, so the
  vehicle follows the deck with ζ = 0.
- The touchdown rule of ``phase-locked``: the final descent closes the clearance at the
  plan's rate and arrives at the next predicted crest after it could arrive. There the
  deck's vertical speed is zero and it is about to sink away: a tracking error in speed
  meets a deck that does not rise into the vehicle.
- Over a sea deck (``DeckHeave.predicted``) nothing is periodic: once locked, the plan
  pauses at the hold clearance until the table's GO says that a final descent started
  now is predicted to touch down inside a quiet window (small heave rate, small tilt),
  then closes the clearance (:func:`go_time`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .jit import stage

#: the columns of the belief table (orbitland_viz.deck_belief)
HEAVE, RATE, ACCELERATION, TO_CREST, TRUTH, GO, JERK, SNAP = range(8)


class DeckHeave(NamedTuple):
    """Built by :func:`orbitland_viz.loop.build.deck_heave`."""

    #: the deck heaves: the table has a row per step
    enabled: bool
    #: ``phase-locked`` with ``control.deck_timing = "predicted"``: the touchdown is timed
    timed: bool
    #: a sea deck, timed: the plan holds its clearance until the table's GO (else at a crest)
    predicted: bool
    #: the deck rolls or pitches: the touchdown is judged on its tilted surface under the
    #: vehicle (the surface table of deck_belief.surface)
    tilted: bool = False
    #: a periodic heave: the tilt reference keeps the horizontal force level while the
    #: vehicle follows the heave (:func:`tilt_factor`); off on a sea deck, whose nowcast
    #: has a piecewise-constant acceleration and no jerk
    level_force: bool = False


@stage
def belief(deck, table, k):
    """(λ̂_z, λ̂̇_z, λ̂̈_z) the controller believes at step k (zeros for a still deck)."""
    if not deck.enabled:
        return 0.0, 0.0, 0.0
    return table[k, HEAVE], table[k, RATE], table[k, ACCELERATION]


@stage
def wait_for_crest(table, k, t, t_arrive, period):
    """How long to pause so that a descent that would arrive at ``t_arrive`` arrives at the
    next believed crest at or after it (the crests come every ``period``)."""
    return (table[k, TO_CREST] - (t_arrive - t)) % period


@stage
def feed_forward(guide, v):
    """v1 += z̈* = −λ̂̈_z (the deck's believed acceleration, z down)."""
    if guide.heaving:
        v[0] -= guide.heave_acc


#: the columns of the surface table (orbitland_viz.deck_belief.surface)
CENTRE_X, CENTRE_Y, CENTRE_ALTITUDE, SLOPE_X, SLOPE_Y = range(5)


@stage
def floor(deck, table, surface, k, landing_altitude, x, y):
    """The true altitude of the deck at step k straight below the vehicle at (x, y), m:
    the touchdown is judged against it. On a tilted deck it is the plane of its surface
    there, as :func:`orbitland_viz.metrics.touchdown` judges it."""
    if deck.tilted:
        return (surface[k, CENTRE_ALTITUDE] + surface[k, SLOPE_X] * (x - surface[k, CENTRE_X])
                + surface[k, SLOPE_Y] * (y - surface[k, CENTRE_Y]))
    return landing_altitude + table[k, TRUTH] if deck.enabled else landing_altitude


@stage
def go_time(table, k, t, altitude, hold):
    """t once the plan holds at the clearance ``hold`` and GO is set at step k (a final
    descent started now touches down in a predicted quiet window), else +inf: keep
    holding."""
    if altitude == hold and table[k, GO] > 0.5:
        return t
    return math.inf


class HeaveForce(NamedTuple):
    """What following the deck's heave (v1 = −λ̂̈_z) does to the horizontal force, which
    becomes (g + λ̂̈_z) tan φ, at one step (:func:`heave_force`)."""

    #: ``deck.level_force``: the tilt references are levelled with r, ṙ, r̈
    levelled: bool
    #: r = g/(g + λ̂̈_z), its rate and acceleration (:func:`tilt_factor`; 1, 0, 0 when not
    #: levelled)
    r: float
    r_dot: float
    r_ddot: float
    #: g/(g + λ̂̈_z) on any heave (1 on a still deck): the tilt that cancels a disturbance
    #: d̂ is d̂·ratio/g, and it needs no derivative, so a sea deck has it too
    ratio: float


@stage
def heave_force(deck, table, k, g, heave_acc):
    """The :class:`HeaveForce` at step k, ``heave_acc`` the believed λ̂̈_z."""
    r, rd, rdd = tilt_factor(deck, table, k, g)
    return HeaveForce(deck.level_force, r, rd, rdd, g / (g + heave_acc))


@stage
def tilt_factor(deck, table, k, g):
    """(r, ṙ, r̈) with r = g/(g + λ̂̈_z) at step k: under (14) the horizontal force is
    (g − v1) tan φ, and following the heave v1 = −λ̂̈_z makes it (g + λ̂̈_z) tan φ; the tilt
    reference tan φ* = r·s(λ) keeps it g·s(λ), the still deck's (docs/deck.md). (1, 0, 0)
    when off. ṙ = −g·j/(g + a)², r̈ = −g·ȷ̇/(g + a)² + 2g·j²/(g + a)³ with the believed jerk
    j and snap ȷ̇."""
    if not deck.level_force:
        return 1.0, 0.0, 0.0
    a, j, sn = table[k, ACCELERATION], table[k, JERK], table[k, SNAP]
    ga = g + a
    return g / ga, -g * j / (ga * ga), -g * sn / (ga * ga) + 2.0 * g * j * j / (ga * ga * ga)
