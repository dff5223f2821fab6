"""The ``orbitland_app`` fixture of the pytest plugin (orbitland_viz.testing), as a user
gets it: through the ``pytest11`` entry point of this package's install, not a conftest.

The poses are checked against the run's own state at t, mapped to the viewer's z-up
frame here with viser's rotations (not the package's scene_model), as test_dashboard does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser.transforms as vtf

import orbitland_viz as ov
from orbitland_viz.dashboard.scene import LINE_STYLES
from orbitland_viz.testing import NODE_NAMES, OrbitlandApp, ResultFailed, SceneNode

F = np.diag([1.0, -1.0, -1.0])


def expected_pose(run: ov.Run, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The vehicle's pose at the last sample at or before ``t``, NED → z-up (ERRATA 10)."""
    i = int(np.searchsorted(run.t, t, side="right")) - 1
    x, y, z, phi, theta, psi = run.state[i, :6]
    R = (vtf.SO3.from_z_radians(psi) @ vtf.SO3.from_y_radians(theta)
         @ vtf.SO3.from_x_radians(phi)).as_matrix()
    return np.array([x, -y, -z]), vtf.SO3.from_matrix(F @ R @ F).wxyz


def same_rotation(q: np.ndarray, r: np.ndarray) -> bool:
    return min(np.abs(q - r).max(), np.abs(q + r).max()) < 1e-9


def test_the_plugin_is_registered_by_its_entry_point(pytestconfig):
    import orbitland_viz.testing.plugin as plugin

    assert pytestconfig.pluginmanager.get_plugin("orbitland") is plugin


def test_pose_is_the_runs_state_at_t_in_the_viewers_frame(orbitland_app):
    run = orbitland_app.run
    assert run is not None and run.scenario == ov.presets.get("paper-case1")
    for t in (0.0, 7.25, 30.0, 44.9):
        position, wxyz = orbitland_app.pose("/quadrotor", t)
        want_p, want_q = expected_pose(run, t)
        np.testing.assert_allclose(position, want_p, atol=1e-12)
        assert same_rotation(wxyz, want_q), (t, wxyz, want_q)
        plate = orbitland_app.pose("/platform", t).position
        p = run.scenario.platform
        lam = p.amplitude * math.sin(2 * math.pi * run.t[run.t <= t][-1] / p.period + p.phase)
        np.testing.assert_allclose(plate, [lam, 0.0, run.scenario.task.landing_altitude],
                                   atol=1e-12)
    assert not orbitland_app.dashboard.playback.playing  # pose() leaves it paused at t


def test_scene_lists_the_documented_nodes_with_state(orbitland_app):
    scene = orbitland_app.scene()
    always = set(NODE_NAMES) - {"/ghost/quadrotor", "/ghost/trail"}
    assert always <= set(scene)
    assert all(isinstance(n, SceneNode) for n in scene.values())
    assert scene["/trail"].color == LINE_STYLES["/trail"][0]
    assert scene["/orbit"].color == LINE_STYLES["/orbit"][0]
    assert scene["/quadrotor"].color is None           # a mesh: colours in its GLB
    assert all(scene[name].visible for name in always - {"/WorldAxes"})
    assert scene["/WorldAxes"].visible is False        # viser's own, hidden
    orbitland_app.dashboard.scene.handles["/orbit"].visible = False
    assert orbitland_app.scene()["/orbit"].visible is False
    orbitland_app.dashboard.pin()
    pinned = orbitland_app.scene()
    assert {"/ghost/quadrotor", "/ghost/trail"} <= set(pinned)
    orbitland_app.dashboard.unpin()
    assert not {"/ghost/quadrotor", "/ghost/trail"} & set(orbitland_app.scene())


def test_set_goes_through_the_control_and_wait_result_returns_its_run(orbitland_app):
    orbitland_app.set("platform.period", 4.0)
    orbitland_app.set("platform.phase", 30.0)             # degrees, as the control shows
    run = orbitland_app.wait_result(timeout=60)
    assert run.scenario.platform.period == 4.0
    assert run.scenario.platform.phase == pytest.approx(math.radians(30.0), abs=1e-15)
    assert orbitland_app.run is run
    position, _ = orbitland_app.pose("/quadrotor", 12.0)
    np.testing.assert_allclose(position, expected_pose(run, 12.0)[0], atol=1e-12)


def test_a_refused_value_raises_and_keeps_the_last_good_run(orbitland_app):
    before = orbitland_app.wait_result()
    with pytest.raises(ov.ScenarioError) as err:
        orbitland_app.set("platform.period", -1.0)
    assert err.value.path == "platform.period" and err.value.value == -1.0
    assert "must be in" in err.value.allowed
    assert orbitland_app.dashboard.controls.handles["platform.period"].value == 5.0  # put back
    assert "Refused" in orbitland_app.dashboard.last_error
    assert orbitland_app.wait_result() is before
    with pytest.raises(ov.ScenarioError, match="is not a dashboard control"):
        orbitland_app.set("platform.no_such_field", 1.0)


def test_wait_result_reports_a_failed_design(orbitland_app, monkeypatch):
    from orbitland_viz import pipeline

    before = orbitland_app.run

    def no_design(*_a, **_k):
        raise pipeline.DesignError("no periodic solution (injected)")

    monkeypatch.setattr(pipeline, "design", no_design)
    orbitland_app.set("platform.amplitude", 0.6)
    with pytest.raises(ResultFailed, match="No controller for this setting"):
        orbitland_app.wait_result(timeout=60)
    assert orbitland_app.run is before


class TestAnotherPreset:
    @pytest.fixture
    def orbitland_preset(self):
        return "paper-case2"

    def test_the_preset_fixture_chooses_the_start(self, orbitland_app):
        assert orbitland_app.scenario == ov.presets.get("paper-case2")
        assert orbitland_app.run.scenario == ov.presets.get("paper-case2")


def test_the_app_is_closed_after_use():
    with OrbitlandApp() as app:
        port = app.dashboard.port
        assert app.url == f"http://127.0.0.1:{port}"
    import socket

    with socket.socket() as s:  # the port is free again
        s.bind(("127.0.0.1", port))


def test_the_session_browser_relaunches_a_chromium_that_died():
    """orbitland_browser's RelaunchingBrowser, on a stand-in for Playwright's Browser: a
    dead browser is replaced at the next use, with a warning; a live one is kept."""
    from orbitland_viz.testing.plugin import RelaunchingBrowser

    class Fake:
        def __init__(self, n):
            self.n, self.alive = n, True

        def is_connected(self):
            return self.alive

        def new_context(self):
            return f"context of browser {self.n}"

        def close(self):
            self.alive = False

    made = []

    def launch():
        made.append(Fake(len(made)))
        return made[-1]

    b = RelaunchingBrowser(launch)
    assert b.new_context() == "context of browser 0" and len(made) == 1
    made[0].alive = False                         # Chromium crashed
    with pytest.warns(RuntimeWarning, match="relaunched it \\(1 so far"):
        assert b.new_context() == "context of browser 1"
    assert b.new_context() == "context of browser 1" and len(made) == 2
    b.close()
    assert not made[1].alive
