"""The supervisor: the vehicle's orbital phase against the plate's, the phase lock of the
``phase-locked`` strategy (docs/phase_locked.md, (a)-(c)) and the descent plan z*(t).

The readable reference is :class:`orbitland_viz.landing.PhaseLock` (and
:class:`~orbitland_viz.landing.DescentPlan`); tests hold the two together. With
``PhaseLock.enabled`` false (the paper's strategy) the phase is measured but nothing
else of the lock runs, and the plan is the paper's ramp: z* = −(altitude*), the ramp
over [ramp_start, ramp_end).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from . import constraint_shape as cs
from . import deck_heave
from .exits import TOUCHDOWN_BAND
from .jit import helper, stage


class PhaseLock(NamedTuple):
    """The phase lock's parameters in SI units and per control step. Built by
    :func:`orbitland_viz.loop.build.phase_lock` from
    :class:`orbitland_viz.landing.PhaseLockParams`."""

    #: ``control.landing == "phase-locked"``
    enabled: bool
    #: k of ε = ε_max tanh(−k(δ + σ)/ε_max), 1/rad, and ε_max
    gain: float
    eps_max: float
    #: e^(−dt/τ_ε): the exact discretisation of the low-pass on ε
    eps_keep: float
    #: lock tolerance on the filtered |δ|, rad, held for dwell_steps steps
    tolerance: float
    dwell_steps: int
    #: lock tolerance on the filtered |I'|, and the bound I_max of (d), m²/s²
    energy_tolerance: float
    energy_bound: float
    #: e^(−dt/τ) of the lock test's low-pass on δ and I'
    lock_keep: float
    #: dt/T_i of the integral of δ, which runs while |δ| < integral_band, |σ| ≤ integral_limit
    ki_dt: float
    integral_band: float
    integral_limit: float
    #: the altitude the plan holds until the phase is locked, m
    hold_altitude: float
    #: the lock is lost past this many times a tolerance
    unlock_factor: float
    #: harmonics: the height above the plate whose arrival the touchdown is timed for, m
    #: (the touchdown band where ż* is fed forward, loop.build.shaped_orbit_lock)
    touchdown_height: float = 0.0
    #: harmonics: the pull-in's wrap hysteresis, rad: ε is commanded from δ followed
    #: continuously and wrapped only past ±(π + wrap_band) (0: from δ wrapped to [−π, π))
    wrap_band: float = 0.0


class Plan(NamedTuple):
    """The task's altitude plan (Task): from ``start`` to ``landing`` over the ramp."""

    start: float
    landing: float
    ramp_start: float
    ramp_end: float
    #: (landing − start)/(ramp_end − ramp_start), m/s, and its magnitude
    slope: float
    rate: float


class LockState(NamedTuple):
    """What the lock carries from step to step."""

    #: the slope modulation ε (low-pass filtered), ν' = ν(1 + ε)
    eps: float
    #: the integral of δ (PI phase loop), rad
    sig: float
    #: δ and I' low-pass filtered for the lock test
    d_f: float
    i_f: float
    #: consecutive steps inside the lock tolerance
    dwell: int
    #: below the hold altitude only while locked (hysteresis)
    locked: bool
    #: harmonics: the timed touchdown's pause ends at t_go, held at alt_freeze
    t_go: float
    alt_freeze: float
    #: δ with the wrap hysteresis (``wrap_band``), which ε is commanded from, rad
    d_pull: float


class PlanState(NamedTuple):
    """The phase-locked plan's current segment: from ``altitude`` at ``time`` toward ``target``."""

    altitude: float
    time: float
    target: float


@stage
def start(plan):
    """The lock's and the plan's states at t = 0."""
    return (LockState(0.0, 0.0, 0.0, 0.0, 0, False, -math.inf, 0.0, 0.0),
            PlanState(plan.start, 0.0, plan.start))


@stage
def toward(seg: PlanState, rate: float, t: float):
    """The segment's (altitude*, its rate) at t: from seg.altitude at seg.time toward
    seg.target at ``rate``. :class:`orbitland_viz.landing.DescentPlan` in Python."""
    d = seg.target - seg.altitude
    travel = rate * (t - seg.time)
    if travel >= abs(d):
        return seg.target, 0.0
    if d > 0.0:
        return seg.altitude + travel, rate
    return seg.altitude - travel, -rate


@helper
def realized_phases(shape, series, here, belief, scale, x, xd, t):
    """(θ_v, τ(θ_v), θ_plate) on the realized orbit of a general motion (harmonics only):
    the vehicle's phase on its orbit scaled by ``scale`` = ν'/ν, and the plate's, from its
    estimated angle or from t."""
    ang_v, tau_v = cs.vehicle_phase(shape, series, here, x, xd, scale)
    ang_p = (cs.orbit_angle(shape, series, belief.orbit_arg) if belief.estimated
             else cs.plate_phase(shape, series, t, belief.omega))
    return ang_v, tau_v, ang_p


@stage
def orbital_phases(lock, shape, series, here, belief, eps, x, xd, t):
    """(θ_v, τ(θ_v), δ): the vehicle's orbital phase, the time along the realized orbit
    (harmonics only, else 0), and δ = θ_v − θ_plate wrapped to [−π, π) (ERRATA 12). The
    phase-locked vehicle's phase is measured on its ν' orbit, ω' = ω√(1 + ε). ``here``:
    the series at x (harmonics only, :func:`~orbitland_viz.loop.constraint_shape.at`)."""
    omega = belief.omega
    om_v = omega * math.sqrt(1.0 + eps) if lock.enabled else omega
    tau_v = 0.0
    if shape.general:     # the phase on the realized orbit (its time parametrization)
        ang_v, tau_v, ang_p = realized_phases(shape, series, here, belief,
                                              1.0 + eps if lock.enabled else 1.0, x, xd, t)
    else:                 # the plate's phase: ωt + ϑ, or the estimate φ̂(t)
        ang_v = math.atan2(x, xd / om_v)
        ang_p = belief.phase
    two_pi = 2.0 * math.pi
    return ang_v, tau_v, (ang_v - ang_p + math.pi) % two_pi - math.pi


@helper
def timed_touchdown(lock, plan, shape, deck, deck_table, seg, belief, t, k):
    """(altitude held, t_go) when the lock is made with harmonics or a timed deck: the plan
    pauses (less than a period) at its current altitude, then goes down at its rate, to
    arrive at the heaving deck's crest (deck_heave), or else at the orbit's minimum, where
    the realized orbit and the plate agree in position, velocity (both zero) and
    acceleration (docs/harmonics.md). Over a sea it holds the clearance until GO."""
    two_pi = 2.0 * math.pi
    alt_freeze = toward(seg, plan.rate, t)[0]
    t_start = max(t, plan.ramp_start)
    t_arrive = t_start + (alt_freeze - plan.landing) / plan.rate
    if deck.predicted:  # a sea: hold the clearance until a quiet window comes
        return lock.hold_altitude, math.inf
    if deck.timed:      # the touchdown is the plan's entry into the band
        return alt_freeze, t_start + deck_heave.wait_for_crest(
            deck_table, k, t, t_arrive - TOUCHDOWN_BAND / plan.rate, belief.period)
    # touchdown is the moment the vehicle is within the band of the plate: with ż* fed
    # forward (it follows the plan without lag) that moment is timed, lock.touchdown_height
    # above the plate (loop.build.shaped_orbit_lock)
    t_arrive = t_start + (alt_freeze - plan.landing - lock.touchdown_height) / plan.rate
    # the plate's minimum: the design's t_min, or the estimated plate's next
    t_min = (t + ((-belief.orbit_arg) % two_pi) / belief.omega if belief.estimated
             else shape.t_min)
    return alt_freeze, t_start + (t_min - t_arrive) % belief.period


@stage
def pull_error(band: float, last: float, delta: float, k: int, on_orbit: bool) -> float:
    """The phase error the pull-in commands ε from: δ itself (``band`` = 0, the sine's; the
    first step; and while the vehicle is off the orbit), or, ``on_orbit``, δ followed
    continuously from ``last`` and wrapped only past ±(π + ``band``).

    Half a period out of phase, δ on a shaped orbit swings by ±20-25° within the period
    (A_2 = 0.0675 m at π, T = 8 s: the swing of ε itself moves I' and the tilt), so δ
    wrapped to [−π, π) flipped sign twice a period, ε swung between ±0.07 and averaged
    zero: the pull-in stalled near δ = π for 5 periods before it started
    (docs/harmonics.md §6). Followed continuously, the direction is kept through the swing.
    Off the orbit (its energy error past the lock's hysteresis) δ moves with the vehicle's
    transient, not with the pull-in: there the direction follows δ as measured (kept
    through a transient, the late reversal of a full ε flipped a start 1 m and 1 m/s off,
    A_6 = 0.026 m at 3π/4, T = 8 s). The lock test still reads δ wrapped."""
    if band <= 0.0 or k == 0 or not on_orbit:
        return delta
    two_pi = 2.0 * math.pi
    d = last + ((delta - last + math.pi) % two_pi - math.pi)
    if d > math.pi + band:
        d -= two_pi
    elif d < -math.pi - band:
        d += two_pi
    return d


@stage
def lock_step(lock, plan, shape, here, deck, deck_table, st, seg, belief, delta, x, xd, t,
              k, g):
    """(b)-(c) of one step: (LockState, ν', I'). Only for ``lock.enabled``."""
    two_pi = 2.0 * math.pi
    # on the orbit: the energy error inside the lock's hysteresis (last step's filtered I')
    on_orbit = abs(st.i_f) < lock.unlock_factor * lock.energy_tolerance
    d_pull = pull_error(lock.wrap_band, st.d_pull, delta, k, on_orbit)
    # (b) pull the phase in: ε = sat(−kδ) (smooth), low-pass filtered, ν' = ν(1+ε)
    eps_cmd = lock.eps_max * math.tanh(-lock.gain * (d_pull + st.sig) / lock.eps_max)
    eps = eps_cmd + (st.eps - eps_cmd) * lock.eps_keep
    nu_p = belief.nu * (1.0 + eps)
    # I for the orbit of λ̈ + gν'λ = 0 through the plate's amplitude
    if shape.general:
        i_raw = xd * xd - cs.energy(shape, here, 1.0 + eps, g)
    else:
        amp = belief.amplitude
        i_raw = xd * xd + g * nu_p * (x * x - amp * amp)
    # (c) locked: the filtered |δ| and |I| inside their tolerances for the dwell
    d_f, i_f = st.d_f, st.i_f
    if k == 0:
        d_f, i_f = delta, i_raw
    else:
        d_f += (1.0 - lock.lock_keep) * ((delta - d_f + math.pi) % two_pi - math.pi)
        d_f = (d_f + math.pi) % two_pi - math.pi
        i_f = i_raw + (i_f - i_raw) * lock.lock_keep
    sig = st.sig
    if abs(d_f) < lock.integral_band:
        sig = min(max(sig + lock.ki_dt * delta, -lock.integral_limit), lock.integral_limit)
    dwell = st.dwell + 1 if abs(d_f) < lock.tolerance and abs(i_f) < lock.energy_tolerance else 0
    locked, t_go, alt_freeze = st.locked, st.t_go, st.alt_freeze
    if not locked and dwell > 0 and dwell >= lock.dwell_steps:
        locked = True
        if shape.general or deck.timed:
            alt_freeze, t_go = timed_touchdown(lock, plan, shape, deck, deck_table, seg,
                                               belief, t, k)
    elif locked and (abs(d_f) > lock.unlock_factor * lock.tolerance
                     or abs(i_f) > lock.unlock_factor * lock.energy_tolerance):
        locked = False
    elif locked and deck.predicted and t_go == math.inf:
        t_go = deck_heave.go_time(deck_table, k, t, toward(seg, plan.rate, t)[0], alt_freeze)
    return (LockState(eps, sig, d_f, i_f, dwell, locked, t_go, alt_freeze, d_pull),
            nu_p, i_raw)


@stage
def plan_step(lock, plan, shape, deck, st, seg, t):
    """(PlanState, altitude*, its rate) at t: the paper's ramp, or (phase-locked) the ramp's
    rate toward the hold altitude, or toward the plate once locked."""
    if lock.enabled:
        target = plan.start if t < plan.ramp_start else (
            plan.landing if st.locked else lock.hold_altitude)
        if (shape.general or deck.timed) and st.locked and plan.ramp_start <= t < st.t_go:
            target = st.alt_freeze
        if target != seg.target:
            seg = PlanState(toward(seg, plan.rate, t)[0], t, target)
        alt, rate = toward(seg, plan.rate, t)
        return seg, alt, rate
    if t < plan.ramp_start:     # the ramp is [r0, r1), as in AltitudePlan.z_ref_dot
        return seg, plan.start, 0.0
    if t >= plan.ramp_end:
        return seg, plan.landing, 0.0
    return seg, plan.start + plan.slope * (t - plan.ramp_start), plan.slope


class Guidance(NamedTuple):
    """What the supervisor tells the controller at one step."""

    #: δ, the vehicle's orbital phase θ_v and τ(θ_v) (see :func:`orbital_phases`)
    delta: float
    phase: float
    orbit_time: float
    #: ν' of the tilt reference and c(λ), w and I (ν when not phase locking)
    nu_p: float
    #: I' before the bound (d) (phase-locked only, else 0)
    i_raw: float
    #: the plan: altitude* above the deck's mean, m, and its rate, m/s
    altitude: float
    altitude_rate: float
    #: the heaving deck (deck_heave): z* = −(altitude + heave), and its believed rate and
    #: acceleration; all 0 and ``heaving`` false for a still deck
    heaving: bool
    heave: float
    heave_rate: float
    heave_acc: float
    #: harmonics: the series at the vehicle's x, evaluated once for the step
    #: (:class:`~orbitland_viz.loop.constraint_shape.ShapeAt`; unread for the sine)
    here: cs.ShapeAt


@stage
def supervise(lock, plan, shape, series, deck, deck_table, st, seg, belief, x, xd, t, k, g):
    """One step of the supervisor: (LockState, PlanState, Guidance)."""
    here = cs.at(shape, series, x) if shape.general else cs.NO_SHAPE_AT
    ang_v, tau_v, delta = orbital_phases(lock, shape, series, here, belief, st.eps, x, xd, t)
    nu_p, i_raw = belief.nu, 0.0
    if lock.enabled:
        st, nu_p, i_raw = lock_step(lock, plan, shape, here, deck, deck_table, st, seg,
                                     belief, delta, x, xd, t, k, g)
    seg, alt, rate = plan_step(lock, plan, shape, deck, st, seg, t)
    heave, heave_rate, heave_acc = deck_heave.belief(deck, deck_table, k)
    return st, seg, Guidance(delta, ang_v, tau_v, nu_p, i_raw, alt, rate, deck.enabled,
                             heave, heave_rate, heave_acc, here)
