"""Interleaved A/B runs of server variants: ``python benchmarks/ab_variants.py A B ...``.

On this machine one series' median moves by up to 1.5x between two runs minutes apart,
so two variants measured one after the other compare the minutes as much as the code.
This runs them in rounds, one series each per round (``--rounds``, 3), in the order
given and reversed in turn (ABBA), so that each round sees every variant under the same
load and none is always first; it prints each
series' plot / arrive / in-page medians and, at the end, the median over the rounds of
each variant's. That is how the fourth pass of docs/browser_tests.md found the timeline
readout's cost.

A variant is ``name=script`` or ``name=script,KEY=value,...``: a server script started
as the benchmark starts the dashboard (``--host``/``--port``, announcing its URL), with
those variables added to its environment. ``dash=app.py`` and
``floor=benchmarks/latency_floor_app.py`` are the two built-in pages; a variant of the
dashboard is a script that changes one thing and then calls
``orbitland_viz.dashboard.app.main()``. Each series types the period 4/5 alternately
(cache hits, as series 1 of ``bench_browser_latency.py``), ``--gap`` s apart after each
result.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "browser"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import browser_helpers as bh  # noqa: E402
from bench_browser_latency import alternating_periods, measure, series  # noqa: E402

FIGURES = ("plot_median_ms", "arrive_median_ms", "in_page_median_ms")
GAP_RANGE = (0.0, 10.0)


@dataclass(frozen=True)
class Variant:
    """A server to measure: ``script`` (relative to the project) with ``env`` added."""

    name: str
    script: str
    env: tuple[tuple[str, str], ...] = ()


def parse_variant(spec: str) -> Variant:
    """``name=script[,KEY=value...]`` → a :class:`Variant`; a ``ValueError`` names what
    is wrong with ``spec``."""
    name, sep, rest = spec.partition("=")
    if not sep or not name or not rest:
        raise ValueError(f"variant {spec!r}: expected name=script[,KEY=value...]")
    script, *pairs = rest.split(",")
    if not (ROOT / script).is_file():
        raise ValueError(f"variant {name!r}: script {script!r} is not a file under {ROOT}")
    env = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"variant {name!r}: environment entry {pair!r} is not KEY=value")
        env.append((key, value))
    return Variant(name, script, tuple(env))


def measure_round(browser: Any, variant: Variant, *, changes: int, paused: bool,
                  gap: float) -> dict[str, Any]:
    """One series of ``changes`` period changes on a fresh server and tab of ``variant``."""
    def one_series(dash: bh.DashPage) -> list[dict[str, object]]:
        return [series(dash, variant.name, r"\bperiod\b", alternating_periods(changes),
                       warmup=["4", "5"], gap=gap)]

    tab = SimpleNamespace(width=1280, height=800, paused=paused)
    (out,), fps, _ = measure(browser, variant.script, None, tab, one_series,
                             env=dict(variant.env))
    return {**{k: out[k] for k in FIGURES}, "fps": fps, "plot_ms": out["plot_ms"]}


def summary(rounds: dict[str, list[dict[str, Any]]]) -> dict[str, dict[str, float]]:
    """Per variant, the median over the rounds of each figure's series median."""
    return {name: {k: statistics.median(r[k] for r in rs) for k in FIGURES}
            for name, rs in rounds.items()}


def round_order(variants: list[Variant], k: int) -> list[Variant]:
    """The variants of round ``k`` (from 0): as given in even rounds, reversed in odd ones.
    The first series of a round ran slower than its place deserved (17 Dec 2026: the same
    two variants 144 / 112 ms in one order, 115 / 113 ms in the other), so no variant may
    always be first."""
    return list(variants) if k % 2 == 0 else list(reversed(variants))


def run_rounds(browser: Any, variants: list[Variant], *, rounds: int, changes: int,
               paused: bool, gap: float) -> dict[str, list[dict[str, Any]]]:
    """Every variant once per round, in the order given and reversed in turn (ABBA, as
    :func:`round_order` says); prints each series' medians."""
    out: dict[str, list[dict[str, Any]]] = {v.name: [] for v in variants}
    for k in range(rounds):
        for v in round_order(variants, k):
            r = measure_round(browser, v, changes=changes, paused=paused, gap=gap)
            out[v.name].append(r)
            print(f"round {k + 1} {v.name:20s} plot {r['plot_median_ms']:6.0f} ms  "
                  f"arrive {r['arrive_median_ms']:5.0f} ms  "
                  f"in page {r['in_page_median_ms']:5.0f} ms  "
                  f"{r['fps']:5.1f} frames/s", flush=True)
    return out


def main(argv: list[str] | None = None, browser: Any = None) -> int:
    """The command line; ``browser``: a Playwright browser to use instead of launching
    Debian's Chromium."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("variants", nargs="+", metavar="name=script[,KEY=value...]")
    p.add_argument("--rounds", type=int, default=3, help="rounds (3)")
    p.add_argument("--changes", type=int, default=12, help="changes per series (12)")
    p.add_argument("--playing", action="store_true", help="keep the timeline playing")
    p.add_argument("--gap", type=float, default=0.3,
                   help="seconds after each result before the next change (0.3)")
    p.add_argument("--json", type=Path, help="also write every round's figures here")
    p.add_argument("--software-2d", action="store_true",
                   help="SwiftShader for WebGL only (bench_browser_latency.py --software-2d)")
    args = p.parse_args(argv)
    try:
        variants = [parse_variant(v) for v in args.variants]
    except ValueError as exc:
        p.error(str(exc))
    if len({v.name for v in variants}) != len(variants):
        p.error(f"variant names must differ: {[v.name for v in variants]}")
    if not 1 <= args.rounds <= 50:
        p.error(f"--rounds {args.rounds}: allowed 1 to 50")
    if not 2 <= args.changes <= 200:
        p.error(f"--changes {args.changes}: allowed 2 to 200")
    if not GAP_RANGE[0] <= args.gap <= GAP_RANGE[1]:
        p.error(f"--gap {args.gap}: allowed {GAP_RANGE[0]} to {GAP_RANGE[1]} s")

    timeline = "playing" if args.playing else "paused"
    print(f"{len(variants)} variants, {args.rounds} rounds of {args.changes} changes, "
          f"timeline {timeline}, {args.gap:g} s between changes"
          f"{', 2D in software' if args.software_2d else ''}")
    how = {"rounds": args.rounds, "changes": args.changes, "paused": not args.playing,
           "gap": args.gap}
    if browser is not None:
        rounds = run_rounds(browser, variants, **how)
    else:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as pw:
            own = bh.launch_chromium(pw, software_2d=args.software_2d)
            try:
                rounds = run_rounds(own, variants, **how)
            finally:
                own.close()
    med = summary(rounds)
    first = variants[0].name
    print(f"\nmedians over {args.rounds} rounds (ratio: plot / {first}'s plot)")
    for name, m in med.items():
        print(f"MEDIAN {name:20s} plot {m['plot_median_ms']:6.0f} ms  "
              f"arrive {m['arrive_median_ms']:5.0f} ms  in page {m['in_page_median_ms']:5.0f} ms"
              f"  {m['plot_median_ms'] / med[first]['plot_median_ms']:5.2f}x")
    if args.json:
        args.json.write_text(json.dumps({"rounds": rounds, "medians": med}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
