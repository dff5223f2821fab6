"""The ``uncertainty`` group in the compiled loop: plant errors, drag and wind, Dryden gusts,
the measurement delay. Checked against the readable reference loop, closed forms and the
published Dryden spectra."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.signal import welch

import orbitland_viz as ov
from orbitland_viz import dryden
from orbitland_viz.loop import plant
from orbitland_viz.scenario import Scenario, ScenarioError, Uncertainty
from orbitland_viz.simulate import simulate, simulate_reference


def _short(s: Scenario, duration: float = 1.5, **un) -> Scenario:
    s = s.replace(task=dataclasses.replace(s.task, duration=duration, ramp_start=0.5,
                                           ramp_end=10.0))
    return s.replace(uncertainty=Uncertainty(**un))


@pytest.fixture(scope="module")
def short_design(case1):
    return ov.design(_short(case1))


@pytest.mark.parametrize("un", [
    {"mass_error": 0.1}, {"thrust_gain_error": -0.05},
    {"wind_mean": (1.0, -0.5, 0.2), "wind_gust_intensity": 0.5, "gust_seed": 3},
    {"measurement_delay": 0.01},
    {"mass_error": -0.1, "thrust_gain_error": 0.05, "wind_mean": (0.0, 1.0, 0.0),
     "measurement_delay": 0.005},
], ids=["mass", "thrust", "wind", "delay", "all"])
def test_compiled_loop_equals_reference_with_errors(case1, short_design, un):
    s = _short(case1, **un)
    fast, ref = simulate(s, short_design), simulate_reference(s, short_design)
    assert fast.status == ref.status == "ok"
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-5)
    # and the error has a visible effect (not a test of two unchanged loops)
    nominal = simulate(_short(case1), short_design)
    assert np.abs(fast.state - nominal.state).max() > 1e-4


def test_rigid_body_inertia_error_equals_reference(case1, short_design):
    s = _short(case1, inertia_error=0.2, wind_mean=(0.5, -0.4, 0.2))
    s = s.replace(sim=dataclasses.replace(s.sim, plant="rigid_body"),
                  initial_state=dataclasses.replace(s.initial_state, phi=0.2, phidot=0.5))
    fast, ref = simulate(s, short_design), simulate_reference(s, short_design)
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    s0 = s.replace(uncertainty=Uncertainty(wind_mean=(0.5, -0.4, 0.2)))
    assert np.abs(fast.state[:, 3:6] - simulate(s0, short_design).state[:, 3:6]).max() > 1e-5


def test_inertia_error_has_no_effect_on_the_paper_plant(case1, short_design):
    """(28) has no J_b (η̈ = τ̄): the error is a rigid-body matter only."""
    a = simulate(_short(case1, inertia_error=0.3), short_design)
    b = simulate(_short(case1), short_design)
    assert np.array_equal(a.state, b.state)


def test_equal_mass_and_thrust_errors_cancel(case1, short_design):
    """u(1 + e)/(m(1 + e)) = u/m: the same run to round-off."""
    a = simulate(_short(case1, mass_error=0.2, thrust_gain_error=0.2), short_design)
    b = simulate(_short(case1), short_design)
    np.testing.assert_allclose(a.state, b.state, atol=1e-12)


def test_mass_error_gives_the_hover_thrust_it_needs(case1):
    """At rest over the plate's orbit's centre the plant needs u = m(1 + e) g: after the
    transient the commanded thrust is that (the integral-free LQR keeps a small altitude
    offset, which is what makes up the difference)."""
    s = case1.replace(
        initial_state=dataclasses.replace(case1.initial_state, x=0.0, xdot=0.0),
        platform=dataclasses.replace(case1.platform, amplitude=1e-3),
        task=dataclasses.replace(case1.task, duration=20.0, ramp_start=100.0, ramp_end=200.0),
        uncertainty=Uncertainty(mass_error=0.1))
    run = simulate(s, ov.design(s))
    u_end = run.inputs[-1, 0]
    assert u_end == pytest.approx(1.1 * s.vehicle.mass * 9.81, rel=2e-3)


def test_drag_step_is_fourth_order_on_the_closed_form():
    """v̇ = a − k(v − w) with constant a: v(h) = w + a/k + (v0 − w − a/k) e^{−kh}."""
    k, w, a, v0, p0 = 0.8, 1.5, -0.3, 0.2, 0.0
    errs = []
    for h in (0.1, 0.05):
        s = np.zeros(12)
        s[6], s[0] = v0, p0
        plant._drag_step(s, h, k, (w, 0.0, 0.0), (a, 0.0, 0.0), (a, 0.0, 0.0), (a, 0.0, 0.0))
        c = w + a / k
        v_exact = c + (v0 - c) * math.exp(-k * h)
        p_exact = p0 + c * h + (v0 - c) * (1 - math.exp(-k * h)) / k
        errs.append((abs(s[6] - v_exact), abs(s[0] - p_exact)))
    for j in range(2):
        assert errs[0][j] < 1e-7
        assert errs[0][j] / errs[1][j] > 25        # 2⁵ = 32 for a 4th-order method


def test_steady_wind_drifts_the_vehicle_to_the_drag_balance(case1):
    """With the delay-free LQR, a steady wind is a constant disturbance k(w − v) on ẍ:
    the vehicle drifts downwind until the controller holds it, and stays bounded."""
    s = _short(case1, 6.0, wind_mean=(0.0, 1.0, 0.0))
    run = simulate(s, ov.design(s))
    assert run.status == "ok"
    # y is open loop in the paper's design (ERRATA 11): the drag accelerates y toward w
    vy = run.state[:, 7]
    tau = s.vehicle.mass / s.uncertainty.drag_coefficient
    t = run.t
    np.testing.assert_allclose(vy, 1.0 * (1 - np.exp(-t / tau)), atol=0.02)


def test_delay_shifts_the_measurement(case1, short_design):
    """The controller sees x_{k−d}: ζ_k of the delayed run is the ζ the undelayed
    controller law gives for the delayed state; the first d steps see the initial state."""
    d = 7
    s = _short(case1, measurement_delay=d / 1000)
    run = simulate(s, short_design)
    # I = ẋ² − λ̇0² + gν(x² − λ0²) of the measured state: x, ẋ from d steps before
    lam0, lamd0, _ = short_design.orbit(0.0)
    nu = s.platform.nu
    x = np.r_[np.full(d, run.state[0, 0]), run.state[:-d, 0]]
    xd = np.r_[np.full(d, run.state[0, 6]), run.state[:-d, 6]]
    i_expected = xd**2 - lamd0**2 + 9.81 * nu * (x**2 - lam0**2)
    np.testing.assert_allclose(run.zeta[:, 0], i_expected, atol=1e-12)


def test_delay_must_be_whole_control_steps():
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict({"uncertainty": {"measurement_delay": 0.0105}})
    msg = str(err.value)
    assert err.value.path == "uncertainty.measurement_delay"
    assert "0.0105" in msg and "whole number of control steps" in msg and "0.001" in msg
    # 10 ms is 1 step at 100 Hz, 5 ms is not
    Scenario.from_dict({"uncertainty": {"measurement_delay": 0.01}, "sim": {"control_rate": 100}})
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict({"uncertainty": {"measurement_delay": 0.005},
                            "sim": {"control_rate": 100}})
    assert "0.01" in str(err.value)


def test_defaults_are_no_uncertainty():
    un = Scenario().uncertainty
    assert not un.windy
    assert (un.mass_error, un.inertia_error, un.thrust_gain_error, un.measurement_delay) == (
        0.0, 0.0, 0.0, 0.0)
    assert Scenario.from_dict(Scenario().to_dict()) == Scenario()


# --- Dryden ----------------------------------------------------------------------------

def test_dryden_low_altitude_scales():
    """MIL-HDBK-1797 at h = 10 ft (the clamp): L_w = 10 ft, L_u = 10/0.18523^1.2 ft."""
    (lu, lv, lw), (su, sv, sw) = dryden.scales(2.0, 1.0)
    assert lw == pytest.approx(10 * 0.3048)
    assert lu == lv == pytest.approx(10 / 0.18523**1.2 * 0.3048)
    assert su == sv == 1.0 and sw == pytest.approx(0.18523**0.4)


@pytest.mark.parametrize("longitudinal", [True, False])
def test_dryden_filter_variance_is_sigma_squared(longitudinal):
    """The shaping filter's stationary output variance (continuous Lyapunov) is σ², i.e.
    ∫₀^∞ Φ dω = σ²; checked also by integrating the published spectrum numerically."""
    from scipy.integrate import quad
    from scipy.linalg import solve_continuous_lyapunov

    sigma, length, v = 0.7, 23.0, 2.0
    a, b, c = dryden._filter(sigma, length, v, longitudinal)
    p = solve_continuous_lyapunov(a, -math.pi * b @ b.T)
    assert (c @ p @ c.T)[0, 0] == pytest.approx(sigma**2, rel=1e-10)
    total = quad(lambda w: dryden.psd(w, sigma, length, v, longitudinal=longitudinal),
                 0, np.inf)[0]
    assert total == pytest.approx(sigma**2, rel=1e-6)
    # and |H(jω)|² is the one-sided spectrum itself (white noise of two-sided intensity π)
    for w in (0.01, 0.1, 1.0):
        h = (c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b))[0, 0]
        assert abs(h) ** 2 == pytest.approx(dryden.psd(w, sigma, length, v,
                                                       longitudinal=longitudinal), rel=1e-9)


def test_dryden_series_has_the_spectrum_and_variance():
    dt, n, sigma = 0.05, 400_000, 0.8
    wm = (1.0, 0.0, 0.0)
    g = dryden.gusts(n, dt, sigma, wm, 2.0, seed=1)
    (lu, lv, lw), (su, sv, sw) = dryden.scales(2.0, sigma)
    # u along x (the mean wind), v along y, w along z; variances within sampling error
    # (the correlation time L/V is 23 s, so 20000 s hold ~1000 independent samples)
    np.testing.assert_allclose(g.var(axis=0), [su**2, sv**2, sw**2], rtol=0.15)
    for col, (length, lon) in enumerate([(lu, True), (lv, False), (lw, False)]):
        f, pxx = welch(g[:, col], fs=1 / dt, nperseg=2**14)
        omega = 2 * np.pi * f
        phi = pxx / (2 * np.pi)            # one-sided per Hz → per rad/s
        band = (omega > 0.05) & (omega < 3.0)
        ratio = phi[band] / dryden.psd(omega[band], [su, sv, sw][col], length, 1.0,
                                       longitudinal=lon)
        assert abs(np.median(ratio) - 1) < 0.1, (col, np.median(ratio))


def test_dryden_is_seeded_and_off_at_zero():
    a = dryden.gusts(1000, 1e-3, 0.5, (1, 1, 0), 2.0, seed=4)
    assert np.array_equal(a, dryden.gusts(1000, 1e-3, 0.5, (1, 1, 0), 2.0, seed=4))
    assert not np.array_equal(a, dryden.gusts(1000, 1e-3, 0.5, (1, 1, 0), 2.0, seed=5))
    assert not dryden.gusts(10, 1e-3, 0.0, (1, 0, 0), 2.0, seed=0).any()
