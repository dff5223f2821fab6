"""The lateral axis (``control.lateral = "stabilized"``, docs/lateral.md) in ζ: e_y, ė_y and
the feed-forward of the plate's sideways motion.

ζ gains e_y = y − λ_y*(t_s) and ė_y = ẏ − λ̇_y*(t_s) (t_s the schedule time); the angle
that steers y (θ for the roll family, φ for pitch) is referred to atan(λ̈_y*(t_s)/a), a = ∓g
the lateral lever of ConstraintFamily, and its acceleration is the feed-forward added to v
on that row. :class:`orbitland_viz.lateral.LateralReference` is the readable reference.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .jit import helper, stage


class LateralAxis(NamedTuple):
    """Built by :func:`orbitland_viz.loop.build.lateral_axis`."""

    #: ``control.lateral == "stabilized"``: the 11-state ζ and the lateral feed-forward
    enabled: bool
    #: the entry of y (1 φ, 2 θ, 3 ψ) that steers y: ë_y ≈ lever · y_j
    index: int
    #: a = ∂ÿ/∂y_j at λ = 0, m/s²/rad (−g for the roll family, +g for pitch)
    lever: float
    #: λ_y*(t) = amplitude sin(2πt/T + phase), m and rad
    amplitude: float
    phase: float
    #: ``platform.harmonics_y``: the rows (k, A_k, ϑ_k) beside the record (LoopRecords)
    harmonic: bool
    #: with estimation: the amplitudes and phases are read per step from the lateral
    #: belief's table (orbitland_viz.lateral_belief) instead of the fields above
    estimated: bool = False


@stage
def harmonic_motion(lat, rows, omega, ts, belief, k):
    """(λ_y, λ̇_y, r, ṙ, r̈) with ``harmonics_y``: r = λ̈_y*/a, each term
    A sin(kωt + ϑ) differentiated n times as A (kω)ⁿ sin(kωt + ϑ + nπ/2). The amplitudes
    and phases are the rows' or, ``lat.estimated``, row k of ``belief``."""
    amp, ph = (belief[k, 0], belief[k, 1]) if lat.estimated else (lat.amplitude, lat.phase)
    arg = omega * ts + ph
    s, c = amp * math.sin(arg), amp * math.cos(arg)
    ly, lyd, lydd, l3, l4 = s, omega * c, -omega * omega * s, -omega**3 * c, omega**4 * s
    for i in range(rows.shape[0]):
        kw = rows[i, 0] * omega
        a_i, ph_i = ((belief[k, 2 + 2 * i], belief[k, 3 + 2 * i]) if lat.estimated
                     else (rows[i, 1], rows[i, 2]))
        arg = kw * ts + ph_i
        s, c = a_i * math.sin(arg), a_i * math.cos(arg)
        ly += s
        lyd += kw * c
        lydd -= kw * kw * s
        l3 -= kw**3 * c
        l4 += kw**4 * s
    return ly, lyd, lydd / lat.lever, l3 / lat.lever, l4 / lat.lever


@stage
def feed_forward(lat, rows, belief, k, omega, ts, meas, observed, d_y, zeta, force):
    """ζ's lateral entries at schedule time ts; the steering row's feed-forward
    acceleration (0 when off). ``d_y`` is the observer's d̂_y, used when ``observed``;
    ``rows`` the harmonics of ``platform.harmonics_y`` (read when ``lat.harmonic``);
    ``belief`` the lateral belief's table, whose row k holds the estimated amplitudes and
    phases (read when ``lat.estimated``); ``force`` the heave's
    :class:`~orbitland_viz.loop.deck_heave.HeaveForce`, see :func:`lateral_entries`."""
    if not lat.enabled:
        return 0.0
    return lateral_entries(lat, rows, belief, k, omega, ts, meas, observed, d_y, zeta,
                           force)


@helper
def lateral_entries(lat, rows, belief, k, omega, ts, meas, observed, d_y, zeta, force):
    """:func:`feed_forward` with the lateral axis on.

    A vehicle that follows the deck's heave (v1 = −λ̂̈_z) steers y with the lever
    a·(g + λ̂̈_z)/g, as it tilts x (docs/deck.md): on a levelled periodic heave the angle's
    tan is r_h·λ̈_y*/a with r_h = g/(g + λ̂̈_z) and its derivatives by the product rule;
    the observer's angle is d̂_y·g/((g + λ̂̈_z)·a) on any heave."""
    j = lat.index
    # the planar orbit: λ_y*(t_s) and the tilt that makes ÿ = λ̈_y* (a feed-forward on
    # the schedule, not a constraint), r = λ̈_y*/a, angle atan(r)
    if lat.harmonic:
        ly, lyd, r, rd, rdd = harmonic_motion(lat, rows, omega, ts, belief, k)
    else:
        amp, ph = (belief[k, 0], belief[k, 1]) if lat.estimated else (lat.amplitude,
                                                                       lat.phase)
        arg = omega * ts + ph
        ly = amp * math.sin(arg)
        lyd = amp * omega * math.cos(arg)
        r = -omega * omega * ly / lat.lever
        rd = -omega * omega * lyd / lat.lever
        rdd = -omega * omega * r
    if force.levelled:
        rh, rhd, rhdd = force.r, force.r_dot, force.r_ddot
        r, rd, rdd = r * rh, rd * rh + r * rhd, rdd * rh + 2.0 * rd * rhd + r * rhdd
    q1 = 1.0 + r * r
    zeta[j + 1] -= math.atan(r)
    zeta[j + 5] -= rd / q1
    zeta[9] = meas[1] - ly
    if observed:        # ÿ ≈ a·y_j: the steering angle that cancels d̂_y
        zeta[j + 1] += d_y / lat.lever * force.ratio
    zeta[10] = meas[7] - lyd
    return rdd / q1 - 2.0 * r * rd * rd / (q1 * q1)
