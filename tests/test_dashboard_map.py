"""The dashboard's Map tab (issue 30), headless on an in-process server: the map of the
current setting against maps.sweep, the hover of a refused cell, the marker, loading a
cell into the Setup, Cancel, a refused range, and the downloads."""

from __future__ import annotations

import io
import json

import dashboard_helpers as h
import numpy as np
import pytest
from viser.transforms import SO3

from orbitland_viz import basin, maps

WAIT = 120.0


@pytest.fixture
def dash(app):
    panel = app.map_panel
    panel.cancel()
    assert panel.wait(WAIT)
    app.load_preset("paper-case1")
    assert app.wait_idle(WAIT)
    for name, field, lo, hi in (("x", "platform.period", 2.0, 5.0),
                                ("y", "platform.amplitude", 0.3, 0.7)):
        f, a, b, n = panel.inputs[name]
        f.value = field
        a.value, b.value, n.value = lo, hi, "5"
    panel.metric.value = "status"
    return app


def _figure(app) -> dict:
    return json.loads(h.plotly_json(app.server, app.map_panel.plot))


def test_the_map_is_the_sweep_of_the_current_setting(dash):
    panel = dash.map_panel
    dash.set_value("task.duration", 20.0)
    assert dash.wait_idle(WAIT)
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    ref = maps.sweep(dash.scenario, x="platform.period=2:5:5", y="platform.amplitude=0.3:0.7:5",
                     workers=1)
    for f in ("status", "offset", "max_multiplier", "max_thrust", "message"):
        np.testing.assert_array_equal(getattr(res, f), getattr(ref, f), err_msg=f)
    assert res.counts()["refused"] >= 1
    fig = _figure(dash)
    heat = next(t for t in fig["data"] if t["type"] == "heatmap")
    text = heat["text"]
    # rows are the y values: a refused cell's hover carries the Scenario's own message
    i, j = map(int, np.argwhere(res.status == maps.REFUSED)[0])
    assert "refused" in text[j][i]
    assert res.message[i, j].split()[0] in text[j][i]
    ok = np.argwhere(res.status >= 0)[0]            # designed and run (20 s: no touchdown)
    assert "max |Floquet multiplier|" in text[ok[1]][ok[0]]
    # the cross: the current setting's (T, A_λ) = (5, 0.5)
    cross = next(t for t in fig["data"] if t.get("name") == "current setting")
    assert (h.plotly_array(cross["x"])[0], h.plotly_array(cross["y"])[0]) == (5.0, 0.5)
    assert "Map of the current setting." in h.markdown(dash.server, panel.state)
    assert "5 × 5 cells over (platform.period, platform.amplitude)" in h.markdown(
        dash.server, panel.summary)
    # colour by a metric: a second heat map of that metric, NaN where the cell has none
    panel.metric.value = "time_to_land"
    fig = _figure(dash)
    heats = [t for t in fig["data"] if t["type"] == "heatmap"]
    assert len(heats) == 2 and heats[1]["name"] == "time_to_land"
    z = h.plotly_array(heats[1]["z"])
    np.testing.assert_array_equal(z, res.metric("time_to_land").T)
    # a change of another field marks the map out of date; the cross follows the period
    assert dash.set_value("platform.period", 4.0)
    assert dash.wait_idle(WAIT)
    assert "Out of date" not in h.markdown(dash.server, panel.state)   # the map's own field
    cross = next(t for t in _figure(dash)["data"] if t.get("name") == "current setting")
    assert h.plotly_array(cross["x"])[0] == 4.0
    assert dash.set_value("task.plate_size", 0.6)
    assert dash.wait_idle(WAIT)
    assert "task.plate_size" in h.markdown(dash.server, panel.state)


def test_a_picked_cell_loads_into_the_setup(dash):
    panel = dash.map_panel
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    xs = h.gui_prop(dash.server, panel.cell_x, "options")
    ys = h.gui_prop(dash.server, panel.cell_y, "options")
    assert len(xs) == 5 and xs[0] == "platform.period = 2"
    # the pick starts at the cell nearest the current setting: (5, 0.5)
    assert (panel.cell_x.value, panel.cell_y.value) == (xs[4], ys[2])
    panel.cell_x.value, panel.cell_y.value = xs[1], ys[4]      # T = 2.75, A = 0.7
    ring = next(t for t in _figure(dash)["data"] if t.get("name") == "picked cell")
    assert (h.plotly_array(ring["x"])[0], h.plotly_array(ring["y"])[0]) == (2.75, 0.7)
    loaded = panel.load_cell()
    assert loaded is not None and dash.wait_idle(WAIT)
    assert dash.scenario == res.cell_scenario(1, 4)
    assert dash.scenario.platform.period == 2.75 and dash.scenario.platform.amplitude == 0.7
    # the Setup's controls show it, and the run on screen is that cell's
    assert h.gui_prop(dash.server, dash.controls.handles["platform.period"], "value") == 2.75
    assert dash.current_run.inputs[:, 0].max() == res.max_thrust[1, 4]
    # a refused cell cannot be loaded: its message instead
    i, j = map(int, np.argwhere(res.status == maps.REFUSED)[0])
    panel.cell_x.value, panel.cell_y.value = xs[i], ys[j]
    assert h.gui_prop(dash.server, panel.load_button, "disabled")
    assert panel.load_cell() is None
    assert "must be in" in h.markdown(dash.server, panel.state)
    assert dash.scenario.platform.period == 2.75


def test_bad_ranges_are_refused_and_cancel_keeps_what_is_done(dash):
    panel = dash.map_panel
    before = panel.result
    _, a, b, n = panel.inputs["x"]
    a.value, b.value = 5.0, 2.0
    panel.compute()
    assert "LO < HI" in h.markdown(dash.server, panel.state) and not panel.busy
    assert panel.result is before
    panel.inputs["y"][0].value = "platform.period"
    a.value, b.value = 2.0, 5.0
    panel.compute()
    assert "another field" in h.markdown(dash.server, panel.state)
    # a new field starts at its current value ± 50 %
    panel.inputs["y"][0].value = "gains.theta[2]"
    ya, yb = panel.inputs["y"][1:3]
    assert (ya.value, yb.value) == (50.0, 150.0)
    n.value = "21"
    seen = []
    panel.compute()
    seen.append(panel.busy)
    panel.cancel()
    assert panel.wait(WAIT)
    res = panel.result
    assert seen == [True] and res is not None and not res.complete
    assert res.counts()["not run"] > 0
    assert "cancelled" in h.markdown(dash.server, panel.summary)


def test_downloads(dash, tmp_path):
    panel = dash.map_panel
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    back = maps.MapResult.load_npz(io.BytesIO(panel.map_npz()))
    np.testing.assert_array_equal(back.status, res.status)
    np.testing.assert_array_equal(back.message, res.message)
    (tmp_path / "map.png").write_bytes(panel.map_png())
    img = basin.read_png(tmp_path / "map.png")
    assert img.shape == (5 * 16, 5 * 16, 3)
    np.testing.assert_array_equal(img, res.image("status"))     # ringed at (5, 0.5)


def _settled(client, quiet: float = 0.5) -> bool:
    """The client's camera did not move over ``quiet`` seconds."""
    import time

    before = (tuple(client.camera.position), tuple(client.camera.wxyz))
    time.sleep(quiet)
    return before == (tuple(client.camera.position), tuple(client.camera.wxyz))


def _wait(cond, timeout: float = 30.0) -> bool:
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.05)
    return False


def test_a_click_on_the_board_in_the_3d_view_loads_that_cell(dash):
    """The board: the map's cells as an image square to this client's camera; a click
    (a real SceneNodeClickMessage on the websocket) on cell (i, j) loads it."""
    from orbitland_viz.dashboard.map_board import BOARD_NODE, MARGIN_PX, cell_px
    from orbitland_viz.map_picture import COLOURS

    panel = dash.map_panel
    panel.compute()
    assert panel.wait(WAIT)
    res = panel.result
    before = set(dash.server.get_clients())
    counter = h.ByteCounter(dash.port)
    try:
        counter.announce_camera()
        assert _wait(lambda: len(set(dash.server.get_clients()) - before) == 1)
        (cid,) = set(dash.server.get_clients()) - before
        client = dash.server.get_clients()[cid]
        assert _wait(lambda: client.camera.image_height > 0)
        # the dashboard frames a new client's camera (camera_framing) on a thread of its
        # own, at the connection and again on each report of a new view size: the
        # board must be placed once the camera has settled, where it then is
        assert _wait(lambda: not np.allclose(client.camera.wxyz, (1.0, 0.0, 0.0, 0.0)))
        assert _wait(lambda: _settled(client))
        panel.toggle_board(client, True)
        pose = panel.boards.pose(cid)
        # square to the camera (OpenCV convention: +z forward) and centred on its axis
        R = SO3(np.asarray(client.camera.wxyz)).as_matrix()
        np.testing.assert_allclose(pose.normal, -R[:, 2], atol=1e-12)
        np.testing.assert_allclose(pose.centre - client.camera.position, 2.0 * R[:, 2],
                                   atol=1e-12)
        # drawn as viser draws images (OpenCV: row 0 at local -y): the camera's orientation
        node = panel.boards._shown[cid][2]
        np.testing.assert_allclose(SO3(np.asarray(node.wxyz)).as_matrix(), R, atol=1e-9)
        # the image: cell (i, j)'s block has its outcome's colour (row 0 = the largest y)
        img = node.image
        nx, ny = res.shape
        px = cell_px(res.shape)
        assert img.shape == (ny * px + 2 * MARGIN_PX, nx * px, 3)
        marker = (int(np.argmin(np.abs(res.x.values - 5.0))),
                  int(np.argmin(np.abs(res.y.values - 0.5))))
        for i, j in ((0, 0), (nx - 1, 0), (2, ny - 1), (nx - 1, ny - 1)):
            r, c = MARGIN_PX + (ny - 1 - j) * px + px // 2, i * px + px // 2
            if (i, j) not in (panel.picked(), marker):
                assert tuple(img[r, c]) == COLOURS[int(res.status[i, j])], (i, j)
        # the strips name the fields: dark text on white, above and below the cells
        for strip in (img[:MARGIN_PX], img[-MARGIN_PX:]):
            dark = (strip.max(axis=2) < 100).mean()
            assert 0.01 < dark < 0.5 and (strip == 255).all(axis=2).mean() > 0.5
        # a click through the centre of a landed cell other than the current setting
        a, b = next((int(p), int(q)) for p, q in np.argwhere(res.status == 0)
                    if (res.x.values[p], res.y.values[q]) != (5.0, 0.5))
        target = pose.point((a + 0.5) / nx, (b + 0.5) / ny)
        origin = np.asarray(client.camera.position)
        counter.click_node(BOARD_NODE, str(cid), origin, target - origin)
        assert _wait(lambda: dash.scenario == res.cell_scenario(a, b), WAIT)
        assert dash.wait_idle(WAIT)
        assert panel.picked() == (a, b)
        assert h.gui_prop(dash.server, dash.controls.handles["platform.period"],
                          "value") == res.x.values[a]
        # a click beside the board, or from behind it, loads nothing
        loaded = dash.scenario
        counter.click_node(BOARD_NODE, str(cid), origin, pose.point(1.2, 0.5) - origin)
        behind = pose.centre - 4.0 * pose.normal
        counter.click_node(BOARD_NODE, str(cid), behind, behind - pose.point(0.1, 0.1))
        assert not _wait(lambda: dash.scenario != loaded, 1.0)
        panel.toggle_board(client, False)
        assert not panel.boards.shown(cid)
    finally:
        counter.close()
