"""A video of a run's 3D scene, for slides: ``orbitland video`` and the dashboard's Share.

The frames are drawn by :mod:`orbitland_viz.raster` from the scene the dashboard draws:
the same nodes (:func:`scene_model.run_nodes`: ground grid, track, platform, orbit,
trail, quadrotor), the same meshes and line colours, the dashboard's camera framing
(:func:`scene_model.fit_camera` with viser's 75° vertical field of view) for the video's
aspect ratio. The trail grows with time: it is the path flown up to the frame's time.
Frame k shows the run at t = from + k·speed/fps, the last sample at or before it, as the
dashboard's playback does, so a video of duration D at ``speed`` has D/speed·fps frames.

Encoding: the ffmpeg binary shipped inside the imageio-ffmpeg wheel (H.264 for .mp4,
VP9 for .webm, a two-pass palette GIF for .gif); no system ffmpeg is needed.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import charts, meshes, scene_model
from .raster import Camera, Canvas, Mesh, Overdraw, mesh_of_scene
from .scenario import ScenarioError
from .scene_model import LINE_STYLES

#: Output formats by extension: ffmpeg codec, output pixel format, extra ffmpeg options.
FORMATS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    ".mp4": ("libx264", "yuv420p", ("-preset", "veryfast", "-crf", "20",
                                    "-movflags", "+faststart")),
    ".webm": ("libvpx-vp9", "yuv420p", ("-deadline", "realtime", "-cpu-used", "8",
                                        "-row-mt", "1", "-b:v", "0", "-crf", "32")),
    ".gif": ("gif", "pal8", ("-vf", "split[a][b];[a]palettegen=stats_mode=diff[p];"
                                  "[b][p]paletteuse=dither=bayer")),
}
#: Bounds of the settings, with their reasons. Even sizes: H.264/VP9 in yuv420p
#: subsample the chroma by 2 in both directions.
FPS_RANGE = (1.0, 60.0)
SPEED_RANGE = (0.05, 32.0)
SIZE_RANGE = (64, 3840)
#: A video has at most this many frames (10 minutes at 30 fps): beyond it a slip of the
#: speed (0.01 instead of 1) would render for hours.
MAX_FRAMES = 18_000
#: Samples of the trail (as the dashboard's TRAIL_MAX_POINTS): ~50 per 5 s turn of a
#: 60 s run, a chord error below a pixel.
TRAIL_POINTS = 600
BACKGROUND = (255, 255, 255)
GRID_CELL = ((205, 205, 205), 1.0)      # viser's grid: light cell lines ...
GRID_SECTION = ((150, 150, 150), 1.5)   # ... and darker section lines every metre
#: Width of the chart beside the scene, as a fraction of the video's width.
CHART_FRACTION = 0.4


class Cancelled(Exception):
    """Raised by :func:`render` when its ``cancel`` event was set; the file is removed."""


@dataclass(frozen=True)
class VideoSettings:
    """What to render: ``fps`` frames per second of video, ``speed`` seconds of the run
    per second of video, the size in pixels, the run's time span [``start``, ``end``]
    (``end`` None: the run's end), the time and verdict ``overlay`` and one ``chart``
    (a key of :data:`charts.CHARTS`) beside the scene."""

    fps: float = 30.0
    speed: float = 4.0
    width: int = 1280
    height: int = 720
    start: float = 0.0
    end: float | None = None
    overlay: bool = True
    chart: str | None = None
    supersample: int = 2

    def __post_init__(self) -> None:
        _in_range("fps", self.fps, *FPS_RANGE)
        _in_range("speed", self.speed, *SPEED_RANGE)
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v % 2:
                raise ScenarioError(name, v, f"must be an even whole number of pixels in "
                                             f"[{SIZE_RANGE[0]}, {SIZE_RANGE[1]}]")
            _in_range(name, v, *SIZE_RANGE)
        if not (isinstance(self.start, int | float) and math.isfinite(self.start)
                and self.start >= 0):
            raise ScenarioError("from", self.start, "must be a time in seconds ≥ 0")
        if self.end is not None and not (math.isfinite(self.end) and self.end > self.start):
            raise ScenarioError("to", self.end, f"must be a time after --from {self.start:g} s")
        if self.chart is not None and self.chart not in {c.key for c in charts.CHARTS}:
            raise ScenarioError("chart", self.chart,
                                "must be one of " + ", ".join(c.key for c in charts.CHARTS))
        if self.supersample not in (1, 2, 3):
            raise ScenarioError("supersample", self.supersample, "must be 1, 2 or 3")


def _in_range(name: str, value: Any, lo: float, hi: float) -> None:
    if (not isinstance(value, int | float) or isinstance(value, bool)
            or not math.isfinite(value) or not lo <= value <= hi):
        raise ScenarioError(name, value, f"must be in [{lo:g}, {hi:g}]")


def video_format(path: Path) -> str:
    """The extension of ``path`` if it is a format :data:`FORMATS` writes."""
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise ScenarioError("out", str(path), "must end in " + ", ".join(FORMATS))
    return ext


def time_span(run_end: float, settings: VideoSettings) -> tuple[float, float]:
    """[from, to] clamped to the run: a run that failed early ends early."""
    end = run_end if settings.end is None else min(settings.end, run_end)
    if settings.start >= end:
        raise ScenarioError("from", settings.start,
                            f"must be before the run's end, {run_end:.2f} s")
    return settings.start, end


def frame_times(run_end: float, settings: VideoSettings) -> NDArray[np.float64]:
    """The run time each frame shows: from + k·speed/fps, k < (to − from)/speed·fps."""
    lo, hi = time_span(run_end, settings)
    n = max(1, round((hi - lo) / settings.speed * settings.fps))
    if n > MAX_FRAMES:
        raise ScenarioError("speed", settings.speed,
                            f"gives {n} frames at {settings.fps:g} fps; at most {MAX_FRAMES} "
                            f"(raise --speed or lower --fps)")
    return lo + np.arange(n) * (settings.speed / settings.fps)


@functools.lru_cache(maxsize=8)
def _mesh(asset: str, params: tuple[tuple[str, float], ...]) -> Mesh:
    return mesh_of_scene(meshes.BUILDERS[asset](**dict(params)))


def _quat_matrix(wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    w, x, y, z = wxyz
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class SceneRenderer:
    """Draws frames of one run's scene at ``width`` × ``height``, as the dashboard shows it.

    The static nodes (ground grid, track, orbit line) are rasterized once with their
    depths; each frame copies them and adds the platform, the trail so far and the
    quadrotor.
    """

    def __init__(self, run: Any, width: int, height: int, supersample: int = 2) -> None:
        self.run = run
        outline = scene_model.outline_frames(run)
        self.camera = self._camera(outline, width, height)
        self.trail = scene_model.outline_frames(run, TRAIL_POINTS)
        nodes = {n.name: n for n in scene_model.run_nodes(run, outline, TRAIL_POINTS)}
        self._quad = _mesh("quadrotor", ())
        plat = nodes["/platform"]
        self._platform = _mesh(plat.asset or "platform", tuple(sorted(plat.params.items())))
        self._t = np.asarray(run.t, dtype=float)
        self._static = Canvas(self.camera, supersample, BACKGROUND)
        self._draw_static(nodes)
        self._static_image = self._static.image()

    @staticmethod
    def _camera(outline: scene_model.SceneFrames, width: int, height: int) -> Camera:
        framing = scene_model.fit_camera(scene_model.extent_points(outline),
                                         aspect=width / height)
        return Camera(framing.position, framing.look_at, width, height,
                      float(scene_model.VIEWER_FOV), framing.up)

    def _draw_static(self, nodes: dict[str, scene_model.NodeSpec]) -> None:
        c = self._static
        grid = nodes["/ground"]
        gx, gy = grid.position[0], grid.position[1]
        w, h, cell = grid.params["width"], grid.params["height"], grid.params["cell_size"]
        for x in np.arange(-w / 2, w / 2 + 1e-9, cell):
            style = GRID_SECTION if abs(round(x) - x) < 1e-9 else GRID_CELL
            c.line([(gx + x, gy - h / 2, 0.0), (gx + x, gy + h / 2, 0.0)], *style, bias=0.002)
        for y in np.arange(-h / 2, h / 2 + 1e-9, cell):
            style = GRID_SECTION if abs(round(y) - y) < 1e-9 else GRID_CELL
            c.line([(gx - w / 2, gy + y, 0.0), (gx + w / 2, gy + y, 0.0)], *style, bias=0.002)
        track = nodes["/track"]
        tm = _mesh("track", tuple(sorted(track.params.items())))
        c.mesh(tm.triangles(None, track.position), tm.colors)
        orbit = nodes["/orbit"]
        color, px = LINE_STYLES["/orbit"]
        c.line(orbit.points, color, px)

    def index_at(self, time: float) -> int:
        """The last sample at or before ``time`` (the dashboard's playback rule)."""
        i = int(np.searchsorted(self._t, time, side="right")) - 1
        return min(max(i, 0), len(self._t) - 1)

    def pose(self, time: float) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                         NDArray[np.float64], NDArray[np.float64]]:
        """The z-up quadrotor position and rotation, and the plate's position and rotation,
        at ``time``."""
        i = self.index_at(time)
        f = scene_model.run_frames(self.run, slice(i, i + 1))
        return (f.quadrotor_positions[0], _quat_matrix(f.quadrotor_wxyz[0]),
                f.platform_positions[0], _quat_matrix(f.platform_wxyz[0]))

    def vehicle_pixel(self, time: float) -> NDArray[np.float64]:
        """Pixel (x right, y down) of the vehicle's centre of mass at ``time``."""
        return self.camera.project(self.pose(time)[0])

    def frame(self, time: float, *, vehicle: bool = True) -> NDArray[np.uint8]:
        """The scene at ``time`` as an (H, W, 3) RGB image (``vehicle=False`` leaves the
        quadrotor's mesh out, its shadow stays: the tests find the mesh as the
        difference)."""
        c = Overdraw(self._static, self._static_image)
        q_pos, q_rot, p_pos, p_rot = self.pose(time)
        platform = self._platform.triangles(p_rot, p_pos)
        quad = self._quad.triangles(q_rot, q_pos)
        c.shadow(platform)
        c.shadow(quad)
        c.mesh(platform, self._platform.colors)
        tr = self.trail
        k = int(np.searchsorted(tr.time, time, side="right"))
        path = np.concatenate([tr.quadrotor_positions[:k], q_pos[None]])
        color, px = LINE_STYLES["/trail"]
        c.line(path, color, px)
        if vehicle:
            c.mesh(quad, self._quad.colors)
        return c.image()


class ChartPanel:
    """One chart of :data:`charts.CHARTS` over the video's time span, drawn once with
    matplotlib; each frame adds a cursor at its time."""

    def __init__(self, run: Any, key: str, width: int, height: int,
                 span: tuple[float, float]) -> None:
        # the Agg canvas directly: no pyplot, no global backend switch
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        chart = charts.chart(key)
        dpi = 100
        fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        FigureCanvasAgg(fig)
        ax = fig.add_axes((0.17, 0.12, 0.78, 0.78))
        idx = scene_model.even_indices(len(run.t), 3000)
        t = np.asarray(run.t)[idx]
        shown = (t >= span[0]) & (t <= span[1])
        values = [np.asarray(trace.get(run, idx), dtype=float) for trace in chart.traces]
        for trace, v in zip(chart.traces, values, strict=True):
            ax.plot(t, v, color=trace.color, lw=1.4, label=trace.label)
        title = charts.title(chart, run)
        lim = _robust_limits(np.concatenate([v[shown] for v in values]))
        if lim is not None:
            ax.set_ylim(*lim)
            title += " (clipped: the run diverges)"
        ax.set_xlim(*span)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(chart.y_label)
        ax.set_title(title, fontsize=10, wrap=True)
        ax.grid(True, alpha=0.3)
        if len(chart.traces) > 1:
            ax.legend(loc="upper right", fontsize=8)
        fig.canvas.draw()
        self.image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        # pixel column of a time: the axes' data transform (matplotlib's y is upwards)
        (x0, _), (x1, _) = ax.transData.transform([(span[0], 0), (span[1], 0)])
        self._x = (float(x0), float(x1), span)
        bbox = ax.get_window_extent()
        self._rows = (int(height - bbox.y1), int(height - bbox.y0))

    def column(self, time: float) -> int:
        x0, x1, (lo, hi) = self._x
        return round(x0 + (x1 - x0) * (time - lo) / (hi - lo))

    def frame(self, time: float) -> NDArray[np.uint8]:
        img = self.image.copy()
        x = self.column(time)
        top, bottom = self._rows
        img[top:bottom, max(x - 1, 0):x + 1] = (90, 90, 90)
        return img


def _robust_limits(v: NDArray[np.float64]) -> tuple[float, float] | None:
    """Y limits that leave out a divergence's last samples (a failed run's y2 reaches 1e6
    in its last 10 ms and would flatten the rest of the curve to a line), or None when
    the whole range is no more than 3 times the central 99 %."""
    v = v[np.isfinite(v)]
    if v.size < 10:
        return None
    lo, hi = np.percentile(v, [0.5, 99.5])
    full = float(v.max() - v.min())
    if full <= 3 * max(hi - lo, 1e-12):
        return None
    pad = 0.15 * max(hi - lo, 1e-12)
    return float(lo - pad), float(hi + pad)


class Overlay:
    """The time and, once the run has decided it, the verdict, drawn on the frame."""

    def __init__(self, run: Any, height: int) -> None:
        from PIL import ImageFont

        self.size = max(12, height // 30)
        self.font = ImageFont.load_default(size=self.size)
        td = run.metrics.touchdown
        # the verdict appears when it is decided: at touchdown, or at the run's end
        self.decided = (td.time if run.status == "ok" and td is not None
                        else float(run.t[-1]))
        self.verdict = run.metrics.verdict

    def draw(self, image: NDArray[np.uint8], time: float, speed: float) -> NDArray[np.uint8]:
        from PIL import Image, ImageDraw

        im = Image.fromarray(image)
        d = ImageDraw.Draw(im)
        pad = self.size // 2
        label = f"t = {time:5.2f} s   (speed x{speed:g})"
        d.text((pad, pad), label, fill=(20, 20, 20), font=self.font,
               stroke_width=2, stroke_fill=(255, 255, 255))
        if time >= self.decided:
            d.text((pad, im.height - pad - self.size), self.verdict, fill=(20, 20, 20),
                   font=self.font, stroke_width=2, stroke_fill=(255, 255, 255))
        return np.asarray(im)


@dataclass(frozen=True)
class VideoResult:
    path: Path
    frames: int
    seconds: float          # wall time of the render
    span: tuple[float, float]


class Composer:
    """Whole video frames: the scene (and the chart beside it), the overlay on top."""

    def __init__(self, run: Any, settings: VideoSettings) -> None:
        self.settings = settings
        self.times = frame_times(float(run.t[-1]), settings)
        span = time_span(float(run.t[-1]), settings)
        self.span = span
        w, h = settings.width, settings.height
        chart_w = 0
        if settings.chart is not None:
            chart_w = 2 * round(CHART_FRACTION * w / 2)
            self.chart: ChartPanel | None = ChartPanel(run, settings.chart, chart_w, h, span)
        else:
            self.chart = None
        self.scene = SceneRenderer(run, w - chart_w, h, settings.supersample)
        self.overlay = Overlay(run, h) if settings.overlay else None
        if self.overlay is not None:
            # a run that ends in a failure decides at its last sample, after the last frame
            self.overlay.decided = min(self.overlay.decided, float(self.times[-1]))

    def frame(self, time: float) -> NDArray[np.uint8]:
        img = self.scene.frame(time)
        if self.chart is not None:
            img = np.concatenate([img, self.chart.frame(time)], axis=1)
        if self.overlay is not None:
            img = self.overlay.draw(img, time, self.settings.speed)
        return np.ascontiguousarray(img)


def render(run: Any, out: str | Path, settings: VideoSettings = VideoSettings(), *,
           progress: Callable[[int, int], None] | None = None,
           cancel: threading.Event | None = None) -> VideoResult:
    """Write the video of ``run`` to ``out`` (.mp4, .webm or .gif, by extension).

    ``progress(done, total)`` is called after every frame; setting ``cancel`` stops the
    render, removes the partial file and raises :class:`Cancelled`. The frames go to a
    hidden file beside ``out`` that replaces it only once complete, so a failed or
    cancelled render leaves an existing ``out`` as it was.
    """
    import imageio_ffmpeg

    path = Path(out)
    codec, pix_fmt, params = FORMATS[video_format(path)]
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    t0 = time.perf_counter()
    comp = Composer(run, settings)
    n = len(comp.times)
    writer = imageio_ffmpeg.write_frames(
        str(partial), (settings.width, settings.height), fps=settings.fps, codec=codec,
        pix_fmt_out=pix_fmt, quality=None, macro_block_size=2, output_params=list(params),
        ffmpeg_log_level="error")
    writer.send(None)
    try:
        for k, t in enumerate(comp.times):
            if cancel is not None and cancel.is_set():
                raise Cancelled(f"cancelled after {k} of {n} frames")
            writer.send(comp.frame(float(t)))
            if progress is not None:
                progress(k + 1, n)
    except BaseException:
        writer.close()
        partial.unlink(missing_ok=True)
        raise
    writer.close()
    partial.replace(path)
    return VideoResult(path, n, time.perf_counter() - t0, comp.span)
