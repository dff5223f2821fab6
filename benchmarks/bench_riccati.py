"""Benchmark of the periodic Riccati solver on the paper's problem (n=9, m=4).

Run: ``.venv/bin/python benchmarks/bench_riccati.py [--repeats N] [--check]``.

Prints the median (and 10th percentile, and median CPU) solve time at rtol=1e-6 and 1e-8, the
relative accuracy of X against a refined solve (rtol=1e-11), and, measured in the same run
*at the same accuracy as each solve*, the median time of the best plain
``scipy.integrate.solve_ivp`` baseline: backward integration of the Riccati ODE (21), one
period at a time from X = 0, with a lean right-hand side
(:func:`orbitland_viz.bench.paper_riccati_rhs`: nothing rebuilt, no linear solve per call),
the loosest tolerance that reaches the solver's error and the fastest of DOP853, RK45 and
LSODA (:func:`orbitland_viz.bench.matched_baseline`). Target: the solver at least
``TARGET_RATIO`` times faster than that baseline at both tolerances; ``--check`` exits 1
when it is missed.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from orbitland_viz.bench import matched_baseline, paper_riccati_rhs
from orbitland_viz.riccati import solve_periodic_riccati

G_ACC, PERIOD = 9.81, 5.0
NU = (2 * math.pi / PERIOD) ** 2 / G_ACC
AMP, PHASE = 0.5, math.pi / 4
Q = np.diag([10.0, 600.0, 100.0, 100.0, 2000.0, 1.0, 1.0, 10.0, 10.0])
R = 0.1 * np.eye(4)
TARGET_RATIO = 5.0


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


def _times(fn, repeats: int) -> tuple[np.ndarray, np.ndarray]:
    """Wall-clock and CPU milliseconds per call (CPU time is less sensitive to other load)."""
    wall = np.empty(repeats)
    cpu = np.empty(repeats)
    for i in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall[i], cpu[i] = time.perf_counter() - t0, time.process_time() - c0
    return wall * 1e3, cpu * 1e3


def _rhs(t: float, x: np.ndarray) -> np.ndarray:
    """dX/dt of (21) for solve_ivp, X flattened."""
    X = x.reshape(9, 9)
    a = A(np.array([t]))[0]
    b = B(np.array([t]))[0]
    return -(a.T @ X + X @ a + Q - X @ b @ np.linalg.solve(R, b.T) @ X).ravel()


def tight_reference():
    """DOP853 at rtol 1e-11 backward over 3 periods from X = 0; dense output of the last."""
    x = np.zeros(81)
    for _ in range(2):
        x = solve_ivp(_rhs, (PERIOD, 0.0), x, method="DOP853", rtol=1e-11, atol=1e-9).y[:, -1]
    last = solve_ivp(_rhs, (PERIOD, 0.0), x, method="DOP853", rtol=1e-11, atol=1e-9,
                     dense_output=True)
    return lambda t: last.sol(t).T.reshape(-1, 9, 9)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300, help="solver repeats per rtol")
    parser.add_argument("--baseline-repeats", type=int, default=3)
    parser.add_argument("--check", action="store_true",
                        help=f"exit 1 unless the solver beats the baseline {TARGET_RATIO:g}x")
    args = parser.parse_args()

    solve_periodic_riccati(A, B, Q, R, PERIOD)          # load the compiled kernels
    ref = solve_periodic_riccati(A, B, Q, R, PERIOD, rtol=1e-11)
    t_check = np.random.default_rng(0).uniform(0, PERIOD, 2000)
    X_ref = ref(t_check)
    scale = np.linalg.norm(X_ref, axis=(1, 2)).max()
    X_ivp = tight_reference()(t_check)
    print(f"reference: rtol=1e-11 solve, {ref.n_intervals} steps, estimated accuracy "
          f"{ref.converged_rtol:.1e}; it differs from a DOP853 rtol=1e-11 backward integration "
          f"by {np.linalg.norm(X_ref - X_ivp, axis=(1, 2)).max() / scale:.1e}")

    lean = paper_riccati_rhs(Q, 1 / np.diag(R), AMP, PERIOD, PHASE, NU)
    x = np.random.default_rng(1).normal(size=(9, 9))
    x = (x + x.T).ravel()                              # X is symmetric
    assert np.allclose(lean(1.3, x), _rhs(1.3, x), rtol=1e-12, atol=1e-12)
    missed = False
    for rtol in (1e-6, 1e-8):
        sol = solve_periodic_riccati(A, B, Q, R, PERIOD, rtol=rtol)
        err = np.linalg.norm(sol(t_check) - X_ref, axis=(1, 2)).max() / scale
        ms, cpu = _times(lambda rtol=rtol: solve_periodic_riccati(A, B, Q, R, PERIOD, rtol=rtol),
                         args.repeats)
        med = float(np.median(ms))
        print(f"solver rtol={rtol:.0e}: median {med:.2f} ms, p10 "
              f"{np.percentile(ms, 10):.2f} ms, median CPU {np.median(cpu):.2f} ms "
              f"({args.repeats} runs); {sol.n_intervals} steps; "
              f"error vs reference {err:.1e} (estimated {sol.converged_rtol:.1e}); residual "
              f"{sol.residual:.1e}; periodicity {sol.periodicity:.1e}; "
              f"max|mu| {np.abs(sol.multipliers).max():.3e}")
        base = matched_baseline(lean, PERIOD, 9, err, ref, repeats=args.baseline_repeats)
        ratio = base["ms"] / med
        missed |= ratio < TARGET_RATIO
        print(f"  baseline at the same accuracy: solve_ivp {base['method']} rtol "
              f"{base['rtol']:g}, {base['periods']} periods backward from X=0, error "
              f"{base['error']:.1e}: median {base['ms']:.1f} ms ({args.baseline_repeats} runs)")
        print(f"  speed-up baseline / solver: {ratio:.1f}x (target >= {TARGET_RATIO:g}x"
              f"{'' if ratio >= TARGET_RATIO else ', MISSED'})")
    return 1 if (args.check and missed) else 0


if __name__ == "__main__":
    raise SystemExit(main())
