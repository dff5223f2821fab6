"""The 3D scene on viser, drawn from the backend-free description in :mod:`scene_model`.

Nodes are named after what they are: ``/quadrotor``, ``/platform``, ``/track``,
``/ground``, ``/trail`` and ``/orbit``. The display is z-up; the NED → z-up mapping
p ↦ (x, −y, −z), R ↦ F R F (ERRATA 10) lives in :mod:`orbitland_viz.scene_model`.

A new result re-sends a node only when what it draws changed (its signature): the meshes
(tens of kB) are sent once, and a new run usually re-sends only the trail, the orbit line,
the ground grid and, when the amplitude changed, the track. Playback then moves two nodes.

Speed: mapping all 60001 samples of a run to z-up poses takes ~40 ms, a third of the
budget from a control change to the new view. Nothing needs them all at once: the static
nodes and the camera are built from ``OUTLINE_POINTS`` evenly spaced samples (first and
last kept), and :class:`PoseTrack` maps the one sample playback shows, on demand, with
the same :func:`scene_model.scene_frames`.
"""

from __future__ import annotations

import functools
import math
import threading
from typing import Any

import numpy as np

from .. import scene_model
from ..meshes import load_asset
from ..pipeline import Run
from ..scene_model import CameraFraming, NodeSpec, SceneFrames

#: viser's default vertical field of view. The framing uses the narrower of the vertical
#: and horizontal angles: with both panels docked the 3D view is often portrait.
VIEWER_FOV = np.deg2rad(75.0)
#: Assumed viewport width/height until a client reports its own.
DEFAULT_ASPECT = 0.75
TRAIL_MAX_POINTS = 1500
#: Samples used for the static nodes (trail, grid, track extent) and the camera framing.
OUTLINE_POINTS = 3000
TRACK_STEP = 0.05


@functools.lru_cache(maxsize=16)
def _glb(asset: str, params: tuple[tuple[str, float], ...]) -> bytes:
    # Meshes built in memory (other plate sizes, track lengths) take tens of ms with
    # trimesh; caching them keeps a back-and-forth slider cheap.
    return load_asset(asset, **dict(params))


def _even_indices(n: int, k: int) -> np.ndarray:
    if n <= k:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, k).round().astype(int))


class PoseTrack:
    """Z-up poses of a run's samples, mapped one at a time when playback asks."""

    def __init__(self, run: Run) -> None:
        self.t = np.asarray(run.t, dtype=float)
        self._state = run.state
        self._platform_x = run.platform_x
        self.plate_altitude = float(run.scenario.task.landing_altitude)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def end(self) -> float:
        return float(self.t[-1])

    def index_at(self, time: float) -> int:
        """The last sample at or before ``time``, clamped (as SceneFrames.index_at)."""
        i = int(np.searchsorted(self.t, time, side="right")) - 1
        return min(max(i, 0), len(self.t) - 1)

    def frame(self, i: int) -> SceneFrames:
        """Sample ``i`` alone, mapped NED → z-up by scene_model (ERRATA 10)."""
        sl = slice(i, i + 1)
        return scene_model.scene_frames(self.t[sl], self._state[sl], self._platform_x[sl],
                                        self.plate_altitude)


def outline_frames(run: Run, points: int = OUTLINE_POINTS) -> SceneFrames:
    """Z-up poses of evenly spaced samples of ``run``: enough for trail, extents, camera."""
    idx = _even_indices(len(run.t), points)
    return scene_model.scene_frames(run.t[idx], run.state[idx], run.platform_x[idx],
                                    run.scenario.task.landing_altitude)


def _segments(points: np.ndarray) -> np.ndarray:
    """A polyline (K, 3) as K-1 line segments (K-1, 2, 3), the shape viser draws."""
    pts = np.asarray(points, dtype=np.float32)
    return np.stack([pts[:-1], pts[1:]], axis=1)


def _signature(spec: NodeSpec) -> tuple:
    """What a node draws, without its pose: a new node is sent only when this changes."""
    pts = None if spec.points is None else spec.points.tobytes()
    return (spec.kind, spec.asset, tuple(sorted(spec.params.items())), pts, spec.color,
            spec.thickness, spec.position if not spec.dynamic else None)


class SceneView:
    """Owns the scene nodes; :meth:`show` for a new run, :meth:`set_pose` for playback."""

    def __init__(self, server: Any) -> None:
        self.server = server
        self.handles: dict[str, Any] = {}
        self._signatures: dict[str, tuple] = {}
        self.framing: CameraFraming | None = None
        self._outline: SceneFrames | None = None
        # Serializes node (re)creation against the playback thread's pose updates.
        self.lock = threading.RLock()

    def show(self, run: Run) -> PoseTrack:
        """Draw the static nodes of ``run``; returns its poses for the playback."""
        frames = outline_frames(run)
        track = PoseTrack(run)
        p = run.scenario.platform
        nodes = scene_model.scene_nodes(
            frames,
            amplitude=p.amplitude,
            orbit_altitude=run.scenario.task.start_altitude,
            plate_size=run.scenario.task.plate_size,
            trail_max_points=TRAIL_MAX_POINTS,
        )
        with self.lock:
            for spec in nodes:
                sig = _signature(spec)
                if self._signatures.get(spec.name) == sig and spec.name in self.handles:
                    continue
                self.handles[spec.name] = self._add(spec)
                self._signatures[spec.name] = sig
            self._outline = frames
            self.framing = self.framing_for(DEFAULT_ASPECT)
            self.set_pose(track, 0)
        return track

    def _add(self, spec: NodeSpec) -> Any:
        scene = self.server.scene
        if spec.kind == "mesh":
            assert spec.asset is not None
            params = dict(spec.params)
            if spec.asset == "track":
                # Its length follows the platform's travel, which differs in the last
                # digits from run to run; 5 cm steps let the mesh cache hit.
                params["length"] = TRACK_STEP * math.ceil(params["length"] / TRACK_STEP)
            data = _glb(spec.asset, tuple(sorted(params.items())))
            return scene.add_glb(spec.name, data, position=spec.position, wxyz=spec.wxyz)
        if spec.kind == "grid":
            return scene.add_grid(
                spec.name,
                width=spec.params["width"],
                height=spec.params["height"],
                cell_size=spec.params["cell_size"],
                section_size=1.0,
                position=spec.position,
                plane="xy",
            )
        if spec.kind == "polyline":
            assert spec.points is not None and spec.color is not None
            return scene.add_line_segments(
                spec.name, _segments(spec.points), spec.color, thickness=spec.thickness,
                position=spec.position,
            )
        raise ValueError(f"unknown node kind {spec.kind!r}")  # pragma: no cover

    def set_pose(self, track: PoseTrack, i: int) -> None:
        """Move the quadrotor and the platform to sample ``i`` (z-up), in one atomic batch."""
        quad = self.handles.get("/quadrotor")
        plat = self.handles.get("/platform")
        if quad is None or plat is None:
            return
        f = track.frame(i)
        with self.lock, self.server.atomic():
            quad.position = f.quadrotor_positions[0]
            quad.wxyz = f.quadrotor_wxyz[0]
            plat.position = f.platform_positions[0]

    def framing_for(self, aspect: float, fov: float = VIEWER_FOV) -> CameraFraming | None:
        """A camera showing the whole landing in a viewport of width/height ``aspect``."""
        frames = self._outline
        if frames is None:
            return None
        horizontal = 2 * math.atan(math.tan(fov / 2) * aspect)
        return scene_model.camera_framing(frames, fov=min(fov, horizontal))

    def frame_camera(self, client: Any, aspect: float | None = None) -> None:
        """Point a client's camera at the whole landing."""
        framing = self.framing_for(aspect or DEFAULT_ASPECT)
        if framing is None:
            return
        with client.atomic():
            client.camera.up_direction = framing.up
            client.camera.position = framing.position
            client.camera.look_at = framing.look_at
