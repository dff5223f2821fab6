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


def test_the_floors_status_line_reads_as_the_dashboards():
    m = bench.TIMING_RE.search(floor.status_line(12.3, 4.0))
    assert m is not None
    assert m.group(2) == "cached" and float(m.group(3)) == 0.0 and float(m.group(5)) == 12.3
