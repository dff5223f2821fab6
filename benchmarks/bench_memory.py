"""Peak memory of the largest accepted configuration (issue 8, resource bounds).

    .venv/bin/python benchmarks/bench_memory.py [--phases base,run,npz,csv] [--json]

The largest configuration the Scenario accepts has MAX_STEPS control steps (600 s at
1000 Hz), here with measurement noise on, which adds its (steps × 12) noise table. Each
phase runs in a fresh subprocess and reports that process's peak resident set size
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``), so phases do not inherit each other's
peaks:

- ``base``: import the package and run a 1 s scenario (numba kernel loaded, one design);
- ``run``: ``base`` plus ``run()`` of the largest scenario;
- ``npz``: ``run`` plus the NPZ export the CLI writes;
- ``csv``: ``run`` plus the CSV export the CLI writes (streamed, ``Run.save_csv``).

Two budgets hold for every phase but ``base``: BUDGET_MB of peak RSS for the whole process
(interpreter, numpy, scipy, casadi, numba and the trajectory), and INCREMENT_BUDGET_MB for
the peak above ``base``, which is what the configuration itself costs. The increment is
the stable figure: ``base`` alone varies by ~60 MB with whether numba's cache is warm
(compiling the kernels in-process raises the peak). The exports stream to the
file (``Run.save_npz``, ``Run.save_csv``), so they stay within the run's budget. Exit code 1
when a phase is over budget.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BUDGET_MB = 500.0
INCREMENT_BUDGET_MB = 240.0   # trajectory ~134 MB + noise table ~58 MB + slack
PHASES = ("base", "run", "npz", "csv")


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # kB on Linux


def largest_scenario():
    from orbitland_viz.scenario import MAX_STEPS, Noise, Scenario, Sim, Task

    rate = 1000.0
    s = Scenario(task=Task(duration=MAX_STEPS / rate), sim=Sim(control_rate=rate),
                 noise=Noise(enabled=True))
    assert s.n_steps == MAX_STEPS
    return s


def child(phase: str) -> dict:
    """Run one phase in this process; return its figures."""
    import orbitland_viz as ov
    from orbitland_viz.scenario import Task

    t0 = time.perf_counter()
    small = ov.presets.get("paper-case1").replace(task=Task(duration=1.0, ramp_start=0.2,
                                                            ramp_end=0.8))
    ov.run(small)
    out = {"phase": phase, "base_mb": _peak_mb()}
    if phase != "base":
        s = largest_scenario()
        r = ov.run(s)
        out.update(steps=s.n_steps, samples=int(r.t.size), status=r.status,
                   trajectory_mb=sum(a.nbytes for a in r.arrays().values()) / 2**20)
        with tempfile.TemporaryDirectory() as tmp:
            if phase == "npz":
                path = Path(tmp) / "run.npz"
                r.save_npz(path)
                out["file_mb"] = path.stat().st_size / 2**20
            elif phase == "csv":
                path = Path(tmp) / "run.csv"
                r.save_csv(path)
                out["file_mb"] = path.stat().st_size / 2**20
    out["peak_mb"] = _peak_mb()
    out["elapsed_s"] = time.perf_counter() - t0
    return out


def measure(phase: str, timeout: float = 600.0) -> dict:
    """Run ``phase`` in a fresh interpreter and return its figures."""
    proc = subprocess.run([sys.executable, __file__, "--child", phase], capture_output=True,
                          text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"phase {phase} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--phases", default=",".join(PHASES),
                   help=f"comma-separated, from {', '.join(PHASES)} (default: all)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--child", choices=PHASES, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child)))
        return 0
    phases = [ph.strip() for ph in args.phases.split(",") if ph.strip()]
    unknown = set(phases) - set(PHASES)
    if unknown:
        p.error(f"unknown phases: {', '.join(sorted(unknown))}")
    results = [measure(ph) for ph in phases]
    over = False
    for r in results:
        r["budget_mb"] = BUDGET_MB if r["phase"] != "base" else None
        r["increment_mb"] = r["peak_mb"] - r["base_mb"]
        r["increment_budget_mb"] = INCREMENT_BUDGET_MB if r["phase"] != "base" else None
        r["within_budget"] = r["budget_mb"] is None or (
            r["peak_mb"] <= r["budget_mb"] and r["increment_mb"] <= INCREMENT_BUDGET_MB)
        over |= not r["within_budget"]
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        print(f"{'phase':6s} {'peak RSS':>10s} {'budget':>8s} {'increment':>10s} "
              f"{'budget':>8s} {'trajectory':>11s} {'file':>8s} {'time':>7s}")
        for r in results:
            budget = "" if r["budget_mb"] is None else f"{r['budget_mb']:.0f} MB"
            inc_budget = ("" if r["increment_budget_mb"] is None
                          else f"{r['increment_budget_mb']:.0f} MB")
            print(f"{r['phase']:6s} {r['peak_mb']:7.0f} MB {budget:>8s} "
                  f"{r['increment_mb']:7.0f} MB {inc_budget:>8s} "
                  f"{r.get('trajectory_mb', 0):8.0f} MB {r.get('file_mb', 0):5.0f} MB "
                  f"{r['elapsed_s']:6.1f} s"
                  + ("" if r["within_budget"] else "  OVER BUDGET"))
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
