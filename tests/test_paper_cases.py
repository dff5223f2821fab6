"""Section V reproduced: the qualitative results of Figs. 2-5, as numbers."""

from __future__ import annotations

import numpy as np

import orbitland_viz as ov


def _window(run, lo, hi):
    return (run.t >= lo) & (run.t <= hi)


def _altitude_error(run):
    return -(run.state[:, 2] - run.z_ref)        # altitude − reference (altitude = −z)


def _orbit_radius_error(run):
    """Distance of (x, ẋ/ω) from the orbit's circle of radius A_λ (Fig. 3)."""
    p = run.scenario.platform
    return np.hypot(run.state[:, 0], run.state[:, 6] / p.omega) - p.amplitude


def test_case1_I_and_y2_converge_within_a_few_seconds(run1):
    assert run1.status == "ok"
    late = _window(run1, 5.0, 60.0)
    assert np.abs(run1.zeta[late, 0]).max() < 0.02        # Fig. 2(c)
    assert np.abs(run1.zeta[late, 2]).max() < 2e-3         # Fig. 2(b)
    # it did start away from the orbit: the test is not vacuous
    assert abs(run1.zeta[0, 0]) > 0.03
    assert np.abs(run1.zeta[:, 0]).max() > 0.1
    assert run1.metrics.convergence_time is not None and run1.metrics.convergence_time < 5.0


def test_case1_phase_portrait_converges_to_the_orbit(run1):
    err = _orbit_radius_error(run1)
    assert abs(err[0]) > 0.02                                 # the black cross is off the orbit
    assert np.abs(err[_window(run1, 10.0, 60.0)]).max() < 2e-3


def test_case1_altitude_error_constant_during_ramp_and_gone_after(run1):
    e = _altitude_error(run1)
    settled = _window(run1, 3.0, 5.0)
    ramp = _window(run1, 20.0, 45.0)
    after = _window(run1, 55.0, 60.0)
    assert e[0] == 0.0
    assert np.abs(e[settled]).max() < 1e-5                   # ≈ 0 before the ramp at 5 s
    mean = e[ramp].mean()
    assert 1e-3 < abs(mean) < 1e-2                            # "a few millimetres"
    assert e[ramp].std() < 0.05 * abs(mean)                   # constant
    assert np.abs(e[after]).max() < 1e-4                      # goes away after 45 s
    assert run1.metrics.ramp_altitude_error is not None
    assert abs(run1.metrics.ramp_altitude_error - mean) < 5e-4


def test_case1_altitude_feedforward_removes_the_ramp_error(case1):
    s = case1.replace(control=ov.Control(altitude_feedforward=True))
    r = ov.run(s)
    e = _altitude_error(r)
    assert np.abs(e[_window(r, 20.0, 45.0)]).max() < 2e-4


def test_case1_touchdown_is_on_the_plate_about_2cm_off(run1):
    td = run1.metrics.touchdown
    assert td is not None and td.landed
    assert 40.0 < td.time < 46.0
    # ERRATA 12: the phase error shrinks to ~2°, the vehicle lands ~2 cm from the centre.
    assert 0.005 < abs(td.offset_x) < 0.05
    assert abs(td.phase_error_deg) < 6.0
    x_plate = run1.scenario.platform.amplitude * np.sin(
        run1.scenario.platform.omega * td.time + run1.scenario.platform.phase)
    k = int(np.searchsorted(run1.t, td.time))
    assert td.offset_x == run1.state[k, 0] - x_plate
    assert "landed" in run1.metrics.verdict


def test_case1_lateral_y_stays_zero(run1):
    assert np.abs(run1.state[:, 1]).max() < 1e-9             # ERRATA 11, ideal case


def test_case2_same_behaviour_with_bounded_errors(run2):
    assert run2.status == "ok"
    late = _window(run2, 10.0, 60.0)
    assert np.abs(run2.zeta[late, 2]).max() < 0.02            # roll error bounded
    assert np.abs(_altitude_error(run2)[late]).max() < 0.05
    assert np.abs(_orbit_radius_error(run2)[late]).max() < 0.05
    assert run2.metrics.touchdown is not None
    # the lateral y now drifts under noise (ERRATA 11) but stays bounded
    assert 1e-6 < np.abs(run2.state[:, 1]).max() < 1.0


def test_case2_is_reproducible_from_the_seed(case2, run2):
    again = ov.run(case2)
    np.testing.assert_array_equal(again.state, run2.state)
