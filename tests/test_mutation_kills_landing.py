"""The readable phase lock of :mod:`orbitland_viz.landing` held, step by step, to the
compiled supervisor (:mod:`orbitland_viz.loop.supervisor`) on a scripted measurement, and
its parameters to what their docstrings promise (issue 33: mutmut's survivors of
``PhaseLock`` and ``PhaseLockParams``, docs/mutation_testing.md).

The two are written independently (plain Python objects against numba stages on named
tuples); the comparison runs without a simulation, so it is fast enough for mutmut. The
script is chosen to go through every branch: a phase error far outside the band, the pull
in, the lock after the dwell, a loss by the phase (the plan climbs back to the hold
altitude), a loss by the energy (a 2.5× amplitude, which also saturates the bound (d) of
the energy error), a phase error inside the integral band long enough to saturate σ, and
the landing.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import landing
from orbitland_viz.loop import build, plate_belief, supervisor
from orbitland_viz.scenario import G

DT = 0.01           # s: control rate 100 Hz, the scripted 60 s is 6 000 steps


def _scenario(case1: ov.Scenario) -> ov.Scenario:
    s = case1.replace(control=ov.Control(landing="phase-locked", lock_hold_height=1.0,
                                         lock_integral_time=1.0))
    return s.with_values("sim.control_rate", 1.0 / DT)


def _offset(t: float) -> tuple[float, float]:
    """The script: (the vehicle's phase ahead of the plate, rad; its amplitude / A)."""
    if t < 3.0:
        d = 2.5
    elif t < 8.0:
        d = 2.5 * (8.0 - t) / 5.0
    elif 20.0 <= t < 24.0:
        d = 0.6                        # far outside 2 tolerances: the lock is lost
    elif 40.0 <= t < 50.0:
        d = 0.05                       # 2.9°: inside the 10° band, under 2 tolerances
    else:
        d = 0.0
    return d, (2.5 if 30.0 <= t < 32.0 else 1.0)


def _in_phase(t: float) -> tuple[float, float]:
    """A start on the plate's orbit in phase: the lock comes after exactly the dwell."""
    return 0.0, 1.0


def _both(s: ov.Scenario, steps: int, offset=_offset, deck=None):
    """Run the readable and the compiled lock side by side: their outputs per step.
    ``deck``: (DeckHeave, its belief table) for a heaving deck (else the scenario's)."""
    p = s.platform
    params = landing.PhaseLockParams.from_scenario(s)
    task = s.task
    deck, table = deck or build.deck_heave(s)
    timing = landing.DeckTiming(table, deck.predicted) if deck.timed else None
    readable = landing.PhaseLock(params, DT, (task.start_altitude, task.landing_altitude,
                                              task.ramp_start, task.ramp_end), p.period,
                                 timing)
    lock, plan = build.phase_lock(s), build.plan(task)
    shape, series = build.shape(None)
    st, seg = supervisor.start(plan)
    rows = []
    for k in range(steps):
        t = k * DT
        d, scale = offset(t)
        theta = p.omega * t + p.phase + d
        amp = scale * p.amplitude
        x, xd = amp * math.sin(theta), amp * p.omega * math.cos(theta)
        got = readable.step(t, x, xd)
        belief = plate_belief.Belief(p.omega, p.period, p.nu, p.amplitude, p.omega * t + p.phase)
        st, seg, guide = supervisor.supervise(lock, plan, shape, series, deck, table, st, seg,
                                              belief, x, xd, t, k, G)
        rows.append((got, st, guide, readable.sigma, readable.d_f))
    return params, rows


@pytest.fixture(scope="module")
def side_by_side(case1):
    s = _scenario(case1)
    return s, *_both(s, 6000)


def test_the_readable_lock_is_the_compiled_one_step_by_step(side_by_side):
    s, params, rows = side_by_side
    p = s.platform
    for k, (got, st, guide, *_) in enumerate(rows):
        want_ts = ((guide.phase - p.phase) / p.omega) % p.period
        eb = params.energy_bound
        assert got.delta == pytest.approx(guide.delta, abs=1e-12), k
        assert got.eps == pytest.approx(st.eps, abs=1e-12), k
        assert got.nu_p == pytest.approx(guide.nu_p, rel=1e-12), k
        assert got.zeta0 == pytest.approx(eb * math.tanh(guide.i_raw / eb), rel=1e-10,
                                          abs=1e-15), k
        assert got.locked == st.locked, k
        assert got.altitude == pytest.approx(guide.altitude, abs=1e-12), k
        assert got.altitude_rate == pytest.approx(guide.altitude_rate, abs=1e-12), k
        assert got.schedule_time == pytest.approx(want_ts, abs=1e-9), k


def _drifting(t: float) -> tuple[float, float]:
    """A vehicle 0.5 rad/s ahead of the plate: δ passes +π and comes back at −π twice in
    15 s, so the wrapped differences of the δ filter matter."""
    return 2.5 + 0.5 * t, 1.0


def test_a_phase_error_across_the_wrap_is_filtered_alike(case1):
    _, rows = _both(_scenario(case1), 1500, _drifting)
    deltas = np.array([guide.delta for _, _, guide, *_ in rows])
    assert (np.abs(np.diff(deltas)) > math.pi).sum() >= 2          # it wraps
    for k, (got, st, guide, *_) in enumerate(rows):
        assert got.delta == pytest.approx(guide.delta, abs=1e-12), k
        assert got.eps == pytest.approx(st.eps, abs=1e-12), k
        assert rows[k][4] == pytest.approx(st.d_f, abs=1e-12), k     # the filtered δ
        assert abs(st.d_f) <= math.pi


def test_in_phase_from_the_start_both_lock_after_the_dwell(case1):
    """Inside the tolerances from the first step: locked at the step that completes the
    dwell (2 s = 200 steps), the same step in both, and never before."""
    s = _scenario(case1)
    params, rows = _both(s, 400, _in_phase)
    locked = [st.locked for _, st, *_ in rows]
    assert locked == [got.locked for got, *_ in rows]
    n = params.dwell_steps(DT)
    assert n == 200 and locked.index(True) == n - 1 and all(locked[n - 1:])
    for got, st, guide, *_ in rows:
        assert got.eps == pytest.approx(st.eps, abs=1e-12)
        assert got.delta == pytest.approx(guide.delta, abs=1e-12)


def test_the_script_goes_through_every_branch_of_the_lock(side_by_side):
    """Not a tautology of the comparison above: it would pass for two locks that never lock."""
    s, params, rows = side_by_side
    locked = np.array([st.locked for _, st, *_ in rows])
    t = np.arange(len(rows)) * DT
    gains = np.flatnonzero(np.diff(locked.astype(int)) > 0) + 1
    losses = np.flatnonzero(np.diff(locked.astype(int)) < 0) + 1
    assert len(gains) == 3 and len(losses) == 2
    # the losses: to the phase at 20 s (within the δ filter's time) and to the energy at 30 s
    assert 20.0 < t[losses[0]] < 20.5 and 30.0 <= t[losses[1]] < 30.5
    # each lock needs a whole dwell of 2 s inside the tolerance after the filters settle
    assert t[gains[0]] > 8.0 + params.dwell and t[gains[1]] > 24.0 + params.dwell
    # lost below the hold altitude, the plan climbs back at the ramp's rate
    alt = np.array([g.altitude for _, _, g, *_ in rows])
    rate = np.array([g.altitude_rate for _, _, g, *_ in rows])
    hold = params.hold_altitude
    after = losses[0] + 1
    assert alt[losses[0]] < hold and rate[after] == pytest.approx(
        landing.descent_rate(s.task))
    # the energy error of a 2.5× amplitude is far past the bound (d), which then saturates
    i_raw = np.array([g.i_raw for _, _, g, *_ in rows])
    assert np.max(np.abs(i_raw)) > 3 * params.energy_bound
    # σ saturates at the integral limit while δ = 0.05 rad sits inside the band
    sig = np.array([s_ for _, _, _, s_, _ in rows])
    assert np.max(sig) == pytest.approx(landing.INTEGRAL_LIMIT, abs=1e-15)
    assert np.min(sig) > -landing.INTEGRAL_LIMIT
    # locked again, the plan goes on down toward the plate at the ramp's rate
    assert rate[gains[-1] + 1] == pytest.approx(-landing.descent_rate(s.task))
    assert alt[-1] < hold


def test_without_the_energy_bound_zeta0_is_the_raw_energy_error(case1):
    """(d) off (I_max = 0): the LQR is fed I' itself, ẋ² + gν'(x² − A²)."""
    s = _scenario(case1)
    params = dataclasses.replace(landing.PhaseLockParams.from_scenario(s), energy_bound=0.0)
    task, p = s.task, s.platform
    lock = landing.PhaseLock(params, DT, (task.start_altitude, task.landing_altitude,
                                          task.ramp_start, task.ramp_end), p.period)
    x, xd = 3.0 * p.amplitude, 0.0
    got = lock.step(0.0, x, xd)
    assert got.zeta0 == pytest.approx(G * got.nu_p * (x * x - p.amplitude ** 2), rel=1e-12)
    assert got.zeta0 > 0.1


def test_the_filters_are_exact_discretisations_of_their_time_constants(case1):
    """After τ of steps a filter keeps e⁻¹ of what it had: ε's τ and the lock test's τ
    (0.5 s), whatever the step; the dwell is the dwell's time in whole steps; the
    integral gain is dt/T_i (σ grows by δ over T_i of a steady δ), 0 without integral."""
    s = _scenario(case1)
    params = landing.PhaseLockParams.from_scenario(s)
    for dt in (0.001, 0.004, 0.02):
        n = round(landing.EPS_FILTER_TIME / dt)
        assert params.eps_keep(dt) ** n == pytest.approx(math.exp(-1.0), rel=1e-9)
        n = round(landing.LOCK_FILTER_TIME / dt)
        assert params.lock_keep(dt) ** n == pytest.approx(math.exp(-1.0), rel=1e-9)
        assert params.dwell_steps(dt) * dt == pytest.approx(params.dwell, rel=1e-9)
        assert params.ki_dt(dt) * (params.integral_time / dt) == pytest.approx(1.0)
    assert isinstance(params.dwell_steps(0.003), int)
    assert params.dwell_steps(0.003) == 667           # 2 s / 3 ms = 666.67: rounded, not cut
    none = dataclasses.replace(params, integral_time=0.0)
    assert none.ki_dt(0.01) == 0.0


def test_the_params_are_the_scenarios_fields_in_si_units(case1):
    s = _scenario(case1).replace(control=ov.Control(
        landing="phase-locked", lock_gain=0.7, lock_max_modulation=0.3,
        lock_integral_time=4.0, lock_tolerance_deg=3.0, lock_dwell=1.5,
        lock_energy_bound=2.0, lock_hold_height=0.6))
    p = landing.PhaseLockParams.from_scenario(s)
    pl = s.platform
    e_orbit = G * pl.nu * pl.amplitude ** 2          # λ̇² + gνλ² on the plate's orbit
    assert (p.gain, p.eps_max, p.integral_time, p.dwell) == (0.7, 0.3, 4.0, 1.5)
    assert p.tolerance == pytest.approx(3.0 * math.pi / 180)
    assert p.energy_bound == pytest.approx(2.0 * e_orbit)
    assert p.energy_tolerance == pytest.approx(landing.ENERGY_TOLERANCE * e_orbit)
    assert (p.amplitude, p.nu, p.omega, p.phase) == (pl.amplitude, pl.nu, pl.omega, pl.phase)
    assert p.hold_altitude == pytest.approx(s.task.landing_altitude + 0.6)


def test_orbit_energy_is_the_invariant_of_the_plates_orbit():
    """λ = A sin ωt with ω² = gν: λ̇² + gνλ² = gνA² at every t."""
    nu, amp = 0.04, 0.7
    w = math.sqrt(G * nu)
    for t in (0.0, 0.3, 1.7, 4.0):
        lam, lamd = amp * math.sin(w * t), amp * w * math.cos(w * t)
        assert landing.orbit_energy(nu, amp) == pytest.approx(lamd ** 2 + G * nu * lam ** 2,
                                                              rel=1e-12)


def test_phase_error_on_a_modulated_orbit_uses_its_own_frequency():
    """A vehicle on the orbit of ω' = 1.1ω, 0.2 rad ahead of the plate: δ = 0.2 with ω',
    not with ω."""
    w, ph, wp = 2 * math.pi / 5, 0.3, 1.1 * 2 * math.pi / 5
    t = 2.0
    theta = w * t + ph + 0.2
    x, xd = 0.5 * math.sin(theta), 0.5 * wp * math.cos(theta)
    assert float(landing.phase_error(t, x, xd, w, ph, wp)) == pytest.approx(0.2, abs=1e-12)
    assert float(landing.phase_error(t, x, xd, w, ph)) != pytest.approx(0.2, abs=1e-3)


def test_the_recommended_duration_is_the_bound_rounded_up_to_ten_seconds(case1):
    """For hold heights whose landing bound falls anywhere in a decade, the duration is
    the next multiple of 10 s: never short of the bound, less than 10 s over it."""
    base = case1.replace(control=ov.Control(landing="phase-locked"))
    seen = set()
    for h in np.linspace(0.05, 1.25, 25):
        s = base.with_values("control.lock_hold_height", float(h))
        bound, dur = landing.landing_time_bound(s), landing.recommended_duration(s)
        assert bound <= dur < bound + 10.0
        assert dur % 10.0 == 0.0
        seen.add(dur)
    assert len(seen) >= 3            # the bounds cross several decades


def test_the_landing_bound_waits_for_the_later_of_the_hold_and_the_lock(case1):
    """Bound = max(when the ramp reaches the hold, the lock's bound) + the last stretch
    from the hold to the plate at the ramp's rate: both sides of the max."""
    base = case1.replace(control=ov.Control(landing="phase-locked"))
    task = base.task
    rate = abs(task.start_altitude - task.landing_altitude) / (task.ramp_end - task.ramp_start)
    for h in (0.1, 1.2):
        s = base.with_values("control.lock_hold_height", h)
        p = landing.PhaseLockParams.from_scenario(s)
        at_hold = task.ramp_start + (task.start_altitude - (task.landing_altitude + h)) / rate
        want = max(at_hold, landing.lock_time_bound(p)) + h / rate
        assert landing.landing_time_bound(s) == pytest.approx(want, rel=1e-12)
    # h = 0.1: the hold is reached at 41.8 s, after the lock's ~37.7 s; h = 1.2 before it
    assert task.ramp_start + (1.25 - 0.1) / rate > landing.lock_time_bound(p)


# --- the heaving deck's timed touchdown, and the paper's ramp ------------------------------

CREST = 1.3          # s: the believed heave's crests are at 1.3 s + k·T


def _deck_table(s: ov.Scenario, steps: int, go=None) -> np.ndarray:
    """A belief table (deck_belief's columns, row k at t = k·DT): a heave of 5 cm at the
    plate's period with its crests at CREST + kT, or over a sea (``go``: the GO flag as a
    function of t) no crest at all."""
    from orbitland_viz import deck_belief as db

    t = np.arange(steps) * DT
    w = s.platform.omega
    table = np.zeros((steps, 8))
    table[:, db.HEAVE] = table[:, db.TRUTH] = 0.05 * np.cos(w * (t - CREST))
    table[:, db.RATE] = -0.05 * w * np.sin(w * (t - CREST))
    table[:, db.ACCELERATION] = -0.05 * w * w * np.cos(w * (t - CREST))
    table[:, db.TO_CREST] = (CREST - t) % s.platform.period if go is None else np.nan
    table[:, db.GO] = 1.0 if go is None else [1.0 if go(tk) else 0.0 for tk in t]
    return table


def _late(t: float) -> tuple[float, float]:
    """Far out of phase until 6 s, in phase after: locked on the way to the hold altitude."""
    return (2.5 if t < 6.0 else 0.0), 1.0


def _wrapped(x: float, period: float) -> float:
    return (x + 0.5 * period) % period - 0.5 * period


@pytest.mark.parametrize("offset", [_in_phase, _late], ids=["before-the-ramp", "on-the-ramp"])
def test_on_a_heaving_deck_the_descent_enters_the_band_at_a_crest(case1, offset):
    """docs/deck.md §2: locked, the plan pauses at its altitude, then goes down at the
    ramp's rate so that it enters the touchdown band (1 cm) at a crest of the heave; the
    pause is shorter than a period. The readable lock with its DeckTiming and the compiled
    supervisor agree step by step, and the controller is told the table's heave."""
    from orbitland_viz import deck_belief as db
    from orbitland_viz.loop import deck_heave

    s = _scenario(case1)
    steps = 1600
    table = _deck_table(s, steps)
    _, rows = _both(s, steps, offset, (deck_heave.DeckHeave(True, True, False), table))
    task, period = s.task, s.platform.period
    rate = landing.descent_rate(task)
    for k, (got, st, guide, *_) in enumerate(rows):
        assert got.locked == st.locked, k
        assert got.altitude == pytest.approx(guide.altitude, abs=1e-12), k
        assert got.altitude_rate == pytest.approx(guide.altitude_rate, abs=1e-12), k
        assert guide.heaving
        assert (guide.heave, guide.heave_rate, guide.heave_acc) == tuple(
            table[k, [db.HEAVE, db.RATE, db.ACCELERATION]]), k
    locked = [st.locked for _, st, *_ in rows]
    t_lock = locked.index(True) * DT
    assert all(locked[locked.index(True):])
    # where the plan was when it locked: the start altitude before the ramp, else on the
    # way down to the hold altitude
    at_lock = (task.start_altitude if t_lock < task.ramp_start else
               task.start_altitude - rate * (t_lock - task.ramp_start))
    t_start = max(t_lock, task.ramp_start)
    assert (t_lock < task.ramp_start) == (offset is _in_phase)
    st = rows[-1][1]
    assert st.alt_freeze == pytest.approx(at_lock, abs=1e-12)
    assert 0.0 <= st.t_go - t_start < period
    entry = st.t_go + (at_lock - task.landing_altitude - landing.TOUCHDOWN_BAND) / rate
    assert _wrapped(entry - CREST, period) == pytest.approx(0.0, abs=1e-9)
    # the plan: held at that altitude from the lock (or the ramp's start) until t_go,
    # then down at the ramp's rate from the first control step at or after t_go
    alt = np.array([g.altitude for _, _, g, *_ in rows])
    t = np.arange(steps) * DT
    pause = (t >= t_start) & (t < st.t_go)
    assert pause.sum() >= 5 and np.all(alt[pause] == pytest.approx(at_lock, abs=1e-12))
    after = t >= st.t_go
    t_down = t[after][0]
    assert t_down - st.t_go < DT
    np.testing.assert_allclose(alt[after], at_lock - rate * (t[after] - t_down), atol=1e-9)


def test_over_a_sea_the_plan_holds_the_clearance_until_go(case1):
    """docs/deck.md §7: over a sea deck the lock sends the plan to the hold clearance and
    holds it there until the table's GO; a GO before the clearance is reached is ignored."""
    from orbitland_viz.loop import deck_heave

    s = _scenario(case1)
    steps = 1800
    table = _deck_table(s, steps, go=lambda t: 10.0 <= t < 11.0 or t >= 16.0)
    _, rows = _both(s, steps, _in_phase, (deck_heave.DeckHeave(True, True, True), table))
    for k, (got, st, guide, *_) in enumerate(rows):
        assert got.locked == st.locked, k
        assert got.altitude == pytest.approx(guide.altitude, abs=1e-12), k
        assert got.altitude_rate == pytest.approx(guide.altitude_rate, abs=1e-12), k
    task = s.task
    rate, hold = landing.descent_rate(task), task.landing_altitude + 1.0
    st = rows[-1][1]
    assert st.alt_freeze == hold and st.t_go == pytest.approx(16.0, abs=1e-12)
    t_hold = task.ramp_start + (task.start_altitude - hold) / rate       # 13 s
    alt = {round(k * DT, 2): g.altitude for k, (_, _, g, *_) in enumerate(rows)}
    assert alt[10.5] == pytest.approx(task.start_altitude - rate * 5.5, abs=1e-12)
    assert alt[t_hold] == alt[15.99] == hold
    assert alt[17.0] == pytest.approx(hold - rate, abs=1e-12)
    locked_at = [st.t_go for _, st, *_ in rows]
    assert locked_at[1599] == math.inf and locked_at[1600] == pytest.approx(16.0)


def test_the_paper_strategy_follows_the_ramp_and_measures_the_phase_on_the_plates_orbit(
        case1):
    """Without the lock: altitude* and its rate are AltitudePlan's (the ramp over
    [ramp_start, ramp_end)), δ is measured with ω whatever ε the state holds, ν' = ν and
    I' = 0; a still deck tells the controller no heave."""
    from orbitland_viz.control import AltitudePlan

    lock, plan = build.phase_lock(case1), build.plan(case1.task)
    assert not lock.enabled
    shape, series = build.shape(None)
    deck, table = build.deck_heave(case1)
    ref = AltitudePlan.from_task(case1.task)
    p = case1.platform
    st, seg = supervisor.start(plan)
    st = st._replace(eps=0.5)
    belief = plate_belief.Belief(p.omega, p.period, p.nu, p.amplitude, 0.4)
    r0, r1 = case1.task.ramp_start, case1.task.ramp_end
    for k, t in enumerate((0.0, r0 - 1e-9, r0, r0 + 1e-3, 0.5 * (r0 + r1), r1 - 1e-9, r1,
                           r1 + 1.0)):
        x, xd = 0.3, -0.2
        st2, seg2, g = supervisor.supervise(lock, plan, shape, series, deck, table, st, seg,
                                            belief, x, xd, t, k, G)
        assert g.altitude == pytest.approx(-float(ref.z_ref(t)), abs=1e-12), t
        assert g.altitude_rate == pytest.approx(-float(ref.z_ref_dot(t)), abs=1e-15), t
        want = landing.wrap(math.atan2(x, xd / p.omega) - 0.4)
        assert g.delta == pytest.approx(want, abs=1e-12)
        assert g.phase == pytest.approx(math.atan2(x, xd / p.omega), abs=1e-12)
        assert (g.nu_p, g.i_raw, g.orbit_time) == (p.nu, 0.0, 0.0)
        assert (g.heaving, g.heave, g.heave_rate, g.heave_acc) == (False, 0.0, 0.0, 0.0)
        assert st2 == st and seg2 == seg


# --- the lock on a plate with harmonics (the realized orbit, loop.constraint_shape) --------

def _harmonic():
    """A plate with a second harmonic (not time-symmetric), phase-locked, and its realized
    orbit (docs/harmonics.md)."""
    from orbitland_viz import inverse_constraint

    s = ov.Scenario(platform=ov.Platform(harmonics=((2, 0.075, 0.3),)),
                    control=ov.Control(landing="phase-locked"))
    p = s.platform
    real = inverse_constraint.realize_cached(p.amplitude, p.period, p.phase, p.harmonics)
    return s, real, *build.shape(real)


def test_on_the_realized_orbit_the_phase_error_and_the_energy_error_vanish():
    """A vehicle on the realized orbit at the plate's time: δ = 0 and τ(θ_v) is the time
    since the orbit's minimum, measured on the ν' = ν(1 + ε) orbit when locking (there the
    orbit's speed is √(1 + ε) times the design's at the same λ) and on the design's orbit
    when not, against the plate's phase from its time or (estimated) from its angle; I' =
    ẋ² − h'(x) = 0."""
    s, real, shape, series = _harmonic()
    p = s.platform
    lock, plan = build.phase_lock(s), build.plan(s.task)
    off = build.phase_lock(ov.Scenario())
    deck, table = build.deck_heave(s)
    st, seg = supervisor.start(plan)
    eps = 0.15
    st = st._replace(eps=eps)
    for k, t in enumerate((0.4, 1.7, 3.1, 4.6)):
        # the design's plate at t, or an estimated one 0.7 s further on its orbit
        ahead = t + 0.7
        for belief, tv in ((plate_belief.Belief(p.omega, p.period, p.nu, p.amplitude, 9.0), t),
                           (plate_belief.Belief(p.omega, p.period, p.nu, p.amplitude, 9.0,
                                                True, orbit_arg=p.omega * (ahead - real.t_min)),
                            ahead)):
            lam, lamd, _ = (float(v) for v in real.orbit(tv))
            since_min = (tv - real.t_min) % p.period
            for lk, scale in ((lock, 1.0 + eps), (off, 1.0)):
                _, _, g = supervisor.supervise(lk, plan, shape, series, deck, table, st, seg,
                                               belief, lam, lamd * math.sqrt(scale), t, k, G)
                assert g.delta == pytest.approx(0.0, abs=1e-8), (t, lk.enabled)
                # the series at x, for the transverse state of the same step
                assert g.here == cs_at(shape, series, lam)
                assert _wrapped(g.orbit_time - since_min, p.period) == pytest.approx(
                    0.0, abs=1e-8)
                if lk.enabled:
                    # the series' h against the orbit's λ̇²: 1e-4 of the orbit's gνA²
                    assert g.i_raw == pytest.approx(0.0, abs=4e-5)
                    assert g.nu_p == pytest.approx(p.nu * (1.0 + g_eps(lk, st, g)), rel=1e-12)
                else:
                    assert (g.nu_p, g.i_raw) == (p.nu, 0.0)
        # 0.1 rad of plate phase later on the orbit: δ is no longer 0
        lam2, lamd2, _ = (float(v) for v in real.orbit(tv + 0.1 / p.omega))
        _, _, g = supervisor.supervise(off, plan, shape, series, deck, table, st, seg,
                                       belief, lam2, lamd2, t, k, G)
        assert abs(g.delta) > 0.05


def g_eps(lock, st, g) -> float:
    """ε after one step of the lock from ``st`` with δ = g.delta (b): the filter's output."""
    cmd = lock.eps_max * math.tanh(-lock.gain * (g.delta + st.sig) / lock.eps_max)
    return cmd + (st.eps - cmd) * lock.eps_keep


@pytest.mark.parametrize("estimated", [False, True])
def test_with_harmonics_the_lock_times_the_band_entry_at_the_orbits_minimum(estimated):
    """docs/harmonics.md §6: locking, the plan pauses at its altitude and goes down so that
    the vehicle enters the touchdown band (lock.touchdown_height = 1 cm above the plate,
    with ż* fed forward) at the plate's minimum: the design's t_min + kT, or (estimated)
    when the plate's angle from its minimum next comes round to 0. The pause is shorter than
    a period and the plan then holds the frozen altitude until t_go."""
    s, real, shape, series = _harmonic()
    p = s.platform
    lock, plan = build.phase_lock(s), build.plan(s.task)
    assert lock.touchdown_height == landing.TOUCHDOWN_BAND
    deck, table = build.deck_heave(s)
    st, seg = supervisor.start(plan)
    t = 7.3                                          # on the ramp toward the hold altitude
    lam, lamd, _ = (float(v) for v in real.orbit(t))
    arg = 2.2                                        # the estimated angle from the minimum
    belief = plate_belief.Belief(p.omega, p.period, p.nu, p.amplitude, 0.0, estimated,
                                 orbit_arg=arg if estimated else 0.0)
    here = cs_at(shape, series, lam)
    st = st._replace(dwell=lock.dwell_steps - 1)    # the last step of the dwell
    k = 7300
    for tk in (s.task.ramp_start, t):             # the segment toward the hold starts at r0
        seg, _, _ = supervisor.plan_step(lock, plan, shape, deck, st, seg, tk)
    st2, _, _ = supervisor.lock_step(lock, plan, shape, here, deck, table, st, seg, belief,
                                     0.0, lam, lamd, t, k, G)
    assert st2.locked and st2.dwell == lock.dwell_steps
    rate = landing.descent_rate(s.task)
    at = s.task.start_altitude - rate * (t - s.task.ramp_start)
    assert st2.alt_freeze == pytest.approx(at, abs=1e-12)
    assert 0.0 <= st2.t_go - t < p.period
    entry = st2.t_go + (at - s.task.landing_altitude - landing.TOUCHDOWN_BAND) / rate
    t_min = t + (-arg % (2 * math.pi)) / p.omega if estimated else real.t_min
    assert _wrapped(entry - t_min, p.period) == pytest.approx(0.0, abs=1e-9)
    # the plan (called at the same step, as the loop does) holds the frozen altitude
    # until t_go, then goes down at the ramp's rate
    seg, alt, r = supervisor.plan_step(lock, plan, shape, deck, st2, seg, t)
    assert (seg.target, alt, r) == (at, pytest.approx(at, abs=1e-12), 0.0)
    for tk in (t + 0.5 * (st2.t_go - t), st2.t_go - 1e-6):
        _, alt, r = supervisor.plan_step(lock, plan, shape, deck, st2, seg, tk)
        assert (alt, r) == (pytest.approx(at, abs=1e-5), 0.0)
    seg2, alt, r = supervisor.plan_step(lock, plan, shape, deck, st2, seg, st2.t_go)
    assert (seg2.target, seg2.time, r) == (s.task.landing_altitude, st2.t_go, -rate)
    _, alt, r = supervisor.plan_step(lock, plan, shape, deck, st2, seg2, st2.t_go + 1.0)
    assert r == -rate and alt == pytest.approx(at - rate, abs=1e-12)


def cs_at(shape, series, x):
    from orbitland_viz.loop import constraint_shape as cs

    return cs.at(shape, series, x)


def test_past_the_turning_point_the_energy_error_uses_the_continued_orbit():
    """x past the realized orbit's λ_max: I' = ẋ² − (1 + ε)·h(x) with h the restoring
    continuation of the realization (TiltSeries.energy), not the edge's value."""
    s, real, shape, series = _harmonic()
    p = s.platform
    lock, plan = build.phase_lock(s), build.plan(s.task)
    deck, table = build.deck_heave(s)
    st, seg = supervisor.start(plan)
    st = st._replace(eps=0.1)
    belief = plate_belief.Belief(p.omega, p.period, p.nu, p.amplitude, 0.0)
    for x in (real.tilt.hi + 0.05, real.tilt.lo - 0.07):
        xd = 0.1
        _, _, g = supervisor.supervise(lock, plan, shape, series, deck, table, st, seg,
                                       belief, x, xd, 1.0, 100, G)
        eps = g_eps(lock, st, g)
        assert g.i_raw == pytest.approx(xd * xd - (1.0 + eps) * float(real.tilt.energy(x)),
                                        abs=1e-9)
        assert abs(float(real.tilt.energy(x)) - float(real.tilt.energy(
            min(max(x, real.tilt.lo), real.tilt.hi)))) > 1e-3


@pytest.mark.parametrize("dwell", [0.0, DT], ids=["no-dwell", "one-step"])
def test_a_dwell_of_none_or_one_step_locks_at_the_first_step_inside(case1, dwell):
    """control.lock_dwell may be 0 (or one step): then the lock comes at the first step
    whose filtered δ and I' are inside their tolerances, never while they are outside."""
    s = _scenario(case1).with_values("control.lock_dwell", dwell)
    params, rows = _both(s, 1500, _late)
    assert params.dwell_steps(DT) == round(dwell / DT)
    locked = [st.locked for _, st, *_ in rows]
    assert locked == [got.locked for got, *_ in rows]
    dwell_count = [st.dwell for _, st, *_ in rows]
    first = locked.index(True)
    assert dwell_count[first] == 1 and all(d == 0 for d in dwell_count[:first])
    assert first * DT > 6.0                       # after the script comes into phase


def test_the_pull_in_follows_delta_through_the_wrap_within_its_band():
    """pull_error (harmonics, docs/harmonics.md §6): on the orbit and after the first step,
    δ is followed continuously from the last value and wrapped only once it is more than
    the band past ±π; with no band, at the first step or off the orbit it is δ itself."""
    band, pi = 0.5, math.pi
    follow = supervisor.pull_error
    assert follow(band, 3.0, -3.0, 5, True) == pytest.approx(2 * pi - 3.0, abs=1e-12)
    assert follow(band, 3.5, -2.5, 5, True) == pytest.approx(-2.5, abs=1e-12)
    assert follow(band, -3.0, 3.0, 5, True) == pytest.approx(3.0 - 2 * pi, abs=1e-12)
    assert follow(band, -3.5, 2.5, 5, True) == pytest.approx(2.5, abs=1e-12)
    assert follow(band, 0.2, 0.3, 5, True) == pytest.approx(0.3, abs=1e-12)
    for args in ((0.0, 3.0, -3.0, 5, True), (band, 3.0, -3.0, 0, True),
                 (band, 3.0, -3.0, 5, False)):
        assert follow(*args) == -3.0
    # in lock_step: on the orbit while the last filtered I' is inside the lock's hysteresis
    lock = build.phase_lock(ov.Scenario(control=ov.Control(landing="phase-locked")))
    lock = lock._replace(wrap_band=band)
    plan = build.plan(ov.Scenario().task)
    shape, _ = build.shape(None)
    deck, table = build.deck_heave(ov.Scenario())
    st, seg = supervisor.start(plan)
    belief = plate_belief.Belief(1.0, 2 * pi, 0.1, 0.5, 0.0)
    limit = lock.unlock_factor * lock.energy_tolerance
    for i_f, want in ((0.9 * limit, 2 * pi - 3.0), (1.1 * limit, -3.0)):
        st1 = st._replace(d_pull=3.0, i_f=i_f)
        st2, _, _ = supervisor.lock_step(lock, plan, shape, cs_at_none(), deck, table, st1,
                                         seg, belief, -3.0, 0.5, 0.0, 1.0, 7, G)
        assert st2.d_pull == pytest.approx(want, abs=1e-12), i_f


def cs_at_none():
    from orbitland_viz.loop import constraint_shape as cs

    return cs.NO_SHAPE_AT
