"""Issue 19 in a real page: the Robustness tab's Monte-Carlo sweep started from the
browser, its progress bar, Cancel, the histogram and landing probability Plotly and the
markdown show (checked against :func:`orbitland_viz.montecarlo.run` of the same setting
in this process), and a worst case loaded from the dropdown into the Setup's fields."""

from __future__ import annotations

import re

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import montecarlo

pytestmark = pytest.mark.browser

SPREAD = "thrust_gain_error=0.3,inertia_error=0.3"
#: The offsets of the Plotly histogram in the page (``_fullData``: decoded numbers).
JS_HISTOGRAM = """() => {
  for (const div of document.querySelectorAll('.js-plotly-plot')) {
    const h = (div._fullData || []).find((t) => t.type === 'histogram');
    if (h) return Array.from(h.x);
  }
  return null;
}"""
SUMMARY_RE = re.compile(r"(\d+) runs: landing probability (?:(\d+\.\d) % \(95 % Wilson "
                        r"\[(\d+\.\d), (\d+\.\d)\] %\)|— \(no run finished\)), landed "
                        r"(\d+), missed (\d+), no touchdown (\d+), diverged (\d+)")


def _input(dash, name: str):
    return dash.input_next_to(name)


def _choose(dash, name: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``name`` as a user would: open, click."""
    dash.choose_labelled(name, option)


def _set_spread(dash, text: str) -> None:
    box = _input(dash, "spread")
    box.fill(text)
    box.press("Enter")


def test_sweep_progress_cancel_histogram_and_worst_case(dash):
    page = dash.page
    # The server is shared by the session's browser modules: start from paper case 1 and
    # check that it is on screen (its touchdown offset, as the core computes it).
    _choose(dash, "Preset", "paper case 1")
    dash.reset_to_defaults()
    td = ov.run(ov.presets.get("paper-case1")).metrics.touchdown
    dash.wait_text(re.escape(f"landed on the plate at t = {td.time:.2f} s, "
                             f"{100 * np.hypot(td.offset_x, td.offset_y):.1f} cm"),
                   where="status")
    page.get_by_role("tab", name=re.compile("Robustness")).click()
    try:
        _set_spread(dash, SPREAD)
        # 100 runs: long enough to see the progress bar and cancel
        _choose(dash, "runs", "100")
        # On a quiet machine 100 runs end in ~2 s: waiting for the progress bar to be
        # painted before clicking Cancel could let the sweep finish first. So the page
        # notes the bar when it shows, and Cancel is clicked as soon as it is enabled.
        page.evaluate("""() => { window.__sawProgress = false;
          const t = setInterval(() => {
            const bar = document.querySelector('[role=progressbar]');
            if (bar && bar.offsetParent !== null) { window.__sawProgress = true;
                                                    clearInterval(t); } }, 5); }""")
        page.get_by_role("button", name=re.compile("Run sweep")).click()
        page.get_by_role("button", name=re.compile(r"^\s*Cancel\s*$")).click()
        page.wait_for_function("() => window.__sawProgress === true", timeout=60e3)
        text = dash.wait_text(r"cancelled\*?\*?:? \d+ runs not run|cancelled: \d+ runs not "
                              r"run", timeout=120)
        m = SUMMARY_RE.search(text)
        assert m, text[-600:]
        not_run = int(re.search(r"cancelled:? (\d+) runs not run", text).group(1))
        done = sum(int(g) for g in m.groups()[4:])
        assert m.group(1) == "100" and not_run > 0 and done + not_run == 100

        # 20 runs to the end: the numbers of the core's sweep of the same setting
        _choose(dash, "runs", "20")
        page.get_by_role("button", name=re.compile("Run sweep")).click()
        ref = montecarlo.run(ov.presets.get("paper-case1"), SPREAD, 20, workers=1)
        p, lo, hi = ref.landing_probability()
        c = ref.counts()
        want = (f"20 runs: landing probability {100 * p:.1f} % (95 % Wilson "
                f"[{100 * lo:.1f}, {100 * hi:.1f}] %), landed {c['landed']}, missed "
                f"{c['missed']}, no touchdown {c['no touchdown']}, diverged {c['diverged']}")
        text = dash.wait_text(re.escape(want), timeout=120)
        assert f"most sensitive: {ref.most_sensitive()}" in text
        shown = None
        for _ in range(100):
            shown = page.evaluate(JS_HISTOGRAM)
            if shown is not None and len(shown) == int(np.isfinite(ref.offset).sum()):
                break
            page.wait_for_timeout(100)
        np.testing.assert_allclose(np.sort(shown),
                                   np.sort(1e3 * ref.offset[np.isfinite(ref.offset)]),
                                   rtol=1e-9)

        # the first worst run, loaded: its factors are the Setup's fields
        worst = ref.worst(1)[0]
        dash.expand_folder("Uncertainty")
        before = dash.box("thrust gain error").input_value()
        page.get_by_role("button", name=re.compile("Load worst case")).click()
        dash.wait_change(lambda: dash.box("thrust gain error").input_value(), before)
        dash.wait_idle()
        for label, factor in (("thrust gain error", "thrust_gain_error"),
                              ("inertia error", "inertia_error")):
            value = float(dash.box(label).input_value())
            assert value == pytest.approx(worst["factors"][factor], abs=5e-3), label
        assert dash.page_errors == []
    finally:
        page.get_by_role("tab", name=re.compile("Plots")).click()
        dash.reset_to_defaults()
