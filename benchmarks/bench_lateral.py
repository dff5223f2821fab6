"""Landing from anywhere in the plane (issue 12 §4): the 4-D figure, the lateral weights.

    .venv/bin/python benchmarks/bench_lateral.py [--samples 625] [--grid5] [--workers N]
                                                 [--duration 90] [--weights]

**4-D figure.** Paper case 1 with ``phase-locked`` and ``control.lateral = "stabilized"``,
starts drawn uniformly (numpy default generator, seed 0) in x0, y0 ∈ [−1, 1] m,
ẋ0, ẏ0 ∈ [−1, 1] m/s; ``--grid5`` runs the 5⁴ = 625-point grid instead. Each run is
classified as ``orbitland_viz.run`` classifies it (every run goes to the end of the task).
The baseline, measured in the same run on the same starts, is the same scenario with the
lateral axis ``ignored`` (the paper's choice). Printed per case: landed / missed / diverged,
the landed fraction, the median 2-D touchdown offset over the starts that landed, NaN
runs, and wall and CPU time per run with the ratio stabilized / ignored.
Goals: stabilized lands from ≥ 95 % with a median 2-D offset ≤ 1 cm, no NaN (exit code 1
otherwise).

**Weights** (``--weights``): for candidate ``gains.theta_lateral`` = [w_y, w_ẏ], the
convergence time of y (case 1 from y0 = 0.3 m, ẏ0 = 0.05 m/s: the last time |y| > 1 cm),
the largest |θ| (the steering tilt), the RMS of the steering input τ̄θ, the touchdown
offsets of that run, and over case 2 (noise) seeds 0-19 the median and largest |offset_y|
and |offset_x|. The baseline is ``ignored`` on the same runs.
"""

from __future__ import annotations

import argparse
import itertools
import resource
import sys
import time

import numpy as np

import orbitland_viz as ov
from orbitland_viz import basin

LANDED_GOAL = 0.95
OFFSET_GOAL = 0.01     # m
BOX = {"x": (-1.0, 1.0), "y": (-1.0, 1.0), "xdot": (-1.0, 1.0), "ydot": (-1.0, 1.0)}
WEIGHTS = ((1.0, 0.1), (10.0, 1.0), (10.0, 10.0), (30.0, 3.0), (100.0, 10.0),
           (1000.0, 100.0))


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def four_d(args: argparse.Namespace) -> bool:
    base = (ov.presets.get("paper-case1").with_values("control.landing", "phase-locked")
            .with_values("task.duration", args.duration))
    if args.grid5:
        axis = np.linspace(-1.0, 1.0, 5)
        starts = np.array(list(itertools.product(axis, repeat=4)))
        what = "5^4 grid"
    else:
        starts = basin.box_starts(args.samples, BOX, seed=0)
        what = f"{args.samples} seeded samples (seed 0)"
    print(f"4-D box x0, y0 in [-1, 1] m, xdot0, ydot0 in [-1, 1] m/s, {what}, "
          f"{args.duration:g} s task, phase-locked")
    out = {}
    for lateral in ("ignored", "stabilized"):
        s = base.with_values("control.lateral", lateral)
        ov.design(s)                                  # designed (and cached) off the clock
        t0, c0 = time.perf_counter(), _cpu()
        res = basin.sample(s, starts, tuple(BOX), workers=args.workers)
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
        out[lateral] = (res, wall, cpu)
        print(f"  {lateral:10s} {res.summary_line()}; wall {1e3 * wall / len(starts):.1f} ms/run,"
              f" CPU {1e3 * cpu / len(starts):.1f} ms/run", flush=True)
    (_, wi, ci), (stab, ws, cs) = out["ignored"], out["stabilized"]
    print(f"  ratio stabilized / ignored: wall {ws / wi:.2f}, CPU {cs / ci:.2f}")
    landed = stab.status == basin.LANDED
    if landed.any():
        ox, oy = np.abs(stab.offset_x[landed]), np.abs(stab.offset_y[landed])
        print(f"  stabilized, landed: |offset_x| median {1e3 * np.median(ox):.2f}"
              f" mm, |offset_y| median {1e3 * np.median(oy):.2f} mm, "
              f"2-D offset max {1e3 * np.max(stab.offset[landed]):.2f} mm, latest touchdown "
              f"{np.nanmax(stab.touchdown_time):.1f} s")
    bad = np.flatnonzero(~landed)
    for k in bad[:10]:
        sim = basin.SIM_STATUS[stab.sim_status[k]]
        print(f"  not landed: start {np.round(stab.starts[k], 3).tolist()} -> "
              f"{basin.STATUS_NAMES[int(stab.status[k])]} (sim {sim})")
    ok = (stab.landed_fraction >= LANDED_GOAL and stab.median_offset <= OFFSET_GOAL
          and not stab.nonfinite.any())
    print(f"  goal (>= {100 * LANDED_GOAL:.0f} % landed, median <= {1e3 * OFFSET_GOAL:.0f} mm, "
          f"no NaN): {'met' if ok else 'MISSED'}")
    return ok


def weights() -> None:
    c1 = ov.presets.get("paper-case1").with_values("initial_state.y", 0.3) \
        .with_values("initial_state.ydot", 0.05)
    c2 = ov.presets.get("paper-case2")
    print("gains.theta_lateral: case 1 from y0 = 0.3 m, ydot0 = 0.05 m/s; case 2 seeds 0-19")
    print("| [w_y, w_ydot] | y settles (1 cm) | max abs theta | rms tau_theta "
          "| case 1 offset x / y | case 2 abs(offset_y) median / max "
          "| case 2 abs(offset_x) median / max |")
    print("|---|---|---|---|---|---|---|")
    for w in (None, *WEIGHTS):
        lat = "ignored" if w is None else "stabilized"

        def cfg(s, w=w, lat=lat):
            s = s.with_values("control.lateral", lat)
            return s if w is None else s.with_values("gains.theta_lateral", list(w))

        r = ov.run(cfg(c1))
        y = r.state[:, 1]
        bad = np.flatnonzero(np.abs(y) > 0.01)
        settle = ("never" if bad.size and bad[-1] == y.size - 1
                  else f"{r.t[bad[-1] + 1]:.2f} s" if bad.size else "0 s")
        td = r.metrics.touchdown
        off = np.array([[abs(t.offset_x), abs(t.offset_y)] for t in (
            ov.run(cfg(c2.with_values("noise.seed", k))).metrics.touchdown
            for k in range(20))])
        name = "ignored (baseline)" if w is None else str(list(w))
        c1_off = (f"{100 * td.offset_x:.1f} / {100 * td.offset_y:.1f} cm" if r.ok and td
                  else r.metrics.verdict)
        print(f"| {name} | {settle} | {np.degrees(np.abs(r.state[:, 4]).max()):.2f} deg | "
              f"{np.sqrt(np.mean(r.inputs[:, 2] ** 2)):.3f} | {c1_off} | "
              f"{1e3 * np.median(off[:, 1]):.2f} / {1e3 * off[:, 1].max():.2f} mm | "
              f"{1e3 * np.median(off[:, 0]):.1f} / {1e3 * off[:, 0].max():.1f} mm |",
              flush=True)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=625)
    p.add_argument("--grid5", action="store_true")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--duration", type=float, default=90.0)
    p.add_argument("--weights", action="store_true", help="only the weights table")
    args = p.parse_args()
    if args.weights:
        weights()
        return 0
    return 0 if four_d(args) else 1


if __name__ == "__main__":
    sys.exit(main())
