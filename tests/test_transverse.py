"""Transverse linearization (17)-(19) with the corrected (37), and the Gramian (42)-(43)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orbitland_viz.constraints import functions, params
from orbitland_viz.transverse import Orbit, TransverseSystem, controllability_gramian

G = 9.81


def _system(family="roll", amplitude=0.5, period=5.0, phase=np.pi / 4):
    nu = (2 * np.pi / period) ** 2 / G
    orb = Orbit(amplitude, period, phase)
    return TransverseSystem(functions(family), params(1.25, nu), orb), nu


def test_A_and_V_match_corrected_37():
    sysm, nu = _system()
    t = np.linspace(0, 5, 37)
    A, V = sysm.A(t), sysm.V(t)
    assert A.shape == (37, 9, 9) and V.shape == (37, 4, 9)
    lam = 0.5 * np.sin(2 * np.pi * t / 5 + np.pi / 4)
    lamd = 0.5 * 2 * np.pi / 5 * np.cos(2 * np.pi * t / 5 + np.pi / 4)
    for k in range(t.size):
        A_ref = np.zeros((9, 9))
        A_ref[0, 2] = -2 * G * lamd[k] * (1 + nu**2 * lam[k] ** 2)   # κ2 (37b), ERRATA 6
        A_ref[1:5, 5:9] = np.eye(4)
        V_ref = np.zeros((4, 9))
        V_ref[0, 0] = 2 * nu * lamd[k] * lam[k]                      # ρ (37d)
        V_ref[:, 5:9] = np.eye(4)
        np.testing.assert_allclose(A[k], A_ref, atol=1e-12)
        np.testing.assert_allclose(V[k], V_ref, atol=1e-12)
    np.testing.assert_allclose(sysm.B(t), np.transpose(V, (0, 2, 1)))


def test_system_is_periodic():
    sysm, _ = _system()
    t = np.array([0.3, 1.7, 4.2])
    np.testing.assert_allclose(sysm.A(t), sysm.A(t + 5.0), atol=1e-12)
    np.testing.assert_allclose(sysm.V(t), sysm.V(t + 10.0), atol=1e-12)


def _gramian_by_ode(sysm):
    """(42)-(43) with an adaptive integrator: Ẋ = AX and Ż = X⁻¹VᵀVX⁻ᵀ."""
    def rhs(t, w):
        X = w[:81].reshape(9, 9)
        A = sysm.A(np.array([t]))[0]
        V = sysm.V(np.array([t]))[0]
        Xi = np.linalg.inv(X)
        return np.concatenate([(A @ X).ravel(), (Xi @ V.T @ V @ Xi.T).ravel()])

    w0 = np.concatenate([np.eye(9).ravel(), np.zeros(81)])
    sol = solve_ivp(rhs, [0, sysm.period], w0, method="DOP853", rtol=1e-11, atol=1e-12)
    return sol.y[81:, -1].reshape(9, 9)


def test_gramian_matches_ode_and_is_positive_definite():
    sysm, _ = _system()
    Z, zmin = controllability_gramian(sysm)
    Z_ref = _gramian_by_ode(sysm)
    np.testing.assert_allclose(Z, Z_ref, rtol=1e-7, atol=1e-9 * np.abs(Z_ref).max())
    assert zmin > 0
    assert zmin == pytest.approx(np.linalg.eigvalsh(Z_ref)[0], rel=1e-6)


def test_gramian_detects_loss_of_controllability():
    """With A_λ → 0 the I-row of (17) loses its input: ρ and κ2 vanish, Z becomes singular."""
    sysm, _ = _system(amplitude=1e-9)
    _, zmin = controllability_gramian(sysm)
    assert zmin < 1e-12
