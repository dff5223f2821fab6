"""One tab of headless Chromium on the real dashboard (``python app.py`` in a subprocess).

Each test opens a fresh browser context on the module's server and acts only through the
page: it types into the inputs, clicks the buttons and reads what the page holds — the
DOM text, the uPlot charts (``window.__viserTestpoints.uplots``) and the three.js scene
nodes (``window.__viserMutable.nodeRefFromName``).
"""

from __future__ import annotations

import math
import re
import time

import browser_helpers as bh
import numpy as np
import pytest

from orbitland_viz import presets
from orbitland_viz.dashboard.app import DOCKED_PANELS_PX
from orbitland_viz.scenario import ScenarioError

pytestmark = pytest.mark.browser

NODES = ("/quadrotor", "/platform", "/track", "/ground", "/trail", "/orbit")
X_CHART = r"^x and the platform"   # the chart of x(t) and λ*(t): it follows the period
PERIOD = r"\bperiod\b"             # label of the period control ("T period (s)")


def _nu_text(period: float) -> str:
    """How the Platform folder prints ν for ``period`` (its value, 4 significant digits)."""
    nu = presets.get("paper-case1").with_values("platform.period", period).platform.nu
    return f"{nu:.4g} 1/m"


def _refusal(path: str, value: float) -> list[str]:
    """The ScenarioError text for ``path = value`` (the GUI may send -3 or -3.0)."""
    texts = []
    for v in (value, float(value), int(value)):
        try:
            presets.get("paper-case1").with_values(path, v)
        except ScenarioError as exc:
            texts.append(str(exc))
    assert texts, f"{path} = {value} is valid; pick an invalid value"
    return texts


def _result_line(status: str) -> str:
    """The line under the title: the verdict (or the flagged status) of the result shown."""
    lines = [line.strip() for line in status.splitlines() if line.strip()]
    return lines[1] if len(lines) > 1 else status


def _wait_any(dash: bh.DashPage, texts: list[str], timeout: float = bh.RESULT_TIMEOUT) -> str:
    return dash.wait_text("|".join(re.escape(t) for t in texts), timeout)


# --- no browser needed --------------------------------------------------------------------

def test_png_decoder_round_trips_every_filter():
    rng = np.random.default_rng(5)
    for channels in (3, 4):
        img = rng.integers(0, 256, (11, 9, channels), dtype=np.uint8)
        for f in range(5):
            assert np.array_equal(bh.png_pixels(bh.encode_png(img, (f,))), img), f
        assert np.array_equal(bh.png_pixels(bh.encode_png(img)), img)
    with pytest.raises(ValueError, match="not a PNG"):
        bh.png_pixels(b"GIF89a")


def test_only_loopback_counts_as_local():
    assert bh.is_local_url("http://127.0.0.1:8080/")
    assert bh.is_local_url("ws://localhost:1/")
    assert bh.is_local_url("data:image/png;base64,AAAA")
    assert bh.is_local_url("blob:http://127.0.0.1:8080/abc")
    assert not bh.is_local_url("https://cdn.jsdelivr.net/npm/x.js")
    assert not bh.is_local_url("http://127.0.0.1.example.com/")


# --- the page -----------------------------------------------------------------------------

def test_page_loads_offline_without_errors(dash):
    # Visit every results tab so lazily mounted views (Plotly, the design charts) load too.
    for tab in ("Phase", "Design", "Touchdown", "Plots"):
        dash.page.get_by_role("tab", name=re.compile(tab)).click()
        time.sleep(0.5)
    time.sleep(1.0)
    assert any(u.rstrip("/") == dash.url.rstrip("/") for u in dash.requests), dash.requests
    external = [u for u in dash.requests if not bh.is_local_url(u)]
    assert not external, f"requests leave loopback: {external}"
    assert not dash.blocked, f"blocked external requests: {dash.blocked}"
    assert dash.websockets and all(bh.is_local_url(u) for u in dash.websockets), \
        dash.websockets
    assert not dash.page_errors, f"page errors: {dash.page_errors}"
    assert not dash.console_errors, f"console errors: {dash.console_errors}"


def test_scene_holds_quadrotor_and_platform(dash):
    shape = dash.page.evaluate("""() => {
        const r = window.__viserMutable.nodeRefFromName;
        return {type: typeof r, isMap: r instanceof Map, hasCurrent: r && 'current' in r,
                keys: r instanceof Map ? [...r.keys()] : Object.keys(r || {})};
    }""")
    for name in NODES:
        assert name in shape["keys"], f"{name} missing from nodeRefFromName {shape}"
    quad, plat = dash.node_info("/quadrotor"), dash.node_info("/platform")
    assert quad["meshes"] > 0 and quad["visible"], quad
    assert plat["meshes"] > 0 and plat["visible"], plat
    # Local positions are the server's z-up poses: the vehicle is never below the plate.
    assert quad["local"][2] >= plat["local"][2] - 0.05, (quad, plat)
    landing = presets.get("paper-case1").task.landing_altitude
    assert plat["local"][2] == pytest.approx(landing, abs=0.05), plat
    trail = dash.trail()
    assert trail and all(count > 100 for count, _, _ in trail), trail


def test_screenshot_is_saved_and_not_blank(dash):
    # viser's "Software WebGL rendering detected" toast covers the top of the 3D view, and
    # its text alone would pass the checks below: close it as a user would, first.
    for button in dash.page.locator(".mantine-Notification-closeButton").all():
        button.click()
    deadline = time.monotonic() + 10
    while (dash.page.locator(".mantine-Notification-root").count()
           and time.monotonic() < deadline):
        time.sleep(0.1)
    assert dash.page.locator(".mantine-Notification-root").count() == 0
    time.sleep(1.0)
    bh.ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = bh.ARTIFACTS / "dashboard.png"
    dash.page.screenshot(path=str(path))
    pixels = bh.decode_png(path.read_bytes()).astype(float)[..., :3]
    h, w, _ = pixels.shape
    assert (w, h) == (1280, 800)
    assert pixels.std() > 10, f"the screenshot is nearly uniform (std {pixels.std():.2f})"
    # The 3D view between the docked panels must not be blank either.
    middle = pixels[h // 8: 7 * h // 8, 400: w - 560]
    grey = middle.mean(axis=2)
    assert middle.std() > 5, f"the 3D view is nearly uniform (std {middle.std():.2f})"
    assert len(np.unique(grey.round())) > 20, "the 3D view has almost no distinct shades"


def test_typing_a_period_updates_plots_and_scene(dash):
    assert dash.box(PERIOD).input_value() == "5"
    plot0, trail0 = dash.uplot(X_CHART), dash.trail()
    assert _nu_text(5.0) in dash.text()

    dash.type_into(PERIOD, "4")
    plot1 = dash.wait_change(lambda: dash.uplot(X_CHART), plot0)
    assert plot1["n"] >= 2
    dash.wait_text(re.escape(_nu_text(4.0)), 10)
    # The charts are sent ahead of the scene (a batch of their own): the new trail
    # follows them. (wait_idle is no sync point here: a change shorter than the status
    # panel's busy delay never shows "computing…".)
    assert dash.wait_change(dash.trail, trail0) != trail0, "the trail did not change"
    dash.wait_idle()
    assert dash.slider_value(PERIOD) == "4"

    # Back to 5 s: the page shows exactly the first result again.
    dash.type_into(PERIOD, "5")
    deadline = time.monotonic() + bh.RESULT_TIMEOUT
    while dash.uplot(X_CHART) != plot0 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert dash.uplot(X_CHART) == plot0
    while dash.trail() != trail0 and time.monotonic() < deadline:
        time.sleep(0.1)
    dash.wait_idle()
    assert dash.trail() == trail0


def test_pause_stops_and_play_restarts_the_motion(dash):
    button = dash.play_button()

    def label() -> str:
        return button.inner_text().strip()

    def wait_label(want: str) -> None:
        deadline = time.monotonic() + 20
        while label() != want and time.monotonic() < deadline:
            time.sleep(0.05)
        assert label() == want

    if label() == "Play":  # the timeline is shared: a previous client may have paused it
        button.click()
        wait_label("Pause")
    try:
        button.click()
        wait_label("Play")
        # The label arrives after the last pose, on the same websocket: from here on the
        # quadrotor must stand still.
        p1 = dash.world_position()
        time.sleep(0.5)
        p2 = dash.world_position()
        assert p1 == p2, f"moved while paused: {p1} -> {p2}"
        time_box = dash.box(r"^time \(s\)").input_value()
        time.sleep(0.5)
        assert dash.box(r"^time \(s\)").input_value() == time_box
        assert dash.world_position() == p1

        button.click()
        wait_label("Pause")
        p3 = dash.world_position()
        time.sleep(0.5)
        p4 = dash.world_position()
        # A slow software renderer may skip frames; allow a few more half-seconds.
        for _ in range(10):
            if p4 != p3:
                break
            time.sleep(0.5)
            p4 = dash.world_position()
        assert math.dist(p3, p4) > 1e-4, f"did not move after play: {p3} -> {p4}"
    finally:
        if label() == "Play":
            button.click()


#: The timeline readout's table, its box and the box's computed containment and height.
JS_READOUT = """() => {
  const cell = [...document.querySelectorAll('td, th')].find(
    (c) => /^t = [\\d.]+ s$/.test(c.textContent.trim()));
  if (!cell) return null;
  const table = cell.closest('table');
  const box = table.parentElement.closest('div[style]');
  const cs = getComputedStyle(box);
  return {table: table.getBoundingClientRect().height, box: box.getBoundingClientRect().height,
          contain: cs.contain, rows: table.rows.length, text: table.textContent};
}"""


def test_the_readout_is_laid_out_in_a_box_of_its_own(dash):
    """The timeline's readout table (redrawn at 10 Hz while playing) sits in a box with
    strict CSS containment, so a redraw does not lay the panel out again; the box's fixed
    height holds the whole table (five rows, nothing cut off)."""
    r = dash.page.evaluate(JS_READOUT)
    assert r is not None, "no readout table on the page"
    assert r["contain"] in ("strict", "size layout paint style"), r
    assert r["rows"] == 5 and "altitude" in r["text"] and "y4" in r["text"], r
    assert r["table"] <= r["box"] <= r["table"] + 16.0, r   # fits, without a big gap


def _settled_view(dash: bh.DashPage, timeout: float = 30.0) -> list[list[int]]:
    """The 3D view's size once the panels are docked and it has kept it for 1 s."""
    deadline, last, since = time.monotonic() + timeout, None, time.monotonic()
    while time.monotonic() < deadline:
        view = dash.page.evaluate(bh.JS_VIEW)
        if view != last:
            last, since = view, time.monotonic()
        elif view and view[0][0] < bh.VIEWPORT["width"] and time.monotonic() - since > 1.0:
            return view
        time.sleep(0.1)
    raise AssertionError(f"the 3D view did not settle between docked panels: {last}")


def _between_panels() -> list[int]:
    return [bh.VIEWPORT["width"] - DOCKED_PANELS_PX, bh.VIEWPORT["height"]]


def test_the_3d_view_is_the_window_between_the_docked_panels(dash):
    """The canvas is the window less both docked panels (``DOCKED_PANELS_PX``), the width
    the camera is framed for (``camera_framing``) and the latency floor copies."""
    view = _settled_view(dash)
    assert view and all(v == _between_panels() for v in view), view


LAYOUT_ONLY = """\
import argparse, time, viser
from orbitland_viz.dashboard.app import dock_panels
args = argparse.ArgumentParser()
args.add_argument("--host"); args.add_argument("--port", type=int)
a = args.parse_args()
server = viser.ViserServer(host=a.host, port=a.port)
panel = server.gui.add_panel()
with panel.add_tab("Plots"):
    server.gui.add_markdown("a chart would be here")
dock_panels(server.gui, panel)   # and the theme's control width left at its default
print(f"orbitland latency floor: http://{a.host}:{a.port}", flush=True)
while True:
    time.sleep(1.0)
"""


def test_the_layout_does_not_hang_on_the_theme_width(browser, tmp_path):
    """viser 1.1.1 docks the main panel at whatever theme width the page has when it
    mounts, which in CI was once still the default (a 3D view 64 px wider than the
    floor's). ``dock_panels`` sets the width itself: with the theme left at its default
    the layout is the dashboard's."""
    script = tmp_path / "layout_only.py"
    script.write_text(LAYOUT_ONLY, encoding="utf-8")
    server = bh.DashboardServer(script=str(script))
    try:
        url = server.wait_ready()
        context, dash = bh.new_dash(browser, url)
        try:
            dash.page.goto(url, wait_until="load")
            view = _settled_view(dash)
            assert view and all(v == _between_panels() for v in view), view
        finally:
            context.close()
    finally:
        server.stop()
        server.cleanup()


def test_invalid_period_shows_the_error_and_keeps_the_last_good_result(dash):
    plot0, trail0 = dash.uplot(X_CHART), dash.trail()
    verdict = _result_line(dash.status_text())
    try:
        for typed, value in (("-3", -3.0), ("0", 0.0)):
            dash.type_into(PERIOD, typed)
            text = _wait_any(dash, _refusal("platform.period", value))
            assert typed in text
            time.sleep(0.5)  # a refused value must not start a computation
            status = dash.status_text()
            assert "computing" not in status, status
            assert bh.RESULT_RE.search(status) and verdict in status, status
            assert dash.uplot(X_CHART) == plot0
            assert dash.trail() == trail0
            assert dash.slider_value(PERIOD) == "5"
            assert _nu_text(5.0) in dash.text()
    finally:
        dash.type_into(PERIOD, "5")  # leave a valid value in the box (no-op for the server)
