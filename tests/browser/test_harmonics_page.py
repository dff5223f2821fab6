"""The harmonics editor in a real page (issue 14 §4): "add harmonic" opens a row in
Platform, typing A_k reshapes the constraint f_φ(λ) in the Design tab away from (32c),
"remove" brings the paper's constraint back."""

from __future__ import annotations

import re
import time

import pytest

pytestmark = pytest.mark.browser

CONSTRAINT_CHART = r"^constraint f_φ"


def _button(dash, name: str):
    return dash.page.get_by_role("button", name=re.compile(rf"^\s*{name}\s*$"))


def _constraint(dash):
    dash.page.get_by_role("tab", name=re.compile("Design")).click()
    time.sleep(0.3)
    return dash.uplot(CONSTRAINT_CHART)


def test_adding_a_harmonic_reshapes_the_constraint_and_removing_restores_it(dash):
    paper = _constraint(dash)
    # the paper: f_φ is (32c), both series equal
    assert paper["sums"][1] == pytest.approx(paper["sums"][2], rel=1e-12)
    dash.expand_folder("Platform")
    dash.expand_folder("Harmonics")
    _button(dash, "add harmonic").click()
    # the row appears with the new design (A_k = 0 sends the sine through the inverse design)
    dash.wait_text("realizability residual")
    dash.expand_folder("harmonic 1")
    dash.type_into(r"^A_k amplitude", "0.075")
    changed = dash.wait_change(lambda: _constraint(dash), paper)
    dash.wait_idle()
    changed = _constraint(dash)
    assert changed["sums"][1] != pytest.approx(changed["sums"][2], rel=1e-3)
    # ϑ_2 = 0 is symmetric about the turning points (ϑ_λ = π/4); 17° breaks it
    dash.type_into(r"^ϑ_k phase", "17")
    dash.wait_text("not symmetric in time")
    _button(dash, "remove").click()
    back = dash.wait_change(lambda: _constraint(dash), changed)
    dash.wait_idle()
    back = _constraint(dash)
    assert back["sums"][1] == pytest.approx(back["sums"][2], rel=1e-12)
    assert back["sums"] == pytest.approx(paper["sums"], rel=1e-12)
