"""End-to-end latency in a real browser: ``python benchmarks/bench_browser_latency.py``.

From a key typed into a number box of the dashboard to the new result visible in the page,
measured inside the page (``performance.now()``), in headless Chromium against
``python app.py --host 127.0.0.1 --port <free port>`` started as a subprocess (or an
already running dashboard with ``--url``):

- ``t0``: the ``input`` event of the box (viser sends the value from that event). A
  one-character value ("4", "5") is typed with a real keystroke; a longer one ("4.1",
  "0.36") is filled in at once, as a paste would, because typing it key by key would send
  every prefix ("4", "4.", "4.1") as a change of its own. A filled value costs more in the
  page than a typed one, so series 2 compares with series 3 (filled as well), not with
  series 1;
- *plot*: the first animation frame in which the uPlot chart "x and the platform λ*(t)"
  holds new data, then one more frame so that it has been painted;
- *status*: a ``MutationObserver`` sees the status line's timings change (the new result's
  "design … · simulate … ms" line);
- *arrive*: the batch of server messages holding the chart's new data reaches the page's
  main thread (a hook on viser's websocket worker); *in page* is plot − arrive, what the
  browser itself takes to apply and paint it.

Four series, ``--changes`` changes each (20 by default), the first after two warm-up
changes:

1. the period T alternating 4 s / 5 s, typed — the brief's case; after the first two
   changes both designs are in the design cache, so this re-simulates but does not
   re-solve;
2. the period T at values never used before (4.1, 4.2, …), filled — every change
   re-solves the periodic Riccati equation;
3. the period T alternating 4.0 s / 5.0 s, filled — cache hits entered as series 2's are;
4. the initial x alternating 0.36 m / 0.46 m, filled — re-simulates only.

Series 1 and the floor's series (below) are measured in ``--rounds`` rounds (2), in turn
and on fresh tabs, the dashboard first, then the floor, then the floor again and the
dashboard (ABBA), each round with its share of the changes; the two servers stay up
throughout. Series 2-4 and the drags follow on one more tab of the dashboard (not with
``--quick``, which measures the ratio to the floor and the push only).

For each it prints the median and the 90th percentile of both latencies, the split at the
chart batch's arrival, the server's stage timings that the status line reports, and the
page's frame rate.

Baseline, measured in the same run and browser (``--no-floor`` skips it): series 1 on
``benchmarks/latency_floor_app.py``, viser showing the dashboard's content with nothing
computed per change: the dashboard's own chart, scene and timeline views (eleven charts,
the quadrotor, the plate, the outline and the trail, poses at 30 Hz while playing), two
precomputed runs swapped by a "period" box, the charts in a batch of their own and then
the scene, as the dashboard pushes them. The dashboard's figure over the floor's is its
own cost per change (designing, simulating, its push and its other tabs), the ratio to
quote; the floor alone says what this browser and viser cost to draw a change.
``--floor bare`` measures the earlier floor instead (eight synthetic charts of two series,
a box and a plate, no scene change): what a page of that smaller shape costs.

Targets (issue 17), printed against figures of the same run (``--check`` exits 1 when one
is missed, as the other benchmarks do):

- paused (``--paused``): series 1 at most 1.5 × the floor's median; playing (the default):
  at most 1.3 ×; ``--both`` measures both, each with its own floor;
- the server's push (the status line's "push", the charts' hand-off before the metrics
  included) at most 25 ms median in series 1;
- a re-solve (series 2) at most 1.5 × a cache hit entered the same way (series 3);
- the slider drag (``--no-drag`` skips it): the period slider dragged with the mouse
  through 20 values in 2 s (their designs cached first); it prints how many values the
  page sent, how many results it showed, its frame rate meanwhile, and the time from the
  last value to its result, which latest-wins must keep within 1.5 × a single change.
  One drag's figure varies by 2-5× from run to run, so it drags ``--drags`` times (3) and
  the target takes the median. The single change it is held to is made the drag's way:
  one step of the same slider (an arrow key on its thumb, at the drag's last values,
  cached), timed from the thumb's new value as the drag's last value is. That step took
  0.7-1.4× a typed key in the runs of 17 Dec 2026, so the ratio to series 1 is printed
  beside it;
- with a GPU (``--gpu``: hardware GL instead of SwiftShader): at most 150 ms median for
  series 1. Without ``--gpu`` the benchmark prints the command for such a machine.

What bounds the figures here: the viser client applies a batch that touches the 3D scene
on its next rendered frame, and a GUI-only batch at once only when nothing waits before
it (client/src/messageQueue.ts). The dashboard therefore sends the charts in a batch of
their own, before the scene. While the timeline plays, poses are always waiting, so the
charts wait for a frame and are painted with the next one. Software GL (SwiftShader)
takes ~100-140 ms per frame of this scene, and its GPU process then uses ~1.6 of the 2
cores, which also slows the server. Compare the figures with the printed frame rate and
load average; docs/browser_tests.md has the breakdown (benchmarks/profile_change.py).

By default SwiftShader draws the whole page (chrome://gpu: canvas and compositing
"hardware accelerated"; the benchmark prints them). ``--software-2d`` leaves it WebGL
only and lets Skia composite the page and draw its canvases on the CPU: a paused page then
draws ~57 frames/s instead of a few while it changes, the closest this machine comes to
a page on a GPU (docs/browser_tests.md, sixth pass).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "browser"))

import browser_helpers as bh  # noqa: E402

TARGET_MS = 150.0
#: The baseline server (run from the repository root, like ``app.py``).
FLOOR_SCRIPT = "benchmarks/latency_floor_app.py"
FLOORS = ("content", "bare")
SETTLE_S = 8.0
X_CHART = r"^x and the platform"
TIMING_RE = re.compile(r"design ([\d.]+) ms \((cached|re-solved)\) · simulate ([\d.]+) ms · "
                       r"metrics ([\d.]+) ms(?: · push ([\d.]+) ms)?")

#: Installed before the page loads: records when each batch of server messages reaches the
#: page's main thread from viser's websocket worker, with the uuids of the GUI elements it
#: updates, so a latency splits into "until the new chart data arrives" (server and
#: network) and "until it is painted" (the browser).
JS_ARRIVALS = r"""(() => {
  const W = window.Worker;
  window.__benchArrivals = [];
  window.Worker = function (...args) {
    const w = new W(...args);
    w.addEventListener('message', (e) => {
      const msgs = e.data && e.data.messages;
      if (!msgs) return;
      const uuids = [];
      for (const m of msgs) if (m.type === 'GuiUpdateMessage') uuids.push(m.uuid);
      window.__benchArrivals.push([performance.now(), uuids]);
      if (window.__benchArrivals.length > 2000) window.__benchArrivals.splice(0, 1000);
    });
    return w;
  };
  window.Worker.prototype = W.prototype;
  // The uPlot chart whose title matches rx, as [its uuid, the chart] ([null, null]: none).
  window.__benchChart = (rx) => {
    const reg = (window.__viserTestpoints || {}).uplots || {};
    for (const [id, tp] of Object.entries(reg)) {
      const t = tp.chart.root.querySelector('.u-title');
      if (t && rx.test(t.textContent)) return [id, tp.chart];
    }
    return [null, null];
  };
  // A cheap fingerprint of a chart's data (about 97 samples a series), 'none' without one.
  window.__benchFingerprint = (u) => {
    if (!u) return 'none';
    const parts = [u.data[0].length];
    for (const s of u.data) {
      let a = 0;
      const step = Math.max(1, Math.floor(s.length / 97));
      for (let i = 0; i < s.length; i += step) a += s[i] * (1 + (i % 7));
      parts.push(a);
    }
    return parts.join(',');
  };
})()"""

#: Arms one measurement: records t0 at the (last) ``input`` event of a tagged box — the
#: event in which viser sends the value — then polls every animation frame for new chart
#: data and observes the status timings.
JS_ARM = r"""(pattern) => {
  const rx = new RegExp(pattern);
  let uuid = null;
  const chart = () => {
    const [id, u] = window.__benchChart(rx);
    if (u) uuid = id;
    return u;
  };
  const fingerprint = () => window.__benchFingerprint(chart());
  // textContent, not innerText: innerText lays the whole page out on every mutation
  // observed, work that the probe would add to the page it measures (more on a bigger one)
  const timingRe = new RegExp('design [\\d.]+ ms \\((?:cached|re-solved)\\) · simulate ' +
    '[\\d.]+ ms · metrics [\\d.]+ ms(?: · push [\\d.]+ ms)?(?: · T = [\\d.]+ s)?');
  const timing = () => {
    const m = document.body.textContent.match(timingRe);
    return m ? m[0] : '';
  };
  const rec = {t0: null, tData: null, tPaint: null, tStatus: null, frames: 0,
               fp0: fingerprint(), timing0: timing(), timing: null};
  rec.uuid = uuid;
  window.__benchRec = rec;
  const onInput = (e) => {
    if (e.target.matches && e.target.matches('input[data-e2e-box]')) {
      rec.t0 = performance.now();
    }
  };
  document.addEventListener('input', onInput, true);
  const started = performance.now();
  const poll = () => {
    if (rec.t0 !== null) rec.frames += 1;
    if (rec.t0 !== null && rec.tData === null && fingerprint() !== rec.fp0) {
      rec.tData = performance.now();
      requestAnimationFrame(() => { rec.tPaint = performance.now(); });
      return;
    }
    if (performance.now() - started < 120000) requestAnimationFrame(poll);
  };
  requestAnimationFrame(poll);
  const mo = new MutationObserver(() => {
    if (rec.t0 === null || rec.tStatus !== null) return;
    const now = timing();
    if (now && now !== rec.timing0) { rec.tStatus = performance.now(); rec.timing = now; }
  });
  mo.observe(document.body, {subtree: true, childList: true, characterData: true});
  rec.disarm = () => { mo.disconnect(); document.removeEventListener('input', onInput, true); };
  return rec.fp0 !== 'none';
}"""

JS_DONE = """() => {
  const r = window.__benchRec;
  if (!r || r.tPaint === null || r.tStatus === null) return null;
  r.disarm();
  const hit = (window.__benchArrivals || []).find(
    ([t, uuids]) => t >= r.t0 && uuids.includes(r.uuid));
  return {plot: r.tPaint - r.t0, data: r.tData - r.t0, status: r.tStatus - r.t0,
          arrive: hit ? hit[0] - r.t0 : NaN, frames: r.frames, timing: r.timing};
}"""


def measure_change(dash: bh.DashPage, label: str, value: str,
                   timeout: float = 120.0) -> dict[str, object]:
    assert dash.page.evaluate(JS_ARM, X_CHART), "the x chart is not on the page"
    if len(value) == 1:
        dash.type_into(label, value, key="")
    else:
        dash.box(label).fill(value)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = dash.page.evaluate(JS_DONE)
        if rec is not None:
            m = TIMING_RE.search(rec["timing"] or "")
            if m:
                rec["design_ms"] = float(m.group(1))
                rec["cached"] = m.group(2) == "cached"
                rec["simulate_ms"] = float(m.group(3))
                rec["metrics_ms"] = float(m.group(4))
                rec["push_ms"] = float(m.group(5) or "nan")
            return rec
        time.sleep(0.02)
    raise TimeoutError(f"{label} = {value}: no new result within {timeout:.0f} s; status "
                       f"{dash.status_text()!r}")


def series(dash: bh.DashPage, name: str, label: str, values: list[str],
           warmup: list[str], gap: float = 0.3) -> dict[str, object]:
    """Type ``values`` into the box ``label`` one after the other, ``gap`` s apart after
    each result (the warm-up values are not counted)."""
    for v in warmup:
        measure_change(dash, label, v)
        time.sleep(gap)
    recs = []
    for v in values:
        recs.append(measure_change(dash, label, v))
        time.sleep(gap)  # let playback frames settle between changes
    return summarize(name, recs)


def summarize(name: str, recs: list[dict[str, Any]]) -> dict[str, object]:
    """A series' figures from its changes (``measure_change`` records, kept in "recs")."""
    plot = np.array([r["plot"] for r in recs], dtype=float)
    status = np.array([r["status"] for r in recs], dtype=float)
    arrive = np.array([r["arrive"] for r in recs], dtype=float)

    def stage(key: str) -> float:
        return float(np.nanmedian([r.get(key, np.nan) for r in recs]))

    out = {
        "series": name, "changes": len(recs),
        "plot_median_ms": float(np.median(plot)), "plot_p90_ms": float(np.percentile(plot, 90)),
        "arrive_median_ms": float(np.nanmedian(arrive)),
        "in_page_median_ms": float(np.nanmedian(plot - arrive)),
        "status_median_ms": float(np.median(status)),
        "status_p90_ms": float(np.percentile(status, 90)),
        "re_solved": sum(1 for r in recs if r.get("cached") is False),
        "design_ms": stage("design_ms"), "simulate_ms": stage("simulate_ms"),
        "metrics_ms": stage("metrics_ms"), "push_ms": stage("push_ms"),
        "frames_median": float(np.median([r["frames"] for r in recs])),
        "plot_ms": plot.round(1).tolist(),
        "recs": recs,
    }
    return out


def open_page(browser: Any, url: str, viewport: dict[str, int],
              paused: bool) -> tuple[Any, bh.DashPage, float]:
    """A tab on ``url`` in its steady state (the timeline paused if ``paused``), and its
    frame rate."""
    context, dash = bh.new_dash(browser, url, viewport=viewport)
    dash.page.add_init_script(JS_ARRIVALS)
    dash.open()
    # Steady state first: viser's adaptive pixel ratio decides after 10 windows of 250 ms
    # of consecutive frames and then resizes the canvas (hundreds of ms with software GL);
    # those start-up resizes are not part of a change.
    time.sleep(SETTLE_S)
    # The timeline is shared by every tab: a tab opened after another paused it finds it
    # paused already, and one click would start it again.
    if paused != dash.timeline_paused():
        dash.play_button().click()
        dash.page.get_by_role("button", name="Play" if paused else "Pause",
                              exact=True).wait_for(timeout=30_000)
    time.sleep(1.0)
    return context, dash, dash.fps(2000)


def alternating_periods(n: int, start: str = "4") -> list[str]:
    """``n`` periods to type, 4 and 5 s in turn from ``start``: both cached after the
    first two."""
    other = "5" if start == "4" else "4"
    return [start if i % 2 == 0 else other for i in range(n)]


def merge_series(parts: list[dict[str, Any]]) -> dict[str, object]:
    """One series from rounds of the same series: the figures of all their changes."""
    return summarize(str(parts[0]["series"]), [r for p in parts for r in p["recs"]])


def round_sizes(n: int, rounds: int) -> list[int]:
    """``n`` changes split into ``rounds`` parts as even as can be, none empty."""
    rounds = max(1, min(rounds, n))
    return [n // rounds + (1 if k < n % rounds else 0) for k in range(rounds)]


CACHE_HITS = "period 4.0/5.0 (cache hits)"
#: Series 1 and the floor's are measured in this many rounds, in turn (ABBA): one after
#: the other, minutes apart, the floor alone moved by 1.4× between two runs.
ROUNDS = 2


def period_not_shown(dash: bh.DashPage) -> str:
    """4 or 5, whichever the period box does not show: typing the value shown would
    change nothing, and a round (or series) may leave either."""
    return "5" if dash.box(r"\bperiod\b").input_value().strip() in ("4", "4.0") else "4"


def cache_hit_series(dash: bh.DashPage, n: int, name: str = CACHE_HITS) -> dict[str, object]:
    """Series 1 (and the floor's): the period typed as 4 and 5 in turn, ``n`` changes,
    starting from the one not on screen."""
    start = period_not_shown(dash)
    return series(dash, name, r"\bperiod\b", alternating_periods(n, start),
                  warmup=alternating_periods(2, start))


def dashboard_series(dash: bh.DashPage, n: int) -> list[dict[str, object]]:
    """Series 2-4 on the dashboard, ``n`` changes each (series 1 is measured in rounds
    beside the floor's, :func:`cache_hit_series`)."""
    fresh = [f"{4.1 + 0.1 * i:.1f}" for i in range(n + 2)]
    fresh = [v for v in fresh if v != "5.0"][:n]  # 4.0 and 5.0 are cached
    filled = ["4.0" if i % 2 == 0 else "5.0" for i in range(n)]
    results = [series(dash, "period, new values (re-solve)", r"\bperiod\b", fresh,
                      warmup=alternating_periods(2, period_not_shown(dash))),
               series(dash, "period 4.0/5.0 filled (cache hits)", r"\bperiod\b", filled,
                      warmup=[])]
    dash.type_into(r"\bperiod\b", "5", key="")
    dash.wait_idle()
    dash.expand_folder("Initial state")
    time.sleep(0.5)
    xs = ["0.36" if i % 2 == 0 else "0.46" for i in range(n)]
    results.append(series(dash, "initial x 0.36/0.46", r"^x \(m\)", xs,
                          warmup=["0.36", "0.46"]))
    return results


def measure(browser: Any, script: str, url: str | None, args: argparse.Namespace,
            run_series: Callable[[bh.DashPage], list[dict[str, object]]],
            extra_args: tuple[str, ...] = (), env: dict[str, str] | None = None
            ) -> tuple[list[dict[str, object]], float, float]:
    """Start ``script`` (unless ``url`` is given; ``env`` added to its environment), open
    a tab (``args.width``, ``args.height``, ``args.paused``), run the series on it."""
    with contextlib.nullcontext(url) if url else running(script, extra_args, env) as url:
        context, dash, fps = open_page(browser, url, {"width": args.width, "height": args.height},
                                       args.paused)
        shown = "paused" if dash.timeline_paused() else "playing"
        print(f"  page on {script} {args.width}x{args.height}: {fps:.1f} frames/s "
              f"({1e3 / max(fps, 1e-3):.0f} ms per frame), timeline {shown}")
        results = run_series(dash)
        fps_after = dash.fps(2000)
        context.close()
        return results, fps, fps_after


@contextlib.contextmanager
def running(script: str, extra_args: tuple[str, ...] = (),
            env: dict[str, str] | None = None) -> Iterator[str]:
    """``script``'s server on loopback for the ``with`` block; its URL."""
    t0 = time.perf_counter()
    server = bh.DashboardServer(extra_args, script=script, env=env)
    try:
        url = server.wait_ready()
        print(f"{script}: up in {time.perf_counter() - t0:.1f} s at {url}")
        yield url
    finally:
        server.stop()
        server.cleanup()


def print_table(title: str, results: list[dict[str, object]]) -> None:
    print(f"\n{title}")
    print(f"{'series':34s} {'median':>8s} {'p90':>8s} │ {'arrive':>8s} {'in page':>8s} │ "
          f"{'status':>8s} {'p90':>8s} │ "
          f"{'re-solved':>9s} {'design':>7s} {'sim':>6s} {'metr':>6s} {'push':>6s} "
          f"{'frames':>6s}")
    for r in results:
        print(f"{r['series']:34s} {r['plot_median_ms']:6.0f}ms {r['plot_p90_ms']:6.0f}ms │ "
              f"{r['arrive_median_ms']:6.0f}ms {r['in_page_median_ms']:6.0f}ms │ "
              f"{r['status_median_ms']:6.0f}ms {r['status_p90_ms']:6.0f}ms │ "
              f"{r['re_solved']:4d}/{r['changes']:<4d} {r['design_ms']:6.1f} "
              f"{r['simulate_ms']:6.1f} {r['metrics_ms']:6.1f} {r['push_ms']:6.1f} "
              f"{r['frames_median']:6.0f}")


#: Slider drag: the period slider through these 20 values in DRAG_S seconds (0.3 s apart,
#: a few pixels each on the slider), with their designs cached beforehand, so the drag
#: compares with series 1 (a single change, cache hit).
DRAG_VALUES = tuple(round(4.0 + 0.3 * k, 1) for k in range(20))
DRAG_S = 2.0
DRAG_START = 3.7
DRAGS = 3


def drag_runs(dash: bh.DashPage, n: int = DRAGS, **kwargs: Any) -> list[dict[str, Any]]:
    """``n`` drags (:func:`drag_series`) on one page, the designs cached by the first."""
    return [drag_series(dash, cache=k == 0, **kwargs) for k in range(n)]


def slider_step(dash: bh.DashPage, key: str, timeout: float = 60.0) -> float:
    """One step of the period slider with an arrow key on its focused thumb: ms from the
    thumb's new value to the x chart's new data, timed as the drag times its last value."""
    geo = dash.page.evaluate(JS_DRAG_ARM, [r"^T period", X_CHART])
    if geo is None:
        raise RuntimeError("no period slider on the page")
    dash.page.evaluate(JS_FOCUS_THUMB, r"^T period")
    dash.page.keyboard.press(key)
    deadline = time.monotonic() + timeout
    while not dash.page.evaluate("() => window.__benchDrag.changes.length > 0"):
        if time.monotonic() > deadline:
            dash.page.evaluate(JS_DRAG_DONE)
            raise TimeoutError(f"no new chart data {timeout:.0f} s after a slider step")
        time.sleep(0.05)
    rec = dash.page.evaluate(JS_DRAG_DONE)
    moved = [t for t, v in rec["values"] if float(v) != geo["value"]]
    if not moved:
        raise RuntimeError(f"{key} did not move the period slider off {geo['value']:g}")
    return rec["changes"][0][0] - moved[0]


def slider_step_series(dash: bh.DashPage, n: int = 8, gap: float = 0.3) -> dict[str, Any]:
    """A single change made the way a drag makes them, the drag's baseline: ``n`` steps of
    the period slider by keyboard, down and up in turn from where the drag left it (both
    designs cached by two warm-up steps), ``gap`` s apart after each result."""
    times = []
    for k in range(n + 2):
        ms = slider_step(dash, "ArrowLeft" if k % 2 == 0 else "ArrowRight")
        dash.wait_idle()
        time.sleep(gap)
        if k >= 2:
            times.append(ms)
    return {"step_median_ms": float(np.median(times)), "step_ms": times}


def drag_median(drags: list[dict[str, Any]]) -> dict[str, Any]:
    """The drags' figures as one: the median of each (what the target divides), with
    every drag's time from the last value to its result kept in ``all_last_to_result_ms``."""
    keys = ("values_sent", "results_shown", "drag_ms", "fps", "last_to_result_ms")
    out: dict[str, Any] = {k: float(np.median([d[k] for d in drags])) for k in keys}
    out.update(values_planned=drags[0]["values_planned"], drags=len(drags),
               last_value=drags[-1]["last_value"], box_after=drags[-1]["box_after"],
               all_last_to_result_ms=[d["last_to_result_ms"] for d in drags])
    return out

#: Arms the drag's recording: every value the slider thumb takes (aria-valuenow, as the
#: page sends it), every animation frame, and every change of the x chart's data.
JS_DRAG_ARM = r"""([label, pattern]) => {
  const rxl = new RegExp(label, 'i');
  const lab = Array.from(document.querySelectorAll('label')).find((l) => rxl.test(l.textContent));
  const root = lab && document.getElementById(lab.htmlFor);
  const thumb = root && root.querySelector('[role=slider]');
  const track = root && (root.querySelector('[class*=Slider-track]') || root);
  if (!thumb) return null;
  const rx = new RegExp(pattern);
  const fingerprint = () => window.__benchFingerprint(window.__benchChart(rx)[1]);
  const rec = {values: [], frames: [], changes: [], fp: fingerprint(), live: true};
  window.__benchDrag = rec;
  const mo = new MutationObserver(() => {
    rec.values.push([performance.now(), thumb.getAttribute('aria-valuenow')]);
  });
  mo.observe(thumb, {attributes: true, attributeFilter: ['aria-valuenow']});
  const poll = (t) => {
    rec.frames.push(t);
    const fp = fingerprint();
    if (fp !== rec.fp) { rec.changes.push([performance.now(), fp]); rec.fp = fp; }
    if (rec.live) requestAnimationFrame(poll);
  };
  requestAnimationFrame(poll);
  rec.stop = () => { rec.live = false; mo.disconnect(); };
  const b = track.getBoundingClientRect(), tb = thumb.getBoundingClientRect();
  return {left: b.left, width: b.width, y: tb.top + tb.height / 2,
          thumbX: tb.left + tb.width / 2, value: parseFloat(thumb.getAttribute('aria-valuenow')),
          min: parseFloat(thumb.getAttribute('aria-valuemin')),
          max: parseFloat(thumb.getAttribute('aria-valuemax'))};
}"""

JS_FOCUS_THUMB = r"""(label) => {
  const rxl = new RegExp(label, 'i');
  const lab = Array.from(document.querySelectorAll('label')).find((l) => rxl.test(l.textContent));
  const thumb = lab && document.getElementById(lab.htmlFor)?.querySelector('[role=slider]');
  if (thumb) thumb.focus();
}"""

JS_DRAG_DONE = """() => {
  const r = window.__benchDrag;
  r.stop();
  return {values: r.values, frames: r.frames, changes: r.changes, fp: r.fp};
}"""


def drag_series(dash: bh.DashPage, values: tuple[float, ...] = DRAG_VALUES,
                seconds: float = DRAG_S, *, cache: bool = True) -> dict[str, Any]:
    """Drag the period slider through ``values`` in ``seconds`` with the mouse (their
    designs cached first, unless ``cache`` is False: a drag already did); how many results
    the page showed, its frame rate meanwhile, and the time from the last value to its
    result."""
    for v in (*values, DRAG_START) if cache else (DRAG_START,):   # the start of the drag
        measure_change(dash, r"\bperiod\b", f"{v:g}")
    dash.wait_idle()
    time.sleep(1.0)
    geo = dash.page.evaluate(JS_DRAG_ARM, [r"^T period", X_CHART])
    assert geo is not None, "no period slider on the page"

    def x_of(v: float) -> float:
        return geo["left"] + (v - geo["min"]) / (geo["max"] - geo["min"]) * geo["width"]

    mouse = dash.page.mouse
    mouse.move(geo["thumbX"], geo["y"])
    mouse.down()
    t0 = time.perf_counter()
    x = geo["thumbX"]
    for k, v in enumerate(values):
        x = x_of(v)
        mouse.move(x, geo["y"])
        time.sleep(max(0.0, t0 + (k + 1) * seconds / len(values) - time.perf_counter()))
    def settled(quiet: float = 0.3, limit: float = 3.0) -> float:
        # The page may draw at a few frames/s: read the thumb once it has kept its value.
        now, since, end = None, time.perf_counter(), time.perf_counter() + limit
        while time.perf_counter() < end:
            v = float(dash.slider_value(r"^T period") or "nan")
            if v != now:
                now, since = v, time.perf_counter()
            elif time.perf_counter() - since >= quiet:
                break
            time.sleep(0.05)
        return now

    # A step of the slider is about a pixel: nudge until the thumb is on the last value.
    for _ in range(6):
        now = settled()
        if abs(now - values[-1]) < 1e-9:
            break
        x += 1.0 if now < values[-1] else -1.0
        mouse.move(x, geo["y"])
    mouse.up()
    # The release may still land a step off (the pixel-to-value rounding is the page's):
    # the arrow keys then move the focused thumb exactly one step each, as a user would.
    for _ in range(6):
        now = settled()
        if abs(now - values[-1]) < 1e-9:
            break
        dash.page.evaluate(JS_FOCUS_THUMB, r"^T period")
        dash.page.keyboard.press("ArrowRight" if now < values[-1] else "ArrowLeft")
    dash.wait_idle()
    time.sleep(2.5)                              # every result of the drag is in
    rec = dash.page.evaluate(JS_DRAG_DONE)
    sent = [(t, float(v)) for t, v in rec["values"]]
    distinct = [sent[k] for k in range(len(sent)) if k == 0 or sent[k][1] != sent[k - 1][1]]
    if not distinct:
        raise RuntimeError("the drag moved no slider value")
    t_first, t_last = distinct[0][0], distinct[-1][0]
    frames = [t for t in rec["frames"] if t_first <= t <= t_last]
    fps = (len(frames) - 1) / ((t_last - t_first) / 1e3) if len(frames) > 1 else float("nan")
    shown = [c for c in rec["changes"] if c[0] >= t_first]
    final = next((c[0] for c in shown if c[1] == rec["fp"]), float("nan"))
    last_value = distinct[-1][1]
    box = dash.box(r"\bperiod\b").input_value()
    return {"values_sent": len(distinct), "values_planned": len(values),
            "last_value": last_value, "box_after": box,
            "results_shown": len(shown), "drag_ms": t_last - t_first, "fps": fps,
            "last_to_result_ms": final - t_last}


def print_drag(drags: list[dict[str, Any]]) -> None:
    print()
    for k, d in enumerate(drags, 1):
        print(f"slider drag {k}: {d['values_sent']} of {d['values_planned']} values sent in "
              f"{d['drag_ms']:.0f} ms (last {d['last_value']:g} s, box shows "
              f"{d['box_after']}); {d['results_shown']} results shown; the page drew "
              f"{d['fps']:.1f} frames/s meanwhile; last value → its result "
              f"{d['last_to_result_ms']:.0f} ms")
    m = drag_median(drags)
    print(f"median of {len(drags)} drags: last value → its result "
          f"{m['last_to_result_ms']:.0f} ms, {m['results_shown']:.0f} results shown, "
          f"{m['fps']:.1f} frames/s")


#: Issue 17's targets, each against a figure measured in the same run.
PAUSED_RATIO = 1.5       # paused: dashboard median ≤ 1.5 × the floor's
PLAYING_RATIO = 1.3      # playing: ≤ 1.3 × the floor's
PUSH_MS = 25.0           # the server's push, median
RESOLVE_RATIO = 1.5      # a re-solve ≤ 1.5 × a cache hit
DRAG_RATIO = 1.5         # slider drag: last value → its result ≤ 1.5 × a single change
GPU_CMD = "python benchmarks/bench_browser_latency.py --both --gpu --check"


def targets(mode: str, results: list[dict[str, Any]], floor: list[dict[str, Any]],
            drag: dict[str, Any] | None, gpu: bool, step: dict[str, Any] | None = None
            ) -> list[tuple[str, float, float, str]]:
    """(target, measured, limit, unit) rows; met when measured ≤ limit. The drag is held
    to one slider step (``step``, :func:`slider_step_series`) when it was measured, else
    to series 1."""
    # A re-solve's values are filled in (new values need several characters), which costs
    # the page more than one typed key: it compares with cache hits filled in the same way.
    cache = results[0]
    rows: list[tuple[str, float, float, str]] = []
    if floor:
        limit = PAUSED_RATIO if mode == "paused" else PLAYING_RATIO
        rows.append((f"{mode}: dashboard / floor (medians {cache['plot_median_ms']:.0f} / "
                     f"{floor[0]['plot_median_ms']:.0f} ms)",
                     cache["plot_median_ms"] / floor[0]["plot_median_ms"], limit, "×"))
    rows.append(("server push, median (cache hits)", cache["push_ms"], PUSH_MS, "ms"))
    if len(results) >= 3:            # not with --quick
        resolve, filled = results[1], results[2]
        rows.append((f"re-solve / cache hit, both filled in (medians "
                     f"{resolve['plot_median_ms']:.0f} / {filled['plot_median_ms']:.0f} ms)",
                     resolve["plot_median_ms"] / filled["plot_median_ms"], RESOLVE_RATIO,
                     "×"))
    if drag is not None:
        last, typed = drag["last_to_result_ms"], cache["plot_median_ms"]
        if step is not None:
            one = step["step_median_ms"]
            rows.append((f"drag: last value → its result / one slider step (medians "
                         f"{last:.0f} / {one:.0f} ms; / a typed change {last / typed:.2f}×)",
                         last / one, DRAG_RATIO, "×"))
        else:
            rows.append((f"drag: last value → its result / a single change (medians "
                         f"{last:.0f} / {typed:.0f} ms)", last / typed, DRAG_RATIO, "×"))
    if gpu:
        rows.append(("with a GPU: dashboard median (cache hits)", cache["plot_median_ms"],
                     TARGET_MS, "ms"))
    return rows


def print_targets(mode: str, rows: list[tuple[str, float, float, str]]) -> bool:
    print(f"\ntargets, timeline {mode} (issue 17):")
    ok = True
    for name, value, limit, unit in rows:
        met = value <= limit
        ok &= met
        v = f"{value:.2f}{unit}" if unit == "×" else f"{value:.1f} {unit}"
        lim = f"{limit:g}{unit}" if unit == "×" else f"{limit:g} {unit}"
        print(f"  {name:72s} {v:>9s}  ≤ {lim:<7s} {'met' if met else 'MISSED'}")
    return ok


def main(argv: list[str] | None = None, browser: Any = None) -> int:
    """The command line; ``browser``: a Playwright browser to use instead of launching
    Debian's Chromium (then ``--gpu`` and ``--software-2d`` are the caller's to set)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--changes", type=int, default=20, help="changes per series (20)")
    p.add_argument("--url", help="measure an already running dashboard instead")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=800)
    p.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    p.add_argument("--paused", action="store_true",
                   help="pause the timeline first: the page then redraws the 3D view only "
                        "when something changes, which separates the dashboard's own "
                        "latency from the software-GL frame time of playback")
    p.add_argument("--both", action="store_true",
                   help="measure paused, then playing (each with its own floor)")
    p.add_argument("--no-floor", action="store_true",
                   help="skip the baseline: the same period changes on "
                        f"{FLOOR_SCRIPT} (viser alone, nothing computed)")
    p.add_argument("--floor", choices=FLOORS, default="content",
                   help="content (default): the floor shows the dashboard's charts, scene "
                        "and timeline, two precomputed runs swapped; bare: eight synthetic "
                        "charts and no scene change (the floor before 16 Dec 2026, 22:00)")
    p.add_argument("--no-drag", action="store_true", help="skip the slider drag")
    p.add_argument("--rounds", type=int, default=ROUNDS,
                   help=f"rounds of series 1 and the floor's, in turn ({ROUNDS}): the "
                        "changes are split between them")
    p.add_argument("--quick", action="store_true",
                   help="series 1 and the floor's only (the paused or playing ratio and "
                        "the push): no series 2-4, no drags")
    p.add_argument("--drags", type=int, default=DRAGS,
                   help=f"slider drags per mode, the target on their median ({DRAGS})")
    p.add_argument("--gpu", action="store_true",
                   help=f"hardware GL instead of SwiftShader (a machine with a GPU); adds "
                        f"the {TARGET_MS:.0f} ms target")
    p.add_argument("--software-2d", action="store_true",
                   help="SwiftShader for WebGL only: the page composited and its canvases "
                        "drawn by Skia on the CPU (what Chromium does without a usable GPU "
                        "for all but WebGL); here the closest to a fast page")
    p.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    args = p.parse_args(argv)
    if args.gpu and args.software_2d:
        p.error("--gpu and --software-2d exclude each other")
    for name, value, low, high in (("--changes", args.changes, 2, 500),
                                   ("--rounds", args.rounds, 1, 20),
                                   ("--drags", args.drags, 0, 20)):
        if not low <= value <= high:
            p.error(f"{name} {value}: allowed {low} to {high}")
    if args.rounds > args.changes:
        p.error(f"--rounds {args.rounds}: at most --changes ({args.changes}), each round "
                f"needs a change")
    reason = bh.browser_unavailable()
    if reason:
        print(f"cannot run: {reason}", file=sys.stderr)
        return 2

    from playwright.sync_api import sync_playwright

    modes = ["paused", "playing"] if args.both else ["paused" if args.paused else "playing"]
    all_ok = True
    dump: dict[str, Any] = {"viewport": [args.width, args.height], "gpu": args.gpu,
                            "software_2d": args.software_2d}
    with contextlib.ExitStack() as stack:
        if browser is None:
            pw = stack.enter_context(sync_playwright())
            browser = bh.launch_chromium(pw, gpu=args.gpu, software_2d=args.software_2d)
            stack.callback(browser.close)
        features = bh.gpu_features(browser)
        dump["chromium"] = features
        print("chromium: " + ", ".join(f"{k.lower()} {features.get(k, '?')}" for k in
                                       ("Compositing", "Canvas", "WebGL")))
        for mode in modes:
            ok, dump[mode] = run_mode(browser, mode, args)
            all_ok &= ok
    if not args.gpu:
        print(f"\nthe {TARGET_MS:.0f} ms target needs hardware GL; on a machine with a GPU "
              f"run:\n  {GPU_CMD}")
    if args.json:
        args.json.write_text(json.dumps(dump, indent=2, default=str))
    return 1 if (args.check and not all_ok) else 0


def run_mode(browser: Any, mode: str, args: argparse.Namespace) -> tuple[bool, dict]:
    """Series 1 on the dashboard and on the floor in alternating rounds (``--rounds``),
    then series 2-4 (and the drags) on the dashboard, with the timeline in ``mode``;
    prints the tables and the targets; (all met, the figures)."""
    n = args.changes
    args.paused = mode == "paused"
    print(f"\n=== timeline {mode} · load average {_load()} ===")
    drags: list[dict[str, Any]] = []
    steps: list[dict[str, Any]] = []
    ours: list[dict[str, Any]] = []     # series 1, a part per round
    theirs: list[dict[str, Any]] = []   # the floor's
    fps: list[float] = []
    floor_name = f"floor ({args.floor}): period 4/5"
    with contextlib.ExitStack() as stack:
        dash_url = args.url or stack.enter_context(running("app.py"))
        floor_url = None if args.no_floor else stack.enter_context(running(
            FLOOR_SCRIPT, ("--bare",) if args.floor == "bare" else ()))
        for k, size in enumerate(round_sizes(n, 1 if floor_url is None else args.rounds)):
            # ABBA: the drift of a noisy machine falls on both sides alike
            for who in ("dash", "floor") if k % 2 == 0 else ("floor", "dash"):
                if who == "dash":
                    (part,), f, _ = measure(browser, "app.py", dash_url, args,
                                            lambda d, m=size: [cache_hit_series(d, m)])
                    ours.append(part)
                    fps.append(f)
                elif floor_url is not None:
                    (part,), _, _ = measure(browser, FLOOR_SCRIPT, floor_url, args,
                                            lambda d, m=size: [cache_hit_series(d, m,
                                                                                floor_name)])
                    theirs.append(part)

        def on_dashboard(d: bh.DashPage) -> list[dict[str, object]]:
            out = dashboard_series(d, n)
            if not args.no_drag and args.drags > 0:
                drags.extend(drag_runs(d, args.drags))
                steps.append(slider_step_series(d))
            return out

        rest, fps_after = [], fps[-1]
        if not args.quick:
            rest, _, fps_after = measure(browser, "app.py", dash_url, args, on_dashboard)
    results = [merge_series(ours), *rest]
    floor = [merge_series(theirs)] if theirs else []
    print_table(f"keypress → new plot painted in the page, {n} changes per series "
                f"(series 1 and the floor in {len(ours)} alternating rounds), timeline "
                f"{mode} (frames/s at the end: {fps_after:.1f}; load average {_load()})",
                results + floor)
    drag = drag_median(drags) if drags else None
    step = steps[0] if steps else None
    if drags:
        print_drag(drags)
    if step is not None:
        print(f"one slider step (arrow key, cached), median of {len(step['step_ms'])}: "
              f"{step['step_median_ms']:.0f} ms "
              f"({', '.join(f'{x:.0f}' for x in step['step_ms'])})")
    ok = print_targets(mode, targets(mode, results, floor, drag, args.gpu, step))
    return ok, {"fps": fps[0], "fps_after": fps_after, "series": results, "floor": floor,
                "drag": drag, "drags": drags, "step": step, "load": _load()}


def _load() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


if __name__ == "__main__":
    sys.exit(main())
