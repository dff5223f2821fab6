"""Benchmarks of the design and run stages, with baselines measured in the same process.

Speed targets live here, not in timed unit tests: the machine is noisy, so the figures
are medians, and each comes with the ratio against a simple baseline run alongside.

- ``design()`` with the cache bypassed (target ≤ 10 ms median) and its Riccati solve alone,
  R(t)'s relative accuracy against a refined solve (target ≤ 1e-6), and the ratio against
  the best plain ``scipy.integrate.solve_ivp`` backward integration of (21) *at the same
  accuracy* (target ≥ 5x): a lean right-hand side (the constant parts of A and
  B Γ⁻¹ Bᵀ built once, per call only κ2(t), ρ(t) and four 9×9 products), the loosest
  tolerance of a ladder that reaches the design's measured accuracy, the fastest of
  DOP853, RK45 and LSODA;
- ``simulate`` of the 60 s, 1 kHz paper task (target ≤ 20 ms median) and ``run()`` from a
  cold design cache (target ≤ 40 ms), against the per-step Python loop of
  :func:`orbitland_viz.simulate.simulate_reference` over the same model;
- a really cold ``run()``: a fresh process that imports the package and runs paper case 1,
  with numba's on-disk cache as it is and (not with ``quick``) with an empty one.

``main(check=True)`` (``orbitland bench --check``) returns 1 when a target is missed.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from . import pipeline, presets
from .riccati import solve_periodic_riccati
from .scenario import G
from .simulate import simulate, simulate_reference

TARGETS = {
    "design_ms": 10.0,              # at most
    "riccati_rel_accuracy": 1e-6,   # at most
    "baseline_ratio": 5.0,          # at least: matched-accuracy baseline / Riccati solve
    "simulate_ms": 20.0,            # at most
    "run_cold_ms": 40.0,            # at most
}
#: Tolerances tried for the baseline, loosest first; the first that reaches the accuracy
#: asked for is timed.
RTOL_LADDER = (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10)
BASELINE_METHODS = ("DOP853", "RK45", "LSODA")

RHS = Callable[[float, np.ndarray], np.ndarray]


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def paper_riccati_rhs(theta: np.ndarray, gamma_inv: np.ndarray, amplitude: float,
                      period: float, phase: float, nu: float, tilt_index: int = 1) -> RHS:
    """dX/dt of (21) for the paper's transverse system (17), X flattened, built lean.

    A(t) = A0 + κ2(t) e0 e_{1+tilt}ᵀ and B(t) = B0 + ρ(t) e0 e0ᵀ with the corrected
    κ2 = −2gλ̇*(1 + ν²λ*²) and ρ = 2νλ̇*λ* (ERRATA 6) on the orbit (34): the constant
    parts are built once, each call computes two scalars and four 9×9 products.
    """
    n, m = theta.shape[0], gamma_inv.size
    A0 = np.zeros((n, n))
    A0[1:1 + m, 1 + m:] = np.eye(m)
    B0 = np.zeros((n, m))
    B0[1 + m:, :] = np.eye(m)
    col = 1 + tilt_index
    w = 2 * math.pi / period

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        X = x.reshape(n, n)
        arg = w * t + phase
        lam, lamd = amplitude * math.sin(arg), amplitude * w * math.cos(arg)
        a = A0.copy()
        a[0, col] = -2 * G * lamd * (1 + nu * nu * lam * lam)
        b = B0.copy()
        b[0, 0] = 2 * nu * lamd * lam
        XB = X @ b
        return -(a.T @ X + X @ a + theta - (XB * gamma_inv) @ XB.T).ravel()

    return rhs


def design_rhs(design) -> RHS:
    """:func:`paper_riccati_rhs` for a design of the roll or pitch family."""
    p = design.orbit
    return paper_riccati_rhs(design.theta, design.gamma_inv, p.amplitude, p.period, p.phase,
                             design.diagnostics["nu"], design.fns.family.tilt_index)


def library_rhs_error(design, rhs: RHS, samples: int = 7) -> float:
    """max relative difference between ``rhs`` and (21) built from the design's A and V."""
    rng = np.random.default_rng(0)
    n = design.theta.shape[0]
    worst = 0.0
    for t in rng.uniform(0, design.orbit.period, samples):
        X = rng.normal(size=(n, n))
        X = X + X.T
        A = design.A(np.array([t]))[0]
        V = design.V(np.array([t]))[0]
        VX = V @ X
        ref = -(A.T @ X + X @ A + design.theta - VX.T @ (design.gamma_inv[:, None] * VX))
        got = rhs(float(t), X.ravel()).reshape(n, n)
        worst = max(worst, float(np.abs(got - ref).max() / np.abs(ref).max()))
    return worst


def backward_integration(rhs: RHS, period: float, n: int, *, method: str = "DOP853",
                         rtol: float = 1e-8, atol: float = 1e-8, tol: float = 1e-6,
                         max_periods: int = 200, dense: bool = False):
    """Integrate (21) backward one period at a time from X(T) = 0 until two successive
    X(0) agree to ``tol``. Returns (X(0), periods, the last period's solution)."""
    x = np.zeros(n * n)
    periods = 0
    sol = None
    while periods < max_periods:
        sol = solve_ivp(rhs, (period, 0.0), x, method=method, rtol=rtol, atol=atol,
                        dense_output=dense)
        new = sol.y[:, -1]
        periods += 1
        done = np.linalg.norm(new - x) <= tol * np.linalg.norm(new)
        x = new
        if done:
            break
    return x.reshape(n, n), periods, sol


def relative_error(X: np.ndarray, X_ref: np.ndarray) -> float:
    """max over the samples of ‖X − X_ref‖_F, relative to max ‖X_ref‖_F."""
    scale = np.linalg.norm(X_ref, axis=(1, 2)).max()
    return float(np.linalg.norm(X - X_ref, axis=(1, 2)).max() / scale)


def matched_baseline(rhs: RHS, period: float, n: int, target: float,
                     reference: Callable[[np.ndarray], np.ndarray], repeats: int = 3,
                     methods: tuple[str, ...] = BASELINE_METHODS,
                     ladder: tuple[float, ...] = RTOL_LADDER) -> dict:
    """The fastest backward integration whose X(t) over the last period is within
    ``target`` of ``reference`` (same error measure as the solver's)."""
    t_check = np.linspace(0.0, period, 201)
    X_ref = reference(t_check)
    scale = float(np.abs(X_ref).max())
    best: dict | None = None
    for method in methods:
        for rtol in ladder:
            kw = {"method": method, "rtol": rtol, "atol": rtol * 1e-3 * scale,
                  "tol": 0.1 * target, "dense": True}
            try:
                _, periods, sol = backward_integration(rhs, period, n, **kw)
            except (ValueError, ArithmeticError):
                continue
            err = relative_error(sol.sol(t_check).T.reshape(-1, n, n), X_ref)
            if err <= target:
                ms = _median_ms(lambda kw=kw: backward_integration(rhs, period, n, **kw),
                                repeats)
                if best is None or ms < best["ms"]:
                    best = {"method": method, "rtol": rtol, "ms": ms, "error": err,
                            "periods": periods, "kw": kw}
                break
    if best is None:
        raise RuntimeError(f"no baseline reached the accuracy {target:.1e}")
    return best


def _reference_solution(design):
    sysm = design.system
    return solve_periodic_riccati(sysm.A, sysm.B, design.theta,
                                  np.diag(1 / design.gamma_inv), sysm.period, rtol=1e-11)


def _with_reference(design, ref) -> tuple[np.ndarray, np.ndarray]:
    """R(t) of the design and of the refined solve ``ref`` on 401 times of one period."""
    t = np.linspace(0, design.system.period, 401)
    return design.riccati(t), ref(t)


def _timed(fn: Callable[[], object]) -> tuple[float, float]:
    """(wall, CPU of this thread) of one call, ms."""
    w, c = time.perf_counter(), time.thread_time()
    fn()
    return 1e3 * (time.perf_counter() - w), 1e3 * (time.thread_time() - c)


def bench_design(repeats: int = 20, quick: bool = False) -> dict:
    """``design()`` (cache bypassed) ``repeats`` times in a row, as a slider drag asks for
    it; then its Riccati solve and the matched baseline timed in turn within each of
    ``repeats`` rounds, so that a burst of load on this shared machine slows both alike:
    the medians of wall and thread CPU time, and the ratios of both."""
    s = presets.get("paper-case1")
    d = pipeline.design(s)
    sysm = d.system
    gamma = np.diag(1 / d.gamma_inv)
    ref = _reference_solution(d)
    acc = relative_error(*_with_reference(d, ref))
    rhs = design_rhs(d)
    rhs_err = library_rhs_error(d, rhs)
    if rhs_err > 1e-12:
        raise RuntimeError(f"the lean baseline right-hand side differs from (21) by {rhs_err}")
    n = d.theta.shape[0]
    base = matched_baseline(rhs, sysm.period, n, acc, ref, repeats=1,
                            methods=("DOP853",) if quick else BASELINE_METHODS)
    kw = base.pop("kw")
    calls = {
        "riccati": lambda: solve_periodic_riccati(sysm.A, sysm.B, d.theta, gamma,
                                                  sysm.period, rtol=pipeline.RICCATI_RTOL),
        "baseline": lambda: backward_integration(rhs, sysm.period, n, **kw),
    }
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in calls}
    for _ in range(3):      # warm: the first designs of a process build caches
        pipeline.design(s, use_cache=False)
    times["design"] = [_timed(lambda: pipeline.design(s, use_cache=False))
                       for _ in range(repeats)]
    for _ in range(repeats):
        for name, fn in calls.items():
            times[name].append(_timed(fn))
    wall = {k: statistics.median(t[0] for t in v) for k, v in times.items()}
    cpu = {k: statistics.median(t[1] for t in v) for k, v in times.items()}
    base["ms"], base["cpu_ms"] = wall["baseline"], cpu["baseline"]
    return {"design_ms": wall["design"], "riccati_ms": wall["riccati"],
            "design_cpu_ms": cpu["design"], "riccati_cpu_ms": cpu["riccati"],
            "riccati_rel_accuracy": acc, "baseline": base, "baseline_ms": wall["baseline"],
            "baseline_cpu_ms": cpu["baseline"],
            "baseline_ratio": wall["baseline"] / wall["riccati"],
            "baseline_cpu_ratio": cpu["baseline"] / cpu["riccati"],
            "design_ratio": wall["baseline"] / wall["design"], "repeats": repeats}


def fresh_process_run(empty_numba_cache: bool = False, preset: str = "paper-case1") -> dict:
    """``import orbitland_viz; run(preset)`` in a new interpreter: seconds from the start
    of the process to the import done and to the run done, and the process's wall time."""
    code = (
        "import json, time; t0 = time.perf_counter()\n"
        "import orbitland_viz as ov; t1 = time.perf_counter()\n"
        f"r = ov.run(ov.presets.get({preset!r})); t2 = time.perf_counter()\n"
        "print(json.dumps({'import_s': t1 - t0, 'run_s': t2 - t1, 'status': r.status}))\n")
    env = dict(os.environ)
    with tempfile.TemporaryDirectory(prefix="orbitland-bench-numba-") as cache:
        if empty_numba_cache:
            env["NUMBA_CACHE_DIR"] = cache
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              env=env, timeout=600)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"the fresh process failed: {proc.stderr[-2000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["process_s"] = wall
    return out


def bench_run(repeats: int = 20, quick: bool = False) -> dict:
    s = presets.get("paper-case1")
    d = pipeline.design(s)
    simulate(s, d)                                     # compile once, outside the timing
    sim = _median_ms(lambda: simulate(s, d), repeats)

    def cold_run() -> None:
        pipeline.clear_cache()
        pipeline.run(s)

    cold = _median_ms(cold_run, max(1 if quick else 5, repeats // 2))
    warm = _median_ms(lambda: pipeline.run(s), repeats)
    short = s.replace(task=dataclasses.replace(s.task, duration=0.2 if quick else 2.0))
    t0 = time.perf_counter()
    simulate_reference(short, d)
    per_step = (time.perf_counter() - t0) / short.n_steps
    loop_ms = 1e3 * per_step * s.n_steps
    fresh = {"cached": fresh_process_run(False)}
    if not quick:
        fresh["empty"] = fresh_process_run(True)
    return {"simulate_ms": sim, "run_cold_ms": cold, "run_warm_ms": warm,
            "python_loop_ms_extrapolated": loop_ms, "ratio": loop_ms / sim,
            "steps": s.n_steps, "loop_seconds": short.task.duration, "fresh": fresh}


def missed_targets(d: dict, r: dict) -> list[str]:
    """The names of the targets these figures miss."""
    got = {**d, **r}
    at_least = {"baseline_ratio"}
    return [k for k, v in TARGETS.items()
            if (got[k] < v if k in at_least else got[k] > v)]


def _mark(name: str, missed: list[str]) -> str:
    return "  MISSED" if name in missed else ""


def main(repeats: int = 20, check: bool = False, quick: bool = False) -> int:
    """Print the benchmarks; with ``check``, 1 when a target is missed (else 0)."""
    d = bench_design(repeats, quick)
    r = bench_run(repeats, quick)
    missed = missed_targets(d, r)
    b = d["baseline"]
    print("design stage, paper case 1 (cache bypassed)")
    print(f"  (wall and this thread's CPU time, medians of {d['repeats']}: design() in a row, "
          f"then the solve and the baseline in turn)")
    print(f"  design() median          {d['design_ms']:8.2f} ms   (target <= "
          f"{TARGETS['design_ms']:g} ms){_mark('design_ms', missed)}; CPU "
          f"{d['design_cpu_ms']:.2f} ms")
    print(f"  Riccati solve alone      {d['riccati_ms']:8.2f} ms   "
          f"(rtol {pipeline.RICCATI_RTOL:g}); CPU {d['riccati_cpu_ms']:.2f} ms")
    print(f"  R(t) rel. accuracy       {d['riccati_rel_accuracy']:8.1e}      (target <= "
          f"{TARGETS['riccati_rel_accuracy']:g}){_mark('riccati_rel_accuracy', missed)}")
    print(f"  solve_ivp baseline       {d['baseline_ms']:8.1f} ms   ({b['method']}, rtol "
          f"{b['rtol']:g}, {b['periods']} periods; error {b['error']:.1e}, matched to the "
          f"solver's); CPU {d['baseline_cpu_ms']:.1f} ms")
    print(f"  ratio baseline/solve     {d['baseline_ratio']:8.1f} x    (target >= "
          f"{TARGETS['baseline_ratio']:g}x){_mark('baseline_ratio', missed)}; CPU "
          f"{d['baseline_cpu_ratio']:.1f}x")
    print(f"  ratio baseline/design()  {d['design_ratio']:8.1f} x")
    print(f"run stage, paper case 1 ({r['steps']} control steps at 1 kHz)")
    print(f"  simulate median          {r['simulate_ms']:8.2f} ms   (target <= "
          f"{TARGETS['simulate_ms']:g} ms){_mark('simulate_ms', missed)}")
    print(f"  run() cold design        {r['run_cold_ms']:8.2f} ms   (target <= "
          f"{TARGETS['run_cold_ms']:g} ms){_mark('run_cold_ms', missed)}")
    print(f"  run() cached design      {r['run_warm_ms']:8.2f} ms")
    print(f"  per-step Python loop     {r['python_loop_ms_extrapolated']:8.0f} ms "
          f"(measured on {r['loop_seconds']:g} s, scaled)")
    print(f"  ratio loop/compiled      {r['ratio']:8.0f} x")
    for key, label in (("cached", "numba cache as it is"), ("empty", "empty numba cache")):
        f = r["fresh"].get(key)
        if f is not None:
            print(f"  fresh process, {label:21s} import {f['import_s']:6.2f} s, run "
                  f"{f['run_s']:6.2f} s, process {f['process_s']:6.2f} s ({f['status']})")
    if missed:
        print("missed targets: " + ", ".join(missed))
    return 1 if (check and missed) else 0


if __name__ == "__main__":
    raise SystemExit(main(check="--check" in sys.argv[1:], quick="--quick" in sys.argv[1:]))
