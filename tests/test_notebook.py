"""The meshcat notebook view (orbitland_viz.notebook): one scene description, two backends."""

from __future__ import annotations

import base64
import re
import subprocess
import sys

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import meshes, notebook, replay, scene_model

FPS = 10.0


@pytest.fixture(scope="module")
def short_run(case1):
    return ov.run(case1.with_values("task.duration", 6.0))


@pytest.fixture(scope="module")
def recorded(short_run):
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
