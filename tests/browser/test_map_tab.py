"""Issue 30 in a real page: the Map tab computed from the browser over (T, A_λ), its
Plotly heat map checked against :func:`orbitland_viz.maps.sweep` of the same setting in
this process (outcomes, a refused cell's message in its hover text, the cross at the
current setting), and a cell picked and loaded into the Setup's fields."""

from __future__ import annotations

import re

import browser_helpers as bh
import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import maps
from orbitland_viz.dashboard.map_panel import _ORDER

pytestmark = pytest.mark.browser

#: The heat maps of the Map tab's figure in the page (``_fullData``: decoded numbers).
JS_MAP = """() => {
  for (const div of document.querySelectorAll('.js-plotly-plot')) {
    const data = div._fullData || [];
    const heat = data.find((t) => t.type === 'heatmap' && t.name === 'outcome');
    if (!heat) continue;
    const cross = data.find((t) => t.name === 'current setting');
    const ring = data.find((t) => t.name === 'picked cell');
    return {z: heat.z.map((r) => Array.from(r)), text: heat.text,
            cross: [cross.x[0], cross.y[0]], ring: ring ? [ring.x[0], ring.y[0]] : null};
  }
  return null;
}"""
#: On the Setup sliders' steps (0.01 m), so that a loaded cell shows exactly.
X_AXIS, Y_AXIS = "platform.period=2:10:5", "platform.amplitude=0.1:0.9:5"


def _read_map(dash, cells: int, timeout_s: float = 60.0) -> dict:
    for _ in range(int(10 * timeout_s)):
        got = dash.page.evaluate(JS_MAP)
        if got is not None and sum(len(r) for r in got["z"]) == cells:
            return got
        dash.page.wait_for_timeout(100)
    raise AssertionError("the map never reached the page")


def test_map_computed_in_the_page_and_a_cell_loaded_into_the_setup(dash):
    page = dash.page
    dash.choose_labelled("Preset", "paper case 1")
    dash.reset_to_defaults()
    page.get_by_role("tab", name=re.compile(r"^\s*Map\s*$")).click()
    try:
        for name in ("x points", "y points"):
            dash.choose_labelled(name, "5")
        dash.type_into(r"^\s*y to\s*$", "0.9")
        page.get_by_role("button", name=re.compile("Compute map")).click()
        dash.wait_text(re.escape("5 × 5 cells over (platform.period, platform.amplitude)"),
                       timeout=180)
        ref = maps.sweep(ov.presets.get("paper-case1"), x=X_AXIS, y=Y_AXIS, workers=1)
        shown = _read_map(dash, 25)
        # rows of the page's z are the y values; each band is one outcome
        want = np.vectorize(lambda c: _ORDER.index(int(c)) + 0.5)(ref.status).T
        np.testing.assert_array_equal(np.array(shown["z"], dtype=float), want)
        c = ref.counts()
        assert c["refused"] > 0 and c["landed"] > 0
        i, j = map(int, np.argwhere(ref.status == maps.REFUSED)[0])
        hover = shown["text"][j][i]
        assert "refused" in hover and ref.message[i, j].split(":")[0] in hover
        assert shown["cross"] == [5.0, 0.5]
        page.locator(".js-plotly-plot").last.scroll_into_view_if_needed()
        page.screenshot(path=str(dash_artifact("map_tab.png")), full_page=False)

        # pick a landed cell other than the current setting and load it
        k = next((a, b) for a, b in np.argwhere(ref.status == 0)
                 if (ref.x.values[a], ref.y.values[b]) != (6.0, 0.5))
        a, b = int(k[0]), int(k[1])
        x_label = f"platform.period = {ref.x.values[a]:.4g}"
        y_label = f"platform.amplitude = {ref.y.values[b]:.4g}"
        dash.choose_labelled("cell x", x_label)
        dash.choose_labelled("cell y", y_label)
        for _ in range(100):
            shown = page.evaluate(JS_MAP)
            if shown["ring"] == [ref.x.values[a], ref.y.values[b]]:
                break
            page.wait_for_timeout(100)
        assert shown["ring"] == [ref.x.values[a], ref.y.values[b]]
        before = dash.box("period").input_value()
        page.get_by_role("button", name=re.compile("Load cell into Setup")).click()
        dash.wait_change(lambda: dash.box("period").input_value(), before)
        dash.wait_idle()
        assert float(dash.box("period").input_value()) == pytest.approx(ref.x.values[a])
        assert float(dash.box("amplitude").input_value()) == pytest.approx(ref.y.values[b])
        # the run on screen is that cell's: its touchdown time in the status line
        td_time = ref.time_to_land[a, b]
        dash.wait_text(re.escape(f"t = {td_time:.2f} s"), where="status")
        _click_a_cell_on_the_board(dash, ref, (a, b))
        assert dash.page_errors == []
    finally:
        page.get_by_role("tab", name=re.compile("Plots")).click()
        dash.reset_to_defaults()


def dash_artifact(name: str):
    from browser_helpers import ARTIFACTS

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS / name


def _board_pixel(rect: dict, cells: tuple[int, int], cell: tuple[int, int]) -> tuple[float, float]:
    """Where cell (i, j)'s centre is in the page: the board is centred in the 3D view,
    FILL of its height (map_board.board_pose; a plane square to the camera projects to
    an exact rectangle), row 0 the largest y."""
    from orbitland_viz.dashboard.map_board import FILL

    (nx, ny), (i, j) = cells, cell
    h = FILL * rect["height"]
    w = min(h * nx / ny, FILL * rect["width"])
    h = w * ny / nx
    return (rect["x"] + rect["width"] / 2 + ((i + 0.5) / nx - 0.5) * w,
            rect["y"] + rect["height"] / 2 - ((j + 0.5) / ny - 0.5) * h)


def _click_a_cell_on_the_board(dash, ref, skip: tuple[int, int]) -> None:
    """Tick *Map in the 3D view*: the map appears in front of the camera, its cells where
    the server says and in their colours; a mouse click on one loads it into the Setup."""
    from orbitland_viz.map_picture import COLOURS

    page = dash.page
    assert page.evaluate(bh.JS_TAG_INPUT, ["Map in the 3D view", "board"])
    page.locator('[data-e2e-input="board"]').check()
    for _ in range(100):
        if dash.node_info("/map_board") is not None:
            break
        page.wait_for_timeout(100)
    assert dash.node_info("/map_board") is not None, "the board never reached the page"
    page.wait_for_timeout(500)
    canvas = page.locator("canvas:not(.uplot canvas)").first
    rect = canvas.bounding_box()
    shot = dash_artifact("map_board.png")
    page.screenshot(path=str(shot), full_page=False)
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    scale = img.shape[1] / page.viewport_size["width"]
    # each cell shows its outcome's colour where the geometry puts it (the texture the
    # right way up and round); the picked cell is ringed, its centre still its colour
    for i, j in ((0, 0), (ref.shape[0] - 1, 0), (0, ref.shape[1] - 1), (2, 3)):
        if (i, j) == skip:          # the current setting: ringed, a dot at its centre
            continue
        px, py = _board_pixel(rect, ref.shape, (i, j))
        seen = img[int(py * scale), int(px * scale)]
        want = np.array(COLOURS[int(ref.status[i, j])], dtype=float)
        assert np.abs(seen - want).max() < 40, ((i, j), seen, want)
    # a click on another landed cell loads it
    a, b = next((int(p), int(q)) for p, q in np.argwhere(ref.status == 0)
                if (int(p), int(q)) != skip)
    page.mouse.click(*_board_pixel(rect, ref.shape, (a, b)))
    want = (ref.x.values[a], ref.y.values[b])
    for _ in range(300):
        shown = (float(dash.box("period").input_value()),
                 float(dash.box("amplitude").input_value()))
        if shown == pytest.approx(want):
            break
        page.wait_for_timeout(100)
    assert shown == pytest.approx(want)
    dash.wait_idle()
    page.locator('[data-e2e-input="board"]').uncheck()
