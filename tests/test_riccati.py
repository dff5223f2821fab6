"""Periodic Riccati solver: exact solutions, ARE limit, the paper's problem, failures, API."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from orbitland_viz import riccati as rc
from orbitland_viz.riccati import RiccatiError, solve_periodic_riccati

# --------------------------------------------------------------------------------------------
# problems


def _const(M: np.ndarray):
    M = np.asarray(M, dtype=float)
    return lambda t: np.repeat(M[None], np.shape(t)[0], axis=0)


class Lyapunov:
    """A periodic problem with known solution, made from a constant one by x = P(t)^-1 z.

    With P smooth, periodic and invertible, A = Pdot P^-1 + P A0 P^-1, B = P B0,
    Q = P^-T Q0 P^-1 has the stabilizing periodic solution X = P^-T X_are P^-1 and the same
    closed-loop Floquet multipliers exp(eig(A0 - B0 R^-1 B0^T X_are) period).
    """

    def __init__(self, A0, B0, Q0, R, period, amplitude, seed, solvable=True):
        rng = np.random.default_rng(seed)
        self.n = n = A0.shape[0]
        self.A0, self.B0, self.Q0, self.R, self.period = A0, B0, Q0, R, period
        self.C = []
        for _ in range(3):
            M = rng.standard_normal((n, n))
            self.C.append(amplitude * M / np.linalg.norm(M, 2))   # ||P - I|| <= 3 amplitude
        self.w = 2.0 * math.pi / period
        if not solvable:
            return
        self.X_are = sla.solve_continuous_are(A0, B0, Q0, R)
        closed = A0 - B0 @ np.linalg.solve(R, B0.T) @ self.X_are
        self.mu = np.exp(np.linalg.eigvals(closed) * period)

    def P(self, t):
        t = np.asarray(t, dtype=float)[:, None, None]
        C1, C2, C3 = self.C
        w = self.w
        return np.eye(self.n) + C1 * np.sin(w * t) + C2 * np.cos(w * t) \
            + C3 * np.sin(2 * w * t + 0.3)

    def Pdot(self, t):
        t = np.asarray(t, dtype=float)[:, None, None]
        C1, C2, C3 = self.C
        w = self.w
        return w * (C1 * np.cos(w * t) - C2 * np.sin(w * t)) + 2 * w * C3 * np.cos(2 * w * t + 0.3)

    def A(self, t):
        p = self.P(t)
        pinv = np.linalg.inv(p)
        return self.Pdot(t) @ pinv + p @ self.A0 @ pinv

    def B(self, t):
        return self.P(t) @ self.B0

    def Q(self, t):
        pinv = np.linalg.inv(self.P(t))
        return pinv.transpose(0, 2, 1) @ self.Q0 @ pinv

    def X(self, t):
        pinv = np.linalg.inv(self.P(t))
        return pinv.transpose(0, 2, 1) @ self.X_are @ pinv

    def hamiltonian_multipliers(self):
        S = self.B0 @ np.linalg.solve(self.R, self.B0.T)
        H = np.block([[self.A0, -S], [-self.Q0, -self.A0.T]])
        return np.exp(np.linalg.eigvals(H) * self.period)


def small_problem() -> Lyapunov:
    A0 = np.array([[0.0, 1.0], [2.0, -1.0]])                       # unstable
    B0 = np.array([[0.0], [1.0]])
    return Lyapunov(A0, B0, np.diag([1.0, 0.1]), np.array([[0.5]]), 2 * math.pi, 0.3, seed=1)


def stiff_problem() -> Lyapunov:
    """Three coupled double integrators weighted like the paper (Q up to 2000, R = 0.1 I)."""
    A0 = np.zeros((6, 6))
    A0[:3, 3:] = np.eye(3)
    A0[3, 0], A0[4, 2], A0[5, 1] = 1.5, -0.7, 0.4
    B0 = np.zeros((6, 3))
    B0[3:, :] = np.eye(3)
    B0[3, 1] = 0.3
    Q0 = np.diag([2000.0, 600.0, 100.0, 1.0, 10.0, 10.0])
    return Lyapunov(A0, B0, Q0, 0.1 * np.eye(3), 5.0, 0.2, seed=2)


G_ACC, PERIOD = 9.81, 5.0
NU = (2 * math.pi / PERIOD) ** 2 / G_ACC
AMP, PHASE = 0.5, math.pi / 4
Q_PAPER = np.diag([10.0, 600.0, 100.0, 100.0, 2000.0, 1.0, 1.0, 10.0, 10.0])
R_PAPER = 0.1 * np.eye(4)


def paper_A(t):
    t = np.asarray(t, dtype=float)
    lam = AMP * np.sin(2 * math.pi * t / PERIOD + PHASE)
    lamdot = AMP * 2 * math.pi / PERIOD * np.cos(2 * math.pi * t / PERIOD + PHASE)
    A = np.zeros((t.shape[0], 9, 9))
    A[:, 0, 2] = -2 * G_ACC * lamdot * (1 + NU**2 * lam**2)      # kappa2^T, second entry
    A[:, 1:5, 5:9] = np.eye(4)
    return A


def paper_B(t):
    t = np.asarray(t, dtype=float)
    lam = AMP * np.sin(2 * math.pi * t / PERIOD + PHASE)
    lamdot = AMP * 2 * math.pi / PERIOD * np.cos(2 * math.pi * t / PERIOD + PHASE)
    B = np.zeros((t.shape[0], 9, 4))
    B[:, 0, 0] = 2 * NU * lamdot * lam                             # rho^T
    B[:, 5:9, :] = np.eye(4)
    return B


def _rel(X, Y):
    """max over t of ||X - Y||_F / max over t of ||Y||_F."""
    return float(np.linalg.norm(X - Y, axis=(-2, -1)).max()
                 / np.linalg.norm(Y, axis=(-2, -1)).max())


def _riccati_rhs_backward(A, B, Q, R):
    Rinv = np.linalg.inv(R)

    def f(t, x):
        X = x.reshape(Q.shape)
        a = A(np.array([t]))[0]
        b = B(np.array([t]))[0]
        return -(a.T @ X + X @ a + Q - X @ b @ Rinv @ b.T @ X).ravel()
    return f


@pytest.fixture(scope="module")
def paper_solution():
    return solve_periodic_riccati(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD)


@pytest.fixture(scope="module")
def paper_reference():
    """Tight DOP853 backward integration from X = 0 over 3 periods; the last one is kept."""
    f = _riccati_rhs_backward(paper_A, paper_B, Q_PAPER, R_PAPER)
    x = np.zeros(81)
    for _ in range(2):                       # closed-loop multipliers ~2e-6: 2 periods suffice
        x = solve_ivp(f, (PERIOD, 0.0), x, method="DOP853", rtol=1e-11, atol=1e-9).y[:, -1]
    last = solve_ivp(f, (PERIOD, 0.0), x, method="DOP853", rtol=1e-11, atol=1e-9,
                     dense_output=True)
    x0 = last.y[:, -1]
    assert np.linalg.norm(x0 - x) < 1e-9 * np.linalg.norm(x0)      # periodic already
    return lambda t: last.sol(np.asarray(t)).T.reshape(-1, 9, 9)


# --------------------------------------------------------------------------------------------
# 1. exact solutions from periodic Lyapunov transformations


@pytest.mark.parametrize("make", [small_problem, stiff_problem], ids=["n2", "n6-stiff"])
def test_exact_lyapunov_solution(make):
    p = make()
    sol = solve_periodic_riccati(p.A, p.B, p.Q, p.R, p.period)
    rng = np.random.default_rng(0)
    t = np.concatenate([rng.uniform(-2 * p.period, 3 * p.period, 400), sol.t_grid,
                        sol.t_grid[:-1] + 0.5 * (sol.t_grid[1] - sol.t_grid[0])])
    err = _rel(sol(t), p.X(t))
    assert err < 1e-7, err
    assert sol.converged_rtol <= 1e-8
    assert err <= sol.converged_rtol                   # the estimate is not optimistic
    # Floquet multipliers are invariant under the Lyapunov transformation.
    mu = np.sort(np.abs(sol.multipliers))[::-1]
    mu_exact = np.sort(np.abs(p.mu))[::-1]
    assert np.allclose(mu, mu_exact, rtol=1e-6, atol=1e-14)
    assert abs(mu[0] - mu_exact[0]) < 1e-8 * mu_exact[0]
    assert np.all(np.abs(sol.multipliers) < 1)
    assert sol.residual < 1e-7
    assert sol.periodicity < 1e-10


def test_stiff_problem_is_really_stiff():
    # A single-shot monodromy of this Hamiltonian would have condition ~1e40: hopeless in
    # double precision, which is what the scattering formulation avoids.
    mu = np.abs(stiff_problem().hamiltonian_multipliers())
    assert mu.max() / mu.min() > 1e35


# --------------------------------------------------------------------------------------------
# 2. constant coefficients reproduce the algebraic Riccati equation


def test_constant_coefficients_match_care():
    rng = np.random.default_rng(3)
    n, m = 5, 2
    A0 = rng.standard_normal((n, n))
    B0 = rng.standard_normal((n, m))
    C = rng.standard_normal((n, n))
    Q0 = C.T @ C + 0.1 * np.eye(n)
    R = np.array([[2.0, 0.3], [0.3, 0.5]])
    sol = solve_periodic_riccati(_const(A0), _const(B0), Q0, R, 1.7)
    X_are = sla.solve_continuous_are(A0, B0, Q0, R)
    t = rng.uniform(-3, 3, 50)
    assert _rel(sol(t), np.repeat(X_are[None], t.size, axis=0)) < 1e-10
    closed = A0 - B0 @ np.linalg.solve(R, B0.T) @ X_are
    mu = np.sort(np.abs(np.exp(np.linalg.eigvals(closed) * 1.7)))
    assert np.allclose(np.sort(np.abs(sol.multipliers)), mu, rtol=1e-8, atol=1e-14)


# --------------------------------------------------------------------------------------------
# 3. the paper's problem


def test_paper_problem_matches_backward_integration(paper_solution, paper_reference):
    sol = paper_solution
    t = np.concatenate([np.random.default_rng(4).uniform(0, PERIOD, 300), sol.t_grid])
    err = _rel(sol(t), paper_reference(t))
    assert err < 1e-7, err
    assert sol.converged_rtol <= 1e-8
    assert sol.residual < 1e-8
    assert sol.periodicity < 1e-12
    assert sol.multipliers.shape == (9,)
    assert np.all(np.abs(sol.multipliers) < 1e-5)       # strongly stabilizing
    assert sol.n_intervals == sol.t_grid.size - 1


def test_paper_problem_rtol_is_honoured(paper_reference):
    for rtol in (1e-4, 1e-6):
        sol = solve_periodic_riccati(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD, rtol=rtol)
        t = np.linspace(0, PERIOD, 777)
        err = _rel(sol(t), paper_reference(t))
        assert sol.converged_rtol <= rtol
        assert err <= rtol, (rtol, err)
        assert err <= sol.converged_rtol, (err, sol.converged_rtol)


def test_qz_and_sda_agree(paper_solution):
    qz = solve_periodic_riccati(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD, method="qz")
    assert qz.method == "qz" and paper_solution.method == "sda"
    assert _rel(qz.X_grid, paper_solution.X_grid) < 1e-12
    assert np.allclose(np.sort(np.abs(qz.multipliers)),
                       np.sort(np.abs(paper_solution.multipliers)), rtol=1e-8, atol=1e-15)


def test_numpy_kernels_match_numba():
    # The batched-numpy step maps (the default) and the numba loops (opt-in) must agree.
    K, h = 16, PERIOD / 16
    t = (np.arange(K)[None, :] * h + h * rc._GAUSS3[:, None]).ravel()
    prob = rc._Problem(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD)
    a, _, s, q = prob.evaluate(t)
    d = rc._balancing(a, s, q)
    args = [np.ascontiguousarray(x).reshape(3, K, 9, 9) for x in (a, s, q)] + [d, h, 0.4]
    ref = rc._step_maps_numpy(*args)
    got = rc._step_maps_jit(*args[:4], rc._magnus_weights(h), rc._TAYLOR, 0.4)
    for x, y in zip(got[:3], ref[:3], strict=True):
        assert np.abs(x - y).max() <= 1e-11 * np.abs(y).max()


def test_numpy_periodic_kernels_match_numba():
    # Star-product composition, doubling and backward sweep: numba loops vs numpy reference.
    K, h = 16, PERIOD / 16
    t = (np.arange(K)[None, :] * h + h * rc._GAUSS3[:, None]).ravel()
    prob = rc._Problem(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD)
    a, _, s, q = prob.evaluate(t)
    d = rc._balancing(a, s, q)
    F, G, H, _ = rc._step_maps(*[np.ascontiguousarray(x).reshape(3, K, 9, 9) for x in (a, s, q)],
                               d, h, 0.4)
    (Fp, Gp, Hp), finite, X0, converged, X = rc._periodic_kernel(F, G, H, np.zeros((9, 9)), 0,
                                                                 1e-13, 64)
    Fr, Gr, Hr, finite_r = rc._compose_period_np(F, G, H)
    X0r, _, converged_r = rc._doubling_np(Fr, Gr, Hr, 1e-13, 64)
    Xr = rc._sweep_backward_np(F, G, H, X0r)
    assert finite and finite_r and converged and converged_r
    for x, y in ((Fp, Fr), (Gp, Gr), (Hp, Hr), (X0, X0r), (X, Xr)):
        assert np.abs(x - y).max() <= 1e-11 * np.abs(y).max()
    rhs, n1, n2 = rc._riccati_terms_jit(a, s, q,
                                        np.ascontiguousarray(X[:1].repeat(3 * K, axis=0)))
    rhs_r, n1_r, n2_r = rc._riccati_terms_np(a, s, q, X[:1].repeat(3 * K, axis=0))
    assert np.allclose(rhs, rhs_r, rtol=1e-12, atol=1e-9) and np.allclose(n1, n1_r)
    assert np.allclose(n2, n2_r)
    bl = np.ascontiguousarray(rc._Problem(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD)
                              .evaluate(t)[1][:, :, :4])
    assert np.allclose(rc._bsbt_jit(bl), rc._bsbt_np(bl), rtol=1e-14, atol=0)


def test_compiled_solver_matches_numpy(monkeypatch, paper_solution):
    # ORBITLAND_RICCATI_JIT=1 swaps every kernel for its numba twin: the same answer.
    assert not rc._USE_JIT, "the numpy kernels are the default (first start, see riccati)"
    monkeypatch.setattr(rc, "_USE_JIT", True)
    monkeypatch.setattr(rc, "_riccati_terms", rc._riccati_terms_jit)
    monkeypatch.setattr(rc, "_bsbt", rc._bsbt_jit)
    jit = solve_periodic_riccati(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD)
    assert jit.grid_size == paper_solution.grid_size
    assert _rel(jit.X_grid, paper_solution.X_grid) < 1e-12
    assert abs(jit.residual - paper_solution.residual) <= 1e-6 * paper_solution.residual


def test_fixed_steps(paper_solution):
    sol = solve_periodic_riccati(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD, n_steps=48)
    assert sol.n_intervals == 48 and sol.grid_size == 49
    assert math.isnan(sol.converged_rtol)
    t = np.linspace(0, PERIOD, 101)
    assert _rel(sol(t), paper_solution(t)) < 1e-5
    est = solve_periodic_riccati(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD, n_steps=48,
                                 estimate_error=True)
    assert 0 < est.converged_rtol < 1e-4
    assert _rel(est(t), paper_solution(t)) <= est.converged_rtol


# --------------------------------------------------------------------------------------------
# 4. no stabilizing solution, bad input


def test_unstabilizable_raises():
    A0 = np.diag([1.0, -1.0])                  # the unstable mode is out of B's reach
    B0 = np.array([[0.0], [1.0]])
    with pytest.raises(RiccatiError, match="not stabilizable"):
        solve_periodic_riccati(_const(A0), _const(B0), np.eye(2), np.eye(1), 2.0)
    # The same, disguised by a periodic change of coordinates.
    p = Lyapunov(np.diag([0.5, -1.0, -2.0]), np.array([[0.0], [1.0], [1.0]]), np.eye(3),
                 np.eye(1), 3.0, 0.2, seed=5, solvable=False)
    with pytest.raises(RiccatiError, match="not stabilizable"):
        solve_periodic_riccati(p.A, p.B, p.Q, p.R, p.period, method="qz")
    with pytest.raises(RiccatiError, match="not stabilizable"):
        solve_periodic_riccati(p.A, p.B, p.Q, p.R, p.period)


def test_mode_on_unit_circle_raises():
    # An undamped oscillator that B cannot reach: its multipliers stay on the unit circle.
    A0 = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B0 = np.array([[0.0], [0.0], [1.0]])
    with pytest.raises(RiccatiError, match="unit circle"):
        solve_periodic_riccati(_const(A0), _const(B0), np.eye(3), np.eye(1), 2.0)
    # An integrator that neither B nor Q sees.
    with pytest.raises(RiccatiError, match="unit circle"):
        solve_periodic_riccati(_const(np.diag([0.0, -1.0])), _const(np.array([[0.0], [1.0]])),
                               np.diag([0.0, 1.0]), np.eye(1), 2.0)


def test_unobserved_unstable_mode_still_solved():
    # Q does not see the unstable mode, but B reaches it: the stabilizing solution exists
    # (X11 = 2), although the zero-terminal-cost limit (what doubling finds) is X11 = 0.
    sol = solve_periodic_riccati(_const(np.diag([1.0, -1.0])), _const(np.eye(2)),
                                 np.diag([0.0, 1.0]), np.eye(2), 2.0)
    assert abs(sol.X_grid[0, 0, 0] - 2.0) < 1e-10
    assert abs(sol.X_grid[0, 1, 1] - (math.sqrt(2) - 1)) < 1e-10
    assert np.all(np.abs(sol.multipliers) < 1)


@pytest.mark.parametrize(("kwargs", "word"), [
    ({"A": lambda t: np.zeros((len(t), 3, 2))}, "A"),
    ({"A": lambda t: np.zeros((3, 3))}, "A"),
    ({"A": lambda t: np.full((len(t), 3, 3), np.nan)}, "A"),
    ({"B": lambda t: np.zeros((len(t), 3, 2))}, "B"),
    ({"B": lambda t: np.zeros((len(t), 2, 1))}, "B"),
    ({"B": lambda t: np.where(t[:, None, None] > 0.5, np.inf, 1.0) * np.ones((1, 3, 1))},
     "B"),
    ({"Q": np.eye(2)}, "Q"),
    ({"Q": np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])}, "Q"),
    ({"Q": lambda t: np.zeros((len(t), 2, 2))}, "Q"),
    ({"R": np.array([[-1.0]])}, "R"),
    ({"R": np.eye(2)[:1]}, "R"),
    ({"R": np.array([[np.nan]])}, "R"),
    ({"period": -1.0}, "period"),
    ({"period": float("inf")}, "period"),
    ({"A": np.eye(3)}, "A"),
])
def test_bad_input_names_the_argument(kwargs, word):
    args = {"A": _const(-np.eye(3)), "B": _const(np.ones((3, 1))), "Q": np.eye(3),
            "R": np.eye(1), "period": 1.0}
    args.update(kwargs)
    with pytest.raises(RiccatiError, match=rf"\b{word}\b"):
        solve_periodic_riccati(args["A"], args["B"], args["Q"], args["R"], args["period"])


def test_bad_options():
    for kw in ({"rtol": 0.0}, {"rtol": float("nan")}, {"n_steps": 2}, {"n_steps": 3.5},
               {"method": "newton"}, {"max_refinements": 0}):
        with pytest.raises(RiccatiError):
            solve_periodic_riccati(_const(-np.eye(2)), _const(np.eye(2)), np.eye(2), np.eye(2),
                                   1.0, **kw)


# --------------------------------------------------------------------------------------------
# 5. the solution object


def test_solution_object(paper_solution):
    sol = paper_solution
    t = np.random.default_rng(6).uniform(-7, 12, 64)
    X = sol(t)
    assert X.shape == (64, 9, 9)
    assert np.abs(X - X.transpose(0, 2, 1)).max() == 0.0
    assert np.abs(sol(t + PERIOD) - X).max() <= 1e-12 * np.abs(X).max()
    assert np.abs(sol(t - 3 * PERIOD) - X).max() <= 1e-12 * np.abs(X).max()
    assert np.allclose(sol(sol.t_grid), sol.X_grid, rtol=0, atol=1e-12 * np.abs(X).max())
    assert np.array_equal(sol.X_grid[0], sol.X_grid[-1])
    assert sol.t_grid[0] == 0.0 and sol.t_grid[-1] == PERIOD
    assert sol(1.25).shape == (9, 9)
    assert np.allclose(sol(1.25), sol(np.array([1.25]))[0])
    gain = sol.gain(t)
    assert gain.shape == (64, 4, 9)
    expected = np.linalg.solve(R_PAPER, paper_B(np.mod(t, PERIOD)).transpose(0, 2, 1) @ X)
    assert np.abs(gain - expected).max() <= 1e-12 * np.abs(expected).max()
    # The interpolant's derivative satisfies the Riccati equation between the nodes too.
    tm = np.linspace(0.01, PERIOD, 200)
    Xm, Xd = sol(tm), sol.derivative(tm)
    a, b = paper_A(tm), paper_B(tm)
    S = b @ np.linalg.solve(R_PAPER, b.transpose(0, 2, 1))
    res = Xd + a.transpose(0, 2, 1) @ Xm + Xm @ a + Q_PAPER - Xm @ S @ Xm
    assert np.linalg.norm(res, axis=(1, 2)).max() < 1e-5 * np.linalg.norm(Q_PAPER)
    assert sol.elapsed > 0
    assert "PeriodicRiccatiSolution" in repr(sol)


def test_time_varying_q_callable():
    p = small_problem()
    sol = solve_periodic_riccati(p.A, p.B, p.Q, p.R, p.period, rtol=1e-6)
    t = np.linspace(0, p.period, 50)
    assert _rel(sol(t), p.X(t)) < 1e-6


def test_inverse_of_a_stack_marks_bad_steps_with_nan():
    # The numpy step maps must not raise on one singular or overflowed step: the solver
    # looks at alpha first and refines the grid (the compiled LU gives nan the same way).
    good = np.array([[2.0, 1.0], [1.0, 3.0]])
    stack = np.stack([good, np.zeros((2, 2)), np.full((2, 2), np.inf), 2 * good])
    inv = rc._inv_or_nan(stack)
    assert np.allclose(inv[0] @ good, np.eye(2)) and np.allclose(inv[3] @ (2 * good), np.eye(2))
    assert np.isnan(inv[1]).all() and np.isnan(inv[2]).all()


def test_numpy_step_maps_give_up_on_steps_that_cannot_be_finite():
    # Γ⁻¹ overflowed (inf in S), or an exponent beyond 2^64 θ: nan maps at once, instead of
    # BLAS on inf/nan or hundreds of squarings at every level of the grid refinement.
    K, h = 8, PERIOD / 8
    t = (np.arange(K)[None, :] * h + h * rc._GAUSS3[:, None]).ravel()
    a, _, s, q = rc._Problem(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD).evaluate(t)
    d = rc._balancing(a, s, q)
    a3, s3, q3 = (np.ascontiguousarray(x).reshape(3, K, 9, 9) for x in (a, s, q))
    ok = rc._step_maps_numpy(a3, s3, q3, d, h, 0.4)
    assert all(np.isfinite(m).all() for m in ok[:3]) and 0 < ok[3] < 10
    s_inf = s3.copy()
    s_inf[1, 2, 0, 0] = np.inf
    *maps, alpha = rc._step_maps_numpy(a3, s_inf, q3, d, h, 0.4)
    assert alpha == np.inf and all(np.isnan(m).all() for m in maps)
    *maps, alpha = rc._step_maps_numpy(a3, s3, 1e20 * q3, d, h, 0.4)
    assert np.isfinite(alpha) and alpha > 0.4 * 2.0**64 and all(np.isnan(m).all() for m in maps)
    with pytest.raises(RiccatiError, match="not finite"), np.errstate(over="ignore"):
        solve_periodic_riccati(paper_A, paper_B, Q_PAPER, 5e-324 * np.eye(4), PERIOD)


@pytest.mark.parametrize("Ks", [(32, 64), (16, 32, 64), (20, 40)])
def test_grids_solved_in_one_batch_are_each_what_they_are_alone(Ks):
    # _solve_levels shares the array operations and the star products between grids of
    # other sizes (other block lengths L, other block counts B, other scalings): each
    # grid's solution must be bit for bit its own.
    prob = rc._Problem(paper_A, paper_B, Q_PAPER, R_PAPER, PERIOD)
    opts = rc._Options("sda", 1e-6, 1e-6)
    together, d, alpha = rc._solve_levels(prob, Ks, None, opts)
    for K, lv in zip(Ks, together, strict=True):
        alone, _, _ = rc._solve_level(prob, K, d, opts)
        assert lv.K == alone.K == K
        for name in ("X", "Xdot", "multipliers", "t"):
            np.testing.assert_array_equal(getattr(lv, name), getattr(alone, name))
        assert lv.periodicity == alone.periodicity and lv.method == alone.method
    assert alpha == rc._solve_level(prob, Ks[0], d, opts)[2]
