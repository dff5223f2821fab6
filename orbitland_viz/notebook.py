"""The run's 3D landing in a Jupyter notebook, on meshcat.

One description, two backends: what is drawn comes from :mod:`orbitland_viz.scene_model`
(the nodes, their colours, the z-up poses of every frame), exactly as the viser dashboard
draws it; this module only translates it to meshcat:

- mesh nodes: meshcat cannot load GLB, so each part of the trimesh scene built by
  ``meshes.quadrotor()`` / ``platform()`` / ``track()`` (the same builders behind the
  GLB assets) becomes a ``TriangularMeshGeometry`` with a ``MeshLambertMaterial`` of
  the part's colour, under the node's path;
- the ground grid and the polylines (orbit, trail) become ``LineSegments`` / ``Line``;
- the vehicle and the platform move through a ``meshcat.animation.Animation`` whose
  frame k is the run at time k/fps (decimated: the last sample at or before it), with
  the poses of :func:`scene_model.scene_frames`. meshcat's world is z-up like the
  scene model, so poses go in unchanged.

:func:`static_html` needs no server: meshcat's ``Visualizer`` talks to a window object,
and :class:`RecordingWindow` stands in for the ZMQ server process, keeping the scene tree
the way meshcat's server does and producing the same offline HTML as the server's
``get_scene`` (meshcat's viewer script inlined, the commands as ``data:`` URLs), so the
file has no external URL. :func:`show` displays that HTML inline in a notebook (an
``<iframe srcdoc>``, which works with remote kernels too), or draws into a live
``meshcat.Visualizer`` you pass.

meshcat (with zmq, tornado and IPython) is imported inside the functions only.
"""

from __future__ import annotations

import base64
from typing import Any

import numpy as np

from . import meshes, scene_model
from .pipeline import Run
from .replay import playback_indices
from .scene_model import NodeSpec, SceneFrames

__all__ = [
    "DEFAULT_FPS",
    "RecordingWindow",
    "animation",
    "draw",
    "node_specs",
    "pose_matrix",
    "quat_to_matrix",
    "replay_frames",
    "show",
    "static_html",
]

DEFAULT_FPS = 20.0
#: As the dashboard: evenly spaced samples for the static nodes, trail thinned to this.
OUTLINE_POINTS = 3000
TRAIL_MAX_POINTS = 1500
#: meshcat's default vertical field of view (degrees); a notebook cell is wide.
MESHCAT_FOV = 75.0
#: meshcat's root path; node "/quadrotor" is drawn at "/meshcat/quadrotor".
ROOT = "meshcat"


def _import_meshcat() -> Any:
    """``import meshcat``, lazily; its server module warns about a pyzmq < 17 shim."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="meshcat")
        warnings.filterwarnings("ignore", message=".*zmq.eventloop.ioloop is deprecated.*")
        import meshcat
    return meshcat


def quat_to_matrix(wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4), w first."""
    q = np.asarray(wxyz, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = (q[..., i] for i in range(4))
    R = np.empty((*q.shape[:-1], 3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def pose_matrix(position: Any, wxyz: Any) -> np.ndarray:
    """The 4×4 homogeneous transform of a z-up pose."""
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.asarray(wxyz, dtype=float))
    T[:3, 3] = np.asarray(position, dtype=float)
    return T


def _frames_at(run: Run, idx: np.ndarray) -> SceneFrames:
    return scene_model.run_frames(run, idx)


def node_specs(run: Run) -> tuple[NodeSpec, ...]:
    """The run's scene nodes, as the dashboard's SceneView builds them
    (:func:`scene_model.run_nodes`: with harmonics the realized orbit's range, on a moving
    deck its pad or hull)."""
    outline = _frames_at(run, scene_model.even_indices(len(run.t), OUTLINE_POINTS))
    return scene_model.run_nodes(run, outline, TRAIL_MAX_POINTS)


def replay_frames(run: Run, fps: float = DEFAULT_FPS) -> tuple[np.ndarray, SceneFrames]:
    """(frame times, z-up poses at those frames): the samples the animation shows."""
    times, idx = playback_indices(run.t, fps)
    return times, _frames_at(run, idx)


def _hex(rgb: Any) -> int:
    r, g, b = (int(c) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _mesh_parts(spec: NodeSpec) -> list[tuple[str, np.ndarray, np.ndarray, int]]:
    """(part name, vertices, faces, 0xRRGGBB) of a mesh node's trimesh parts."""
    assert spec.asset is not None
    scene = meshes.BUILDERS[spec.asset](**dict(spec.params))
    parts = []
    for name, geom in scene.geometry.items():
        colors = np.asarray(geom.visual.face_colors)
        parts.append((name, np.asarray(geom.vertices), np.asarray(geom.faces),
                      _hex(colors[0])))
    return parts


def _grid_segments(spec: NodeSpec) -> np.ndarray:
    """The grid's lines in its local frame as segment end points (2K, 3)."""
    w, h, cell = spec.params["width"], spec.params["height"], spec.params["cell_size"]
    xs = np.arange(-w / 2, w / 2 + 1e-9, cell)
    ys = np.arange(-h / 2, h / 2 + 1e-9, cell)
    pts = []
    for x in xs:
        pts += [(x, -h / 2, 0.0), (x, h / 2, 0.0)]
    for y in ys:
        pts += [(-w / 2, y, 0.0), (w / 2, y, 0.0)]
    return np.asarray(pts, dtype=np.float32)


def draw(vis: Any, run: Run, *, fps: float = DEFAULT_FPS, play: bool = True,
         repetitions: int = 1) -> Any:
    """Draw the run's scene into the meshcat ``vis`` and set its animation; returns it.

    ``vis`` is any ``meshcat.Visualizer`` (a live one, or one over a
    :class:`RecordingWindow`). Returns the ``meshcat.animation.Animation`` that was set.
    """
    _import_meshcat()
    import meshcat.geometry as g

    for spec in node_specs(run):
        node = vis[spec.name.strip("/")]
        if spec.kind == "mesh":
            for part, verts, faces, color in _mesh_parts(spec):
                node[part].set_object(g.TriangularMeshGeometry(verts, faces),
                                      g.MeshLambertMaterial(color=color))
        elif spec.kind == "grid":
            pts = _grid_segments(spec)
            node.set_object(g.LineSegments(g.PointsGeometry(pts.T),
                                           g.LineBasicMaterial(color=_hex(spec.color))))
        elif spec.kind == "polyline":
            assert spec.points is not None
            pts = np.asarray(spec.points, dtype=np.float32)
            node.set_object(g.Line(g.PointsGeometry(pts.T),
                                   g.LineBasicMaterial(color=_hex(spec.color))))
        else:  # pragma: no cover
            raise ValueError(f"unknown node kind {spec.kind!r}")
        node.set_transform(pose_matrix(spec.position, spec.wxyz))
    vis["/Grid"].set_property("visible", False)  # the scene brings its own ground grid
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.86, 0.87, 0.9])
    _frame_camera(vis, run)
    anim = animation(vis, run, fps=fps)
    vis.set_animation(anim, play=play, repetitions=repetitions)
    return anim


def _frame_camera(vis: Any, run: Run) -> None:
    """Point meshcat's camera as scene_model.camera_framing says (z-up world).

    meshcat 0.3's orbit controls always look at the world origin, so the scene root
    "/meshcat" is shifted by −look_at (a view offset: every node's pose relative to
    "/meshcat" stays the scene model's) and the camera is put at position − look_at. The
    camera object sits in a frame rotated to three.js's y-up axes, where z-up (x, y, z)
    is (x, z, −y).
    """
    outline = _frames_at(run, scene_model.even_indices(len(run.t), OUTLINE_POINTS))
    framing = scene_model.camera_framing(outline, fov=np.deg2rad(MESHCAT_FOV))
    target = np.asarray(framing.look_at)
    d = np.asarray(framing.position) - target
    shift = np.eye(4)
    shift[:3, 3] = -target
    vis[f"/{ROOT}"].set_transform(shift)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(d[0]), float(d[2]), float(-d[1])])


def animation(vis: Any, run: Run, *, fps: float = DEFAULT_FPS) -> Any:
    """A meshcat Animation moving /quadrotor and /platform through the run.

    Frame k is at time k/fps of the clip (``default_framerate = fps``), so the clip plays
    in real time; its pose is the run's last sample at or before that time.
    """
    _import_meshcat()
    from meshcat.animation import Animation

    _, frames = replay_frames(run, fps)
    anim = Animation(default_framerate=fps)
    for k in range(len(frames)):
        with anim.at_frame(vis, k) as frame:
            q = frames.quadrotor_pose(k)
            p = frames.platform_pose(k)
            frame["quadrotor"].set_transform(pose_matrix(q.position, q.wxyz))
            frame["platform"].set_transform(pose_matrix(p.position, p.wxyz))
    return anim


class RecordingWindow:
    """A meshcat window without a server: records the scene like meshcat's ZMQ server.

    ``commands`` keeps every lowered command in order (type, path, dict) for
    inspection; :meth:`get_scene` returns the offline HTML the server's ``get_scene``
    would.
    """

    def __init__(self) -> None:
        _import_meshcat()
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.commands: list[dict[str, Any]] = []
        self.web_url = None

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        self.commands.append(data)
        packed = umsgpack.packb(data)
        path = [p for p in data["path"].split("/") if p]
        node = find_node(self.tree, path)
        kind = data["type"]
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:       # a fresh tree, whose nodes make their children on demand
                self.tree = SceneTree()
        else:
            raise ValueError(f"RecordingWindow cannot replay meshcat command {kind!r}")

    def get_scene(self) -> str:
        """meshcat's standalone HTML (the ZMQ server's ``get_scene`` template)."""
        import os

        from meshcat.servers.tree import walk

        meshcat = _import_meshcat()
        viewer_root = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist")

        commands = []
        for node in walk(self.tree):
            for blob in ([node.object] if node.object is not None else []) + list(
                    node.properties) + ([node.transform] if node.transform is not None
                                        else []) + ([node.animation] if node.animation
                                                    is not None else []):
                commands.append(_command_js(blob))
        with open(os.path.join(viewer_root, "main.min.js"), encoding="utf-8") as f:
            main_js = f.read()
        return _HTML.format(mainminjs=main_js, commands="".join(commands))

    def open(self) -> RecordingWindow:  # pragma: no cover - nothing to open
        return self


def _command_js(data: bytes) -> str:
    # As meshcat.servers.zmqserver.create_command.
    return ('\nfetch("data:application/octet-binary;base64,{}")\n'
            "    .then(res => res.arrayBuffer())\n"
            "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n"
            ).format(base64.b64encode(data).decode("ascii"))


_HTML = """<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>orbitland: MeshCat replay</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            {commands}
        </script>
         <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""


def recording_visualizer() -> Any:
    """A ``meshcat.Visualizer`` over a fresh :class:`RecordingWindow` (no server)."""
    meshcat = _import_meshcat()
    return meshcat.Visualizer(window=RecordingWindow())


def static_html(run: Run, *, fps: float = DEFAULT_FPS, play: bool = True) -> str:
    """meshcat's offline HTML of the animated run (``Visualizer.static_html()``)."""
    vis = recording_visualizer()
    draw(vis, run, fps=fps, play=play)
    return vis.static_html()


def show(run: Run, vis: Any = None, *, fps: float = DEFAULT_FPS, height: int = 480) -> Any:
    """Show the animated run in a notebook cell.

    Without ``vis``: returns an ``IPython.display.HTML`` holding :func:`static_html` in
    an ``<iframe srcdoc>`` (no server; make it the cell's last expression or
    ``display()`` it). With a live ``meshcat.Visualizer`` ``vis``: draws into it and
    returns ``vis.jupyter_cell(height)``. Play, pause and scrub are in meshcat's
    "Animations" panel (top right).
    """
    from IPython.display import HTML

    if vis is not None:
        draw(vis, run, fps=fps)
        return vis.jupyter_cell(height=height)
    html = static_html(run, fps=fps)
    escaped = html.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(f'<div style="height: {int(height)}px; width: 100%; overflow: hidden; '
                f'resize: both"><iframe srcdoc="{escaped}" style="width: 100%; height: '
                f'100%; border: none"></iframe></div>')
