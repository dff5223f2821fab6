"""The ``phase-locked`` landing strategy (issues 7, 18): paper untouched, lands where paper
fails, descends while the phase locks and lands only when locked."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import landing
from orbitland_viz.control import AltitudePlan
from orbitland_viz.metrics import touchdown
from orbitland_viz.scenario import Control, G, ScenarioError
from orbitland_viz.simulate import simulate, simulate_reference
from orbitland_viz.transverse import Orbit

#: Paper case 1, recorded with the compiled loop as it was before the phase-locked strategy
#: existed (commit dfd4cfe): (step, [x, z, φ, ẋ, ż, φ̇], I, u).
GOLDEN_CASE1 = [
    (7500, [-0.36125678527268923, -1.9270588248744513, -0.05784859127208181,
            -0.4353856244643628, 0.031246679205102903, -0.07024795404308953],
     0.0008640148110501504, 12.283043827304251),
    (20000, [0.3530802612470493, -1.5364341406622264, 0.05653882295960456,
             0.4458688854358829, 0.031249253440447093, 0.07194767747952015],
     0.0008790235969906864, 12.282132148314096),
    (45000, [0.33604666296662106, -0.7551848277940155, 0.053809472905851224,
             0.46622338348002973, 0.03125462631047189, 0.0752481556878172],
     0.0009078058535465366, 12.280297675790637),
    (60000, [0.336445659744588, -0.7499998096942049, 0.0541050621613272,
             0.4647865894897565, 4.166389249668822e-07, 0.07459790474096745],
     -6.1461354450322025e-06, 12.280496570863292),
]
LONG = 90.0        # s: the basin maps' task (phase-locked needs 50 s, see below)


def _start(s: ov.Scenario, x0: float, xd0: float, **control) -> ov.Scenario:
    return s.replace(initial_state=dataclasses.replace(s.initial_state, x=x0, xdot=xd0),
                     control=Control(**control),
                     task=dataclasses.replace(s.task, duration=LONG))


# --- paper stays the paper ----------------------------------------------------------------

@pytest.fixture(scope="module")
def design1_recorded(case1):
    """Case 1 designed as when GOLDEN_CASE1 was recorded: the Riccati equation solved to
    rtol 1e-8. The default 1e-6 (true error ~6e-8) moves the trajectory by ~7e-8, which
    would hide a change in the loop of that size."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ov.pipeline, "RICCATI_RTOL", 1e-8)
        return ov.design(case1, use_cache=False)


def test_paper_trajectory_is_the_one_before_the_strategy_existed(case1, design1_recorded):
    tr = simulate(case1, design1_recorded)
    assert case1.control.landing == "paper" and tr.status == "ok"
    for k, cols, I, u in GOLDEN_CASE1:
        # At the recorded tolerance the solver reproduces R to ~1e-14; a change in the loop
        # itself would show up orders of magnitude above this.
        np.testing.assert_allclose(tr.state[k, [0, 2, 3, 6, 8, 9]], cols, rtol=0, atol=1e-9)
        assert tr.zeta[k, 0] == pytest.approx(I, abs=1e-9)
        assert tr.inputs[k, 0] == pytest.approx(u, abs=1e-8)


def test_paper_ignores_the_lock_parameters_bit_for_bit(case1, design1):
    odd = Control(landing="paper", lock_gain=3.0, lock_max_modulation=0.4,
                  lock_integral_time=0.0, lock_tolerance_deg=20.0, lock_dwell=0.0,
                  lock_energy_bound=0.1)
    a = simulate(case1, design1)
    b = simulate(case1.replace(control=odd), design1)
    for f in ("t", "state", "zeta", "inputs", "z_ref", "phase_error"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not b.locked.any() and b.lock_time is None
    assert np.all(b.slope_modulation == 0.0)


def test_paper_mode_reports_the_phase_error_of_errata_12(case1, design1):
    """Time-scheduled: from ~17° out of phase to ~2° (ERRATA 12), measured, not changed."""
    tr = simulate(case1, design1)
    d = np.degrees(tr.phase_error)
    assert 10 < abs(d[0]) < 25
    assert abs(d[tr.t >= 30].mean()) < 3


# --- the derivation -----------------------------------------------------------------------

def test_integral_of_motion_for_the_modulated_slope(case1):
    p = case1.platform
    t = np.linspace(0, 7, 50)
    # On the nominal orbit I' is the paper's (38) and vanishes.
    lam, lamd, _ = Orbit(p.amplitude, p.period, p.phase)(t)
    np.testing.assert_allclose(landing.integral_of_motion(lam, lamd, p.nu, p.amplitude), 0,
                               atol=1e-14)
    from orbitland_viz.constraints import integral_of_motion_harmonic
    x, xd = 0.46, 0.31
    lam0, lamd0, _ = Orbit(p.amplitude, p.period, p.phase)(0.0)
    assert landing.integral_of_motion(x, xd, p.nu, p.amplitude) == pytest.approx(
        integral_of_motion_harmonic(x, xd, lam0, lamd0, p.nu), abs=1e-14)
    # On the orbit of λ̈ + gν'λ = 0 through the plate's amplitude it vanishes too.
    nu_p = 1.15 * p.nu
    w = math.sqrt(G * nu_p)
    ang = w * t + 0.3
    np.testing.assert_allclose(landing.integral_of_motion(
        p.amplitude * np.sin(ang), p.amplitude * w * np.cos(ang), nu_p, p.amplitude), 0,
        atol=1e-14)
    # ... and that orbit's phase, measured with ω', advances uniformly at ω'.
    phase = np.unwrap(landing.orbital_phase(p.amplitude * np.sin(ang),
                                            p.amplitude * w * np.cos(ang), w))
    np.testing.assert_allclose(np.diff(phase) / np.diff(t), w, rtol=1e-12)


def test_phase_error_sign_and_modulation():
    w, ph = 2 * math.pi / 5, math.pi / 4
    # 0.1 rad ahead of the plate: δ = +0.1, and the slope goes down (slow down).
    x, xd = 0.5 * math.sin(ph + 0.1), 0.5 * w * math.cos(ph + 0.1)
    delta = float(landing.phase_error(0.0, x, xd, w, ph))
    assert delta == pytest.approx(0.1, abs=1e-12)
    assert landing.modulation(delta, 0.0, 0.5, 0.2) < 0
    assert landing.modulation(-delta, 0.0, 0.5, 0.2) > 0
    # bounded and smooth: tanh saturation at ±ε_max, slope k at zero
    assert abs(landing.modulation(3.0, 0.0, 0.5, 0.2)) < 0.2
    assert landing.modulation(1e-6, 0.0, 0.5, 0.2) == pytest.approx(-0.5e-6, rel=1e-9)
    assert float(landing.wrap(math.pi)) == pytest.approx(-math.pi)


def test_recommended_duration_covers_half_a_period_out_of_phase(case1):
    s = case1.replace(control=Control(landing="phase-locked"))
    p = landing.PhaseLockParams.from_scenario(s)
    assert 20 < landing.pull_in_time(p) < 30
    # the ramp reaches the hold altitude 0.25 m above the plate at 5 + 1.0/(1.25/40) = 37 s;
    # the slowest lock (pull-in + 3 loop time constants + dwell) comes at ~37.7 s, so it
    # lands at ~45.7 s: the paper's 60 s task is enough, 50 s is recommended.
    assert p.hold_altitude == pytest.approx(1.0)
    assert 37 < landing.lock_time_bound(p) < 39
    assert landing.landing_time_bound(s) == pytest.approx(landing.lock_time_bound(p) + 8.0)
    assert landing.recommended_duration(s) == 50.0
    # Holding at the start altitude (the scheme before issue 18) needs the whole ramp after
    # the lock: the bound it had.
    old = s.with_values("control.lock_hold_height", 1.25)
    assert landing.landing_time_bound(old) == pytest.approx(landing.lock_time_bound(p) + 40)
    assert landing.recommended_duration(old) == 80.0


def test_hold_altitude_stays_between_start_and_plate(case1):
    s = case1.replace(control=Control(landing="phase-locked", lock_hold_height=0.4))
    assert landing.hold_altitude(s) == pytest.approx(0.75 + 0.4)
    assert landing.hold_altitude(s.with_values("control.lock_hold_height", 5.0)) == 2.0
    up = s.replace(task=dataclasses.replace(s.task, start_altitude=0.5))   # a climb
    assert landing.hold_altitude(up) == 0.5
    assert landing.hold_altitude(up.with_values("control.lock_hold_height", 0.1)) == \
        pytest.approx(0.65)


def test_descent_plan_moves_at_the_ramp_rate_toward_its_target():
    """DescentPlan against its closed form: a ramp 2 → 0.75 m over [5, 45) s (rate 1/32
    m/s) with the hold at 1 m, locked at 20 s, unlocked at 40 s, locked again at 44 s."""
    plan = landing.DescentPlan(2.0, 0.75, 5.0, 45.0, 1.0)
    dt = 0.01
    t = np.arange(0, 80, dt)
    locked = ((t >= 20) & (t < 40)) | (t >= 44)
    alt = np.array([plan.step(float(tk), bool(lk))[0] for tk, lk in zip(t, locked, strict=True)])
    rate = 1.25 / 40
    want = np.where(t < 5, 2.0, 2.0 - rate * (t - 5))         # the paper's ramp until 40 s
    at40 = 2.0 - rate * 35                                     # 0.90625: below the hold
    back = np.minimum(at40 + rate * (t - 40), 1.0)             # climbs back, stops at 1 m
    at44 = at40 + rate * 4                                     # 1.03125 -> capped: 1.0
    again = np.maximum(1.0 - rate * (t - 44), 0.75)
    want = np.where(t >= 40, back, want)
    want = np.where(t >= 44, again, want)
    assert at44 > 1.0
    np.testing.assert_allclose(alt, want, atol=1e-12)
    # never below the hold while unlocked and not still climbing back
    assert np.all(alt[(t >= 44 - dt) & (t < 44)] >= 1.0 - 1e-12)


# --- the scenario fields ------------------------------------------------------------------

def test_control_fields_and_json(case1):
    s = ov.Scenario.from_dict({"control": {"landing": "phase-locked", "lock_gain": 0.8}})
    assert s.control.landing == "phase-locked" and s.control.lock_gain == 0.8
    assert ov.Scenario.from_json(s.to_json()) == s
    assert ov.Scenario().control.landing == "paper"


@pytest.mark.parametrize(("key", "value"), [
    ("landing", "phase_locked"), ("lock_gain", 0.0), ("lock_gain", 11.0),
    ("lock_max_modulation", 0.6), ("lock_max_modulation", -0.1),
    ("lock_integral_time", -1.0), ("lock_tolerance_deg", 0.0), ("lock_dwell", 61.0),
    ("lock_energy_bound", 0.0), ("lock_hold_height", 0.01), ("lock_hold_height", 101.0),
])
def test_bad_lock_fields_are_refused_by_name(key, value):
    with pytest.raises(ScenarioError) as err:
        ov.Scenario.from_dict({"control": {key: value}})
    assert err.value.path == f"control.{key}"


def test_modulated_tilt_must_stay_below_the_limit():
    # A_λ at the platform's limit (atan(νA) = 30°): any modulation would exceed it.
    p = ov.Platform(amplitude=math.tan(math.radians(30)) / ov.Platform().nu * 0.99)
    ov.Scenario(platform=p)                                # fine for the paper
    with pytest.raises(ScenarioError, match="modulated constraint tilt") as err:
        ov.Scenario(platform=p, control=Control(landing="phase-locked"))
    assert err.value.path == "control.lock_max_modulation"


# --- phase-locked lands -------------------------------------------------------------------

def test_half_a_period_out_of_phase_paper_diverges_phase_locked_lands(case1, design1):
    paper = simulate(_start(case1, -0.35, -0.44), design1)
    assert paper.status in ("diverged", "flipped"), paper.reason
    s = _start(case1, -0.35, -0.44, landing="phase-locked")
    tr = simulate(s, design1)
    assert tr.status == "ok", tr.reason
    assert np.all(np.isfinite(tr.state)) and np.all(np.isfinite(tr.inputs))
    assert abs(np.degrees(tr.phase_error[0])) > 170         # it did start out of phase
    td = touchdown(s, tr.t, tr.state)
    assert td is not None and td.landed
    assert abs(td.offset_x) < 0.01
    # ε saturated during the pull-in, never beyond its bound
    assert np.abs(tr.slope_modulation).max() == pytest.approx(0.2, abs=1e-3)
    assert np.abs(tr.slope_modulation).max() <= 0.2


def test_descent_runs_while_locking_and_waits_at_the_hold_altitude(case1, design1):
    """Half a period out, with the hold 1 m above the plate (1.75 m, reached at 13 s): the
    ramp starts at 5 s as the paper's does, holds at 1.75 m until the lock at ~28 s and
    then goes on at the same rate, touching down locked."""
    s = _start(case1, -0.35, -0.44, landing="phase-locked", lock_hold_height=1.0)
    tr = simulate(s, design1)
    t_lock = tr.lock_time
    hold = landing.hold_altitude(s)
    rate = landing.descent_rate(s.task)
    assert t_lock is not None and 13.5 < t_lock < 40
    alt = -tr.z_ref
    np.testing.assert_array_equal(alt[tr.t < s.task.ramp_start], s.task.start_altitude)
    ramp = (tr.t > s.task.ramp_start) & (tr.t < 12.9)
    np.testing.assert_allclose(np.diff(alt[ramp]) / np.diff(tr.t[ramp]), -rate, rtol=1e-9)
    waiting = (tr.t > 13.1) & (tr.t < t_lock)
    np.testing.assert_allclose(alt[waiting], hold, atol=1e-12)
    k = int(np.argmax(tr.locked))
    assert abs(np.degrees(tr.phase_error[k])) < s.control.lock_tolerance_deg + 0.5
    assert np.all(alt[~tr.locked] >= hold - 1e-12)          # below the hold only locked
    down = (tr.t > t_lock + 0.01) & (tr.t < t_lock + (hold - 0.75) / rate - 0.01)
    np.testing.assert_allclose(np.diff(alt[down]) / np.diff(tr.t[down]), -rate, rtol=1e-9)
    assert alt[-1] == s.task.landing_altitude
    td = touchdown(s, tr.t, tr.state)
    assert td is not None and td.landed and tr.locked[np.searchsorted(tr.t, td.time)]
    assert td.time == pytest.approx(t_lock + (hold - 0.75 - 0.01) / rate, abs=0.5)


def test_locked_before_the_hold_is_the_papers_plan(case1, design1):
    """The paper's start locks at ~8 s, long before the ramp reaches the hold altitude:
    z*(t) is then the paper's plan, and the landing is at the paper's time."""
    s = case1.replace(control=Control(landing="phase-locked"))
    tr = simulate(s, design1)
    assert tr.lock_time < 37 and tr.locked[np.searchsorted(tr.t, tr.lock_time):].all()
    paper_plan = AltitudePlan.from_task(s.task)
    np.testing.assert_allclose(tr.z_ref, paper_plan.z_ref(tr.t), atol=1e-12)
    paper = ov.run(case1).metrics.touchdown
    assert touchdown(s, tr.t, tr.state).time == pytest.approx(paper.time, abs=0.02)


def test_zero_dwell_still_needs_the_tolerance(case1, design1):
    s = _start(case1, -0.35, -0.44, landing="phase-locked", lock_dwell=0.0)
    tr = simulate(s, design1)
    assert tr.lock_time > 10                              # half a period out: not at once
    k = int(np.argmax(tr.locked))
    assert abs(np.degrees(tr.phase_error[k])) < s.control.lock_tolerance_deg + 0.5


def test_lock_is_lost_and_regained_with_hysteresis_and_the_plan_follows(case2, design1):
    """A tolerance far inside the noise (0.05°, dwell 0): the lock chatters. The compiled
    loop's plan is DescentPlan fed its own lock flags, its flags are PhaseLock's fed its own
    measurements, and it unlocks only past UNLOCK_FACTOR × the tolerance."""
    s = case2.replace(control=Control(landing="phase-locked", lock_tolerance_deg=0.05,
                                      lock_dwell=0.0, lock_hold_height=0.3),
                      initial_state=_on_orbit_start(case2),
                      task=dataclasses.replace(case2.task, duration=8.0, ramp_start=0.5,
                                               ramp_end=4.5))
    tr = simulate(s, design1)
    assert tr.status == "ok"
    flips = np.diff(tr.locked.astype(int))
    assert np.sum(flips < 0) >= 2 and np.sum(flips > 0) >= 2       # it did chatter
    task = s.task
    plan = landing.DescentPlan(task.start_altitude, task.landing_altitude, task.ramp_start,
                               task.ramp_end, landing.hold_altitude(s))
    alt = np.array([plan.step(float(t), bool(lk))[0]
                    for t, lk in zip(tr.t, tr.locked, strict=True)])
    np.testing.assert_allclose(-tr.z_ref, alt, atol=1e-12)
    assert np.min(alt) < landing.hold_altitude(s) - 0.05            # it went below the hold
    # The supervisor alone, fed the loop's measurements, gives the same δ, ε and flags.
    p = landing.PhaseLockParams.from_scenario(s)
    lock = landing.PhaseLock(p, 1.0 / s.sim.control_rate, (task.start_altitude,
                             task.landing_altitude, task.ramp_start, task.ramp_end),
                             design1.orbit.period)
    meas = tr.state + ov.simulate.noise_samples(s, s.n_steps + 1)[:tr.t.size]
    steps = [lock.step(float(t), float(m[0]), float(m[6])) for t, m in zip(tr.t, meas, strict=True)]
    np.testing.assert_allclose([st.delta for st in steps], tr.phase_error, atol=1e-12)
    np.testing.assert_allclose([st.eps for st in steps], tr.slope_modulation, atol=1e-12)
    np.testing.assert_array_equal([st.locked for st in steps], tr.locked)
    # hysteresis: where it unlocked, the filtered δ or I' had left UNLOCK_FACTOR × its
    # tolerance; where it locked, both were inside the tolerance
    lock2 = landing.PhaseLock(p, 1.0 / s.sim.control_rate, (task.start_altitude,
                              task.landing_altitude, task.ramp_start, task.ramp_end),
                              design1.orbit.period)
    filt = []
    for t, m in zip(tr.t, meas, strict=True):
        lock2.step(float(t), float(m[0]), float(m[6]))
        filt.append((abs(lock2.d_f), abs(lock2.i_f)))
    d_f, i_f = np.array(filt).T
    lost = np.flatnonzero(flips < 0) + 1
    gained = np.flatnonzero(flips > 0) + 1
    f = landing.UNLOCK_FACTOR
    assert np.all((d_f[lost] > f * p.tolerance) | (i_f[lost] > f * p.energy_tolerance))
    assert np.all((d_f[gained] < p.tolerance) & (i_f[gained] < p.energy_tolerance))
    # between the two thresholds the flag keeps its value
    mid = (d_f > p.tolerance) & (d_f < f * p.tolerance) & (i_f < p.energy_tolerance)
    assert np.any(mid[1:]) and np.all(flips[mid[1:]] == 0)


@pytest.mark.parametrize(("x0", "xd0"), [(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (0.0, 0.0)])
def test_high_energy_corners_and_rest_land(case1, design1, x0, xd0):
    s = _start(case1, x0, xd0, landing="phase-locked")
    tr = simulate(s, design1)
    assert tr.status == "ok", tr.reason
    td = touchdown(s, tr.t, tr.state)
    assert td is not None and td.landed and abs(td.offset_x) < 0.01, td


def test_without_the_energy_bound_the_corner_diverges(case1, design1):
    """(d) is what saves the corners: with a bound far above I(0) ≈ 2.2 it flips."""
    s = _start(case1, 1.0, 1.0, landing="phase-locked", lock_energy_bound=100.0)
    assert simulate(s, design1).status in ("flipped", "diverged")


def test_paper_start_lands_within_a_millimetre(case1, design1):
    s = case1.replace(control=Control(landing="phase-locked"))       # the paper's 60 s task
    tr = simulate(s, design1)
    td = touchdown(s, tr.t, tr.state)
    assert td.landed and abs(td.offset_x) < 1e-3
    paper = ov.run(case1).metrics.touchdown
    assert abs(td.offset_x) < abs(paper.offset_x)


def test_phase_locked_with_measurement_noise(case2, design1):
    s = _start(case2, -0.35, -0.44, landing="phase-locked")
    tr = simulate(s, design1)
    td = touchdown(s, tr.t, tr.state)
    assert tr.status == "ok" and td.landed
    # x is locked to the plate; y is not controlled and drifts under noise (ERRATA 11)
    assert abs(td.offset_x) < 0.01


def test_pitch_family_locks_too(case1):
    s = _start(case1, -0.35, -0.44, landing="phase-locked", family="pitch")
    s = s.replace(initial_state=dataclasses.replace(s.initial_state, psi=0.0))
    tr = simulate(s, ov.design(s))
    td = touchdown(s, tr.t, tr.state)
    assert tr.status == "ok" and td.landed and abs(td.offset_x) < 0.01


# --- the two paths agree -----------------------------------------------------------------

def _on_orbit_start(s: ov.Scenario) -> ov.InitialState:
    x0, xd0 = 0.3536, 0.4443
    nu = s.platform.nu
    return dataclasses.replace(s.initial_state, x=x0, xdot=xd0, phi=math.atan(nu * x0),
                               phidot=nu / (1 + nu**2 * x0**2) * xd0)


@pytest.mark.parametrize("case", ["pull-in", "lock", "hold"])
def test_reference_and_compiled_paths_agree_for_phase_locked(case1, case):
    if case == "pull-in":    # half a period out: ε saturated, δ near the wrap at ±π
        s = _start(case1, -0.35, -0.44, landing="phase-locked")
        s = s.replace(task=dataclasses.replace(s.task, duration=1.5))
    elif case == "lock":     # on the orbit: locked at 0.5 s, the paper's ramp from 0.8 s
        s = case1.replace(control=Control(landing="phase-locked", lock_dwell=0.5),
                          initial_state=_on_orbit_start(case1),
                          task=dataclasses.replace(case1.task, duration=2.0,
                                                   ramp_start=0.8, ramp_end=10.0))
    else:                    # the ramp reaches the hold (1.95 m) at 0.26 s, the lock at
        #                      0.5 s releases it: ramp, hold, then on to the plate
        s = case1.replace(control=Control(landing="phase-locked", lock_dwell=0.5,
                                          lock_hold_height=1.2),
                          initial_state=_on_orbit_start(case1),
                          task=dataclasses.replace(case1.task, duration=1.5,
                                                   ramp_start=0.1, ramp_end=4.1))
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    assert fast.status == ref.status == "ok"
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-5)
    np.testing.assert_allclose(fast.inputs, ref.inputs, atol=1e-3 * np.abs(ref.inputs).max())
    np.testing.assert_allclose(fast.z_ref, ref.z_ref, atol=1e-12)
    np.testing.assert_allclose(fast.slope_modulation, ref.slope_modulation, atol=1e-8)
    np.testing.assert_allclose(fast.phase_error, ref.phase_error, atol=1e-8)
    np.testing.assert_array_equal(fast.locked, ref.locked)
    if case == "pull-in":
        assert np.abs(fast.slope_modulation).max() > 0.19
    elif case == "lock":
        assert fast.lock_time == pytest.approx(0.5, abs=1.5e-3)       # the 500th step
        np.testing.assert_allclose(fast.z_ref, AltitudePlan.from_task(s.task).z_ref(fast.t),
                                   atol=1e-12)
    else:
        assert fast.lock_time == pytest.approx(0.5, abs=1.5e-3)
        alt = -fast.z_ref
        held = (fast.t > 0.27) & (fast.t < 0.498)
        np.testing.assert_allclose(alt[held], 1.95, atol=1e-12)
        assert alt[-1] == pytest.approx(1.95 - 0.3125 * (1.5 - 0.499), abs=1e-9)


def test_wrap_gives_the_angle_in_minus_pi_to_pi():
    """landing.wrap (issue 33: mutmut's wrap 3 survived): the same angle, in [−π, π)."""
    import math

    from orbitland_viz.landing import wrap

    a = np.array([0.0, 0.5, math.pi / 2 + 2 * math.pi, -3.5, 7.0, -math.pi])
    w = wrap(a)
    assert np.all((w >= -math.pi) & (w < math.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    np.testing.assert_allclose(w[:4], [0.0, 0.5, math.pi / 2, 2 * math.pi - 3.5], atol=1e-12)
