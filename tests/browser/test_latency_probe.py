"""The latency benchmark's probes work on the real page (``bench_browser_latency.py``).

The benchmark itself runs for minutes and is not part of the suite; these checks keep its
measuring parts honest: the hook on viser's websocket worker sees the chart's batch
arrive, the chart's data is seen to change after it, and the baseline server (viser alone)
serves a page the same probes can measure.
"""

from __future__ import annotations

import json
import math
import re
import sys
import time

import browser_helpers as bh
import numpy as np
import pytest

from orbitland_viz import presets
from orbitland_viz.charts import CHARTS

sys.path.insert(0, str(bh.ROOT / "benchmarks"))
import bench_browser_latency as bench

pytestmark = pytest.mark.browser

PERIOD = r"\bperiod\b"


def _probe(browser, url: str) -> list[dict]:
    context, dash = bh.new_dash(browser, url)
    try:
        dash.page.add_init_script(bench.JS_ARRIVALS)
        dash.open()
        recs = []
        for value in ("4", "5"):
            recs.append(bench.measure_change(dash, PERIOD, value, timeout=60.0))
            time.sleep(0.3)
        assert not dash.page_errors, dash.page_errors
        assert not dash.console_errors, dash.console_errors
        return recs
    finally:
        context.close()


@pytest.fixture
def quick_figures(monkeypatch):
    """The benchmark's figures are only checked here, not quoted: shorter settling and
    frame-rate windows."""
    monkeypatch.setattr(bench, "SETTLE_S", 1.0)
    fps = bh.DashPage.fps
    monkeypatch.setattr(bh.DashPage, "fps", lambda page, ms=2000: fps(page, 300))


def _check(recs: list[dict]) -> None:
    for r in recs:
        # In order: the chart's batch arrives, its data shows, a frame later it is painted.
        assert math.isfinite(r["arrive"]), r
        assert 0.0 < r["arrive"] <= r["data"] <= r["plot"] < 60_000.0, r
        assert r["timing"], r


def test_probes_on_the_dashboard(browser, server):
    recs = _probe(browser, server.url)
    _check(recs)
    assert all(r["cached"] is not None and r["simulate_ms"] > 0 for r in recs), recs


#: Each chart's title, number of series and size in CSS px (what drawing it costs).
JS_CHARTS = """() => Object.values(window.__viserTestpoints.uplots).map(
  (tp) => [tp.chart.root.querySelector('.u-title').textContent, tp.chart.data.length,
           tp.chart.width, tp.chart.height])"""


@pytest.mark.parametrize("bare", [False, True], ids=["content", "bare"])
def test_probes_on_the_baseline_server(browser, bare):
    floor = bh.DashboardServer(("--bare",) if bare else (), script=bench.FLOOR_SCRIPT)
    try:
        url = floor.wait_ready()
        try:
            recs = _probe(browser, url)
        except Exception as exc:
            raise AssertionError(f"{exc}\n{floor.log_tail()}") from exc
        _check(recs)
        assert all(r["simulate_ms"] == 0.0 for r in recs), recs  # it computes nothing
    finally:
        floor.stop()
        floor.cleanup()


def test_the_floor_shows_the_dashboards_content(browser, server):
    """The content floor draws what a change of the dashboard shows: the same charts with
    the same series at the same sizes, the 3D view at the same size, and a new trail in
    the 3D scene on every change."""
    floor = bh.DashboardServer(script=bench.FLOOR_SCRIPT)
    try:
        url = floor.wait_ready()
        pages = []
        for where in (server.url, url):
            context, dash = bh.new_dash(browser, where)
            dash.page.add_init_script(bench.JS_ARRIVALS)
            dash.open()
            pages.append((context, dash))
        try:
            charts = [sorted(map(tuple, d.page.evaluate(JS_CHARTS))) for _, d in pages]
            # both show the paper's still plate: the deck's charts are hidden
            shown = [c for c in CHARTS if c.applies_to(presets.paper_case1())]
            assert len(charts[0]) == len(shown) < len(CHARTS) and charts[1] == charts[0], charts
            assert all(w > 100 and h > 50 for *_, w, h in charts[0]), charts
            views = [d.page.evaluate(bh.JS_VIEW) for _, d in pages]
            assert views[0] and views[1] == views[0], views
            dash = pages[1][1]
            before = dash.trail()
            assert before, "no trail in the floor's scene"
            bench.measure_change(dash, PERIOD, "4", timeout=60.0)
            dash.wait_change(dash.trail, before, timeout=30.0)   # raises if it stays
        finally:
            for context, _ in pages:
                context.close()
    finally:
        floor.stop()
        floor.cleanup()


def test_the_drag_probe_on_the_dashboard(browser, server):
    """The slider-drag measurement (issue 17 §4): the mouse drags the period slider, the
    page sends the values, the last one's result is shown and timed; a second drag starts
    again from the drag's start without caching the designs again; one slider step by
    keyboard (the drag's baseline) is timed the same way."""
    context, dash = bh.new_dash(browser, server.url)
    try:
        dash.page.add_init_script(bench.JS_ARRIVALS)
        dash.open()
        values = (4.0, 4.3, 4.6, 4.9, 5.2)
        drags = bench.drag_runs(dash, 2, values=values, seconds=0.5)
        for d in drags:
            assert d["last_value"] == 5.2 and float(d["box_after"]) == 5.2, d
            assert d["values_sent"] >= 2 and 1 <= d["results_shown"] <= d["values_sent"], d
            assert 0.0 < d["last_to_result_ms"] < 60_000.0 and d["fps"] > 0.0, d
        # the drag's baseline: slider steps down and up, back where the drag left it
        step = bench.slider_step_series(dash, 2, gap=0.1)
        assert len(step["step_ms"]) == 2 and all(0.0 < t < 60_000.0 for t in step["step_ms"])
        assert float(dash.slider_value(r"^T period")) == 5.2
        assert not dash.page_errors, dash.page_errors
    finally:
        try:
            bench.measure_change(dash, PERIOD, "5", timeout=60.0)   # back to paper case 1
        finally:
            context.close()


def test_the_wire_recorder_keeps_every_frame_it_counts(server):
    """``profile_change.py``'s wire: a protocol-level client that says hello with a camera
    report keeps each frame with its arrival time; the frames it keeps are the frames and
    bytes it counts, in order, and they decode into viser's messages."""
    import profile_change
    from dashboard_helpers import camera_message

    client = bh.WsClient(server.url, hello=camera_message(), keep_frames=True)
    try:
        assert client.wait_first_frame(30) and client.wait_quiet(timeout=30)
        frames, size = client.snapshot()
        kept = client.since(0)[:frames]
        assert len(kept) == frames > 0 and sum(len(d) for _, d in kept) == size
        times = [t for t, _ in kept]
        assert times == sorted(times)
        types = {m["type"] for _, d in kept for m in profile_change.decode_frame(d)[0]}
        assert {"GuiMarkdownMessage", "GuiUplotMessage"} <= types, types
        assert client.since(frames - 1)[0] == kept[-1]
    finally:
        client.close()
    counting = bh.WsClient(server.url)   # counts only: there is nothing to hand out
    try:
        with pytest.raises(RuntimeError, match="keep_frames"):
            counting.since(0)
    finally:
        counting.close()


def test_the_ab_driver_measures_each_variant_in_each_round(browser, tmp_path, capsys,
                                                           monkeypatch):
    """``ab_variants.py`` on two variants of the floor, one round of two changes each:
    every variant gets its series, with its environment, and the medians are printed."""
    import ab_variants

    # the pixel-ratio settling wait (8 s a tab) is for figures; these are only checked
    monkeypatch.setattr(bench, "SETTLE_S", 1.0)

    out = tmp_path / "ab.json"
    assert ab_variants.main([f"floor={bench.FLOOR_SCRIPT}",
                             f"again={bench.FLOOR_SCRIPT},ORBITLAND_AB_PROBE=1",
                             "--rounds", "1", "--changes", "2", "--json", str(out)],
                            browser=browser) == 0
    text = capsys.readouterr().out
    data = json.loads(out.read_text())
    assert set(data["rounds"]) == {"floor", "again"}
    for name, rounds in data["rounds"].items():
        assert len(rounds) == 1 and len(rounds[0]["plot_ms"]) == 2, rounds
        r = rounds[0]
        assert 0.0 < r["arrive_median_ms"] < r["plot_median_ms"] < 60_000.0, r
        assert data["medians"][name]["plot_median_ms"] == r["plot_median_ms"]
        assert f"MEDIAN {name}" in text
    assert "1.00x" in text   # the first variant against itself


def test_the_benchmark_alternates_the_dashboard_and_the_floor(browser, tmp_path, capsys,
                                                           quick_figures):
    """``bench_browser_latency.py --rounds 2``: series 1 on the dashboard and on the floor
    in turn, dashboard-floor-floor-dashboard, each round a fresh tab with its share of the
    changes and the timeline paused, merged into one series each (``--quick``: no series
    2-4 and no drags after them)."""
    out = tmp_path / "bench.json"
    bench.main(["--paused", "--changes", "2", "--rounds", "2", "--quick",
                "--json", str(out)], browser=browser)
    text = capsys.readouterr().out
    tabs = re.findall(r"page on (\S+) .*timeline (\w+)", text)
    scripts = ["app.py", bench.FLOOR_SCRIPT, bench.FLOOR_SCRIPT, "app.py"]
    # the timeline is shared: a later tab finds it paused and must not start it again
    assert tabs == [(s, "paused") for s in scripts], text
    dump = json.loads(out.read_text())
    # what the page was drawn with is printed and kept (chrome://gpu of this browser)
    assert dump["chromium"]["Compositing"] in text and not dump["software_2d"], dump
    paused = dump["paused"]
    first, floor = paused["series"][0], paused["floor"][0]
    assert first["series"] == bench.CACHE_HITS and floor["series"].startswith("floor")
    for s in (first, floor):
        assert s["changes"] == 2 and len(s["plot_ms"]) == 2, s   # one change per round
        assert 0.0 < s["plot_median_ms"] < 60_000.0, s
    assert len(paused["series"]) == 1 and paused["drag"] is None   # --quick: series 1 only
    assert "dashboard / floor" in text and "server push" in text and "re-solve /" not in text


def test_the_benchmark_refuses_out_of_range_flags(capsys):
    for argv, field in ((["--rounds", "0"], "--rounds 0"), (["--changes", "1"], "--changes 1"),
                        (["--changes", "4", "--rounds", "5"], "--rounds 5"),
                        (["--drags", "-1"], "--drags -1"),
                        (["--gpu", "--software-2d"], "exclude each other")):
        with pytest.raises(SystemExit) as exc:
            bench.main(argv)
        assert exc.value.code == 2
        assert field in capsys.readouterr().err


def test_a_server_variant_gets_its_environment(tmp_path):
    """``DashboardServer(env=...)``, which ``ab_variants.py`` starts each variant with."""
    script = tmp_path / "announce.py"
    script.write_text(
        "import http.server, os, sys\n"
        "port = int(sys.argv[sys.argv.index('--port') + 1])\n"
        "print(os.environ.get('ORBITLAND_AB_PROBE', 'unset'), flush=True)\n"
        "print(f'orbitland latency floor: http://127.0.0.1:{port}', flush=True)\n"
        "http.server.HTTPServer(('127.0.0.1', port),\n"
        "                       http.server.SimpleHTTPRequestHandler).serve_forever()\n")
    srv = bh.DashboardServer(script=str(script), env={"ORBITLAND_AB_PROBE": "seen"})
    try:
        srv.wait_ready(timeout=30)
        assert "seen" in srv.stdout_text(), srv.stdout_text()
    finally:
        srv.stop()
        srv.cleanup()


def test_software_2d_leaves_webgl_to_swiftshader_and_the_rest_to_the_cpu(playwright_driver):
    """``--software-2d`` (``bh.chromium_args(software_2d=True)``): chrome://gpu reports
    software compositing and canvases while WebGL still runs (SwiftShader); the default
    composites through SwiftShader too."""
    seen = {}
    for software in (False, True):
        b = bh.launch_chromium(playwright_driver, software_2d=software)
        try:
            seen[software] = bh.gpu_features(b)
        finally:
            b.close()
    for key in ("Compositing", "Canvas"):
        assert seen[True][key].startswith("Software only"), seen[True]
        assert seen[False][key].startswith("Hardware accelerated"), seen[False]
    for features in seen.values():
        assert features["WebGL"].startswith("Hardware accelerated"), features
    with pytest.raises(ValueError, match="exclude"):
        bh.chromium_args(gpu=True, software_2d=True)


def test_the_benchmarks_tail_measures_every_series_a_drag_and_the_steps(browser, tmp_path,
                                                                          capsys, quick_figures):
    """``run_mode`` past series 1 and the floor's: series 2-4 on one more tab, one slider
    drag (``--drags 1``) and the slider steps it is held to, and the targets they feed."""
    out = tmp_path / "bench.json"
    bench.main(["--paused", "--changes", "2", "--rounds", "1", "--drags", "1",
                "--json", str(out)], browser=browser)
    text = capsys.readouterr().out
    paused = json.loads(out.read_text())["paused"]
    names = [s["series"] for s in paused["series"]]
    assert names == [bench.CACHE_HITS, "period, new values (re-solve)",
                     "period 4.0/5.0 filled (cache hits)", "initial x 0.36/0.46"], names
    for s in paused["series"]:
        assert s["changes"] == 2 and all(0.0 < ms < 60_000.0 for ms in s["plot_ms"]), s
    resolve, filled = paused["series"][1], paused["series"][2]
    assert resolve["re_solved"] == 2 and filled["re_solved"] == 0, (resolve, filled)
    (drag,) = paused["drags"]
    assert drag["values_sent"] >= 2 and drag["results_shown"] >= 1, drag
    assert drag["last_value"] == bench.DRAG_VALUES[-1], drag
    assert float(drag["box_after"]) == drag["last_value"], drag
    assert 0.0 < drag["last_to_result_ms"] < 60_000.0, drag
    assert paused["drag"]["last_to_result_ms"] == drag["last_to_result_ms"]
    steps = paused["step"]["step_ms"]
    assert len(steps) == 8 and all(0.0 < ms < 60_000.0 for ms in steps), steps
    assert paused["step"]["step_median_ms"] == pytest.approx(float(np.median(steps)))
    for row in ("re-solve / cache hit", "drag: last value → its result / one slider step"):
        assert row in text, text
