"""The drift and estimation controls in a real page (issue 13 §6): typing Ṫ makes the
plate's true period ramp in the period chart while the paper's controller keeps flying
T = 5 s; ticking "estimate the plate online" makes the flown period follow the truth,
and the Touchdown tab gives the estimate's errors."""

from __future__ import annotations

import re

import numpy as np
import pytest

pytestmark = pytest.mark.browser

PERIOD_CHART = r"^Plate period"
PHASE_CHART = r"^Phase error of the controller's plate"

#: The full series of one uPlot chart (found by a regex on its title), as the page holds
#: them after decoding the message.
JS_UPLOT_SERIES = """(pattern) => {
  const reg = window.__viserTestpoints && window.__viserTestpoints.uplots;
  if (!reg) return null;
  const rx = new RegExp(pattern);
  for (const tp of Object.values(reg)) {
    const title = tp.chart.root.querySelector('.u-title');
    if (title && rx.test(title.textContent)) return tp.chart.data.map((s) => Array.from(s));
  }
  return null;
}"""


def _series(dash, pattern: str) -> list[np.ndarray]:
    data = dash.page.evaluate(JS_UPLOT_SERIES, pattern)
    assert data is not None, f"no uPlot chart titled /{pattern}/"
    return [np.asarray(s, dtype=float) for s in data]


def _period_chart(dash) -> tuple[float, ...] | None:
    data = dash.page.evaluate(JS_UPLOT_SERIES, PERIOD_CHART)
    return None if data is None else tuple(float(np.sum(s)) for s in data)


def _tab(dash, name: str) -> None:
    dash.page.get_by_role("tab", name=re.compile(name)).click()


def test_drift_and_estimation_from_the_page(dash):
    try:
        _tab(dash, "Plots")
        # the paper's still plate, told exactly: its period chart would be two flat lines
        # at T = 5 s, so it is not shown
        assert _period_chart(dash) is None
        before = _period_chart(dash)

        dash.expand_folder("Drift & estimation")
        dash.type_into(r"period drift", "0.01")
        dash.wait_change(lambda: _period_chart(dash), before)
        dash.wait_idle()
        t, true_T, flown_T = _series(dash, PERIOD_CHART)
        # the truth ramps as T + Ṫ t; the paper's controller is never told
        np.testing.assert_allclose(true_T, 5.0 + 0.01 * t, rtol=1e-6)
        assert np.all(flown_T == 5.0)
        blind = _period_chart(dash)

        dash.type_into(r"first guess error of T", "0.15")
        dash.page.get_by_label(re.compile("estimate the plate online")).check()
        dash.wait_change(lambda: _period_chart(dash), blind)
        dash.wait_idle()
        t, true_T, flown_T = _series(dash, PERIOD_CHART)
        np.testing.assert_allclose(true_T, 5.0 + 0.01 * t, rtol=1e-6)
        assert flown_T[0] == pytest.approx(5.75, rel=1e-6)         # the first guess, +15 %
        late = t > 20.0
        # the EKF lags a ramp by a few seconds' worth of drift (docs/estimation.md): ~40 ms
        assert np.max(np.abs(flown_T[late] - true_T[late])) < 0.1
        t_ph, phase_error = _series(dash, PHASE_CHART)
        assert np.max(np.abs(phase_error[t_ph > 20.0])) < 0.05

        _tab(dash, "Touchdown")
        text = dash.wait_text(r"Plate estimate − truth", timeout=60)
        m = re.search(r"at touchdown: A ([+-][\d.]+) cm, T ([+-][\d.]+) ms", text)
        assert m, text[-800:]
        assert abs(float(m.group(1))) < 1.0 and abs(float(m.group(2))) < 100.0
        assert "landed" in text
        assert dash.page_errors == []
        assert not dash.console_errors, f"console errors: {dash.console_errors}"
    finally:
        _tab(dash, "Plots")
        dash.reset_to_defaults()
