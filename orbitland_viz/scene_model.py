"""Backend-free description of the 3D scene ("two backends, one description").

The viser dashboard and the meshcat notebook view both draw what this module describes:
the per-sample poses of the quadrotor and the platform (:class:`SceneFrames`), the
static nodes (:func:`scene_nodes`, a tuple of :class:`NodeSpec`) and a camera that shows
the whole landing (:func:`camera_framing`). Nothing here imports viser or meshcat.

Frames (ERRATA item 10). The paper's model (27a) has gravity along +e3, so its world
frame is NED-like: z points down, altitude is -z, z(0) = -2 m is 2 m up and the plate is
at z = -0.75 m. The attitude is R_b = Rz(psi) Ry(theta) Rx(phi), printed as (24). A z-up
viewer shows a NED pose (p, R) as

    p_zup = F p = (x, -y, -z),    R_zup = F R F,    F = diag(1, -1, -1).

F is a rotation by pi about x (det F = +1), so F R F is again a rotation; applied to a
mesh drawn in a forward-left-up body frame it is the same as drawing the paper's
forward-right-down body in the z-up world: F (R (F m) + p) = (F R F) m + F p.
In the paper's case psi = pi/2, so the nose points along +y (NED), i.e. along -y in the
viewer.

All quaternions are w-first (w, x, y, z), as in ``viser.transforms.SO3``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "COLORS",
    "CameraFraming",
    "NodeSpec",
    "Pose",
    "SceneFrames",
    "camera_framing",
    "euler_to_matrix",
    "even_indices",
    "extent_points",
    "fit_camera",
    "matrix_to_quat_wxyz",
    "ned_to_zup_position",
    "ned_to_zup_rotation",
    "outline_frames",
    "run_nodes",
    "scene_frames",
    "scene_nodes",
]

RGB = tuple[int, int, int]
FloatArray = NDArray[np.float64]

#: viser's default vertical field of view. The framing uses the narrower of the vertical
#: and horizontal angles: with both panels docked the 3D view is often portrait.
VIEWER_FOV = np.deg2rad(75.0)
#: The camera looks at the landing from here (z-up): the −y side, a little from +x and
#: above, as :func:`scene_model.camera_framing`.
VIEW_DIRECTION = (0.35, -1.0, 0.5)
#: Half the quadrotor's span plus a little: the margin around every framed point (m).
FRAME_PAD = 0.35
#: Fraction of the view left free around the framed points.
FRAME_MARGIN = 0.06
#: Samples used for the static nodes (trail, grid, track extent) and the camera framing.
#: 1000 over a 60 s run are 60 ms apart: the plate's turning points are then missed by at
#: most A(1 − cos(ω · 30 ms)) ≈ 0.4 mm, far inside the 5 cm track steps and the framing's
#: 35 cm pad; each new run maps them (rotations included), so fewer is cheaper per change.
OUTLINE_POINTS = 1000

#: Colour (0-255 RGB) and width in screen pixels of the lines, by node name.
LINE_STYLES: dict[str, tuple[tuple[int, int, int], float]] = {
    "/trail": ((20, 90, 230), 3.0),
    "/orbit": ((0, 150, 60), 4.0),
}

#: Colours (0-255 RGB) of the nodes that are not meshes.
COLORS: dict[str, RGB] = {
    "ground": (200, 200, 200),
    "trail": (40, 120, 255),
    "orbit": (20, 180, 90),
}

# Defaults of meshes.platform(); the committed platform.glb is built with them, so the
# platform node only asks for an in-memory rebuild when a scene differs (kept in sync by
# a test, because importing meshes here would pull trimesh into every backend).
_ASSET_PLATE_SIZE = 0.5
_ASSET_PLATE_HEIGHT = 0.75
# Footprint of the rover along x (chassis 0.44 m) and half the quadrotor's span (0.3 m):
# margins for the track length and the camera framing.
_ROVER_LENGTH = 0.44
_MESH_RADIUS = 0.35

# F = diag(1, -1, -1) as a sign vector; F R F is R * outer(f, f) elementwise.
_F = np.array([1.0, -1.0, -1.0])
_FF = np.outer(_F, _F)


def even_indices(n: int, k: int) -> NDArray[np.intp]:
    """At most ``k`` (≥ 2) evenly spaced indices into ``n`` samples, first and last kept.

    How every view thins a run (the trail, the outline frames, the charts): the picked
    samples are the run's own numbers, nothing is averaged.
    """
    if k < 2:
        raise ValueError(f"at least 2 indices are needed to keep the first and last, got {k}")
    if n <= k:
        return np.arange(max(n, 0))
    return np.unique(np.linspace(0, n - 1, k).round().astype(np.intp))


def ned_to_zup_position(p: ArrayLike) -> FloatArray:
    """p -> F p = (x, -y, -z) on (3,) or (N, 3) NED positions (ERRATA item 10)."""
    p = np.asarray(p, dtype=float)
    if p.shape[-1] != 3:
        raise ValueError(f"positions must have 3 components on the last axis, got {p.shape}")
    return p * _F


def ned_to_zup_rotation(Rm: ArrayLike) -> FloatArray:
    """R -> F R F on (3, 3) or (N, 3, 3) NED rotations (ERRATA item 10)."""
    Rm = np.asarray(Rm, dtype=float)
    if Rm.shape[-2:] != (3, 3):
        raise ValueError(f"rotations must be (..., 3, 3), got {Rm.shape}")
    return Rm * _FF


def euler_to_matrix(phi: ArrayLike, theta: ArrayLike, psi: ArrayLike) -> FloatArray:
    """R_b = Rz(psi) Ry(theta) Rx(phi), the paper's (24); broadcasts, returns (..., 3, 3)."""
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi, theta, psi)))
    sf, cf = np.sin(phi), np.cos(phi)
    st, ct = np.sin(theta), np.cos(theta)
    sp, cp = np.sin(psi), np.cos(psi)
    R = np.empty((*phi.shape, 3, 3))
    R[..., 0, 0] = ct * cp
    R[..., 0, 1] = sf * st * cp - cf * sp
    R[..., 0, 2] = cf * st * cp + sf * sp
    R[..., 1, 0] = ct * sp
    R[..., 1, 1] = sf * st * sp + cf * cp
    R[..., 1, 2] = cf * st * sp - sf * cp
    R[..., 2, 0] = -st
    R[..., 2, 1] = sf * ct
    R[..., 2, 2] = cf * ct
    return R


def matrix_to_quat_wxyz(Rm: ArrayLike) -> FloatArray:
    """Unit quaternions (w, x, y, z) of rotation matrices (..., 3, 3), with w >= 0.

    Shepperd's method: of the four quantities 4w², 4x², 4y², 4z² it divides by the
    largest, so it stays accurate near 180° turns where the trace formula loses digits.
    """
    R = np.asarray(Rm, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"rotations must be (..., 3, 3), got {R.shape}")
    r00, r11, r22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    a = R[..., 2, 1] - R[..., 1, 2]  # 4 w x
    b = R[..., 0, 2] - R[..., 2, 0]  # 4 w y
    c = R[..., 1, 0] - R[..., 0, 1]  # 4 w z
    d = R[..., 0, 1] + R[..., 1, 0]  # 4 x y
    e = R[..., 0, 2] + R[..., 2, 0]  # 4 x z
    f = R[..., 1, 2] + R[..., 2, 1]  # 4 y z
    diag = np.stack(
        [1 + r00 + r11 + r22, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22],
        axis=-1,
    )  # 4 w², 4 x², 4 y², 4 z²
    # Row k of this symmetric matrix is 4 q_k q.
    M = np.stack(
        [
            np.stack([diag[..., 0], a, b, c], axis=-1),
            np.stack([a, diag[..., 1], d, e], axis=-1),
            np.stack([b, d, diag[..., 2], f], axis=-1),
            np.stack([c, e, f, diag[..., 3]], axis=-1),
        ],
        axis=-2,
    )
    k = np.argmax(diag, axis=-1)[..., None, None]
    row = np.take_along_axis(M, np.broadcast_to(k, (*k.shape[:-1], 4)), axis=-2)[..., 0, :]
    q = row / np.linalg.norm(row, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def _readonly(a: ArrayLike, shape: tuple[int, ...] | None = None) -> FloatArray:
    out = np.array(a, dtype=float)  # a copy, so freezing never touches the caller's array
    if shape is not None and out.shape != shape:
        raise ValueError(f"expected shape {shape}, got {out.shape}")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Pose:
    """A z-up pose: ``position`` (3,) in metres and ``wxyz`` (4,) a unit quaternion."""

    position: FloatArray
    wxyz: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _readonly(self.position, (3,)))
        object.__setattr__(self, "wxyz", _readonly(self.wxyz, (4,)))


_IDENTITY_WXYZ = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, eq=False)
class SceneFrames:
    """Poses of the moving nodes for every sample, already in the z-up viewer frame.

    ``time`` (N,) non-decreasing; ``quadrotor_positions`` (N, 3); ``quadrotor_wxyz``
    (N, 4), made sign-continuous in time so interpolating neighbours never takes the long
    way round; ``platform_positions`` (N, 3), the centre of the plate's top surface;
    ``plate_altitude`` its mean height above the ground; ``platform_wxyz`` (N, 4) the deck's
    roll and pitch (None: level, the paper's plate). Build it with :func:`scene_frames`.
    The arrays are read-only.
    """

    time: FloatArray
    quadrotor_positions: FloatArray
    quadrotor_wxyz: FloatArray
    platform_positions: FloatArray
    plate_altitude: float
    platform_wxyz: FloatArray | None = None

    def __post_init__(self) -> None:
        n = len(self.time)
        if n == 0:
            raise ValueError("a scene needs at least one sample")
        object.__setattr__(self, "time", _readonly(self.time, (n,)))
        object.__setattr__(self, "quadrotor_positions", _readonly(self.quadrotor_positions, (n, 3)))
        object.__setattr__(self, "quadrotor_wxyz", _readonly(self.quadrotor_wxyz, (n, 4)))
        object.__setattr__(self, "platform_positions", _readonly(self.platform_positions, (n, 3)))
        wxyz = (np.tile(_IDENTITY_WXYZ, (n, 1)) if self.platform_wxyz is None
                else self.platform_wxyz)
        object.__setattr__(self, "platform_wxyz", _readonly(wxyz, (n, 4)))
        if np.any(np.diff(self.time) < 0):
            raise ValueError("time must be non-decreasing (index_at bisects it)")

    def __len__(self) -> int:
        return len(self.time)

    def index_at(self, time: float) -> int:
        """Index of the last sample at or before playback ``time``, clamped to [0, N-1]."""
        i = int(np.searchsorted(self.time, time, side="right")) - 1
        return min(max(i, 0), len(self.time) - 1)

    def quadrotor_pose(self, i: int) -> Pose:
        return Pose(self.quadrotor_positions[i], self.quadrotor_wxyz[i])

    def platform_pose(self, i: int) -> Pose:
        return Pose(self.platform_positions[i], self.platform_wxyz[i])


def scene_frames(
    t: ArrayLike, state: ArrayLike, platform_x: ArrayLike, plate_altitude: float,
    platform_y: ArrayLike | None = None, platform_z: ArrayLike | None = None,
    deck_attitude: ArrayLike | None = None,
) -> SceneFrames:
    """Z-up poses of the quadrotor and the platform from a simulated run.

    ``t`` (N,), ``state`` (N, 12) ordered x y z phi theta psi and their rates in the
    paper's NED-like frame, ``platform_x`` (N,) = lambda*(t), and ``plate_altitude`` the
    plate's positive altitude (0.75 for the paper, i.e. z = -0.75; ERRATA item 10).
    ``platform_y`` (N,) = lambda_y*(t), the plate's sideways motion in the paper's frame
    (None: the paper's plate, on y = 0); the z-up frame shows it at -lambda_y*. The
    plate's top is placed exactly at that altitude, which is
    where the paper lands the vehicle's centre of mass; the skids reach
    ``meshes.SKID_DEPTH`` below it, so they dip that far into the plate at touchdown.
    ``platform_z`` (N,) heaves the deck above that altitude and ``deck_attitude`` (N, 2)
    rolls and pitches it, rad, in the paper's frame (docs/deck.md).
    """
    t = np.asarray(t, dtype=float)
    state = np.asarray(state, dtype=float)
    platform_x = np.asarray(platform_x, dtype=float)
    n = t.shape[0] if t.ndim == 1 else -1
    if t.ndim != 1 or state.shape != (n, 12) or platform_x.shape != (n,):
        raise ValueError(
            "expected t (N,), state (N, 12), platform_x (N,); got "
            f"{t.shape}, {state.shape}, {platform_x.shape}"
        )
    plate_altitude = float(plate_altitude)
    if not plate_altitude > 0:
        raise ValueError(
            f"plate_altitude is the positive height above the ground (0.75 for z = -0.75), "
            f"got {plate_altitude}"
        )
    positions = ned_to_zup_position(state[:, :3])
    R = ned_to_zup_rotation(euler_to_matrix(state[:, 3], state[:, 4], state[:, 5]))
    q = matrix_to_quat_wxyz(R)
    if n > 1:
        # q and -q are the same rotation; flip to keep neighbours in one hemisphere.
        flips = np.einsum("ij,ij->i", q[1:], q[:-1]) < 0
        sign = np.cumprod(np.where(flips, -1.0, 1.0))
        q[1:] *= sign[:, None]
    if platform_y is None:
        lateral = np.zeros(n)
    else:
        lateral = -np.asarray(platform_y, dtype=float)   # NED y ↦ z-up −y (ERRATA 10)
        if lateral.shape != (n,):
            raise ValueError(f"expected platform_y (N,) = ({n},); got {lateral.shape}")
    heave = np.zeros(n) if platform_z is None else np.asarray(platform_z, dtype=float)
    platform = np.column_stack([platform_x, lateral, plate_altitude + heave])
    deck_q = None
    if deck_attitude is not None:
        att = np.asarray(deck_attitude, dtype=float).reshape(n, 2)
        deck_q = matrix_to_quat_wxyz(ned_to_zup_rotation(
            euler_to_matrix(att[:, 0], att[:, 1], np.zeros(n))))
    return SceneFrames(t, positions, q, platform, plate_altitude, deck_q)


def run_frames(run: Any, idx: Any = slice(None)) -> SceneFrames:
    """:func:`scene_frames` of the samples ``idx`` of ``run`` (a :class:`pipeline.Run`),
    with the plate's every axis: x, y, heave, roll and pitch."""
    return scene_frames(run.t[idx], run.state[idx], run.platform_x[idx],
                        run.scenario.task.landing_altitude, run.platform_y[idx],
                        run.platform_z[idx], run.deck_attitude[idx])


@dataclass(frozen=True, eq=False)
class NodeSpec:
    """One scene node, by scene-tree name, and what a backend has to draw for it.

    kind "mesh": the GLB ``meshes.load_asset(asset, **params)`` (empty ``params``: the
    committed file). kind "grid": a ground grid in the xy plane with ``params`` width,
    height, cell_size. kind "polyline": ``points`` (K, 3) in the z-up frame, joined in
    order, ``thickness`` metres wide. ``dynamic`` nodes take their pose from
    :class:`SceneFrames` at every step; ``position``/``wxyz`` are the initial pose.
    """

    name: str
    kind: Literal["mesh", "grid", "polyline"]
    asset: str | None = None
    params: Mapping[str, float] = field(default_factory=dict)
    points: FloatArray | None = None
    color: RGB | None = None
    thickness: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wxyz: tuple[float, float, float, float] = _IDENTITY_WXYZ
    dynamic: bool = False

    def __post_init__(self) -> None:
        if self.points is not None:
            object.__setattr__(self, "points", _readonly(self.points))
        object.__setattr__(self, "params", dict(self.params))


def _tuple3(a: ArrayLike) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in np.asarray(a, dtype=float))
    return (x, y, z)


def _tuple4(a: ArrayLike) -> tuple[float, float, float, float]:
    w, x, y, z = (float(v) for v in np.asarray(a, dtype=float))
    return (w, x, y, z)


#: The vehicle's path is framed only within this distance (m) of the plate's mean
#: position: a run that diverges reaches 1e7 m in its last samples (paper-far-start), and
#: framing that would shrink the landing to a point and the ground grid to 1e8 cells.
FRAME_LIMIT = 8.0


def extent_points(frames: SceneFrames) -> FloatArray:
    """Points the view must contain: the vehicle's path (within :data:`FRAME_LIMIT` of the
    plate) and the platform down to the ground."""
    ground = frames.platform_positions * (1.0, 1.0, 0.0)
    centre = frames.platform_positions.mean(axis=0)
    near = np.linalg.norm(frames.quadrotor_positions - centre, axis=1) <= FRAME_LIMIT
    return np.concatenate([frames.quadrotor_positions[near], frames.platform_positions,
                           ground])


def scene_nodes(
    frames: SceneFrames,
    *,
    amplitude: float | None = None,
    orbit_altitude: float | None = None,
    plate_size: float = _ASSET_PLATE_SIZE,
    trail_max_points: int = 2000,
    orbit_range: tuple[float, float] | None = None,
    platform_asset: str = "platform",
) -> tuple[NodeSpec, ...]:
    """The scene's nodes: /ground, /track, /platform, /orbit, /trail, /quadrotor.

    /orbit is the orbit the vehicle has to lock onto, drawn in space: x in [-A, A] on
    y = 0 at ``orbit_altitude``. ``amplitude`` A defaults to max |platform_x| (A_lambda
    when the run covers a period) and ``orbit_altitude`` to the vehicle's first altitude
    (the hover altitude, 2 m in the paper). ``orbit_range`` (λ_min, λ_max) replaces
    [-A, A] for a plate with harmonics, whose motion is not symmetric about 0. /trail is
    the vehicle's whole path, thinned evenly to at most ``trail_max_points`` (first and
    last kept); a backend that draws the trail up to the playback time can slice
    ``frames.quadrotor_positions`` instead. ``platform_asset`` is the rover's "platform",
    or for a moving deck (:func:`deck_asset`) "deck_pad" or a ship's hull.
    """
    if trail_max_points < 2:
        raise ValueError("trail_max_points must be at least 2")
    n = len(frames)
    px = frames.platform_positions[:, 0]
    A = float(np.max(np.abs(px))) if amplitude is None else float(amplitude)
    h = float(frames.quadrotor_positions[0, 2]) if orbit_altitude is None else orbit_altitude
    o_lo, o_hi = (-A, A) if orbit_range is None else map(float, orbit_range)

    lo, hi = float(px.min()), float(px.max())
    track_length = hi - lo + _ROVER_LENGTH + 0.4
    # Ground grid: covers everything with a 1 m margin, whole metres, centre on the cells.
    pts = extent_points(frames)
    cell = 0.25
    centre = np.round((pts.min(axis=0) + pts.max(axis=0)) / 2 / cell) * cell
    half = np.max(np.abs(pts - centre), axis=0) + 1.0
    width, height = (float(2 * np.ceil(v)) for v in half[:2])

    platform_params: dict[str, float] = {}
    if platform_asset != "platform":
        platform_params = {"plate_size": plate_size}
    elif plate_size != _ASSET_PLATE_SIZE or frames.plate_altitude != _ASSET_PLATE_HEIGHT:
        platform_params = {"plate_size": plate_size, "height": frames.plate_altitude}

    keep = even_indices(n, trail_max_points)
    first_quad, first_platform = frames.quadrotor_pose(0), frames.platform_pose(0)
    return (
        NodeSpec(
            "/ground",
            "grid",
            params={"width": width, "height": height, "cell_size": cell},
            color=COLORS["ground"],
            position=(float(centre[0]), float(centre[1]), 0.0),
        ),
        NodeSpec(
            "/track",
            "mesh",
            asset="track",
            params={"length": track_length},
            position=((lo + hi) / 2, 0.0, 0.0),
        ),
        NodeSpec(
            "/platform",
            "mesh",
            asset=platform_asset,
            params=platform_params,
            position=_tuple3(first_platform.position),
            wxyz=_tuple4(first_platform.wxyz),
            dynamic=True,
        ),
        NodeSpec(
            "/orbit",
            "polyline",
            points=np.array([[o_lo, 0.0, h], [o_hi, 0.0, h]]),
            color=COLORS["orbit"],
            thickness=0.012,
        ),
        NodeSpec(
            "/trail",
            "polyline",
            points=frames.quadrotor_positions[keep],
            color=COLORS["trail"],
            thickness=0.008,
        ),
        NodeSpec(
            "/quadrotor",
            "mesh",
            asset="quadrotor",
            position=_tuple3(first_quad.position),
            wxyz=_tuple4(first_quad.wxyz),
            dynamic=True,
        ),
    )


class CameraFraming(NamedTuple):
    """A z-up camera: where it is, what it looks at, which way is up."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)


def camera_framing(
    frames: SceneFrames,
    *,
    fov: float = np.deg2rad(60.0),
    direction: ArrayLike = (0.35, -1.0, 0.5),
) -> CameraFraming:
    """A camera that shows the whole landing: every vehicle position and the platform's
    travel, down to the ground under it.

    It looks at the centre of their bounding box from ``direction`` (z-up; the default
    is from the -y side, where the paper's vehicle points its nose, a little from +x and
    above) at the distance where a sphere around all of it, padded by the mesh size,
    fits in a cone of full angle ``fov``. Pass the viewer's narrower field of view
    (viser's default vertical one is 75°).
    """
    if not 0 < fov < np.pi:
        raise ValueError(f"fov must be in (0, pi) radians, got {fov}")
    u = np.asarray(direction, dtype=float)
    if u.shape != (3,) or not np.linalg.norm(u) > 0:
        raise ValueError(f"direction must be a non-zero 3-vector, got {direction!r}")
    u = u / np.linalg.norm(u)
    pts = extent_points(frames)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    radius = float(np.max(np.linalg.norm(pts - centre, axis=1))) + _MESH_RADIUS
    distance = radius / np.sin(fov / 2)
    return CameraFraming(_tuple3(centre + distance * u), _tuple3(centre))


def outline_frames(run: Any, points: int = OUTLINE_POINTS) -> SceneFrames:
    """Z-up poses of evenly spaced samples of ``run`` (a :class:`pipeline.Run`): enough for
    the trail, the extents and the camera."""
    return run_frames(run, even_indices(len(run.t), points))



def fit_camera(points: np.ndarray, *, aspect: float, offset: float = 0.0,
               fov: float = VIEWER_FOV, direction: Any = VIEW_DIRECTION,
               pad: float = FRAME_PAD, margin: float = FRAME_MARGIN) -> CameraFraming:
    """The closest camera along ``direction`` that shows every point (padded by ``pad``).

    The view is a window of width/height ``aspect`` whose centre sits ``offset`` half
    heights right of the canvas centre (the docked panels cover the canvas' sides);
    ``fov`` is the canvas' vertical field of view. Unlike a bounding sphere this fits the
    projected points themselves, so a tall, narrow landing fills a tall, narrow view.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    u = np.asarray(direction, dtype=float)
    u = u / np.linalg.norm(u)
    f = -u
    r = np.cross(f, (0.0, 0.0, 1.0))
    r /= np.linalg.norm(r)
    c = np.cross(r, f)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    tv = math.tan(fov / 2)
    half_h = tv / (1 + margin)                 # vertical half-extent, as a tangent
    half_w = tv * aspect / (1 + margin)        # horizontal half-extent of the window
    o = offset * tv                            # window centre, as a tangent
    rel = pts - centre
    x, y, z = rel @ r, rel @ c, rel @ f
    # The camera sits at distance d along u: a point's depth is d + z, and each edge of the
    # window bounds it linearly in d, so the closest camera is the largest of the bounds
    # (x + o d ± pad within (o ± half_w)(d + z), |y| + pad within half_h (d + z), and a
    # depth of at least pad + 5 cm), in closed form over all the points at once.
    d = float(max(
        np.max((x + pad - (o + half_w) * z) / half_w),
        np.max((pad - x + (o - half_w) * z) / half_w),
        np.max((np.abs(y) + pad) / half_h - z),
        np.max(pad + 0.05 - z) * (1 + 1e-9) + 1e-9,
        0.0))
    look_at = centre - o * d * r
    position = look_at + d * u
    return CameraFraming(tuple(float(v) for v in position),  # type: ignore[arg-type]
                         tuple(float(v) for v in look_at))  # type: ignore[arg-type]

def run_nodes(run: Any, frames: SceneFrames, trail_max_points: int) -> tuple[NodeSpec, ...]:
    """:func:`scene_nodes` of ``run`` (a :class:`pipeline.Run`) from its ``frames``: the
    plate's amplitude and size, the hover altitude and, with harmonics, the realized
    orbit's range, which the inverse design places exactly at λ*'s minimum and maximum
    (docs/harmonics.md)."""
    p = run.scenario.platform
    real = run.design.diagnostics.get("realization")
    return scene_nodes(
        frames,
        amplitude=p.amplitude,
        orbit_range=None if real is None else (real.tilt.lo, real.tilt.hi),
        orbit_altitude=run.scenario.task.start_altitude,
        plate_size=run.scenario.task.plate_size,
        trail_max_points=trail_max_points,
        platform_asset=deck_asset(run.scenario),
    )


def deck_asset(scenario: Any) -> str:
    """The mesh of the plate: the rover's "platform" for the paper's plate, the hull of
    ``sea.vessel`` at sea, the pad alone ("deck_pad") for a deck that heaves or tilts
    (a rover lifted off its rails would mislead; docs/deck.md)."""
    from . import deck_motion

    if deck_motion.sea_on(scenario):
        return f"ship_{scenario.sea.vessel}"
    return "deck_pad" if deck_motion.moves(scenario) else "platform"
