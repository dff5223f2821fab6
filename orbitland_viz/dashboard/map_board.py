"""The design map as a board in the 3D view, where a click on a cell loads it.

viser 1.1's Plotly element sends no clicks back to Python, but its scene nodes do: a click
on a node arrives as a :class:`viser.SceneNodePointerEvent` with the click's ray in world
coordinates. So the Map tab can also show its map as an image in the 3D view, square to
the viewer's camera and filling most of its height, and a click on the image is a ray that
meets the board's plane at one point; where that point lies on the board names the cell.

The board's cells are blocks of pixels (row 0 = the largest y, as
:func:`orbitland_viz.map_picture.cell_colours` paints them) filling the pose's rectangle
exactly, so the cell under a point is arithmetic; strips above and below name the two
fields and their ranges (drawn into the image: viser's labels are faint grey on the light
background).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from viser.transforms import SO3

from .. import basin
from ..map_picture import cell_colours, mark
from ..maps import MapResult
from .camera_framing import view_aspect

#: The board's node, and its labels' prefix, in a client's scene.
BOARD_NODE = "/map_board"
#: How far in front of the camera the board floats, m (any distance works: the board is
#: sized from the camera's field of view), and the share of the view's height it fills.
DISTANCE = 2.0
FILL = 0.7
#: Pixels per cell of the board's image (nearest-neighbour blocks keep the cells sharp),
#: at least, and the least size of the cells' area, px.
CELL_PX = 12
MIN_PX = 300
#: The strips above and below the cells that name the two fields, and their text.
MARGIN_PX = 24
FONT_PX = 15
TEXT = (30, 30, 30)
#: The picked cell's ring (white, as on the Plotly map).
RING = (255, 255, 255)


@dataclass(frozen=True)
class BoardPose:
    """Where a board is: its centre, its unit right and up directions, its size (m)."""

    centre: np.ndarray
    right: np.ndarray
    up: np.ndarray
    width: float
    height: float

    @property
    def normal(self) -> np.ndarray:
        """Towards the viewer (right × up)."""
        return np.cross(self.right, self.up)

    def wxyz(self) -> tuple[float, float, float, float]:
        """The node's orientation. viser draws an image in OpenCV's convention (row 0 at
        local −y, columns along +x), so local x is ``right``, y is down the board and z
        points away from the viewer: the camera's own orientation."""
        R = np.column_stack([self.right, -self.up, -self.normal])
        return tuple(float(c) for c in SO3.from_matrix(R).wxyz)

    def point(self, u: float, v: float) -> np.ndarray:
        """The world point at board coordinates (u, v) ∈ [0, 1]² (0, 0: bottom left)."""
        return self.centre + (u - 0.5) * self.width * self.right + (v - 0.5) * self.height * self.up


def board_pose(camera_position: np.ndarray, camera_wxyz: np.ndarray, fov: float,
               aspect: float, cells: tuple[int, int]) -> BoardPose:
    """A board square to the camera, centred on its line of sight at :data:`DISTANCE`.

    viser reports the camera in OpenCV's convention (x right, y down, z forward) with
    ``fov`` the vertical field of view (rad); ``cells`` = (nx, ny) sets the aspect of the
    board, whose height is :data:`FILL` of the view's, or less where the view is narrow.
    """
    R = SO3(np.asarray(camera_wxyz, dtype=float)).as_matrix()
    right, down, forward = R[:, 0], R[:, 1], R[:, 2]
    view_h = 2.0 * DISTANCE * np.tan(0.5 * fov)
    nx, ny = cells
    height = FILL * view_h
    width = height * nx / ny
    if width > FILL * view_h * aspect:
        width = FILL * view_h * aspect
        height = width * ny / nx
    return BoardPose(np.asarray(camera_position, dtype=float) + DISTANCE * forward,
                     right, -down, float(width), float(height))


def cell_at(pose: BoardPose, cells: tuple[int, int], ray_origin: np.ndarray,
            ray_direction: np.ndarray) -> tuple[int, int] | None:
    """The (i, j) of the cell the ray meets (i along x, j along y), or None off the board."""
    o = np.asarray(ray_origin, dtype=float)
    d = np.asarray(ray_direction, dtype=float)
    n = pose.normal
    denom = float(d @ n)
    if abs(denom) < 1e-12:
        return None
    t = float((pose.centre - o) @ n) / denom
    if t <= 0:
        return None
    p = o + t * d - pose.centre
    u = float(p @ pose.right) / pose.width + 0.5
    v = float(p @ pose.up) / pose.height + 0.5
    if not (0.0 <= u <= 1.0 and 0.0 <= v <= 1.0):
        return None
    nx, ny = cells
    return min(int(u * nx), nx - 1), min(int(v * ny), ny - 1)


def cell_px(cells: tuple[int, int]) -> int:
    """Pixels per cell: the cells' area at least :data:`MIN_PX` on its longer side (at
    most 64 px a cell, :func:`orbitland_viz.basin.picture`'s bound)."""
    return min(64, max(CELL_PX, -(-MIN_PX // max(cells))))


def board_image(res: MapResult, metric: str, picked: tuple[int, int] | None,
                marker: tuple[float, float] | None = None) -> np.ndarray:
    """(2m + ny·px, nx·px, 3) uint8: a white strip of :data:`MARGIN_PX` = m above the
    cells naming y and its range, the cells as blocks of px pixels (:func:`cell_px`) with
    ``marker`` (default: the map's base setting) ringed as on the PNG map and the picked
    cell squared in white, and a strip below naming x."""
    from PIL import Image, ImageDraw, ImageFont

    px = cell_px(res.shape)
    cells = basin.picture(cell_colours(res, metric), res.x.values, res.y.values,
                          mark(res) if marker is None else marker, px)
    if picked is not None:
        i, j = picked
        r0, c0 = (res.shape[1] - 1 - j) * px, i * px
        block = cells[r0:r0 + px, c0:c0 + px]
        edge = max(2, px // 8)
        block[:edge], block[-edge:], block[:, :edge], block[:, -edge:] = RING, RING, RING, RING
    h, w = cells.shape[:2]
    im = Image.new("RGB", (w, h + 2 * MARGIN_PX), (255, 255, 255))
    im.paste(Image.fromarray(cells), (0, MARGIN_PX))
    draw = ImageDraw.Draw(im)
    x, y = res.x, res.y
    for text, top in ((f"y: {y.field}, {y.lo:.4g} to {y.hi:.4g}", 0),
                      (f"x: {x.field}, {x.lo:.4g} to {x.hi:.4g}", h + MARGIN_PX)):
        size = FONT_PX       # smaller where a long field name would not fit the width
        while size > 8 and draw.textlength(text, font=ImageFont.load_default(size=size)) > w - 4:
            size -= 1
        draw.text((2, top + (MARGIN_PX - size) // 2), text, fill=TEXT,
                  font=ImageFont.load_default(size=size))
    return np.asarray(im)


class MapBoards:
    """The boards shown, one per client that asked, each where that client's camera was.

    ``on_pick(cell)`` is called with the (i, j) of a clicked cell (a viser thread).
    """

    def __init__(self, on_pick: Callable[[tuple[int, int]], None]) -> None:
        self._on_pick = on_pick
        self._lock = threading.Lock()
        self._shown: dict[int, tuple[Any, BoardPose, Any, tuple[int, int]]] = {}

    def shown(self, client_id: int) -> bool:
        with self._lock:
            return client_id in self._shown

    def pose(self, client_id: int) -> BoardPose | None:
        with self._lock:
            entry = self._shown.get(client_id)
        return None if entry is None else entry[1]

    def show(self, client: Any, res: MapResult, metric: str,
             picked: tuple[int, int] | None,
             marker: tuple[float, float] | None = None) -> BoardPose:
        """Put the board in front of ``client``'s camera (again, if it was shown)."""
        cam = client.camera
        aspect = view_aspect(cam.image_width, cam.image_height)
        pose = board_pose(cam.position, cam.wxyz, cam.fov, aspect, res.shape)
        image = board_image(res, metric, picked, marker)
        # the image's strips lie beyond the cells' area, which is the pose's rectangle
        node = client.scene.add_image(
            BOARD_NODE, image, pose.width, pose.height * image.shape[0] / (
                image.shape[0] - 2 * MARGIN_PX), format="png", position=pose.centre,
            wxyz=pose.wxyz(), cast_shadow=False, receive_shadow=False)
        shape = res.shape

        @node.on_click
        def _(event: Any) -> None:
            cell = cell_at(pose, shape, event.ray_origin, event.ray_direction)
            if cell is not None:
                self._on_pick(cell)

        with self._lock:
            self._shown[client.client_id] = (client, pose, node, shape)
        return pose

    def update(self, res: MapResult | None, metric: str, picked: tuple[int, int] | None,
               marker: tuple[float, float] | None = None) -> None:
        """Repaint every board (same place); a map of another shape is shown again."""
        with self._lock:
            shown = list(self._shown.values())
        for client, _pose, node, shape in shown:
            if res is None:
                self.hide(client)
            elif res.shape != shape:
                self.show(client, res, metric, picked, marker)
            else:
                node.image = board_image(res, metric, picked, marker)

    def hide(self, client: Any) -> None:
        with self._lock:
            entry = self._shown.pop(client.client_id, None)
        if entry is not None:
            entry[2].remove()

    def forget(self, client_id: int) -> None:
        """A client left: nothing to remove from a scene that is gone."""
        with self._lock:
            self._shown.pop(client_id, None)
