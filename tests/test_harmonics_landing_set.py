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

from orbitland_viz import basin, inverse_constraint, pipeline, plate_motion, turning_points
from orbitland_viz.loop import build, plate_belief, supervisor
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.scenario import (
    Control,
    G,
    InitialState,
    Platform,
    Scenario,
    ScenarioError,
    Task,
)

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
    assert re.search(r"keep A_5 below 0\.01[0-9]+ m at this phase", msg)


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


def _locked(harmonics, **task) -> Scenario:
    return Scenario(platform=Platform(harmonics=harmonics), control=Control(landing="phase-locked"),
                    task=Task(duration=90.0, **task))


#: A_8 = 0.8 % of A_λ at 8ϑ_λ + π/2 (flat at both turning points, κ = 0.49, S = 3.1):
#: accepted, and before issue 29's loop changes it landed from none of the 3×3 starts
FLAT_K8 = ((8, 0.004, math.pi / 2),)
#: A_4 = 0.077 m at π (sharp turning points, κ = 2.9): landed, but 1.5 cm off centre
SHARP_K4 = ((4, 0.077, math.pi),)


def test_the_timed_touchdown_is_at_the_plates_minimum():
    """The lock times the touchdown at the realized orbit's minimum, where orbit and plate
    agree. Touchdown is the moment the vehicle is 1 cm above the plate: that moment is now
    timed (before, the plan's arrival was, and the vehicle touched down 0.15 s early, where
    a sharp plate has already moved: 1.5 cm off centre for A_4 = 0.077 m)."""
    s = _locked(SHARP_K4)
    r = pipeline.run(s)
    td = r.metrics.touchdown
    assert td is not None and td.landed, r.reason
    (_, _), (t_min, _) = turning_points.extremes(A, T, PH, SHARP_K4)
    early = (t_min - td.time + T / 2) % T - T / 2
    assert abs(early) < 0.02, early
    assert abs(td.offset_x) < 0.002


def test_the_shaped_lock_feeds_the_descent_forward():
    """ERRATA 8's ramp error (ẏ1 = ż: the altitude lags z* by ~(k2/k1)·ż*, 4-5 mm) is gone
    for the phase-locked harmonic run: ż* is fed forward, as control.altitude_feedforward
    does. A zero-amplitude row (the paper's sine) keeps the paper's ẏ1 and its 0.5 s ε
    filter."""
    def ramp_error(s):
        r = pipeline.run(s.replace(task=Task(duration=30.0)))
        m = (r.t > 10.0) & (r.t < 20.0)
        return float(np.mean(r.zeta[m, 1]))
    sine = _locked(((3, 0.0, 0.0),))
    assert abs(ramp_error(sine)) > 4e-3
    assert abs(ramp_error(_locked(FLAT_K8))) < 0.05e-3
    assert not build.controller(sine).feedforward and build.controller(_locked(FLAT_K8)).feedforward
    dt = 1.0 / sine.sim.control_rate
    assert build.phase_lock(sine).eps_keep == pytest.approx(math.exp(-dt / 0.5), abs=1e-15)


def _eps_step_response(s: Scenario, seconds: float) -> float:
    """ε/ε_cmd after ``seconds`` of a constant phase error (no integral: T_i = 0)."""
    lock = build.phase_lock(s)._replace(ki_dt=0.0)
    plan = build.plan(s.task)
    shape, series = build.shape(inverse_constraint.realize_cached(A, T, PH, s.platform.harmonics))
    belief = plate_belief.Belief(2 * math.pi / T, T, (2 * math.pi / T) ** 2 / G, A, 0.0)
    st, seg = supervisor.start(plan)
    here = cs.at(shape, series, A)
    still = build.deck_heave(s)
    delta = 0.01
    n = round(seconds * s.sim.control_rate)
    for k in range(n):
        st, _, _ = supervisor.lock_step(lock, plan, shape, here, *still, st, seg, belief, delta,
                                        A, 0.0, k / s.sim.control_rate, k, G)
    cmd = lock.eps_max * math.tanh(-lock.gain * delta / lock.eps_max)
    return st.eps / cmd


def test_flat_turning_points_low_pass_eps_over_up_to_half_a_period():
    """ε follows its command through a first-order low-pass: its time constant goes from the
    sine's 0.5 s at κ = 1 (and above) to T/2 at the flattest accepted κ = 0.4, linearly in
    κ: after one time constant 1 − 1/e of the step."""
    flattest = ((3, 0.0346, 3 * PH),)                     # κ = 0.40: T/2
    kappa = turning_points.sharpness(A, T, PH, FLAT_K8)
    assert abs(turning_points.sharpness(A, T, PH, flattest) - 0.4) < 0.01
    assert 0.4 < kappa < 1.0 < turning_points.sharpness(A, T, PH, SHARP_K4)
    tau = 0.5 + (1 - kappa) / 0.6 * (T / 2 - 0.5)
    for h, seconds in ((FLAT_K8, tau), (SHARP_K4, 0.5)):
        assert abs(_eps_step_response(_locked(h), seconds) - (1 - math.exp(-1))) < 2e-3
    assert abs(_eps_step_response(_locked(flattest), T / 2) - (1 - math.exp(-1))) < 0.01


@pytest.mark.parametrize("harmonics", [FLAT_K8, SHARP_K4], ids=["k8-flat", "k4-sharp"])
def test_accepted_motions_that_did_not_land_now_land(harmonics):
    """3×3 starts over [−1, 1]², 90 s: landed and ≤ 1 cm off centre (median). Before:
    k8-flat 0 % (the lock never held during the descent), k4-sharp 1.5 cm."""
    res = basin.sweep(_locked(harmonics), grid=3, duration=90.0, workers=1,
                      stop_at_touchdown=True)
    assert res.landed_fraction >= 8 / 9, res.counts()
    assert res.median_offset < 0.005


def test_flat_motions_that_were_refused_now_land():
    """A_3 = 6.8 % of A_λ at 3ϑ_λ (S = 7.3, κ = 0.41): refused before (S > 4.5, where the
    old loop lost the lock in the descent), accepted now and landing."""
    h = ((3, 0.034, 3 * PH),)
    assert 7.0 < turning_points.isochrony_defect(A, T, PH, h) <= turning_points.MAX_ISOCHRONY_DEFECT
    res = basin.sweep(_locked(h), grid=3, duration=90.0, workers=1, stop_at_touchdown=True)
    assert res.landed_fraction == 1.0, res.counts()
    assert res.median_offset < 0.005


def test_a_plate_that_dawdles_mid_stroke_is_refused_in_its_terms():
    """A_3 = 0.15 m sharpening the turning points: the plate nearly stops at the centre, the
    orbit of a slightly lower energy splits there (S was computed as −1e151 and passed the
    old one-sided bound; the motion then never landed)."""
    msg = _refusal(((3, 0.15275, -PH),))
    assert msg.startswith("platform.harmonics[0].amplitude = 0.15275: the plate's speed along "
                          "its stroke is too uneven: it slows to ")
    assert "of a sine's at λ = 0.00" in msg and "(the orbit splits)" in msg
    keep = float(re.search(r"keep A_3 below ([0-9.]+) m at this phase", msg).group(1))
    Platform(harmonics=((3, 0.98 * keep, -PH),))
    assert "shift" not in msg


def test_a_constraint_that_bends_too_fast_is_refused_in_its_terms():
    """Phase-locked, A_7 = 0.018 m at 0 (sharp, κ = 2): a third of the far starts diverged.
    The tilt acceleration along the motion is checked against a finite difference."""
    h = ((7, 0.018, 0.0),)
    Platform(harmonics=h)       # the bound is the phase lock's: the paper's landing accepts it
    with pytest.raises(ScenarioError) as exc:
        _locked(h)
    msg = str(exc.value)
    acc = float(re.search(r"the tilt accelerates by up to ([0-9.]+) rad/s²", msg).group(1))
    t = np.linspace(0.0, T, 200001)
    f = np.arctan(-plate_motion.motion(t, A, T, PH, h)[2] / G)
    fdd = np.diff(f, 2) / (t[1] - t[0]) ** 2
    assert abs(acc - np.max(np.abs(fdd))) < 0.05
    assert msg.startswith("platform.harmonics[0].amplitude = 0.018: the constraint bends the "
                          "tilt too fast")
    assert "= 6.9·ω² (a sine's: 0.08·ω²)" in msg
    assert "the phase lock lands up to 3.8·ω² (6.0 rad/s² at T = 5 s" in msg
    keep = float(re.search(r"keep A_7 below ([0-9.]+) m at this phase", msg).group(1))
    _locked(((7, 0.98 * keep, 0.0),))


#: T = 8 s, A_2 = 0.0675 m at π (the sweep's 4th amplitude of k = 2, κ = 0.46): half a
#: period out of phase, δ swings by about ±20° within the period
STALL_T = 8.0
STALL_K2 = ((2, 0.06749855320075421, math.pi),)


def _pull_in_eps(lock, s: Scenario, periods: float) -> np.ndarray:
    """ε over ``periods`` of a scripted phase error π + 0.35 sin(ωt) (wrapped), the swing
    measured half a period out of phase on STALL_K2; the vehicle held at the orbit's
    maximum, ẋ = 0 (on the orbit: I' = 0)."""
    p = s.platform
    plan = build.plan(s.task)
    shape, series = build.shape(inverse_constraint.realize_cached(
        p.amplitude, p.period, p.phase, p.harmonics))
    w = 2 * math.pi / p.period
    belief = plate_belief.Belief(w, p.period, w * w / G, A, 0.0)
    st, seg = supervisor.start(plan)
    (_, top), _ = turning_points.extremes(p.amplitude, p.period, p.phase, p.harmonics)
    here = cs.at(shape, series, top)
    still = build.deck_heave(s)
    rate = s.sim.control_rate // 10            # 100 Hz is enough for a 0.5-4 s filter
    lock = lock._replace(eps_keep=lock.eps_keep ** 10)
    out = []
    for k in range(int(periods * p.period * rate)):
        t = k / rate
        delta = (math.pi + 0.35 * math.sin(w * t) + math.pi) % (2 * math.pi) - math.pi
        st, _, i_raw = supervisor.lock_step(lock, plan, shape, here, *still, st, seg, belief,
                                            delta, top, 0.0, t, k, G)
        assert abs(i_raw) < 1e-9
        out.append(st.eps)
    return np.array(out)


def test_the_pull_in_keeps_its_direction_through_the_swing_of_delta():
    """Half a period out of phase, δ on a shaped orbit swings across the wrap at ±π. Wrapped
    to [−π, π) its sign flipped twice a period and ε averaged zero: the pull-in stalled
    (STALL_K2 at T = 8 s: ~40 s near δ = π, 3 of 49 starts then locked too late to land in
    90 s). Followed continuously, with a wrap hysteresis of π/4, the pull-in holds ε at its
    bound. The sine's lock keeps the plain wrap (wrap_band 0, bit for bit)."""
    s = Scenario(platform=Platform(period=STALL_T, harmonics=STALL_K2),
                 control=Control(landing="phase-locked"), task=Task(duration=90.0))
    lock = build.phase_lock(s)
    assert lock.wrap_band == pytest.approx(math.pi / 4)
    assert build.phase_lock(_locked(((2, 0.0, 0.0),))).wrap_band == 0.0
    last_period = slice(-int(STALL_T * s.sim.control_rate // 10), None)
    held = _pull_in_eps(lock, s, 3.0)[last_period]
    assert held.max() * held.min() > 0                   # one direction all along
    assert np.abs(held).min() > 0.9 * lock.eps_max       # and saturated
    stalled = _pull_in_eps(lock._replace(wrap_band=0.0), s, 3.0)[last_period]
    assert abs(stalled.mean()) < 0.3 * lock.eps_max < stalled.max() - stalled.min()


def test_the_pull_error_follows_delta_and_wraps_past_the_band():
    band = math.pi / 4
    # across the wrap by 0.2 rad: followed, not wrapped
    assert supervisor.pull_error(band, math.pi - 0.1, -math.pi + 0.1, 5, True) == pytest.approx(
        math.pi + 0.1, abs=1e-12)
    # past π + band: wrapped back by 2π
    assert supervisor.pull_error(band, math.pi + 0.7, -math.pi + 0.9, 5, True) == pytest.approx(
        -math.pi + 0.9, abs=1e-12)
    assert supervisor.pull_error(band, -math.pi - 0.7, math.pi - 0.9, 5, True) == pytest.approx(
        math.pi - 0.9, abs=1e-12)
    # the first step, without a band, and off the orbit: δ itself
    assert supervisor.pull_error(band, 3.0, -3.0, 0, True) == -3.0
    assert supervisor.pull_error(0.0, math.pi - 0.1, -math.pi + 0.1, 5, True) == -math.pi + 0.1
    assert supervisor.pull_error(band, math.pi - 0.1, -math.pi + 0.1, 5, False) == -math.pi + 0.1


def test_far_off_the_orbit_the_pull_in_follows_delta_as_measured():
    """From (x0, ẋ0) = (−1 m, −1 m/s), its energy error at the bound I_max, δ crosses ±π
    with the vehicle's first swing. Kept through that transient (the wrap hysteresis on
    and off the orbit alike), ε held −ε_max until δ passed π + π/4 and then reversed, with
    the vehicle 1.35 m out: it rolled past 80° at 5.4 s (A_6 = 0.026 m at 3π/4, T = 8 s,
    which lands from every start of the 7×7 map). Off the orbit the pull-in follows δ as
    measured, and this start lands."""
    h = ((6, 0.026322879068731268, 3 * math.pi / 4),)
    s = Scenario(platform=Platform(period=STALL_T, harmonics=h),
                 control=Control(landing="phase-locked"), task=Task(duration=90.0),
                 initial_state=InitialState(x=-1.0, xdot=-1.0))
    r = pipeline.run(s)
    td = r.metrics.touchdown
    assert r.status == "ok" and td is not None and td.landed, r.reason
    assert r.lock_time < build.landing.lock_time_bound(
        build.landing.PhaseLockParams.from_scenario(s))
