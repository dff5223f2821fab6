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
    """|I| drops below CONVERGED_I at 3 s, the tilt error below CONVERGED_Y at 4 s; the
    0.2 s box filter moves each crossing by at most half its window."""
    s, t, state, zeta, z_ref = _flat_run()
    zeta[:, 0] = np.where(t < 3.0, 1.0, 0.0)
    zeta[:, 2] = np.where(t < 4.0, 0.1, 0.0)   # roll family: the tilt is y2 (ζ index 2)
    state[:, 2] = -2.0
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    half = metrics.SMOOTHING_WINDOW / 2
    assert 4.0 <= m.convergence_time <= 4.0 + half + 0.01
    assert m.max_abs_I == 1.0
    assert m.roll_error_max == 0.1
    assert m.roll_error_rms == 0.0         # after convergence


def test_convergence_time_is_none_when_it_does_not_settle():
    s, t, state, zeta, z_ref = _flat_run()
    zeta[:, 0] = np.where(t > 19.0, 1.0, 0.0)   # leaves the orbit's level at the end
    state[:, 2] = -2.0
    assert compute(s, t, state, zeta, z_ref, "ok", "").convergence_time is None


def test_ramp_hold_and_final_altitude_errors():
    """Altitude = reference + 4 mm during the ramp, 1 mm before it, 2 mm after."""
    s, t, state, zeta, z_ref = _flat_run()
    frac = np.clip((t - 5.0) / 10.0, 0.0, 1.0)
    z_ref = -(2.0 + frac * (0.75 - 2.0))
    err = np.where(t <= 5.0, 0.001, np.where(t <= 15.0, 0.004, -0.002))
    state[:, 2] = z_ref - err                  # altitude − reference = err
    m = compute(s, t, state, zeta, z_ref, "ok", "")
    assert m.ramp_altitude_error == pytest.approx(0.004, abs=1e-12)
    assert m.hold_altitude_error == pytest.approx(0.001, abs=1e-12)
    assert m.final_altitude_error == pytest.approx(0.002, abs=1e-12)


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


def test_smooth_is_a_centred_box_filter_of_the_magnitude():
    x = np.array([0.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(metrics._smooth(x, 3), [0, 0, 1, 1, 1, 0, 0, 0])
    np.testing.assert_array_equal(metrics._smooth(x, 1), np.abs(x))
    np.testing.assert_array_equal(metrics._smooth(x[:2], 3), [0.0, 0.0])
