"""The harmonics acceptance benchmark of issue 14: phase-locked landings on plates that move
as a sum of harmonics (docs/harmonics.md).

    .venv/bin/python benchmarks/bench_harmonics.py [--grid 7] [--duration 90] [--workers N]
                                                   [--only NAME] [--json] [--speed]

Paper case 1 with ``platform.harmonics`` set, ``control.landing = "phase-locked"``, and
x(0), ẋ(0) varied over [−1, 1] m × [−1, 1] m/s on a grid×grid map (the basin executors of
:mod:`orbitland_viz.basin`, every run stopped at touchdown). Three time-symmetric motions
(realized exactly) and three asymmetric ones (the closest realizable orbit).

Printed per motion: the realization's residuals (max ½|λ̇_up² − λ̇_down²|, max |√h − |λ̇*||,
max |λ_orbit(t) − λ*(t)|, the period correction), the landed fraction, the median
touchdown offset against the true plate, the median horizontal velocity mismatch
|ẋ − λ̇*| at touchdown (5 landed starts re-run in full),
the sweep's wall time next to the paper's pure sine swept in the same run (the
baseline), and the loop's own time for one 60 s run (median of 5, interleaved with the
sine's; issue 29's goal: within 1.5× of the sine's).

``--speed`` prints only the loop's times (no sweeps): per motion the harmonic run's median,
the sine's median and their ratio, measured in the same run.

Goals (issue 14): landed ≥ 90 %, median offset ≤ 1 cm (symmetric) and ≤ 2 cm (asymmetric).
Exit code 1 when a goal is missed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import numpy as np

from orbitland_viz import basin, pipeline
from orbitland_viz.scenario import Control, Platform, Scenario, Task

PH = math.pi / 4
A = 0.5
LANDED_GOAL = 0.90
MOTIONS = {
    # name: (harmonics, symmetric)
    "odd3-peaked": (((3, 0.1 * A, 3 * PH + math.pi),), True),
    "odd3+5": (((3, 0.05, 3 * PH + math.pi), (5, 0.01, 5 * PH)), True),
    "even2-symmetric": (((2, 0.075, 2 * PH + math.pi / 2),), True),
    "even2-A0.15": (((2, 0.15 * A, 0.3),), False),
    "even2-in-phase": (((2, 0.05, 2 * PH),), False),
    "odd3-shifted": (((3, 0.04, 3 * PH + 1.0),), False),
}


def scenario_for(harmonics: tuple, duration: float) -> Scenario:
    return Scenario(platform=Platform(harmonics=harmonics),
                    control=Control(landing="phase-locked"),
                    task=Task(duration=duration))


def touchdown_speeds(s: Scenario, res: basin.BasinResult, n: int = 5) -> float:
    """The median |ẋ − λ̇*| at touchdown over a few landed starts (full runs), m/s."""
    idx = np.argwhere(res.status == basin.LANDED)[:n]
    out = []
    for i, j in idx:
        init = dataclasses.replace(s.initial_state, **{res.axes[0]: float(res.x0[i]),
                                                       res.axes[1]: float(res.xdot0[j])})
        td = pipeline.run(s.replace(initial_state=init)).metrics.touchdown
        if td is not None:
            out.append(abs(td.rel_velocity[0]))
    return float(np.median(out)) if out else math.nan


def loop_seconds(s: Scenario, sine: Scenario, rounds: int = 5) -> tuple[float, float]:
    """Median simulate time (the compiled loop and its hand-off, no design, no metrics) of a
    60 s run of ``s`` and of ``sine``, interleaved round by round, s."""
    runs = [s.replace(task=Task(duration=60.0)), sine.replace(task=Task(duration=60.0))]
    for r in runs:
        pipeline.run(r)
    t = [[], []]
    for _ in range(rounds):
        for i, r in enumerate(runs):
            t[i].append(pipeline.run(r).timings["simulate_s"])
    return float(np.median(t[0])), float(np.median(t[1]))


#: issue 29: a harmonic run within this factor of the sine's
SPEED_GOAL = 1.5


def loop_speed(only: str = "", rounds: int = 7) -> int:
    """Print the loop's median time of a 60 s phase-locked run per motion, the sine's
    (interleaved with it) and their ratio; exit code 1 above :data:`SPEED_GOAL`."""
    base = scenario_for((), 60.0)
    worst = 0.0
    for name, (harm, _) in MOTIONS.items():
        if only and only != name:
            continue
        t_run, t_sine = loop_seconds(scenario_for(harm, 60.0), base, rounds)
        worst = max(worst, t_run / t_sine)
        print(f"{name:16s} 60 s run {1000 * t_run:.0f} ms  sine {1000 * t_sine:.0f} ms  "
              f"ratio {t_run / t_sine:.2f}", flush=True)
    print(f"worst ratio {worst:.2f} (goal ≤ {SPEED_GOAL})")
    return 0 if worst <= SPEED_GOAL else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=7)
    ap.add_argument("--duration", type=float, default=90.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--only", default="")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--speed", action="store_true")
    a = ap.parse_args(argv)
    if a.speed:
        return loop_speed(a.only)
    rows = []
    ok = True
    base = scenario_for((), a.duration)
    pipeline.design(base)
    t0 = time.perf_counter()
    ref = basin.sweep(base, grid=a.grid, duration=a.duration, workers=a.workers,
                      stop_at_touchdown=True)
    t_ref = time.perf_counter() - t0
    print(f"baseline pure sine: landed {ref.landed_fraction:.0%}, median offset "
          f"{100 * ref.median_offset:.2f} cm, {t_ref:.1f} s")
    for name, (harm, sym) in MOTIONS.items():
        if a.only and a.only != name:
            continue
        s = scenario_for(harm, a.duration)
        d = pipeline.design(s).diagnostics
        t0 = time.perf_counter()
        res = basin.sweep(s, grid=a.grid, duration=a.duration, workers=a.workers,
                          stop_at_touchdown=True)
        wall = time.perf_counter() - t0
        speed = touchdown_speeds(s, res)
        t_run, t_sine = loop_seconds(s, base)
        goal = 0.01 if sym else 0.02
        met = res.landed_fraction >= LANDED_GOAL and res.median_offset <= goal
        ok &= met
        row = dict(name=name, symmetric=sym, harmonics=harm, residual_v2=d["residual_v2"],
                   residual_v=d["residual_v"], residual_x=d["residual_x"],
                   period_scale=d["period_scale"], landed=res.landed_fraction,
                   median_offset=res.median_offset, touchdown_speed=speed, wall=wall,
                   ratio=wall / t_ref, run_s=t_run, sine_run_s=t_sine,
                   run_ratio=t_run / t_sine, goal_met=met)
        rows.append(row)
        print(f"{name:16s} {'sym ' if sym else 'asym'} resid λ̇² {d['residual_v2']:.2e} "
              f"λ̇ {d['residual_v']:.2e} x {d['residual_x']:.2e} scale "
              f"{d['period_scale']:.6f} | landed {res.landed_fraction:.0%} median "
              f"{100 * res.median_offset:.2f} cm (goal {100 * goal:.0f}) |ẋ−λ̇*| "
              f"{speed:.3f} m/s | {wall:.1f} s ({wall / t_ref:.2f}× sine) | 60 s run "
              f"{1000 * t_run:.0f} ms vs sine {1000 * t_sine:.0f} ms ({t_run / t_sine:.2f}×) "
              f"{'ok' if met else 'MISSED'}", flush=True)
    if a.json:
        print(json.dumps(rows, default=str))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
