"""An offscreen renderer: flat-shaded triangles and screen-space lines with a depth buffer.

What ``orbitland video`` draws its frames with. The dashboard's 3D view is three.js in
the browser; rendering it headless (Chromium with SwiftShader, a screenshot per frame)
costs far more than this machine's budget for a 450-frame video (see
``benchmarks/bench_video.py``). This module draws the same meshes, in the same colours,
through the same pinhole camera (the dashboard's :func:`scene_model.fit_camera` framing
and viser's 75° vertical field of view), with a real depth buffer, like WebGL does, in a
numba loop over pixels, at ``supersample``² samples per pixel for smooth edges.

Camera. A :class:`Camera` looks from ``position`` at ``look_at`` with ``up``; a world
point p has view coordinates (x, y, z) = ((p − c)·r, (p − c)·u, (p − c)·f) with f the
viewing direction, r = f × up normalized and u = r × f. Its pixel is
(W/2 + F x/z, H/2 − F y/z) with F = (H/2)/tan(fov/2): x to the right, y down, as images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Points closer to the camera than this (m) are clipped: the framing keeps everything
#: drawn at least FRAME_PAD (35 cm) in front of it.
NEAR = 0.05
#: Light: a directional light from above, behind the camera's right shoulder, plus an
#: ambient term (the dashboard's default lights and hemisphere light, approximately).
LIGHT_DIRECTION = np.array([0.35, -0.6, 1.0]) / np.linalg.norm([0.35, -0.6, 1.0])
AMBIENT = 0.58
DIFFUSE = 0.42
#: The light that casts the shadows on the ground: from above, behind and to the right of
#: the default view, so they fall towards the camera and to the left, as the dashboard's
#: shadow-casting directional light does.
SHADOW_LIGHT = np.array([0.45, 0.55, 1.0]) / np.linalg.norm([0.45, 0.55, 1.0])
SHADOW_RGB = (212, 212, 216)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera, z-up world; ``fov`` is the vertical field of view (radians)."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    width: int
    height: int
    fov: float
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def basis(self) -> NDArray[np.float64]:
        """Rows r, u, f: right, up and forward unit vectors."""
        f = np.subtract(self.look_at, self.position).astype(float)
        f /= np.linalg.norm(f)
        r = np.cross(f, self.up)
        r /= np.linalg.norm(r)
        return np.array([r, np.cross(r, f), f])

    @property
    def focal(self) -> float:
        """F = (H/2)/tan(fov/2), pixels per unit of x/z."""
        return self.height / 2 / math.tan(self.fov / 2)

    def view(self, points: ArrayLike) -> NDArray[np.float64]:
        """(..., 3) world points -> (..., 3) view coordinates (x right, y up, z depth)."""
        return (np.asarray(points, dtype=float) - self.position) @ self.basis().T

    def project(self, points: ArrayLike) -> NDArray[np.float64]:
        """(..., 3) world points -> (..., 2) pixel coordinates (x right, y down)."""
        v = self.view(points)
        z = v[..., 2]
        return np.stack([self.width / 2 + self.focal * v[..., 0] / z,
                         self.height / 2 - self.focal * v[..., 1] / z], axis=-1)


@dataclass(frozen=True)
class Mesh:
    """Triangles in the mesh's own frame: ``vertices`` (V, 3), ``faces`` (F, 3) indices,
    ``colors`` (F, 3) sRGB 0-255 per face."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    colors: NDArray[np.uint8]

    def triangles(self, rotation: ArrayLike | None = None,
                  translation: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """(F, 3, 3) world triangles under the pose p ↦ R p + t."""
        v = self.vertices if rotation is None else self.vertices @ np.asarray(rotation).T
        return (v + np.asarray(translation, dtype=float))[self.faces]


def mesh_of_scene(scene) -> Mesh:
    """One :class:`Mesh` of all the parts of a ``meshes`` builder's trimesh scene (every
    part has its placement baked in and a uniform sRGB face colour)."""
    verts, faces, colors, base = [], [], [], 0
    for geom in scene.geometry.values():
        verts.append(np.asarray(geom.vertices, dtype=float))
        faces.append(np.asarray(geom.faces, dtype=np.int64) + base)
        colors.append(np.asarray(geom.visual.face_colors)[:, :3].astype(np.uint8))
        base += len(geom.vertices)
    return Mesh(np.concatenate(verts), np.concatenate(faces), np.concatenate(colors))


def shade(triangles: NDArray[np.float64], colors: NDArray[np.uint8],
          camera: Camera) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """Cull the faces turned away from the camera and light the others (flat, Lambert).

    Returns the kept triangles and their lit colours.
    """
    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-12
    n = n[ok] / norm[ok, None]
    tri, col = triangles[ok], colors[ok]
    facing = np.einsum("ij,ij->i", n, tri.mean(axis=1) - camera.position) < 0
    n, tri, col = n[facing], tri[facing], col[facing]
    light = AMBIENT + DIFFUSE * np.clip(n @ LIGHT_DIRECTION, 0.0, 1.0)
    lit = np.clip(col * light[:, None], 0, 255).astype(np.uint8)
    return tri, lit


def line_triangles(points: ArrayLike, width_px: float, camera: Camera,
                   scale: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A polyline (K, 3) as screen-space quads ``width_px`` wide (as viser's
    ``thickness_units="screen"`` lines): (2(K−1), 3, 2) pixel triangles at ``scale`` times
    the camera's resolution and their (2(K−1), 3) depths. Segments are clipped to the near
    plane."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return np.empty((0, 3, 2)), np.empty((0, 3))
    v = camera.view(p)
    a, b = v[:-1], v[1:]
    za, zb = a[:, 2], b[:, 2]
    keep = (za > NEAR) | (zb > NEAR)
    a, b, za, zb = a[keep], b[keep], za[keep], zb[keep]
    # clip the end behind the near plane onto it
    for s, o, zs, zo in ((a, b, za, zb), (b, a, zb, za)):
        behind = zs <= NEAR
        if np.any(behind):
            k = ((NEAR - zs[behind]) / (zo[behind] - zs[behind]))[:, None]
            s[behind] = s[behind] + k * (o[behind] - s[behind])
    F = camera.focal * scale
    cx, cy = camera.width * scale / 2, camera.height * scale / 2

    def px(q):
        return np.stack([cx + F * q[:, 0] / q[:, 2], cy - F * q[:, 1] / q[:, 2]], axis=1)

    pa, pb = px(a), px(b)
    d = pb - pa
    length = np.linalg.norm(d, axis=1)
    good = length > 1e-9
    normal = np.zeros_like(d)
    normal[good] = np.stack([-d[good, 1], d[good, 0]], axis=1) / length[good, None]
    h = normal * (width_px * scale / 2)
    # extend each segment by half a width so consecutive segments join without gaps
    ext = np.zeros_like(d)
    ext[good] = d[good] / length[good, None] * (width_px * scale / 2)
    a0, a1, b0, b1 = pa - ext + h, pa - ext - h, pb + ext + h, pb + ext - h
    tris = np.concatenate([np.stack([a0, a1, b0], 1), np.stack([a1, b1, b0], 1)])
    za, zb = a[:, 2], b[:, 2]
    depths = np.concatenate([np.stack([za, za, zb], 1), np.stack([za, zb, zb], 1)])
    return tris, depths


def project_triangles(triangles: NDArray[np.float64], camera: Camera, scale: int
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """World triangles (n, 3, 3) -> pixel triangles (m, 3, 2) at ``scale`` times the
    camera's resolution, their depths (m, 3) and which of the n were kept: triangles
    reaching the near plane are dropped (the framing keeps the scene far from it)."""
    v = camera.view(triangles)
    z = v[..., 2]
    keep = np.all(z > NEAR, axis=1)
    v, z = v[keep], z[keep]
    F = camera.focal * scale
    xy = np.stack([camera.width * scale / 2 + F * v[..., 0] / z,
                   camera.height * scale / 2 - F * v[..., 1] / z], axis=-1)
    return xy, z, keep


class _Painter:
    """Meshes, shadows and lines as pixel triangles handed to ``fill``."""

    camera: Camera
    scale: int

    def fill(self, xy: NDArray[np.float64], depth: NDArray[np.float64],
             colors: ArrayLike, bias: float = 0.0) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def mesh(self, triangles: NDArray[np.float64], colors: NDArray[np.uint8]) -> None:
        """Cull, light and rasterize world triangles."""
        tri, lit = shade(triangles, colors, self.camera)
        xy, z, keep = project_triangles(tri, self.camera, self.scale)
        self.fill(xy, z, lit[keep])

    def shadow(self, triangles: NDArray[np.float64], bias: float = 0.004) -> None:
        """The shadow of world triangles on the ground z = 0, cast along
        :data:`SHADOW_LIGHT`, in :data:`SHADOW_RGB` (drawn over the grid, under
        everything standing on the ground)."""
        tri = np.asarray(triangles, dtype=float)
        # a closed mesh's shadow is that of its faces turned towards the light
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        tri = tri[n @ SHADOW_LIGHT > 0]
        flat = tri - (tri[..., 2:3] / SHADOW_LIGHT[2]) * SHADOW_LIGHT
        flat[..., 2] = 0.0
        xy, z, _ = project_triangles(flat, self.camera, self.scale)
        self.fill(xy, z, SHADOW_RGB, bias)

    def line(self, points: ArrayLike, color: tuple[int, int, int], width_px: float,
             bias: float = 0.0) -> None:
        xy, z = line_triangles(points, width_px, self.camera, self.scale)
        self.fill(xy, z, color, bias)


def _prepared(xy: NDArray[np.float64], depth: NDArray[np.float64], colors: ArrayLike,
              bias: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint8]]:
    col = np.broadcast_to(np.asarray(colors, dtype=np.uint8), (len(xy), 3))
    return (np.ascontiguousarray(xy, dtype=np.float64),
            np.ascontiguousarray(1.0 / (depth - bias), dtype=np.float64),
            np.ascontiguousarray(col))


class Canvas(_Painter):
    """A colour buffer and a depth buffer at ``scale`` times the camera's resolution."""

    def __init__(self, camera: Camera, scale: int, background: tuple[int, int, int]) -> None:
        self.camera = camera
        self.scale = scale
        h, w = camera.height * scale, camera.width * scale
        self.color = np.empty((h, w, 3), np.uint8)
        self.color[:] = background
        self.depth = np.full((h, w), np.inf, dtype=np.float32)

    def fill(self, xy: NDArray[np.float64], depth: NDArray[np.float64],
             colors: ArrayLike, bias: float = 0.0) -> None:
        """Rasterize pixel triangles ``xy`` (n, 3, 2) with vertex depths (n, 3) in flat
        ``colors`` (n, 3) or one colour (3,); ``bias`` (m) pulls them towards the camera
        (lines drawn on a surface)."""
        if len(xy):
            _raster(*_prepared(xy, depth, colors, bias), self.color, self.depth)

    def image(self) -> NDArray[np.uint8]:
        """The colour buffer averaged down to the camera's resolution (H, W, 3)."""
        return _downsample(self.color, self.scale)


class Overdraw(_Painter):
    """What one frame adds to a static :class:`Canvas`, left untouched.

    The primitives are collected, then rasterized over a copy of the static buffers in
    their bounding box only, and that box, averaged down, replaces its part of the
    static image: the moving parts of a frame (plate, vehicle, shadows, trail) cover a
    fraction of it, so most of the copying and filtering is saved.
    """

    def __init__(self, base: Canvas, base_image: NDArray[np.uint8]) -> None:
        self.base, self.base_image = base, base_image
        self.camera, self.scale = base.camera, base.scale
        self._prims: list[tuple[NDArray, NDArray, NDArray]] = []

    def fill(self, xy: NDArray[np.float64], depth: NDArray[np.float64],
             colors: ArrayLike, bias: float = 0.0) -> None:
        if len(xy):
            self._prims.append(_prepared(xy, depth, colors, bias))

    def image(self) -> NDArray[np.uint8]:
        out = self.base_image.copy()
        if not self._prims:
            return out
        s = self.scale
        h, w = self.base.depth.shape
        lo = np.min([p[0].reshape(-1, 2).min(axis=0) for p in self._prims], axis=0)
        hi = np.max([p[0].reshape(-1, 2).max(axis=0) for p in self._prims], axis=0)
        # whole output pixels: the box on the supersampled grid, in steps of s
        x0 = int(np.clip(np.floor(lo[0] / s) - 1, 0, w // s)) * s
        y0 = int(np.clip(np.floor(lo[1] / s) - 1, 0, h // s)) * s
        x1 = int(np.clip(np.ceil(hi[0] / s) + 1, 0, w // s)) * s
        y1 = int(np.clip(np.ceil(hi[1] / s) + 1, 0, h // s)) * s
        if x1 <= x0 or y1 <= y0:
            return out
        color = self.base.color[y0:y1, x0:x1].copy()
        depth = self.base.depth[y0:y1, x0:x1].copy()
        shift = np.array([x0, y0], dtype=np.float64)
        for xy, inv_z, col in self._prims:
            _raster(xy - shift, inv_z, col, color, depth)
        out[y0 // s:y1 // s, x0 // s:x1 // s] = _downsample(color, s)
        return out


@numba.njit(cache=True, nogil=True)
def _raster(xy, inv_z, colors, image, zbuf):  # pragma: no cover - compiled
    # Barycentric weights are affine in the pixel centre sx on a row: w_i = a_i sx + c_i.
    # Each w_i >= 0 bounds sx on one side, so a row's covered span is found in closed
    # form and only its pixels are visited (thin diagonal lines have large, empty boxes).
    # 1/z is affine in screen space, so it is interpolated and compared as the depth.
    h, w = zbuf.shape
    for k in range(xy.shape[0]):
        x0, y0 = xy[k, 0, 0], xy[k, 0, 1]
        x1, y1 = xy[k, 1, 0], xy[k, 1, 1]
        x2, y2 = xy[k, 2, 0], xy[k, 2, 1]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if abs(area) < 1e-12:
            continue
        lo_x = max(math.floor(min(x0, x1, x2)), 0)
        hi_x = min(math.ceil(max(x0, x1, x2)), w - 1)
        lo_y = max(math.floor(min(y0, y1, y2)), 0)
        hi_y = min(math.ceil(max(y0, y1, y2)), h - 1)
        if lo_x > hi_x or lo_y > hi_y:
            continue
        inv = 1.0 / area
        a0 = (y1 - y2) * inv
        a1 = (y2 - y0) * inv
        a2 = -(a0 + a1)
        r, g, b = colors[k, 0], colors[k, 1], colors[k, 2]
        q0, q1, q2 = inv_z[k, 0], inv_z[k, 1], inv_z[k, 2]
        for py in range(lo_y, hi_y + 1):
            sy = py + 0.5
            c0 = (x1 * y2 - x2 * y1 + sy * (x2 - x1)) * inv
            c1 = (x2 * y0 - x0 * y2 + sy * (x0 - x2)) * inv
            c2 = 1.0 - c0 - c1
            left, right = -1e30, 1e30
            empty = False
            for a, c in ((a0, c0), (a1, c1), (a2, c2)):
                if a > 0.0:
                    left = max(left, -c / a)
                elif a < 0.0:
                    right = min(right, -c / a)
                elif c < 0.0:
                    empty = True
            if empty or left > right:
                continue
            start = max(lo_x, math.ceil(left - 0.5))
            stop = min(hi_x, math.floor(right - 0.5))
            for px in range(start, stop + 1):
                sx = px + 0.5
                w0 = a0 * sx + c0
                w1 = a1 * sx + c1
                q = w0 * q0 + w1 * q1 + (1.0 - w0 - w1) * q2
                if q <= 0.0:
                    continue
                z = 1.0 / q
                if z < zbuf[py, px]:
                    zbuf[py, px] = z
                    image[py, px, 0] = r
                    image[py, px, 1] = g
                    image[py, px, 2] = b


@numba.njit(cache=True, nogil=True)
def _downsample(image, s):  # pragma: no cover - compiled
    # the box filter over s × s samples, rounded; integer arithmetic on flat rows
    h, w = image.shape[0] // s, image.shape[1] // s
    out = np.empty((h, w, 3), np.uint8)
    n = s * s
    half = n // 2
    for y in range(h):
        acc = np.zeros(w * 3, np.int32)
        for dy in range(s):
            row = image[y * s + dy].reshape(-1)
            for x in range(w):
                for dx in range(s):
                    base = (x * s + dx) * 3
                    acc[3 * x] += row[base]
                    acc[3 * x + 1] += row[base + 1]
                    acc[3 * x + 2] += row[base + 2]
        flat = out[y].reshape(-1)
        for i in range(w * 3):
            flat[i] = (acc[i] + half) // n
    return out
