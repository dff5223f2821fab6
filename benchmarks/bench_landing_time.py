"""Issue 18's benchmark: does ``phase-locked`` land within the task, from anywhere?

    nice .venv/bin/python benchmarks/bench_landing_time.py [--workers N] [--platforms] [--json]

Paper case 1 with only x(0), ẋ(0) varied, on the issue's two maps:

- A: 21×21 over [−1, 1] m × [−1, 1] m/s with the preset's 60 s task;
- B: 11×11 over [−2, 2] m × [−2, 2] m/s with a 90 s task.

Each map is run with two schemes of the same strategy, in the same run:

- *before*: the scheme before issue 18, the baseline. The plan holds the start altitude
  until the phase is locked, then runs the whole 40 s ramp (``control.lock_hold_height``
  up to the start altitude gives exactly that plan: same touchdown times as the old code);
- *after*: the default. The ramp starts at ``task.ramp_start`` while the phase locks and
  waits 0.25 m above the plate until it is locked.

Every start runs to the end of the task and is classified as ``orbitland_viz.run`` does.
Printed per map and scheme: the outcomes (landed, touched down off the plate, never
descended, diverged), the median offset, the time to land (median and 95th percentile over
every start, "never" where more than that share did not land, and over the landed starts),
when the phase locked, the touchdown phase error and relative speed, whether every
touchdown was locked, the largest tilt and |ε|, and the wall and CPU time of the sweep.
The ratio after/before of the median time to land closes each map.

``--platforms`` adds 7×7 maps over [−1, 1]² for three other platforms, each with its
``landing.recommended_duration``, both strategies. ``--energy-bounds`` adds map B for
other values of ``control.lock_energy_bound`` (the bound on I fed to the LQR).

Goals (issue 18), on *after*: A lands from ≥ 95 % of the starts with a median offset
≤ 1 cm; B lands from ≥ 95 % with none diverged; every touchdown locked. Exit code 1 when
one is missed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import resource
import sys
import time

import numpy as np

LANDED_GOAL = 0.95
OFFSET_GOAL = 0.01     # m

MAPS = {
    "A": {"grid": 21, "span": 1.0, "duration": None},     # None: the preset's 60 s
    "B": {"grid": 11, "span": 2.0, "duration": 90.0},
}


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _fmt_t(v: float) -> str:
    return "never" if math.isinf(v) else ("n/a" if math.isnan(v) else f"{v:.1f} s")


def measure(res, wall: float, cpu: float) -> dict:
    """The figures of one map."""
    from orbitland_viz import basin

    down = np.isfinite(res.touchdown_time)
    locks = res.lock_time[np.isfinite(res.lock_time)]
    return {
        **res.summary(), "wall_s": wall, "cpu_s": cpu,
        "lock_time_median_s": float(np.median(locks)) if locks.size else math.nan,
        "lock_time_p95_s": float(np.quantile(locks, 0.95)) if locks.size else math.nan,
        "lock_time_max_s": float(locks.max()) if locks.size else math.nan,
        "never_locked": int(np.sum(~np.isfinite(res.lock_time))),
        "touchdown_phase_error_max_deg": float(np.max(np.abs(
            res.touchdown_phase_error[down]))) if down.any() else math.nan,
        "touchdown_rel_speed_max": float(np.max(res.touchdown_rel_speed[down]))
        if down.any() else math.nan,
        "touchdowns_locked": f"{int(np.sum(res.touchdown_locked[down]))}/{int(down.sum())}",
        "all_touchdowns_locked": bool(np.all(res.touchdown_locked[down])),
        "max_tilt_deg": float(np.nanmax(res.max_tilt)),
        "max_modulation": float(np.nanmax(res.max_modulation)),
        "max_offset_m": float(np.max(res.offset[res.status == basin.LANDED]))
        if np.any(res.status == basin.LANDED) else math.nan,
    }


ROWS = [
    ("landed", "landed", lambda v: f"{v:d}"),
    ("touched down off the plate", "missed", lambda v: f"{v:d}"),
    ("never descended", "no touchdown", lambda v: f"{v:d}"),
    ("diverged", "diverged", lambda v: f"{v:d}"),
    ("landed fraction", "landed_fraction", lambda v: f"{100 * v:.1f} %"),
    ("median offset (landed)", "median_offset_m", lambda v: f"{1e3 * v:.2f} mm"),
    ("largest offset (landed)", "max_offset_m", lambda v: f"{1e3 * v:.2f} mm"),
    ("time to land, median", "time_to_land_median_s", _fmt_t),
    ("time to land, p95", "time_to_land_p95_s", _fmt_t),
    ("  landed only: median", "time_to_land_landed_median_s", _fmt_t),
    ("  landed only: p95", "time_to_land_landed_p95_s", _fmt_t),
    ("locked at, median", "lock_time_median_s", _fmt_t),
    ("locked at, p95", "lock_time_p95_s", _fmt_t),
    ("locked at, latest", "lock_time_max_s", _fmt_t),
    ("never locked", "never_locked", lambda v: f"{v:d}"),
    ("touchdowns locked", "touchdowns_locked", str),
    ("|phase error| at touchdown", "touchdown_phase_error_max_deg", lambda v: f"≤ {v:.2f}°"),
    ("relative speed at touchdown", "touchdown_rel_speed_max", lambda v: f"≤ {v:.4f} m/s"),
    ("largest tilt |φ|, |θ|", "max_tilt_deg", lambda v: f"{v:.1f}°"),
    ("largest |ε|", "max_modulation", lambda v: f"{v:.3f}"),
    ("NaN runs", "nan_runs", lambda v: f"{v:d}"),
    ("wall time", "wall_s", lambda v: f"{v:.1f} s"),
    ("CPU time (all workers)", "cpu_s", lambda v: f"{v:.1f} s"),
]


def _table(cols: dict[str, dict]) -> None:
    names = list(cols)
    print(f"  {'':30s}" + "".join(f"{n:>16s}" for n in names))
    for label, key, fmt in ROWS:
        print(f"  {label:30s}" + "".join(f"{fmt(cols[n][key]):>16s}" for n in names))


def _platforms(workers: int) -> list[dict]:
    """7×7 maps over [−1, 1]² for other platforms, each with its recommended duration."""
    import orbitland_viz as ov
    from orbitland_viz import basin, landing

    out = []
    base = ov.presets.get("paper-case1")
    for period, amp in ((5.0, 0.5), (3.0, 0.3), (8.0, 0.5), (5.0, 1.0)):
        s = base.replace(platform=dataclasses.replace(base.platform, period=period,
                                                      amplitude=amp))
        locked = s.with_values("control.landing", "phase-locked")
        duration = landing.recommended_duration(locked)
        d = ov.design(s)
        row = {"period": period, "amplitude": amp, "duration": duration}
        for strategy in ("paper", "phase-locked"):
            res = basin.sweep(s, strategy=strategy, grid=7, duration=duration,
                              workers=workers, design_result=d)
            row[strategy] = {**res.summary(), "ascii": res.ascii()}
        out.append(row)
        pl, pa = row["phase-locked"], row["paper"]
        t = pl["time_to_land_p95_s"]
        print(f"  T = {period:g} s, A = {amp:g} m, {duration:g} s: paper landed "
              f"{pa['landed']}/49, diverged {pa['diverged']}; phase-locked landed "
              f"{pl['landed']}/49, diverged {pl['diverged']}, never descended "
              f"{pl['no touchdown']}, median offset {1e3 * pl['median_offset_m']:.1f} mm, "
              f"time to land p95 {_fmt_t(t)}")
    return out


def _energy_bounds(s, d, workers: int) -> list[dict]:
    from orbitland_viz import basin

    m = MAPS["B"]
    out = []
    for bound in (0.25, 1.0, 2.5, 3.8, 7.6, 100.0):
        res = basin.sweep(s.with_values("control.lock_energy_bound", bound), grid=m["grid"],
                          x_range=(-m["span"], m["span"]), xdot_range=(-m["span"], m["span"]),
                          duration=m["duration"], workers=workers, design_result=d)
        row = {"bound": bound, **measure(res, math.nan, math.nan)}
        out.append(row)
        print(f"  {bound:6g}: landed {row['landed']}/{res.n_starts}, never descended "
              f"{row['no touchdown']}, diverged {row['diverged']}, time to land median "
              f"{_fmt_t(row['time_to_land_median_s'])}, p95 {_fmt_t(row['time_to_land_p95_s'])}"
              f", latest lock {_fmt_t(row['lock_time_max_s'])}, largest tilt "
              f"{row['max_tilt_deg']:.1f}°")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--platforms", action="store_true",
                    help="also 7×7 maps of three other platforms")
    ap.add_argument("--energy-bounds", action="store_true",
                    help="also map B for other bounds on I (control.lock_energy_bound)")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON too")
    args = ap.parse_args(argv)

    import orbitland_viz as ov
    from orbitland_viz import basin

    s = ov.presets.get("paper-case1").with_values("control.landing", "phase-locked")
    drop = s.task.start_altitude - s.task.landing_altitude
    schemes = {"before": s.with_values("control.lock_hold_height", drop), "after": s}
    d = ov.design(s)
    workers = args.workers or basin.default_workers()
    print(f"phase-locked landing time, paper case 1, {workers} worker(s) on "
          f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f}")
    print(f"  before: hold {drop:g} m above the plate (the start altitude) until locked; "
          f"after: hold {s.control.lock_hold_height:g} m above it")
    out: dict = {}
    for name, m in MAPS.items():
        duration = m["duration"] or s.task.duration
        print(f"\nmap {name}: {m['grid']}×{m['grid']} over [−{m['span']:g}, "
              f"{m['span']:g}]², {duration:g} s task")
        cols = {}
        for scheme, sc in schemes.items():
            c0, w0 = _cpu(), time.perf_counter()
            res = basin.sweep(sc, grid=m["grid"], x_range=(-m["span"], m["span"]),
                              xdot_range=(-m["span"], m["span"]), duration=duration,
                              workers=workers, design_result=d)
            cols[scheme] = measure(res, time.perf_counter() - w0, _cpu() - c0)
        _table(cols)
        b, a = cols["before"]["time_to_land_median_s"], cols["after"]["time_to_land_median_s"]
        print(f"  median time to land, after / before: {a:.1f} / {b:.1f} s = {a / b:.2f}")
        out[name] = cols
    a, b = out["A"]["after"], out["B"]["after"]
    goals = {
        f"A lands ≥ {100 * LANDED_GOAL:.0f} %": a["landed_fraction"] >= LANDED_GOAL,
        f"A median offset ≤ {1e3 * OFFSET_GOAL:.0f} mm": a["median_offset_m"] <= OFFSET_GOAL,
        f"B lands ≥ {100 * LANDED_GOAL:.0f} %": b["landed_fraction"] >= LANDED_GOAL,
        "B none diverged": b["diverged"] == 0,
        "every touchdown locked": a["all_touchdowns_locked"] and b["all_touchdowns_locked"],
    }
    print("\n  goals (after): " + "; ".join(f"{k}: {'PASS' if v else 'FAIL'}"
                                           for k, v in goals.items()))
    if args.platforms:
        print("\nother platforms, 7×7 over [−1, 1]², recommended duration:")
        out["platforms"] = _platforms(workers)
    if args.energy_bounds:
        print("\nmap B for other bounds on I (× gνA²):")
        out["energy_bounds"] = _energy_bounds(s, d, workers)
    if args.json:
        print(json.dumps(out, indent=2, default=float))
    return 0 if all(goals.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
