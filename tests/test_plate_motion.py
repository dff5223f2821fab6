"""The drifting plate of issue 13: the closed form of the phase, continuity, zero rates
reproduce (34) bit for bit, and the whole-task validation names the field and the end value."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orbitland_viz import plate_motion
from orbitland_viz.constraints import orbit
from orbitland_viz.scenario import Estimation, Platform, Scenario, ScenarioError, Task


def test_zero_rates_reproduce_the_orbit_bit_for_bit():
    p = Platform()
    t = np.linspace(0.0, 60.0, 60_001)
    lam, lamd = plate_motion.position(p, t)
    ref, refd, _ = orbit(t, p.amplitude, p.period, p.phase)
    assert np.array_equal(lam, ref) and np.array_equal(lamd, refd)


@pytest.mark.parametrize("rate", [0.01, -0.01, 0.05, 1e-9])
def test_phase_is_the_integral_of_two_pi_over_the_period(rate):
    """φ(t) against a tight numerical quadrature of φ̇ = 2π/(T + Ṫ t), from φ(0) = ϑ."""
    p = Platform(period_rate=rate)
    t = np.linspace(0.0, 45.0, 91)
    sol = solve_ivp(lambda s, y: [2 * math.pi / (p.period + rate * s)], (0.0, 45.0),
                    [p.phase], t_eval=t, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(plate_motion.phase_at(p, t) - sol.y[0])) < 1e-8


def test_phase_is_continuous_and_its_rate_follows_the_period():
    p = Platform(period_rate=0.01)
    t = np.linspace(0.0, 45.0, 450_001)
    phi = plate_motion.phase_at(p, t)
    rate = np.diff(phi) / np.diff(t)
    mid = 0.5 * (t[1:] + t[:-1])
    # the largest step is the rate times dt: no jump anywhere
    assert np.max(np.abs(np.diff(phi))) < 2 * math.pi / 5.0 * 1e-4 * 1.001
    assert np.max(np.abs(rate - 2 * math.pi / (5.0 + 0.01 * mid))) < 1e-6
    # T goes from 5 to 5.45 s by 45 s, as issue 13 states
    assert plate_motion.period_at(p, 45.0) == pytest.approx(5.45)


def test_velocity_is_the_derivative_of_the_position():
    p = Platform(period_rate=-0.01, amplitude_rate=0.004)
    t = np.linspace(0.0, 40.0, 400_001)
    lam, lamd = plate_motion.position(p, t)
    num = np.gradient(lam, t)
    assert np.max(np.abs(num[1:-1] - lamd[1:-1])) < 1e-6
    amp = plate_motion.amplitude_at(p, t)
    assert np.max(np.abs(lam)) <= np.max(amp)
    # the envelope of λ* is A(t): near each peak |λ*| equals A(t)
    peaks = np.flatnonzero((np.abs(lam[1:-1]) > np.abs(lam[:-2]))
                           & (np.abs(lam[1:-1]) > np.abs(lam[2:]))) + 1
    assert np.max(np.abs(np.abs(lam[peaks]) - amp[peaks])) < 1e-5


def test_truth_columns():
    p = Platform(period_rate=0.01, amplitude_rate=0.004)
    tr = plate_motion.truth(p, [0.0, 10.0])
    assert tr.shape == (2, 3)
    assert tr[1, 0] == pytest.approx(0.54) and tr[1, 1] == pytest.approx(5.1)
    assert tr[0, 2] == pytest.approx(p.phase)


def test_the_run_and_the_verdict_see_the_drifting_plate():
    from orbitland_viz.metrics import touchdown
    from orbitland_viz.simulate import platform_y

    s = Scenario(platform=Platform(period_rate=0.01, amplitude_y=0.1))
    t = np.linspace(0.0, 60.0, 601)
    lam_y, _ = plate_motion.lateral_position(s.platform, t)
    assert np.array_equal(platform_y(s, t), lam_y)
    # a vehicle exactly on the drifting plate at the landing altitude: zero offset, in phase
    lam, lamd = plate_motion.position(s.platform, t[300:301])
    state = np.zeros((1, 12))
    state[0, 0], state[0, 6] = lam[0], lamd[0]
    state[0, 1] = lam_y[300]
    state[0, 2] = -s.task.landing_altitude
    td = touchdown(s, t[300:301], state)
    assert abs(td.offset_x) < 1e-12 and abs(td.offset_y) < 1e-12 and td.landed
    assert abs(td.rel_velocity[0]) < 1e-12
    # the drift-free plate at the same instant is elsewhere: the drift matters
    assert abs(touchdown(Scenario(platform=Platform(amplitude_y=0.1)), t[300:301],
                         state).offset_x) > 0.05


# --- validation over the whole task -------------------------------------------------------

def test_a_period_that_leaves_its_range_names_the_rate_and_the_end_value():
    with pytest.raises(ScenarioError) as err:
        Scenario(platform=Platform(period_rate=-0.1), task=Task(duration=60.0))
    assert err.value.path == "platform.period_rate" and err.value.value == -0.1
    msg = str(err.value)
    assert "-1 s" in msg and "t = 45 s" in msg and "task.duration = 60" in msg
    # the same rate over a shorter task keeps T in range (a small plate keeps the tilt)
    Scenario(platform=Platform(amplitude=0.01, period_rate=-0.1),
             task=Task(duration=40.0, ramp_end=35.0))


def test_an_amplitude_that_vanishes_is_refused():
    with pytest.raises(ScenarioError) as err:
        Scenario(platform=Platform(amplitude_rate=-0.01))     # 0.5 − 0.6 m at 60 s
    assert err.value.path == "platform.amplitude_rate"
    assert "-0.1 m" in str(err.value) and "t = 50 s" in str(err.value)


def test_the_tilt_cap_holds_over_the_whole_task():
    # A_max(5 s) ≈ 3.59 m: 3 m growing by 0.02 m/s reaches 4.2 m at 60 s
    with pytest.raises(ScenarioError) as err:
        Scenario(platform=Platform(amplitude=3.0, amplitude_rate=0.02))
    assert err.value.path == "platform.amplitude_rate" and "30°" in str(err.value)
    # a shrinking period raises ν = (2π/T)²/g: the cap then binds through the period
    with pytest.raises(ScenarioError) as err:
        Scenario(platform=Platform(amplitude=3.0, period_rate=-0.01))
    assert err.value.path == "platform.period_rate"
    assert "t = 60 s" in str(err.value)
    Scenario(platform=Platform(amplitude=3.0, period_rate=0.01))   # a longer period is fine
    # with phase-locked the cap includes ε_max
    Scenario(platform=Platform(amplitude=2.9, amplitude_rate=0.003))
    with pytest.raises(ScenarioError):
        Scenario(platform=Platform(amplitude=2.9, amplitude_rate=0.003),
                 control=Scenario().control.__class__(landing="phase-locked"))


def test_the_design_ignores_the_drift():
    from orbitland_viz.pipeline import design_key
    assert design_key(Scenario(platform=Platform(period_rate=0.01, amplitude_rate=0.004))) \
        == design_key(Scenario())


def test_estimation_defaults_and_the_rate_cap():
    e = Estimation()
    assert (e.enabled, e.measurement_noise, e.measurement_rate) == (False, 0.01, 50.0)
    assert (e.initial_period_error, e.initial_amplitude_error, e.initial_phase_error) == (0, 0, 0)
    from orbitland_viz.scenario import Sim
    # on, the estimator takes at most one sample per control step
    with pytest.raises(ScenarioError) as err:
        Scenario(estimation=Estimation(enabled=True, measurement_rate=2000.0))
    assert err.value.path == "estimation.measurement_rate" and "1000 Hz" in str(err.value)
    Scenario(estimation=Estimation(enabled=True, measurement_rate=2000.0),
             sim=Sim(control_rate=2000.0))
    Scenario(estimation=Estimation(measurement_rate=2000.0))       # off: not tied
    back = Scenario.from_dict(Scenario(estimation=Estimation(enabled=True)).to_dict())
    assert back.estimation.enabled
