"""Headless dashboard tests of the drifting plate and the estimation group (issue 13 §6):
the controls reach the scenario, the plate charts show truth against what the controller
flew, the touchdown panel gives the estimation errors, the basin map keys on them."""

from __future__ import annotations

import math

import dashboard_helpers as h
import numpy as np
import pytest

from orbitland_viz import plate_motion
from orbitland_viz.dashboard.basin_panel import map_key
from orbitland_viz.dashboard.plots import decimation_indices

WAIT = 120.0


@pytest.fixture
def dash(app):
    return h.back_to_case1(app, WAIT)


def test_drift_and_estimation_controls_reach_the_run_and_its_charts(dash):
    # blind: the paper's controller flies the start values while the plate drifts
    assert dash.set_value("platform.period_rate", 0.01)
    assert dash.set_value("platform.amplitude_rate", 0.004)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario.platform.period_rate == 0.01 and run.platform_estimate is None
    sent = h.uplot_data(dash.server, dash.plots.handles["plate_T"])
    t = np.asarray(sent[0])
    np.testing.assert_allclose(sent[1], 5.0 + 0.01 * t, rtol=1e-12)   # the true T(t)
    np.testing.assert_array_equal(sent[2], np.full(t.shape, 5.0))     # what it flew
    td = h.markdown(dash.server, dash.touchdown.text)
    assert "missed" in td and "Plate estimate" not in td
    # estimating
    assert dash.set_value("estimation.enabled", True)
    assert dash.set_value("estimation.initial_period_error", 0.15)
    assert dash.set_value("estimation.initial_phase_error", 10.0)      # degrees in the GUI
    assert dash.wait_idle(WAIT)
    s = dash.scenario
    assert s.estimation.enabled and s.estimation.initial_period_error == 0.15
    assert s.estimation.initial_phase_error == pytest.approx(math.radians(10.0))
    run = dash.current_run
    assert run.scenario == s and run.platform_estimate is not None
    idx = decimation_indices(len(run.t))
    sent = h.uplot_data(dash.server, dash.plots.handles["plate_T"])
    np.testing.assert_array_equal(sent[2], run.platform_estimate[idx, 1])
    assert sent[2][0] == pytest.approx(5.75)                          # the first guess
    late = np.asarray(sent[0]) > 20
    assert np.max(np.abs(np.asarray(sent[2])[late] - np.asarray(sent[1])[late])) < 0.1
    amp = h.uplot_data(dash.server, dash.plots.handles["plate_A"])
    np.testing.assert_allclose(amp[1], plate_motion.amplitude_at(s.platform, amp[0]))
    ph = np.asarray(h.uplot_data(dash.server, dash.plots.handles["plate_phase"])[1])
    # the 10° first guess, already pulled in by the sample at t = 0, then locked on
    assert 0.0 < ph[0] < math.radians(10.0) and np.max(np.abs(ph[late])) < 0.05
    td = h.markdown(dash.server, dash.touchdown.text)
    assert "landed" in td and "Plate estimate" in td
    e = run.metrics.estimation
    assert f"{1000 * e.period_at_touchdown:+.2f} ms" in td
    # the basin map depends on the drift and estimation settings
    assert map_key(s) != map_key(s.with_values("estimation.enabled", False))
    assert map_key(s) != map_key(s.with_values("platform.period_rate", 0.0))


def test_a_drift_that_breaks_the_range_is_refused_by_name(dash):
    assert not dash.set_value("platform.period_rate", -0.1)
    assert dash.scenario.platform.period_rate == 0.0
