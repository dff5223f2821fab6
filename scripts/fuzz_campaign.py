"""A larger fuzz campaign than the test suite runs (issue 8).

    .venv/bin/python scripts/fuzz_campaign.py [--cases 2000] [--seed 8] [--report out.json]

Each case is a preset's dictionary with a few fields changed, many of them to hostile
values (wrong types, NaN and inf, huge and negative numbers, wrong lengths, nesting, extra
and missing keys, impossible combinations), sometimes sent through JSON text that is then
corrupted. The contract checked for every case:

- ``Scenario.from_dict``/``from_json`` either build a Scenario or raise ``ScenarioError``
  whose message starts with its field path;
- a Scenario either raises ``DesignError`` (a ScenarioError naming the group responsible)
  or runs to completion with a named status (ok, diverged, flipped, ground) within
  2 s of CPU time at the default control rate and duration (scaled by the step count);
- when the status is ``ok`` every array is finite.

Any other exception, or a broken contract, is a *violation*: it is printed with the
document that caused it, and the exit code is 1. The figures printed at the end: how many
cases, how many were rejected (by validation, by the design), how many ran (by status),
and the slowest run.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import random
import sys
import time
import traceback
from collections import Counter
from pathlib import Path

import numpy as np

import orbitland_viz as ov
from orbitland_viz.scenario import MAX_STEPS, Scenario, ScenarioError

STATUSES = ("ok", "diverged", "flipped", "ground")
RUN_BOUND_S = 2.0
#: ... plus this per interval of the Riccati grid the design needed (tests/test_hostile_input)
DESIGN_S_PER_INTERVAL = 1e-3
DEFAULT_STEPS = Scenario().n_steps

HOSTILE = [
    None, True, False, "", "5", "nan", "x" * 5000, [], {}, [1.0], [[0.1]], {"a": 1},
    math.nan, math.inf, -math.inf, 0, 0.0, -0.0, -1, -1e9, 1e9, 1e308, -1e308, 5e-324,
    10**30, 10**400, -(10**400), 2**32, 2**63, [0.1] * 100, [None] * 4, ["1"] * 9,
]


def _near(rng: random.Random, default):
    """A plausible value around a field's default (which may still be out of range)."""
    if isinstance(default, bool):
        return rng.random() < 0.5
    if isinstance(default, str):
        return rng.choice(["roll", "pitch", "time", "phase", "paper", "phase-locked", "yaw"])
    if isinstance(default, list):
        n = len(default) + (rng.choice([-1, 1]) if rng.random() < 0.05 else 0)
        return [d * 10 ** rng.uniform(-2, 2) for d in (default * 2)[:n]]
    if isinstance(default, int):
        return rng.choice([0, 1, 42, 2**32 - 1, rng.randrange(2**32)])
    r = rng.random()
    if r < 0.5:
        return default * 10 ** rng.uniform(-1.0, 1.0) * (-1 if rng.random() < 0.05 else 1)
    if r < 0.95:
        return default + rng.gauss(0.0, 0.5 * (1.0 + abs(default)))
    return rng.choice([0.0, -default, default * 1e6])


def _fields() -> list[tuple[str, str, object]]:
    return [(g, k, v) for g, kv in Scenario().to_dict().items() for k, v in kv.items()]


FIELDS = _fields()


def make_case(rng: random.Random):
    """(document or JSON text, description of what was done)."""
    name = rng.choice(ov.presets.names())
    doc = ov.presets.get(name).to_dict()
    what = [name]
    for group, key, default in rng.sample(FIELDS, rng.randint(1, 3)):
        hostile = rng.random() < 0.2
        doc[group][key] = copy.deepcopy(rng.choice(HOSTILE)) if hostile else _near(rng, default)
        what.append(f"{group}.{key}")
    r = rng.random()
    if r < 0.04:
        doc.pop(rng.choice(sorted(doc)))
        what.append("drop-group")
    elif r < 0.07:
        doc[rng.choice(sorted(doc))]["bogus"] = 1
        what.append("extra-key")
    elif r < 0.09:
        doc["bogus"] = {}
        what.append("extra-group")
    elif r < 0.11:
        doc[rng.choice(sorted(doc))] = rng.choice([None, [], "x", 3])
        what.append("group-not-object")
    elif r < 0.13:
        doc = rng.choice([None, [], "scenario", 3, [doc]])
        what.append("top-not-object")
    elif r < 0.18:   # each valid, together impossible or at the edge
        combo = rng.choice(["ramp-reversed", "ramp-empty", "tilt-edge", "steps-edge"])
        what.append(combo)
        if isinstance(doc, dict):
            if combo == "ramp-reversed":
                doc["task"]["ramp_start"], doc["task"]["ramp_end"] = 30.0, 20.0
            elif combo == "ramp-empty":
                doc["task"]["ramp_end"] = doc["task"]["ramp_start"]
            elif combo == "tilt-edge":
                nu = (2 * math.pi / 5.0) ** 2 / 9.81
                doc["platform"].update(period=5.0, amplitude=math.tan(math.radians(30)) / nu
                                       * rng.choice([0.999, 1.001]))
            else:
                rate = rng.choice([1000.0, 5000.0, 10_000.0])
                doc["sim"]["control_rate"] = rate
                doc["task"]["duration"] = MAX_STEPS / rate * rng.choice([0.999, 1.0, 1.001])
    if rng.random() < 0.2:       # through JSON text, sometimes corrupted
        try:
            text = json.dumps(doc).encode()
        except (TypeError, ValueError):
            return doc, what
        r = rng.random()
        if r < 0.15 and text:
            text = text[: rng.randrange(len(text))]
            what.append("json-truncated")
        elif r < 0.3 and text:
            i = rng.randrange(len(text))
            text = text[:i] + bytes([rng.randrange(256)]) + text[i + 1:]
            what.append("json-byte-flip")
        elif r < 0.35:
            text = b"[" * rng.randint(500, 30_000)
            what.append("json-deep")
        else:
            what.append("json")
        return text, what
    return doc, what


def check(case) -> dict:
    """Apply the contract to one case; return its record."""
    try:
        scenario = Scenario.from_json(case) if isinstance(case, bytes) else \
            Scenario.from_dict(case)
    except ScenarioError as exc:
        if not (exc.path and str(exc).startswith(exc.path + " = ")):
            return {"outcome": "violation", "error": f"message without path: {exc}"}
        return {"outcome": "rejected", "stage": "validation", "path": exc.path}
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        result = ov.run(scenario)
    except ov.DesignError as exc:
        wall = time.perf_counter() - w0
        if not str(exc).startswith(exc.path + ": "):
            return {"outcome": "violation", "error": f"design error without path: {exc}"}
        return {"outcome": "rejected", "stage": "design", "path": exc.path, "wall_s": wall}
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    rec = {"outcome": "ran", "status": result.status, "wall_s": wall, "cpu_s": cpu,
           "steps": scenario.n_steps, "design_s": result.timings["design_s"],
           "simulate_s": result.timings["simulate_s"]}
    problems = []
    if result.status not in STATUSES:
        problems.append(f"unnamed status {result.status!r}")
    if result.status == "ok":
        bad = [k for k, a in result.arrays().items() if not np.all(np.isfinite(a))]
        if bad:
            problems.append(f"status ok with non-finite arrays {bad}")
    bound = (RUN_BOUND_S * max(1.0, scenario.n_steps / DEFAULT_STEPS)
             + DESIGN_S_PER_INTERVAL * result.design.riccati.n_intervals)
    if cpu > bound:
        problems.append(f"run took {cpu:.2f} s CPU > {bound:.2f} s")
    if problems:
        rec.update(outcome="violation", error="; ".join(problems))
    return rec


def _describe(case) -> str:
    try:
        text = case.decode("utf-8", "replace") if isinstance(case, bytes) else json.dumps(case)
    except (TypeError, ValueError):
        text = repr(case)
    return text if len(text) < 600 else text[:600] + "..."


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=2000)
    p.add_argument("--seed", type=int, default=8)
    p.add_argument("--report", type=Path, help="write the figures and violations as JSON")
    p.add_argument("--max-seconds", type=float, default=600.0,
                   help="stop early after this much wall time (default 600)")
    args = p.parse_args(argv)

    rng = random.Random(args.seed)
    t_warm = time.perf_counter()
    ov.run(ov.presets.get("paper-case1"))        # compile the kernel before timing runs
    print(f"warm-up (numba compile or cache load, first design): "
          f"{time.perf_counter() - t_warm:.1f} s", flush=True)

    counts: Counter = Counter()
    by_status: Counter = Counter()
    by_path: Counter = Counter()
    violations: list[dict] = []
    slowest: dict = {"wall_s": 0.0}
    slowest_default = 0.0          # among runs of at most the default step count
    t0 = time.perf_counter()
    done = 0
    for i in range(args.cases):
        if time.perf_counter() - t0 > args.max_seconds:
            print(f"stopping after {i} cases: --max-seconds {args.max_seconds:g} reached")
            break
        case, what = make_case(rng)
        try:
            rec = check(case)
        except Exception as exc:  # exactly what the contract forbids
            rec = {"outcome": "violation",
                   "error": f"{type(exc).__name__}: {exc}",
                   "traceback": traceback.format_exc(limit=6)}
        done += 1
        if rec["outcome"] == "rejected":
            counts[f"rejected ({rec['stage']})"] += 1
            by_path[rec["path"].split("[")[0]] += 1
        elif rec["outcome"] == "ran":
            counts["ran"] += 1
            by_status[rec["status"]] += 1
        else:
            counts["violation"] += 1
            rec.update(case=_describe(case), what=what, index=i)
            violations.append(rec)
            print(f"VIOLATION #{i} ({', '.join(what)}): {rec['error']}\n  {rec['case']}",
                  flush=True)
        if rec["outcome"] == "ran" and rec["steps"] <= DEFAULT_STEPS:
            slowest_default = max(slowest_default, rec["wall_s"])
        if rec.get("wall_s", 0.0) > slowest["wall_s"] and rec["outcome"] != "violation":
            slowest = {**rec, "index": i, "what": what, "case": _describe(case)}
        if (i + 1) % 250 == 0:
            print(f"  {i + 1} cases, {time.perf_counter() - t0:.0f} s", flush=True)
    elapsed = time.perf_counter() - t0

    figures = {
        "cases": done,
        "rejected_validation": counts["rejected (validation)"],
        "rejected_design": counts["rejected (design)"],
        "ran": counts["ran"],
        "ran_by_status": dict(sorted(by_status.items())),
        "violations": counts["violation"],
        "slowest_run_s": round(slowest["wall_s"], 3),
        "slowest_run_at_most_default_steps_s": round(slowest_default, 3),
        "slowest_case": {k: slowest.get(k) for k in ("index", "what", "outcome", "status",
                                                     "steps", "design_s", "simulate_s")},
        "campaign_s": round(elapsed, 1),
        "seed": args.seed,
        "top_rejected_paths": dict(by_path.most_common(12)),
    }
    print(json.dumps(figures, indent=2, default=str))
    if args.report:
        args.report.write_text(json.dumps({"figures": figures, "violations": violations},
                                          indent=2, default=str))
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
