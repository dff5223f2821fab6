"""``orbitland video``'s speed target: a 60 s run at 4×, 30 fps, 1280×720 (450 frames) in
at most 60 s, on this machine.

Run: ``.venv/bin/python benchmarks/bench_video.py [--repeats N] [--check] [--no-browser]``.

Printed, medians over the repeats:

- ``render``: :func:`orbitland_viz.video.render` of paper case 1 to MP4 (H.264 by the
  ffmpeg inside imageio-ffmpeg), the whole call: meshes, static layer, 450 frames drawn
  and encoded (the target: ≤ 60 s);
- ``draw only``: the same frames drawn without encoding, per frame; the rest of
  ``render`` is the encoder;
- the baseline, measured in the same run: headless Chromium (Debian's, SwiftShader WebGL)
  showing the HTML replay of the same run at 1280×720, one ``page.screenshot`` per frame
  with no seeking at all, i.e. the least a browser-based video would cost per frame, and
  the ratio of 450 such frames to ``render``.

``--check`` exits 1 when ``render`` misses the target.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import orbitland_viz as ov
from orbitland_viz import replay, video

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "browser"))

TARGET_S = 60.0
SETTINGS = video.VideoSettings(fps=30.0, speed=4.0, width=1280, height=720)
BROWSER_FRAMES = 5
#: A screenshot waits for the next WebGL frame, which SwiftShader draws slowly at 720p.
SCREENSHOT_TIMEOUT_MS = 180_000


def time_render(run: ov.Run, folder: Path) -> tuple[float, int]:
    t0 = time.perf_counter()
    res = video.render(run, folder / "landing.mp4", SETTINGS)
    return time.perf_counter() - t0, res.frames


def time_draw(run: ov.Run, frames: int = 90) -> float:
    comp = video.Composer(run, SETTINGS)
    comp.frame(0.0)             # compiled code loaded
    times = comp.times[:: max(1, len(comp.times) // frames)][:frames]
    t0 = time.perf_counter()
    for t in times:
        comp.frame(float(t))
    return (time.perf_counter() - t0) / len(times)


def time_browser_screenshot(run: ov.Run, folder: Path) -> float | None:
    """Seconds per screenshot of the HTML replay in headless Chromium, or None."""
    import browser_helpers as bh

    reason = bh.browser_unavailable()
    if reason:
        print(f"baseline skipped: {reason}")
        return None
    from playwright.sync_api import sync_playwright

    path = folder / "replay.html"
    replay.export_html(run, path, fps=SETTINGS.fps / SETTINGS.speed, speed=SETTINGS.speed)
    with sync_playwright() as p:
        browser = bh.launch_chromium(p)
        try:
            page = browser.new_page(viewport={"width": SETTINGS.width,
                                              "height": SETTINGS.height})
            page.add_init_script(bh.JS_NODE)
            page.goto(path.as_uri())
            page.wait_for_function("() => !!(window.__e2eNode && "
                                   "window.__e2eNode('/quadrotor'))", timeout=60_000)
            page.screenshot(timeout=SCREENSHOT_TIMEOUT_MS)
            t0 = time.perf_counter()
            for _ in range(BROWSER_FRAMES):
                page.screenshot(timeout=SCREENSHOT_TIMEOUT_MS)
            return (time.perf_counter() - t0) / BROWSER_FRAMES
        finally:
            browser.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--check", action="store_true", help="exit 1 when the target is missed")
    ap.add_argument("--no-browser", action="store_true", help="skip the Chromium baseline")
    args = ap.parse_args()
    run = ov.run(ov.presets.get("paper-case1"))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        renders = [time_render(run, folder) for _ in range(args.repeats)]
        total = statistics.median(r[0] for r in renders)
        n = renders[0][1]
        draw = time_draw(run)
        shot = None if args.no_browser else time_browser_screenshot(run, folder)
    print(f"video of paper case 1: {n} frames, {SETTINGS.width}x{SETTINGS.height}, "
          f"{SETTINGS.fps:g} fps, {SETTINGS.speed:g}x speed")
    print(f"render (draw + encode, MP4):  {total:6.1f} s   target <= {TARGET_S:g} s: "
          f"{'met' if total <= TARGET_S else 'MISSED'}")
    print(f"draw only:                    {1e3 * draw:6.1f} ms/frame "
          f"({draw * n:.1f} s for {n}); encoder and setup: {total - draw * n:.1f} s")
    if shot is not None:
        print(f"baseline: Chromium screenshot of the HTML replay: {1e3 * shot:6.1f} ms/frame, "
              f"{shot * n:.1f} s for {n} frames without seeking "
              f"({shot * n / total:.1f}x the whole render)")
    return 1 if args.check and total > TARGET_S else 0


if __name__ == "__main__":
    raise SystemExit(main())
