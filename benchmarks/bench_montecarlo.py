"""The robustness targets of issue 19 and the Monte-Carlo throughput (docs/robustness.md).

    nice .venv/bin/python benchmarks/bench_montecarlo.py [--n 200] [--workers N]
                                                       [--plant rigid_body] [--json]
                                                       [--throughput-only]

Targets, each with ``phase-locked`` and the default gains on paper case 1 (60 s task):

- *target*: ±10 % mass, ±20 % inertia, ±5 % thrust gain (uniform), a 1 m/s mean wind
  along x with moderate gusts (Dryden, σ = 0.5 m/s) and a 10 ms measurement delay:
  the lower end of the 95 % Wilson interval of the landing probability ≥ 95 %;
- the same rows without wind, and with the altitude weight Θ[y1] re-tuned (×10), to
  show which factor decides and what a design change buys;
- the design change that meets it (docs/robustness.md): ``control.disturbance_observer``
  = 30 rad/s with ``control.lateral = "stabilized"`` (the gusts' cross-wind part blows an
  unstabilized y off the plate), default gains; and the same at 20 rad/s with
  ``control.lock_gain`` 1.

Printed per row: runs, landed / missed (off the plate) / no touchdown / diverged, p̂ with
the Wilson interval, the median and 95th-percentile offset and relative speed, the factor
of largest Spearman rank correlation with failure, and the wall time. The inertia error
enters only the rigid-body plant, so ``--plant rigid_body`` is the default here.

Nominal: paper case 1 without uncertainty, with and without the observer, both
strategies: touchdown time, offset and relative speed.

Throughput: the 60 s task (to touchdown, as the sweep runs it) on one process, timed over
``--single`` runs, against ``--throughput-n`` (1000) runs on the process pool, for the
design-change row (its runs end at touchdown) and for the target row without it (no run
touches down, so each runs the full 60 s): s per run each, the ratio, the wall time of
the 1000 runs (goal ≤ 60 s) and the bound (one-process s/run × 1000 / workers). The load
average is printed before and after: the machine is shared. Exit code 1 when the target
is missed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import sys
import time

TARGET_LOWER = 0.95
THROUGHPUT_GOAL = 60.0     # s for 1000 runs
MODERATE_GUST = 0.5        # m/s, σ of the horizontal Dryden gust (docs/robustness.md)
SPREAD = {"mass_error": 0.1, "inertia_error": 0.2, "thrust_gain_error": 0.05}


OBSERVER = 30.0            # rad/s, control.disturbance_observer of the design change


def _observed(s, observer: float = OBSERVER, lock_gain: float | None = None):
    ctl = dataclasses.replace(s.control, disturbance_observer=observer, lateral="stabilized")
    if lock_gain is not None:
        ctl = dataclasses.replace(ctl, lock_gain=lock_gain)
    return s.replace(control=ctl)


def _rows(plant: str):
    import orbitland_viz as ov
    from orbitland_viz.scenario import Uncertainty

    base = ov.presets.get("paper-case1").with_values("control.landing", "phase-locked")
    base = base.with_values("sim.plant", plant)
    windy = Uncertainty(wind_mean=(1.0, 0.0, 0.0), wind_gust_intensity=MODERATE_GUST,
                        measurement_delay=0.01)
    calm = Uncertainty(measurement_delay=0.01)
    theta = list(base.gains.theta)
    theta[1] *= 10
    retuned = dataclasses.replace(base.gains, theta=tuple(theta))
    return [
        ("target: errors + 1 m/s wind + gusts + 10 ms", base.replace(uncertainty=windy)),
        ("errors + 10 ms delay, no wind", base.replace(uncertainty=calm)),
        ("errors + 10 ms, no wind, Θ[y1] ×10", base.replace(uncertainty=calm, gains=retuned)),
        ("target with Θ[y1] ×10", base.replace(uncertainty=windy, gains=retuned)),
        ("target, observer 30 rad/s + lateral", _observed(base.replace(uncertainty=windy))),
        ("target, observer 20 rad/s + lateral, k 1",
         _observed(base.replace(uncertainty=windy), 20.0, 1.0)),
    ]


def _nominal(plant: str) -> list[str]:
    """Paper case 1 without uncertainty: the touchdown with and without the observer."""
    import orbitland_viz as ov

    lines = []
    for strategy in ("paper", "phase-locked"):
        s0 = ov.presets.get("paper-case1").with_values("control.landing", strategy)
        s0 = s0.with_values("sim.plant", plant)
        for label, s in (("without", s0), ("observer 30", _observed(s0).replace(
                control=dataclasses.replace(_observed(s0).control, lateral="ignored")))):
            td = ov.run(s).metrics.touchdown
            lines.append(f"nominal {strategy:12s} {label:12s}: " + (
                "no touchdown" if td is None else
                f"t {td.time:.3f} s, offset {1e3 * (td.offset_x**2 + td.offset_y**2)**0.5:.2f} "
                f"mm, rel. speed {td.rel_speed:.4f} m/s, landed {td.landed}"))
    return lines


def _children_cpu() -> float:
    """User + system CPU time of the reaped child processes (the pool's workers), s."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _uptime() -> str:
    return "load average " + "/".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="runs per row (default 200)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--plant", default="rigid_body", choices=("model28", "rigid_body"))
    ap.add_argument("--single", type=int, default=20, help="runs timed on one process")
    ap.add_argument("--throughput-n", type=int, default=1000, help="runs timed on the pool")
    ap.add_argument("--throughput-only", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    import orbitland_viz as ov
    from orbitland_viz import basin, montecarlo

    workers = args.workers or basin.default_workers()
    rows = _rows(args.plant)
    print(f"plant {args.plant}, {workers} workers, {os.cpu_count()} cores, load average "
          f"{'/'.join(f'{x:.1f}' for x in os.getloadavg())}")
    for _, s in rows:
        ov.design(s)                                  # designs cached before the clocks
    out = {"plant": args.plant, "workers": workers, "rows": []}
    missed = False
    if not args.throughput_only:
        for name, s in rows:
            res = montecarlo.run(s, SPREAD, args.n, seed=0, workers=workers)
            p, lo, hi = res.landing_probability()
            q = res.quantiles((0.5, 0.95))
            c = res.counts()
            row = {"row": name, "runs": res.n, **c, "p": p, "wilson95": [lo, hi],
                   "offset_q50_mm": 1e3 * q["offset_m"]["q50"],
                   "offset_q95_mm": 1e3 * q["offset_m"]["q95"],
                   "rel_speed_q50": q["rel_speed_m_s"]["q50"],
                   "rel_speed_q95": q["rel_speed_m_s"]["q95"],
                   "most_sensitive": res.most_sensitive(), "elapsed_s": res.elapsed}
            out["rows"].append(row)
            print(f"{name:46s} {res.n:5d} runs  landed {c['landed']:5d} missed {c['missed']:5d} "
                  f"no touchdown {c['no touchdown']:5d} diverged {c['diverged']:4d}  "
                  f"p {100 * p:5.1f}% [{100 * lo:5.1f}, {100 * hi:5.1f}]  offset q50/q95 "
                  f"{row['offset_q50_mm']:.1f}/"
                  f"{row['offset_q95_mm']:.1f} mm  speed q50/q95 {row['rel_speed_q50']:.3f}/"
                  f"{row['rel_speed_q95']:.3f} m/s  most sensitive {row['most_sensitive']}  "
                  f"{res.elapsed:.1f} s")
            if name.startswith("target, observer 30"):
                missed = lo < TARGET_LOWER
        print(f"target with the design change (lower Wilson bound ≥ "
              f"{100 * TARGET_LOWER:.0f} %): {'MISSED' if missed else 'met'}")
        for line in _nominal(args.plant):
            print(line)

    # --- throughput ------------------------------------------------------------------------
    out["throughput"] = []
    for name, s in (rows[4], rows[0]):
        montecarlo.run(s, SPREAD, 2, seed=9, workers=1)        # this process's numba warm
        t0, c0 = time.perf_counter(), time.process_time()
        montecarlo.run(s, SPREAD, args.single, seed=1, workers=1)
        single = (time.perf_counter() - t0) / args.single
        single_cpu = (time.process_time() - c0) / args.single
        before = _uptime()
        t0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu()
        res = montecarlo.run(s, SPREAD, args.throughput_n, seed=2, workers=workers)
        wall = time.perf_counter() - t0
        # the workers' CPU time (reaped when the pool shut down) and this process's
        pool_cpu = (_children_cpu() - k0 + time.process_time() - c0) / args.throughput_n
        pool = wall / args.throughput_n
        per_1000 = 1000 * pool
        bound = 1000 * single / workers
        idle = 1000 * pool_cpu / workers
        out["throughput"].append({"row": name, "single_s_per_run": single,
                                  "pool_s_per_run": pool, "speedup": single / pool,
                                  "wall_s": wall, "s_per_1000_runs": per_1000,
                                  "bound_s_per_1000": bound, "landed": res.counts()["landed"],
                                  "single_cpu_s_per_run": single_cpu,
                                  "pool_cpu_s_per_run": pool_cpu,
                                  "idle_estimate_s_per_1000": idle,
                                  "load_before": before, "load_after": _uptime()})
        print(f"throughput [{name}]: one process {single:.4f} s/run; pool of {workers}: "
              f"{args.throughput_n} runs in {wall:.1f} s = {pool:.4f} s/run, ×"
              f"{single / pool:.2f}; 1000 runs ≈ {per_1000:.1f} s (goal ≤ "
              f"{THROUGHPUT_GOAL:.0f} s: {'met' if per_1000 <= THROUGHPUT_GOAL else 'MISSED'}; "
              f"bound 1000 × one-process / {workers} = {bound:.1f} s); landed "
              f"{res.counts()['landed']}; {before} → {_uptime()}")
        print(f"  CPU time per run: one process {single_cpu:.4f} s, pool {pool_cpu:.4f} s "
              f"(workers + this process) → on {workers} idle cores 1000 runs ≈ {idle:.1f} s "
              f"(goal ≤ {THROUGHPUT_GOAL:.0f} s: "
              f"{'met' if idle <= THROUGHPUT_GOAL else 'MISSED'})")
    if args.json:
        print(json.dumps(out, indent=2, default=float))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
