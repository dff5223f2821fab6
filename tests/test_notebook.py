"""The meshcat notebook view (orbitland_viz.notebook): one scene description, two backends."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import meshes, notebook, replay, scene_model

FPS = 10.0


@pytest.fixture(scope="module")
def short_run(case1):
    return ov.run(case1.with_values("task.duration", 6.0))


@pytest.fixture
def recorded(short_run):
    # per test, not per module: under mutmut a module-scoped fixture runs in the first
    # test's setup only, and mutmut would credit that test alone with what it calls
    vis = notebook.recording_visualizer()
    anim = notebook.draw(vis, short_run, fps=FPS)
    return vis.window, anim


def test_importing_the_package_does_not_import_meshcat():
    code = ("import sys, orbitland_viz, orbitland_viz.notebook, orbitland_viz.replay, "
            "orbitland_viz.figures, orbitland_viz.share, orbitland_viz.compare; "
            "print(sorted(m for m in ('meshcat', 'zmq', 'tornado', 'IPython', 'matplotlib',"
            " 'viser') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == "[]"


def _commands(window, kind, path=None):
    return [c for c in window.commands
            if c["type"] == kind and (path is None or c["path"] == path)]


def test_animation_poses_equal_scene_frames(recorded, short_run):
    window, _ = recorded
    (cmd,) = _commands(window, "set_animation")
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    assert set(clips) == {"/meshcat/quadrotor", "/meshcat/platform"}
    times, idx = replay.playback_indices(short_run.t, FPS)
    frames = scene_model.scene_frames(short_run.t[idx], short_run.state[idx],
                                      short_run.platform_x[idx],
                                      short_run.scenario.task.landing_altitude)
    for path, pos_ref, quat_ref in (
        ("/meshcat/quadrotor", frames.quadrotor_positions, frames.quadrotor_wxyz),
        ("/meshcat/platform", frames.platform_positions,
         np.tile([1.0, 0.0, 0.0, 0.0], (len(frames), 1))),
    ):
        clip = clips[path]
        assert clip["fps"] == FPS
        tracks = {tr["name"]: tr for tr in clip["tracks"]}
        pos = tracks[".position"]["keys"]
        quat = tracks[".quaternion"]["keys"]
        assert [k["time"] for k in pos] == list(range(len(times)))  # frame k at k/fps s
        np.testing.assert_allclose([k["value"] for k in pos], pos_ref, atol=1e-12)
        xyzw = np.array([k["value"] for k in quat])
        wxyz = xyzw[:, [3, 0, 1, 2]]
        dots = np.abs(np.einsum("ij,ij->i", wxyz, quat_ref))
        np.testing.assert_allclose(dots, 1.0, atol=1e-9)
    assert cmd["options"]["play"] is True


def test_nodes_follow_the_scene_model(recorded, short_run):
    window, _ = recorded
    specs = {s.name: s for s in notebook.node_specs(short_run)}
    assert set(specs) == {"/ground", "/track", "/platform", "/orbit", "/trail", "/quadrotor"}
    # Static pose of every node is the scene model's.
    for name, spec in specs.items():
        (tf,) = _commands(window, "set_transform", f"/meshcat{name}")
        T = np.array(tf["matrix"]).reshape(4, 4).T  # meshcat sends column-major
        np.testing.assert_allclose(T, notebook.pose_matrix(spec.position, spec.wxyz),
                                   atol=1e-12)
    # Polylines keep their points and colours.
    for name in ("/orbit", "/trail"):
        (obj,) = _commands(window, "set_object", f"/meshcat{name}")
        (mat,) = obj["object"]["materials"]
        assert mat["color"] == notebook._hex(specs[name].color)
        assert obj["object"]["object"]["type"] == "Line"
        # three.js (WebGL) takes float32 vertex positions, not float64
        (geom,) = obj["object"]["geometries"]
        pos = geom["data"]["attributes"]["position"]
        assert pos["type"] == "Float32Array"
        np.testing.assert_allclose(np.frombuffer(pos["array"].data, dtype=np.float32)
                                   .reshape(-1, 3), specs[name].points, atol=1e-6)


def test_meshes_are_the_trimesh_parts_with_their_colours(recorded):
    window, _ = recorded
    quad = meshes.quadrotor()
    for part, geom in quad.geometry.items():
        (obj,) = _commands(window, "set_object", f"/meshcat/quadrotor/{part}")
        (mat,) = obj["object"]["materials"]
        assert mat["type"] == "MeshLambertMaterial"
        r, g, b = (int(c) for c in np.asarray(geom.visual.face_colors)[0][:3])
        assert mat["color"] == (r << 16) | (g << 8) | b
        (g_data,) = obj["object"]["geometries"]
        assert g_data["type"] == "BufferGeometry"
    parts = {c["path"].rsplit("/", 1)[1] for c in _commands(window, "set_object")
             if c["path"].startswith("/meshcat/platform/")}
    assert parts == set(meshes.platform().geometry)


def test_quat_to_matrix_inverts_the_scene_model():
    rng = np.random.default_rng(1)
    R = scene_model.euler_to_matrix(*rng.uniform(-1.2, 1.2, (3, 50)))
    q = scene_model.matrix_to_quat_wxyz(R)
    np.testing.assert_allclose(notebook.quat_to_matrix(q), R, atol=1e-12)


def _embedded_commands(html):
    import umsgpack

    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)',
                       html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_static_html_is_offline_and_holds_the_animation(short_run):
    html = notebook.static_html(short_run, fps=FPS)
    assert "MeshCat.Viewer" in html
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", html, re.I)
    urls = set(re.findall(r"https?://[A-Za-z0-9.\-]+", html))
    assert urls <= {"http://www.w3.org"}, urls
    cmds = _embedded_commands(html)
    kinds = {c["type"] for c in cmds}
    assert {"set_object", "set_transform", "set_animation", "set_property"} <= kinds
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    n = len(replay.playback_indices(short_run.t, FPS)[0])
    for a in anim["animations"]:
        assert all(len(t["keys"]) == n for t in a["clip"]["tracks"])


def test_show_returns_an_inline_notebook_view(short_run):
    from IPython.display import HTML

    view = notebook.show(short_run, fps=5.0, height=300)
    assert isinstance(view, HTML)
    assert "<iframe srcdoc=" in view.data and "height: 300px" in view.data
    assert "MeshCat.Viewer" in view.data


def test_show_draws_into_a_given_visualizer(short_run):
    vis = notebook.recording_visualizer()
    vis.window.web_url = "http://127.0.0.1:7000/static/"
    cell = notebook.show(short_run, vis, fps=5.0)
    assert "127.0.0.1:7000" in cell.data
    assert _commands(vis.window, "set_animation")


def _rgb_int(rgb) -> int:
    """0xRRGGBB written out digit by digit, as three.js reads a colour number."""
    return int("".join(f"{int(c):02x}" for c in rgb[:3]), 16)


def test_the_ground_is_a_line_every_cell_across_the_grid_in_its_colour(recorded, short_run):
    """The ground grid (meshcat has no grid object): a segment along y at every cell of
    x from −w/2 to w/2 (both edges), and one along x at every cell of y, at z = 0 in the
    node's frame, in the scene model's ground colour."""
    window, _ = recorded
    ground = next(s for s in notebook.node_specs(short_run) if s.name == "/ground")
    w, h, cell = (ground.params[k] for k in ("width", "height", "cell_size"))
    (obj,) = _commands(window, "set_object", "/meshcat/ground")
    assert obj["object"]["object"]["type"] == "LineSegments"
    (mat,) = obj["object"]["materials"]
    assert mat["color"] == _rgb_int(scene_model.COLORS["ground"])
    (geom,) = obj["object"]["geometries"]
    pos = geom["data"]["attributes"]["position"]
    assert pos["type"] == "Float32Array"
    pts = np.frombuffer(pos["array"].data, dtype=np.float32).reshape(-1, 2, 3)
    nx, ny = round(w / cell) + 1, round(h / cell) + 1
    assert pts.shape == (nx + ny, 2, 3)
    want = [((-w / 2 + i * cell, -h / 2, 0.0), (-w / 2 + i * cell, h / 2, 0.0))
            for i in range(nx)]
    want += [((-w / 2, -h / 2 + j * cell, 0.0), (w / 2, -h / 2 + j * cell, 0.0))
             for j in range(ny)]
    np.testing.assert_allclose(pts, want, atol=1e-5)


def test_the_camera_looks_at_the_landing_from_the_framings_offset(recorded, short_run):
    """meshcat's controls look at the origin: the scene root is shifted by −look_at of the
    scene model's framing at meshcat's 75° field of view, and the camera sits at
    position − look_at, in three.js's y-up axes ((x, y, z) z-up is (x, z, −y))."""
    window, _ = recorded
    outline = scene_model.run_frames(short_run, scene_model.even_indices(
        len(short_run.t), notebook.OUTLINE_POINTS))
    framing = scene_model.camera_framing(outline, fov=np.deg2rad(75.0))
    wide = scene_model.camera_framing(outline)
    assert np.linalg.norm(np.subtract(framing.position, wide.position)) > 0.1
    (root,) = _commands(window, "set_transform", "/meshcat")
    T = np.array(root["matrix"]).reshape(4, 4).T
    want = np.eye(4)
    want[:3, 3] = np.negative(framing.look_at)
    np.testing.assert_allclose(T, want, atol=1e-12)
    (cam,) = [c for c in _commands(window, "set_property",
                                   "/Cameras/default/rotated/<object>")
              if c["property"] == "position"]
    dx, dy, dz = np.subtract(framing.position, framing.look_at)
    np.testing.assert_allclose(cam["value"], [dx, dz, -dy], atol=1e-12)


def test_meshcats_own_grid_and_axes_are_hidden_and_the_background_is_light(recorded):
    window, _ = recorded
    props = {(c["path"], c["property"]): c["value"]
             for c in _commands(window, "set_property")}
    assert props[("/Grid", "visible")] is False         # the scene has its own ground
    assert props[("/Axes", "visible")] is False
    top, bottom = (np.asarray(props[("/Background", k)], dtype=float)
                   for k in ("top_color", "bottom_color"))
    np.testing.assert_array_equal(top, [1.0, 1.0, 1.0])  # white above
    # a light grey-blue below: a colour (each channel in [0, 1]), darker than the top
    assert bottom.shape == (3,) and np.all((bottom > 0.8) & (bottom < 1.0))
    assert bottom[2] > bottom[0]


def test_the_animation_plays_once_unless_asked_and_at_the_fps_asked(short_run):
    vis = notebook.recording_visualizer()
    notebook.draw(vis, short_run, fps=4.0)
    (cmd,) = _commands(vis.window, "set_animation")
    assert cmd["options"] == {"play": True, "repetitions": 1}
    vis = notebook.recording_visualizer()
    notebook.draw(vis, short_run, fps=4.0, play=False, repetitions=3)
    (cmd,) = _commands(vis.window, "set_animation")
    assert cmd["options"] == {"play": False, "repetitions": 3}
    # the offline page plays at once; show() passes its fps on in both forms
    (anim,) = [c for c in _embedded_commands(notebook.static_html(short_run, fps=4.0))
               if c["type"] == "set_animation"]
    assert anim["options"]["play"] is True
    n = len(replay.playback_indices(short_run.t, 4.0)[0])
    assert n != len(replay.playback_indices(short_run.t, notebook.DEFAULT_FPS)[0])
    view = notebook.show(short_run, fps=4.0).data
    (anim,) = [c for c in _embedded_commands(view.replace("&quot;", '"').replace(
        "&amp;", "&")) if c["type"] == "set_animation"]
    assert all(len(t["keys"]) == n for a in anim["animations"] for t in a["clip"]["tracks"])
    vis = notebook.recording_visualizer()
    vis.window.web_url = "http://127.0.0.1:7000/static/"
    cell = notebook.show(short_run, vis, fps=4.0, height=333)
    assert "height: 333px" in cell.data
    (cmd,) = _commands(vis.window, "set_animation")
    assert all(len(t["keys"]) == n for a in cmd["animations"] for t in a["clip"]["tracks"])


def test_a_quaternion_of_any_length_gives_its_rotation():
    q = np.array([0.9, 0.1, -0.3, 0.2])
    unit = notebook.quat_to_matrix(q / np.linalg.norm(q))
    np.testing.assert_allclose(notebook.quat_to_matrix(3.0 * q), unit, atol=1e-12)
    np.testing.assert_allclose(unit @ unit.T, np.eye(3), atol=1e-12)


def test_the_recording_window_forgets_a_deleted_node_and_refuses_the_unknown():
    """What meshcat's server does with ``delete``: the node and its children go, their
    siblings stay; the root's delete empties the scene. An unknown command is refused by
    name."""
    import meshcat.geometry as g

    vis = notebook.recording_visualizer()
    box = g.Box([1.0, 1.0, 1.0])
    for path in ("a/b", "a/c", "d"):
        vis[path].set_object(box)
    vis["a/b"].delete()
    scene = vis.window.get_scene()
    paths = {c["path"] for c in _embedded_commands(scene)}
    assert paths == {"/meshcat/a/c", "/meshcat/d"}
    assert "MeshCat.Viewer" in scene and len(scene) > 100_000     # meshcat's viewer inlined
    vis["a"].delete()
    assert {c["path"] for c in _embedded_commands(vis.window.get_scene())} == {"/meshcat/d"}
    vis.delete()
    assert _embedded_commands(vis.window.get_scene()) == []
    vis["d"].set_object(box)
    # a raw delete of the root (no Visualizer path is empty) empties the whole tree
    vis.window.send(SimpleNamespace(lower=lambda: {"type": "delete", "path": ""}))
    assert _embedded_commands(vis.window.get_scene()) == []
    vis["e"].set_object(box)                      # an emptied scene takes new nodes
    assert {c["path"] for c in _embedded_commands(vis.window.get_scene())} == {"/meshcat/e"}
    with pytest.raises(ValueError, match="cannot replay meshcat command 'capture_image'"):
        vis.window.send(SimpleNamespace(lower=lambda: {"type": "capture_image", "path": ""}))
    assert vis.window.web_url is None


def test_the_notebook_draws_the_dashboards_plate_and_orbit(case1):
    """The same nodes as the dashboard (scene_model.run_nodes): on a heaving deck the pad,
    not the rover; with harmonics the orbit line over the realized orbit's range
    [λ_min, λ_max], not [−A, A]."""
    from orbitland_viz import plate_motion

    short = case1.with_values("task.duration", 1.0)
    heaving = ov.run(short.with_values("platform.amplitude_z", 0.05))
    specs = {s.name: s for s in notebook.node_specs(heaving)}
    assert specs["/platform"].asset == "deck_pad"
    p = ov.Platform(harmonics=((2, 0.075, 0.3),))
    harmonic = ov.run(short.replace(platform=p))
    orbit = next(s for s in notebook.node_specs(harmonic) if s.name == "/orbit")
    t = np.linspace(0.0, p.period, 20001)
    lam = plate_motion.motion(t, p.amplitude, p.period, p.phase, p.harmonics)[0]
    assert lam.max() + lam.min() > 0.05                  # not symmetric about 0
    assert orbit.points[:, 0].min() == pytest.approx(lam.min(), abs=1e-6)
    assert orbit.points[:, 0].max() == pytest.approx(lam.max(), abs=1e-6)
