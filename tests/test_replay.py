"""The standalone HTML replay (orbitland_viz.replay, ``orbitland export-html``)."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import replay, scene_model
from orbitland_viz.cli import main

FPS = 10.0
SHORT = 8.0  # s of simulated flight: enough motion, a fast export


@pytest.fixture(scope="module")
def short_run(case1):
    return ov.run(case1.with_values("task.duration", SHORT))


@pytest.fixture(scope="module")
def html_file(short_run, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "replay.html"
    html = replay.export_html(short_run, path, fps=FPS)
    return path, html


class _Attrs(HTMLParser):
    """Every URL-valued attribute of every tag."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[tuple[str, str, str]] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for name, value in attrs:
            if name in ("src", "href", "action", "poster", "data", "srcset", "formaction"):
                self.urls.append((tag, name, value or ""))


def external_urls(html: str) -> list[str]:
    """http(s) or protocol-relative URLs in src/href-like attributes and CSS url()/@import."""
    p = _Attrs()
    p.feed(html)
    bad = [f"<{t} {n}={v[:80]}>" for t, n, v in p.urls
           if re.match(r"\s*(https?:)?//", v, re.I)]
    bad += re.findall(r"url\(\s*['\"]?\s*(?:https?:)?//[^)]{0,80}", html, re.I)
    bad += re.findall(r"@import\s+['\"]?(?:https?:)?//[^;]{0,80}", html, re.I)
    return bad


def test_file_is_written_and_self_contained(html_file):
    path, html = html_file
    assert path.is_file() and path.read_text(encoding="utf-8") == html
    assert html.lstrip().lower().startswith("<!doctype html")
    assert external_urls(html) == []
    # Not only in attributes: the only absolute http(s) URLs anywhere in the document
    # (inlined client included) are XML namespace names, which are never fetched.
    urls = set(re.findall(r"https?://[A-Za-z0-9.\-]+", html))
    assert urls <= {"http://www.w3.org"}, urls
    assert "window.__VISER_EMBED_DATA__" in html


def test_external_url_check_catches_offenders():
    assert external_urls('<script src="https://cdn.example/x.js"></script>')
    assert external_urls("<link href='//cdn.example/x.css'>")
    assert external_urls("<style>a{background:url(http://x/y.png)}</style>")
    assert not external_urls('<a href="data:image/svg+xml,http://www.w3.org/2000/svg">')


def test_recording_holds_every_frame_with_the_scene_model_poses(html_file, short_run):
    _, html = html_file
    payload = replay.recorded_messages(html)
    times, idx = replay.playback_indices(short_run.t, FPS)
    assert len(times) == int(SHORT * FPS) + 1
    assert payload["durationSeconds"] == pytest.approx(times[-1] - times[0])
    msgs = payload["messages"]
    created = {m["name"] for _, m in msgs if m["type"].endswith("Message") and "props" in m}
    assert {"/quadrotor", "/platform", "/track", "/ground", "/trail", "/orbit"} <= created

    def track(kind, name, field):
        return [(t, m[field]) for t, m in msgs if m["type"] == kind and m["name"] == name]

    quad_pos = track("SetPositionMessage", "/quadrotor", "position")
    quad_rot = track("SetOrientationMessage", "/quadrotor", "wxyz")
    plat_pos = track("SetPositionMessage", "/platform", "position")
    # One pose per frame: the first comes with the scene snapshot (time 0), the rest
    # after each sleep of 1/fps.
    assert len(quad_pos) == len(quad_rot) == len(plat_pos) == len(times)
    np.testing.assert_allclose([t for t, _ in quad_pos], times - times[0], atol=1e-9)

    frames = scene_model.scene_frames(short_run.t[idx], short_run.state[idx],
                                      short_run.platform_x[idx],
                                      short_run.scenario.task.landing_altitude)
    np.testing.assert_allclose([p for _, p in quad_pos], frames.quadrotor_positions,
                               atol=1e-6)
    q = np.array([w for _, w in quad_rot])
    dots = np.abs(np.einsum("ij,ij->i", q, frames.quadrotor_wxyz))
    np.testing.assert_allclose(dots, 1.0, atol=1e-6)  # same rotation (q ~ -q)
    np.testing.assert_allclose([p for _, p in plat_pos], frames.platform_positions, atol=1e-6)
    # The camera frames the whole landing as the dashboard does.
    cams = [m for _, m in msgs if m["type"] == "SetCameraLookAtMessage"]
    assert cams, "no initial camera in the recording"


def test_more_frames_make_a_bigger_recording(short_run):
    few = replay.recorded_messages(replay.export_html(short_run, fps=2.0))
    assert len(few["messages"]) < len(replay.recorded_messages(
        replay.export_html(short_run, fps=4.0))["messages"])


def test_playback_indices():
    t = np.linspace(0.0, 1.0, 1001)
    times, idx = replay.playback_indices(t, 25.0)
    assert len(times) == 26 and times[-1] == pytest.approx(1.0)
    np.testing.assert_array_equal(idx, np.round(times * 1000).astype(int))
    times, idx = replay.playback_indices(np.linspace(0.0, 1.01, 102), 10.0)
    assert times[-1] == pytest.approx(1.01) and idx[-1] == 101  # last sample kept
    assert replay.playback_indices(np.array([0.0]), 25.0)[1].tolist() == [0]
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            replay.playback_indices(t, bad)
    with pytest.raises(ValueError):
        replay.playback_indices(np.linspace(0, 1e4, 10), 25.0)  # too many frames


def test_export_refuses_bad_arguments(short_run, tmp_path):
    with pytest.raises(TypeError):
        replay.export_html("not a run")
    with pytest.raises(ValueError):
        replay.export_html(short_run, speed=0.0)
    with pytest.raises(FileNotFoundError):
        replay.export_html(short_run, tmp_path / "no" / "x.html")


def test_cli_export_html(tmp_path, capsys, case1):
    cfg = tmp_path / "c.json"
    cfg.write_text(case1.with_values("task.duration", 4.0).to_json())
    out = tmp_path / "replay.html"
    assert main(["export-html", "--config", str(cfg), "--out", str(out), "--fps", "5"]) == 0
    assert out.is_file() and "replay.html" in capsys.readouterr().out
    payload = replay.recorded_messages(out.read_text(encoding="utf-8"))
    assert payload["durationSeconds"] == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["export-html", "--preset", "paper-case1"], "--out"),
        (["export-html", "--preset", "nope", "--out", "x.html"], "preset"),
        (["export-html", "--preset", "paper-case1", "--out", "x.txt"], ".html"),
        (["export-html", "--preset", "paper-case1", "--out", "no/such/x.html"],
         "does not exist"),
        (["export-html", "--preset", "paper-case1", "--out", "x.html", "--fps", "0"], "--fps"),
        (["export-html", "--preset", "paper-case1", "--out", "x.html", "--speed", "nan"],
         "--speed"),
        (["export-html", "--config", "missing.json", "--out", "x.html"], "not found"),
    ],
)
def test_cli_export_html_bad_input_exits_2(args, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.html").exists()


@pytest.mark.parametrize("speed", [0.25, 3.0])
def test_the_recording_plays_the_run_at_the_speed_asked(short_run, speed):
    """At ``speed`` the recording's clock runs 1/speed s per simulated second (issue 33):
    the pose recorded at replay time τ is the run's last sample at or before τ·speed, the
    whole recording lasts duration/speed, and the last frame, off the fps grid here
    (0.7 fps over 8 s: frames every 1/0.7 s, then the run's end), is the run's end."""
    fps = 0.7
    payload = replay.recorded_messages(replay.export_html(short_run, fps=fps, speed=speed))
    t = short_run.t
    duration = float(t[-1] - t[0])
    assert payload["durationSeconds"] == pytest.approx(duration / speed, rel=1e-9)
    quad = [(tau, m["position"]) for tau, m in payload["messages"]
            if m["type"] == "SetPositionMessage" and m["name"] == "/quadrotor"]
    taus = np.array([tau for tau, _ in quad])
    sim = np.append(np.arange(int(duration * fps) + 1) / fps, duration)   # 0 … 7.14, 8
    np.testing.assert_allclose(taus, sim / speed, atol=1e-9)
    i = np.searchsorted(t, t[0] + taus * speed + 1e-9, side="right") - 1
    x, y, z = short_run.state[i, :3].T
    np.testing.assert_allclose([p for _, p in quad], np.column_stack([x, -y, -z]),
                               atol=1e-6)


def test_playback_indices_of_a_run_not_starting_at_zero_and_at_the_frame_cap():
    t = 5.0 + np.linspace(0.0, 2.0, 201)
    times, idx = replay.playback_indices(t, 10.0)
    np.testing.assert_allclose(times, 5.0 + np.arange(21) / 10.0, atol=1e-12)
    np.testing.assert_array_equal(idx, np.arange(0, 201, 10))
    fps = 10.0
    cap = np.arange(replay.MAX_FRAMES) / fps            # exactly MAX_FRAMES frames: allowed
    assert len(replay.playback_indices(cap, fps)[0]) == replay.MAX_FRAMES
    with pytest.raises(ValueError, match="exceed MAX_FRAMES"):
        replay.playback_indices(np.append(cap, cap[-1] + 1 / fps), fps)
    for bad in (np.zeros((3, 2)), np.array([])):
        with pytest.raises(ValueError, match="non-empty 1-D"):
            replay.playback_indices(bad, fps)
    with pytest.raises(ValueError, match="fps must be positive, got 0"):
        replay.playback_indices(t, 0.0)


def test_export_prints_nothing_binds_loopback_and_names_what_it_refuses(short_run, tmp_path,
                                                                       capsys, monkeypatch):
    """The private server of an export: on 127.0.0.1, a port of the OS's choosing, its
    banner and stop message kept off the user's terminal; the refusals say what is wrong."""
    import viser

    seen: list[dict] = []
    real = viser.ViserServer

    def recording(*args, **kwargs):
        seen.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(viser, "ViserServer", recording)
    payload = replay.recorded_messages(replay.export_html(short_run, fps=2.0))
    assert [(k["host"], k["port"]) for k in seen] == [("127.0.0.1", 0)]
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""
    assert any(m["type"] == "SetCameraLookAtMessage" for _, m in payload["messages"])
    with pytest.raises(TypeError, match="must be an orbitland_viz Run, got str"):
        replay.export_html("not a run")
    with pytest.raises(ValueError, match="speed must be positive, got 0"):
        replay.export_html(short_run, speed=0.0)
    with pytest.raises(FileNotFoundError, match=r"output folder not found: .*no"):
        replay.export_html(short_run, tmp_path / "no" / "x.html")
    with pytest.raises(ValueError, match="no viser recording"):
        replay.recorded_messages("<html></html>")
