"""`orbitland bench`: a fast smoke run, the fairness of its baseline, and --check."""

from __future__ import annotations

import re

import numpy as np
import pytest

from orbitland_viz import bench
from orbitland_viz.cli import main


@pytest.fixture(scope="module")
def figures():
    """One quick run of both stages (the numbers --check judges)."""
    return bench.bench_design(1, quick=True), bench.bench_run(1, quick=True)


def test_orbitland_bench_smoke(capsys):
    assert main(["bench", "--repeats", "1", "--quick"]) == 0     # no --check: always 0
    out = capsys.readouterr().out
    for label in ("design() median", "Riccati solve alone", "R(t) rel. accuracy",
                  "solve_ivp baseline", "ratio baseline/solve", "simulate median",
                  "run() cold design", "ratio loop/compiled", "fresh process"):
        assert label in out, label
    ratio = float(re.search(r"ratio baseline/solve\s+([\d.]+) x", out).group(1))
    assert ratio > 0
    # the CPU figures beside the wall ones: the ratio is the two medians' quotient
    cpu = {k: float(re.search(pat, out).group(1)) for k, pat in (
        ("solve", r"Riccati solve alone .*CPU ([\d.]+) ms"),
        ("baseline", r"solve_ivp baseline .*CPU ([\d.]+) ms"),
        ("ratio", r"ratio baseline/solve .*CPU ([\d.]+)x"))}
    assert cpu["ratio"] == pytest.approx(cpu["baseline"] / cpu["solve"], rel=0.06)
    acc = float(re.search(r"R\(t\) rel\. accuracy\s+([\d.e+-]+)", out).group(1))
    base_err = float(re.search(r"solve_ivp baseline .*error ([\d.e+-]+), matched", out)
                     .group(1))
    assert base_err <= acc                                         # matched accuracy


def test_bench_refuses_a_bad_repeat_count(capsys):
    assert main(["bench", "--repeats", "0"]) == 2
    assert "--repeats" in capsys.readouterr().err


def test_the_baseline_right_hand_side_is_21(design1):
    """The lean baseline computes (21) exactly as A(t) and V(t) of the design give it."""
    assert bench.library_rhs_error(design1, bench.design_rhs(design1)) < 1e-12


def test_the_baseline_reaches_the_accuracy_it_is_matched_to(figures):
    d, _ = figures
    assert d["baseline"]["error"] <= d["riccati_rel_accuracy"]
    assert d["baseline"]["periods"] >= 2            # converged: two periods agree


def test_check_exits_1_when_a_target_is_missed(figures, monkeypatch, capsys):
    d, r = figures
    monkeypatch.setattr(bench, "bench_design", lambda repeats, quick: d)
    monkeypatch.setattr(bench, "bench_run", lambda repeats, quick: r)
    generous = {k: (0.0 if k == "baseline_ratio" else np.inf) for k in bench.TARGETS}
    monkeypatch.setattr(bench, "TARGETS", generous)
    assert bench.main(1, check=True, quick=True) == 0
    assert "MISSED" not in capsys.readouterr().out
    monkeypatch.setattr(bench, "TARGETS", {**generous, "simulate_ms": 0.0})
    assert bench.main(1, check=True, quick=True) == 1
    out = capsys.readouterr().out
    assert "missed targets: simulate_ms" in out and out.count("MISSED") == 1
    assert bench.main(1, check=False, quick=True) == 0               # reported, not fatal
    monkeypatch.setattr(bench, "TARGETS", {**generous, "baseline_ratio": np.inf})
    assert bench.missed_targets(d, r) == ["baseline_ratio"]          # an "at least" target
