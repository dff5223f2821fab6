"""The sweep of the accepted set of harmonic plate motions (issue 29, docs/harmonics.md §6):
every motion the Scenario accepts must land with ``phase-locked``.

    .venv/bin/python benchmarks/bench_harmonics_sweep.py [--periods 5 3 8] [--ks 2 3 4 5 6 7 8]
        [--amplitudes 8] [--phases 8] [--random 50] [--grid 7] [--workers 1] [--png DIR]
        [--maps 5 8]
        [--jsonl FILE] [--report FILE [--markdown]]

Motions: single harmonics k over ``--amplitudes`` amplitudes from 1 % of A_λ to the tilt
cap (geometric steps) and ``--phases`` phases over [0, 2π); ``--random`` seeded random
two-harmonic motions; all on each period. Each motion is validated by the Scenario
(refused: counted with its reason), and each accepted one swept over the grid×grid map of
(x0, ẋ0) ∈ [−1, 1]² for 90 s (stopped at touchdown). "Accepted means it lands": landed
≥ 95 % and median offset ≤ 1 cm. Printed per k: accepted / landed / refused, and every
accepted motion that did not land, and the latest first lock against the lock's own bound.
``--png DIR`` writes one map per k for each period of ``--maps`` (default 5 and 8 s; A_k
against ϑ_k, coloured by outcome; :func:`map_name`). ``--jsonl FILE`` appends each
motion's outcome as it is judged (a long sweep keeps what it has done; a motion already in
FILE is not run again), ``--report FILE`` prints the table and draws the maps from such a file alone
(``--markdown``: the counts as one markdown table, a column per period).
Exit code 1 when an accepted motion did not land.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np

from orbitland_viz import basin
from orbitland_viz.pipeline import DesignError
from orbitland_viz.scenario import MAX_TILT_DEG, Control, Platform, Scenario, ScenarioError, Task

A = 0.5
PH = math.pi / 4
LANDED_GOAL = 0.95
OFFSET_GOAL = 0.01
REFUSED, LANDS, FAILS = "refused", "lands", "fails"


@dataclass(frozen=True)
class Outcome:
    period: float
    harmonics: tuple
    verdict: str
    landed: float = math.nan
    median_offset: float = math.nan
    reason: str = ""
    #: the latest first lock over the starts that locked, s (NaN: refused, none locked, or
    #: a file written before it was kept)
    latest_lock: float = math.nan


def amplitude_cap(k: int, period: float) -> float:
    """A_k at which the k-th harmonic alone in phase with the fundamental's acceleration
    reaches the tilt cap: (1 + k²A_k/A_λ)·ν·A_λ = tan 30°."""
    nu = (2 * math.pi / period) ** 2 / 9.80665
    return (math.tan(math.radians(MAX_TILT_DEG)) / nu - A) / k**2


def single_motions(ks, n_amp: int, n_phase: int, period: float) -> list[tuple]:
    out = []
    for k in ks:
        cap = amplitude_cap(k, period)
        for a in np.geomspace(0.01 * A, cap, n_amp):
            for ph in np.arange(n_phase) * (2 * math.pi / n_phase):
                out.append(((k, float(a), float(ph)),))
    return out


def random_motions(n: int, period: float, seed: int = 29) -> list[tuple]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        k1, k2 = sorted(rng.choice(np.arange(2, 9), 2, replace=False))
        # log-uniform from 1 % of A_λ to half the tilt cap: two rows at 0.6 of the cap
        # (uniform) were all refused, the sum flattening or bending too much
        out.append(tuple((int(k), float(math.exp(rng.uniform(
            math.log(0.01 * A), math.log(0.5 * amplitude_cap(k, period))))),
            float(rng.uniform(0, 2 * math.pi))) for k in (k1, k2)))
    return out


def judge(harmonics: tuple, period: float, grid: int = 7, workers: int = 1,
          duration: float = 90.0) -> Outcome:
    """Validate the motion; sweep it if accepted; the verdict."""
    try:
        s = Scenario(platform=Platform(period=period, harmonics=harmonics),
                     control=Control(landing="phase-locked"), task=Task(duration=duration))
    except ScenarioError as exc:
        return Outcome(period, harmonics, REFUSED, reason=str(exc))
    try:
        res = basin.sweep(s, grid=grid, duration=duration, workers=workers,
                          stop_at_touchdown=True)
    except DesignError as exc:      # accepted, then the design failed: the worst outcome
        return Outcome(period, harmonics, FAILS, 0.0, math.nan, reason=str(exc))
    ok = res.landed_fraction >= LANDED_GOAL and res.median_offset <= OFFSET_GOAL
    locks = res.lock_time[np.isfinite(res.lock_time)]
    return Outcome(period, harmonics, LANDS if ok else FAILS, res.landed_fraction,
                   res.median_offset, latest_lock=float(locks.max()) if locks.size else math.nan)


#: The Scenario's refusals by what they say (scenario.py, turning_points.unflyable), and
#: how the maps draw them.
REFUSAL_KINDS = (("maxima and", "more than one max"), ("too flat", "flat turning points"),
                 ("too uneven", "dawdles mid-stroke"), ("bends the tilt", "bends too fast"),
                 ("°", "tilt cap"))
REFUSAL_STYLES = {"more than one max": ("0.35", "x"), "flat turning points": ("tab:blue", "v"),
                  "dawdles mid-stroke": ("tab:purple", "D"), "bends too fast": ("tab:orange", "^"),
                  "tilt cap": ("0.7", "s"), "other": ("k", "+")}


def refusal_kind(o: Outcome) -> str:
    return next((kind for words, kind in REFUSAL_KINDS if words in o.reason), "other")


def save_maps(outcomes: list[Outcome], folder: str, period: float, grid: int,
              planned: Counter | None = None) -> None:
    """One PNG per k: A_k (log) against ϑ_k, coloured by outcome; the title says how many
    of the ``planned`` motions were run where not all were."""
    import matplotlib
    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt
    colours = {LANDS: ("accepted, landed", "tab:green"),
               FAILS: ("accepted, did not land", "tab:red")}
    Path(folder).mkdir(parents=True, exist_ok=True)
    by_k: dict[int, list[Outcome]] = {}
    for o in outcomes:
        if o.period == period and len(o.harmonics) == 1:
            by_k.setdefault(o.harmonics[0][0], []).append(o)
    for k, rows in by_k.items():
        fig, ax = plt.subplots(figsize=(6.2, 3.6))
        groups = [(label, c, "s", [o for o in rows if o.verdict == verdict])
                  for verdict, (label, c) in colours.items()]
        for why, (c, m) in REFUSAL_STYLES.items():
            groups.append((f"refused: {why}", c, m,
                           [o for o in rows if o.verdict == REFUSED and refusal_kind(o) == why]))
        for label, c, m, sel in groups:
            ax.scatter([math.degrees(o.harmonics[0][2]) for o in sel],
                       [o.harmonics[0][1] / A for o in sel], c=c, s=60, marker=m,
                       label=f"{label} ({len(sel)})")
        ax.axvline(math.degrees((k * PH) % (2 * math.pi)), c="k", lw=0.6, ls=":")
        ax.axvline(math.degrees((k * PH + math.pi) % (2 * math.pi)), c="k", lw=0.6, ls="--")
        ax.set_yscale("log")
        ax.set_xlabel(f"ϑ_{k} (deg); dotted k·ϑ_λ, dashed k·ϑ_λ + π")
        ax.set_ylabel(f"A_{k} / A_λ")
        want = planned[(f"k = {k}", period)] if planned else len(rows)
        part = f" ({len(rows)} of {want} run)" if len(rows) < want else ""
        ax.set_title(f"k = {k}, T = {period:g} s, phase-locked, {grid}×{grid} starts{part}")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.tight_layout()
        fig.savefig(Path(folder) / map_name(k, period), dpi=90)
        plt.close(fig)


def map_name(k: int, period: float) -> str:
    """The map's file: harmonics_map_k{k}.png on the paper's plate, else …_T{period}.png."""
    return f"harmonics_map_k{k}.png" if period == 5.0 else f"harmonics_map_k{k}_T{period:g}.png"


def lock_bound(period: float) -> float:
    """The phase lock's own bound on when the slowest start has locked, s
    (landing.lock_time_bound: the saturated pull-in from half a period out of phase, three
    time constants of the phase loop, the dwell), on the paper's plate with this period."""
    from orbitland_viz import landing
    s = Scenario(platform=Platform(period=period), control=Control(landing="phase-locked"))
    return landing.lock_time_bound(landing.PhaseLockParams.from_scenario(s))


def _key(period: float, harmonics: tuple) -> str:
    return json.dumps([period, [list(h) for h in harmonics]])


def load(path: str) -> dict[str, Outcome]:
    """The outcomes already in a --jsonl file, by motion."""
    from pathlib import Path
    out = {}
    if Path(path).exists():
        for line in Path(path).read_text().splitlines():
            if line.strip():
                d = json.loads(line)
                o = Outcome(d["period"], tuple(tuple(h) for h in d["harmonics"]), d["verdict"],
                            d["landed"], d["median_offset"], d["reason"],
                            d.get("latest_lock", math.nan))
                out[_key(o.period, o.harmonics)] = o
    return out


def report(period: float, outcomes: list[Outcome], seconds: float) -> int:
    """Print the counts per k and every accepted motion that did not land; their number."""
    counts: dict[str, Counter] = {}
    kinds: Counter = Counter()
    for o in outcomes:
        key = f"k={o.harmonics[0][0]}" if len(o.harmonics) == 1 else "two"
        counts.setdefault(key, Counter())[o.verdict] += 1
        if o.verdict == REFUSED:
            kinds[refusal_kind(o)] += 1
    print(f"T = {period:g} s ({seconds:.0f} s)")
    for key, c in counts.items():
        acc = c[LANDS] + c[FAILS]
        print(f"  {key:5s} accepted {acc:3d}  landed {c[LANDS]:3d}  refused {c[REFUSED]:3d}")
    print("  refused: " + ", ".join(f"{n} {kind}" for kind, n in kinds.most_common()))
    timed = [o for o in outcomes if math.isfinite(o.latest_lock)]
    if timed:
        last = max(timed, key=lambda o: o.latest_lock)
        late = sum(o.latest_lock > lock_bound(period) for o in timed)
        print(f"  latest first lock {last.latest_lock:.1f} s ({last.harmonics}); the lock's "
              f"bound {lock_bound(period):.1f} s, passed by {late} of {len(timed)} motions")
    bad = 0
    for o in outcomes:
        if o.verdict == FAILS:
            bad += 1
            print(f"  ACCEPTED BUT DID NOT LAND: {o.harmonics} landed {o.landed:.0%} "
                  f"median {100 * o.median_offset:.2f} cm, latest lock {o.latest_lock:.1f} s "
                  f"{o.reason}", flush=True)
    return bad


def _row(harmonics: tuple) -> str:
    return f"k = {harmonics[0][0]}" if len(harmonics) == 1 else "two harmonics"


def markdown(by_period: dict[float, list[Outcome]], planned: Counter) -> str:
    """The accepted / landed / refused counts per k (rows) and period (columns); a cell
    of which only part was run says how many of its ``planned`` motions were."""
    keys = [f"k = {k}" for k in range(2, 9)] + ["two harmonics"]
    cells: dict[tuple[str, float], Counter] = {}
    for period, outcomes in by_period.items():
        for o in outcomes:
            cells.setdefault((_row(o.harmonics), period), Counter())[o.verdict] += 1
    head = " | ".join(f"T = {p:g} s" for p in by_period)
    lines = [f"| motions | {head} |", "|---|" + "---|" * len(by_period)]
    for key in keys:
        row = []
        for p in by_period:
            c = cells.get((key, p), Counter())
            done = sum(c.values())
            part = f" ({done} of {planned[(key, p)]} run)" if done < planned[(key, p)] else ""
            row.append(f"{c[LANDS] + c[FAILS]} / {c[LANDS]} / {c[REFUSED]}{part}" if c
                       else "not run")
        lines.append(f"| {key} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=float, nargs="+", default=[5.0, 3.0, 8.0])
    ap.add_argument("--ks", type=int, nargs="+", default=list(range(2, 9)))
    ap.add_argument("--amplitudes", type=int, default=8)
    ap.add_argument("--phases", type=int, default=8)
    ap.add_argument("--random", type=int, default=50)
    ap.add_argument("--grid", type=int, default=7)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--png", default="")
    ap.add_argument("--maps", type=float, nargs="+", default=[5.0, 8.0],
                    help="the periods whose maps --png draws (docs/img holds T = 5 and 8 s)")
    ap.add_argument("--jsonl", default="")
    ap.add_argument("--report", default="")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args(argv)
    done = load(a.report or a.jsonl) if (a.report or a.jsonl) else {}
    bad = 0
    by_period: dict[float, list[Outcome]] = {}
    planned: Counter = Counter()
    for period in a.periods:
        t0 = time.perf_counter()
        motions = (single_motions(a.ks, a.amplitudes, a.phases, period)
                   + random_motions(a.random, period))
        planned.update((_row(h), period) for h in motions)
        outcomes = []
        for h in motions:
            o = done.get(_key(period, h))
            if o is None and a.report:
                continue
            if o is None:
                o = judge(h, period, a.grid, a.workers)
                if a.jsonl:
                    with open(a.jsonl, "a") as f:
                        f.write(json.dumps(dict(period=period, harmonics=h, verdict=o.verdict,
                                                landed=o.landed, median_offset=o.median_offset,
                                                reason=o.reason, latest_lock=o.latest_lock))
                            + "\n")
            outcomes.append(o)
        by_period[period] = outcomes
        bad += report(period, outcomes, time.perf_counter() - t0)
        if a.png and period in a.maps:
            save_maps(outcomes, a.png, period, a.grid, planned)
    if a.markdown:
        print(markdown(by_period, planned))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
