"""The deck's charts appear only for a deck that moves that way, the plate's estimate charts
only for a plate that drifts or is estimated: on the paper's plate they would be flat lines
(read back from viser's broadcast state, as a browser gets it)."""

from __future__ import annotations

import math

import dashboard_helpers as h
import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz.charts import CHARTS
from orbitland_viz.dashboard import plots

DECK = {"deck_z", "deck_go"}          # heave
TILT = {"deck_tilt"}
PLATE = {"plate_T", "plate_A", "plate_phase"}


@pytest.fixture(scope="module")
def server(viser_server):
    return viser_server


def _shown(server, ts) -> set[str]:
    return {k for k, handle in ts.handles.items() if h.gui_prop(server, handle, "visible")}


def _run(case1, **values):
    s = case1.with_values("task.duration", 8.0)
    for path, v in values.items():
        s = s.with_values(path.replace("__", "."), v)
    return ov.run(s)


def test_deck_charts_follow_what_the_deck_does(server, case1):
    every = {c.key for c in CHARTS} - PLATE
    ts = plots.TimeSeries(server.gui, None, server)
    assert _shown(server, ts) == every - DECK - TILT          # before a run: the still plate
    still = _run(case1)
    ts.show(still)
    assert _shown(server, ts) == every - DECK - TILT
    heave = _run(case1, platform__amplitude_z=0.2)
    ts.show(heave)
    assert _shown(server, ts) == every - TILT
    # the heave chart shows the deck's own heave, not zeros
    data = h.uplot_data(server, ts.handles["deck_z"])
    assert np.ptp(data[1]) == pytest.approx(0.4, rel=0.02)
    tilt = _run(case1, platform__roll_amplitude=math.radians(2.0))
    ts.show(tilt)
    assert _shown(server, ts) == every - DECK
    ts.show(still)
    assert _shown(server, ts) == every - DECK - TILT


def test_a_run_on_a_moving_deck_shows_its_charts_from_the_start(server, case1):
    both = _run(case1, platform__amplitude_z=0.2, platform__pitch_amplitude=0.03)
    ts = plots.TimeSeries(server.gui, both, server)
    assert _shown(server, ts) == {c.key for c in CHARTS} - PLATE


@pytest.mark.parametrize("values", [{"platform__period_rate": 0.01},
                                    {"estimation__enabled": True}],
                         ids=["drifting", "estimated"])
def test_the_plate_charts_show_for_a_drifting_or_an_estimated_plate(server, case1, values):
    ts = plots.TimeSeries(server.gui, _run(case1), server)
    assert not PLATE & _shown(server, ts)
    run = _run(case1, **values)
    ts.show(run)
    assert _shown(server, ts) >= PLATE
    # the true period, as the chart gets it
    t, true_T = (np.asarray(a) for a in h.uplot_data(server, ts.handles["plate_T"])[:2])
    np.testing.assert_allclose(true_T, 5.0 + values.get("platform__period_rate", 0.0) * t,
                               rtol=1e-9)
