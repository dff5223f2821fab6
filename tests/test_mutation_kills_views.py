"""The dashboard's views without the dashboard (issue 33: mutation testing of
``dashboard/plots.py``, ``dashboard/scene.py`` and ``dashboard/share_panel.py``,
docs/mutation_testing.md): each view on a bare viser server (port 0, loopback, no browser,
no worker), read back from the server's broadcast state as a browser would receive it,
against the run's own arrays. Fast enough for mutmut, which the live-app tests of
``test_dashboard`` are not.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import threading
import time
from types import SimpleNamespace

import dashboard_helpers as h
import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import scene_model, share
from orbitland_viz.charts import CHARTS, tilt_name
from orbitland_viz.dashboard import plots, scene, share_panel

F = np.array([1.0, -1.0, -1.0])          # NED → z-up on positions (ERRATA 10)

#: The modules these tests hold; the runs they are fed come from code outside them.
VIEW_MODULES = tuple(f"orbitland_viz.dashboard.{m}." for m in ("plots", "scene",
                                                                 "share_panel"))


def _runs() -> dict[str, ov.Run]:
    """run1 (case 1), pinned (another start, the same time base), short (its first 10 s: a
    ghost that covers only the start of run1's times), longer (one sample more than short)
    and harmonic (2 s of a plate with a second harmonic)."""
    case1 = ov.presets.get("paper-case1")
    design = ov.design(case1)
    return {"run1": ov.run(case1),
            "pinned": ov.run(case1.with_values("initial_state.x", -0.2), design_result=design),
            "short": ov.run(case1.with_values("task.duration", 10.0), design_result=design),
            "longer": ov.run(case1.with_values("task.duration", 10.001), design_result=design),
            "harmonic": ov.run(case1.with_values("task.duration", 2.0).replace(
                platform=ov.Platform(harmonics=((2, 0.075, 0.3),))))}


# Under `make mutate` with these tests (docs/mutation_testing.md) the runs are made once,
# when mutmut's fork server collects the tests, and every mutant's process inherits them:
# made per mutant they cost about a second each. Only a mutant of a view module uses them (see
# runs); one of the code that makes the runs gets fresh ones.
_WARM = (_runs() if "test_mutation_kills_views" in os.environ.get("ORBITLAND_MUTATE_TESTS", "")
         else None)


@pytest.fixture(scope="module")
def server(viser_server):
    return viser_server


@pytest.fixture(scope="module")
def runs() -> dict[str, ov.Run]:
    if _WARM is not None and os.environ.get("MUTANT_UNDER_TEST", "").startswith(VIEW_MODULES):
        return _WARM
    return _runs()


@pytest.fixture(scope="module")
def run1(runs):
    return runs["run1"]


@pytest.fixture(scope="module")
def pinned(runs):
    return runs["pinned"]


@pytest.fixture(scope="module")
def short(runs):
    return runs["short"]


# --- plots ---------------------------------------------------------------------------------

def _series(server, handle):
    return h.gui_prop(server, handle, "series")


def test_the_charts_are_the_runs_arrays_then_the_ghosts_then_the_run_alone(server, run1,
                                                                         pinned):
    ts = plots.TimeSeries(server.gui, run1, server)
    h.assert_charts_show(server, ts.handles, run1)
    for chart in CHARTS:
        handle = ts.handles[chart.key]
        assert h.gui_prop(server, handle, "title") == f"{chart.title} ({chart.y_label})"
        assert len(_series(server, handle)) == 1 + len(chart.traces)
    ts.set_ghost(pinned)
    assert ts.ghost is pinned
    h.assert_charts_show(server, ts.handles, run1, pinned=pinned)
    for chart in CHARTS:
        series = _series(server, ts.handles[chart.key])
        n = len(chart.traces)
        assert len(series) == 1 + 2 * n
        for tr, s in zip(chart.traces, series[1 + n:], strict=True):
            r, g, b = (int(tr.color[i:i + 2], 16) for i in (1, 3, 5))
            assert s["label"] == tr.label + " (pinned)"
            assert s["stroke"] == f"rgba({r}, {g}, {b}, 0.5)"
            assert tuple(s["dash"]) == (6.0, 4.0) and s["width"] == 1.5
    y2 = next(c for c in CHARTS if c.key == "y2")
    assert h.gui_prop(server, ts.handles["y2"], "title") == \
        f"{tilt_name(run1)} error y2 ({y2.y_label})"
    ts.set_ghost(None)
    assert ts.ghost is None
    h.assert_charts_show(server, ts.handles, run1)
    for chart in CHARTS:
        assert len(_series(server, ts.handles[chart.key])) == 1 + len(chart.traces)


def test_a_new_run_replaces_the_charts_and_an_unchanged_one_is_not_resent(server, run1,
                                                                         pinned):
    ts = plots.TimeSeries(server.gui, None)
    for chart in CHARTS:                       # before any run: two zeros per series
        data = h.uplot_data(server, ts.handles[chart.key])
        assert len(data) == 1 + len(chart.traces)
        assert all(np.array_equal(a, np.zeros(2)) for a in data)
    assert not ts.shows(run1)
    ts.show(run1)
    assert ts.shows(run1) and not ts.shows(pinned)
    h.assert_charts_show(server, ts.handles, run1)
    np.testing.assert_array_equal(ts.indices, plots.decimation_indices(len(run1.t)))
    ts.show(pinned)
    h.assert_charts_show(server, ts.handles, pinned)
    sent = {k: id(v) for k, v in ts._sent.items()}
    same_times = type(pinned)(**{**pinned.__dict__})     # equal arrays, another object
    ts.show(same_times)
    assert {k: id(v) for k, v in ts._sent.items()} == sent
    # the same numbers in new arrays: rendered, but no chart re-sent
    copied = dataclasses.replace(pinned, t=pinned.t.copy())
    assert not ts.shows(copied)
    ts.show(copied)
    assert ts.shows(copied)
    assert {k: id(v) for k, v in ts._sent.items()} == sent
    # a ghost pinned after a run shown again still joins the charts
    ts.show(copied)
    ts.set_ghost(run1)
    h.assert_charts_show(server, ts.handles, copied, pinned=run1)


def test_a_ghost_on_another_time_base_is_interpolated_and_a_gap_after_its_end(run1, short):
    idx = plots.decimation_indices(len(run1.t))
    t = run1.t[idx]
    x_chart = next(c for c in CHARTS if c.key == "x")
    vx, lam = plots.ghost_data(short, x_chart, t, idx)
    inside = t <= short.t[-1]
    assert inside.sum() > 10 and (~inside).sum() > 10
    # every decimated time of run1 up to 10 s is one of short's samples (both at 1 kHz)
    k = np.rint(t[inside] * 1000).astype(int)
    np.testing.assert_allclose(vx[inside], short.state[k, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(lam[inside], short.platform_x[k], rtol=0, atol=1e-12)
    assert np.isnan(vx[~inside]).all() and np.isnan(lam[~inside]).all()
    # halfway between two samples: the mean of the two
    mid = np.array([0.0005, 5.0005])
    got = plots.ghost_data(short, x_chart, mid)[0]
    np.testing.assert_allclose(got, [(short.state[0, 0] + short.state[1, 0]) / 2,
                                     (short.state[5000, 0] + short.state[5001, 0]) / 2],
                               atol=1e-12)
    # before the ghost's start: a gap too
    assert np.isnan(plots.ghost_data(short, x_chart, np.array([-0.1]))[0][0])
    # its last sample and the half step before it are values, not a gap
    end = plots.ghost_data(short, x_chart, np.array([short.t[-1], short.t[-1] - 0.0005]))[0]
    np.testing.assert_allclose(end, [short.state[-1, 0],
                                     (short.state[-1, 0] + short.state[-2, 0]) / 2], atol=1e-12)


def test_same_data_compares_array_by_array_with_nan_equal():
    a = (np.array([0.0, 1.0]), np.array([np.nan, 2.0]))
    assert plots.same_data(a, (np.array([0.0, 1.0]), np.array([np.nan, 2.0])))
    assert not plots.same_data(None, a)
    assert not plots.same_data(a, a[:1])
    assert not plots.same_data(a, (np.array([0.0, 1.0]), np.array([np.nan, 2.5])))
    assert not plots.same_data((np.zeros(2),), (np.zeros((1, 2)),))


def test_the_uplot_options_put_time_on_x_and_sync_the_cursor():
    chart = CHARTS[0]
    opt = plots.uplot_options(chart)
    assert opt["scales"] == {"x": {"time": False}}
    assert opt["axes"] == ({"label": "t (s)"}, {"label": chart.y_label})
    assert opt["cursor"] == {"sync": {"key": "orbitland-t"}}
    assert opt["series"][0] == {"label": "t (s)"}
    assert [s["label"] for s in opt["series"][1:]] == [tr.label for tr in chart.traces]
    assert all(s["width"] == 1.5 and "dash" not in s for s in opt["series"][1:])


def test_the_phase_portrait_is_the_trajectory_the_orbit_34_and_the_start(server, run1):
    p = run1.scenario.platform
    d = plots.phase_data(run1)
    idx = plots.decimation_indices(len(run1.t), plots.PHASE_POINTS)
    np.testing.assert_allclose(d["x"], run1.state[idx, 0], atol=5e-6)
    np.testing.assert_allclose(d["xdot"], run1.state[idx, 6], atol=5e-6)
    tt = np.linspace(0.0, p.period, 241)
    np.testing.assert_allclose(d["lam"], p.amplitude * np.sin(p.omega * tt + p.phase),
                               atol=1e-4)
    np.testing.assert_allclose(d["lamdot"], p.amplitude * p.omega
                               * np.cos(p.omega * tt + p.phase), atol=1e-4)
    np.testing.assert_array_equal(d["start"], run1.state[0, [0, 6]])
    assert d["plate"].shape == (2, 0)
    assert plots.still_note(d, "x") is None
    portrait = plots.PhasePortrait(server.gui, run1)
    fig = json.loads(h.plotly_json(server, portrait.handle))
    names = [tr["name"] for tr in fig["data"]]
    assert names == ["trajectory (x, ẋ)", "orbit (λ*, λ̇*)", "start"]
    np.testing.assert_allclose(h.plotly_array(fig["data"][0]["x"]), d["x"])
    np.testing.assert_allclose(h.plotly_array(fig["data"][1]["y"]), d["lamdot"])
    assert h.plotly_array(fig["data"][2]["x"]).tolist() == [d["start"][0]]
    assert fig["layout"]["xaxis"]["title"]["text"] == "x (m)"
    assert fig["layout"]["yaxis"]["title"]["text"] == "ẋ (m/s)"
    assert not fig["layout"].get("annotations")


def test_with_harmonics_the_portrait_adds_the_plates_own_curve_and_drops_it_after(
        server, runs):
    """A plate with harmonics: the orbit trace is the realized orbit (the design's), and a
    fourth, dashed trace is the plate's own (λ*, λ̇*) over a period, written here from its
    Fourier rows; a sine run shown next has the paper's three traces again."""
    run = runs["harmonic"]
    p = run.scenario.platform
    portrait = plots.PhasePortrait(server.gui, run)
    fig = json.loads(h.plotly_json(server, portrait.handle))
    assert [tr["name"] for tr in fig["data"]] == [
        "trajectory (x, ẋ)", plots.REALIZED_TRACE, "start", plots.PLATE_TRACE]
    tt = np.linspace(0.0, p.period, 241)
    w = p.omega
    lam = p.amplitude * np.sin(w * tt + p.phase)
    lamd = p.amplitude * w * np.cos(w * tt + p.phase)
    for k, a, ph in p.harmonics:
        lam = lam + a * np.sin(k * w * tt + ph)
        lamd = lamd + a * k * w * np.cos(k * w * tt + ph)
    plate = fig["data"][3]
    np.testing.assert_allclose(h.plotly_array(plate["x"]), lam, atol=1e-5)
    np.testing.assert_allclose(h.plotly_array(plate["y"]), lamd, atol=1e-5)
    assert plate["line"]["dash"] == "dash" and plate["mode"] == "lines"
    orbit = run.design.orbit(tt)
    np.testing.assert_allclose(h.plotly_array(fig["data"][1]["x"]), orbit[0], atol=1e-5)
    assert np.abs(h.plotly_array(fig["data"][1]["x"]) - lam).max() > 1e-3   # not the plate
    portrait.show(runs["run1"])
    fig = json.loads(h.plotly_json(server, portrait.handle))
    assert [tr["name"] for tr in fig["data"]] == [
        "trajectory (x, ẋ)", "orbit (λ*, λ̇*)", "start"]
    portrait.show(run)                    # and back: the plate's trace once, not twice
    fig = json.loads(h.plotly_json(server, portrait.handle))
    assert [tr["name"] for tr in fig["data"]][3:] == [plots.PLATE_TRACE]


def test_a_still_lateral_portrait_says_where_it_stays(server, run1):
    d = plots.phase_data(run1, axis="y")
    assert np.ptp(d["x"]) == 0.0 and np.ptp(d["lam"]) == 0.0
    note = plots.still_note(d, "y")
    assert note == ("(y, ẏ) stays at its start (0, 0): nothing moves on this axis in "
                    "this setting")
    portrait = plots.PhasePortrait(server.gui, run1, axis="y")
    fig = json.loads(h.plotly_json(server, portrait.handle))
    assert [a["text"] for a in fig["layout"]["annotations"]] == [note]
    assert fig["data"][1]["name"] == "orbit (λ_y*, λ̇_y*)"
    # a span just over STILL_SPAN in one direction is not still
    moved = {**d, "xdot": d["xdot"] + np.linspace(0, 2e-9, d["xdot"].size)}
    assert plots.still_note(moved, "y") is None
    moved = {**d, "x": d["x"] + np.linspace(0, 2e-9, d["x"].size)}
    assert plots.still_note(moved, "y") is None


# --- scene ---------------------------------------------------------------------------------

def _pose(server, name):
    return h.scene_pose(server, name)


def test_the_scene_shows_the_run_and_playback_moves_the_vehicle_and_the_plate(server, run1,
                                                                            pinned):
    view = scene.SceneView(server)
    assert view.framing_for(1.0) is None
    track = view.show(run1)
    assert {"/quadrotor", "/platform", "/track", "/ground", "/trail", "/orbit"} <= \
        set(view.handles)
    assert len(track) == len(run1.t) and track.end == run1.t[-1]
    for i in (0, 12345, len(run1.t) - 1):
        view.set_pose(track, i)
        pos = np.asarray(view.handles["/quadrotor"].position, dtype=float)
        np.testing.assert_allclose(pos, F * run1.state[i, :3], atol=1e-6)
        plate = np.asarray(view.handles["/platform"].position, dtype=float)
        assert plate[0] == pytest.approx(run1.platform_x[i], abs=1e-6)
        f = scene_model.run_frames(run1, slice(i, i + 1))
        np.testing.assert_allclose(view.handles["/quadrotor"].wxyz, f.quadrotor_wxyz[0],
                                   atol=1e-6)
        np.testing.assert_allclose(view.handles["/platform"].wxyz, f.platform_wxyz[0],
                                   atol=1e-6)
    fr = view.framing
    assert fr == scene_model.fit_camera(scene_model.extent_points(
        scene_model.outline_frames(run1)), aspect=scene.DEFAULT_ASPECT, fov=scene.VIEWER_FOV)
    # a second run: the meshes stay (moved, not re-sent), the trail's points are replaced
    quad, trail = view.handles["/quadrotor"], view.handles["/trail"]
    view.show(pinned)
    assert view.handles["/quadrotor"] is quad and view.handles["/trail"] is trail
    pts = np.asarray(trail.points, dtype=float)
    want = scene_model.outline_frames(pinned, scene.TRAIL_MAX_POINTS).quadrotor_positions
    np.testing.assert_allclose(pts[0, 0], want[0], atol=1e-6)
    np.testing.assert_allclose(pts[-1, 1], want[-1], atol=1e-6)
    assert pts.shape == (len(want) - 1, 2, 3)


def test_the_ghost_follows_the_pinned_runs_pose_at_the_shared_time(server, run1, short):
    view = scene.SceneView(server)
    track = view.show(run1)
    assert view.ghost_track is None
    gtrack = view.show_ghost(short)
    assert view.ghost_track is gtrack
    for i in (2500, 8000, 30000):        # the last after the ghost's end: its last pose
        view.set_pose(track, i)
        j = min(i, len(short.t) - 1)
        ghost = view.handles["/ghost/quadrotor"]
        np.testing.assert_allclose(np.asarray(ghost.position, dtype=float),
                                   F * short.state[j, :3], atol=1e-6)
        f = scene_model.run_frames(short, slice(j, j + 1))
        np.testing.assert_allclose(ghost.wxyz, f.quadrotor_wxyz[0], atol=1e-6)
    trail = np.asarray(view.handles["/ghost/trail"].points, dtype=float)
    np.testing.assert_allclose(trail[0, 0], F * short.state[0, :3], atol=1e-5)
    view.clear_ghost()
    assert view.ghost_track is None
    assert not set(scene.GHOST_NODES) & set(view.handles)
    view.set_pose(track, 10)             # no ghost: nothing to move, no error
    np.testing.assert_allclose(np.asarray(view.handles["/quadrotor"].position, dtype=float),
                               F * run1.state[10, :3], atol=1e-6)


def test_the_scene_is_lit_without_an_environment_map(server):
    """scene.py's Look: no HDR environment map (the canvas is opaque at once in software
    WebGL), viser's directional lights with shadows, and a hemisphere light, sky white and
    ground grey, somewhat brighter than the default 1."""
    scene.SceneView(server)
    env = h.messages_named(server, "EnvironmentMapMessage")[-1]
    assert env.hdri_data is None
    lights = h.messages_named(server, "EnableLightsMessage")[-1]
    assert lights.enabled is True and lights.cast_shadow is True
    sky = h.scene_node_message(server, "/lights/sky")
    assert type(sky).__name__ == "HemisphereLightMessage"
    assert tuple(sky.props.sky_color) == (255, 255, 255)
    ground = np.asarray(sky.props.ground_color)
    assert np.ptp(ground) <= 16 and ground.min() >= 64 and ground.max() <= 192     # grey
    assert 1.0 < sky.props.intensity < 2.0


def test_the_ghost_is_see_through_casts_no_shadow_and_its_trail_is_drawn_in_pixels(
        server, run1, short):
    """The ghost's quadrotor is the tinted, translucent GLB and neither casts nor receives
    a shadow (a see-through vehicle with a solid shadow reads as a second vehicle); its
    trail is the ghost's colour, in screen pixels like the run's own (LINE_STYLES), through
    the pinned run's outline positions. Pinning again replaces the trail, not the mesh."""
    view = scene.SceneView(server)
    view.show(run1)
    view.show_ghost(short)
    quad = h.scene_node_message(server, "/ghost/quadrotor")
    assert bytes(quad.props.glb_data) == scene.ghost_glb()
    assert quad.props.cast_shadow is False and quad.props.receive_shadow is False
    own = h.scene_node_message(server, "/quadrotor")
    assert own.props.cast_shadow is True and bytes(own.props.glb_data) != scene.ghost_glb()
    trail = h.scene_node_message(server, "/ghost/trail")
    np.testing.assert_array_equal(np.asarray(trail.props.colors).reshape(-1, 3)[0],
                                  scene.GHOST_TRAIL_RGB)
    assert trail.props.thickness == scene.GHOST_TRAIL_PX
    assert trail.props.thickness_units == "screen"
    want = scene_model.outline_frames(short, scene.TRAIL_MAX_POINTS).quadrotor_positions
    pts = np.asarray(trail.props.points, dtype=float)
    assert pts.shape == (len(want) - 1, 2, 3)
    np.testing.assert_allclose(pts[-1, 1], want[-1], atol=1e-6)
    ghost = view.handles["/ghost/quadrotor"]
    view.show_ghost(run1)
    assert view.handles["/ghost/quadrotor"] is ghost
    assert view.ghost_track is not None and view.ghost_track.end == run1.t[-1]
    view.clear_ghost()
    assert not set(scene.GHOST_NODES) & h.scene_node_names(server)
    view.clear_ghost()                   # nothing pinned: nothing to remove, no error
    assert view.ghost_track is None


def test_a_new_result_redraws_only_the_nodes_whose_drawing_changed(server, run1, monkeypatch):
    """scene.py: a node is sent again only when what it draws changed (its signature); a
    static mesh that only moved is moved in place, a polyline whose points alone changed
    gets them replaced, a grid that moved is drawn again where it now is. After a new
    result the vehicle and the plate stand at the run's first sample."""
    real = scene_model.run_nodes
    specs: dict[str, scene_model.NodeSpec] = {}

    def nodes(run, frames, n):
        made = {sp.name: sp for sp in real(run, frames, n)}
        return tuple(specs.get(name, sp) for name, sp in made.items())

    monkeypatch.setattr(scene.scene_model, "run_nodes", nodes)
    view = scene.SceneView(server)
    view.show(run1)
    first = dict(view.handles)
    base = {sp.name: sp for sp in real(run1, scene_model.outline_frames(run1),
                                       scene.TRAIL_MAX_POINTS)}
    f0 = scene_model.run_frames(run1, slice(0, 1))
    view.set_pose(scene.PoseTrack(run1), 500)
    view.show(run1)                                    # the same run: nothing sent again
    assert all(view.handles[k] is first[k] for k in first)
    np.testing.assert_allclose(view.handles["/quadrotor"].position,
                               f0.quadrotor_positions[0], atol=1e-6)
    np.testing.assert_allclose(view.handles["/quadrotor"].wxyz, f0.quadrotor_wxyz[0],
                               atol=1e-9)
    np.testing.assert_allclose(view.handles["/platform"].position,
                               f0.platform_positions[0], atol=1e-6)
    # the track moved and turned, the orbit line got new points of the same shape, the
    # ground moved by a cell
    track, orbit, ground = base["/track"], base["/orbit"], base["/ground"]
    specs["/track"] = dataclasses.replace(track, position=(0.3, 0.0, 0.0),
                                          wxyz=(0.0, 0.0, 0.0, 1.0))
    lift = np.array([0.0, 0.0, 0.1])
    specs["/orbit"] = dataclasses.replace(orbit, points=orbit.points + lift)
    specs["/ground"] = dataclasses.replace(ground, position=(
        ground.position[0] + 0.25, ground.position[1], 0.0))
    view.show(run1)
    assert view.handles["/track"] is first["/track"]
    np.testing.assert_allclose(view.handles["/track"].position, (0.3, 0.0, 0.0))
    np.testing.assert_allclose(view.handles["/track"].wxyz, (0.0, 0.0, 0.0, 1.0))
    assert view.handles["/orbit"] is first["/orbit"]
    np.testing.assert_allclose(np.asarray(view.handles["/orbit"].points)[0, 0],
                               orbit.points[0] + lift, atol=1e-6)
    assert view.handles["/ground"] is not first["/ground"]
    np.testing.assert_allclose(view.handles["/ground"].position, specs["/ground"].position)
    assert h.scene_pose(server, "/ground")[0][0] == pytest.approx(
        ground.position[0] + 0.25)
    # another colour or another mesh: sent again; the vehicle, unchanged, is not
    moved = dict(view.handles)
    specs["/orbit"] = dataclasses.replace(specs["/orbit"], color=(1, 2, 3))
    specs["/track"] = dataclasses.replace(specs["/track"], params={"length": 3.0})
    view.show(run1)
    assert view.handles["/orbit"] is not moved["/orbit"]
    assert view.handles["/track"] is not moved["/track"]
    assert view.handles["/quadrotor"] is first["/quadrotor"]
    assert view.handles["/platform"] is first["/platform"]


def test_each_node_is_drawn_as_its_spec_says(server, run1):
    """The ground grid's size, cells and 1 m sections in the xy plane where the spec puts
    it; the track where it is; the trail and the orbit in LINE_STYLES' colour and pixel
    width, in screen units (visible at any zoom)."""
    view = scene.SceneView(server)
    assert view.framing is None and view.client_framings == {}
    view.show(run1)
    specs = {sp.name: sp for sp in map(scene._as_drawn, scene_model.run_nodes(
        run1, scene_model.outline_frames(run1), scene.TRAIL_MAX_POINTS))}
    grid, ground = h.scene_node_message(server, "/ground").props, specs["/ground"]
    assert (grid.width, grid.height, grid.cell_size) == tuple(
        ground.params[k] for k in ("width", "height", "cell_size"))
    assert grid.section_size == 1.0 and grid.plane == "xy"
    np.testing.assert_allclose(h.scene_pose(server, "/ground")[0], ground.position)
    np.testing.assert_allclose(h.scene_pose(server, "/track")[0], specs["/track"].position)
    for name, (rgb, px) in scene_model.LINE_STYLES.items():
        line = h.scene_node_message(server, name).props
        np.testing.assert_array_equal(np.asarray(line.colors).reshape(-1, 3)[0], rgb)
        assert line.thickness == px and line.thickness_units == "screen", name
        pts = np.asarray(line.points, dtype=float)
        np.testing.assert_allclose(pts[0, 0], specs[name].points[0], atol=1e-6)


class _Clients:
    """A viser server as SceneView sees it, with browsers whose cameras the test reads."""

    def __init__(self, srv, n: int):
        self.scene, self.atomic = srv.scene, srv.atomic
        self.clients = {i: SimpleNamespace(
            client_id=i, atomic=contextlib.nullcontext, camera=SimpleNamespace(
                look_at=np.array([0.0, 0.0, 1.0]), position=np.array([1.0, -3.0, 2.0]),
                up_direction=(0.0, 1.0, 0.0))) for i in range(n)}

    def get_clients(self):
        return self.clients


def test_with_follow_on_every_camera_moves_with_the_deck_and_framing_points_them(server,
                                                                                 run1):
    """follow_deck: each client's camera (look-at and position) moves by the deck's
    displacement between two poses shown, from the first pose after it is turned on; off,
    nothing moves. frame_camera points a camera at the whole landing (the framing for
    its aspect, or DEFAULT_ASPECT) and says which; before a run there is none."""
    srv = _Clients(server, 2)
    view = scene.SceneView(srv)
    cam = srv.clients[1].camera
    assert view.frame_camera(srv.clients[1]) is None and cam.up_direction == (0.0, 1.0, 0.0)
    track = view.show(run1)
    look0, pos0 = cam.look_at.copy(), cam.position.copy()
    view.set_pose(track, 1000)                 # follow off: the cameras stay
    np.testing.assert_array_equal(cam.look_at, look0)
    view.follow_deck(True)
    view.set_pose(track, 1000)                 # the first pose seen: nothing to follow yet
    np.testing.assert_array_equal(cam.look_at, look0)
    view.set_pose(track, 3000)
    shift = F * np.array([run1.platform_x[3000] - run1.platform_x[1000], 0.0, 0.0])
    for client in srv.clients.values():
        np.testing.assert_allclose(client.camera.look_at, look0 + shift, atol=1e-6)
        np.testing.assert_allclose(client.camera.position, pos0 + shift, atol=1e-6)
    assert abs(shift[0]) > 0.1
    view.set_pose(track, 3000)                 # the deck did not move: neither do they
    np.testing.assert_allclose(cam.look_at, look0 + shift, atol=1e-6)
    view.follow_deck(False)
    view.set_pose(track, 1000)
    np.testing.assert_allclose(cam.look_at, look0 + shift, atol=1e-6)
    # by default centred on the canvas, at the assumed aspect until a client reports its own
    assert view.frame_camera(srv.clients[0]) == view.framing_for(scene.DEFAULT_ASPECT) != \
        view.framing_for(scene.DEFAULT_ASPECT, offset=0.3)
    for aspect, want in ((None, scene.DEFAULT_ASPECT), (1.6, 1.6)):
        got = view.frame_camera(cam_client := srv.clients[0], aspect, offset=0.3)
        assert got == view.framing_for(want, offset=0.3) != view.framing_for(1.0)
        c = cam_client.camera
        assert (tuple(c.position), tuple(c.look_at), tuple(c.up_direction)) == (
            tuple(got.position), tuple(got.look_at), tuple(got.up))


def test_pose_track_clamps_and_takes_the_sample_at_or_before():
    t = np.array([0.0, 0.5, 1.0, 1.5])
    track = scene.PoseTrack(SimpleNamespace(t=t, scenario=SimpleNamespace(
        task=SimpleNamespace(landing_altitude=0.75))))
    assert [track.index_at(x) for x in (-1.0, 0.0, 0.49, 0.5, 1.2, 1.5, 9.0)] == \
        [0, 0, 0, 1, 2, 3, 3]
    assert track.plate_altitude == 0.75 and len(track) == 4 and track.end == 1.5


def test_the_track_is_drawn_in_whole_five_centimetre_steps():
    spec = scene_model.NodeSpec("/track", "mesh", asset="track", params={"length": 1.2301})
    assert scene._as_drawn(spec).params["length"] == pytest.approx(1.25)
    spec = scene_model.NodeSpec("/track", "mesh", asset="track", params={"length": 1.25})
    assert scene._as_drawn(spec).params["length"] == pytest.approx(1.25)
    other = scene_model.NodeSpec("/quadrotor", "mesh", asset="quadrotor")
    assert scene._as_drawn(other) is other
    seg = scene._segments(np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0]]))
    assert seg.shape == (2, 2, 3) and seg.dtype == np.float32
    np.testing.assert_array_equal(seg[1], [[1, 0, 0], [1, 2, 0]])


# --- share panel ---------------------------------------------------------------------------

def test_upload_names_are_plain_file_names_and_are_shown_markdown_safe():
    assert share_panel.check_upload_name("case (2).json") == "case (2).json"
    for bad in ("a/b.json", "a\\b.json", "..json", "a\x00.json", "a\x7f", 3,
                "x" * (share_panel.MAX_NAME_CHARS + 1)):
        with pytest.raises(ov.ScenarioError, match="file name"):
            share_panel.check_upload_name(bad)
    assert share_panel.check_upload_name("x" * share_panel.MAX_NAME_CHARS)
    assert share_panel.shown_name("my *case*.json") == "my _case_.json"
    assert share_panel.shown_name("") == "file"
    assert share_panel.shown_name("a" * 90) == "a" * 80


def test_sizes_are_in_bytes_kilobytes_and_megabytes():
    assert [share_panel._size(n) for n in (0, 1023, 1024, 1024 * 1024 - 1, 1024 * 1024,
                                           int(2.5 * 1024 * 1024))] == \
        ["0 B", "1023 B", "1 kB", "1024 kB", "1.0 MB", "2.5 MB"]
    # megabytes of 1024 × 1024 bytes: 1.1501 MiB shows as 1.2 MB
    assert share_panel._size(int(1.1501 * 1024 * 1024)) == "1.2 MB"


def test_the_compare_text_is_the_pinned_verdict_its_code_and_the_diff(run1, pinned):
    from orbitland_viz.compare import markdown_table, metric_diff

    assert share_panel.compare_text(None, run1) == share_panel.NO_PIN
    head = (f"**A (pinned):** {pinned.metrics.verdict}  \n"
            f"<small>code `{share.encode(pinned.scenario)}`</small>\n\n")
    assert share_panel.compare_text(pinned, None) == head + "*No current run yet.*"
    assert share_panel.compare_text(pinned, run1) == head + markdown_table(
        metric_diff(pinned, run1), labels=("A (pinned)", "B (current)"))


class _Client:
    def __init__(self):
        self.sent, self.notes = [], []

    def send_file_download(self, name, content, **_kw):
        self.sent.append((name, bytes(content)))

    def add_notification(self, title, body, **_kw):
        self.notes.append((title, body))


def _panel(server, run):
    calls = SimpleNamespace(applied=[], refused=[], pins=[])
    panel = share_panel.SharePanel(
        server.gui, server, get_run=lambda: run, get_scenario=lambda: run.scenario,
        apply=lambda s, why: calls.applied.append((s, why)),
        refuse=calls.refused.append, pin=lambda: calls.pins.append("pin"),
        unpin=lambda: calls.pins.append("unpin"))
    return panel, calls


def test_the_share_panel_sends_loads_and_refuses(server, run1, pinned):
    panel, calls = _panel(server, run1)
    try:
        assert panel.code == share.encode(run1.scenario)
        client = _Client()
        data = panel.download_config(client)
        assert ov.Scenario.from_json(data.decode()) == run1.scenario
        assert client.sent == [(share_panel.CONFIG_NAME, data)]
        assert 1024 <= len(data) < 1024 * 1024     # every field: a few kB
        assert panel.note.content == \
            f"Sent `{share_panel.CONFIG_NAME}` ({len(data) / 1024:.0f} kB)."
        assert panel.note.visible
        summary = json.loads(panel.download_summary(client))
        assert summary == json.loads(json.dumps(run1.summary(), default=str))
        assert panel.download_config(None) == data
        assert panel.note.content == f"No browser to send `{share_panel.CONFIG_NAME}` to."
        # an upload: applied with its reason; a refused one names the file and keeps nothing
        up = SimpleNamespace(name="p.json", content=share_panel.config_json_bytes(
            pinned.scenario))
        assert panel.load_upload(up)
        assert calls.applied == [(pinned.scenario, "upload")]
        assert panel.note.content == "Loaded `p.json`."
        bad = SimpleNamespace(name="b*d.json", content=b'{"task": {"duration": -1}}')
        assert not panel.load_upload(bad, client)
        assert len(calls.applied) == 1 and len(calls.refused) == 1
        assert calls.refused[0].startswith("configuration file `b_d.json`: ")
        assert "task.duration" in calls.refused[0]
        assert calls.refused[0].endswith("Nothing was loaded; the last good result stays "
                                         "on screen.")
        assert panel.note.content == f"**Not loaded:** {calls.refused[0]}"
        assert client.notes and client.notes[0][0] == "Not loaded"
        big = SimpleNamespace(name="big.json", content=b" " * (share_panel.MAX_UPLOAD_BYTES
                                                              + 1))
        assert not panel.load_upload(big)
        assert f"at most {share_panel.MAX_UPLOAD_BYTES} bytes" in calls.refused[-1]
        assert not panel.load_upload(SimpleNamespace(name="s.json", content="text"))
        assert "must be a file" in calls.refused[-1]
        # a code: applied; a bad one refused
        assert panel.apply_code(share.encode(pinned.scenario))
        assert calls.applied[-1] == (pinned.scenario, "code")
        assert panel.note.content == "Applied the configuration code."
        assert not panel.apply_code("ol1.nonsense")
        assert calls.refused[-1].startswith("configuration code: ")
        # the code field follows accepted changes and puts an edit back
        update = panel.show_code(pinned.scenario)
        assert panel.code == share.encode(pinned.scenario)
        update()
        assert panel.code_text.value == panel.code
        panel._code_edited(SimpleNamespace(target=SimpleNamespace(value="edited")))
        assert panel.code_text.value == panel.code
        # compare: the unpin button only with a pinned run
        panel.show_compare(pinned, run1)
        assert panel.compare.content == share_panel.compare_text(pinned, run1)
        assert not panel.unpin_button.disabled
        panel.show_compare(None, run1)
        assert panel.unpin_button.disabled and panel.compare.content == share_panel.NO_PIN
    finally:
        panel.stop()


def test_without_a_run_the_downloads_say_so(server, run1):
    panel, _ = _panel(server, run1)
    panel._get_run = lambda: None
    try:
        assert panel.download_summary(_Client()) is None
        assert panel.download_csv(_Client()) is None
        assert panel.download_replay(_Client()) is None
        assert panel.note.content == "There is no result to download yet."
    finally:
        panel.stop()


def test_the_csv_is_built_off_the_callback_and_sent(server, short):
    panel, _ = _panel(server, short)
    try:
        client = _Client()
        fut = panel.download_csv(client)
        data = fut.result(timeout=30)
        assert data == short.csv_text().encode("utf-8")
        assert client.sent == [(share_panel.CSV_NAME, data)]
        assert not panel.progress.visible
        assert len(data) >= 1024 * 1024     # 10 001 rows: over a MB, shown in MB
        assert panel.note.content == (f"Sent `{share_panel.CSV_NAME}` "
                                      f"({len(data) / (1024 * 1024):.1f} MB).")
    finally:
        panel.stop()


def test_a_refused_file_name_or_upload_names_its_field_its_value_and_why(server, run1):
    long = "x" * (share_panel.MAX_NAME_CHARS + 1)
    for bad, why in ((long, f"must be text of at most {share_panel.MAX_NAME_CHARS} "
                            "characters"),
                     ("a/b.json", "must be a plain file name, without path separators, '..' "
                                  "or control characters")):
        with pytest.raises(ov.ScenarioError) as err:
            share_panel.check_upload_name(bad)
        assert (err.value.path, err.value.value, err.value.allowed) == ("file name", bad, why)
    panel, calls = _panel(server, run1)
    try:
        # an upload without a name or content: the empty name passes, the empty file is
        # refused as JSON (not as a missing name or a non-file)
        assert not panel.load_upload(SimpleNamespace())
        assert calls.refused[-1].startswith("configuration file `file`: scenario")
        assert "file name" not in calls.refused[-1] and "must be a file" not in \
            calls.refused[-1]
        assert not panel.load_upload(SimpleNamespace(name="s.json", content="text"))
        assert "scenario = 'str': must be a file" in calls.refused[-1]
        big = b" " * (share_panel.MAX_UPLOAD_BYTES + 1)
        assert not panel.load_upload(SimpleNamespace(name="b.json", content=big))
        assert (f"scenario = '<{len(big)} bytes>': JSON must be at most "
                f"{share_panel.MAX_UPLOAD_BYTES} bytes") in calls.refused[-1]
        edge = b" " * share_panel.MAX_UPLOAD_BYTES          # at the cap: read, then refused
        assert not panel.load_upload(SimpleNamespace(name="e.json", content=edge))
        assert "bytes>" not in calls.refused[-1]
    finally:
        panel.stop()


def _refusals(calls, n: int) -> list[str]:
    """The panel's refusals once there are ``n`` of them (they come from a thread)."""
    import time

    deadline = time.monotonic() + 10.0
    while len(calls.refused) < n and time.monotonic() < deadline:
        time.sleep(0.01)
    return calls.refused


def test_an_upload_over_the_cap_is_dropped_when_it_announces_or_outgrows_it(server, run1):
    """share_panel.cap_uploads: a transfer announcing more than MAX_UPLOAD_BYTES, or more
    parts than that size needs, is forgotten at once; one whose parts outgrow the cap is
    forgotten then; each is refused with its announced size, the last good result kept.
    At the cap, within it, and another button's upload are left to viser."""
    panel, calls = _panel(server, run1)
    button, cap = panel.upload_button, share_panel.MAX_UPLOAD_BYTES
    names = []
    try:
        def start(name, size, parts=1):
            names.append(name)
            return h.simulate_upload_start(server, button, transfer=name, size=size,
                                           parts=parts)

        assert not start("over", cap + 1)
        assert f"'<{cap + 1} bytes>': JSON must be at most {cap} bytes" in \
            _refusals(calls, 1)[0]
        assert _refusals(calls, 1)[0].startswith("configuration file: scenario")
        assert start("edge", cap, parts=cap // 1024 + 2)
        assert not start("parts", 100, parts=cap // 1024 + 3)
        assert "'<100 bytes>'" in _refusals(calls, 2)[1]
        # announced small, sent large (viser itself checks only once every part is in)
        assert start("liar", 100, parts=3)
        assert h.simulate_upload_part(server, button, transfer="liar", index=0,
                                      content=b" " * cap)        # at the cap: kept
        assert not h.simulate_upload_part(server, button, transfer="liar", index=1,
                                          content=b" ")            # past it: dropped
        assert "'<100 bytes>'" in _refusals(calls, 3)[2]
        assert start("fine", 1000, parts=2)
        assert h.simulate_upload_part(server, button, transfer="fine", index=0,
                                      content=b" " * 500)
        other = server.gui.add_upload_button("another")
        names.append("elsewhere")
        assert h.simulate_upload_start(server, other, transfer="elsewhere", size=cap + 2,
                                       parts=2)
        assert h.simulate_upload_part(server, other, transfer="elsewhere", index=0,
                                      content=b" " * (cap + 1))
        assert len(_refusals(calls, 3)) == 3 and calls.applied == []
        other.remove()
    finally:
        for name in names:
            h.drop_upload(server, name)
        panel.stop()


def test_a_refused_upload_is_told_to_its_browser_in_red_for_a_while(server, run1):
    panel, calls = _panel(server, run1)
    seen = []

    class Client:
        def add_notification(self, title, body, **kw):
            seen.append((title, body, kw))

    try:
        assert not panel.load_upload(SimpleNamespace(name="x.json", content=b"{"), Client())
        ((title, body, kw),) = seen
        assert title == "Not loaded" and body.startswith("configuration file `x.json`: ")
        assert kw["color"] == "red"
        assert 5.0 <= kw["auto_close_seconds"] <= 30.0     # read, then out of the way
        assert calls.refused[-1] == f"{body}. Nothing was loaded; the last good result " \
                                    "stays on screen."
    finally:
        panel.stop()


def test_the_share_folder_shows_each_control_with_its_label_icon_and_hint(server, run1):
    """What a user sees of the Share folder before doing anything: every button with its
    label, an icon and a hint; the upload takes JSON only and says its cap in KiB; the
    progress bar and the note hidden, the code folder closed and the compare one open; the
    code field holds the scenario's code with its hint, the paste field is empty; Unpin is
    disabled until something is pinned."""
    panel, _ = _panel(server, run1)
    try:
        buttons = ((panel.replay_button, "Download HTML replay"),
                   (panel.csv_button, "Download trajectories (CSV)"),
                   (panel.summary_button, "Download run summary (JSON)"),
                   (panel.config_button, "Download configuration (JSON)"),
                   (panel.upload_button, "Load configuration (JSON)"),
                   (panel.apply_button, "Apply code"), (panel.pin_button, "Pin current run"),
                   (panel.unpin_button, "Unpin"))
        for handle, label in buttons:
            assert h.gui_prop(server, handle, "label") == label
            assert h.gui_prop(server, handle, "_icon_html"), label
            assert len(h.gui_prop(server, handle, "hint") or "") > 10, label
        assert h.gui_prop(server, panel.upload_button, "mime_type") == "application/json,.json"
        assert f"at most {share_panel.MAX_UPLOAD_BYTES // 1024} KiB." in h.gui_prop(
            server, panel.upload_button, "hint")
        assert h.gui_prop(server, panel.unpin_button, "disabled") is True
        assert h.gui_prop(server, panel.pin_button, "disabled") is False
        assert h.gui_prop(server, panel.progress, "visible") is False
        assert h.gui_prop(server, panel.progress, "animated") is True
        assert h.gui_prop(server, panel.note, "visible") is False
        assert h.gui_prop(server, panel.code_text, "value") == share.encode(run1.scenario)
        assert h.gui_prop(server, panel.code_text, "label") == "Code (copy)"
        assert h.gui_prop(server, panel.code_text, "hint") == share_panel.CODE_HINT
        assert h.gui_prop(server, panel.paste_text, "value") == ""
        assert h.gui_prop(server, panel.paste_text, "label") == "Paste a code"
        assert "?config=" in h.gui_prop(server, panel.paste_text, "hint")
        folders = {m.props.label: m.props.expand_by_default
                   for m in h.messages_named(server, "GuiFolderMessage")}
        assert folders["Configuration code"] is False
        assert folders["Compare with a pinned run"] is True
        assert panel.replay_fps == ov.replay.DEFAULT_FPS
    finally:
        panel.stop()


def test_exports_run_one_at_a_time_on_a_named_thread(server, run1):
    """Building a download runs off the callback thread, on one "dashboard-export" thread:
    a second export waits for the first (two HTML replays at once would need twice the
    memory); the progress bar shows while either is pending."""
    panel, _ = _panel(server, run1)
    gate, seen = threading.Event(), []

    def slow():
        seen.append(("slow", threading.current_thread().name))
        assert gate.wait(10.0)
        return b"x"

    def quick():
        seen.append(("quick", threading.current_thread().name))
        return b"y"

    try:
        first = panel._export(None, share_panel.CSV_NAME, slow, "busy 1")
        second = panel._export(None, share_panel.SUMMARY_NAME, quick, "busy 2")
        assert not second.done() and panel.progress.visible
        assert [w for w, _ in seen] == ["slow"]
        gate.set()
        assert first.result(10.0) == b"x" and second.result(10.0) == b"y"
        assert [w for w, _ in seen] == ["slow", "quick"]
        assert all(name.startswith("dashboard-export") for _, name in seen)
        assert not panel.progress.visible
        assert not panel._replay_pending
    finally:
        gate.set()
        panel.stop()


def test_downloads_are_saved_at_once_and_a_failed_send_says_so(server, run1, short):
    """Each download is sent for the browser to save at once, under its fixed name, and
    the note says what was sent; a browser that has gone away is a note, not an error;
    the HTML replay is built once at a time; an oversized upload's browser is told."""
    panel, calls = _panel(server, short)
    sent = []

    class Client:
        def send_file_download(self, name, content, **kw):
            sent.append((name, bytes(content), kw))

        def add_notification(self, title, body, **kw):
            sent.append((title, body, kw))

    class Gone:
        def send_file_download(self, *a, **k):
            raise ConnectionError("the page went away")

    try:
        data = panel.download_summary(Client())
        assert sent[-1] == (share_panel.SUMMARY_NAME, data, {"save_immediately": True})
        assert panel.note.content.startswith(f"Sent `{share_panel.SUMMARY_NAME}` (")
        assert panel.download_summary(Gone()) == data
        assert panel.note.content == (f"Sending `{share_panel.SUMMARY_NAME}` failed; is the "
                                      "page still open?")
        assert share_panel.send_download(Gone(), share_panel.CSV_NAME, b"x") is False
        panel.replay_fps = 2.0
        first = panel.download_replay(Client())
        assert panel.download_replay(Client()) is None      # one at a time
        assert panel.note.content == "The HTML replay is already being prepared…"
        html = first.result(timeout=60)
        assert sent[-1][0] == share_panel.REPLAY_NAME and sent[-1][1] == html
        assert html.startswith(b"<!DOCTYPE html>") or b"<html" in html[:2000]
        assert not panel._replay_pending and not panel.progress.visible
        assert panel.download_replay(Client()).result(timeout=60) is not None   # again
        panel._upload_too_large(70000, Client())
        assert sent[-1][0] == "Not loaded" and "'<70000 bytes>'" in sent[-1][1]
        assert "'<70000 bytes>'" in calls.refused[-1]
        # a bad code's refusal carries share.decode's own reason
        with pytest.raises(ov.ScenarioError) as why:
            share.decode("ol1.nonsense")
        assert not panel.apply_code("ol1.nonsense")
        assert calls.refused[-1].startswith(f"configuration code: {why.value}. Nothing")
    finally:
        panel.stop()


def test_each_control_calls_its_action_for_the_browser_that_clicked(server, run1):
    """The buttons' wiring: each download for the clicking browser, the upload with its
    file and browser, Apply with the pasted text, Pin and Unpin; the code field puts an
    edit back. Called as viser calls them, with an event naming the client."""
    panel, calls = _panel(server, run1)
    got = []
    for name in ("download_replay", "download_csv", "download_summary", "download_config"):
        setattr(panel, name, lambda client, name=name: got.append((name, client)))
    panel.load_upload = lambda up, client: got.append(("load_upload", up, client))
    panel.apply_code = lambda text: got.append(("apply_code", text))
    client, upload = object(), SimpleNamespace(name="u.json", content=b"{}")

    def click(handle, value=None):
        (cb,) = handle._impl.update_cb
        cb(SimpleNamespace(client=client, target=SimpleNamespace(value=value)))

    try:
        for handle in (panel.replay_button, panel.csv_button, panel.summary_button,
                       panel.config_button):
            click(handle)
        click(panel.upload_button, upload)
        panel.paste_text.value = "ol1.abc"
        click(panel.apply_button)
        click(panel.pin_button)
        click(panel.unpin_button)
        assert got == [("download_replay", client), ("download_csv", client),
                       ("download_summary", client), ("download_config", client),
                       ("load_upload", upload, client), ("apply_code", "ol1.abc")]
        assert calls.pins == ["pin", "unpin"]
    finally:
        panel.stop()


def test_stop_returns_at_once_and_drops_the_exports_not_started(server, run1):
    panel, _ = _panel(server, run1)
    gate = threading.Event()
    running = panel._export(None, share_panel.CSV_NAME, lambda: gate.wait(10.0) and b"x",
                            "busy")
    queued = panel._export(None, share_panel.SUMMARY_NAME, lambda: b"y", "busy")
    t0 = time.monotonic()
    panel.stop()
    assert time.monotonic() - t0 < 1.0          # not waiting for the running one
    assert queued.cancelled() and not running.cancelled()
    gate.set()
    assert running.result(10.0) == b"x"


def test_a_ghost_one_sample_shorter_than_the_run_is_interpolated_not_indexed(runs):
    """The same-time-base shortcut needs the ghost to hold the run's last index: one sample
    shorter, it is interpolated (and a gap after its end)."""
    run, ghost = runs["longer"], runs["short"]
    assert len(run.t) == len(ghost.t) + 1
    idx = plots.decimation_indices(len(run.t))
    x_chart = next(c for c in CHARTS if c.key == "x")
    vx = plots.ghost_data(ghost, x_chart, run.t[idx], idx)[0]
    assert np.isnan(vx[-1])
    np.testing.assert_allclose(vx[:-1], ghost.state[idx[:-1], 0], atol=1e-12)


def test_the_lateral_portrait_is_the_plates_lateral_orbit():
    """axis "y": (y, ẏ) and λ_y*(t) = A_y sin(ωt + ϑ_y), λ̇_y* = A_y ω cos(ωt + ϑ_y) over a
    period; every number to 5 decimals (10 µm), as sent."""
    p = ov.Platform(amplitude_y=0.2, phase_y=0.4)
    t = np.linspace(0.0, 3.0, 3001)
    state = np.zeros((t.size, 12))
    state[:, 1], state[:, 7] = 0.123456789 * np.sin(t), 0.987654321 * np.cos(t)
    run = SimpleNamespace(scenario=ov.Scenario(platform=p), t=t, state=state)
    d = plots.phase_data(run, axis="y")
    tt = np.linspace(0.0, p.period, 241)
    np.testing.assert_allclose(d["lam"], 0.2 * np.sin(p.omega * tt + 0.4), atol=5e-6)
    np.testing.assert_allclose(d["lamdot"], 0.2 * p.omega * np.cos(p.omega * tt + 0.4),
                               atol=5e-6)
    idx = plots.decimation_indices(t.size, plots.PHASE_POINTS)
    np.testing.assert_allclose(d["x"], state[idx, 1], atol=5e-6)
    for key in ("x", "xdot", "lam", "lamdot"):
        np.testing.assert_array_equal(d[key], np.round(d[key], 5))
        assert not np.array_equal(d[key], np.round(d[key], 4)), key
    np.testing.assert_array_equal(d["start"], state[0, [1, 7]])


def test_still_means_every_trace_and_the_start_within_a_nanometre():
    """still_note: the x-like values (trajectory, orbit, plate, start's x) and the ẋ-like
    ones each span at most STILL_SPAN; the note names the start."""
    z, half = np.zeros(4), np.full(4, 0.5)
    d = {"x": z, "xdot": half, "lam": z, "lamdot": half, "plate": np.zeros((2, 0)),
         "start": np.array([0.0, 0.5])}
    assert plots.still_note(d, "y") == ("(y, ẏ) stays at its start (0, 0.5): nothing moves "
                                        "on this axis in this setting")
    assert plots.still_note({**d, "start": np.array([0.25, 0.5]), "x": z + 0.25,
                             "lam": z + 0.25}, "x").startswith("(x, ẋ) stays at its start "
                                                               "(0.25, 0.5)")
    assert plots.still_note({**d, "plate": np.array([[0.0], [0.5]])}, "x") is not None
    assert plots.still_note({**d, "plate": np.array([[0.1], [0.5]])}, "x") is None
    assert plots.still_note({**d, "plate": np.array([[0.0], [0.6]])}, "x") is None
    assert plots.still_note({**d, "start": np.array([0.0, 0.7])}, "x") is None
    assert plots.still_note({**d, "start": np.array([0.3, 0.5])}, "x") is None


def test_the_portrait_sends_every_trace_whole_and_keeps_one_plate_trace(server, runs):
    run1, harmonic = runs["run1"], runs["harmonic"]
    portrait = plots.PhasePortrait(server.gui, run1)
    d = plots.phase_data(run1)
    fig = json.loads(h.plotly_json(server, portrait.handle))
    traj, orbit, start = fig["data"][:3]
    np.testing.assert_allclose(h.plotly_array(traj["y"]), d["xdot"])
    np.testing.assert_allclose(h.plotly_array(orbit["x"]), d["lam"])
    assert h.plotly_array(start["y"]).tolist() == [d["start"][1]]
    portrait.show(harmonic)
    portrait.show(harmonic)
    fig = json.loads(h.plotly_json(server, portrait.handle))
    assert [tr["name"] for tr in fig["data"]].count(plots.PLATE_TRACE) == 1


def test_every_chart_keeps_its_title_and_the_lateral_one_names_the_plate(server, run1,
                                                                        pinned):
    from orbitland_viz.charts import lateral_title

    ts = plots.TimeSeries(server.gui, run1, server)
    ts.set_ghost(pinned)
    for chart in CHARTS:
        title = h.gui_prop(server, ts.handles[chart.key], "title")
        if chart.key == "y2":
            assert title == f"{tilt_name(run1)} error y2 ({chart.y_label})"
        elif chart.key == "y":
            assert title == f"{lateral_title(run1)} ({chart.y_label})"
        else:
            assert title == f"{chart.title} ({chart.y_label})", chart.key


def test_a_dropped_upload_is_released_in_the_browser_that_sent_it(server, run1, monkeypatch):
    """cap_uploads tells the uploading browser that the transfer is over (an acknowledgement
    of every byte, else its upload button stays disabled) and that it was refused; a failed
    acknowledgement still refuses the upload. It says whether it could hook viser."""
    from viser import _messages

    acks, notes = [], []
    browser = SimpleNamespace(add_notification=lambda t, b, **kw: notes.append((t, b)))
    monkeypatch.setattr(server, "get_clients", lambda: {0: browser})
    monkeypatch.setattr(share_panel.viser_internals, "queue_to_client",
                        lambda client, msg: acks.append((client, msg)))
    panel, calls = _panel(server, run1)
    cap = share_panel.MAX_UPLOAD_BYTES
    try:
        assert not h.simulate_upload_start(server, panel.upload_button, transfer="big",
                                           size=cap + 5)
        _refusals(calls, 1)
        ((client, ack),) = acks
        assert client is browser and isinstance(ack, _messages.FileTransferPartAck)
        assert (ack.source_component_uuid, ack.transfer_uuid, ack.transferred_bytes,
                ack.total_bytes) == (panel.upload_button._impl.uuid, "big", cap + 5, cap + 5)
        assert notes and notes[-1][0] == "Not loaded" and f"'<{cap + 5} bytes>'" in notes[-1][1]
        assert h.simulate_upload_start(server, panel.upload_button, transfer="liar", size=10,
                                       parts=3)
        h.simulate_upload_part(server, panel.upload_button, transfer="liar", index=0,
                               content=b" " * (cap + 1))
        _refusals(calls, 2)
        assert acks[-1][1].transfer_uuid == "liar" and acks[-1][1].total_bytes == 10

        def broken(client, msg):
            raise ConnectionError("gone")

        monkeypatch.setattr(share_panel.viser_internals, "queue_to_client", broken)
        assert not h.simulate_upload_start(server, panel.upload_button, transfer="big2",
                                           size=cap + 7)
        assert f"'<{cap + 7} bytes>'" in _refusals(calls, 3)[2]
        other = server.gui.add_upload_button("other")
        assert share_panel.cap_uploads(server, other, 10, lambda *_: None) is True
        other.remove()
    finally:
        for name in ("big", "liar", "big2"):
            h.drop_upload(server, name)
        panel.stop()


def test_the_progress_bar_shows_while_any_export_is_pending_and_a_failure_is_said(
        server, run1, monkeypatch):
    panel, _ = _panel(server, run1)
    gates = [threading.Event(), threading.Event()]
    try:
        first = panel._export(None, share_panel.CSV_NAME,
                              lambda: gates[0].wait(10.0) and b"1", "busy")
        second = panel._export(None, share_panel.SUMMARY_NAME,
                               lambda: gates[1].wait(10.0) and b"2", "busy")
        gates[0].set()
        assert first.result(10.0) == b"1"
        assert panel.progress.visible                  # the second is still pending
        gates[1].set()
        assert second.result(10.0) == b"2" and not panel.progress.visible

        def boom():
            raise ValueError("no disk")

        assert panel._export(None, share_panel.CSV_NAME, boom, "busy").result(10.0) is None
        assert panel.note.content == f"Building `{share_panel.CSV_NAME}` failed: ValueError: " \
                                     "no disk"
        assert not panel.progress.visible
        # the replay is built at the panel's frame rate
        asked = []
        monkeypatch.setattr(share_panel.replay, "export_html",
                            lambda run, fps: asked.append((run, fps)) or "<html></html>")
        panel.replay_fps = 3.5
        assert panel.download_replay(None).result(10.0) == b"<html></html>"
        assert asked == [(run1, 3.5)]
        assert panel.video._get_run() is run1 and panel.video._send is share_panel.send_download
    finally:
        for g in gates:
            g.set()
        panel.stop()


def test_an_edit_of_the_code_field_is_put_back_from_any_thread(server, run1):
    """The code field is read-only: what a browser types into it is replaced by the code,
    whichever thread viser calls the handler on; the field's own update is not an edit."""
    panel, _ = _panel(server, run1)
    try:
        code = panel.code
        panel.code_text.value = "edited"               # as a browser's edit arrives
        panel._code_edited(SimpleNamespace(target=SimpleNamespace(value="edited")))
        assert panel.code_text.value == code
        panel.code_text.value = "again"                # a second edit, the same thread
        panel._code_edited(SimpleNamespace(target=SimpleNamespace(value="again")))
        assert panel.code_text.value == code
        errors = []

        def from_another_thread():
            try:
                panel.code_text.value = "typed"
                panel._code_edited(SimpleNamespace(target=SimpleNamespace(value="typed")))
            except Exception as exc:            # the assertion below reports it
                errors.append(exc)

        worker = threading.Thread(target=from_another_thread)
        worker.start()
        worker.join(10.0)
        assert errors == [] and panel.code_text.value == code
        panel._code_edited(SimpleNamespace(target=SimpleNamespace(value=code)))
        assert panel.code_text.value == code
    finally:
        panel.stop()
