"""Landing on a ship deck in a sea state (issue 28 §5, docs/deck.md): the targets of the
presets ``ship-deck-ss3`` and ``ship-deck-ss4`` over many sea seeds.

    nice -n 10 .venv/bin/python benchmarks/bench_ship_deck.py [--seeds 200] [--workers N]
                                                             [--preset ship-deck-ss4 ...]

Each preset runs once per sea seed 0 .. seeds−1 (``orbitland_viz.sea_sweep``), with its
strategy (``control.deck_timing = "predicted"``: hold the clearance until a quiet window
is predicted) and, in the same run on the same seeds, the baseline ``"on-arrival"``,
which goes down as soon as it is locked, with no prediction. Every touchdown is judged
against the deck where it is; a hard landing (faster than ``task.touchdown_speed_limit``
or on a deck tilted past ``task.deck_tilt_limit``) is not a landing, nor is a sea seed
whose deck the scenario refuses (it would dip to the ground, the sea surface at rest,
during the task).

Printed per preset and strategy: landed / hard / no touchdown, the landing probability
with its two-sided 95 % Wilson interval, the sink rate's p95 and max, the deck's tilt at
touchdown (p95, max), the wait's median and p95, the wall time. Targets (exit code 1 if
the predicted strategy misses one): Wilson lower bound ≥ 95 %, sink rate p95 ≤ 0.5 m/s,
deck tilt at touchdown ≤ 3° (the largest), median wait ≤ 30 s.
"""

from __future__ import annotations

import argparse
import sys

from orbitland_viz import presets, sea_sweep

LANDED_GOAL = 0.95        # the Wilson lower bound
SINK_P95_GOAL = 0.5       # m/s
TILT_GOAL = 3.0           # deg, the largest at touchdown
WAIT_MEDIAN_GOAL = 30.0   # s
PRESETS = ("ship-deck-ss3", "ship-deck-ss4")
TIMINGS = ("predicted", "on-arrival")


def measure(name: str, seeds: int, workers: int | None) -> dict[str, dict[str, float]]:
    """{timing: summary} of preset ``name`` on sea seeds 0 .. seeds − 1."""
    base = presets.get(name)
    return {timing: sea_sweep.sweep(base, range(seeds), deck_timing=timing,
                                    workers=workers).summary() for timing in TIMINGS}


def misses(s: dict[str, float]) -> list[str]:
    """The targets that summary ``s`` misses, each with by how much."""
    out = []
    if not s["wilson_lower"] >= LANDED_GOAL:
        out.append(f"landing lower bound {100 * s['wilson_lower']:.1f} % < 95 %")
    if not s["sink_p95"] <= SINK_P95_GOAL:
        out.append(f"sink p95 {s['sink_p95']:.3f} m/s > {SINK_P95_GOAL} m/s")
    if not s["tilt_max"] <= TILT_GOAL:
        out.append(f"tilt max {s['tilt_max']:.2f}° > {TILT_GOAL}°")
    if not s["wait_median"] <= WAIT_MEDIAN_GOAL:
        out.append(f"median wait {s['wait_median']:.1f} s > {WAIT_MEDIAN_GOAL} s")
    return out


def line(timing: str, s: dict[str, float]) -> str:
    return (f"  {timing:>10}: landed {s['landed']}/{s['runs']} (p = {100 * s['p']:.1f} %, "
            f"95 % Wilson [{100 * s['wilson_lower']:.1f} %, {100 * s['wilson_upper']:.1f} %]),"
            f" hard {s['hard']}, no touchdown {s['no_touchdown']}, refused (the deck dips to "
            f"the sea) {s['refused']}; sink p95 "
            f"{s['sink_p95']:.3f} m/s (max {s['sink_max']:.3f}); tilt p95 "
            f"{s['tilt_p95']:.2f}° (max {s['tilt_max']:.2f}°); wait median "
            f"{s['wait_median']:.1f} s (p95 {s['wait_p95']:.1f}); {s['elapsed']:.0f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--preset", action="append", choices=PRESETS)
    args = ap.parse_args(argv)
    failed = False
    for name in args.preset or PRESETS:
        res = measure(name, args.seeds, args.workers)
        print(f"{name}, {args.seeds} sea seeds:")
        for timing in TIMINGS:
            print(line(timing, res[timing]))
        missed = misses(res["predicted"])
        base = misses(res["on-arrival"])
        print("  targets (predicted): " + ("all met" if not missed else "; ".join(missed)))
        print("  the baseline: " + ("meets them too" if not base else "; ".join(base)))
        failed |= bool(missed)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
