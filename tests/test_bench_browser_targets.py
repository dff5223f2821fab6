"""The browser latency benchmark's bookkeeping, without a browser: which figures each of
issue 17's targets divides, and that the floor's status line parses as the dashboard's."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_browser_latency as bench  # noqa: E402
import latency_floor_app as floor  # noqa: E402


def _rows(gpu: bool = False) -> dict[str, tuple[float, float]]:
    # series 1 typed cache hits, 2 filled re-solves, 3 filled cache hits, 4 initial x
    results = [{"plot_median_ms": 100.0, "push_ms": 10.0}, {"plot_median_ms": 300.0},
               {"plot_median_ms": 250.0}, {"plot_median_ms": 170.0}]
    rows = bench.targets("paused", results, [{"plot_median_ms": 80.0}],
                         {"last_to_result_ms": 140.0}, gpu)
    return {name.split(" (")[0].split(":")[0]: (value, limit)
            for name, value, limit, _unit in rows}


def test_each_target_divides_the_figures_it_names():
    rows = _rows()
    assert rows["paused"] == pytest.approx((100.0 / 80.0, bench.PAUSED_RATIO))
    assert rows["server push, median"] == pytest.approx((10.0, bench.PUSH_MS))
    # a re-solve (filled in) against cache hits filled in the same way, not typed ones
    assert rows["re-solve / cache hit, both filled in"] == pytest.approx(
        (300.0 / 250.0, bench.RESOLVE_RATIO))
    assert rows["drag"] == pytest.approx((140.0 / 100.0, bench.DRAG_RATIO))
    assert "with a GPU" not in rows
    assert _rows(gpu=True)["with a GPU"] == pytest.approx((100.0, bench.TARGET_MS))


def test_the_drag_target_takes_the_median_of_the_drags():
    drags = [{"values_sent": n, "values_planned": 20, "results_shown": r, "drag_ms": 2000.0,
              "fps": f, "last_to_result_ms": t, "last_value": 9.7, "box_after": "9.7"}
             for n, r, f, t in ((20, 9, 3.0, 900.0), (18, 12, 4.0, 250.0),
                                (21, 10, 2.0, 400.0))]
    m = bench.drag_median(drags)
    assert m["last_to_result_ms"] == 400.0 and m["results_shown"] == 10.0
    assert m["values_sent"] == 20.0 and m["fps"] == 3.0 and m["drags"] == 3
    assert m["all_last_to_result_ms"] == [900.0, 250.0, 400.0]
    rows = bench.targets("paused", [{"plot_median_ms": 200.0, "push_ms": 10.0},
                                    {"plot_median_ms": 1.0}, {"plot_median_ms": 1.0}],
                         [], m, False)
    drag = next(r for r in rows if r[0].startswith("drag"))
    assert drag[1] == pytest.approx(400.0 / 200.0)


def test_the_drag_is_held_to_one_slider_step_when_measured():
    results = [{"plot_median_ms": 200.0, "push_ms": 10.0}, {"plot_median_ms": 1.0},
               {"plot_median_ms": 1.0}]
    rows = bench.targets("paused", results, [], {"last_to_result_ms": 400.0}, False,
                         {"step_median_ms": 320.0, "step_ms": [300.0, 320.0, 340.0]})
    name, value, limit, _ = next(r for r in rows if r[0].startswith("drag"))
    assert value == pytest.approx(400.0 / 320.0) and limit == bench.DRAG_RATIO
    assert "2.00×" in name          # the ratio to a typed change is printed beside it


def test_the_floors_status_line_reads_as_the_dashboards():
    m = bench.TIMING_RE.search(floor.status_line(12.3, 4.0))
    assert m is not None
    assert m.group(2) == "cached" and float(m.group(3)) == 0.0 and float(m.group(5)) == 12.3


def test_a_quick_run_has_no_re_solve_row():
    rows = bench.targets("paused", [{"plot_median_ms": 100.0, "push_ms": 10.0}],
                         [{"plot_median_ms": 80.0}], None, False)
    assert [r[0].split(" (")[0] for r in rows] == ["paused: dashboard / floor",
                                                  "server push, median"]


def test_rounds_split_the_changes_evenly_and_leave_none_empty():
    assert bench.round_sizes(20, 2) == [10, 10]
    assert bench.round_sizes(5, 2) == [3, 2]
    assert bench.round_sizes(7, 3) == [3, 2, 2]
    assert bench.round_sizes(2, 5) == [1, 1]       # no empty round
    assert bench.round_sizes(4, 0) == [4]


def _recs(plots: list[float]) -> list[dict]:
    return [{"plot": p, "status": p + 5.0, "arrive": p / 2.0, "frames": 3, "cached": True,
             "design_ms": 0.0, "simulate_ms": 20.0, "metrics_ms": 5.0, "push_ms": 10.0}
            for p in plots]


def test_rounds_of_a_series_merge_into_the_figures_of_all_their_changes():
    a = bench.summarize("period 4.0/5.0 (cache hits)", _recs([100.0, 300.0, 200.0]))
    b = bench.summarize("period 4.0/5.0 (cache hits)", _recs([400.0, 500.0]))
    m = bench.merge_series([a, b])
    assert m["changes"] == 5 and m["series"] == "period 4.0/5.0 (cache hits)"
    assert m["plot_median_ms"] == 300.0            # of all five, not of the two medians
    assert m["arrive_median_ms"] == 150.0 and m["in_page_median_ms"] == 150.0
    assert m["plot_ms"] == [100.0, 300.0, 200.0, 400.0, 500.0]
