"""The 3D scene on viser, drawn from the backend-free description in :mod:`scene_model`.

Nodes are named after what they are: ``/quadrotor``, ``/platform``, ``/track``,
``/ground``, ``/trail`` and ``/orbit``; a pinned run adds ``/ghost/quadrotor`` (a
translucent copy that follows the pinned run's poses at the shared playback time) and
``/ghost/trail``. The display is z-up; the NED → z-up mapping p ↦ (x, −y, −z),
R ↦ F R F (ERRATA 10) lives in :mod:`orbitland_viz.scene_model`.

Look. viser's client keeps the 3D canvas at 5 % opacity until its default HDR
environment map is decoded and faded in; with software WebGL (headless Chromium) that can
take many seconds, and the scene looks washed out meanwhile. :func:`configure_lighting`
turns the environment map off and lights the scene with viser's default directional
lights plus a hemisphere light (sky white, ground grey), so the canvas is opaque at once
and the matte part colours read as painted. Lines are drawn in screen pixels
(:data:`LINE_STYLES`), so the trail and the orbit stay visible at any zoom.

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

import dataclasses
import functools
import math
import threading
from typing import Any

import numpy as np

from .. import meshes, scene_model
from ..meshes import load_asset
from ..pipeline import Run
from ..scene_model import (  # noqa: F401 (re-exported: the dashboard's camera is the video's)
    FRAME_MARGIN,
    FRAME_PAD,
    LINE_STYLES,
    OUTLINE_POINTS,
    VIEW_DIRECTION,
    VIEWER_FOV,
    CameraFraming,
    NodeSpec,
    SceneFrames,
    extent_points,
    fit_camera,
    outline_frames,
)

#: Assumed viewport width/height until a client reports its own.
DEFAULT_ASPECT = 0.75
#: Points of the trail. 600 evenly spaced samples of a 60 s run put ~50 on each turn of the
#: 5 s orbit, a chord error of ~1 mm at its 0.5 m radius, below a pixel at any framing; with
#: software WebGL (headless Chromium, CI) the 3 px screen-space lines cost about linearly in
#: segments and 1500 of them halved the frame rate during playback.
TRAIL_MAX_POINTS = 600
TRACK_STEP = 0.05

#: The ghost of a pinned run: colour of its tint and trail, and its opacity.
GHOST_RGB = (140, 60, 200)
GHOST_TRAIL_RGB = (175, 120, 225)
GHOST_TRAIL_PX = 2.5
GHOST_OPACITY = 0.45
GHOST_NODES = ("/ghost/quadrotor", "/ghost/trail")

@functools.lru_cache(maxsize=16)
def _glb(asset: str, params: tuple[tuple[str, float], ...]) -> bytes:
    # Meshes built in memory (other plate sizes, track lengths) take tens of ms with
    # trimesh; caching them keeps a back-and-forth slider cheap.
    return load_asset(asset, **dict(params))


@functools.lru_cache(maxsize=1)
def ghost_glb() -> bytes:
    """The quadrotor, tinted towards :data:`GHOST_RGB` and see-through."""
    return meshes.glb_bytes(meshes.tinted(meshes.quadrotor(), GHOST_RGB, 0.55),
                            opacity=GHOST_OPACITY)


def configure_lighting(scene: Any) -> None:
    """Opaque canvas at once, lit by directional lights and a hemisphere light."""
    scene.configure_environment_map(None)
    scene.configure_default_lights(True, cast_shadow=True)
    scene.add_light_hemisphere("/lights/sky", sky_color=(255, 255, 255),
                               ground_color=(120, 120, 130), intensity=1.4)


class PoseTrack:
    """Z-up poses of a run's samples, mapped one at a time when playback asks."""

    def __init__(self, run: Run) -> None:
        self.t = np.asarray(run.t, dtype=float)
        self._run = run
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
        return scene_model.run_frames(self._run, slice(i, i + 1))


def _segments(points: np.ndarray) -> np.ndarray:
    """A polyline (K, 3) as K-1 line segments (K-1, 2, 3), the shape viser draws."""
    pts = np.asarray(points, dtype=np.float32)
    return np.stack([pts[:-1], pts[1:]], axis=1)


def _as_drawn(spec: NodeSpec) -> NodeSpec:
    """``spec`` with the track's length in whole ``TRACK_STEP`` steps.

    The length follows the platform's travel, which differs in the last digits from run to
    run; in 5 cm steps the same mesh serves most runs (and its GLB cache hits).
    """
    if spec.kind != "mesh" or spec.asset != "track":
        return spec
    length = TRACK_STEP * math.ceil(spec.params["length"] / TRACK_STEP)
    return dataclasses.replace(spec, params={**spec.params, "length": length})


def _signature(spec: NodeSpec) -> tuple:
    """What a node draws: a new node is sent only when this changes.

    A mesh's pose is left out: when only that changes, the node is moved (a few bytes)
    instead of sending its GLB again, which the browser would parse and compile anew.
    A polyline's points are left out too: when only they change (the trail of a new run),
    the points of the drawn node are replaced (one message) instead of removing the node
    and sending a new one with its pose and visibility.
    """
    posed = spec.dynamic or spec.kind == "mesh"
    return (spec.kind, spec.asset, tuple(sorted(spec.params.items())), spec.color,
            spec.thickness, None if posed else spec.position,
            None if spec.points is None else spec.points.shape[1:])


class SceneView:
    """Owns the scene nodes; :meth:`show` for a new run, :meth:`set_pose` for playback."""

    def __init__(self, server: Any) -> None:
        self.server = server
        self.handles: dict[str, Any] = {}
        #: the cameras follow the deck (the Timeline's checkbox); where it was last drawn
        self._following = False
        self._deck_seen: np.ndarray | None = None
        self._signatures: dict[str, tuple] = {}
        self.framing: CameraFraming | None = None
        self._outline: SceneFrames | None = None
        self._ghost_track: PoseTrack | None = None
        #: By client id, the framing each connected client got for its reported view,
        #: which it keeps until its user moves the camera (.camera_framing).
        self.client_framings: dict[int, CameraFraming] = {}
        #: By client id, the last framing :meth:`frame_camera` sent it, whoever asked; the
        #: lock makes "is it still mine? then frame" one step against other framers.
        self.sent_framings: dict[int, CameraFraming] = {}
        self.framing_lock = threading.RLock()
        # Serializes node (re)creation against the playback thread's pose updates.
        self.lock = threading.RLock()
        configure_lighting(server.scene)

    def show(self, run: Run) -> PoseTrack:
        """Draw the static nodes of ``run``; returns its poses for the playback."""
        frames = outline_frames(run)
        track = PoseTrack(run)
        nodes = scene_model.run_nodes(run, frames, TRAIL_MAX_POINTS)
        with self.lock:
            for spec in map(_as_drawn, nodes):
                sig = _signature(spec)
                handle = self.handles.get(spec.name)
                if handle is None or self._signatures.get(spec.name) != sig:
                    self.handles[spec.name] = self._add(spec)
                    self._signatures[spec.name] = sig
                elif spec.kind == "mesh" and not spec.dynamic:
                    if not np.array_equal(handle.position, spec.position):
                        handle.position = spec.position
                    if not np.array_equal(handle.wxyz, spec.wxyz):
                        handle.wxyz = spec.wxyz
                elif spec.kind == "polyline" and spec.points is not None:
                    # viser skips points equal to those drawn (same shape, array_equal)
                    handle.points = _segments(spec.points)
            self._outline = frames
            self.framing = self.framing_for(DEFAULT_ASPECT)
            self.set_pose(track, 0)
        return track

    def _add(self, spec: NodeSpec) -> Any:
        scene = self.server.scene
        if spec.kind == "mesh":
            assert spec.asset is not None
            data = _glb(spec.asset, tuple(sorted(spec.params.items())))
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
            if spec.name in LINE_STYLES:
                color, px = LINE_STYLES[spec.name]
                return scene.add_line_segments(
                    spec.name, _segments(spec.points), color, thickness=px,
                    thickness_units="screen", position=spec.position)
            return scene.add_line_segments(
                spec.name, _segments(spec.points), spec.color, thickness=spec.thickness,
                position=spec.position,
            )
        raise ValueError(f"unknown node kind {spec.kind!r}")  # pragma: no cover

    # --- the ghost of a pinned run ------------------------------------------------------

    @property
    def ghost_track(self) -> PoseTrack | None:
        with self.lock:
            return self._ghost_track

    def show_ghost(self, run: Run) -> PoseTrack:
        """Draw ``run`` as the ghost: a translucent quadrotor and a faded trail."""
        frames = outline_frames(run, TRAIL_MAX_POINTS)
        track = PoseTrack(run)
        scene = self.server.scene
        with self.lock:
            if "/ghost/quadrotor" not in self.handles:
                self.handles["/ghost/quadrotor"] = scene.add_glb(
                    "/ghost/quadrotor", ghost_glb(), cast_shadow=False, receive_shadow=False)
            self.handles["/ghost/trail"] = scene.add_line_segments(
                "/ghost/trail", _segments(frames.quadrotor_positions), GHOST_TRAIL_RGB,
                thickness=GHOST_TRAIL_PX, thickness_units="screen")
            self._ghost_track = track
        return track

    def clear_ghost(self) -> None:
        """Remove the ghost's nodes."""
        with self.lock:
            for name in GHOST_NODES:
                handle = self.handles.pop(name, None)
                if handle is not None:
                    handle.remove()
            self._ghost_track = None

    def _set_ghost_pose(self, time: float) -> None:
        ghost, track = self.handles.get("/ghost/quadrotor"), self._ghost_track
        if ghost is None or track is None:
            return
        f = track.frame(track.index_at(time))
        ghost.position = f.quadrotor_positions[0]
        ghost.wxyz = f.quadrotor_wxyz[0]

    # --- playback -----------------------------------------------------------------------

    def set_pose(self, track: PoseTrack, i: int) -> None:
        """Move the quadrotor and the platform to sample ``i`` (z-up), and the ghost to
        the same time, in one atomic batch; with :meth:`follow_deck` on, every client's
        camera moves by the deck's displacement too."""
        with self.lock:
            quad = self.handles.get("/quadrotor")
            plat = self.handles.get("/platform")
            if quad is None or plat is None:
                return
            f = track.frame(i)
            with self.server.atomic():
                quad.position = f.quadrotor_positions[0]
                quad.wxyz = f.quadrotor_wxyz[0]
                plat.position = f.platform_positions[0]
                plat.wxyz = f.platform_wxyz[0]
                self._set_ghost_pose(float(track.t[i]))
            self._follow(np.asarray(f.platform_positions[0], dtype=float))

    def follow_deck(self, on: bool) -> None:
        """Let every client's camera follow the deck (keeping its offset to it), or not."""
        with self.lock:
            self._following = bool(on)
            self._deck_seen = None

    def _follow(self, deck: np.ndarray) -> None:
        if not self._following:
            return
        last = self._deck_seen
        self._deck_seen = deck
        if last is None:
            return
        shift = deck - last
        if not np.any(shift):
            return
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.look_at = np.asarray(client.camera.look_at) + shift
                client.camera.position = np.asarray(client.camera.position) + shift

    def framing_for(self, aspect: float, fov: float = VIEWER_FOV,
                    offset: float = 0.0) -> CameraFraming | None:
        """A camera showing the whole landing in a view of width/height ``aspect`` whose
        centre is ``offset`` half heights right of the canvas centre."""
        frames = self._outline
        if frames is None:
            return None
        return fit_camera(extent_points(frames), aspect=aspect, offset=offset, fov=fov)

    def frame_camera(self, client: Any, aspect: float | None = None,
                     offset: float = 0.0) -> CameraFraming | None:
        """Point a client's camera at the whole landing; the framing sent (None: no run)."""
        framing = self.framing_for(aspect or DEFAULT_ASPECT, offset=offset)
        if framing is None:
            return None
        with self.framing_lock:
            with client.atomic():
                client.camera.up_direction = framing.up
                client.camera.position = framing.position
                client.camera.look_at = framing.look_at
            self.sent_framings[client.client_id] = framing
        return framing
