"""Benchmark of the periodic Riccati solver on the paper's problem (n=9, m=4).

Run: ``.venv/bin/python benchmarks/bench_riccati.py [--repeats N]``.

Prints the median (and 10th percentile) solve time at rtol=1e-6 and 1e-8, the relative
accuracy of X against a refined solve (rtol=1e-11), and, measured in the same run, the
median time of a plain ``scipy.integrate.solve_ivp`` baseline: backward integration of the
Riccati ODE (21), one period at a time from X = 0, until two successive X(0) agree to 1e-6.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from orbitland_viz.riccati import solve_periodic_riccati

G_ACC, PERIOD = 9.81, 5.0
NU = (2 * math.pi / PERIOD) ** 2 / G_ACC
AMP, PHASE = 0.5, math.pi / 4
Q = np.diag([10.0, 600.0, 100.0, 100.0, 2000.0, 1.0, 1.0, 10.0, 10.0])
R = 0.1 * np.eye(4)


def _lam(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w = 2 * math.pi / PERIOD
    return AMP * np.sin(w * t + PHASE), AMP * w * np.cos(w * t + PHASE)


def A(t: np.ndarray) -> np.ndarray:
    """A(t) of the paper's transverse linearization: zeta = [I, y, ydot]."""
    t = np.asarray(t, dtype=float)
    lam, lamdot = _lam(t)
    out = np.zeros((t.shape[0], 9, 9))
    out[:, 0, 2] = -2 * G_ACC * lamdot * (1 + NU**2 * lam**2)
    out[:, 1:5, 5:9] = np.eye(4)
    return out


def B(t: np.ndarray) -> np.ndarray:
    """B(t) = V(t)^T with V = [rho, O_4, I_4]."""
    t = np.asarray(t, dtype=float)
    lam, lamdot = _lam(t)
    out = np.zeros((t.shape[0], 9, 4))
    out[:, 0, 0] = 2 * NU * lamdot * lam
    out[:, 5:9, :] = np.eye(4)
    return out


def _times(fn, repeats: int) -> np.ndarray:
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out * 1e3


def baseline(tol: float = 1e-6) -> tuple[np.ndarray, int]:
    """Plain solve_ivp: integrate (21) backward over one period at a time from X(T) = 0."""
    Rinv = np.linalg.inv(R)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        X = x.reshape(9, 9)
        a = A(np.array([t]))[0]
        b = B(np.array([t]))[0]
        return -(a.T @ X + X @ a + Q - X @ b @ Rinv @ b.T @ X).ravel()

    x = np.zeros(81)
    periods = 0
    while periods < 50:
        new = solve_ivp(rhs, (PERIOD, 0.0), x, method="DOP853", rtol=1e-8, atol=1e-8).y[:, -1]
        periods += 1
        done = np.linalg.norm(new - x) <= tol * np.linalg.norm(new)
        x = new
        if done:
            break
    return x.reshape(9, 9), periods


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300, help="solver repeats per rtol")
    parser.add_argument("--baseline-repeats", type=int, default=3)
    args = parser.parse_args()

    solve_periodic_riccati(A, B, Q, R, PERIOD)          # load the compiled kernels
    ref = solve_periodic_riccati(A, B, Q, R, PERIOD, rtol=1e-11)
    t_check = np.random.default_rng(0).uniform(0, PERIOD, 2000)
    X_ref = ref(t_check)
    scale = np.linalg.norm(X_ref, axis=(1, 2)).max()
    print(f"reference: rtol=1e-11 solve, {ref.n_intervals} steps, "
          f"estimated accuracy {ref.converged_rtol:.1e}")

    medians = {}
    for rtol in (1e-6, 1e-8):
        sol = solve_periodic_riccati(A, B, Q, R, PERIOD, rtol=rtol)
        err = np.linalg.norm(sol(t_check) - X_ref, axis=(1, 2)).max() / scale
        ms = _times(lambda rtol=rtol: solve_periodic_riccati(A, B, Q, R, PERIOD, rtol=rtol),
                    args.repeats)
        medians[rtol] = float(np.median(ms))
        print(f"solver rtol={rtol:.0e}: median {np.median(ms):.2f} ms, p10 "
              f"{np.percentile(ms, 10):.2f} ms ({args.repeats} runs); {sol.n_intervals} steps; "
              f"error vs reference {err:.1e} (estimated {sol.converged_rtol:.1e}); residual "
              f"{sol.residual:.1e}; periodicity {sol.periodicity:.1e}; "
              f"max|mu| {np.abs(sol.multipliers).max():.3e}")

    ms = _times(baseline, args.baseline_repeats)
    X0, periods = baseline()
    err0 = np.linalg.norm(X0 - ref.X_grid[0]) / np.linalg.norm(ref.X_grid[0])
    base = float(np.median(ms))
    print(f"baseline solve_ivp (DOP853, rtol 1e-8, {periods} periods backward from X=0): "
          f"median {base:.1f} ms ({args.baseline_repeats} runs); X(0) error {err0:.1e}")
    for rtol, med in medians.items():
        print(f"speed-up baseline / solver(rtol={rtol:.0e}): {base / med:.0f}x")


if __name__ == "__main__":
    main()
