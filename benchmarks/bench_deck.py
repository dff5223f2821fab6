"""Landing on a heaving deck (issue 28 §5, docs/deck.md): the periodic-heave targets.

    .venv/bin/python benchmarks/bench_deck.py [--grid 7] [--heave 0.3] [--duration 90]
                                              [--workers N]

Paper case 1's plate (A_λ = 0.5 m, T = 5 s) with a heave of ``--heave`` m (ϑ_z = 0), the
7×7 grid of (x0, ẋ0) ∈ [−1, 1]², every start run as ``orbitland_viz.run`` classifies it
(the touchdown judged against the deck where it is, a hard landing is not a landing).

- ``phase-locked``: the plan flies a clearance above the believed deck and times the
  touchdown at a crest of the heave (docs/deck.md).
- The baseline, on the same starts in the same run: ``paper``, which descends on its time
  plan and touches down whenever it arrives (no prediction of the deck).

Printed per strategy: landed / missed or hard / no touchdown / diverged, the landed
fraction, the relative vertical speed at touchdown (median, max) and the deck's vertical
speed there, the wall time. Targets (exit code 1 if phase-locked misses one): landed
≥ 95 %, sink rate median ≤ 0.1 m/s and max ≤ 0.25 m/s.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

import orbitland_viz as ov
from orbitland_viz import basin

LANDED_GOAL = 0.95
SINK_MEDIAN_GOAL = 0.10     # m/s
SINK_MAX_GOAL = 0.25


def deck_scenario(heave: float, duration: float) -> ov.Scenario:
    base = ov.presets.get("paper-case1")
    return (base.with_values("platform.amplitude_z", heave)
            .with_values("task.duration", duration))


def report(res: basin.BasinResult) -> dict[str, float]:
    sink = res.touchdown_sink_rate[np.isfinite(res.touchdown_sink_rate)]
    p = res.scenario.platform
    t_td = res.touchdown_time[np.isfinite(res.touchdown_time)]
    deck_rate = np.abs(p.amplitude_z * p.omega * np.cos(p.omega * t_td + p.phase_z))
    out = {"landed": res.landed_fraction,
           "sink_median": float(np.median(sink)) if sink.size else math.nan,
           "sink_max": float(np.max(sink)) if sink.size else math.nan,
           "deck_rate_median": float(np.median(deck_rate)) if deck_rate.size else math.nan,
           "elapsed": res.elapsed}
    c = res.counts()
    print(f"  {res.strategy:>12}: landed {c['landed']}/{res.n_starts} "
          f"({100 * out['landed']:.1f} %), missed or hard {c['missed']}, no touchdown "
          f"{c['no touchdown']}, diverged {c['diverged']}; sink rate median "
          f"{out['sink_median']:.3f} m/s, max {out['sink_max']:.3f} m/s; the deck's "
          f"|vertical speed| at touchdown median {out['deck_rate_median']:.3f} m/s; "
          f"{res.elapsed:.1f} s")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=7)
    ap.add_argument("--heave", type=float, default=0.3)
    ap.add_argument("--duration", type=float, default=90.0)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    s = deck_scenario(args.heave, args.duration)
    print(f"periodic heave {args.heave:g} m on paper case 1's plate, {args.grid}x"
          f"{args.grid} grid of (x0, xdot0) in [-1, 1]^2, {args.duration:g} s")
    got = {}
    for strategy in ("phase-locked", "paper"):
        res = basin.sweep(s, strategy=strategy, grid=args.grid, workers=args.workers,
                          stop_at_touchdown=True)
        got[strategy] = report(res)
    pl = got["phase-locked"]
    ok = (pl["landed"] >= LANDED_GOAL and pl["sink_median"] <= SINK_MEDIAN_GOAL
          and pl["sink_max"] <= SINK_MAX_GOAL)
    print(f"targets (phase-locked): landed {100 * pl['landed']:.1f} % (>= "
          f"{100 * LANDED_GOAL:.0f} %), sink median {pl['sink_median']:.3f} (<= "
          f"{SINK_MEDIAN_GOAL}), max {pl['sink_max']:.3f} (<= {SINK_MAX_GOAL}) m/s: "
          f"{'met' if ok else 'NOT met'}; baseline (paper) landed "
          f"{100 * got['paper']['landed']:.1f} %, sink median "
          f"{got['paper']['sink_median']:.3f} m/s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
