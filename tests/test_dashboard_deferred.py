"""The other tabs' views are deferred (issue 17 §2, :mod:`orbitland_viz.dashboard.deferred`):
a change updates the charts, the scene and the timeline at once, and the Phase, Design
and Touchdown tabs and the Basin marker once the changes pause, with the newest run.

Checked on the server's scene state (what a browser would be sent): while changes keep
coming the deferred views are not recomputed at all (their update functions are counted),
the charts follow every change; once the changes pause (or :meth:`DashboardApp.wait_idle`
brings them up at once) each deferred view holds exactly the current run's numbers.
"""

from __future__ import annotations

import collections
import json
import time

import dashboard_helpers as h
import numpy as np
import pytest

from orbitland_viz import share
from orbitland_viz.dashboard.diagnostics import period_samples
from orbitland_viz.dashboard.plots import decimation_indices, phase_data
from orbitland_viz.dashboard.touchdown import touchdown_text

WAIT = 60.0


@pytest.fixture
def dash(app):
    app = h.back_to_case1(app, WAIT)
    settle = app.deferred.settle_s
    yield app
    app.deferred.settle_s = settle
    assert app.wait_idle(WAIT)


@pytest.fixture
def counted(dash, monkeypatch):
    """Calls of the deferred views' update functions, by view."""
    calls: collections.Counter[str] = collections.Counter()

    def count(name, obj, attr):
        original = getattr(obj, attr)

        def wrapper(*args, **kwargs):
            calls[name] += 1
            return original(*args, **kwargs)
        monkeypatch.setattr(obj, attr, wrapper)

    count("phase", dash.phase, "show")
    count("phase_y", dash.phase_y, "show")
    count("design", dash.design_panel, "show")
    count("touchdown", dash.touchdown, "show")
    count("basin", dash.basin, "_draw")
    count("charts", dash.plots, "_render")     # computed and sent (once per run)
    return calls


def _phase_shows(app, portrait, run) -> None:
    """The portrait's trajectory and orbit traces are ``run``'s, as phase_data gives them."""
    fig = json.loads(h.plotly_json(app.server, portrait.handle))
    want = phase_data(run, axis=portrait.axis)
    for k, (xs, ys) in enumerate((("x", "xdot"), ("lam", "lamdot"))):
        np.testing.assert_array_equal(h.plotly_array(fig["data"][k]["x"]), want[xs])
        np.testing.assert_array_equal(h.plotly_array(fig["data"][k]["y"]), want[ys])


def _design_shows(app, design) -> None:
    t, diag, _ = period_samples(design)
    sent = h.uplot_data(app.server, app.design_panel.riccati)
    np.testing.assert_array_equal(sent[0], t)
    for j in range(diag.shape[1]):
        np.testing.assert_array_equal(sent[1 + j], diag[:, j])


def _change(app, key, value) -> None:
    """A change, waited for until its result is pushed (not for the deferred views)."""
    assert app.set_value(key, value)
    assert app.worker.wait_idle(WAIT)


def test_hidden_views_wait_while_changes_come_and_then_show_the_newest_run(dash, counted):
    dash.deferred.settle_s = 3600.0          # the changes never pause in this test
    for period in (4.0, 4.5, 4.0, 4.5):
        _change(dash, "platform.period", period)
        run = dash.current_run
        assert run.scenario.platform.period == period
        h.assert_charts_show(dash.server, dash.plots.handles, run)   # every change
    _change(dash, "initial_state.x", 0.3)
    assert counted["charts"] == 5
    for view in ("phase", "phase_y", "design", "touchdown", "basin"):
        assert counted[view] == 0, (view, counted)
    assert dash.deferred.pending() == {"phase", "design", "touchdown", "basin", "share", "map"}
    run = dash.current_run
    # What opening the tabs shows: brought up to date once, with the newest run.
    assert dash.wait_idle(WAIT)
    assert counted["phase"] == counted["phase_y"] == counted["touchdown"] == 1
    assert counted["design"] == 1          # the design differs from the one shown first
    assert counted["basin"] == 1           # the cross moved to x = 0.3
    _phase_shows(dash, dash.phase, run)
    _phase_shows(dash, dash.phase_y, run)
    _design_shows(dash, run.design)
    assert h.markdown(dash.server, dash.touchdown.text) == touchdown_text(run)
    fig = json.loads(h.plotly_json(dash.server, dash.basin.plot))
    marker = next(t for t in fig["data"] if t["type"] == "scatter")
    assert float(h.plotly_array(marker["x"])[0]) == pytest.approx(0.3)
    assert h.gui_prop(dash.server, dash.share.code_text, "value") == share.encode(run.scenario)
    assert dash.deferred.pending() == set()


def test_hidden_views_follow_by_themselves_once_the_changes_pause(dash, counted):
    assert dash.deferred.settle_s < 1.0
    before = dash.deferred.calls["phase"]
    _change(dash, "platform.period", 4.5)
    run = dash.current_run
    deadline = time.monotonic() + dash.deferred.settle_s + WAIT
    while dash.deferred.calls["phase"] == before and time.monotonic() < deadline:
        time.sleep(0.02)
    assert dash.deferred.calls["phase"] == before + 1
    # the batch's views run one after another on the deferred thread (phase first): the
    # others are checked once the whole batch is done
    assert dash.deferred.wait_idle(WAIT)
    assert dash.deferred.calls["design"] >= 1
    assert counted["phase"] == 1 and counted["design"] == 1
    _phase_shows(dash, dash.phase, run)
    _design_shows(dash, run.design)
    # the same design again (cached): the Design tab is not sent again
    _change(dash, "initial_state.x", 0.3)
    assert dash.wait_idle(WAIT)
    assert counted["design"] == 1 and counted["phase"] == 2


def test_the_charts_go_out_before_the_metrics_are_computed(dash, monkeypatch):
    """Issue 17 §2: run() hands the trajectory to the views before the metrics: when the
    metrics of a change start, the x chart already holds that change's numbers."""
    from orbitland_viz import pipeline

    real = pipeline.compute
    seen = []

    def compute(scenario, t, state, *args, **kwargs):
        sent = h.uplot_data(dash.server, dash.plots.handles["x"])
        idx = decimation_indices(len(t))
        seen.append(bool(np.array_equal(sent[1], state[idx, 0])))
        return real(scenario, t, state, *args, **kwargs)

    monkeypatch.setattr(pipeline, "compute", compute)
    _change(dash, "initial_state.x", 0.3)
    run = dash.current_run
    assert run.scenario.initial_state.x == 0.3
    assert seen == [True]
    h.assert_charts_show(dash.server, dash.plots.handles, run)


def test_a_previewed_run_dropped_before_a_failure_leaves_the_charts_on_the_run_shown(
        dash, monkeypatch):
    """A change previews its charts, a newer one arrives meanwhile (so the first is
    dropped) and fails: the charts go back to the run on screen, as every view shows it."""
    import threading

    from orbitland_viz import pipeline

    shown = dash.current_run
    real = pipeline.compute
    gate, started = threading.Event(), threading.Event()

    def compute(scenario, *args, **kwargs):
        if scenario.initial_state.x == 0.33:
            started.set()
            assert gate.wait(WAIT)
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(pipeline, "compute", compute)
    assert dash.set_value("initial_state.x", 0.33)
    assert started.wait(WAIT)              # previewed, now computing its metrics
    sent = h.uplot_data(dash.server, dash.plots.handles["x"])
    assert sent[1][0] == pytest.approx(0.33)
    monkeypatch.setattr(pipeline, "design", _fails)
    assert dash.set_value("initial_state.x", 0.44)
    gate.set()
    assert dash.wait_idle(WAIT)
    assert dash.current_run is shown and "injected" in (dash.last_error or "")
    h.assert_charts_show(dash.server, dash.plots.handles, shown)


def test_a_change_superseded_while_it_simulates_computes_no_metrics(dash, monkeypatch):
    """A newer setting arrives while a change is simulated: that change stops before its
    metrics (they would be dropped with it) and only the newer one is shown."""
    import threading

    from orbitland_viz import pipeline

    real_sim, real_compute = pipeline.simulate, pipeline.compute
    gate, started = threading.Event(), threading.Event()
    metrics_of: list[float] = []

    def simulate(scenario, *args, **kwargs):
        if scenario.initial_state.x == 0.33:
            started.set()
            assert gate.wait(WAIT)
        return real_sim(scenario, *args, **kwargs)

    def compute(scenario, *args, **kwargs):
        metrics_of.append(scenario.initial_state.x)
        return real_compute(scenario, *args, **kwargs)

    monkeypatch.setattr(pipeline, "simulate", simulate)
    monkeypatch.setattr(pipeline, "compute", compute)
    dropped = dash.worker.jobs_dropped
    assert dash.set_value("initial_state.x", 0.33)
    assert started.wait(WAIT)
    assert dash.set_value("initial_state.x", 0.44)
    gate.set()
    assert dash.wait_idle(WAIT)
    assert metrics_of == [0.44]
    assert dash.worker.jobs_dropped == dropped + 1
    run = dash.current_run
    assert run.scenario.initial_state.x == 0.44 and run.metrics is not None
    h.assert_charts_show(dash.server, dash.plots.handles, run)


def _fails(*_args, **_kwargs):
    raise RuntimeError("injected design failure")
