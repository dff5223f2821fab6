"""Where one change's time goes, on both sides: ``python benchmarks/profile_change.py``.

The dashboard runs in this process (:func:`orbitland_viz.dashboard.create_app`), a headless
Chromium tab shows it (as ``bench_browser_latency.py``), and the period is typed into the
page, alternating 4.0 s / 5.0 s (cache hits), ``--changes`` times (6 by default), after two
warm-up changes. For each change it records:

- the server: the pipeline's stages (design, simulate, metrics) and each stage of the
  push, as the dashboard itself times them (``Outcome.timings["push_stages"]``);
- the wire: a protocol-level websocket client beside the tab
  (``browser_helpers.WsClient``) records every frame the server sends from the keypress
  until the page is quiet again (0.6 s after the result, or ``--tail``), decoded into its
  messages: type, target (a GUI element's title or a scene node's name), count and bytes
  (msgpack plus the raw array buffers the message refers to), and the time viser's event
  loop takes to serialize them (msgpack + zstd, re-done on the decoded frames);
- the page: a CDP trace (``devtools.timeline``) over the same span, the main thread's
  self time by kind (scripting, style and layout, paint and compositing, GC, other), the
  websocket worker's (decoding), and the GPU process's.

It prints the medians over the changes; ``--json`` writes everything, ``--trace`` the
last change's raw trace (open it in Chromium's Performance panel). ``--paused`` pauses
the timeline first. Not a pass/fail benchmark: it says where to cut (docs/browser_tests.md).
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
import struct
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "browser"))
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))

import browser_helpers as bh  # noqa: E402
from bench_browser_latency import alternating_periods, measure_change, open_page  # noqa: E402
from dashboard_helpers import camera_message  # noqa: E402

#: Trace events by kind; the rest of the main thread's busy time is "other".
KINDS = {
    "scripting": {"FunctionCall", "EvaluateScript", "TimerFire", "FireAnimationFrame",
                  "EventDispatch", "RunMicrotasks", "v8.compile", "v8.compileModule",
                  "V8.Execute", "v8.run", "v8.callFunction", "XHRReadyStateChange",
                  "FireIdleCallback", "HandlePostMessage", "ParseHTML", "v8.evaluateModule"},
    "style+layout": {"UpdateLayoutTree", "Layout", "RecalculateStyles", "UpdateLayerTree",
                     "PrePaint", "ScheduleStyleRecalculation", "InvalidateLayout",
                     "IntersectionObserverController::computeIntersections",
                     "HitTest", "ResizeObserverController::handleObservations"},
    "paint+composite": {"Paint", "PaintImage", "Layerize", "Commit", "CompositeLayers",
                        "RasterTask", "UpdateLayer", "PaintSetup", "Decode Image",
                        "Animation Frame Fired", "BeginMainThreadFrame",
                        "ProxyMain::BeginMainFrame"},
    "GC": {"MinorGC", "MajorGC", "V8.GCScavenger", "V8.GCCompactor", "V8.GC_MC_BACKGROUND",
           "BlinkGC.AtomicPhase", "V8.GCFinalizeMC", "V8.GCIncrementalMarking",
           "ThreadState::performIdleLazySweep", "V8.GC_SCAVENGER_BACKGROUND",
           "CppGC.IncrementalSweep", "V8.GC_MC_BACKGROUND_MARKING"},
}
KIND_OF = {name: kind for kind, names in KINDS.items() for name in names}
#: Top-level task events: their time not covered by a known kind is "other".
TASKS = {"RunTask", "ThreadControllerImpl::RunTask", "ThreadPool_RunTask"}
CATEGORIES = ("devtools.timeline,disabled-by-default-devtools.timeline,"
              "disabled-by-default-devtools.timeline.frame,v8,blink.user_timing,gpu")


# --- the wire -----------------------------------------------------------------------------

def _placeholders(obj: Any, out: list[int]) -> None:
    if isinstance(obj, dict):
        if "__binary_index" in obj and "dtype" in obj:
            out.append(int(obj["__binary_index"]))
            return
        for v in obj.values():
            _placeholders(v, out)
    elif isinstance(obj, list | tuple):
        for v in obj:
            _placeholders(v, out)


def decode_frame(frame: bytes) -> tuple[list[dict[str, Any]], float]:
    """(messages with "bytes", serialization ms) of one viser 1.1.1 frame: two uint64
    sizes, the zstd msgpack of ``{"messages", "binaryBufferLengths"}``, raw buffers."""
    import msgspec
    import zstandard

    size, compressed = struct.unpack_from("<QQ", frame, 0)
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + compressed],
                                                    max_output_size=size)
    payload = msgspec.msgpack.decode(inner)
    lengths = payload.get("binaryBufferLengths", [])
    t0 = time.perf_counter()                       # what the event loop does per frame
    zstandard.ZstdCompressor(level=1).compress(msgspec.msgpack.encode(payload))
    ser_ms = 1e3 * (time.perf_counter() - t0)
    out = []
    for m in payload["messages"]:
        refs: list[int] = []
        _placeholders(m, refs)
        m["bytes"] = len(msgspec.msgpack.encode(m)) + sum(lengths[i] for i in refs)
        out.append(m)
    return out, ser_ms


def wire_summary(app: Any, frames: list[tuple[float, bytes]], t0: float
                 ) -> dict[str, Any]:
    """Messages by (type, target): count, bytes, first arrival after t0 (ms)."""
    names = _gui_names(app)
    rows: dict[str, list[float]] = {}
    total = 0
    ser = 0.0
    for t, data in frames:
        msgs, ser_ms = decode_frame(data)
        ser += ser_ms
        total += len(data)
        for m in msgs:
            target = m.get("name") or names.get(str(m.get("uuid", "")), str(m.get("uuid", "")))
            what = m.get("type", "?")
            if what == "GuiUpdateMessage":
                what += "(" + ",".join(sorted(m.get("updates", {}))) + ")"
            key = f"{what} {target}"
            row = rows.setdefault(key, [0, 0, 1e3 * (t - t0)])
            row[0] += 1
            row[1] += m["bytes"]
    return {"frames": len(frames), "bytes": total, "serialize_ms": ser,
            "messages": {k: {"count": v[0], "bytes": v[1], "first_ms": v[2]}
                         for k, v in rows.items()}}


def _gui_names(app: Any) -> dict[str, str]:
    """uuid → a readable name for the dashboard's GUI elements."""
    out: dict[str, str] = {}
    for key, handle in app.plots.handles.items():
        out[handle._impl.uuid] = f"chart:{key}"
    for attr in ("phase", "phase_y"):
        out[getattr(app, attr).handle._impl.uuid] = f"plotly:{attr}"
    dp = app.design_panel
    for attr in ("text", "riccati", "gain", "constraint"):
        out[getattr(dp, attr)._impl.uuid] = f"design:{attr}"
    out[app.touchdown.text._impl.uuid] = "touchdown:text"
    out[app.basin.plot._impl.uuid] = "plotly:basin"
    out[app.robustness.plot._impl.uuid] = "plotly:robustness"
    st = app.status
    for attr in ("result", "progress", "message"):
        out[getattr(st, attr)._impl.uuid] = f"status:{attr}"
    pb = app.playback
    for attr in ("readout", "scrub", "play_button"):
        out[getattr(pb, attr)._impl.uuid] = f"playback:{attr}"
    out[app.share.code_text._impl.uuid] = "share:code"
    out[app.share.compare._impl.uuid] = "share:compare"
    return out


# --- the page -----------------------------------------------------------------------------

def trace_summary(events: list[dict[str, Any]]) -> dict[str, float]:
    """Self time (ms) by kind on the renderer's main thread, the websocket worker and
    the GPU process, from a devtools.timeline trace."""
    threads: dict[tuple[int, int], str] = {}
    procs: dict[int, str] = {}
    for e in events:
        if e.get("ph") == "M" and e.get("name") == "thread_name":
            threads[(e["pid"], e["tid"])] = e["args"]["name"]
        if e.get("ph") == "M" and e.get("name") == "process_name":
            procs[e["pid"]] = e["args"]["name"]
    by_thread: dict[tuple[int, int], list[dict[str, Any]]] = collections.defaultdict(list)
    for e in events:
        if e.get("ph") == "X" and "dur" in e:
            by_thread[(e["pid"], e["tid"])].append(e)
    out: dict[str, float] = collections.defaultdict(float)
    for key, evs in by_thread.items():
        tname = threads.get(key, "")
        if tname == "CrRendererMain":
            where = "main"
        elif tname.startswith("DedicatedWorker"):
            where = "worker"
        elif tname in ("CrGpuMain", "VizCompositorThread"):
            where = "gpu" if tname == "CrGpuMain" else "viz"
        else:
            continue
        _self_times(evs, where, out)
    return dict(out)


def _self_times(evs: list[dict[str, Any]], where: str, out: dict[str, float]) -> None:
    """Add each known event's self time (its duration minus its children's, for properly
    nested events of one thread) to ``out["<where>:<kind>"]``; the top-level tasks' time
    outside known events is "other"."""
    evs.sort(key=lambda e: (e["ts"], -e["dur"]))
    stack: list[list[Any]] = []   # [end, kind, duration, children's time]

    def close_until(ts: float) -> None:
        while stack and stack[-1][0] <= ts:
            _end, kind, dur, child = stack.pop()
            if kind is not None:
                out[f"{where}:{kind}"] += (dur - child) / 1e3
            if stack:
                stack[-1][3] += dur

    for e in evs:
        close_until(e["ts"])
        name = e["name"]
        kind = KIND_OF.get(name)
        if kind is None and not stack and name in TASKS:
            kind = "other"
        if where == "main" and not stack:
            out[f"top:{name}"] += e["dur"] / 1e3
        if kind is None and stack:
            continue    # unknown nested work stays in its parent's time
        stack.append([e["ts"] + e["dur"], kind, e["dur"], 0.0])
    close_until(float("inf"))


class Tracer:
    """A CDP ``Tracing`` session on one page."""

    def __init__(self, page: Any) -> None:
        self.cdp = page.context.new_cdp_session(page)
        self.events: list[dict[str, Any]] = []
        self._done = threading.Event()
        self.cdp.on("Tracing.dataCollected", lambda p: self.events.extend(p["value"]))
        self.cdp.on("Tracing.tracingComplete", lambda _p: self._done.set())

    def start(self) -> None:
        self.events = []
        self._done.clear()
        self.cdp.send("Profiler.enable")
        self.cdp.send("Profiler.setSamplingInterval", {"interval": 250})
        self.cdp.send("Profiler.start")
        self.cdp.send("Tracing.start", {"categories": CATEGORIES,
                                        "transferMode": "ReportEvents"})

    def stop(self, page: Any, timeout: float = 30.0) -> list[dict[str, Any]]:
        self.profile = self.cdp.send("Profiler.stop")["profile"]
        self.cdp.send("Tracing.end")
        deadline = time.monotonic() + timeout
        while not self._done.is_set() and time.monotonic() < deadline:
            page.wait_for_timeout(50)   # lets playwright dispatch the CDP events
        return self.events


def js_self_time(profile: dict[str, Any], top: int = 14) -> dict[str, float]:
    """Self time (ms) of the page's JavaScript by function and script, from a sampled
    CPU profile (``Profiler``): which library the scripting time is spent in."""
    nodes = {n["id"]: n for n in profile["nodes"]}
    deltas = profile.get("timeDeltas", [])
    out: dict[str, float] = collections.defaultdict(float)
    for node_id, dt in zip(profile.get("samples", []), [*deltas[1:], 0], strict=False):
        cf = nodes[node_id]["callFrame"]
        url = cf.get("url", "").rsplit("/", 1)[-1].split("?")[0]
        name = cf.get("functionName") or "(anonymous)"
        if name in ("(idle)", "(program)"):
            continue
        out[f"{name} {url}:{cf.get('lineNumber', 0)}"] += dt / 1e3
    best = sorted(out.items(), key=lambda kv: -kv[1])[:top]
    return dict(best)


# --- the run ------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--changes", type=int, default=6)
    p.add_argument("--paused", action="store_true")
    p.add_argument("--tail", type=float, default=0.6,
                   help="seconds recorded after the result is painted (0.6)")
    p.add_argument("--json", type=Path)
    p.add_argument("--trace", type=Path, help="write the last change's raw trace here")
    args = p.parse_args(argv)
    reason = bh.browser_unavailable()
    if reason:
        print(f"cannot run: {reason}", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    import orbitland_viz
    from orbitland_viz.dashboard import create_app

    print(f"orbitland_viz from {Path(orbitland_viz.__file__).parent}")
    app = create_app(port=0)
    rec = bh.WsClient(app.url, hello=camera_message(), keep_frames=True)
    changes: list[dict[str, Any]] = []
    try:
        with sync_playwright() as pw:
            browser = bh.launch_chromium(pw)
            context, dash, _ = open_page(browser, app.url, bh.VIEWPORT, args.paused)
            tracer = Tracer(dash.page)
            for v in ("4", "5"):                    # warm-up: both designs cached
                measure_change(dash, r"\bperiod\b", v)
                time.sleep(0.5)
            events: list[dict[str, Any]] = []
            for v in alternating_periods(args.changes):
                tracer.start()
                time.sleep(0.2)
                start, _ = rec.snapshot()
                t0 = time.perf_counter()
                page_rec = measure_change(dash, r"\bperiod\b", v)
                time.sleep(args.tail)
                events = tracer.stop(dash.page)
                frames = rec.since(start)
                outcome = app.last_outcome
                timings = dict(outcome.timings) if outcome is not None else {}
                timings["push_stages"] = {k[5:]: v for k, v in timings.items()
                                          if k.startswith("push:")}
                changes.append({
                    "value": v, "page": {k: page_rec.get(k) for k in
                                         ("plot", "arrive", "status", "frames")},
                    "server": timings, "wire": wire_summary(app, frames, t0),
                    "trace": trace_summary(events), "js": js_self_time(tracer.profile)})
                time.sleep(0.3)
            if args.trace:
                args.trace.write_text(json.dumps({"traceEvents": events}))
            context.close()
            browser.close()
    finally:
        rec.close()
        app.stop()
    report(changes, args)
    if args.json:
        args.json.write_text(json.dumps(changes, indent=1, default=str))
    return 0


def _med(values: list[float]) -> float:
    vals = [v for v in values if v is not None]
    return statistics.median(vals) if vals else float("nan")


def report(changes: list[dict[str, Any]], args: argparse.Namespace) -> None:
    state = "paused" if args.paused else "playing"
    n = len(changes)
    print(f"\none period change (4.0/5.0 s, cache hits), timeline {state}, medians of {n}")
    print(f"page: plot painted {_med([c['page']['plot'] for c in changes]):.0f} ms, chart "
          f"batch arrived {_med([c['page']['arrive'] for c in changes]):.0f} ms, status "
          f"{_med([c['page']['status'] for c in changes]):.0f} ms after the keypress")
    s = [c["server"] for c in changes]
    print("\nserver (ms): " + " · ".join(
        f"{k.removesuffix('_ms')} {_med([x.get(k) for x in s]):.1f}"
        for k in ("design_ms", "simulate_ms", "metrics_ms", "push_ms")))
    stages = sorted({k for x in s for k in x.get("push_stages", {})},
                    key=lambda k: -_med([x.get("push_stages", {}).get(k, 0.0) for x in s]))
    for k in stages:
        print(f"  push: {k:28s} {_med([x.get('push_stages', {}).get(k, 0.0) for x in s]):7.1f}")
    w = [c["wire"] for c in changes]
    print(f"\nwire: {_med([x['frames'] for x in w]):.0f} frames, "
          f"{_med([x['bytes'] for x in w]) / 1e3:.0f} kB per change; serialization "
          f"(msgpack + zstd) {_med([x['serialize_ms'] for x in w]):.1f} ms")
    keys = sorted({k for x in w for k in x["messages"]},
                  key=lambda k: -_med([x["messages"].get(k, {}).get("bytes", 0) for x in w]))
    print(f"  {'message target':68s} {'count':>5s} {'kB':>7s} {'first':>7s}")
    for k in keys:
        rows = [x["messages"].get(k) for x in w]
        got = [r for r in rows if r is not None]
        print(f"  {k[:68]:68s} {_med([r['count'] for r in got]):5.0f} "
              f"{_med([r['bytes'] for r in got]) / 1e3:7.1f} "
              f"{_med([r['first_ms'] for r in got]):5.0f}ms"
              + ("" if len(got) == n else f"  (in {len(got)}/{n})"))
    tr = [c["trace"] for c in changes]
    kinds = sorted({k for x in tr for k in x})
    span = args.tail
    print(f"\npage CPU from the keypress to {span:g} s after the paint (ms, self time):")
    for k in [k for k in kinds if not k.startswith("top:")]:
        print(f"  {k:28s} {_med([x.get(k, 0.0) for x in tr]):7.1f}")
    tops = sorted([k for k in kinds if k.startswith("top:")],
                  key=lambda k: -_med([x.get(k, 0.0) for x in tr]))[:10]
    print("  main thread, top-level events (total time):")
    for k in tops:
        print(f"    {k[4:]:40s} {_med([x.get(k, 0.0) for x in tr]):7.1f}")
    js = [c["js"] for c in changes]
    fns = sorted({k for x in js for k in x}, key=lambda k: -_med([x.get(k, 0.0) for x in js]))
    print("  JavaScript self time by function (sampled; the heaviest):")
    for k in fns[:16]:
        print(f"    {k[:70]:70s} {_med([x.get(k, 0.0) for x in js]):7.1f}")


if __name__ == "__main__":
    sys.exit(main())
