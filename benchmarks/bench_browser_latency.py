"""End-to-end latency in a real browser: ``python benchmarks/bench_browser_latency.py``.

From a key typed into a number box of the dashboard to the new result visible in the page,
measured inside the page (``performance.now()``), in headless Chromium against
``python app.py --host 127.0.0.1 --port <free port>`` started as a subprocess (or an
already running dashboard with ``--url``):

- ``t0``: the ``input`` event of the box (viser sends the value from that event). A
  one-character value ("4", "5") is typed with a real keystroke; a longer one ("4.1",
  "0.36") is filled in at once, as a paste would, because typing it key by key would send
  every prefix ("4", "4.", "4.1") as a change of its own. A filled value costs more in the
  page than a typed one (a period filled as "4.0" measures like series 3 below), so
  compare series 2 and 3 with themselves, not with series 1;
- *plot*: the first animation frame in which the uPlot chart "x and the platform λ*(t)"
  holds new data, then one more frame so that it has been painted;
- *status*: a ``MutationObserver`` sees the status line's timings change (the new result's
  "design … · simulate … ms" line);
- *arrive*: the batch of server messages holding the chart's new data reaches the page's
  main thread (a hook on viser's websocket worker); *in page* is plot − arrive, what the
  browser itself takes to apply and paint it.

Three series, ``--changes`` changes each (20 by default), after two warm-up changes:

1. the period T alternating 4.0 s / 5.0 s — the brief's case; after the first two changes
   both designs are in the design cache, so this re-simulates but does not re-solve;
2. the period T at values never used before (4.1, 4.2, …) — every change re-solves the
   periodic Riccati equation;
3. the initial x alternating 0.36 m / 0.46 m — re-simulates only.

For each it prints the median and the 90th percentile of both latencies, the split at the
chart batch's arrival, the server's stage timings that the status line reports, and the
page's frame rate.

Baseline, measured in the same run and browser (``--no-floor`` skips it): series 1 on
``benchmarks/latency_floor_app.py``, a bare viser page of the same shape (eight 2000-sample
charts sent in a batch of their own, a status line, a box and a plate under the same
lights, poses at 30 Hz) that computes nothing. The dashboard's figure over the floor's is
the ratio to quote; the floor alone says what this browser and viser cost.

Exit code 1 when the target is missed.

Target: at most 150 ms median for the paper case (series 1). What bounds it here: the
viser client applies a batch that touches the 3D scene on its next rendered frame, and a
GUI-only batch at once only when nothing waits before it (client/src/messageQueue.ts).
The dashboard therefore sends the charts in a batch of their own, before the scene. While
the timeline plays, poses are always waiting, so the charts wait for a frame and are
painted with the next one. Software GL (SwiftShader) takes ~100-140 ms per frame of this
scene, and its GPU process then uses ~1.6 of the 2 cores, which also slows the server.
Compare the figures with the printed frame rate; ``--paused`` measures without playback
frames.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "browser"))

import browser_helpers as bh  # noqa: E402

TARGET_MS = 150.0
#: The baseline server (run from the repository root, like ``app.py``).
FLOOR_SCRIPT = "benchmarks/latency_floor_app.py"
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
})()"""

#: Arms one measurement: records t0 at the (last) ``input`` event of a tagged box — the
#: event in which viser sends the value — then polls every animation frame for new chart
#: data and observes the status timings.
JS_ARM = r"""(pattern) => {
  const rx = new RegExp(pattern);
  let uuid = null;
  const chart = () => {
    const reg = (window.__viserTestpoints || {}).uplots || {};
    for (const [id, tp] of Object.entries(reg)) {
      const t = tp.chart.root.querySelector('.u-title');
      if (t && rx.test(t.textContent)) { uuid = id; return tp.chart; }
    }
    return null;
  };
  const fingerprint = () => {
    const u = chart();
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
  const timingRe = /design [\d.]+ ms \((?:cached|re-solved)\)[^\n]*/;
  const timing = () => {
    const m = document.body.innerText.match(timingRe);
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
           warmup: list[str]) -> dict[str, object]:
    for v in warmup:
        measure_change(dash, label, v)
        time.sleep(0.3)
    recs = []
    for v in values:
        recs.append(measure_change(dash, label, v))
        time.sleep(0.3)  # let playback frames settle between changes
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
    }
    return out


def open_page(browser: Any, url: str, args: argparse.Namespace) -> tuple[Any, bh.DashPage, float]:
    """A tab on ``url`` in its steady state (paused with ``--paused``), and its frame rate."""
    context, dash = bh.new_dash(browser, url, viewport={"width": args.width,
                                                         "height": args.height})
    dash.page.add_init_script(JS_ARRIVALS)
    dash.open()
    # Steady state first: viser's adaptive pixel ratio decides after 10 windows of 250 ms
    # of consecutive frames and then resizes the canvas (hundreds of ms with software GL);
    # those start-up resizes are not part of a change.
    time.sleep(SETTLE_S)
    if args.paused:
        dash.play_button().click()
        dash.wait_text(r"\bPlay\b")
    time.sleep(1.0)
    return context, dash, dash.fps(2000)


def dashboard_series(dash: bh.DashPage, n: int) -> list[dict[str, object]]:
    alternating = ["4" if i % 2 == 0 else "5" for i in range(n)]
    fresh = [f"{4.1 + 0.1 * i:.1f}" for i in range(n + 2)]
    fresh = [v for v in fresh if v != "5.0"][:n]  # 4.0 and 5.0 are cached
    results = [series(dash, "period 4.0/5.0 (cache hits)", r"\bperiod\b", alternating,
                      warmup=["4", "5"]),
               series(dash, "period, new values (re-solve)", r"\bperiod\b", fresh,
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
            run_series: Callable[[bh.DashPage], list[dict[str, object]]]
            ) -> tuple[list[dict[str, object]], float, float]:
    """Start ``script`` (unless ``url`` is given), open a tab, run the series on it."""
    server = None
    if url is None:
        t0 = time.perf_counter()
        server = bh.DashboardServer(script=script)
        url = server.wait_ready()
        print(f"{script}: up in {time.perf_counter() - t0:.1f} s at {url}")
    try:
        context, dash, fps = open_page(browser, url, args)
        print(f"  page {args.width}x{args.height}: {fps:.1f} frames/s "
              f"({1e3 / max(fps, 1e-3):.0f} ms per frame)")
        results = run_series(dash)
        fps_after = dash.fps(2000)
        context.close()
        return results, fps, fps_after
    finally:
        if server is not None:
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


def main(argv: list[str] | None = None) -> int:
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
    p.add_argument("--no-floor", action="store_true",
                   help="skip the baseline: the same period changes on "
                        f"{FLOOR_SCRIPT} (viser alone, nothing computed)")
    args = p.parse_args(argv)
    reason = bh.browser_unavailable()
    if reason:
        print(f"cannot run: {reason}", file=sys.stderr)
        return 2

    from playwright.sync_api import sync_playwright

    n = args.changes
    floor: list[dict[str, object]] = []
    with sync_playwright() as pw:
        browser = bh.launch_chromium(pw)
        try:
            results, fps, fps_after = measure(browser, "app.py", args.url, args,
                                              lambda d: dashboard_series(d, n))
            if not args.no_floor:
                alternating = ["4" if i % 2 == 0 else "5" for i in range(n)]
                floor, _, _ = measure(
                    browser, FLOOR_SCRIPT, None, args,
                    lambda d: [series(d, "floor: period 4/5, viser alone", r"\bperiod\b",
                                      alternating, warmup=["4", "5"])])
        finally:
            browser.close()

    state = "timeline paused" if args.paused else "timeline playing"
    print_table(f"keypress → new plot painted in the page, {n} changes per series, {state} "
                f"(frames/s at the end: {fps_after:.1f})", results + floor)
    paper = results[0]
    met = paper["plot_median_ms"] <= TARGET_MS
    print(f"\ntarget ≤ {TARGET_MS:.0f} ms median (period 4.0/5.0): "
          f"{'met' if met else 'NOT met'} ({paper['plot_median_ms']:.0f} ms)")
    if floor:
        base = floor[0]
        print(f"baseline (viser alone, same page shape, nothing computed): "
              f"{base['plot_median_ms']:.0f} ms median; the dashboard takes "
              f"{paper['plot_median_ms'] / base['plot_median_ms']:.2f}× that, "
              f"{paper['plot_median_ms'] - base['plot_median_ms']:+.0f} ms")
    if args.json:
        args.json.write_text(json.dumps({"fps": fps, "fps_after": fps_after,
                                         "viewport": [args.width, args.height],
                                         "series": results, "floor": floor}, indent=2))
    return 0 if met else 1                                 # a missed target is an error


if __name__ == "__main__":
    sys.exit(main())
