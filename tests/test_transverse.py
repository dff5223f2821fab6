"""Transverse linearization (17)-(19) with the corrected (37), and the Gramian (42)-(43)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from orbitland_viz.constraints import functions, params
from orbitland_viz.transverse import (
    Orbit,
    TransverseSystem,
    _expm_small,
    controllability_gramian,
)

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


def test_the_designs_gramian_is_the_odes_to_the_digits_it_is_used_for():
    """design() takes the Gramian on pipeline.GRAMIAN_STEPS steps, fewer than the default:
    it decides controllability and is shown to 4 digits, so 1e-6 relative is plenty."""
    import orbitland_viz as ov
    from orbitland_viz import pipeline

    d = pipeline.design(ov.presets.get("paper-case1"), use_cache=False)
    Z_ref = _gramian_by_ode(d.system)
    np.testing.assert_allclose(d.gramian, Z_ref, rtol=1e-6, atol=1e-8 * np.abs(Z_ref).max())
    assert d.gramian_min_eig == pytest.approx(np.linalg.eigvalsh(Z_ref)[0], rel=1e-5)
    assert f"{d.gramian_min_eig:.4g}" == f"{np.linalg.eigvalsh(Z_ref)[0]:.4g}"


def test_gramian_detects_loss_of_controllability():
    """With A_λ → 0 the I-row of (17) loses its input: ρ and κ2 vanish, Z becomes singular."""
    sysm, _ = _system(amplitude=1e-9)
    _, zmin = controllability_gramian(sysm)
    assert zmin < 1e-12


@pytest.mark.parametrize("norm", [1e-3, 0.49, 0.98, 1.7, 3.9, 40.0])
def test_the_small_exponential_is_scipys_at_every_scale(norm):
    """_expm_small's Taylor series and squarings against scipy.linalg.expm, at norms just
    under a power of two (where the series runs at the largest scaled norm it allows)."""
    rng = np.random.default_rng(7)
    M = rng.standard_normal((5, 9, 9))
    M *= norm / np.max(np.abs(M).sum(axis=-1))    # the max-row-sum norm it scales by
    E = _expm_small(M)
    for Mk, Ek in zip(M, E, strict=True):
        ref = scipy.linalg.expm(Mk)
        np.testing.assert_allclose(Ek, ref, rtol=0, atol=3e-14 * np.abs(ref).max())


@pytest.mark.parametrize("norm", [0.49, 0.98, 1.45])
def test_the_small_exponential_of_a_matrix_whose_powers_do_not_shrink(norm):
    """norm · P, P a cyclic permutation: every power keeps the norm, so the series' last
    terms matter (a random matrix's powers shrink and would hide a term too few). The
    first term left out, 0.5¹³/13! ≈ 2e-14 at the largest scaled norm, is the bound."""
    M = norm * np.roll(np.eye(9), 1, axis=1)[None]
    ref = scipy.linalg.expm(M[0])
    np.testing.assert_allclose(_expm_small(M)[0], ref, rtol=0, atol=5e-14 * np.abs(ref).max())


class _Known:
    """A duck-typed system whose Gramian (42)-(43) is known in closed form:
    ζ̇ = [[0, 1], [0, 0]] ζ + [0, 1]ᵀ v (a double integrator) plus, with ``drive``, a
    second input [1, sin ωt] with A's first row left as it is."""

    def __init__(self, period: float, drive: bool) -> None:
        self.period, self.n_states, self.drive = period, 2, drive

    def A(self, t):
        out = np.zeros((np.size(t), 2, 2))
        out[:, 0, 1] = 1.0
        return out

    def V(self, t):
        t = np.atleast_1d(t)
        rows = [np.stack([np.zeros_like(t), np.ones_like(t)], axis=-1)]
        if self.drive:
            rows.append(np.stack([np.ones_like(t), np.sin(2 * np.pi * t / self.period)],
                                 axis=-1))
        return np.stack(rows, axis=1)


@pytest.mark.parametrize("drive", [False, True])
def test_the_gramian_of_a_double_integrator_is_its_closed_form(drive):
    """Y = X⁻¹ = [[1, −t], [0, 1]], so the input [0, 1] gives Z = ∫ [[t², −t], [−t, 1]] dt
    = [[T³/3, −T²/2], [−T²/2, T]] (Simpson is exact on it); the input [1, s], s = sin ωt,
    adds ∫ Y [1, s]ᵀ [1, s] Yᵀ dt, integrated by hand below."""
    T = 2.5
    Z, zmin = controllability_gramian(_Known(T, drive))
    ref = np.array([[T**3 / 3, -T**2 / 2], [-T**2 / 2, T]])
    if drive:
        w = 2 * np.pi / T
        # Y [1, s]ᵀ = [1 − t s, s]: ∫(1 − t s)² = T − 2∫ts + ∫t²s², ∫(1 − t s)s = −∫ts², ∫s²
        i_ts = -T / w                                  # ∫ t sin ωt over one period
        i_s2 = T / 2
        i_ts2 = T**2 / 4                               # ∫ t sin² ωt
        i_t2s2 = T**3 / 6 - T / (4 * w**2)             # ∫ t² sin² ωt
        ref = ref + np.array([[T - 2 * i_ts + i_t2s2, -i_ts2],
                              [-i_ts2, i_s2]])
    tol = 1e-7 if drive else 1e-12   # Simpson: exact on cubics, ~h⁴ on t² sin² ωt
    np.testing.assert_allclose(Z, ref, rtol=tol)
    assert zmin == pytest.approx(np.linalg.eigvalsh(ref)[0], rel=tol)


def test_an_odd_number_of_steps_is_refused():
    with pytest.raises(ValueError, match="even for Simpson"):
        controllability_gramian(_Known(1.0, False), n_steps=127)


def test_a_paper_system_has_no_lateral_coefficients():
    sysm, _ = _system()
    with pytest.raises(ValueError, match="no lateral states"):
        sysm.lateral_coefficients(np.array([0.0]))


def test_the_coefficients_are_computed_once_per_time_grid_and_the_newest_grids_are_kept():
    """The Riccati solver asks for A(t) and B(t) on the same times: one evaluation of the
    AD terms serves both, and the memo keeps the MEMO_SIZE newest grids."""
    sysm, _ = _system()
    calls = []
    fn = sysm._fn
    sysm._fn = lambda *a: calls.append(1) or fn(*a)
    t = np.linspace(0.0, 5.0, 11)
    sysm.A(t), sysm.V(t), sysm.B(t)
    assert len(calls) == 1
    size = TransverseSystem.MEMO_SIZE
    grids = [np.linspace(0.0, 5.0, 11 + k) for k in range(1, size + 3)]
    for g in grids:
        sysm.A(g)
    assert len(sysm._memo) == size
    assert list(sysm._memo) == [g.tobytes() for g in grids[-size:]]
    calls.clear()
    sysm.V(grids[-1])
    assert calls == []


@pytest.mark.parametrize("lateral", [False, True])
def test_prefetched_grids_cost_one_replay_and_are_what_each_grid_is_alone(lateral):
    """prefetch evaluates several time arrays in one replay; A and V at each of them are
    then, bit for bit, what a system that never prefetched computes for that array."""
    def make():
        nu = (2 * np.pi / 5.0) ** 2 / G
        return TransverseSystem(functions("roll"), params(1.25, nu),
                                Orbit(0.5, 5.0, np.pi / 4), lateral=lateral)
    grids = [np.linspace(0.0, 5.0, 17), np.zeros(1), np.arange(64) * (5.0 / 64),
             np.random.default_rng(3).uniform(0.0, 5.0, 97)]
    pre, alone = make(), make()
    calls = []
    fn = pre._fn
    pre._fn = lambda *a: calls.append(1) or fn(*a)
    pre.prefetch(*grids)
    assert len(calls) == 1
    for g in grids:
        assert np.array_equal(pre.A(g), alone.A(g))
        assert np.array_equal(pre.V(g), alone.V(g))
    assert len(calls) == 1


def test_the_orbits_position_alone_is_bit_for_bit_its_first_output():
    """Orbit.position serves the run's plate column without the rates; the fingerprints of
    every run hold that column's bytes, so it must be (34)'s λ* exactly."""
    rng = np.random.default_rng(11)
    for _ in range(40):
        orb = Orbit(rng.uniform(0.05, 2.0), rng.uniform(1.0, 12.0), rng.uniform(-7.0, 7.0))
        t = np.arange(5001) * rng.uniform(1e-3, 2e-2)
        assert orb.position(t).tobytes() == orb(t)[0].tobytes()
    lam = Orbit(0.5, 4.0, 0.3).position(np.array([0.0, 1.0, 2.5]))
    np.testing.assert_allclose(lam, 0.5 * np.sin(np.pi / 2 * np.array([0.0, 1.0, 2.5]) + 0.3),
                               rtol=0, atol=1e-15)
