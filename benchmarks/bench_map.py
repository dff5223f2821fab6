"""The design-map benchmark of issue 30: a (T, A_λ) map with a design and a 60 s run per
cell, and the design step it relies on.

    .venv/bin/python benchmarks/bench_map.py [--grid 21] [--workers N] [--baseline-cells 40]
                                             [--dask 101] [--skip-design] [--json]

Printed:

- ``design()`` of paper case 1, cache bypassed (median of 30, target ≤ 10 ms), its Riccati
  solve alone, and the ratio of the matched-accuracy ``solve_ivp`` baseline to the solve
  (target ≥ 5x), measured in this run (:func:`orbitland_viz.bench.bench_design`);
- the ``--grid``² map of paper case 1, phase-locked, T ∈ [2, 10] s × A_λ ∈ [0.1, 1.0] m
  (every cell re-designs: both fields enter the design) on the local process pool: wall
  time (target ≤ 30 s for 21 × 21 on 2 cores), wall and CPU cost per cell, the counts;
  against the baseline of the same run: ``--baseline-cells`` cells of that map done one by
  one in this process with ``design(use_cache=False)`` and ``run()``, their mean cost per
  cell, and the map's speed-up over them;
- with ``--dask N``: the N × N map on a Dask ``LocalCluster`` (one single-threaded worker
  process per core) with the wall cost per cell (not CI: 101 × 101 takes minutes).

The load average is printed with the times: the machine is shared. Exit code 1 when a
target is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

MAP_TIME_GOAL = 30.0        # s, 21 × 21 on 2 cores
X_AXIS = "platform.period=2:10:{n}"
Y_AXIS = "platform.amplitude=0.1:1.0:{n}"


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _baseline(base, res, cells: int) -> float:
    """Mean wall s per cell of ``cells`` valid cells of ``res``, each designed afresh and
    run in this process (spread evenly over the map)."""
    import numpy as np

    import orbitland_viz as ov
    from orbitland_viz import maps

    valid = np.argwhere(res.status != maps.REFUSED)
    pick = valid[np.linspace(0, len(valid) - 1, min(cells, len(valid))).astype(int)]
    t0 = time.perf_counter()
    for i, j in pick:
        s = res.cell_scenario(int(i), int(j))
        try:
            d = ov.design(s, use_cache=False)
        except ov.DesignError:
            continue
        ov.run(s, design_result=d)
    return (time.perf_counter() - t0) / len(pick)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=21)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--baseline-cells", type=int, default=40)
    ap.add_argument("--dask", type=int, default=0, metavar="N",
                    help="also the N × N map on a Dask LocalCluster")
    ap.add_argument("--skip-design", action="store_true",
                    help="leave out the design() benchmark")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    import orbitland_viz as ov
    from orbitland_viz import basin, bench, maps

    out: dict = {"load_avg_start": os.getloadavg()}
    missed = []
    if not args.skip_design:
        d = bench.bench_design(30, quick=False)
        out["design"] = {k: v for k, v in d.items() if k != "baseline"}
        b = d["baseline"]
        print("design(), paper case 1 (cache bypassed)")
        print(f"  (wall and thread CPU, medians of {d['repeats']}: design() in a row, then the "
              f"solve and the baseline in turn)")
        print(f"  design() median          {d['design_ms']:8.2f} ms  (target <= 10 ms)"
              f"{'  MISSED' if d['design_ms'] > 10 else ''}; CPU {d['design_cpu_ms']:.2f} ms")
        print(f"  Riccati solve median     {d['riccati_ms']:8.2f} ms  (R(t) accuracy "
              f"{d['riccati_rel_accuracy']:.1e}); CPU {d['riccati_cpu_ms']:.2f} ms")
        print(f"  solve_ivp baseline       {d['baseline_ms']:8.1f} ms  ({b['method']}, rtol "
              f"{b['rtol']:g}, error {b['error']:.1e}, matched); CPU "
              f"{d['baseline_cpu_ms']:.1f} ms")
        print(f"  ratio baseline/solve     {d['baseline_ratio']:8.1f} x   (target >= 5x)"
              f"{'  MISSED' if d['baseline_ratio'] < 5 else ''}; CPU "
              f"{d['baseline_cpu_ratio']:.1f}x")
        missed += ["design_ms"] * (d["design_ms"] > 10) + ["baseline_ratio"] * (
            d["baseline_ratio"] < 5)

    s = ov.presets.get("paper-case1")
    workers = args.workers or basin.default_workers()
    n = args.grid
    ov.pipeline.clear_cache()
    c0, t0 = _cpu(), time.perf_counter()
    res = maps.sweep(s, x=X_AXIS.format(n=n), y=Y_AXIS.format(n=n), strategy="phase-locked",
                     workers=workers)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    cells = res.status.size
    base = _baseline(s, res, args.baseline_cells)
    goal = MAP_TIME_GOAL * (cells / 441) * (2 / workers)
    print(f"map {n} x {n} (T, A_λ), phase-locked, 60 s per cell, {workers} local workers, "
          f"load {os.getloadavg()[0]:.1f}")
    print(f"  wall                     {wall:8.1f} s   (target <= {goal:.0f} s)"
          f"{'  MISSED' if wall > goal else ''}")
    print(f"  per cell                 {1e3 * wall / cells:8.1f} ms wall, "
          f"{1e3 * cpu / cells:.1f} ms CPU; {res.designs} designs")
    print(f"  CPU / workers            {cpu / workers:8.1f} s   (the wall time on "
          f"{workers} idle cores)")
    print(f"  baseline (one by one)    {1e3 * base:8.1f} ms per cell: design(use_cache=False) "
          f"+ run() in this process, {args.baseline_cells} cells")
    print(f"  speed-up map/baseline    {base * cells / wall:8.1f} x")
    print(f"  {res.summary_line()}")
    out["map"] = {"grid": n, "workers": workers, "wall_s": wall, "cpu_s": cpu,
                  "cells": cells, "designs": res.designs, "counts": res.counts(),
                  "baseline_ms_per_cell": 1e3 * base, "goal_s": goal,
                  "cpu_per_worker_s": cpu / workers}
    if wall > goal:
        missed.append("map_time")

    if args.dask:
        from dask.distributed import Client, LocalCluster

        m = args.dask
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            t0 = time.perf_counter()
            big = maps.sweep(s, x=X_AXIS.format(n=m), y=Y_AXIS.format(n=m),
                             strategy="phase-locked", executor=client.get_executor())
            wall = time.perf_counter() - t0
        print(f"map {m} x {m} on a Dask LocalCluster ({workers} worker processes), load "
              f"{os.getloadavg()[0]:.1f}")
        print(f"  wall {wall:.1f} s, {1e3 * wall / big.status.size:.1f} ms per cell "
              f"({1e3 * wall * workers / big.status.size:.1f} ms per cell and worker); "
              f"{big.designs} designs")
        print(f"  {big.summary_line()}")
        out["dask"] = {"grid": m, "wall_s": wall, "cells": big.status.size,
                       "ms_per_cell": 1e3 * wall / big.status.size}
    if missed:
        print("missed targets: " + ", ".join(missed))
    if args.json:
        print(json.dumps(out, default=str))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
