"""Issue 28 §4 in the dashboard (headless, in-process server): the Basin and Robustness tabs
on a sea deck. The basin's cells agree with individual runs judged against the deck (its
touchdown, tilted surface included), and the Robustness sweep draws a sea state per run
(its own ``sea.seed``) and shows the core's numbers."""

from __future__ import annotations

import dataclasses
import math

import dashboard_helpers as h
import numpy as np
import pytest
from scipy.stats import binomtest

import orbitland_viz as ov
from orbitland_viz import basin, montecarlo
from orbitland_viz.dashboard import basin_panel

WAIT = 240.0
PRESET = "ship-deck-ss3"
#: A short task keeps the cost down: the deck's quiet windows come within it.
DURATION = 45.0


@pytest.fixture
def sea(app):
    app.basin.cancel()
    app.robustness.cancel()
    assert app.basin.wait(WAIT) and app.robustness.wait(WAIT)
    app.load_preset(PRESET)
    assert app.wait_idle(WAIT)
    app.set_value("task.duration", DURATION)
    assert app.wait_idle(WAIT)
    assert app.scenario.sea.enabled
    yield app
    app.load_preset("paper-case1")
    assert app.wait_idle(WAIT)


def test_the_basin_tab_maps_a_sea_deck_cell_by_cell(sea, monkeypatch):
    # a 3 × 3 choice of grid, so that each cell can be checked against its own run
    monkeypatch.setitem(basin_panel.GRID_CHOICES, "3 × 3", 3)
    panel = sea.basin
    panel.auto.value = False
    panel.axes.value = "x, ẋ"
    panel.grid.options = (*basin_panel.GRID_CHOICES,)
    panel.grid.value = "3 × 3"
    panel.x_span.value = panel.xdot_span.value = 1.0
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    assert res is not None and res.complete and res.status.shape == (3, 3)
    assert res.scenario.sea == sea.scenario.sea
    for i in range(3):
        for j in range(3):
            s = sea.scenario.replace(initial_state=dataclasses.replace(
                sea.scenario.initial_state, x=float(res.x0[i]), xdot=float(res.xdot0[j])))
            run = ov.run(s)
            td = run.metrics.touchdown
            landed = run.ok and td is not None and td.landed
            assert (res.status[i, j] == basin.LANDED) == landed, (i, j, run.metrics.verdict)
            if landed:
                assert res.offset[i, j] == pytest.approx(math.hypot(td.offset_x, td.offset_y),
                                                         abs=1e-9)
    assert "landed" in h.markdown(sea.server, panel.summary)


def test_the_robustness_tab_draws_a_sea_state_per_run(sea):
    panel = sea.robustness
    panel.spread.value = ""            # refused, saying what a sea-only sweep is called
    panel.compute()
    assert "or none, on a sea deck" in h.markdown(sea.server, panel.state)
    panel.spread.value = "none"        # the sea states alone
    panel.runs.value = "20"
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    assert res is not None and res.complete and res.n == 20
    seeds = res.sea_seeds
    assert seeds is not None and np.unique(seeds).size == 20
    np.testing.assert_array_equal(seeds, montecarlo.sea_seeds(sea.scenario, 20))
    # two of the runs, each flown alone with its sea seed, are the sweep's
    for k in (0, 3):
        one = ov.run(sea.scenario.replace(sea=dataclasses.replace(sea.scenario.sea,
                                                                  seed=int(seeds[k]))))
        td = one.metrics.touchdown
        assert (td is not None and td.landed and one.ok) == bool(res.status[k] == basin.LANDED)
        if td is not None:
            assert res.offset[k] == pytest.approx(math.hypot(td.offset_x, td.offset_y),
                                                  abs=1e-9)
    # the summary's probability and Wilson interval of what the sweep counted
    landed = int(np.sum(res.status == basin.LANDED))
    ci = binomtest(landed, 20).proportion_ci(0.95, method="wilson")
    text = h.markdown(sea.server, panel.summary)
    assert (f"**{100 * landed / 20:.1f} %** (95 % Wilson [{100 * ci.low:.1f}, "
            f"{100 * ci.high:.1f}] %)") in text
