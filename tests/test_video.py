"""``orbitland video``: the file decodes to the frames promised, and they show the run.

The videos are decoded with the ffmpeg that imageio-ffmpeg ships (the encoder's own
binary, but a separate decoding pass). The vehicle's pixel position is checked against a
pinhole projection written here from the dashboard's camera framing
(``scene_model.fit_camera`` with viser's 75° vertical field of view), not the renderer's.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import scene_model, video
from orbitland_viz.cli import main

imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="the 'video' extra")

W, H = 640, 360


def decode(path) -> tuple[dict, np.ndarray]:
    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    w, h = meta["size"]
    return meta, np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in frames])


@pytest.fixture(scope="module")
def run1_short():
    return ov.run(ov.presets.get("paper-case1"))


@pytest.fixture(scope="module")
def mp4(tmp_path_factory):
    """paper-case1 over [0, 20] s at 4×, 10 fps, 640×360, no overlay: 50 frames."""
    out = tmp_path_factory.mktemp("video") / "landing.mp4"
    code = main(["video", "--preset", "paper-case1", "--out", str(out), "--fps", "10",
                 "--speed", "4", "--width", str(W), "--height", str(H), "--from", "0",
                 "--to", "20", "--no-overlay"])
    assert code == 0
    return out


def test_frame_count_and_size(mp4):
    meta, frames = decode(mp4)
    assert len(frames) == round(20 / 4 * 10) == 50
    assert frames.shape[1:] == (H, W, 3) and tuple(meta["size"]) == (W, H)
    assert meta["fps"] == pytest.approx(10.0)


def test_frames_differ_while_the_vehicle_moves(mp4):
    _, frames = decode(mp4)
    diff = np.abs(np.diff(frames.astype(np.int16), axis=0)).max(axis=3)
    moved = (diff > 40).sum(axis=(1, 2))   # pixels that changed clearly, frame to frame
    assert moved.min() > 30, moved


def luma(img: np.ndarray) -> np.ndarray:
    return img.astype(float) @ (0.299, 0.587, 0.114)


def _project(framing: scene_model.CameraFraming, p: np.ndarray, w: int, h: int,
             fov: float) -> np.ndarray:
    """A pinhole camera at ``framing`` (vertical field of view ``fov``): pixel of p."""
    c = np.asarray(framing.position)
    f = np.asarray(framing.look_at) - c
    f /= np.linalg.norm(f)
    r = np.cross(f, framing.up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = p - c
    focal = h / 2 / math.tan(fov / 2)
    return np.array([w / 2 + focal * (d @ r) / (d @ f), h / 2 - focal * (d @ u) / (d @ f)])


def test_the_vehicle_is_where_the_camera_projects_its_pose(mp4, run1_short):
    """In the decoded frame at t, the pixels that differ from the same scene drawn
    without the quadrotor are centred on the projection of its pose at t (the last sample
    at or before t, as the dashboard plays), and not on its pose half a period later."""
    _, frames = decode(mp4)
    run = run1_short
    framing = scene_model.fit_camera(scene_model.extent_points(scene_model.outline_frames(run)),
                                     aspect=W / H)
    renderer = video.SceneRenderer(run, W, H)
    times = np.arange(50) * 0.4
    fov = float(scene_model.VIEWER_FOV)

    def projected(t):
        i = int(np.searchsorted(run.t, t, side="right")) - 1
        return _project(framing, scene_model.ned_to_zup_position(run.state[i, :3]), W, H, fov)
    checked = (3, 11, 20, 33, 47)
    wants = {k: projected(times[k]) for k in checked}
    for k in checked:
        empty = renderer.frame(times[k], vehicle=False)
        # on luma: yuv420p halves the chroma, so thin coloured lines (the trail) carry
        # large colour errors but small brightness ones
        mask = np.abs(luma(frames[k]) - luma(empty)) > 40
        ys, xs = np.nonzero(mask)
        assert len(xs) > 30, (times[k], len(xs))
        centre = np.array([xs.mean(), ys.mean()])
        # the visible part of the mesh is not symmetric about the c.o.m. (perspective,
        # tilt, the skids below): within a tenth of the vehicle's size on screen
        size = math.hypot(xs.max() - xs.min(), ys.max() - ys.min())
        assert 30 < size < 200, size
        assert np.linalg.norm(centre - wants[k]) < 0.1 * size, (times[k], centre, wants[k])
        # and it is not where the vehicle is at the other checked times
        for other, want in wants.items():
            if other != k and np.linalg.norm(want - wants[k]) > 15:
                assert np.linalg.norm(centre - want) > 9.0, (times[k], times[other])


@pytest.mark.parametrize("ext", [".webm", ".gif"])
def test_webm_and_gif_by_extension(tmp_path, ext):
    out = tmp_path / f"short{ext}"
    assert main(["video", "--preset", "paper-case1", "--out", str(out), "--fps", "10",
                 "--speed", "2", "--width", "160", "--height", "90", "--from", "5",
                 "--to", "7"]) == 0
    meta, frames = decode(out)
    assert meta["codec"].startswith({".webm": "vp9", ".gif": "gif"}[ext])
    assert len(frames) == 10 and frames.shape[1:] == (90, 160, 3)


def test_the_chart_beside_the_scene_has_a_cursor_at_the_frame_time(run1_short):
    s = video.VideoSettings(width=W, height=H, fps=10, speed=4, end=20.0, chart="y1",
                            overlay=False)
    comp = video.Composer(run1_short, s)
    chart_w = W - comp.scene.camera.width
    assert chart_w == 2 * round(video.CHART_FRACTION * W / 2)
    a, b = comp.frame(2.0), comp.frame(18.0)
    assert a.shape == (H, W, 3)
    # the scene part is the renderer's frame, the chart part the panel's
    np.testing.assert_array_equal(a[:, :W - chart_w], comp.scene.frame(2.0))
    xa, xb = comp.chart.column(2.0), comp.chart.column(18.0)
    assert xb - xa == pytest.approx((chart_w * 0.78) * 16 / 20, abs=2)
    rows = slice(H // 3, 2 * H // 3)
    cursor = (90, 90, 90)
    assert np.all(a[rows, W - chart_w + xa - 1] == cursor)
    assert not np.all(b[rows, W - chart_w + xa - 1] == cursor)
    assert np.all(b[rows, W - chart_w + xb - 1] == cursor)


def test_the_overlay_shows_the_verdict_once_decided(run1_short):
    comp = video.Composer(run1_short, video.VideoSettings(width=W, height=H))
    td = run1_short.metrics.touchdown.time
    assert comp.overlay.decided == td
    bottom = slice(H - H // 12, H)

    def ink(img):   # dark text pixels in the bottom-left strip
        return int((img[bottom, : W // 2].max(axis=2) < 60).sum())
    before, after = comp.frame(td - 0.5), comp.frame(td + 0.5)
    plain = comp.scene.frame(td + 0.5)
    assert ink(after) > ink(plain) + 200 and ink(before) <= ink(plain) + 20


def test_a_failed_run_ends_its_video_at_the_failure_with_the_verdict(tmp_path):
    run = ov.run(ov.presets.get("paper-far-start"))
    s = video.VideoSettings(width=W, height=H, fps=30, speed=0.5, end=40.0)
    times = video.frame_times(float(run.t[-1]), s)
    assert len(times) == round(run.t[-1] / 0.5 * 30)
    comp = video.Composer(run, s)
    assert comp.overlay.decided == pytest.approx(times[-1])
    # the scene is framed on the landing, not on where the divergence threw the vehicle
    assert np.max(np.abs(run.state[:, :3])) > 1e6
    assert np.linalg.norm(comp.scene.camera.position) < 30


def test_cancel_stops_the_render_and_keeps_what_was_there(tmp_path, run1_short):
    out = tmp_path / "c.mp4"
    out.write_bytes(b"an earlier video")
    cancel = threading.Event()
    seen = []

    def progress(done, total):
        seen.append((done, total))
        if done == 5:
            cancel.set()
    with pytest.raises(video.Cancelled, match="after 5 of 50"):
        video.render(run1_short, out, video.VideoSettings(width=160, height=90, fps=10,
                                                          end=20.0),
                     progress=progress, cancel=cancel)
    assert seen[-1] == (5, 50)
    # the file already there is left as it was, and nothing else is
    assert out.read_bytes() == b"an earlier video"
    assert [p.name for p in tmp_path.iterdir()] == ["c.mp4"]


@pytest.mark.parametrize(("args", "message"), [
    (["--out", "{tmp}/v.avi"], "must end in .mp4, .webm, .gif"),
    (["--out", "{tmp}/missing/v.mp4"], "does not exist"),
    (["--width", "641"], "--width 641: must be an even whole number"),
    (["--height", "100000"], "--height 100000: must be in [64, 3840]"),
    (["--fps", "0"], "--fps 0: must be in [1, 60]"),
    (["--speed", "nan"], "--speed nan: must be in"),
    (["--from", "10", "--to", "5"], "--to 5: must be a time after --from 10 s"),
    (["--to", "61"], "--to 61: must be within the task's duration, 60 s"),
    (["--chart", "z9"], "--chart z9: must be one of y1, y2"),
    (["--speed", "0.05", "--fps", "60"], "--speed 0.05: gives 72000 frames"),
    (["--preset", "paper-case9"], "preset"),
])
def test_bad_settings_exit_2_with_a_clear_message(tmp_path, capsys, args, message):
    argv = ["video", "--preset", "paper-case1", "--out", str(tmp_path / "v.mp4")]
    for i in range(0, len(args), 2):
        flag, value = args[i], args[i + 1].replace("{tmp}", str(tmp_path))
        if flag in argv:
            argv[argv.index(flag) + 1] = value
        else:
            argv += [flag, value]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "v.mp4").exists()


def test_without_the_video_extra_the_command_names_it(tmp_path, monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)   # as if not installed
    assert main(["video", "--preset", "paper-case1", "--out", str(tmp_path / "v.mp4")]) == 2
    err = capsys.readouterr().err
    assert "video needs the 'video' extra" in err and "orbitland_viz[video]" in err


def test_redrawing_only_the_moving_box_gives_the_whole_frame(run1_short, monkeypatch):
    """raster.Overdraw rasterizes and filters only the box the moving parts cover: the
    frames are pixel for pixel those of drawing over a copy of the whole static canvas."""
    from orbitland_viz import raster

    class Whole(raster.Canvas):
        def __init__(self, base, base_image):
            self.camera, self.scale = base.camera, base.scale
            self.color, self.depth = base.color.copy(), base.depth.copy()

    renderer = video.SceneRenderer(run1_short, 320, 180)
    times = (0.0, 7.3, 44.9, 59.0)
    boxed = [renderer.frame(t) for t in times]
    monkeypatch.setattr(video, "Overdraw", Whole)
    for t, frame in zip(times, boxed, strict=True):
        whole = renderer.frame(t)
        assert not np.array_equal(whole, renderer._static_image)
        np.testing.assert_array_equal(frame, whole)
