"""The framing of each browser's camera (orbitland_viz/dashboard/camera_framing.py), on the
real :class:`SceneView` of a real viser server with a landing shown, and a scripted client
whose camera reports come in the orders viser 1.1.1 sends them (its module doc)."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest

from orbitland_viz import pipeline, presets
from orbitland_viz.dashboard import camera_framing as cf
from orbitland_viz.dashboard.scene import DEFAULT_ASPECT, SceneView

START = (3.0, 3.0, 3.0)        # viser's default camera position


class Camera:
    """A client's camera as viser's handle: assignments are what the server sends."""

    def __init__(self, size=None, position=START) -> None:
        self.image_width, self.image_height = size or (0, 0)
        self.position = position
        self.look_at = np.zeros(3)
        self.up_direction = np.array([0.0, 0.0, 1.0])
        self.callbacks = []

    def __setattr__(self, name, value) -> None:   # viser's handle keeps arrays
        if name in ("position", "look_at", "up_direction"):
            value = np.array(value, dtype=float)
        super().__setattr__(name, value)

    def on_update(self, cb) -> None:
        self.callbacks.append(cb)

    def report(self, size=None, position=None) -> None:
        """The browser reports its camera: its canvas size and where the camera is."""
        if size is not None:
            self.image_width, self.image_height = size
        if position is not None:
            self.position = position
        for cb in self.callbacks:
            cb(self)


class Client:
    def __init__(self, client_id: int, camera: Camera) -> None:
        self.client_id = client_id
        self.camera = camera

    def atomic(self):
        return contextlib.nullcontext()


@pytest.fixture(scope="module")
def server(viser_server):
    return viser_server


@pytest.fixture(scope="module")
def shown_run():
    return pipeline.run(presets.get("paper-case1").with_values("task.duration", 4.0))


@pytest.fixture()
def scene(server, shown_run):
    view = SceneView(server)
    view.show(shown_run)
    return view


def framed_for(scene: SceneView, size) -> np.ndarray:
    w, h = size
    return np.asarray(scene.framing_for(w / h).position)


def test_the_view_is_framed_for_each_new_size_it_reports_until_the_docked_one(scene):
    """viser connects a client on the report of the whole window (panels not docked yet);
    the canvas between the docked panels reports later: the camera ends framed for it,
    and reports of a size already framed for send nothing."""
    window, docked = (1600, 900), (688, 900)
    cam = Camera(window)
    framer = cf.ClientFraming(scene, Client(1, cam))
    framer.start()
    np.testing.assert_allclose(cam.position, framed_for(scene, window), rtol=1e-12)
    first = scene.sent_framings[1]
    cam.report()                                   # the echo of that framing
    assert scene.sent_framings[1] is first
    cam.report(size=docked)                        # the panels docked
    np.testing.assert_allclose(cam.position, framed_for(scene, docked), rtol=1e-12)
    assert scene.client_framings[1] is scene.sent_framings[1] is not first
    assert not framer.released


def test_a_client_whose_first_report_went_by_is_framed_for_the_docked_view_on_a_wide_screen(
        scene):
    """The first report can come before the handler is registered; then the first one it
    sees is the docked canvas's own size, here 2560 - 912 px wide: it is framed for that
    view, not for the window less the panels once more."""
    docked = (1648, 1200)
    cam = Camera(docked)
    cf.ClientFraming(scene, Client(2, cam)).start()
    np.testing.assert_allclose(cam.position, framed_for(scene, docked), rtol=1e-12)
    assert scene.client_framings[2].position == scene.framing_for(1648 / 1200).position


def test_a_report_from_before_the_framing_arrived_still_counts_as_the_dashboards(scene):
    """A resize report sent before the client applied the first framing carries the start
    position: that is not the user's move, so the new size is framed for."""
    cam = Camera((1600, 900))
    framer = cf.ClientFraming(scene, Client(3, cam))
    framer.start()
    cam.report(size=(688, 900), position=START)
    np.testing.assert_allclose(cam.position, framed_for(scene, (688, 900)), rtol=1e-12)
    assert not framer.released


def test_once_the_user_moves_the_camera_it_is_never_framed_again(scene):
    cam = Camera((1600, 900))
    framer = cf.ClientFraming(scene, Client(4, cam))
    framer.start()
    moved = cam.position + np.array([0.0, 0.05, 0.0])   # a drag
    cam.report(position=moved)
    assert framer.released
    cam.report(size=(688, 900))                          # then the panels dock
    np.testing.assert_array_equal(cam.position, moved)
    framer.refresh()                                     # and a new result is shown
    np.testing.assert_array_equal(cam.position, moved)
    assert scene.client_framings[4].position == scene.framing_for(1600 / 900).position


def test_a_framing_from_elsewhere_is_kept(scene):
    """A test harness frames the client for its screenshot; a report of a new size that was
    on its way with the dashboard's earlier position does not undo that."""
    cam = Camera((1600, 900))
    client = Client(5, cam)
    framer = cf.ClientFraming(scene, client)
    framer.start()
    ours = cam.position.copy()
    harness = scene.frame_camera(client, 1.25)
    cam.report(size=(688, 900), position=ours)
    np.testing.assert_allclose(cam.position, harness.position, rtol=1e-12)
    assert framer.released


def test_a_page_opened_before_any_result_is_framed_for_its_size_once_one_is_shown(server,
                                                                                  shown_run):
    scene = SceneView(server)                  # nothing shown yet: nothing to frame on
    cam = Camera((688, 900))
    client = Client(6, cam)
    framer = cf.ClientFraming(scene, client)
    framer.start()
    assert 6 not in scene.sent_framings and 6 not in scene.client_framings
    np.testing.assert_array_equal(cam.position, START)
    scene.show(shown_run)
    framer.refresh()                           # the dashboard, once the result is in
    np.testing.assert_allclose(cam.position, framed_for(scene, (688, 900)), rtol=1e-12)
    assert scene.client_framings[6] is scene.sent_framings[6]


def test_a_client_without_a_report_yet_is_framed_at_the_default_aspect_and_a_failure_is_logged(
        scene, caplog):
    cam = Camera(None)
    framer = cf.ClientFraming(scene, Client(7, cam))
    framer.start()
    np.testing.assert_allclose(cam.position, np.asarray(scene.framing_for(
        DEFAULT_ASPECT).position), rtol=1e-12)
    assert 7 not in scene.client_framings      # no size: not what the client keeps

    def broken(*a, **k):
        raise RuntimeError("boom")
    scene.frame_camera = broken
    cam.report(size=(688, 900))                # the handler runs on viser's thread pool
    assert "framing the camera failed" in caplog.text


@pytest.mark.parametrize(("size", "aspect"), [((688, 900), 688 / 900), ((1648, 1200), 1648 / 1200),
                                             ((50, 400), 200 / 400), ((800, 0), 800.0)])
def test_the_view_aspect_is_the_canvas_reported(size, aspect):
    assert cf.view_aspect(*size) == pytest.approx(aspect, rel=1e-15)
