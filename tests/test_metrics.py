"""metrics.touchdown and metrics.compute on synthetic trajectories with closed-form answers.

The plate's oscillation (34) is chosen so that at the touchdown sample its phase
ω t + ϑ_λ is exactly 0: then λ* = 0 and λ̇* = A_λ ω exactly in floating point, and every
expected number below is a sum or a hypot of the values put into the state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz import metrics
from orbitland_viz.metrics import TOUCHDOWN_TOLERANCE, compute, touchdown
from orbitland_viz.scenario import Platform, Scenario, Sim, Task

PERIOD = 4.0                       # ω = π/2, exact in binary
OMEGA = 2 * math.pi / PERIOD
T_TOUCH = 2.0                      # ω·T_TOUCH = π exactly, so phase −π puts the plate at 0
AMPLITUDE = 0.5
PLATE = 0.5                        # side of the square plate: half of it is 0.25 m
LANDING = 0.75


def _scenario(plate_size: float = PLATE) -> Scenario:
    return Scenario(platform=Platform(amplitude=AMPLITUDE, period=PERIOD, phase=-math.pi),
                    task=Task(landing_altitude=LANDING, plate_size=plate_size))


def _trajectory(x: float = 0.0, y: float = 0.0, xdot: float = AMPLITUDE * OMEGA,
                ydot: float = 0.0, zdot: float = 0.2, touch_altitude: float = LANDING):
    """Samples at t = 0, 1, 2, 3: high up, lower, the touchdown sample at t = 2, below.

    Only the touchdown sample (index 2) carries the given position and velocity.
    """
    t = np.array([0.0, 1.0, T_TOUCH, 3.0])
    state = np.zeros((4, 12))
    state[:, 2] = -np.array([2.0, 1.5, touch_altitude, 0.7])    # z = −altitude
    state[2, [0, 1, 6, 7, 8]] = x, y, xdot, ydot, zdot
    return t, state


def test_the_plate_is_exactly_at_the_centre_at_the_touchdown_sample():
    p = _scenario().platform
    assert math.sin(p.omega * T_TOUCH + p.phase) == 0.0
    assert math.cos(p.omega * T_TOUCH + p.phase) == 1.0


def test_a_touchdown_on_the_plate_edge_lands():
    t, state = _trajectory(x=PLATE / 2)                          # exactly on the edge
    td = touchdown(_scenario(), t, state)
    assert td is not None and td.time == T_TOUCH
    assert td.offset_x == PLATE / 2 and td.offset_y == 0.0
    assert td.landed and td.missed_by == 0.0
    assert td.verdict == "landed on the plate at t = 2.00 s, 25.0 cm from its centre"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_touchdown_just_off_the_edge_misses_by_the_excess(sign):
    t, state = _trajectory(x=sign * (PLATE / 2 + 1e-6))
    td = touchdown(_scenario(), t, state)
    assert not td.landed
    assert td.missed_by == pytest.approx(1e-6, abs=1e-12)
    assert td.verdict == "missed the plate by 0.0 cm at t = 2.00 s"


def test_half_the_plate_size_not_all_of_it_bounds_the_landing():
    """0.3 m off centre is inside a 0.5 m plate's full size but 5 cm past its half side."""
    t, state = _trajectory(x=0.3)
    td = touchdown(_scenario(), t, state)
    assert not td.landed
    assert td.missed_by == pytest.approx(0.05, abs=1e-12)
    assert td.verdict == "missed the plate by 5.0 cm at t = 2.00 s"
    # A plate twice as large takes it: 0.3 < 0.5.
    td = touchdown(_scenario(plate_size=1.0), t, state)
    assert td.landed and td.missed_by == 0.0
    assert td.verdict == "landed on the plate at t = 2.00 s, 30.0 cm from its centre"


def test_missed_by_is_the_distance_to_the_square_plate():
    """Past a corner: the distance to the corner, hypot(3 cm, 4 cm) = 5 cm; past one
    side only: the excess along that axis."""
    half = PLATE / 2
    t, state = _trajectory(x=-(half + 0.03), y=half + 0.04)
    td = touchdown(_scenario(), t, state)
    assert td.offset_x == pytest.approx(-(half + 0.03), abs=1e-15)
    assert td.offset_y == pytest.approx(half + 0.04, abs=1e-15)
    assert td.missed_by == pytest.approx(0.05, abs=1e-12)
    assert not td.landed
    t, state = _trajectory(x=0.1, y=-(half + 0.02))
    td = touchdown(_scenario(), t, state)
    assert td.missed_by == pytest.approx(0.02, abs=1e-12)
    assert td.verdict == "missed the plate by 2.0 cm at t = 2.00 s"


def test_offset_is_measured_from_the_plate_at_the_same_instant():
    t, state = _trajectory(x=0.06, y=-0.08)
    td = touchdown(_scenario(), t, state)
    assert td.landed
    assert (td.offset_x, td.offset_y) == (0.06, -0.08)
    assert td.verdict == "landed on the plate at t = 2.00 s, 10.0 cm from its centre"


def test_a_plate_away_from_its_centre_at_touchdown():
    """The plate at phase θ = π/6 of (34) at touchdown: λ* = A sin θ, λ̇* = A ω cos θ.
    A vehicle on the orbit at phase θ + δ is off by A(sin(θ+δ) − sin θ) in x, its
    relative velocity is A ω (cos(θ+δ) − cos θ) and its phase error is δ."""
    theta, delta = math.pi / 6, math.radians(10.0)
    period = 8.0                               # ω·T_TOUCH = π/2: sin and cos both matter
    w = 2 * math.pi / period
    s = Scenario(platform=Platform(amplitude=AMPLITUDE, period=period,
                                   phase=theta - w * T_TOUCH),
                 task=Task(landing_altitude=LANDING, plate_size=PLATE))
    x = AMPLITUDE * math.sin(theta + delta)
    xdot = AMPLITUDE * w * math.cos(theta + delta)
    t, state = _trajectory(x=x, xdot=xdot)
    td = touchdown(s, t, state)
    assert td.offset_x == pytest.approx(AMPLITUDE * (math.sin(theta + delta)
                                                     - math.sin(theta)), abs=1e-12)
    assert td.rel_velocity[0] == pytest.approx(
        AMPLITUDE * w * (math.cos(theta + delta) - math.cos(theta)), abs=1e-12)
    assert td.phase_error_deg == pytest.approx(10.0, abs=1e-9)
    assert td.landed


def test_the_verdict_gives_the_miss_in_centimetres_to_one_decimal():
    t, state = _trajectory(x=PLATE / 2 + 0.2)
    assert touchdown(_scenario(), t, state).verdict == "missed the plate by 20.0 cm at t = 2.00 s"
    t, state = _trajectory(x=0.123)
    assert touchdown(_scenario(), t, state).verdict == (
        "landed on the plate at t = 2.00 s, 12.3 cm from its centre")


def test_relative_velocity_signs():
    """(ẋ − λ̇*, ẏ, altitude rate): a vehicle faster than the plate in x has a positive
    first entry; z points down (ERRATA 10), so ż > 0 is a descent, a negative rate."""
    lamd = AMPLITUDE * OMEGA
    t, state = _trajectory(xdot=lamd + 0.3, ydot=-0.1, zdot=0.4)
    td = touchdown(_scenario(), t, state)
    assert td.rel_velocity[0] == pytest.approx(0.3, abs=1e-15)
    assert td.rel_velocity[1] == -0.1
    assert td.rel_velocity[2] == -0.4
    assert td.rel_speed == pytest.approx(math.sqrt(0.09 + 0.01 + 0.16), abs=1e-15)
    t, state = _trajectory(xdot=lamd - 0.2, zdot=-0.1)         # slower, and climbing
    td = touchdown(_scenario(), t, state)
    assert td.rel_velocity[0] == pytest.approx(-0.2, abs=1e-15)
    assert td.rel_velocity[2] == 0.1


@pytest.mark.parametrize("delta_deg", [0.0, 17.0, -40.0, 179.0])
def test_phase_error_is_the_vehicle_phase_minus_the_plate_phase(delta_deg):
    """On the orbit at phase δ ahead of the plate (whose phase is 0 here): x = A sin δ,
    ẋ = A ω cos δ, so the phase error is δ."""
    d = math.radians(delta_deg)
    t, state = _trajectory(x=AMPLITUDE * math.sin(d) * 0.1,
                           xdot=AMPLITUDE * OMEGA * math.cos(d) * 0.1)
    td = touchdown(_scenario(), t, state)
    assert td.phase_error_deg == pytest.approx(delta_deg, abs=1e-9)


def test_phase_error_wraps_into_the_half_open_interval():
    # Exactly half a period off: [−180, 180) holds −180°, not +180°.
    t, state = _trajectory(x=0.0, xdot=-0.1)
    assert touchdown(_scenario(), t, state).phase_error_deg == -180.0
    t, state = _trajectory(x=1e-9, xdot=-0.1)                 # just short of it: near +180°
    assert 179.9 < touchdown(_scenario(), t, state).phase_error_deg < 180.0


def test_the_first_sample_within_the_tolerance_is_the_touchdown():
    t, state = _trajectory(touch_altitude=LANDING + 0.5 * TOUCHDOWN_TOLERANCE)
    state[3, 2] = -LANDING                                     # also on it, but later
    assert touchdown(_scenario(), t, state).time == T_TOUCH
    t, state = _trajectory(touch_altitude=LANDING - 0.9 * TOUCHDOWN_TOLERANCE)
    assert touchdown(_scenario(), t, state).time == T_TOUCH


def test_no_sample_within_the_tolerance_is_no_touchdown():
    t, state = _trajectory(touch_altitude=LANDING + 1.5 * TOUCHDOWN_TOLERANCE)
    state[3, 2] = -(LANDING - 1.5 * TOUCHDOWN_TOLERANCE)       # jumps over the plate
    assert touchdown(_scenario(), t, state) is None


# --- compute: the verdict and the figures, on synthetic runs -------------------------------

def _flat_run(n: int = 2001, rate: float = 100.0):
    """A run sampled at ``rate`` Hz whose errors are known functions of time."""
    s = Scenario(task=Task(duration=(n - 1) / rate, ramp_start=5.0, ramp_end=15.0),
                 sim=Sim(control_rate=rate))
    t = np.arange(n) / rate
    state = np.zeros((n, 12))
    zeta = np.zeros((n, 9))
    z_ref = -np.full(n, 2.0)
    return s, t, state, zeta, z_ref


def test_verdict_for_a_failed_run_names_the_reason():
    s, t, state, zeta, z_ref = _flat_run()
    m = compute(s, t, state, zeta, z_ref, "diverged", "I grew past 10")
    assert m.verdict == "no landing: I grew past 10"
    assert m.convergence_time is None      # not reported for a failed run


def test_verdict_without_touchdown():
    s, t, state, zeta, z_ref = _flat_run()
    state[:, 2] = -2.0                     # stays 2 m up, never near the plate
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    assert m.touchdown is None
    assert m.verdict == "no touchdown: the vehicle did not reach the landing altitude"


def test_convergence_time_is_when_I_and_the_tilt_error_settle_for_good():
    """|I| drops below CONVERGED_I at 3 s, the tilt error below CONVERGED_Y at 4 s. The
    centred box filter of SMOOTHING_WINDOW (20 samples at 100 Hz) still sees a 0.1 rad
    sample from 4.0 − 0.01 s until 4.0 + 0.1 − 0.01 s, so the settling time is 4.10 s."""
    s, t, state, zeta, z_ref = _flat_run()
    zeta[:, 0] = np.where(t < 3.0, 1.0, 0.0)
    zeta[:, 2] = np.where(t < 4.0, 0.1, 0.0)   # roll family: the tilt is y2 (ζ index 2)
    state[:, 2] = -2.0
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    assert m.convergence_time == pytest.approx(4.0 + metrics.SMOOTHING_WINDOW / 2, abs=1e-9)
    # The other way round, I last: then I sets the time.
    zeta[:, 0] = np.where(t < 5.0, 1.0, 0.0)
    later = compute(s, t, state, zeta, z_ref, "ok", "")
    assert later.convergence_time == pytest.approx(5.0 + metrics.SMOOTHING_WINDOW / 2,
                                                   abs=1e-9)
    assert m.max_abs_I == 1.0
    assert m.roll_error_max == 0.1
    assert m.roll_error_rms == 0.0         # after convergence


def test_roll_rms_is_taken_from_the_convergence_time_on():
    """RMS of the tilt error over t ≥ convergence time (4.10 s, as above)."""
    s, t, state, zeta, z_ref = _flat_run()
    tilt = np.where(t < 4.0, 0.1, np.where(t < 10.0, 1e-3, 5e-4))
    tilt[np.searchsorted(t, 4.1 - 1e-9)] = 1.5e-3       # the first sample counted
    zeta[:, 2] = tilt
    state[:, 2] = -2.0
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    after = t >= 4.1 - 1e-9
    assert m.roll_error_rms == pytest.approx(math.sqrt(np.mean(tilt[after] ** 2)), rel=1e-12)


def test_roll_rms_of_a_failed_run_is_over_its_second_half():
    s, t, state, zeta, z_ref = _flat_run(n=2002)   # ends at 20.01 s: half is 10.005 s
    zeta[:, 2] = 1e-3 * t                          # grows: every sample counts differently
    state[:, 2] = -2.0
    m = compute(s, t, state, zeta, z_ref, "flipped", "roll past 80°")
    half = t >= t[-1] / 2
    assert m.roll_error_rms == pytest.approx(math.sqrt(np.mean(zeta[half, 2] ** 2)),
                                             rel=1e-12)


def _ramp_run(err_fn, duration: float = 20.0):
    """A 100 Hz run with the ramp 5 → 15 s of z*(t) and altitude − reference = err_fn(t)."""
    s, t, state, zeta, _ = _flat_run(n=round(100 * duration) + 1)
    s = s.replace(task=Task(duration=duration, ramp_start=5.0, ramp_end=15.0))
    frac = np.clip((t - 5.0) / 10.0, 0.0, 1.0)
    z_ref = -(2.0 + frac * (0.75 - 2.0))
    err = err_fn(t)
    state[:, 2] = z_ref - err                  # altitude − reference = err
    return s, t, state, zeta, z_ref, err


def test_ramp_hold_and_final_altitude_errors():
    """The ramp error is the mean over its last three quarters (7.5 s to 15 s), the hold
    error the mean |error| in the second before it, the final one in the last second."""
    def err_fn(t):
        return np.select([t < 4.0, t <= 5.0, t <= 15.0, t < 19.0],
                         [0.003, 0.001, 0.001 * (t - 5.0), -0.004],
                         -0.002 - 1e-4 * (t - 19.0))
    s, t, state, zeta, z_ref, err = _ramp_run(err_fn)
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    ramp = (t >= 7.5) & (t <= 15.0)
    assert m.ramp_altitude_error == pytest.approx(np.mean(err[ramp]), abs=1e-12)
    assert m.hold_altitude_error == pytest.approx(0.001, abs=1e-12)
    last = t >= 19.0
    assert m.final_altitude_error == pytest.approx(np.mean(np.abs(err[last])), abs=1e-12)
    assert m.touchdown is not None and m.touchdown == touchdown(s, t, state)
    assert m.verdict == m.touchdown.verdict


def test_no_ramp_and_no_time_after_it_give_none():
    s, t, state, zeta, z_ref = _flat_run()
    state[:, 2] = z_ref - 0.001                # z* never moves: no ramp to measure
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    assert m.ramp_altitude_error is None
    # The hold and final windows then come from the task's ramp times, 5 s and 15 s.
    assert m.hold_altitude_error == pytest.approx(0.001, abs=1e-12)
    assert m.final_altitude_error == pytest.approx(0.001, abs=1e-12)
    # A run that ends as the ramp ends has no "after the ramp".
    s, t, state, zeta, z_ref, _ = _ramp_run(lambda t: 0 * t, duration=15.0)
    assert compute(s, t, state, zeta, z_ref, "ok", "").final_altitude_error is None
    # One sample after the ramp's end there is an "after", of that one sample.
    s, t, state, zeta, z_ref, _ = _ramp_run(lambda t: 0.003 + 0 * t, duration=15.01)
    assert compute(s, t, state, zeta, z_ref, "ok", "").final_altitude_error == (
        pytest.approx(0.003, abs=1e-12))


def test_a_one_sample_pause_of_the_ramp_also_starts_a_new_segment():
    """The ramp measured is the last uninterrupted segment of z*(t), even after a pause of
    a single step (a gap of two in the indices where z* moves)."""
    def err_fn(t):
        return np.where(t < 10.0, 0.002, 0.005)
    s, t, state, zeta, z_ref, err = _ramp_run(err_fn)
    k = int(np.searchsorted(t, 10.0))
    z_ref[k + 1:] -= z_ref[k + 1] - z_ref[k]           # z* stands still for one step at 10 s
    state[:, 2] = z_ref - err
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    r0, r1 = t[k + 1], 15.0
    window = (t >= r0 + 0.25 * (r1 - r0)) & (t <= r1)
    assert m.ramp_altitude_error == pytest.approx(np.mean(err[window]), abs=1e-12)
    assert m.ramp_altitude_error == pytest.approx(0.005, abs=1e-12)


def test_metrics_to_dict_is_plain_data():
    s, t, state, zeta, z_ref, _ = _ramp_run(lambda t: 0 * t)
    d = compute(s, t, state, zeta, z_ref, "ok", "").to_dict()
    assert isinstance(d["touchdown"], dict) and isinstance(d["touchdown"]["landed"], bool)
    assert set(d) == {"convergence_time", "ramp_altitude_error", "hold_altitude_error",
                      "final_altitude_error", "roll_error_rms", "roll_error_max",
                      "max_abs_I", "touchdown", "verdict"}


def test_settle_time_and_mean_in_at_their_edges():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert metrics._settle_time(t, np.array([True] * 4)) == 0.0
    assert metrics._settle_time(t, np.array([False, True, False, True])) == 3.0
    assert metrics._settle_time(t, np.array([False, False, True, True])) == 2.0
    assert metrics._settle_time(t, np.array([True, True, True, False])) is None
    assert metrics._settle_time(t[:0], np.array([], dtype=bool)) is None
    x = np.array([1.0, 2.0, 3.0, 4.0])
    assert metrics._mean_in(t, x, 1.0, 2.0) == 2.5         # both ends included
    assert metrics._mean_in(t, x, 3.5, 9.0) is None


def test_a_ramp_that_pauses_is_measured_on_its_last_segment():
    """The phase-locked plan (issue 18) may wait at its hold altitude: ramp over [5, 9) s,
    hold over [9, 12) s, ramp again over [12, 16) s. The ramp error is that of the last
    segment (4 mm; 9 mm on the first), the hold error that of the second before it (1 mm)."""
    s, t, state, zeta, z_ref = _flat_run()
    rate = 1.25 / 8.0
    alt = np.where(t < 5, 2.0, 2.0 - rate * (np.minimum(t, 9.0) - 5.0))
    alt = np.where(t >= 12, alt - rate * (np.minimum(t, 16.0) - 12.0), alt)
    z_ref = -alt
    err = np.select([t <= 5.0, t <= 9.0, t <= 12.0, t <= 16.0], [0.0, 0.009, 0.001, 0.004],
                    -0.002)
    state[:, 2] = z_ref - err
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    assert m.ramp_altitude_error == pytest.approx(0.004, abs=1e-12)
    assert m.hold_altitude_error == pytest.approx(0.001, abs=1e-12)
    assert m.final_altitude_error == pytest.approx(0.002, abs=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4, 7, 10, 11, 64, 65])
def test_smooth_at_every_sample_is_the_sum_over_its_clipped_window_over_n(n):
    """Sample i averages |x| over [i − n//2, i − n//2 + n), clipped to the run, divided by
    n: summed here window by window, at the edges and in the middle."""
    x = np.random.default_rng(n).normal(size=150)
    want = [np.abs(x[max(i - n // 2, 0):min(max(i - n // 2, 0) + n, x.size)]).sum() / n
            for i in range(x.size)]
    np.testing.assert_allclose(metrics._smooth(x, n), want, rtol=1e-12, atol=1e-15)


def test_smooth_is_a_centred_box_filter_of_the_magnitude():
    x = np.array([0.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(metrics._smooth(x, 3), [0, 0, 1, 1, 1, 0, 0, 0])
    # Even windows: the sample and the one before (2); two before to one after (4).
    np.testing.assert_allclose(metrics._smooth(x, 2), [0, 0, 0, 1.5, 1.5, 0, 0, 0])
    # ... and at the start the window is moved inside the array, not shortened.
    np.testing.assert_allclose(metrics._smooth(x, 4), [0.75] * 6 + [0, 0])
    np.testing.assert_array_equal(metrics._smooth(x, 1), np.abs(x))
    z = np.array([0.1, -0.7, 0.3, 0.2])                # no round-off through cumulative sums
    np.testing.assert_array_equal(metrics._smooth(z, 1), np.abs(z))
    # Shorter than the window: the magnitudes, unfiltered; as long as it: filtered (the
    # last window runs past the end and still divides by n).
    y = np.array([-1.0, 2.0, -3.0])
    np.testing.assert_array_equal(metrics._smooth(y[:2], 3), [1.0, 2.0])
    np.testing.assert_allclose(metrics._smooth(y, 3), [2.0, 2.0, 5.0 / 3.0])


# --- the true plate at touchdown: a drifting plate and one with harmonics --------------------

def test_a_drifting_plate_is_met_at_its_integrated_phase():
    # T(t) = T + Ṫt: φ(t) = ϑ + (2π/Ṫ)·ln(1 + Ṫt/T), φ̇ = 2π/T(t); λ* = A sin φ, λ̇* = A φ̇ cos φ
    rate, delta = 0.05, math.radians(25.0)
    s = Scenario(platform=Platform(amplitude=AMPLITUDE, period=PERIOD, phase=-math.pi,
                                   period_rate=rate),
                 task=Task(landing_altitude=LANDING, plate_size=PLATE))
    phi = -math.pi + 2 * math.pi / rate * math.log(1 + rate * T_TOUCH / PERIOD)
    w = 2 * math.pi / (PERIOD + rate * T_TOUCH)
    # the vehicle on an orbit of 0.1 m, δ ahead of the plate's phase
    x, xdot = 0.1 * math.sin(phi + delta), 0.1 * w * math.cos(phi + delta)
    td = touchdown(s, *_trajectory(x=x, xdot=xdot))
    assert td.phase_error_deg == pytest.approx(25.0, abs=1e-9)
    assert td.offset_x == pytest.approx(x - AMPLITUDE * math.sin(phi), abs=1e-12)
    assert td.rel_velocity[0] == pytest.approx(xdot - AMPLITUDE * w * math.cos(phi), abs=1e-12)


def test_a_plate_with_harmonics_is_met_at_the_sum_of_its_harmonics():
    # λ* = A sin(ωt + ϑ) + A2 sin(2ωt + ϑ2); at t = 2 s ωt = π and ϑ = −π: the fundamental
    # is at 0 with λ̇ = Aω, the harmonic at sin ϑ2 with λ̇ = 2ω·A2 cos ϑ2
    a2, ph2 = 0.05, 0.3
    s = Scenario(platform=Platform(amplitude=AMPLITUDE, period=PERIOD, phase=-math.pi,
                                   harmonics=((2, a2, ph2),)),
                 task=Task(landing_altitude=LANDING, plate_size=PLATE))
    td = touchdown(s, *_trajectory(x=0.1, xdot=0.3))
    assert td.offset_x == pytest.approx(0.1 - a2 * math.sin(ph2), abs=1e-12)
    lamd = AMPLITUDE * OMEGA + 2 * OMEGA * a2 * math.cos(ph2)
    assert td.rel_velocity[0] == pytest.approx(0.3 - lamd, abs=1e-12)


# --- the estimator's errors at the touchdown -------------------------------------------------

def test_estimation_errors_at_touchdown_take_the_first_sample_at_or_after_it():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    err = np.arange(15.0).reshape(5, 3) - 7.0
    for when, row in ((2.5, 3), (3.0, 3), (4.0, 4), (4.5, 4)):   # after the end: the last
        e = metrics.estimation_errors(err, t, when)
        at = (e.amplitude_at_touchdown, e.period_at_touchdown, e.phase_at_touchdown)
        assert at == tuple(err[row]), when
    e = metrics.estimation_errors(err, t, None)
    assert (e.amplitude_at_touchdown, e.period_at_touchdown, e.phase_at_touchdown) == (None,) * 3
    rms = [math.sqrt(sum(v * v for v in err[:, j]) / 5) for j in range(3)]
    assert (e.amplitude_rms, e.period_rms, e.phase_rms) == pytest.approx(rms, rel=1e-15)


def test_a_lateral_plate_is_met_where_its_own_phase_puts_it():
    # λ_y* = A_y sin(ωt + ϑ_y), λ̇_y* = A_y ω cos(ωt + ϑ_y); ωt = 2π/3 at t = 2 s with T = 6 s,
    # so that neither sin nor cos is symmetric about it
    period, a_y, ph_y = 6.0, 0.4, 0.3
    w = 2 * math.pi / period
    s = Scenario(platform=Platform(amplitude=AMPLITUDE, period=period, phase=-w * T_TOUCH,
                                   amplitude_y=a_y, phase_y=ph_y),
                 task=Task(landing_altitude=LANDING, plate_size=PLATE))
    td = touchdown(s, *_trajectory(y=0.05, ydot=0.2))
    arg = w * T_TOUCH + ph_y
    assert td.offset_y == pytest.approx(0.05 - a_y * math.sin(arg), abs=1e-12)
    assert td.rel_velocity[1] == pytest.approx(0.2 - a_y * w * math.cos(arg), abs=1e-12)
    assert td.offset_x == pytest.approx(0.0, abs=1e-12)         # the x plate at its centre
