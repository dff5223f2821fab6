"""Section V reproduced: the qualitative results of Figs. 2-5, as numbers."""

from __future__ import annotations

import numpy as np
import pytest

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


def _ramp_error_from_the_gains(scenario) -> float:
    """The constant altitude error during the ramp, from Θ and Γ alone (no simulation).

    The altitude channel of (20) is the double integrator ÿ1 = v1. Its own LQR with the
    weights q1 = Θ[y1], q2 = Θ[ẏ1], r = Γ[v1] has the closed-form gain (the CARE of a
    double integrator) v1 = −k1 y1 − k2 ẏ1 with

        k1 = √(q1/r),   k2 = √(q2/r + 2 k1).

    The periodic design (21) couples y1 to I only through ρ(t) = 2νλ̇*λ* of (37d), whose
    size |ρ| ≤ ν A_λ² ω ≈ 0.05 s⁻¹ is small next to k2 ≈ 13 s⁻¹, so these are the
    altitude gains to a fraction of a percent. During the ramp z* moves at the constant
    ż* = (start − landing altitude)/(ramp length) (z = −altitude), and ẏ1 is measured as
    ż, not ż − ż* (ERRATA 8). Once the vehicle follows the ramp, z̈ = 0, so v1 = 0 and
    y1 = −(k2/k1) ż*: the altitude (= −z) is above the reference by (k2/k1) ż*.
    Paper case 1: k1 = 77.46, k2 = 12.84, ż* = 1.25/40 m/s, error 5.181 mm.
    """
    theta, gamma, task = scenario.gains.theta, scenario.gains.gamma, scenario.task
    k1 = np.sqrt(theta[1] / gamma[0])
    k2 = np.sqrt(theta[5] / gamma[0] + 2 * k1)
    z_star_rate = (task.start_altitude - task.landing_altitude) / (task.ramp_end
                                                                  - task.ramp_start)
    return k2 / k1 * z_star_rate


def test_case1_altitude_error_constant_during_ramp_and_gone_after(run1):
    e = _altitude_error(run1)
    settled = _window(run1, 3.0, 5.0)
    ramp = _window(run1, 20.0, 45.0)
    after = _window(run1, 55.0, 60.0)
    assert e[0] == 0.0
    assert np.abs(e[settled]).max() < 1e-5                   # ≈ 0 before the ramp at 5 s
    mean = e[ramp].mean()
    predicted = _ramp_error_from_the_gains(run1.scenario)
    assert abs(predicted - 5.181e-3) < 1e-6                  # the closed form's value
    # The coupling through ρ (see _ramp_error_from_the_gains) is the only thing left out.
    assert abs(mean - predicted) < 5e-3 * predicted           # measured: 0.1 %
    assert e[ramp].std() < 0.01 * predicted                   # constant
    assert np.abs(e[after]).max() < 1e-4                      # goes away after 45 s
    assert run1.metrics.ramp_altitude_error is not None
    assert abs(run1.metrics.ramp_altitude_error - mean) < 1e-5


def test_the_closed_loop_follows_the_transverse_linearization(case1, design1):
    """Near the orbit, ζ of the compiled closed loop obeys (17) with the gain (22):

        ζ̇ = (A(t) − V(t)ᵀ Γ⁻¹ V(t) R(t)) ζ,

    built from the design's A, V and R alone. A start on the orbit with ẋ off by δ and
    φ off the constraint by δ (δ = 1 mm/s, 1 mrad) gives ζ(0) of size ~δ; the neglected
    terms are O(δ²) (relative O(δ)), and the 1 kHz zero-order hold adds a relative error
    of about dt·|A_cl| ~ 1e-3, so the prediction holds to 1 % of max|ζ| over 4 s.
    A controller whose V̄ differs from V on the orbit (e.g. ρ̄ of (23) without ERRATA 7's
    factor 2) drives the altitude channel through the wrong coupling and misses this
    by an order of magnitude.
    """
    from scipy.integrate import solve_ivp

    p = case1.platform
    delta = 1e-3
    lam0, lamd0 = p.amplitude * np.sin(p.phase), p.amplitude * p.omega * np.cos(p.phase)
    c = p.nu / (1 + p.nu**2 * lam0**2)                       # d/dλ atan(νλ)
    xd = lamd0 + delta
    start = ov.InitialState(x=lam0, xdot=xd, z=-case1.task.start_altitude,
                            phi=np.arctan(p.nu * lam0) + delta, phidot=c * xd,
                            psi=np.pi / 2)
    run = ov.run(case1.replace(initial_state=start, task=ov.Task(duration=4.0)),
                 design_result=design1)
    # ζ(0) is what (38) and (9) give for this start (not read off the controller alone).
    assert run.zeta[0, 0] == pytest.approx(xd**2 - lamd0**2, rel=1e-9)
    assert run.zeta[0, 2] == pytest.approx(delta, rel=1e-9)
    gamma_inv = 1.0 / np.asarray(case1.gains.gamma)

    def closed_loop(t, zeta):
        A = design1.system.A(np.array([t]))[0]
        V = design1.system.V(np.array([t]))[0]
        R = design1.riccati(np.array([t % p.period]))[0]
        return (A - V.T @ (gamma_inv[:, None] * (V @ R))) @ zeta

    every = 50
    sol = solve_ivp(closed_loop, [0.0, 4.0], run.zeta[0], t_eval=run.t[::every],
                    method="DOP853", rtol=1e-10, atol=1e-13)
    predicted = sol.y.T
    scale = np.abs(predicted).max()
    assert scale > 0.5 * delta                                # the test is not vacuous
    err = np.abs(predicted - run.zeta[::every]).max()
    assert err < 1e-2 * scale, err / scale                    # measured: 0.23 %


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
