"""The loop as stages against the loop before it (issue 27): the same four figures, side by
side, in one run.

    .venv/bin/python benchmarks/bench_loop_stages.py [--baseline COMMIT] [--rounds 2]
                                                     [--repeats 15] [--grid 21] [--json]

The baseline is the package at ``--baseline`` (default: the commit before the redesign,
the one tests/loop_fingerprints.json names), extracted with ``git archive`` into a
temporary folder; the candidate is this checkout's package. Each figure is measured in a
fresh process per variant (``PYTHONPATH`` points at the variant's package, and each variant
has a numba cache of its own), the variants alternating in ABBA order over ``--rounds``
rounds, because this machine is noisy:

- ``run_60s``: the compiled loop alone on paper case 1 (60 s at 1 kHz, the design cached):
  ``simulate()``, median of ``--repeats``, ms;
- ``cached_run``: ``orbitland_viz.run()`` of paper case 1 with its design cached (the
  dashboard's re-simulation), median, ms;
- ``basin``: the ``--grid``² basin of paper case 1, phase-locked, on the default pool, s;
- ``precompile``: ``orbitland precompile`` (its code path, ``numba_cache.warm``) on an
  empty numba cache, a whole process, s; its CPU seconds (``process_time``) are printed
  below it, since on a loaded machine the wall time also measures the neighbours.

Printed: each figure's median over the rounds for both variants and the ratio
candidate/baseline; the target is a ratio ≤ 1.05.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 1.05

PROBE = r"""
import json, statistics, sys, time
import orbitland_viz as ov
from orbitland_viz import basin
from orbitland_viz.simulate import simulate
what, repeats, grid = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
assert ov.__file__.startswith(sys.argv[4]), ov.__file__
s = ov.presets.get("paper-case1")
if what == "precompile":
    from orbitland_viz.numba_cache import warm
    c0 = time.process_time(); t0 = time.perf_counter(); warm()
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    print("cpu:", json.dumps(cpu))
    if len(sys.argv) > 5:   # the stages' calls left in the driver's code (inlined: none)
        import re
        from orbitland_viz.loop.driver import closed_loop
        ll = closed_loop.inspect_llvm(closed_loop.signatures[0])
        names = sorted({n for n in re.findall(r"call [^@]*@_ZN\d+orbitland_viz(\w+?)B", ll)
                        if "closed_loop" not in n})
        print("calls:", json.dumps(names))
    print(json.dumps(elapsed)); sys.exit()
d = ov.design(s)
ov.run(s)                                   # load the loop, fill the caches
def median_ms(fn):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter(); fn(); out.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(out)
if what == "run_60s":
    print(json.dumps(median_ms(lambda: simulate(s, d))))
elif what == "cached_run":
    print(json.dumps(median_ms(lambda: ov.run(s))))
elif what == "basin":
    t0 = time.perf_counter()
    basin.sweep(s, strategy="phase-locked", grid=grid)
    print(json.dumps(time.perf_counter() - t0))
"""

FIGURES = ("run_60s", "cached_run", "basin", "precompile")
UNITS = {"run_60s": "ms", "cached_run": "ms", "basin": "s", "precompile": "s"}


def baseline_commit() -> str:
    data = json.loads((ROOT / "tests" / "loop_fingerprints.json").read_text())
    return data["baseline_commit"]


def extract(commit: str, into: Path) -> Path:
    """The package of ``commit`` under ``into`` (git archive: no work tree is touched)."""
    into.mkdir(parents=True, exist_ok=True)
    arch = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "orbitland_viz"],
                          capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=arch, check=True)
    return into


def measure(pkg_root: Path, cache: Path, what: str, repeats: int, grid: int,
            calls: list | None = None, cpu: list | None = None) -> float:
    env = dict(os.environ, PYTHONPATH=str(pkg_root), NUMBA_CACHE_DIR=str(cache))
    if what == "precompile":
        cache = Path(tempfile.mkdtemp(prefix="nbcold-", dir=cache.parent))
        env["NUMBA_CACHE_DIR"] = str(cache)
    out = subprocess.run([sys.executable, "-c", PROBE, what, str(repeats), str(grid),
                          str(pkg_root), *(["calls"] if calls is not None else [])],
                         env=env, capture_output=True, text=True, cwd=str(cache.parent))
    if out.returncode:
        raise RuntimeError(f"{what} in {pkg_root}: {out.stderr[-2000:]}")
    for line in out.stdout.splitlines():
        if calls is not None and line.startswith("calls: "):
            calls.extend(json.loads(line[len("calls: "):]))
        if cpu is not None and line.startswith("cpu: "):
            cpu.append(json.loads(line[len("cpu: "):]))
    return float(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=None, help="commit of the loop before (default: "
                    "the fingerprints' baseline)")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--grid", type=int, default=21)
    ap.add_argument("--only", nargs="*", choices=FIGURES, default=list(FIGURES))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    commit = args.baseline or baseline_commit()
    tmp = Path(tempfile.mkdtemp(prefix="bench-loop-"))
    variants = {"baseline": extract(commit, tmp / "baseline"), "stages": ROOT}
    caches = {}
    for name in variants:
        caches[name] = tmp / f"nb-{name}"
        caches[name].mkdir()
    got: dict[str, dict[str, list[float]]] = {f: {v: [] for v in variants} for f in args.only}
    cpu: dict[str, list[float]] = {v: [] for v in variants}   # precompile's CPU seconds
    print(f"baseline {commit[:10]} ({variants['baseline']}) against this checkout; "
          f"load {os.getloadavg()[0]:.2f}", flush=True)
    t_start = time.perf_counter()
    for r in range(args.rounds):
        order = list(variants) if r % 2 == 0 else list(reversed(variants))
        for what in args.only:
            for name in order + order[::-1]:             # ABBA within the round
                got[what][name].append(measure(variants[name], caches[name], what,
                                               args.repeats, args.grid, cpu=cpu[name]))
    print(f"{'figure':<12} {'baseline':>12} {'stages':>12} {'ratio':>7}  target ≤ {TARGET}")
    summary = {}
    worst = 0.0
    for what in args.only:
        b = statistics.median(got[what]["baseline"])
        c = statistics.median(got[what]["stages"])
        ratio = c / b
        worst = max(worst, ratio)
        unit = UNITS[what]
        print(f"{what:<12} {b:>9.3f} {unit:<2} {c:>9.3f} {unit:<2} {ratio:>7.3f}  "
              f"{'met' if ratio <= TARGET else 'MISSED'}   (samples: baseline "
              f"{', '.join(f'{x:.3g}' for x in got[what]['baseline'])}; stages "
              f"{', '.join(f'{x:.3g}' for x in got[what]['stages'])})")
        summary[what] = {"baseline": b, "stages": c, "ratio": ratio,
                         "samples": got[what]}
    if "precompile" in args.only:
        b, c = statistics.median(cpu["baseline"]), statistics.median(cpu["stages"])
        print(f"{'(its CPU)':<12} {b:>9.3f} s  {c:>9.3f} s  {c / b:>7.3f}  (process_time of "
              f"the compiling process)")
        summary["precompile_cpu"] = {"baseline": b, "stages": c, "ratio": c / b,
                                     "samples": cpu}
    print(f"({time.perf_counter() - t_start:.0f} s, load {os.getloadavg()[0]:.2f})")
    if "precompile" in args.only:
        # numba inlines the stages: check it, on the code of a fresh compile
        left: list[str] = []
        measure(ROOT, caches["stages"], "precompile", 1, args.grid, calls=left)
        print(f"orbitland_viz functions the driver still calls (not inlined): "
              f"{left or 'none'}")
        summary["not_inlined"] = left
    if args.json:
        print(json.dumps({"baseline_commit": commit, "figures": summary}))
    return 0 if worst <= TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
