"""The landing-basin benchmark of issue 7: both strategies on the 21×21 map, side by side.

    .venv/bin/python benchmarks/bench_basin.py [--grid 21] [--duration 90] [--workers N]
                                               [--stop-at-touchdown] [--json]

Paper case 1 with only x(0), ẋ(0) varied over [−1, 1] m × [−1, 1] m/s. The task runs
``--duration`` s (default 90 s, the task of issue 7's maps; since issue 18 phase-locked
lands from the whole map within the paper's 60 s too, see ``bench_landing_time.py`` and
``landing.recommended_duration``). Every start runs to the end of the task (the
classification of ``orbitland_viz.run``) unless ``--stop-at-touchdown``.

Printed per strategy: wall time of the sweep (the design is done and cached before the
clock starts; its time is printed apart), CPU time of this process and its workers, the
counts landed / missed / diverged, the landed fraction, the median touchdown offset over
the starts that landed, and the number of runs that produced a non-finite number.

Goals (issue 7): phase-locked lands from ≥ 95 % of the starts, median offset ≤ 1 cm, no
NaN; the 441-run sweep in ≤ 30 s on a 2-core machine. The wall time depends on what else
runs on the machine, so the load average is printed with it. Exit code 1 when a goal on
the landing itself (not the time) is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

LANDED_GOAL = 0.95
OFFSET_GOAL = 0.01     # m
TIME_GOAL = 30.0       # s, for 441 runs on 2 cores


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=21)
    ap.add_argument("--duration", type=float, default=90.0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--stop-at-touchdown", action="store_true")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON too")
    args = ap.parse_args(argv)

    import orbitland_viz as ov
    from orbitland_viz import basin

    s = ov.presets.get("paper-case1")
    t0 = time.perf_counter()
    d = ov.design(s)
    design_s = time.perf_counter() - t0
    workers = args.workers or basin.default_workers()
    load0 = os.getloadavg()
    print(f"landing basin, paper case 1, x0 × ẋ0 in [-1, 1]², {args.grid}×{args.grid} = "
          f"{args.grid**2} starts, {args.duration:g} s task at 1 kHz, {workers} worker(s) "
          f"on {os.cpu_count()} cores; load average {load0[0]:.1f}")
    print(f"  design (once, shared by every start): {1e3 * design_s:.0f} ms")
    rows = {}
    for strategy in ("paper", "phase-locked"):
        c0, w0 = _cpu(), time.perf_counter()
        res = basin.sweep(s, strategy=strategy, grid=args.grid, duration=args.duration,
                          workers=workers, stop_at_touchdown=args.stop_at_touchdown,
                          design_result=d)
        wall, cpu = time.perf_counter() - w0, _cpu() - c0
        rows[strategy] = {**res.summary(), "wall_s": wall, "cpu_s": cpu,
                          "load_average_1min": os.getloadavg()[0]}
        print(f"  {strategy:13s} done in {wall:5.1f} s wall, {cpu:5.1f} s CPU")
    names = list(rows)
    print()
    print(f"  {'':24s}" + "".join(f"{n:>16s}" for n in names))

    def line(label, fmt, key):
        print(f"  {label:24s}" + "".join(f"{fmt(rows[n][key]):>16s}" for n in names))

    line("landed", lambda v: f"{v:d}", "landed")
    line("missed (off the plate)", lambda v: f"{v:d}", "missed")
    line("no touchdown", lambda v: f"{v:d}", "no touchdown")
    line("diverged", lambda v: f"{v:d}", "diverged")
    line("landed fraction", lambda v: f"{100 * v:.1f} %", "landed_fraction")
    line("median offset (landed)", lambda v: "n/a" if v != v else f"{1e3 * v:.2f} mm",
         "median_offset_m")
    line("NaN runs", lambda v: f"{v:d}", "nan_runs")
    line("wall time", lambda v: f"{v:.1f} s", "wall_s")
    line("CPU time (all workers)", lambda v: f"{v:.1f} s", "cpu_s")
    pl = rows["phase-locked"]
    ok_land = pl["landed_fraction"] >= LANDED_GOAL
    ok_off = pl["median_offset_m"] <= OFFSET_GOAL
    ok_nan = pl["nan_runs"] == 0
    ok_time = pl["wall_s"] <= TIME_GOAL * pl["starts"] / 441
    print()
    print(f"  goals, phase-locked: landed ≥ {100 * LANDED_GOAL:.0f} %: "
          f"{'PASS' if ok_land else 'FAIL'}; median offset ≤ {1e3 * OFFSET_GOAL:.0f} mm: "
          f"{'PASS' if ok_off else 'FAIL'}; no NaN: {'PASS' if ok_nan else 'FAIL'}; "
          f"≤ {TIME_GOAL:.0f} s per 441 runs: {'PASS' if ok_time else 'FAIL'} "
          f"(load average {pl['load_average_1min']:.1f} on {os.cpu_count()} cores)")
    if args.json:
        print(json.dumps({"design_s": design_s, "workers": workers, "strategies": rows},
                         indent=2, default=float))
    return 0 if (ok_land and ok_off and ok_nan) else 1


if __name__ == "__main__":
    sys.exit(main())
