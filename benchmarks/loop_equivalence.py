"""The loop as stages computes bit for bit what the loop before it computed, for any design:
both loops run on the very same gain tables, orbits and plate models.

    .venv/bin/python benchmarks/loop_equivalence.py [--baseline COMMIT]

tests/test_loop_fingerprints.py pins the digests of the whole runs, design included, so a
change of the design's round-off (a faster Riccati solve, issue 30) changes them although
the loop computes the same. This script separates the two: this checkout designs each case
of tests/loop_fingerprints.py once and saves what the loop reads of the design; the
package at ``--baseline`` (the loop before the redesign, out of git) and this checkout then
each run their own loop on it, in processes of their own, and the digests of every array
must agree. Exit code 1 names the cases that differ. Run it before regenerating the
fingerprints after a change of the design (and say so in the commit).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

#: Runs the package on PYTHONPATH on the saved designs; prints {case: {field: digest}}.
PROBE = r"""
import hashlib, json, pickle, sys
import numpy as np
import orbitland_viz as ov
from orbitland_viz import simulate as sim
assert ov.__file__.startswith(sys.argv[2]), ov.__file__
try:
    from orbitland_viz.loop.plate_belief import PlateModel
except ImportError:                       # the loop before the stages
    from orbitland_viz.kernel import PlateModel
cases = pickle.load(open(sys.argv[1], "rb"))
def digest(a):
    a = np.ascontiguousarray(a)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode()); h.update(a.tobytes())
    return h.hexdigest()
class Orbit:                     # what the loop reads of the design's orbit: T, ϑ, its start
    def __init__(self, period, phase, lam0, lamd0):
        self.period, self.phase, self.start = period, phase, (lam0, lamd0, 0.0)
    def __call__(self, t):
        assert t == 0.0
        return self.start
class Design:
    def __init__(self, orbit, table): self.orbit, self.gain_table = orbit, table
out = {}
for name, (sdict, orbit_args, table, plate) in cases.items():
    s = ov.Scenario.from_dict(sdict)
    d = Design(Orbit(*orbit_args), table)
    p = None if plate is None else PlateModel(*plate)
    r = sim.KernelRunner(s.n_steps, sim.zeta_size(s))
    status, k = r.run(s, d, plate=p)
    arrays = {"t": r.t[:k], "state": r.state[:k], "zeta": r.zeta[:k], "inputs": r.inputs[:k],
              "z_ref": r.z_ref[:k], "landing": r.landing[:k]}
    if p is not None:
        arrays["estimate"] = r.plate.estimate_out[:k]
    out[name] = {f: digest(a) for f, a in arrays.items()} | {"status": status}
print(json.dumps(out))
"""


def designs(path: Path) -> list[str]:
    """Design every fingerprint case with this checkout; save what the loop reads."""
    import loop_fingerprints as lf

    import orbitland_viz as ov
    from orbitland_viz import estimation, pipeline
    from orbitland_viz.loop import build

    cases = {}
    for name, make in lf.CASES.items():
        s = make()
        d = ov.design(s)
        lam0, lamd0, _ = d.orbit(0.0)
        orbit_args = (float(d.orbit.period), float(d.orbit.phase), float(lam0), float(lamd0))
        plate = None
        if s.estimation.enabled:
            fam = estimation.design_family(s, pipeline.design)
            plate = tuple(build.plate_model(s, fam, s.n_steps))
        cases[name] = (s.to_dict(), orbit_args, d.gain_table, plate)
    path.write_bytes(pickle.dumps(cases))
    return list(cases)


def run_loop(pkg_root: Path, saved: Path, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(pkg_root), NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", PROBE, str(saved), str(pkg_root)], env=env,
                         capture_output=True, text=True, cwd=str(cache))
    if out.returncode:
        raise RuntimeError(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    import bench_loop_stages as bls

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=None)
    args = ap.parse_args(argv)
    commit = args.baseline or bls.baseline_commit()
    tmp = Path(tempfile.mkdtemp(prefix="loop-eq-"))
    saved = tmp / "designs.pkl"
    names = designs(saved)
    base = bls.extract(commit, tmp / "baseline")
    got = {}
    for label, root in (("baseline", base), ("stages", ROOT)):
        cache = tmp / f"nb-{label}"
        cache.mkdir()
        got[label] = run_loop(root, saved, cache)
    differ = [n for n in names if got["baseline"][n] != got["stages"][n]]
    print(f"{len(names)} cases on the same designs; the loop of {commit[:10]} and this "
          f"checkout's differ in: {differ or 'none'}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
