"""Issue 7 in a real page: the landing strategy chosen from the Options dropdown, and the
Basin tab's map drawn by Plotly in the browser."""

from __future__ import annotations

import re

import pytest

pytestmark = pytest.mark.browser

#: The Plotly heat map in the page: its cells (z) and axes as Plotly holds them after it
#: decoded the figure (``_fullData``: typed arrays already turned into numbers).
JS_HEATMAP = """() => {
  for (const div of document.querySelectorAll('.js-plotly-plot')) {
    const data = div._fullData || [];
    const hm = data.find((t) => t.type === 'heatmap');
    if (hm) {
      const z = Array.from(hm.z, (row) => Array.from(row));
      const marker = data.find((t) => t.type === 'scatter');
      return {z, x: Array.from(hm.x), y: Array.from(hm.y),
              marker: marker ? [marker.x[0], marker.y[0]] : null,
              drawn: div.querySelectorAll('.hm image').length};
    }
  }
  return null;
}"""


def _choose(dash, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label`` as a user would: open, click."""
    box = dash.page.get_by_role("textbox", name=re.compile(label))
    if box.count() == 0:
        box = dash.page.get_by_label(re.compile(label))
    dash.choose(box.first, option)


def test_strategy_from_the_dropdown_and_the_basin_map_in_the_page(dash):
    dash.expand_folder("Options")
    try:
        _choose(dash, "landing strategy", "phase-locked")
        dash.page.get_by_role("tab", name=re.compile("Touchdown")).click()
        text = dash.wait_text(r"Strategy: phase-locked", timeout=60)
        assert "locked at t =" in text and "The landing took" in text
        assert "| paper (its last run) | phase-locked (now) |" not in text  # markdown → table
        assert re.search(r"paper \(its last run\)\s+phase-locked \(now\)", text), text
        dash.page.get_by_role("tab", name=re.compile("Basin")).click()
        _choose(dash, r"^grid", "7 × 7")
        dash.page.get_by_role("button", name=re.compile("Compute map")).click()
        text = dash.wait_text(r"phase-locked, 7 × 7 starts",
                              timeout=120)
        m = re.search(r"landed (\d+) \((\d+)%\), off the plate (\d+), never descended "
                      r"(\d+), diverged (\d+)", text)
        assert m, text[-800:]
        landed, _, missed, never, diverged = (int(g) for g in m.groups())
        assert landed + missed + never + diverged == 49
        assert "never descended within the task" in text          # the legend, drawn
        hm = None
        for _ in range(100):
            hm = dash.page.evaluate(JS_HEATMAP)
            if hm and len(hm["z"]) == 7:
                break
            dash.page.wait_for_timeout(100)
        assert hm is not None and len(hm["z"]) == 7 and all(len(r) == 7 for r in hm["z"])
        cells = [v for row in hm["z"] for v in row]
        # Scores: landed in [0, 1], off the plate 1.5, never descended 2.5, diverged 3.5
        # (basin_panel.heat_scores).
        assert sum(v <= 1.0 for v in cells) == landed
        assert sum(v == 1.5 for v in cells) == missed
        assert sum(v == 2.5 for v in cells) == never
        assert sum(v == 3.5 for v in cells) == diverged
        assert hm["drawn"] >= 1                       # the heat map's image is in the SVG
        assert hm["x"][0] == pytest.approx(-1.0) and hm["x"][-1] == pytest.approx(1.0)
        assert hm["marker"] == pytest.approx([0.46, 0.31])  # paper case 1's (x0, ẋ0)
        assert dash.page_errors == []
        assert not dash.console_errors, f"console errors: {dash.console_errors}"
    finally:
        dash.page.get_by_role("tab", name=re.compile("Plots")).click()
        dash.reset_to_defaults()
