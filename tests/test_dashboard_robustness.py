"""Issue 19 in the dashboard: the Robustness tab's Monte-Carlo sweep (headless, in-process
server): the numbers on screen are the core's, a bad spread is refused before computing,
cancel keeps what is done, a worst case loads as the setting."""

from __future__ import annotations

import json
import math
import threading

import dashboard_helpers as h
import numpy as np
import pytest

from orbitland_viz import montecarlo

WAIT = 120.0
SPREAD = "thrust_gain_error=0.3,inertia_error=0.3"


@pytest.fixture
def dash(app):
    app.robustness.cancel()
    assert app.robustness.wait(WAIT)
    app.load_preset("paper-case1")
    assert app.wait_idle(WAIT)
    app.robustness.spread.value = SPREAD
    app.robustness.runs.value = "20"
    return app


def test_the_sweep_on_screen_is_the_core_sweep(dash):
    panel = dash.robustness
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    assert res is not None and res.complete and res.n == 20
    ref = montecarlo.run(dash.scenario, SPREAD, 20, workers=1)
    np.testing.assert_array_equal(res.status, ref.status)
    np.testing.assert_array_equal(res.offset, ref.offset)
    p, lo, hi = ref.landing_probability()
    text = h.markdown(dash.server, panel.summary)
    assert f"**{100 * p:.1f} %** (95 % Wilson [{100 * lo:.1f}, {100 * hi:.1f}] %)" in text
    assert f"most sensitive: {ref.most_sensitive()}" in text
    # the histogram holds the offsets of the runs that touched down, in mm
    fig = json.loads(h.plotly_json(dash.server, panel.plot))
    hist = next(t for t in fig["data"] if t["type"] == "histogram")
    shown = np.sort(h.plotly_array(hist["x"]))
    np.testing.assert_allclose(shown, np.sort(1e3 * ref.offset[np.isfinite(ref.offset)]))
    assert not h.gui_prop(dash.server, panel.compute_button, "disabled")
    assert h.gui_prop(dash.server, panel.cancel_button, "disabled")


def test_a_bad_spread_is_refused_before_computing(dash):
    panel = dash.robustness
    before = panel.result
    for text, needle in (("mass_error=0.9", "spread.mass_error"),
                         ("wind=1", "unknown factor"), ("", "name=value")):
        panel.spread.value = text
        panel.compute()
        assert not panel.busy and panel.result is before
        state = h.markdown(dash.server, panel.state)
        assert "Refused" in state and needle in state, state


def test_cancel_keeps_what_is_done(dash, monkeypatch):
    gate = threading.Event()
    original = montecarlo._run_chunk

    def gated(spec, runs):
        gate.wait(WAIT)
        return original(spec, runs)

    monkeypatch.setattr(montecarlo, "_run_chunk", gated)
    panel = dash.robustness
    panel.compute()
    assert panel.busy
    panel.cancel()
    gate.set()
    assert panel.wait(WAIT)
    res = panel.result
    assert res is not None and not res.complete and res.counts()["not run"] > 0
    assert "cancelled" in h.markdown(dash.server, panel.summary)


def test_a_worst_case_loads_as_the_setting(dash):
    panel = dash.robustness
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    worst = res.worst(montecarlo.MAX_RUNS)
    labels = h.gui_prop(dash.server, panel.worst, "options")
    assert len(labels) == 5 and labels[0].startswith("1. " + worst[0]["outcome"])
    # the worst run that landed: its scenario, loaded, gives the same touchdown
    k = next(i for i, w in enumerate(worst[:5]) if w["outcome"] == "landed") \
        if any(w["outcome"] == "landed" for w in worst[:5]) else 0
    chosen = panel.load_worst(labels[k])
    assert chosen is not None and dash.wait_idle(WAIT)
    assert dash.scenario == chosen
    assert dash.scenario.uncertainty.thrust_gain_error == pytest.approx(
        worst[k]["factors"]["thrust_gain_error"])
    td = dash.current_run.metrics.touchdown
    if worst[k]["outcome"] == "landed":
        assert math.hypot(td.offset_x, td.offset_y) == pytest.approx(worst[k]["offset_m"],
                                                                     abs=1e-12)
    else:
        assert td is None or not td.landed


def test_the_uncertainty_controls_set_the_plant_and_refuse_a_partial_step(dash):
    import orbitland_viz as ov

    assert dash.set_value("uncertainty.measurement_delay", 10.0)      # ms in the GUI
    assert dash.set_value("uncertainty.mass_error", -0.1)
    assert dash.wait_idle(WAIT)
    assert dash.scenario.uncertainty.measurement_delay == pytest.approx(0.01)
    assert dash.scenario.uncertainty.mass_error == -0.1
    np.testing.assert_array_equal(dash.current_run.state, ov.run(dash.scenario).state)
    handle = dash.controls.handles["uncertainty.measurement_delay"]
    handle.value = 10.5
    assert dash.wait_idle(WAIT)
    assert handle.value == pytest.approx(10.0)
    msg = dash.last_error
    assert msg is not None and "uncertainty.measurement_delay" in msg
    assert "whole number of control steps" in msg


def test_the_disturbance_observer_control_sets_the_law_and_refuses_out_of_range(dash):
    """Options → disturbance observer: the run on screen is the core's run of that setting
    (its mass-error altitude offset gone), and 0.2 rad/s is refused by name."""
    import orbitland_viz as ov

    assert dash.set_value("uncertainty.mass_error", -0.1)
    assert dash.set_value("control.disturbance_observer", 30.0)
    assert dash.wait_idle(WAIT)
    assert dash.scenario.control.disturbance_observer == 30.0
    np.testing.assert_array_equal(dash.current_run.state, ov.run(dash.scenario).state)
    assert not dash.set_value("control.disturbance_observer", 0.2)
    msg = dash.last_error
    assert msg is not None and "control.disturbance_observer" in msg and "0.2" in msg
    assert "0 (off) or a number in [0.5, 50]" in msg
    assert dash.scenario.control.disturbance_observer == 30.0


def test_before_a_sweep_the_histogram_says_what_fills_it():
    """No empty axes on Plotly's default −1..4 range that would read as data: no trace,
    hidden axes, and a line naming the button that fills the figure."""
    from orbitland_viz.dashboard import robustness_panel as rp

    fig = rp.histogram_figure(None).to_plotly_json()
    assert fig["data"] == []
    assert fig["layout"]["xaxis"]["visible"] is False
    assert fig["layout"]["yaxis"]["visible"] is False
    (note,) = fig["layout"]["annotations"]
    assert "Run sweep" in note["text"]


def test_a_sweep_cancelled_before_its_first_run_shows_no_probability():
    """Cancel before any run ends: the summary says so instead of "nan %"."""
    from orbitland_viz import presets
    from orbitland_viz.dashboard import robustness_panel as rp

    res = montecarlo.run(presets.paper_case1(), "mass_error=0.1", n=4, workers=1,
                         cancel=lambda: True)
    assert not res.complete and res.counts()["not run"] == 4
    text = rp.summary_text(res)
    assert "nan" not in text and "— (no run finished)" in text
    assert "cancelled**: 4 runs not run" in text
