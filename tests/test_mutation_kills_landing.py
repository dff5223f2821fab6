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


def _both(s: ov.Scenario, steps: int, offset=_offset):
    """Run the readable and the compiled lock side by side: their outputs per step."""
    p = s.platform
    params = landing.PhaseLockParams.from_scenario(s)
    task = s.task
    readable = landing.PhaseLock(params, DT, (task.start_altitude, task.landing_altitude,
                                              task.ramp_start, task.ramp_end), p.period)
    lock, plan = build.phase_lock(s), build.plan(task)
    shape, series = build.shape(None)
    deck, table = build.deck_heave(s)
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
