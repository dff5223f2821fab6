"""Benchmarks of the design and run stages, with baselines measured in the same process.

Speed targets live here, not in timed unit tests: the machine is noisy, so the figures
are medians, and each comes with the ratio against a simple baseline run alongside.

- ``design()`` with the cache bypassed (target ≤ 10 ms median), R(t)'s relative accuracy
  against a refined solve (target ≤ 1e-6), and the ratio against a plain
  ``scipy.integrate.solve_ivp`` backward integration of (21) until periodic (target ≥ 5x);
- ``simulate`` of the 60 s, 1 kHz paper task (target ≤ 20 ms median) and ``run()`` from a
  cold design (target ≤ 40 ms), against the per-step Python loop of
  :func:`orbitland_viz.simulate.simulate_reference` over the same model.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from . import pipeline, presets
from .riccati import solve_periodic_riccati
from .simulate import simulate, simulate_reference


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def backward_integration_baseline(design, tol: float = 1e-6, max_periods: int = 50
                                  ) -> np.ndarray:
    """R(0) by integrating (21) backward over whole periods until R(0) stops changing."""
    sysm = design.system
    Theta = design.theta
    gamma_inv = design.gamma_inv
    T = sysm.period
    n = Theta.shape[0]

    def rhs(t: float, r: np.ndarray) -> np.ndarray:
        R = r.reshape(n, n)
        A = sysm.A(np.array([t]))[0]
        V = sysm.V(np.array([t]))[0]
        VR = V @ R
        return -(A.T @ R + R @ A + Theta - VR.T @ (gamma_inv[:, None] * VR)).ravel()

    R = np.zeros(n * n)
    for _ in range(max_periods):
        sol = solve_ivp(rhs, (T, 0.0), R, method="DOP853", rtol=1e-8, atol=1e-8)
        R_new = sol.y[:, -1]
        done = np.linalg.norm(R_new - R) <= tol * np.linalg.norm(R_new)
        R = R_new
        if done:
            break
    return R.reshape(n, n)


def riccati_accuracy(design) -> float:
    """max over t of ‖R(t) − R_ref(t)‖ / ‖R_ref(t)‖ against a refined (rtol 1e-11) solve."""
    sysm = design.system
    ref = solve_periodic_riccati(sysm.A, sysm.B, design.theta, np.diag(1 / design.gamma_inv),
                                 sysm.period, rtol=1e-11)
    t = np.linspace(0, sysm.period, 401)
    R, Rr = design.riccati(t), ref(t)
    return float(np.max(np.linalg.norm(R - Rr, axis=(1, 2)) / np.linalg.norm(Rr, axis=(1, 2))))


def bench_design(repeats: int = 20) -> dict:
    s = presets.get("paper-case1")
    d = pipeline.design(s)
    med = _median_ms(lambda: pipeline.design(s, use_cache=False), repeats)
    acc = riccati_accuracy(d)
    base = _median_ms(lambda: backward_integration_baseline(d), 3)
    return {"design_ms": med, "riccati_rel_accuracy": acc, "baseline_ms": base,
            "ratio": base / med}


def bench_run(repeats: int = 20) -> dict:
    s = presets.get("paper-case1")
    d = pipeline.design(s)
    simulate(s, d)                                     # compile once, outside the timing
    sim = _median_ms(lambda: simulate(s, d), repeats)

    def cold_run() -> None:
        pipeline.clear_cache()
        pipeline.run(s)

    cold = _median_ms(cold_run, max(5, repeats // 2))
    warm = _median_ms(lambda: pipeline.run(s), repeats)
    short = s.replace(task=dataclasses.replace(s.task, duration=2.0))
    t0 = time.perf_counter()
    simulate_reference(short, d)
    per_step = (time.perf_counter() - t0) / short.n_steps
    loop_ms = 1e3 * per_step * s.n_steps
    return {"simulate_ms": sim, "run_cold_ms": cold, "run_warm_ms": warm,
            "python_loop_ms_extrapolated": loop_ms, "ratio": loop_ms / sim,
            "steps": s.n_steps}


def main(repeats: int = 20) -> int:
    d = bench_design(repeats)
    print("design stage, paper case 1 (cache bypassed)")
    print(f"  design() median          {d['design_ms']:8.2f} ms   (target <= 10 ms)")
    print(f"  R(t) rel. accuracy       {d['riccati_rel_accuracy']:8.1e}      (target <= 1e-6)")
    print(f"  solve_ivp baseline       {d['baseline_ms']:8.1f} ms")
    print(f"  ratio baseline/design    {d['ratio']:8.1f} x    (target >= 5x)")
    r = bench_run(repeats)
    print(f"run stage, paper case 1 ({r['steps']} control steps at 1 kHz)")
    print(f"  simulate median          {r['simulate_ms']:8.2f} ms   (target <= 20 ms)")
    print(f"  run() cold design        {r['run_cold_ms']:8.2f} ms   (target <= 40 ms)")
    print(f"  run() cached design      {r['run_warm_ms']:8.2f} ms")
    print(f"  per-step Python loop     {r['python_loop_ms_extrapolated']:8.0f} ms "
          f"(measured on 2 s, scaled)")
    print(f"  ratio loop/compiled      {r['ratio']:8.0f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
