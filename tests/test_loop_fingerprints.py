"""Every capability of the compiled loop computes bit for bit what the loop computed before
its redesign into stages (tests/loop_fingerprints.py says where the digests come from)."""

from __future__ import annotations

import loop_fingerprints as lf
import pytest

WANT = lf.load()["cases"]


@pytest.mark.parametrize("name", [*lf.CASES, *lf.BASINS])
def test_the_run_is_the_baseline_bit_for_bit(name):
    got = lf.compute(name)
    differ = sorted(k for k in WANT[name] if got.get(k) != WANT[name][k])
    assert not differ, f"{name}: {differ} differ from the baseline {lf.load()['baseline_commit']}"


def test_every_case_exercises_its_capability():
    """The cases are what their names say (a fingerprint of the wrong run guards nothing)."""
    s = {n: make() for n, make in lf.CASES.items()}
    assert s["phase-locked"].control.landing == "phase-locked"
    assert s["lateral"].control.lateral == "stabilized"
    assert s["sideways-plate"].platform.amplitude_y > 0
    assert s["rigid-body"].sim.plant == "rigid_body"
    assert s["uncertainty-observer"].uncertainty.windy
    assert s["uncertainty-observer"].uncertainty.measurement_delay > 0
    assert s["uncertainty-observer"].control.disturbance_observer > 0
    assert s["observer-lateral-rigid"].sim.plant == "rigid_body"
    assert s["harmonics"].platform.harmonics and s["harmonics-phase-locked"].platform.harmonics
    assert s["drift"].platform.period_rate != 0 and not s["drift"].estimation.enabled
    assert s["estimation"].estimation.enabled
    assert s["printed-kappa2"].control.kappa2 == "printed"
    assert s["paper-case2"].noise.enabled


def test_the_baseline_loop_stays_reachable(tmp_path):
    """benchmarks/bench_loop_stages.py times the old loop at the fingerprints' commit: the
    commit's package comes out of git with its single-function loop."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_loop_stages.py"
    spec = importlib.util.spec_from_file_location("bench_loop_stages", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.baseline_commit() == lf.load()["baseline_commit"]
    import subprocess
    known = subprocess.run(["git", "-C", str(path.parents[1]), "cat-file", "-e",
                            f"{bench.baseline_commit()}^{{commit}}"], capture_output=True)
    if known.returncode:
        pytest.skip("a shallow clone: the baseline commit is not in this checkout's history")
    root = bench.extract(bench.baseline_commit(), tmp_path / "base")
    old = (root / "orbitland_viz" / "kernel.py").read_text()
    assert "def closed_loop(" in old and not (root / "orbitland_viz" / "loop").exists()
