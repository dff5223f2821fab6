"""The errata's teaching option in the dashboard (ERRATA 6): the "κ2 of (37b)" dropdown
reaches the scenario, the Design tab says it is the paper's typo and shows the true loop's
max |μ| that the design computed, and going back clears it."""

from __future__ import annotations

import dashboard_helpers as h
import pytest

WAIT = 60.0


@pytest.fixture
def dash(app):
    return h.back_to_case1(app, WAIT)


def test_the_printed_kappa2_is_labelled_as_the_papers_typo(dash):
    text = h.markdown(dash.server, dash.design_panel.text)
    assert "typo" not in text and "true loop" not in text
    assert dash.set_value("control.kappa2", "printed")
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario.control.kappa2 == "printed"
    plant = run.design.diagnostics["plant_max_abs_multiplier"]
    text = h.markdown(dash.server, dash.design_panel.text)
    assert "the paper's typo" in text and "ERRATA 6" in text
    assert f"max |μ| = {plant:.2e}" in text and "still stable" in text
    assert dash.set_value("control.kappa2", "corrected")
    assert dash.wait_idle(WAIT)
    assert "typo" not in h.markdown(dash.server, dash.design_panel.text)
