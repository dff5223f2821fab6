"""Metric differences between two runs (orbitland_viz.compare)."""

from __future__ import annotations

import re

import pytest

import orbitland_viz as ov
from orbitland_viz import compare

NAMES = ["status", "convergence time", "ramp altitude error", "roll error RMS",
         "touchdown time", "touchdown offset x", "touchdown offset y", "relative speed",
         "phase error", "landed"]


@pytest.fixture(scope="module")
def short_run(case1):
    # 6 s: converges but never descends to the plate, so there is no touchdown.
    return ov.run(case1.with_values("task.duration", 6.0))


def test_rows_name_every_key_metric_with_units(run1, run2):
    rows = compare.metric_diff(run1, run2)
    assert [r[0] for r in rows] == NAMES
    assert all(len(r) == 4 and all(isinstance(c, str) for c in r) for r in rows)
    by = {r[0]: r for r in rows}
    td1, td2 = run1.metrics.touchdown, run2.metrics.touchdown
    assert by["status"] == ("status", "ok", "ok", "same")
    assert by["touchdown time"][1] == f"{td1.time:.2f} s"
    assert by["touchdown time"][2] == f"{td2.time:.2f} s"
    assert by["touchdown time"][3] == f"{td2.time - td1.time:+.2f} s"
    assert by["touchdown offset x"][1] == f"{100 * td1.offset_x:.2f} cm"
    assert by["touchdown offset x"][3] == f"{100 * (td2.offset_x - td1.offset_x):+.2f} cm"
    assert by["roll error RMS"][1] == f"{1e3 * run1.metrics.roll_error_rms:.3f} mrad"
    assert by["ramp altitude error"][2].endswith(" cm")
    assert by["relative speed"][1].endswith(" m/s")
    assert by["phase error"][1].endswith("°")
    assert by["convergence time"][1] == f"{run1.metrics.convergence_time:.2f} s"
    assert by["landed"] == ("landed", "yes", "yes", "same")


def test_a_run_against_itself_differs_by_zero(run1):
    for name, a, b, diff in compare.metric_diff(run1, run1):
        assert a == b, name
        assert diff == "same" or re.fullmatch(r"\+0\.0+( s| cm| mrad| m/s|°)", diff), diff


def test_missing_values_show_a_dash(run1, short_run):
    assert short_run.metrics.touchdown is None
    by = {r[0]: r for r in compare.metric_diff(run1, short_run)}
    for name in ("touchdown time", "touchdown offset x", "relative speed", "phase error",
                 "landed"):
        assert by[name][2] == compare.DASH and by[name][3] == compare.DASH, name
    assert by["touchdown time"][1] != compare.DASH
    assert compare.metric_values(short_run)["touchdown time"] == compare.DASH


def test_markdown_table(run1, run2):
    text = compare.markdown_table(compare.metric_diff(run1, run2), ("case 1", "case 2"))
    lines = text.splitlines()
    assert lines[0] == "| metric | case 1 | case 2 | B − A |"
    assert lines[1].startswith("| --- |")
    assert len(lines) == 2 + len(NAMES)
    assert lines[2].startswith("| status | ok | ok | same |")
