"""AD terms of Section II against the corrected closed forms of ERRATA, and (14), (31), (6)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from closed_forms import s_and_gradient, ydd_from_plant
from scipy.integrate import solve_ivp

from orbitland_viz.constraints import (
    FAMILIES,
    ConstraintFamily,
    functions,
    integral_of_motion,
    integral_of_motion_harmonic,
    orbit,
    params,
)

G = 9.81
M = 1.25
NU = 0.161


def _random_states(rng, k=20):
    for _ in range(k):
        sig = rng.uniform(-0.6, 0.6, 5)
        sig[4] = rng.uniform(-1.5, 1.5)
        yield sig, rng.normal(size=5)


def _arr(x):
    return np.asarray(x, dtype=float)


def test_roll_family_terms_match_corrected_closed_forms():
    """(35a), ERRATA 3 (35b), ERRATA 4 (35c), ERRATA 5 (35d), to 1e-12 on random states."""
    f = functions("roll")
    rng = np.random.default_rng(1)
    for sig, sigd in _random_states(rng):
        p = params(M, NU, -2.0)
        L, n, K, w = (_arr(o) for o in f.feedback(sig, sigd, p))
        q, _ = (_arr(o).ravel() for o in f.coords(sig, sigd, p))
        lam, lamd = sig[4], sigd[4]
        c = NU / (1 + NU**2 * lam**2)
        L_ref = np.zeros((5, 5))
        L_ref[0, 4] = 1
        L_ref[1, 0] = L_ref[2, 1] = L_ref[3, 2] = L_ref[4, 3] = 1
        L_ref[2, 4] = c
        n_ref = np.array([0, 0, -2 * NU**3 * lam * lamd**2 / (1 + NU**2 * lam**2) ** 2, 0, 0])
        ph, th, ps = q[2], q[3], q[4]
        K_ref = np.eye(4)
        K_ref[0, 0] = -np.cos(ph) * np.cos(th) / M
        K_ref[1, 0] = NU * (np.sin(ph) * np.sin(ps) + np.cos(ph) * np.cos(ps) * np.sin(th)) / (
            M * (1 + NU**2 * lam**2))
        w_ref = np.array([G, 2 * NU**3 * lam * lamd**2 / (1 + NU**2 * lam**2) ** 2, 0, 0])
        np.testing.assert_allclose(L, L_ref, atol=1e-12)
        np.testing.assert_allclose(n.ravel(), n_ref, atol=1e-12)
        np.testing.assert_allclose(K, K_ref, atol=1e-12)
        np.testing.assert_allclose(w.ravel(), w_ref, atol=1e-12)


def test_iota_annihilates_G_and_matches_errata():
    f = functions("roll")
    rng = np.random.default_rng(2)
    for sig, _ in _random_states(rng):
        p = params(M, NU, -2.0)
        iota = _arr(f.iota(sig, p)).ravel()
        q, _ = (_arr(o).ravel() for o in f.coords(sig, np.zeros(5), p))
        ph, th, ps = q[2], q[3], q[4]
        s = np.cos(ps) * np.tan(th) + np.sin(ps) * np.tan(ph) / np.cos(th)
        np.testing.assert_allclose(iota, [1, -s, 0, 0, 0], atol=1e-12)


def _ydd_from_plant(fam, sig, sigd, tau):
    """ÿ straight from (28) and the definition (9), without L, n, K or w."""
    q, qd = (_arr(o).ravel() for o in functions(fam).coords(sig, sigd, params(M, NU, -2.0)))
    return ydd_from_plant(FAMILIES[fam].tilt_index, q, qd, tau, M, NU)


@pytest.mark.parametrize("fam", ["roll", "pitch"])
def test_feedback_transformation_gives_ydd_equal_v(fam):
    """(14) with K, w of (13) gives ÿ = v, checked against the plant (28) directly."""
    f = functions(fam)
    rng = np.random.default_rng(3)
    for sig, sigd in _random_states(rng):
        p = params(M, NU, -2.0)
        _, _, K, w = (_arr(o) for o in f.feedback(sig, sigd, p))
        v = rng.normal(size=4)
        tau = np.linalg.solve(K, v - w.ravel())
        np.testing.assert_allclose(_ydd_from_plant(fam, sig, sigd, tau), v, atol=1e-12)


def _limit_31(fz1, fz2, fphi, ftheta, fpsi):
    sec = 1 / np.cos(ftheta)
    s = sec * np.sin(fpsi) * np.tan(fphi) + np.cos(fpsi) * np.tan(ftheta)
    alpha = M - M * fz1 * s                                                       # (31a)
    beta = -M * fz2 * sec * (np.cos(fpsi) * np.sin(ftheta) + np.sin(fpsi) * np.tan(fphi))
    gamma = M * G * sec * (np.cos(fpsi) * np.sin(ftheta) + np.sin(fpsi) * np.tan(fphi))
    return alpha, beta, gamma


CURVED = ConstraintFamily(
    "curved", "a test family with a curved altitude constraint (β ≠ 0)",
    lambda lam, nu, zs: (zs + 0.3 * lam**2, ca.atan(nu * lam), 0.1 * lam, np.pi / 2 + 0.2 * lam),
    tilt_index=1, rest_angles=(0.0, 0.0, np.pi / 2))


@pytest.mark.parametrize("which", ["roll", "pitch", "curved"])
def test_alpha_beta_gamma_match_31(which):
    fam = CURVED if which == "curved" else FAMILIES[which]
    f = functions(fam)
    for lam in np.linspace(-1.2, 1.2, 13):
        p = params(M, NU, -2.0)
        got = [float(o) for o in f.limit(lam, p)]
        if which == "roll":
            expect = _limit_31(0, 0, np.arctan(NU * lam), 0, np.pi / 2)
        elif which == "pitch":
            expect = _limit_31(0, 0, 0, np.arctan(NU * lam), 0)
        else:
            expect = _limit_31(0.6 * lam, 0.6, np.arctan(NU * lam), 0.1 * lam,
                               np.pi / 2 + 0.2 * lam)
        np.testing.assert_allclose(got, expect, atol=1e-12)
    if which != "curved":     # both families give (33): α = m, β = 0, γ = m g ν λ
        got = [float(o) for o in f.limit(0.37, params(M, NU, -2.0))]
        np.testing.assert_allclose(got, [M, 0.0, M * G * NU * 0.37], atol=1e-12)


@pytest.mark.parametrize("fam", ["roll", "pitch"])
def test_transverse_terms_are_the_corrected_ones(fam):
    """ERRATA 6: κ2 = [0, −2gλ̇(1+ν²λ²), 0, 0] in the tilt slot, ρ = [2νλ̇λ, 0, 0, 0]."""
    f = functions(fam)
    ti = FAMILIES[fam].tilt_index
    for lam, lamd in [(0.3, 0.2), (-0.45, 0.1), (0.1, -0.44)]:
        k1, k2, k3, rho = (_arr(o).ravel() for o in f.transverse(lam, lamd, params(M, NU)))
        k2_ref = np.zeros(4)
        k2_ref[ti] = -2 * G * lamd * (1 + NU**2 * lam**2)
        assert abs(k1[0]) < 1e-14
        np.testing.assert_allclose(k2, k2_ref, atol=1e-12)
        np.testing.assert_allclose(k3, 0, atol=1e-12)
        np.testing.assert_allclose(rho, [2 * NU * lamd * lam, 0, 0, 0], atol=1e-12)


def test_kernel_form_matches_shape():
    """The compiled loop's description of each family agrees with its AD shape."""
    for fam in FAMILIES.values():
        for lam in (-0.7, 0.0, 0.4):
            fz, *angles = (float(a) for a in fam.shape(lam, NU, -2.0))
            expect = list(fam.rest_angles)
            expect[fam.tilt_index - 1] += np.arctan(NU * lam)
            assert fz == -2.0
            np.testing.assert_allclose(angles, expect, atol=1e-15)


def test_integral_of_motion_general_equals_38():
    f = functions("roll")
    p = params(M, NU)
    lam0, lamd0 = 0.5 * np.sin(np.pi / 4), 0.5 * 2 * np.pi / 5 * np.cos(np.pi / 4)
    rng = np.random.default_rng(4)
    for lam, lamd in rng.uniform(-1, 1, (10, 2)):
        general = integral_of_motion(lam, lamd, lam0, lamd0, f, p)
        closed = integral_of_motion_harmonic(lam, lamd, lam0, lamd0, NU)
        assert general == pytest.approx(float(closed), abs=1e-12)


def test_integral_of_motion_is_conserved_with_beta_nonzero():
    """(6)-(7) stays zero along a solution of (3) for a family whose β ≠ 0."""
    f = functions(CURVED)
    p = params(M, NU)
    assert abs(float(f.limit(0.3, p)[1])) > 1e-3

    def rhs(_, x):
        a, b, g = (float(o) for o in f.limit(x[0], p))
        return [x[1], -(b * x[1] ** 2 + g) / a]

    sol = solve_ivp(rhs, [0, 3], [0.3, 0.2], rtol=1e-12, atol=1e-12, dense_output=True)
    for t in (0.5, 1.5, 3.0):
        lam, lamd = sol.sol(t)
        assert abs(integral_of_motion(lam, lamd, 0.3, 0.2, f, p)) < 1e-9
    # ... and it is not trivially zero off the solution
    assert abs(integral_of_motion(0.3, 0.5, 0.3, 0.2, f, p)) > 0.1


def test_orbit_is_34_and_solves_33():
    t = np.linspace(0, 10, 101)
    lam, lamd, lamdd = orbit(t, 0.5, 5.0, np.pi / 4)
    nu = (2 * np.pi / 5) ** 2 / G
    np.testing.assert_allclose(lamdd + G * nu * lam, 0, atol=1e-12)       # (33)
    assert lam[0] == pytest.approx(0.35, abs=5e-3)                        # x*(0) = 0.35 m
    assert lamd[0] == pytest.approx(0.44, abs=5e-3)                       # ẋ*(0) = 0.44 m/s
    np.testing.assert_allclose(integral_of_motion_harmonic(lam, lamd, lam[0], lamd[0], nu), 0,
                               atol=1e-12)


@pytest.mark.parametrize("fam", ["roll", "pitch"])
def test_first_order_terms_match_their_closed_form(fam):
    """g_y, g_ẏ, g_v of (15a) off the orbit, from the passive equation by hand.

    With ι = [1, −s(q), 0, 0, 0] (ERRATA 6), B = diag(m, m, 1, 1, 1), C = 0 and
    g = [0, −m g, 0, 0, 0] of (29), and q̈_x = λ̈, q̈_z = ÿ1 = v1 (z* constant), the
    passive equation ιᵀ(B q̈ + C q̇ + g) = 0 is m λ̈ − m s(q)(v1 − g) = 0. So
    g_v = −∂/∂v = [m s(q), 0, 0, 0], g_ẏ = 0, and g_y = −m (g − v1) ∂s/∂y with
    ∂s/∂y = [0, ∂s/∂φ, ∂s/∂θ, ∂s/∂ψ] (y2..y4 enter q as φ, θ, ψ with unit slope).
    On the orbit this is ERRATA 6's g_y* = [0, −m g (1 + ν²λ²), 0, 0] (roll family).
    """
    f = functions(fam)
    rng = np.random.default_rng(7)
    p = params(M, NU, -2.0)
    for _ in range(20):
        y, yd, v = rng.uniform(-0.4, 0.4, 4), rng.normal(size=4), rng.normal(size=4)
        lam, lamd, lamdd = rng.uniform(-1.2, 1.2), rng.normal(), rng.normal()
        g_y, g_yd, g_v = (_arr(o).ravel() for o in f.first_order(y, yd, v, lam, lamd,
                                                                  lamdd, p))
        q, _ = (_arr(o).ravel() for o in f.coords(np.r_[y, lam], np.r_[yd, lamd], p))
        s, ds = s_and_gradient(q)
        np.testing.assert_allclose(g_v, [M * s, 0, 0, 0], atol=1e-12)
        np.testing.assert_allclose(g_yd, 0, atol=1e-12)
        np.testing.assert_allclose(g_y, -M * (G - v[0]) * np.r_[0.0, ds], rtol=1e-12,
                                   atol=1e-12)
    # On the orbit: y = ẏ = v = 0.
    for lam in (-0.5, 0.0, 0.37):
        g_y, _, _ = (_arr(o).ravel() for o in f.first_order(np.zeros(4), np.zeros(4),
                                                             np.zeros(4), lam, 0.3, 0.0, p))
        expect = np.zeros(4)
        expect[FAMILIES[fam].tilt_index] = -M * G * (1 + NU**2 * lam**2)
        np.testing.assert_allclose(g_y, expect, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("fam", ["roll", "pitch"])
def test_rho_bar_is_twice_lambda_dot_s_of_the_measured_state(fam):
    """ERRATA 7: ρ̄ of (23) is g_v/α · 2λ̇ with α = m, at the measured state:
    ρ̄ = 2 λ̇ s(q) e1. On the orbit s(q) = νλ, so ρ̄ = ρ = [2νλ̇λ, 0, 0, 0] (37d)."""
    f = functions(fam)
    rng = np.random.default_rng(8)
    p = params(M, NU, -2.0)
    for sig, sigd in _random_states(rng):
        rho_bar = _arr(f.rho_bar(sig, sigd, p)).ravel()
        q, _ = (_arr(o).ravel() for o in f.coords(sig, sigd, p))
        s, _ = s_and_gradient(q)
        np.testing.assert_allclose(rho_bar, [2 * sigd[4] * s, 0, 0, 0], rtol=1e-12,
                                   atol=1e-12)
    lam, lamd = 0.41, -0.27
    on_orbit = _arr(f.rho_bar(np.r_[0, 0, 0, 0, lam], np.r_[0, 0, 0, 0, lamd], p)).ravel()
    np.testing.assert_allclose(on_orbit, [2 * NU * lamd * lam, 0, 0, 0], rtol=1e-12)


def test_transverse_terms_of_a_curved_family_are_19_by_hand():
    """(19) for CURVED (β ≠ 0, ∂f_z/∂λ ≠ 0), written out by hand: with ι = [1, −s, 0, 0, 0],
    B = diag(m, m, 1, 1, 1) and C = 0 the passive equation is m λ̈ − m s(q)(q̈_z − g) = 0,
    q̈_z = v1 + 0.6 λ̇² + 0.6 λ λ̈ (f_z = z* + 0.3λ²). So on the orbit (y = ẏ = v = 0,
    λ̈* = −(βλ̇² + γ)/α of (3) with (31)): g_y* = m (q̈_z − g) ∂s/∂y, g_ẏ* = 0,
    g_v* = [m s, 0, 0, 0], and κ1 = −2λ̇β/α, κ2 = 2λ̇ g_y*/α, κ3 = 0, ρ = 2λ̇ g_v*/α."""
    f = functions(CURVED)
    p = params(M, NU, -2.0)
    for lam, lamd in [(0.3, 0.2), (-0.45, 0.1), (0.1, -0.44), (0.6, 0.35)]:
        fphi, ftheta, fpsi = np.arctan(NU * lam), 0.1 * lam, np.pi / 2 + 0.2 * lam
        alpha, beta, gamma = _limit_31(0.6 * lam, 0.6, fphi, ftheta, fpsi)
        lamdd = -(beta * lamd**2 + gamma) / alpha
        s, ds = s_and_gradient([lam, -2.0 + 0.3 * lam**2, fphi, ftheta, fpsi])
        zdd = 0.6 * lamd**2 + 0.6 * lam * lamdd
        g_y = M * (zdd - G) * np.r_[0.0, ds]
        k1, k2, k3, rho = (_arr(o).ravel() for o in f.transverse(lam, lamd, p))
        assert abs(beta) > 1e-3
        np.testing.assert_allclose(k1, -2 * lamd * beta / alpha, rtol=1e-12)
        np.testing.assert_allclose(k2, 2 * lamd * g_y / alpha, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(k3, 0, atol=1e-12)
        np.testing.assert_allclose(rho, [2 * lamd * M * s / alpha, 0, 0, 0], rtol=1e-12)
