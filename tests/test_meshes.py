"""Meshes: sizes, frames, heading markers, GLB round trip and asset loading."""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from orbitland_viz import meshes

REPO = Path(__file__).resolve().parents[1]


def _centroid(scene: trimesh.Scene, name: str) -> np.ndarray:
    return scene.geometry[name].bounds.mean(axis=0)


def _color(scene: trimesh.Scene, name: str) -> tuple[int, ...]:
    colors = np.unique(scene.geometry[name].visual.face_colors, axis=0)
    assert len(colors) == 1, f"{name} should be one colour"
    return tuple(int(c) for c in colors[0])


def _glb_json(glb: bytes) -> dict:
    n = struct.unpack_from("<I", glb, 12)[0]
    return json.loads(glb[20 : 20 + n])


def _loaded_colors(scene: trimesh.Scene, name: str) -> np.ndarray:
    # With a material present trimesh keeps COLOR_0 as a vertex attribute.
    return np.unique(scene.geometry[name].visual.vertex_attributes["color"], axis=0)


def test_quadrotor_size_and_frame():
    q = meshes.quadrotor()
    lo, hi = q.bounds
    span = hi - lo
    assert 0.4 <= span[0] <= 0.7 and 0.4 <= span[1] <= 0.7
    # hubs at 0.25 m on the diagonals plus 0.12 m rotor discs
    assert span[0] == pytest.approx(2 * (0.25 * np.cos(np.pi / 4) + 0.12), abs=1e-6)
    assert span[2] < 0.2  # flat, z up
    assert lo[2] == pytest.approx(-meshes.SKID_DEPTH)
    assert hi[2] > 0.03  # rotors are above the c.o.m.
    # Symmetric left/right, so the origin is the centre of mass in y.
    assert lo[1] == pytest.approx(-hi[1])
    for name, geom in q.geometry.items():
        assert len(geom.faces) > 0, name
        assert geom.is_watertight, name


def test_quadrotor_arm_length_scales_span():
    a, b = meshes.quadrotor(0.25), meshes.quadrotor(0.30)
    assert b.extents[0] - a.extents[0] == pytest.approx(2 * 0.05 * np.cos(np.pi / 4), abs=1e-9)
    with pytest.raises(ValueError):
        meshes.quadrotor(0.0)


def test_quadrotor_heading_marker_on_plus_x():
    q = meshes.quadrotor()
    nose = _centroid(q, "nose")
    assert nose[0] > 0.1 and abs(nose[1]) < 1e-9
    assert q.geometry["nose"].bounds[1, 0] > q.geometry["body"].bounds[1, 0]
    red = _color(q, "nose")
    assert red[0] > 200 and red[1] < 60 and red[2] < 60
    rotors = {i: _centroid(q, f"rotor_{i}") for i in range(4)}
    front = [i for i, c in rotors.items() if c[0] > 0]
    rear = [i for i, c in rotors.items() if c[0] < 0]
    assert len(front) == 2 and len(rear) == 2
    front_colors = {_color(q, f"rotor_{i}") for i in front}
    rear_colors = {_color(q, f"rotor_{i}") for i in rear}
    assert len(front_colors) == 1 and len(rear_colors) == 1
    assert front_colors != rear_colors


@pytest.mark.parametrize(("size", "height"), [(0.5, 0.75), (0.8, 1.2)])
def test_platform_plate_top_at_zero(size, height):
    p = meshes.platform(size, height)
    lo, hi = p.bounds
    assert hi[2] == pytest.approx(0.0, abs=1e-12)
    assert hi[0] - lo[0] == pytest.approx(size) and hi[1] - lo[1] == pytest.approx(size)
    assert lo[0] == pytest.approx(-size / 2) and lo[1] == pytest.approx(-size / 2)
    # The wheels rest on the rails when the plate top sits `height` above the ground.
    assert lo[2] == pytest.approx(-(height - meshes.RAIL_HEIGHT))
    plate = p.geometry["plate"].bounds
    assert plate[1, 2] == pytest.approx(0.0, abs=2e-3)  # under the 1.5 mm paint
    assert plate[1, 0] - plate[0, 0] == pytest.approx(size)
    # Markings contrast with the plate.
    assert _color(p, "border_px") != _color(p, "plate")
    assert _color(p, "h_cross") != _color(p, "plate")
    assert {"h_left", "h_right", "h_cross"} <= set(p.geometry)
    wheels = [g for n, g in p.geometry.items() if n.startswith("wheel_")]
    assert len(wheels) == 4


def test_platform_rejects_impossible_sizes():
    with pytest.raises(ValueError):
        meshes.platform(0.5, 0.1)
    with pytest.raises(ValueError):
        meshes.platform(-1.0)


def test_track_on_ground():
    t = meshes.track(3.0)
    lo, hi = t.bounds
    assert hi[0] - lo[0] == pytest.approx(3.0)
    assert lo[0] == pytest.approx(-1.5)
    assert lo[2] == pytest.approx(0.0, abs=1e-12)
    assert t.geometry["rail_left"].bounds[1, 2] == pytest.approx(meshes.RAIL_HEIGHT)
    assert _centroid(t, "rail_left")[1] == pytest.approx(meshes.RAIL_GAUGE / 2)


def test_srgb_to_linear():
    np.testing.assert_array_equal(meshes.srgb_to_linear([0, 255, 10]), [0, 255, 1])
    assert meshes.srgb_to_linear([128])[0] == 55  # 0.2158 * 255


@pytest.mark.parametrize("builder", [meshes.quadrotor, meshes.platform, meshes.track])
def test_glb_round_trip(builder):
    scene = builder()
    glb = meshes.glb_bytes(scene)
    assert glb[:4] == b"glTF" and struct.unpack_from("<I", glb, 8)[0] == len(glb)
    back = meshes.load_scene(glb)
    assert set(back.geometry) == set(scene.geometry)
    np.testing.assert_allclose(back.bounds, scene.bounds, atol=1e-6)
    assert sum(len(g.vertices) for g in back.geometry.values()) == sum(
        len(g.vertices) for g in scene.geometry.values()
    )
    name = next(iter(scene.geometry))
    srgb = _color(scene, name)
    expected = [*meshes.srgb_to_linear(srgb[:3]), srgb[3]]
    np.testing.assert_array_equal(_loaded_colors(back, name), [expected])
    # The export must not change the caller's (sRGB) scene.
    assert _color(scene, name) == srgb
    tree = _glb_json(glb)
    assert tree["materials"][-1]["pbrMetallicRoughness"]["metallicFactor"] == 0.0
    assert all("material" in p for m in tree["meshes"] for p in m["primitives"])


def test_glb_of_single_mesh():
    box = trimesh.creation.box((1, 2, 3))
    box.visual.face_colors = (10, 20, 30, 255)
    back = meshes.load_scene(meshes.glb_bytes(box))
    np.testing.assert_allclose(back.extents, (1, 2, 3), atol=1e-6)


@pytest.mark.parametrize("name", ["quadrotor", "platform"])
def test_committed_assets_are_current_and_small(name):
    path = REPO / "orbitland_viz" / "assets" / f"{name}.glb"
    assert path.parent == meshes.ASSET_DIR  # package data, found wherever it is installed
    data = path.read_bytes()
    assert len(data) < 300_000
    assert meshes.load_asset(name) == data  # reads the file when it is there
    stored = meshes.load_scene(data)
    fresh = meshes.BUILDERS[name]()
    assert set(stored.geometry) == set(fresh.geometry), "rerun assets/make_assets.py"
    for part, geom in fresh.geometry.items():
        np.testing.assert_allclose(
            stored.geometry[part].vertices, geom.vertices, atol=1e-6, err_msg=part
        )


def test_load_asset_builds_when_file_missing(monkeypatch, tmp_path):
    monkeypatch.setattr(meshes, "ASSET_DIR", tmp_path)
    data = meshes.load_asset("quadrotor")
    assert data == meshes.glb_bytes(meshes.quadrotor())
    assert not (tmp_path / "quadrotor.glb").exists()  # built in memory, nothing written
    # and from a file in the (patched) folder when there is one
    (tmp_path / "quadrotor.glb").write_bytes(b"sentinel")
    assert meshes.load_asset("quadrotor") == b"sentinel"
    assert meshes.load_asset("quadrotor", arm_length=0.3) != b"sentinel"


def test_load_asset_params_and_unknown():
    track = meshes.load_scene(meshes.load_asset("track", length=2.0))
    assert track.extents[0] == pytest.approx(2.0, abs=1e-6)
    tall = meshes.load_scene(meshes.load_asset("platform", height=1.0))
    assert tall.bounds[0, 2] == pytest.approx(-(1.0 - meshes.RAIL_HEIGHT), abs=1e-6)
    with pytest.raises(KeyError):
        meshes.load_asset("submarine")


def test_make_assets_script(tmp_path):
    # A copy of the checkout's layout, so the script writes into tmp_path, not the package.
    (tmp_path / "assets").mkdir()
    (tmp_path / "orbitland_viz").mkdir()
    script = tmp_path / "assets" / "make_assets.py"
    shutil.copy(REPO / "assets" / "make_assets.py", script)
    shutil.copy(REPO / "orbitland_viz" / "meshes.py", tmp_path / "orbitland_viz" / "meshes.py")
    subprocess.run([sys.executable, str(script)], check=True, capture_output=True)
    for name in ("quadrotor", "platform"):
        data = (tmp_path / "orbitland_viz" / "assets" / f"{name}.glb").read_bytes()
        assert 0 < len(data) < 300_000
        assert data == meshes.glb_bytes(meshes.BUILDERS[name]())
