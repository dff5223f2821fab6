"""Headless dashboard tests of the lateral axis (issue 12 §5): the controls, the lateral
chart against λ_y*(t), the (y, ẏ) portrait, the 11-state Design tab, the plate's
sideways motion in the 3D scene."""

from __future__ import annotations

import json
import math

import dashboard_helpers as h
import numpy as np
import pytest

from orbitland_viz.dashboard.plots import CHARTS, chart_data, decimation_indices

WAIT = 60.0


@pytest.fixture
def dash(app):
    return h.back_to_case1(app, WAIT)


def _chart(app, key):
    chart = next(c for c in CHARTS if c.key == key)
    return chart, app.plots.handles[key]


def test_lateral_controls_reach_the_scenario_and_the_charts(dash):
    chart, handle = _chart(dash, "y")
    assert "not controlled" in h.gui_prop(dash.server, handle, "title")
    assert dash.set_value("platform.amplitude_y", 0.3)
    assert dash.set_value("platform.phase_y", 60.0)            # degrees in the GUI
    assert dash.set_value("control.lateral", "stabilized")
    assert dash.wait_idle(WAIT)
    s = dash.scenario
    assert s.control.lateral == "stabilized" and s.platform.amplitude_y == 0.3
    assert s.platform.phase_y == pytest.approx(math.radians(60.0))
    run = dash.current_run
    assert run.scenario == s and run.zeta.shape[1] == 11
    title = h.gui_prop(dash.server, handle, "title")
    assert "stabilized" in title and "not controlled" not in title
    sent = h.uplot_data(dash.server, handle)
    idx = decimation_indices(len(run.t))
    for got, want in zip(sent, chart_data(run, chart, idx), strict=True):
        np.testing.assert_array_equal(got, want)
    # the second trace is the plate's true lateral position, and y follows it
    np.testing.assert_allclose(sent[2], 0.3 * np.sin(s.platform.omega * sent[0]
                                                     + s.platform.phase_y))
    late = sent[0] > 10
    assert np.abs(sent[1][late] - sent[2][late]).max() < 5e-3
    # the weights of the lateral states are controls too
    assert dash.set_value("gains.theta_lateral[0]", 30.0)
    assert dash.wait_idle(WAIT)
    assert dash.scenario.gains.theta_lateral == (30.0, 1.0)


def test_a_refused_combined_tilt_names_the_field(dash):
    # T = 3 s: the x tilt alone is 28.2° at A_λ = 1.2 m; in phase, A_y = 0.5 m adds 12.6°
    for key, value in (("platform.period", 3.0), ("platform.amplitude", 1.2),
                       ("platform.phase_y", 45.0)):
        assert dash.set_value(key, value)
    assert dash.wait_idle(WAIT)
    before = dash.scenario
    dash.set_value("platform.amplitude_y", 0.5)
    assert dash.wait_idle(WAIT)
    assert dash.scenario == before                     # refused, the last valid one stays
    text = h.markdown(dash.server, dash.status.message)
    assert "platform.amplitude_y" in text and "combined tilt" in text


def test_lateral_phase_portrait_and_design_tab(dash):
    dash.set_value("platform.amplitude_y", 0.25)
    dash.set_value("initial_state.y", 0.2)
    dash.set_value("control.lateral", "stabilized")
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    fig = json.loads(h.plotly_json(dash.server, dash.phase_y.handle))
    assert [tr["name"] for tr in fig["data"]] == ["trajectory (y, ẏ)",
                                                  "orbit (λ_y*, λ̇_y*)", "start"]
    assert h.plotly_array(fig["data"][2]["x"])[0] == pytest.approx(0.2)
    orbit_y = h.plotly_array(fig["data"][1]["x"])
    assert orbit_y.max() == pytest.approx(0.25, abs=1e-4)
    traj = h.plotly_array(fig["data"][0]["x"])
    assert traj[-1] == pytest.approx(run.state[-1, 1], abs=1e-5)
    # Design tab: R(t) and K(t) with 11 series, the multipliers of the 11-state design
    ric = h.uplot_data(dash.server, dash.design_panel.riccati)
    assert len(ric) == 12
    np.testing.assert_allclose(ric[1:][9], np.asarray(run.design.riccati(ric[0]))[:, 9, 9])
    gain = h.uplot_data(dash.server, dash.design_panel.gain)
    assert len(gain) == 12
    labels = [s["label"] for s in h.gui_prop(dash.server, dash.design_panel.riccati,
                                             "series")]
    assert labels[-2:] == ["R e_y", "R ė_y"]
    text = h.markdown(dash.server, dash.design_panel.text)
    assert "11 states" in text and text.count("| ") >= 11 * 3
    # back to the paper: 9 series again
    dash.set_value("control.lateral", "ignored")
    assert dash.wait_idle(WAIT)
    assert len(h.uplot_data(dash.server, dash.design_panel.riccati)) == 10


def _portrait_notes(app) -> list[str]:
    fig = json.loads(h.plotly_json(app.server, app.phase_y.handle))
    return [a["text"] for a in fig["layout"].get("annotations", [])]


def test_a_still_lateral_portrait_says_so(dash):
    """Paper case 1 has y ≡ 0 (no lateral plate motion, y0 = ẏ0 = 0): the (y, ẏ) portrait
    is one point, and says that instead of showing a lone marker; any motion clears it."""
    assert np.ptp(dash.current_run.state[:, [1, 7]], axis=0).max() < 1e-12   # rounding only
    (note,) = _portrait_notes(dash)
    assert "(y, ẏ) stays at its start (0, 0)" in note
    dash.set_value("initial_state.y", 0.05)
    assert dash.wait_idle(WAIT)
    assert _portrait_notes(dash) == []
    # the (x, ẋ) portrait never shows it
    fig = json.loads(h.plotly_json(dash.server, dash.phase.handle))
    assert fig["layout"].get("annotations", []) == []


def test_the_plate_moves_sideways_in_the_scene(dash):
    dash.set_value("platform.amplitude_y", 0.4)
    dash.set_value("platform.phase_y", 30.0)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    dash.playback.pause()
    p = run.scenario.platform
    for t in (0.0, 3.3, 12.5):
        dash.playback.seek(t)
        i = dash.playback.index
        pos, _ = h.scene_pose(dash.server, "/platform")
        lam_y = 0.4 * math.sin(p.omega * run.t[i] + p.phase_y)
        # z-up viewer frame: y ↦ −y (ERRATA 10)
        np.testing.assert_allclose(pos, [run.platform_x[i], -lam_y,
                                         run.scenario.task.landing_altitude], atol=1e-12)
    dash.playback.play()
