"""Scene description: NED -> z-up mapping (ERRATA item 10), quaternions, frames, nodes."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import viser.transforms as vtf

from orbitland_viz import scene_model as sm

RNG = np.random.default_rng(20240610)
F = np.diag([1.0, -1.0, -1.0])


def _random_angles(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (
        RNG.uniform(-np.pi, np.pi, n),
        RNG.uniform(-np.pi / 2 + 0.01, np.pi / 2 - 0.01, n),
        RNG.uniform(-np.pi, np.pi, n),
    )


def _paper_24(phi: float, theta: float, psi: float) -> np.ndarray:
    """(24) as printed, entry by entry."""
    sf, cf, st, ct, sp, cp = (
        np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi)
    )  # fmt: skip
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def _elementary(phi: float, theta: float, psi: float) -> np.ndarray:
    c, s = np.cos, np.sin
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _state(n: int) -> np.ndarray:
    s = np.zeros((n, 12))
    s[:, 5] = np.pi / 2
    return s


# --- mapping ------------------------------------------------------------------


def test_paper_initial_pose_maps_to_zup():
    # Paper initial state: x = 0.46, z = -2 (2 m up), psi = pi/2 (nose along +y NED).
    p = sm.ned_to_zup_position([0.46, 0.1, -2.0])
    np.testing.assert_allclose(p, [0.46, -0.1, 2.0])
    R = sm.ned_to_zup_rotation(sm.euler_to_matrix(0.0, 0.0, np.pi / 2))
    np.testing.assert_allclose(R, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    # The mesh's nose (+x) points along -y in the viewer, its top (+z) stays up.
    np.testing.assert_allclose(R @ [1, 0, 0], [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 0, 1], atol=1e-15)
    q = sm.matrix_to_quat_wxyz(R)
    np.testing.assert_allclose(q, [np.cos(np.pi / 4), 0, 0, -np.sin(np.pi / 4)], atol=1e-15)


def test_positive_pitch_raises_nose_and_positive_roll_lowers_right_wing():
    # In the paper's forward-right-down body, theta > 0 is nose up and phi > 0 right wing
    # down; the viewer must show exactly that.
    R = sm.ned_to_zup_rotation(sm.euler_to_matrix(0.0, 0.2, 0.0))
    assert (R @ [1, 0, 0])[2] == pytest.approx(np.sin(0.2))
    R = sm.ned_to_zup_rotation(sm.euler_to_matrix(0.3, 0.0, 0.0))
    # mesh +y is the vehicle's left: it goes up when the right wing goes down
    assert (R @ [0, 1, 0])[2] == pytest.approx(np.sin(0.3))


def test_position_mapping_batched_and_validated():
    p = RNG.normal(size=(7, 3))
    out = sm.ned_to_zup_position(p)
    np.testing.assert_array_equal(out, p @ F)
    assert out.shape == (7, 3)
    with pytest.raises(ValueError):
        sm.ned_to_zup_position(np.zeros((4, 2)))


def test_frf_is_a_proper_rotation():
    R = sm.euler_to_matrix(*_random_angles(200))
    Z = sm.ned_to_zup_rotation(R)
    np.testing.assert_allclose(Z, F @ R @ F, atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(Z), 1.0, atol=1e-12)
    np.testing.assert_allclose(Z @ np.swapaxes(Z, -1, -2), np.broadcast_to(np.eye(3), Z.shape),
                               atol=1e-12)  # fmt: skip
    single = sm.ned_to_zup_rotation(R[0])
    assert single.shape == (3, 3)
    np.testing.assert_allclose(single, Z[0])


def test_frf_of_a_pose_is_the_pose_of_the_flipped_body():
    # F (R (F m) + p) = (F R F) m + F p: a forward-left-up mesh point m drawn with the
    # mapped pose lands where the NED body point F m lands, mapped to z-up.
    phi, theta, psi = _random_angles(1)
    R = sm.euler_to_matrix(phi[0], theta[0], psi[0])
    p = RNG.normal(size=3)
    m = RNG.normal(size=3)
    lhs = sm.ned_to_zup_position(R @ (F @ m) + p)
    rhs = sm.ned_to_zup_rotation(R) @ m + sm.ned_to_zup_position(p)
    np.testing.assert_allclose(lhs, rhs, atol=1e-14)


def test_euler_matches_paper_24():
    phi, theta, psi = _random_angles(50)
    R = sm.euler_to_matrix(phi, theta, psi)
    assert R.shape == (50, 3, 3)
    for k in range(50):
        np.testing.assert_allclose(R[k], _paper_24(phi[k], theta[k], psi[k]), atol=1e-15)
        np.testing.assert_allclose(R[k], _elementary(phi[k], theta[k], psi[k]), atol=1e-14)
    # broadcasting a scalar yaw against vectors
    assert sm.euler_to_matrix(phi, 0.0, np.pi / 2).shape == (50, 3, 3)
    # a hand-checked entry: phi = 0, theta = pi/6, psi = 0 -> R[0, 2] = sin(theta)
    assert sm.euler_to_matrix(0.0, np.pi / 6, 0.0)[0, 2] == pytest.approx(0.5)


# --- quaternions --------------------------------------------------------------


def _half_turns(n: int) -> np.ndarray:
    # Rotations by pi about random axes: the cases where a trace-only formula breaks.
    axes = RNG.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return 2 * np.einsum("ni,nj->nij", axes, axes) - np.eye(3)


def test_quaternion_round_trip_against_viser():
    R = np.concatenate([sm.ned_to_zup_rotation(sm.euler_to_matrix(*_random_angles(300))),
                        _half_turns(20), np.eye(3)[None]])  # fmt: skip
    q = sm.matrix_to_quat_wxyz(R)
    assert q.shape == (len(R), 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    assert np.all(q[:, 0] >= 0)
    for k in range(len(R)):
        np.testing.assert_allclose(vtf.SO3(q[k]).as_matrix(), R[k], atol=1e-12)
        ref = vtf.SO3.from_matrix(R[k]).wxyz
        assert min(np.abs(ref - q[k]).max(), np.abs(ref + q[k]).max()) < 1e-9
    np.testing.assert_allclose(sm.matrix_to_quat_wxyz(np.eye(3)), [1, 0, 0, 0])


# --- frames -------------------------------------------------------------------


def _synthetic(n: int = 401) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 20.0, n)
    px = 0.5 * np.sin(2 * np.pi * t / 5.0 + np.pi / 4)
    s = _state(n)
    s[:, 0] = px + 0.2 * np.exp(-t)
    s[:, 1] = 0.01 * t
    s[:, 2] = np.interp(t, [0, 5, 15, 20], [-2.0, -2.0, -0.75, -0.75])
    s[:, 3] = 0.05 * np.sin(t)
    s[:, 4] = 0.1 * np.cos(t)
    return t, s, px


def test_scene_frames_positions():
    t, s, px = _synthetic()
    fr = sm.scene_frames(t, s, px, 0.75)
    assert len(fr) == len(t)
    np.testing.assert_array_equal(fr.platform_positions[:, 0], px)
    np.testing.assert_array_equal(fr.platform_positions[:, 1], 0.0)
    np.testing.assert_array_equal(fr.platform_positions[:, 2], 0.75)
    np.testing.assert_allclose(fr.quadrotor_positions, s[:, :3] * [1, -1, -1])
    assert fr.quadrotor_positions[0, 2] == pytest.approx(2.0)
    assert fr.quadrotor_positions[-1, 2] == pytest.approx(0.75)
    R = sm.ned_to_zup_rotation(sm.euler_to_matrix(s[:, 3], s[:, 4], s[:, 5]))
    for k in (0, 137, len(t) - 1):
        np.testing.assert_allclose(vtf.SO3(fr.quadrotor_wxyz[k]).as_matrix(), R[k], atol=1e-12)
    pose = fr.platform_pose(10)
    np.testing.assert_array_equal(pose.position, [px[10], 0.0, 0.75])
    np.testing.assert_array_equal(pose.wxyz, [1, 0, 0, 0])
    qp = fr.quadrotor_pose(10)
    np.testing.assert_array_equal(qp.position, fr.quadrotor_positions[10])
    np.testing.assert_array_equal(qp.wxyz, fr.quadrotor_wxyz[10])


def test_scene_frames_arrays_are_frozen_copies():
    t, s, px = _synthetic(11)
    fr = sm.scene_frames(t, s, px, 0.75)
    with pytest.raises(ValueError):
        fr.quadrotor_positions[0, 0] = 1.0
    px[0] = 99.0  # the caller's array is not shared
    assert fr.platform_positions[0, 0] != 99.0
    with pytest.raises(AttributeError):
        fr.plate_altitude = 1.0  # type: ignore[misc]


def test_quaternions_are_sign_continuous_through_full_yaw_turns():
    n = 500
    t = np.linspace(0, 10, n)
    s = _state(n)
    s[:, 5] = np.linspace(0, 6 * np.pi, n)  # three full turns: w changes sign twice per turn
    fr = sm.scene_frames(t, s, np.zeros(n), 1.0)
    dots = np.einsum("ij,ij->i", fr.quadrotor_wxyz[1:], fr.quadrotor_wxyz[:-1])
    assert np.all(dots > 0.99)
    assert fr.quadrotor_wxyz[0, 0] == pytest.approx(1.0)
    # still the right rotations
    R = sm.ned_to_zup_rotation(sm.euler_to_matrix(0.0, 0.0, s[:, 5]))
    for k in range(0, n, 37):
        np.testing.assert_allclose(vtf.SO3(fr.quadrotor_wxyz[k]).as_matrix(), R[k], atol=1e-12)


def test_scene_frames_validation():
    t, s, px = _synthetic(5)
    with pytest.raises(ValueError, match="positive"):
        sm.scene_frames(t, s, px, -0.75)  # the NED z, not the altitude
    with pytest.raises(ValueError):
        sm.scene_frames(t, s[:, :6], px, 0.75)
    with pytest.raises(ValueError):
        sm.scene_frames(t, s, px[:-1], 0.75)
    with pytest.raises(ValueError, match="non-decreasing"):
        sm.scene_frames(t[::-1], s, px, 0.75)


def test_index_at_clamps_and_bisects():
    t = np.array([0.0, 0.5, 1.0, 1.5])
    fr = sm.scene_frames(t, _state(4), np.zeros(4), 0.75)
    assert fr.index_at(-3.0) == 0
    assert fr.index_at(0.0) == 0
    assert fr.index_at(0.49) == 0
    assert fr.index_at(0.5) == 1
    assert fr.index_at(1.2) == 2
    assert fr.index_at(1.5) == 3
    assert fr.index_at(100.0) == 3
    assert isinstance(fr.index_at(0.7), int)


# --- nodes and camera -----------------------------------------------------------


def test_scene_nodes():
    t, s, px = _synthetic(3001)
    fr = sm.scene_frames(t, s, px, 0.75)
    nodes = {n.name: n for n in sm.scene_nodes(fr, trail_max_points=500)}
    assert list(nodes) == ["/ground", "/track", "/platform", "/orbit", "/trail", "/quadrotor"]
    assert nodes["/quadrotor"].asset == "quadrotor" and nodes["/quadrotor"].dynamic
    assert nodes["/platform"].asset == "platform" and nodes["/platform"].dynamic
    assert nodes["/platform"].params == {}  # the committed asset fits 0.75 m
    np.testing.assert_allclose(nodes["/quadrotor"].position, fr.quadrotor_positions[0])
    np.testing.assert_allclose(nodes["/quadrotor"].wxyz, fr.quadrotor_wxyz[0])
    # orbit: x in [-A, A] at the hover altitude
    A = np.max(np.abs(px))
    np.testing.assert_allclose(nodes["/orbit"].points, [[-A, 0, 2.0], [A, 0, 2.0]])
    orbit = sm.scene_nodes(fr, amplitude=0.5, orbit_altitude=1.5)[3]
    np.testing.assert_allclose(orbit.points, [[-0.5, 0, 1.5], [0.5, 0, 1.5]])
    # trail: thinned evenly, first and last kept, z-up
    trail = nodes["/trail"].points
    assert 2 <= len(trail) <= 500
    np.testing.assert_array_equal(trail[0], fr.quadrotor_positions[0])
    np.testing.assert_array_equal(trail[-1], fr.quadrotor_positions[-1])
    # track covers the platform's travel plus the rover
    tr = nodes["/track"]
    half = tr.params["length"] / 2
    assert tr.position[0] - half < px.min() - 0.22 and tr.position[0] + half > px.max() + 0.22
    # ground grid covers every vehicle position
    g = nodes["/ground"]
    gx, gy = g.position[0], g.position[1]
    q = fr.quadrotor_positions
    assert np.all(np.abs(q[:, 0] - gx) < g.params["width"] / 2)
    assert np.all(np.abs(q[:, 1] - gy) < g.params["height"] / 2)
    for name in ("/ground", "/orbit", "/trail"):
        c = nodes[name].color
        assert c is not None and len(c) == 3 and all(0 <= v <= 255 for v in c)


def test_platform_node_asks_for_rebuild_at_other_altitudes():
    t, s, px = _synthetic(11)
    node = sm.scene_nodes(sm.scene_frames(t, s, px, 1.1))[2]
    assert node.params == {"plate_size": 0.5, "height": 1.1}


def test_asset_defaults_match_meshes():
    from orbitland_viz import meshes

    sig = inspect.signature(meshes.platform).parameters
    assert sig["plate_size"].default == sm._ASSET_PLATE_SIZE
    assert sig["height"].default == sm._ASSET_PLATE_HEIGHT
    # the camera margin covers half the vehicle's span
    assert meshes.quadrotor().extents[:2].max() / 2 <= sm._MESH_RADIUS


@pytest.mark.parametrize("fov_deg", [40.0, 60.0, 75.0])
def test_camera_sees_whole_landing(fov_deg):
    t, s, px = _synthetic()
    fr = sm.scene_frames(t, s, px, 0.75)
    fov = np.deg2rad(fov_deg)
    cam = sm.camera_framing(fr, fov=fov)
    pos, target = np.array(cam.position), np.array(cam.look_at)
    assert cam.up == (0.0, 0.0, 1.0)
    axis = (target - pos) / np.linalg.norm(target - pos)
    ground = fr.platform_positions * [1, 1, 0]
    for pts in (fr.quadrotor_positions, fr.platform_positions, ground):
        v = pts - pos
        angle = np.arccos(np.clip(v @ axis / np.linalg.norm(v, axis=1), -1, 1))
        assert np.all(angle < fov / 2)
    # the target is the middle of the action: between ground and the top, over the travel
    assert 0.0 < target[2] < 2.0 and px.min() < target[0] < px.max() + 0.3
    # looks down on the scene, from the -y side
    assert pos[2] > target[2] and pos[1] < target[1]
    # a narrower field of view moves the camera out
    wide = sm.camera_framing(fr, fov=np.deg2rad(90))
    assert np.linalg.norm(np.array(wide.position) - target) < np.linalg.norm(pos - target)


def test_camera_rejects_bad_arguments():
    t, s, px = _synthetic(5)
    fr = sm.scene_frames(t, s, px, 0.75)
    with pytest.raises(ValueError):
        sm.camera_framing(fr, fov=0.0)
    with pytest.raises(ValueError):
        sm.camera_framing(fr, direction=(0, 0, 0))


def test_scene_model_imports_no_backend():
    import subprocess
    import sys

    # Load the file on its own, so the package's __init__ (other modules) does not count.
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('sm', {sm.__file__!r})\n"
        "mod = sys.modules['sm'] = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(mod)\n"
        "print(sorted(m for m in ('viser', 'meshcat', 'trimesh') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    assert out.strip() == "[]"


def test_even_indices_keep_the_ends_and_space_evenly():
    np.testing.assert_array_equal(sm.even_indices(5, 3), [0, 2, 4])
    np.testing.assert_array_equal(sm.even_indices(3, 5), [0, 1, 2])
    assert sm.even_indices(0, 5).size == 0
    n, k = 60001, 2000
    idx = sm.even_indices(n, k)
    assert idx.size <= k and idx[0] == 0 and idx[-1] == n - 1
    gaps = np.diff(idx)
    assert gaps.min() >= 1
    # linspace spacing (n-1)/(k-1) ≈ 30.02, rounded: every gap is 30 or 31.
    assert set(np.unique(gaps)) <= {30, 31}
    with pytest.raises(ValueError, match="at least 2"):
        sm.even_indices(10, 1)
