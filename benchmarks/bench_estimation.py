"""A drifting plate known only through its samples (issue 13): the acceptance figures.

    .venv/bin/python benchmarks/bench_estimation.py [--grid 7] [--workers 1] [--quick]

**Estimator.** The filter of orbitland_viz.plate_estimator on λ*(t) of the paper's plate,
1 cm noise at 50 Hz, 60 s, seeds 0-11: the convergence time from a ±20 % period error
(T̂ within 1 % of T for good), the bias and jitter after 20 s, and the cost per sample
(median of 5 repetitions over 3000 samples) against a baseline measured in the same run:
one step of the compiled closed loop without estimation (per control step).

**Design family.** Its size and build time for the acceptance scenario, and the
interpolation error of the gains at the midpoints of the grid (against the design solved
there), relative to the largest gain entry.

**Acceptance.** Drifts |Ṫ| = 0.01 s/s, |Ȧ| = 0.004 m/s (four sign combinations), initial
period errors ±15 %, 1 cm noise at 50 Hz, phase-locked, task 90 s: the 7×7 (x0, ẋ0) basin
on [−1, 1]² with estimation, and the same without (the paper's controller, designed for
the start values). Goal: ≥ 95 % landed with a median offset ≤ 1.5 cm with estimation, in
every case (exit code 1 otherwise).

**What breaks first.** The same basin over Ṫ = 0.01 … 0.1 s/s (Ȧ = 0, +15 % initial error)
with and without estimation; printed: landed fraction, median offset, and the largest
|T̂ − T| and phase error at touchdown over the grid's first start.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

import orbitland_viz as ov
from orbitland_viz import basin, estimation, plate_motion
from orbitland_viz.loop import build, modified_lqr
from orbitland_viz.plate_estimator import EstimatorParams, filter_series
from orbitland_viz.scenario import Control, Estimation, Platform, Scenario, Task

LANDED_GOAL = 0.95
OFFSET_GOAL = 0.015
H = 1.0 / 50.0


def estimator_figures() -> None:
    plat = Platform()
    t = np.arange(0.0, 60.0, H)
    truth = plate_motion.truth(plat, t)
    for e_t in (0.2, -0.2):
        settle, bias, jit = [], [], []
        for seed in range(12):
            y = plate_motion.position(plat, t)[0] + 0.01 * np.random.default_rng(
                seed).standard_normal(t.size)
            t0 = plat.period * (1 + e_t)
            est = filter_series(y, H, plat.amplitude, t0, plat.phase,
                                EstimatorParams.from_noise(0.01, t0))
            err = est - truth
            err[:, 2] = (err[:, 2] + math.pi) % (2 * math.pi) - math.pi
            bad = np.flatnonzero(np.abs(err[:, 1]) >= 0.01 * plat.period)
            settle.append(t[min(bad[-1] + 1, t.size - 1)] if bad.size else 0.0)
            late = err[t > 20.0]
            bias.append(late.mean(axis=0))
            jit.append(late.std(axis=0))
        b, j = np.mean(bias, axis=0), np.mean(jit, axis=0)
        print(f"  e_T = {e_t:+.0%}: converged (1 % of T) after median {np.median(settle):.2f} s, "
              f"worst {max(settle):.2f} s (3 periods = 15 s); bias A {b[0] * 1e3:+.2f} mm, "
              f"T {b[1] * 1e3:+.2f} ms, phase {b[2] * 1e3:+.2f} mrad; jitter A "
              f"{j[0] * 1e3:.2f} mm, T {j[1] * 1e3:.2f} ms, phase {j[2] * 1e3:.2f} mrad")
    # cost per sample
    y = plate_motion.position(plat, np.arange(3000) * H)[0]
    prm = EstimatorParams.from_noise(0.01, 5.0)
    filter_series(y, H, 0.5, 5.0, plat.phase, prm)
    reps = []
    for _ in range(5):
        a = time.perf_counter()
        filter_series(y, H, 0.5, 5.0, plat.phase, prm)
        reps.append((time.perf_counter() - a) / y.size)
    s = Scenario()
    dsg = ov.design(s)
    from orbitland_viz.simulate import KernelRunner
    runner = KernelRunner(s.n_steps)
    runner.run(s, dsg)
    loop = []
    for _ in range(3):
        a = time.perf_counter()
        runner.run(s, dsg)
        loop.append((time.perf_counter() - a) / (s.n_steps + 1))
    est_ns, loop_ns = np.median(reps) * 1e9, np.median(loop) * 1e9
    print(f"  cost: {est_ns:.0f} ns per sample; baseline closed-loop step {loop_ns:.0f} ns; "
          f"ratio {est_ns / loop_ns:.2f} (at 50 Hz of 1 kHz: {est_ns / loop_ns / 20:.3f} of "
          f"the loop)")


def family_figures(s: Scenario) -> None:
    ov.pipeline.clear_cache()
    fam = estimation.design_family(s, ov.design)
    print(f"  {fam.periods.size} x {fam.amplitudes.size} designs, T in [{fam.periods[0]:.3f}, "
          f"{fam.periods[-1]:.3f}] s, A in [{fam.amplitudes[0]:.3f}, {fam.amplitudes[-1]:.3f}] "
          f"m, built in {fam.elapsed:.2f} s ({fam.elapsed / fam.tables[..., 0, 0].size * 1e3:.0f}"
          f" ms per design)")
    plate = build.plate_model(s, fam, 1)
    n = fam.tables.shape[3] // 2
    rows, tmp, ex = np.empty(n), np.empty(n), np.empty(n)
    worst_t = worst_a = 0.0
    for i in range(fam.periods.size - 1):
        for j in range(fam.amplitudes.size):
            for k, (T, A) in enumerate((
                    (0.5 * (fam.periods[i] + fam.periods[i + 1]), fam.amplitudes[j]),
                    (fam.periods[i], 0.5 * (fam.amplitudes[j] + fam.amplitudes[min(
                        j + 1, fam.amplitudes.size - 1)])))):
                tab = ov.design(s.replace(platform=Platform(period=float(T),
                                                            amplitude=float(A)))).gain_table
                for frac in np.linspace(0.0, 1.0, 32, endpoint=False):
                    modified_lqr.family_rows(plate.periods, plate.amplitudes,
                                             plate.tables, frac, T, A, rows, tmp)
                    modified_lqr.gain_rows(tab, frac * T, T, ex)
                    e = np.max(np.abs(rows - ex)) / np.max(np.abs(ex))
                    if k == 0:
                        worst_t = max(worst_t, e)
                    else:
                        worst_a = max(worst_a, e)
    print(f"  interpolation error (max |ΔR rows| / max |R rows|): between T nodes "
          f"{worst_t:.2%}, between A nodes {worst_a:.2%}")


def _scenario(t_rate: float, a_rate: float, e_t: float, on: bool) -> Scenario:
    return Scenario(platform=Platform(period_rate=t_rate, amplitude_rate=a_rate),
                    estimation=Estimation(enabled=on, initial_period_error=e_t),
                    control=Control(landing="phase-locked"), task=Task(duration=90.0))


def _cell(r: basin.BasinResult) -> str:
    """Landed share and median offset, then what the other starts did (basin.OUTCOMES)."""
    text = f"{r.landed_fraction:.0%}"
    if r.landed_fraction > 0:
        text += f", {r.median_offset * 100:.2f} cm"
    rest = [f"{int(np.sum(r.status == o))} {basin.STATUS_NAMES[o]}"
            for o in basin.OUTCOMES[1:] if np.any(r.status == o)]
    return text + (f" ({', '.join(rest)})" if rest else "")


def acceptance(grid: int, workers: int, cases) -> bool:
    ok = True
    print("  | Ṫ (s/s) | Ȧ (m/s) | e_T | with estimation: landed, median | without: landed, "
          "median |")
    print("  |---|---|---|---|---|")
    for t_rate, a_rate, e_t in cases:
        out = []
        for on in (True, False):
            r = basin.sweep(_scenario(t_rate, a_rate, e_t, on), grid=grid, workers=workers,
                            stop_at_touchdown=True)
            out.append(r)
        e, p = out
        ok &= e.landed_fraction >= LANDED_GOAL and e.median_offset <= OFFSET_GOAL
        print(f"  | {t_rate:+.3f} | {a_rate:+.4f} | {e_t:+.0%} | {_cell(e)} | {_cell(p)} |",
              flush=True)
    return ok


def breaking(grid: int, workers: int, rates) -> None:
    print("  | Ṫ (s/s) | T at 90 s | with estimation: landed, median | without | "
          "|T̂ − T|, phase error at touchdown (x0 = 0.46) |")
    print("  |---|---|---|---|---|")
    for rate in rates:
        res = []
        for on in (True, False):
            try:
                s = _scenario(rate, 0.0, 0.15, on)
            except ov.ScenarioError as exc:
                print(f"  | {rate:+.3f} | refused: {exc} |")
                break
            res.append(basin.sweep(s, grid=grid, workers=workers, stop_at_touchdown=True))
        if len(res) < 2:
            continue
        run = ov.run(_scenario(rate, 0.0, 0.15, True))
        em = run.metrics.estimation
        td = "no touchdown" if em.period_at_touchdown is None else (
            f"{abs(em.period_at_touchdown) * 1e3:.0f} ms, "
            f"{math.degrees(abs(em.phase_at_touchdown)):.1f}°")
        e, p = res
        print(f"  | {rate:+.3f} | {5 + 90 * rate:.2f} s | {_cell(e)} | {_cell(p)} | {td} |",
              flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=7)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="one acceptance case, two rates")
    args = ap.parse_args()
    print("estimator (EKF on the oscillator, 1 cm at 50 Hz, 12 seeds):")
    estimator_figures()
    print("design family (acceptance scenario Ṫ = +0.01, Ȧ = +0.004, e_T = +15 %):")
    family_figures(_scenario(0.01, 0.004, 0.15, True))
    cases = [(0.01, 0.004, 0.15), (-0.01, -0.004, -0.15), (0.01, -0.004, -0.15),
             (-0.01, 0.004, 0.15)]
    print(f"acceptance, {args.grid}x{args.grid} (x0, xdot0) in [-1, 1]^2, phase-locked, 90 s:")
    ok = acceptance(args.grid, args.workers, cases[:1] if args.quick else cases)
    print("what breaks first (Ȧ = 0, e_T = +15 %):")
    breaking(args.grid, args.workers, (0.02, 0.05) if args.quick else
             (0.01, 0.02, 0.03, 0.05, 0.08))
    print("acceptance goals", "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
