"""The loop's attitude kinematics and dynamics (``loop/attitude.py``) against independent
computations: R_b of (24) built as Rz(ψ)Ry(θ)Rx(φ), Q and Q̇ of (25) from
:mod:`orbitland_viz.model`, the body torque of Section III in its general form
Q^{-T}(M τ̄ + D η̇) with M = QᵀJQ and D of (27b), and the rigid body (26c)-(27a) of the
model, at random states well away from θ = ±π/2.
"""

from __future__ import annotations

import numpy as np
import pytest

from orbitland_viz import model
from orbitland_viz.loop import attitude
from orbitland_viz.scenario import G

J = np.array([0.0082, 0.0091, 0.0147])
MASS = 1.25


def _states(n=12, seed=4):
    rng = np.random.default_rng(seed)
    out = rng.uniform(-1.0, 1.0, (n, 12))
    out[:, 3:6] = rng.uniform(-1.2, 1.2, (n, 3))         # |θ| < 1.2 rad: Q invertible
    out[:, 9:12] = rng.uniform(-3.0, 3.0, (n, 3))
    return out


def _rotation(phi, theta, psi):
    c, s = np.cos, np.sin
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return rz @ ry @ rx


@pytest.mark.parametrize("k", range(12))
def test_the_thrust_direction_is_r_bs_third_column(k):
    phi, theta, psi = _states()[k, 3:6]
    tr = attitude.trig(phi, theta, psi)
    np.testing.assert_allclose(tr, [np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                                    np.cos(psi), np.sin(psi)], rtol=0, atol=1e-15)
    np.testing.assert_allclose(attitude.e3(tr), _rotation(phi, theta, psi)[:, 2], atol=1e-15)


@pytest.mark.parametrize("k", range(12))
def test_the_euler_rates_are_q_and_q_dot_of_25(k):
    s = _states()[k]
    eta, eta_dot = s[3:6], s[9:12]
    got = np.array(attitude.euler_rates(s[3], s[4], s[9], s[10], s[11]))
    np.testing.assert_allclose(got[:3], model.euler_rate_matrix(eta) @ eta_dot, atol=1e-14)
    np.testing.assert_allclose(got[3:], model.euler_rate_matrix_dot(eta, eta_dot) @ eta_dot,
                               atol=1e-13)


@pytest.mark.parametrize("k", range(12))
def test_the_body_torque_is_sections_iiis_general_form(k):
    s = _states()[k]
    tau_bar = np.random.default_rng(k).uniform(-2.0, 2.0, 3)
    got = attitude.body_torque(s, *tau_bar, *J)
    want = model.body_torque(s[3:6], s[9:12], tau_bar, J)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("k", range(12))
def test_the_rigid_body_is_26c_and_27a_of_the_model(k):
    s = _states()[k]
    rng = np.random.default_rng(100 + k)
    u, tb = rng.uniform(5.0, 20.0), rng.uniform(-0.05, 0.05, 3)
    out = np.full(12, np.nan)
    attitude.rigid_body_rhs(s, u, tb, *J, MASS, G, out)
    want = model.rigid_body_rhs(s, u, tb, MASS, J)
    np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-13)


def test_the_torque_that_section_iii_chooses_makes_the_rigid_body_follow_eta_ddot():
    """Section III's τ_b is chosen so that (26c) gives η̈ = τ̄: the loop's two helpers
    composed return the commanded angular accelerations."""
    for s in _states(6, seed=9):
        tau_bar = np.array([0.7, -1.1, 0.4])
        tb = np.array(attitude.body_torque(s, *tau_bar, *J))
        out = np.empty(12)
        attitude.rigid_body_rhs(s, 10.0, tb, *J, MASS, G, out)
        np.testing.assert_allclose(out[9:12], tau_bar, rtol=1e-11, atol=1e-12)
