"""cli.py held to what its help and its module docstring promise, in-process and fast
enough for mutmut (issue 33, docs/mutation_testing.md): every subcommand's defaults and
types as its help states them, the source group, and the paths from a parsed command to
its computation with the computing stages replaced by recorders (arguments handed on,
what is printed, the exit code)."""

from __future__ import annotations

import itertools
import json
import sys
import types
import typing

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import cli

SRC = ["--preset", "paper-case1"]


def _parsed(*argv: str) -> dict:
    return vars(cli._parser().parse_args(list(argv)))


def test_each_subcommand_has_the_defaults_its_help_states():
    base = {"preset": "paper-case1", "config": None}
    assert _parsed("presets") == {"command": "presets"}
    assert _parsed("precompile") == {"command": "precompile"}
    assert _parsed("simulate", *SRC, "--out", "r.npz") == {
        **base, "command": "simulate", "out": "r.npz", "summary": None, "strategy": None}
    assert _parsed("export-html", *SRC, "--out", "r.html") == {
        **base, "command": "export-html", "out": "r.html", "fps": 25.0, "speed": 1.0}
    assert _parsed("video", *SRC, "--out", "v.mp4") == {
        **base, "command": "video", "out": "v.mp4", "fps": 30.0, "speed": 4.0,
        "width": 1280, "height": 720, "start": 0.0, "end": None, "chart": None,
        "no_overlay": False, "strategy": None}
    assert _parsed("figures", *SRC, "--out", "f") == {
        **base, "command": "figures", "out": "f", "case": None}
    assert _parsed("bench") == {"command": "bench", "repeats": 20, "check": False,
                                "quick": False}
    assert _parsed("basin", *SRC, "--out", "b.npz") == {
        **base, "command": "basin", "out": "b.npz", "strategy": None, "grid": 21,
        "axes": "x,xdot", "lateral": None, "x_range": (-1.0, 1.0),
        "xdot_range": (-1.0, 1.0), "duration": None, "workers": None,
        "stop_at_touchdown": False, "png": None}
    assert _parsed("montecarlo", *SRC, "--out", "m.npz", "--spread", "mass_error=0.1") == {
        **base, "command": "montecarlo", "out": "m.npz", "spread": "mass_error=0.1",
        "strategy": None, "n": 1000, "seed": 0, "duration": None, "workers": None,
        "scheduler": None, "png": None, "worst": None}
    assert _parsed("map", *SRC, "--out", "m.npz", "--x", "a=1:2:3", "--y", "b=1:2:3") == {
        **base, "command": "map", "out": "m.npz", "x": "a=1:2:3", "y": "b=1:2:3",
        "strategy": None, "duration": None, "metric": "status", "workers": None,
        "scheduler": None, "png": None}
    assert _parsed("snapshot", *SRC, "--out", "s.png") == {
        **base, "command": "snapshot", "out": "s.png", "t": 0.0, "page": False, "tab": None,
        "width": 1280, "height": 800}


def test_each_flag_takes_the_type_its_help_states():
    v = _parsed("video", "--config", "c.json", "--out", "v.gif", "--fps", "12", "--speed",
                "2", "--width", "640", "--height", "480", "--from", "1", "--to", "3",
                "--chart", "y1", "--no-overlay", "--strategy", "phase-locked")
    assert v["preset"] is None and v["config"] == "c.json"
    assert [(k, v[k], type(v[k])) for k in ("fps", "speed", "width", "height", "start",
                                            "end")] == [
        ("fps", 12.0, float), ("speed", 2.0, float), ("width", 640, int),
        ("height", 480, int), ("start", 1.0, float), ("end", 3.0, float)]
    assert (v["chart"], v["no_overlay"], v["strategy"]) == ("y1", True, "phase-locked")
    b = _parsed("basin", *SRC, "--out", "b.npz", "--grid", "5", "--x-range", "-2", "3",
                "--xdot-range", "0.5", "1.5", "--duration", "9", "--workers", "3",
                "--stop-at-touchdown", "--lateral", "stabilized", "--axes", "y,ydot")
    assert (b["grid"], b["x_range"], b["xdot_range"], b["duration"], b["workers"]) == (
        5, [-2.0, 3.0], [0.5, 1.5], 9.0, 3)
    assert b["stop_at_touchdown"] is True and b["lateral"] == "stabilized"
    h = _parsed("export-html", *SRC, "--out", "r.html", "--fps", "10", "--speed", "0.5")
    assert (h["fps"], h["speed"]) == (10.0, 0.5)
    m = _parsed("montecarlo", *SRC, "--out", "m.npz", "--spread", "wind_x=1", "--n", "7",
                "--seed", "3", "--duration", "4", "--workers", "2", "--scheduler",
                "tcp://127.0.0.1:1", "--png", "m.png", "--worst", "w.json")
    assert (m["n"], m["seed"], m["duration"], m["workers"]) == (7, 3, 4.0, 2)
    s = _parsed("snapshot", *SRC, "--out", "s.png", "--t", "2.5", "--page", "--tab",
                "Phase", "--width", "300", "--height", "400")
    assert (s["t"], s["page"], s["tab"], s["width"], s["height"]) == (
        2.5, True, "Phase", 300, 400)
    assert _parsed("figures", *SRC, "--out", "f", "--case", "2")["case"] == 2
    assert _parsed("bench", "--repeats", "3", "--check", "--quick") == {
        "command": "bench", "repeats": 3, "check": True, "quick": True}


@pytest.mark.parametrize(("argv", "needle"), [
    ([], "the following arguments are required: command"),
    (["simulate", "--out", "r.npz"], "one of the arguments --preset --config is required"),
    (["simulate", *SRC, "--config", "c.json", "--out", "r.npz"],
     "argument --config: not allowed with argument --preset"),
    (["simulate", *SRC], "the following arguments are required: --out"),
    (["export-html", *SRC], "the following arguments are required: --out"),
    (["video", *SRC], "the following arguments are required: --out"),
    (["figures", *SRC], "the following arguments are required: --out"),
    (["basin", *SRC], "the following arguments are required: --out"),
    (["montecarlo", *SRC, "--out", "m.npz"], "the following arguments are required: --spread"),
    (["map", *SRC, "--out", "m.npz", "--y", "b=1:2:3"],
     "the following arguments are required: --x"),
    (["map", *SRC, "--out", "m.npz", "--x", "b=1:2:3"],
     "the following arguments are required: --y"),
    (["snapshot", *SRC], "the following arguments are required: --out"),
    (["montecarlo", *SRC, "--spread", "x=1"], "the following arguments are required: --out"),
    (["map", *SRC, "--x", "a=1:2:2", "--y", "b=1:2:2"],
     "the following arguments are required: --out"),
    *[([cmd, *SRC, "--out", "o", "--strategy", "best"], "invalid choice: 'best'")
      for cmd in ("simulate", "video", "basin", "montecarlo", "map")],
    (["basin", *SRC, "--out", "o", "--lateral", "sideways"], "invalid choice: 'sideways'"),
    (["map", *SRC, "--out", "o", "--metric", "colour"], "invalid choice: 'colour'"),
    (["snapshot", *SRC, "--out", "o", "--tab", "Nope"], "invalid choice: 'Nope'"),
    (["figures", *SRC, "--out", "f", "--case", "3"], "invalid choice: 3"),
    (["basin", *SRC, "--out", "b.npz", "--grid", "2.5"], "invalid int value: '2.5'"),
    (["basin", *SRC, "--out", "b.npz", "--x-range", "1"], "expected 2 arguments"),
    (["bench", "--repeats", "x"], "invalid int value: 'x'"),
    (["export-html", *SRC, "--out", "r.html", "--fps", "x"], "invalid float value: 'x'"),
])
def test_a_command_line_argparse_refuses_exits_2_with_its_one_line(capsys, argv, needle):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("orbitland: ") and needle in err, err


# --- from the parsed command to its computation, with recorders for the computing stages ---

class _Recorder:
    """Stands in for a computing function: records its calls, returns ``value``."""

    def __init__(self, value=None):
        self.calls: list[tuple[tuple, dict]] = []
        self.value = value

    def __call__(self, *args, **kwargs):
        self.calls.append((args, kwargs))
        return self.value


def _fake_run(scenario=None, t=(0.0, 4.0), status="ok", ok=True):
    saved: dict[str, object] = {}
    res = types.SimpleNamespace(
        status=status, ok=ok, t=np.asarray(t, float), scenario=scenario,
        metrics=types.SimpleNamespace(verdict="LANDED (by hand)"),
        timings={"design_s": 0.25, "simulate_s": 2.0},
        summary=lambda: {"status": status, "touchdown_s": 3.5},
        save_npz=lambda path: saved.setdefault("npz", path),
        save_csv=lambda path: saved.setdefault("csv", path))
    res.saved = saved
    return res


@pytest.fixture
def fake_run(monkeypatch):
    """pipeline.run replaced: records the scenario it is given, returns a fake result."""
    from orbitland_viz import pipeline

    calls = _Runs()

    def run(scenario):
        calls.append(scenario)
        return _fake_run(scenario, t=calls.t)

    monkeypatch.setattr(pipeline, "run", run)
    return calls


class _Runs(list):
    """The scenarios pipeline.run was given; ``t`` the sample times of the next result."""

    t = (0.0, 4.0)


def _lines(capsys) -> tuple[list[str], list[str]]:
    cap = capsys.readouterr()
    return cap.out.splitlines(), cap.err.splitlines()


OUTPUT_FLAGS = [
    ("simulate", ["--out", "{bad}.npz"], "--out"),
    ("simulate", ["--out", "{ok}.npz", "--summary", "{bad}.json"], "--summary"),
    ("export-html", ["--out", "{bad}.html"], "--out"),
    ("video", ["--out", "{bad}.gif"], "--out"),
    ("basin", ["--out", "{bad}.npz"], "--out"),
    ("basin", ["--out", "{ok}.npz", "--png", "{bad}.png"], "--png"),
    ("montecarlo", ["--spread", "wind_x=1", "--out", "{bad}.npz"], "--out"),
    ("montecarlo", ["--spread", "wind_x=1", "--out", "{ok}.npz", "--png", "{bad}.png"],
     "--png"),
    ("montecarlo", ["--spread", "wind_x=1", "--out", "{ok}.npz", "--worst", "{bad}.json"],
     "--worst"),
    ("map", ["--x", "a=1:2:2", "--y", "b=1:2:2", "--out", "{bad}.npz"], "--out"),
    ("map", ["--x", "a=1:2:2", "--y", "b=1:2:2", "--out", "{ok}.npz", "--png", "{bad}.png"],
     "--png"),
    ("snapshot", ["--out", "{bad}.png"], "--out"),
]


@pytest.mark.parametrize(("command", "rest", "flag"), OUTPUT_FLAGS,
                         ids=[f"{c}{f}" for c, _, f in OUTPUT_FLAGS])
def test_an_output_in_a_missing_folder_is_refused_naming_its_flag(tmp_path, capsys,
                                                                  no_computation, command,
                                                                  rest, flag):
    bad = tmp_path / "nope" / "f"
    argv = [a.replace("{bad}", str(bad)).replace("{ok}", str(tmp_path / "ok")) for a in rest]
    assert cli.main([command, *SRC, *argv]) == 2
    given = next(a for a in argv if a.startswith(str(bad)))
    assert _lines(capsys)[1] == [
        f"orbitland: {flag} {given}: the folder {bad.parent} does not exist"]
    assert no_computation == [] and not list(tmp_path.iterdir())


def test_simulate_writes_the_run_and_its_summary_and_reports_the_timings(tmp_path, capsys,
                                                                         fake_run):
    out, summary = tmp_path / "r.npz", tmp_path / "s.json"
    assert cli.main(["simulate", *SRC, "--out", str(out), "--summary", str(summary),
                     "--strategy", "phase-locked"]) == 0
    assert [s.control.landing for s in fake_run] == ["phase-locked"]
    assert json.loads(summary.read_text()) == {"status": "ok", "touchdown_s": 3.5}
    lines, _ = _lines(capsys)
    # 0.25 s of design and 2 s of simulation, in ms to one decimal
    assert lines[0] == f"ok: LANDED (by hand) (design 250.0 ms, simulate 2000.0 ms) -> {out}"


def test_the_duration_note_appears_below_the_recommended_duration_only():
    from orbitland_viz.landing import recommended_duration

    s = ov.presets.get("paper-case1").with_values("control.landing", "phase-locked")
    need = recommended_duration(s)
    assert cli._duration_note(s.with_values("task.duration", need)) is None
    note = cli._duration_note(s.with_values("task.duration", need - 1.0))
    assert note.startswith(f"note: task.duration = {need - 1:g} s; phase-locked needs about "
                           f"{need:g} s to land from every phase")
    assert cli._duration_note(s.with_values("control.landing", "paper")
                              .with_values("task.duration", 5.0)) is None


def test_a_config_of_exactly_the_cap_loads_and_one_byte_more_is_refused(tmp_path, capsys):
    from orbitland_viz.scenario import MAX_JSON_BYTES

    doc = json.dumps({"task": {"duration": 7.0}})
    at_cap = tmp_path / "cap.json"
    at_cap.write_text(doc + " " * (MAX_JSON_BYTES - len(doc)))
    assert at_cap.stat().st_size == MAX_JSON_BYTES
    assert cli.load_scenario(None, str(at_cap)).task.duration == 7.0
    over = tmp_path / "over.json"
    over.write_text(doc + " " * (MAX_JSON_BYTES + 1 - len(doc)))
    with pytest.raises(ov.ScenarioError) as exc:
        cli.load_scenario(None, str(over))
    assert (exc.value.path, exc.value.value) == ("config", str(over))
    assert f"at most {MAX_JSON_BYTES} bytes" in str(exc.value)


def test_export_html_takes_its_ranges_edges_and_hands_on_the_run(tmp_path, capsys, fake_run,
                                                                 monkeypatch):
    from orbitland_viz import replay

    export = _Recorder("x" * 1_050_000)
    monkeypatch.setattr(replay, "export_html", export)
    out = tmp_path / "r.htm"
    for fps, speed in ((1, 0.05), (120, 100)):
        assert cli.main(["export-html", *SRC, "--out", str(out), "--fps", str(fps),
                         "--speed", str(speed)]) == 0
        (run, path), kw = export.calls[-1]
        assert run.scenario is fake_run[-1] == ov.presets.get("paper-case1") and path == out
        assert kw == {"fps": float(fps), "speed": float(speed)}
    lines, _ = _lines(capsys)
    assert lines[-1] == f"ok: LANDED (by hand) -> {out} (1.1 MB)"    # 1.05e6 characters
    for flag, value, allowed in (("--fps", "0.99", "[1, 120]"), ("--fps", "120.5", "[1, 120]"),
                                 ("--fps", "inf", "[1, 120]"),
                                 ("--speed", "0.049", "[0.05, 100]"),
                                 ("--speed", "100.5", "[0.05, 100]")):
        assert cli.main(["export-html", *SRC, "--out", str(out), flag, value]) == 2
        assert _lines(capsys)[1] == [f"orbitland: {flag} {float(value):g}: must be in {allowed}"]
    assert len(fake_run) == 2


def test_export_html_refuses_more_frames_than_the_replay_holds(tmp_path, capsys, fake_run,
                                                               monkeypatch):
    """(t_end − t_0)·fps + 2 frames, at most replay.MAX_FRAMES: a run from t = 1 s."""
    from orbitland_viz import replay

    monkeypatch.setattr(replay, "export_html", _Recorder("x"))
    out = tmp_path / "r.html"
    span = (replay.MAX_FRAMES - 2) / 2                     # at 2 fps: exactly MAX_FRAMES
    fake_run.t = (1.0, 1.5, 2.0, 1.0 + span)
    assert cli.main(["export-html", *SRC, "--out", str(out), "--fps", "2"]) == 0
    fake_run.t = (1.0, 1.5, 2.0, 1.5 + span)               # one frame more
    assert cli.main(["export-html", *SRC, "--out", str(out), "--fps", "2"]) == 2
    assert _lines(capsys)[1] == [f"orbitland: --fps 2: {replay.MAX_FRAMES + 1} frames for this "
                                 f"run; at most {replay.MAX_FRAMES} (lower --fps)"]


def test_video_hands_its_settings_on_and_notes_a_run_that_ends_early(tmp_path, capsys,
                                                                    fake_run, monkeypatch):
    from orbitland_viz import video

    rendered = _Recorder(types.SimpleNamespace(frames=45, seconds=3.25))
    monkeypatch.setattr(video, "render", rendered)
    out = tmp_path / "v.gif"
    fake_run.t = (0.0, 10.0, 20.0, 30.0)
    assert cli.main(["video", *SRC, "--out", str(out), "--fps", "10", "--speed", "2",
                     "--width", "640", "--height", "480", "--from", "1", "--to", "60",
                     "--no-overlay", "--chart", "y1", "--strategy", "phase-locked"]) == 0
    assert [s.control.landing for s in fake_run] == ["phase-locked"]
    (run, path, settings), kw = rendered.calls[0]
    assert run.scenario is fake_run[0] and path == out
    assert settings == video.VideoSettings(fps=10.0, speed=2.0, width=640, height=480,
                                           start=1.0, end=60.0, overlay=False, chart="y1")
    assert isinstance(kw["progress"], cli._ProgressBar) and kw["progress"].total == 145
    lines, err = _lines(capsys)
    assert "note: the run ends at 30.00 s (ok); the video stops there" in err
    assert lines == [f"ok: LANDED (by hand) -> {out} (45 frames, 4.5 s of video at 10 fps, "
                     f"rendered in 3.2 s)"]
    # the overlay on by default; --to at the run's end: no note
    assert cli.main(["video", *SRC, "--out", str(out), "--to", "30"]) == 0
    assert rendered.calls[1][0][2].overlay is True
    assert "note" not in capsys.readouterr().err


def test_video_refusals_name_the_flag_and_the_value_as_typed(tmp_path, capsys, fake_run,
                                                            monkeypatch):
    from orbitland_viz import video

    monkeypatch.setattr(video, "render", _Recorder())
    out = str(tmp_path / "v.gif")
    cases = [
        (["--width", "641"], "--width 641: must be an even whole number of pixels in "
                             "[64, 3840]"),
        (["--from", "60.5"], "--from 60.5: must be within the task's duration, 60 s"),
        (["--to", "61"], "--to 61: must be within the task's duration, 60 s"),
    ]
    for rest, message in cases:
        assert cli.main(["video", *SRC, "--out", out, *rest]) == 2
        assert _lines(capsys)[1] == [f"orbitland: {message}"]
    assert fake_run == []
    # --to at the task's duration is within it; the run ending at 4 s, --from 5 is not
    assert cli.main(["video", *SRC, "--out", out, "--from", "5", "--to", "60"]) == 2
    assert _lines(capsys)[1] == ["orbitland: --from 5: must be before the run's end, 4.00 s"]
    assert len(fake_run) == 1


def test_figures_say_which_extra_is_missing_and_write_into_an_existing_folder(
        tmp_path, capsys, fake_run, monkeypatch):
    from orbitland_viz import figures

    def missing():
        raise ImportError("figures need matplotlib: pip install 'orbitland_viz[figures]'")

    monkeypatch.setattr(figures, "require_matplotlib", missing)
    assert cli.main(["figures", *SRC, "--out", str(tmp_path)]) == 2
    assert _lines(capsys)[1] == ["orbitland: figures need matplotlib: pip install "
                                 "'orbitland_viz[figures]'"]
    monkeypatch.setattr(figures, "require_matplotlib", lambda: None)
    write = _Recorder([tmp_path / "fig2.png", tmp_path / "fig2.svg"])
    monkeypatch.setattr(figures, "write_paper_figures", write)
    assert cli.main(["figures", *SRC, "--out", str(tmp_path), "--case", "1"]) == 0
    (run, folder), kw = write.calls[0]
    assert run.scenario is fake_run[0] == ov.presets.get("paper-case1")
    assert folder == tmp_path and kw == {"case": 1}
    assert _lines(capsys)[0] == [f"ok: LANDED (by hand) -> {tmp_path}/fig2.png, "
                                 f"{tmp_path}/fig2.svg"]


class _FakeSweep:
    """A map, a basin or a Monte-Carlo result as the commands read it."""

    def __init__(self, scenario=None, backend="numpy"):
        self.scenario = scenario
        self.backend = backend
        self.written: dict[str, object] = {}
        self.status = np.array([[0, -1], [-1, 0]])
        self.message = np.array([["", "first\nrefusal"], ["second", ""]])

    def save_npz(self, path):
        self.written["npz"] = path

    def save_png(self, path, *metric):
        self.written["png"] = (path, *metric)
        return self.backend

    def summary_line(self):
        return "SUMMARY"

    def worst(self, k):
        self.written["worst"] = k
        return [{"run": i, "scenario": {"task": {"duration": 1.0}}} for i in range(2)]


def test_basin_hands_every_flag_to_the_sweep_and_writes_what_it_returns(tmp_path, capsys,
                                                                        monkeypatch):
    from orbitland_viz import basin

    result = _FakeSweep(ov.presets.get("paper-case1"), backend="matplotlib")
    sweep = _Recorder(result)
    monkeypatch.setattr(basin, "sweep", sweep)
    out, png = tmp_path / "b.npz", tmp_path / "b.png"
    assert cli.main(["basin", *SRC, "--out", str(out), "--png", str(png), "--grid", "3",
                     "--x-range", "-2", "2", "--xdot-range", "0", "1", "--duration", "9",
                     "--workers", "1", "--stop-at-touchdown", "--lateral", "stabilized",
                     "--axes", "x,y"]) == 0
    (scenario,), kw = sweep.calls[0]
    assert scenario.control.lateral == "stabilized"
    assert callable(kw.pop("progress"))
    assert kw == {"strategy": "paper", "grid": 3, "x_range": (-2.0, 2.0),
                  "xdot_range": (0.0, 1.0), "duration": 9.0, "workers": 1,
                  "stop_at_touchdown": True, "axes": "x,y"}
    assert result.written == {"npz": out, "png": (png,)}
    assert _lines(capsys)[0] == [f"SUMMARY -> {out}", f"heat map (matplotlib) -> {png}"]
    result.backend = "numpy"
    assert cli.main(["basin", *SRC, "--out", str(out), "--png", str(png),
                     "--strategy", "phase-locked"]) == 0
    assert sweep.calls[1][1]["strategy"] == "phase-locked"
    assert sweep.calls[1][0][0].control.lateral == "ignored"
    assert _lines(capsys)[0][-1] == f"heat map (numpy PNG writer) -> {png}"


def test_montecarlo_hands_every_flag_to_the_sweep_and_writes_what_it_returns(tmp_path,
                                                                             capsys,
                                                                             monkeypatch):
    from orbitland_viz import montecarlo

    result = _FakeSweep()
    run = _Recorder(result)
    monkeypatch.setattr(montecarlo, "run", run)
    out, png, worst = tmp_path / "m.npz", tmp_path / "m.png", tmp_path / "w.json"
    assert cli.main(["montecarlo", *SRC, "--out", str(out), "--png", str(png), "--worst",
                     str(worst), "--spread", "mass_error=0.1", "--n", "7", "--seed", "3",
                     "--duration", "9", "--workers", "1", "--strategy",
                     "phase-locked"]) == 0
    (base, spread, n), kw = run.calls[0]
    assert (base.control.landing, base.task.duration) == ("phase-locked", 9.0)
    assert spread == {"mass_error": 0.1} and n == 7
    assert callable(kw.pop("progress"))
    assert kw == {"seed": 3, "executor": None, "workers": 1}
    assert result.written == {"npz": out, "png": (png,), "worst": 10}
    assert json.loads(worst.read_text()) == result.worst(10)
    assert _lines(capsys)[0] == [
        f"SUMMARY -> {out}", f"worst runs (scenario JSON for --config replay) -> {worst}",
        f"histograms -> {png}"]
    # without --png and --worst nothing else is written
    result.written.clear()
    assert cli.main(["montecarlo", *SRC, "--out", str(out), "--spread", "wind_x=1"]) == 0
    assert result.written == {"npz": out}
    assert _lines(capsys)[0] == [f"SUMMARY -> {out}"]


def test_map_hands_its_axes_on_and_shows_the_first_refused_cell(tmp_path, capsys,
                                                                monkeypatch):
    from orbitland_viz import maps

    result = _FakeSweep()
    sweep = _Recorder(result)
    monkeypatch.setattr(maps, "sweep", sweep)
    out, png = tmp_path / "m.npz", tmp_path / "m.png"
    assert cli.main(["map", *SRC, "--x", "platform.period=2:4:3", "--y",
                     "platform.amplitude=0.2:0.4:2", "--out", str(out), "--png", str(png),
                     "--strategy", "phase-locked", "--duration", "9", "--workers", "1",
                     "--metric", "landed"]) == 0
    (scenario,), kw = sweep.calls[0]
    assert scenario == ov.presets.get("paper-case1")
    assert callable(kw.pop("progress"))
    assert kw == {"x": maps.Axis.parse("platform.period=2:4:3"),
                  "y": maps.Axis.parse("platform.amplitude=0.2:0.4:2"),
                  "strategy": "phase-locked", "duration": 9.0, "executor": None,
                  "workers": 1}
    assert result.written == {"npz": out, "png": (png, "landed")}
    assert _lines(capsys)[0] == [f"SUMMARY -> {out}", "e.g. refused: first refusal",
                                 f"map by landed (numpy PNG writer) -> {png}"]
    result.backend, result.status = "matplotlib", np.zeros((2, 2), int)
    result.written.clear()
    assert cli.main(["map", *SRC, "--x", "platform.period=2:4:3", "--y",
                     "platform.amplitude=0.2:0.4:2", "--out", str(out), "--png",
                     str(png)]) == 0
    assert result.written == {"npz": out, "png": (png, "status")}
    assert _lines(capsys)[0] == [f"SUMMARY -> {out}",
                                 f"map by status (matplotlib) -> {png}"]


def test_snapshot_checks_its_sizes_and_time_at_their_edges_and_writes_the_frame(
        tmp_path, capsys, monkeypatch):
    from orbitland_viz.testing import browser, snapshot

    monkeypatch.setattr(browser, "browser_unavailable", lambda: None)
    take = _Recorder(b"\x89PNG by hand")
    monkeypatch.setattr(snapshot, "take_snapshot", take)
    out = tmp_path / "s.png"
    for rest in (["--width", "200", "--height", "4096", "--t", "0"],
                 ["--width", "4096", "--height", "200", "--t", "60", "--page", "--tab",
                  "Phase"]):
        assert cli.main(["snapshot", *SRC, "--out", str(out), *rest]) == 0
    (s, t), kw = take.calls[0]
    assert s == ov.presets.get("paper-case1") and t == 0.0
    assert kw == {"page": False, "tab": None, "viewport": {"width": 200, "height": 4096},
                  "preset": "paper-case1"}
    assert take.calls[1][0][1] == 60.0
    assert take.calls[1][1] == {"page": True, "tab": "Phase",
                                "viewport": {"width": 4096, "height": 200},
                                "preset": "paper-case1"}
    assert out.read_bytes() == b"\x89PNG by hand"
    assert _lines(capsys)[0] == [f"frame at t = 0 s -> {out}", f"frame at t = 60 s -> {out}"]
    for rest, message in (
            (["--width", "199"], "--width 199: must be in [200, 4096] px"),
            (["--height", "4097"], "--height 4097: must be in [200, 4096] px"),
            (["--t", "-0.5"], "--t -0.5: must be in [0, 60] s (the task's duration)"),
            (["--t", "60.5"], "--t 60.5: must be in [0, 60] s (the task's duration)"),
            (["--t", "nan"], "--t nan: must be in [0, 60] s (the task's duration)"),
            (["--tab", "Phase"], "--tab Phase: only with --page (the 3D view has no tabs)")):
        assert cli.main(["snapshot", *SRC, "--out", str(out), *rest]) == 2
        assert _lines(capsys)[1] == [f"orbitland: {message}"]
    monkeypatch.setattr(browser, "browser_unavailable", lambda: "no chromium here")
    assert cli.main(["snapshot", *SRC, "--out", str(out)]) == 2
    assert _lines(capsys)[1] == ["orbitland: snapshot needs headless Chromium: no chromium here"]
    assert len(take.calls) == 2


def test_presets_are_listed_with_their_lessons_filled_to_88_columns(capsys):
    from orbitland_viz import presets

    assert cli.main(["presets"]) == 0
    lines = capsys.readouterr().out.split("\n")
    for name in presets.names():
        i = lines.index(f"{name}: {presets.title(name)}")
        end = lines.index("", i)
        body = lines[i + 1:end]
        assert body and all(ln.startswith("    ") and len(ln) <= 88 for ln in body)
        words = [w for ln in body for w in ln.split()]
        assert words == presets.describe(name).split()
        # greedy: the next line's first word would not have fitted on this one
        for ln, nxt in itertools.pairwise(body):
            assert len(ln) + 1 + len(nxt.split()[0]) > 88
        # hyphenated words are kept whole
        hyphenated = {w for w in words if "-" in w.strip("-")}
        assert all(w in words for w in hyphenated)


class _TTY:
    """stderr as a terminal, recording what is written."""

    def __init__(self, tty=True):
        self.text, self.tty, self.flushed = "", tty, 0

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        self.flushed += 1


def test_the_sweeps_progress_is_redrawn_in_place_on_a_terminal_only(monkeypatch, capsys):
    term = _TTY()
    monkeypatch.setattr(sys, "stderr", term)
    progress = cli._terminal_progress("starts")
    for done in (0, 3, 10):
        progress(done, 10)
    assert term.text == "\r  0/10 starts\r  3/10 starts\r  10/10 starts\n"
    assert term.flushed >= 3
    log = _TTY(tty=False)
    monkeypatch.setattr(sys, "stderr", log)
    progress = cli._terminal_progress("runs")
    progress(5, 10)
    assert log.text == "" and capsys.readouterr().out == ""


def test_the_video_progress_bar_draws_tenths_in_a_log_and_every_frame_on_a_terminal(
        monkeypatch):
    log = _TTY(tty=False)
    monkeypatch.setattr(sys, "stderr", log)
    bar = cli._ProgressBar(450)
    bar._time = lambda: bar.t0 + 12.34
    for done in range(451):
        bar(done, 450)
    bar.done()
    lines = log.text.split("\n")
    assert lines[-1] == "" and len(lines) == 12        # 0/450, each tenth, 450/450
    assert lines[0] == "[" + "-" * 30 + "] 0/450 frames, 12.3 s"
    assert lines[1] == "[###" + "-" * 27 + "] 45/450 frames, 12.3 s"
    assert lines[10] == "[" + "#" * 30 + "] 450/450 frames, 12.3 s"
    assert lines[5] == "[" + "#" * 15 + "-" * 15 + "] 225/450 frames, 12.3 s"
    term = _TTY()
    monkeypatch.setattr(sys, "stderr", term)
    bar = cli._ProgressBar(4)
    bar._time = lambda: bar.t0 + 1.0
    for done in (1, 1, 4):
        bar(done, 4)
    assert term.text == ("\r[#######" + "-" * 23 + "] 1/4 frames, 1.0 s"
                         "\r[#######" + "-" * 23 + "] 1/4 frames, 1.0 s"
                         "\r[" + "#" * 30 + "] 4/4 frames, 1.0 s")
    bar.done()
    assert term.text.endswith(" frames, 1.0 s\n")
    monkeypatch.setattr(sys, "stderr", log)
    log.text = ""
    empty = cli._ProgressBar(0)
    empty._time = lambda: empty.t0
    empty(0, 0)
    assert log.text == "[" + "-" * 30 + "] 0/0 frames, 0.0 s\n"


def test_a_reader_gone_points_stdout_at_dev_null(tmp_path, monkeypatch):
    import os

    path = tmp_path / "stdout"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        monkeypatch.setattr(sys, "stdout", types.SimpleNamespace(fileno=lambda: fd))
        assert cli._reader_gone() == 0
        os.write(fd, b"after the reader left")
    finally:
        os.close(fd)
    assert path.read_bytes() == b""


def test_main_dispatches_dashboard_bench_and_precompile(monkeypatch, capsys):
    from orbitland_viz import bench, numba_cache

    dash = _Recorder(0)
    monkeypatch.setitem(sys.modules, "orbitland_viz.dashboard.app",
                        types.SimpleNamespace(main=dash))
    assert cli.main(["dashboard", "--port", "0"]) == 0
    assert dash.calls == [((["--port", "0"],), {"prog": "orbitland dashboard"})]
    b = _Recorder(1)
    monkeypatch.setattr(bench, "main", b)
    assert cli.main(["bench", "--repeats", "2", "--check"]) == 1
    assert b.calls == [((), {"repeats": 2, "check": True, "quick": False})]
    assert cli.main(["bench", "--repeats", "0"]) == 2
    assert _lines(capsys)[1] == ["orbitland: --repeats 0: must be at least 1"]
    monkeypatch.setattr(numba_cache, "warm", lambda: 1.25)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert cli.main(["precompile"]) == 0
    assert _lines(capsys)[0] == ["orbitland: the closed loop is compiled and cached (1.2 s; "
                                 "NUMBA_CACHE_DIR=not set)"]
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/tmp/nc")
    assert cli.main(["precompile"]) == 0
    assert _lines(capsys)[0][0].endswith("NUMBA_CACHE_DIR=/tmp/nc)")


def test_a_missing_extra_is_named_and_another_missing_module_is_not_hidden(monkeypatch,
                                                                          capsys):
    def missing(name):
        def fail(*args, **kwargs):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return fail

    monkeypatch.setattr(cli, "_presets", missing("plotly.graph_objects"))
    assert cli.main(["presets"]) == 2
    assert _lines(capsys)[1] == ["orbitland: presets needs the 'dashboard' extra "
                                 "(plotly.graph_objects is not installed): pip install "
                                 "'orbitland_viz[dashboard]'"]
    monkeypatch.setattr(cli, "_presets", missing("nonesuch"))
    with pytest.raises(ModuleNotFoundError):
        cli.main(["presets"])
    monkeypatch.setattr(cli, "_presets", _raises(BrokenPipeError()))
    monkeypatch.setattr(cli, "_reader_gone", lambda: 0)
    assert cli.main(["presets"]) == 0
    monkeypatch.setattr(cli, "_presets", _raises(PermissionError(13, "Permission denied")))
    assert cli.main(["presets"]) == 2
    assert _lines(capsys)[1] == ["orbitland: [Errno 13] Permission denied"]


def _raises(exc):
    def fail(*args, **kwargs):
        raise exc
    return fail


def test_a_flag_value_is_shown_as_typed():
    assert cli._shown(0.0) == "0" and cli._shown(2.50) == "2.5" and cli._shown(1280) == "1280"
    assert cli._shown("y9") == "y9"


def test_every_subcommand_and_flag_explains_itself_in_help(capsys):
    """`orbitland --help` names the program and its purpose (the module docstring's first
    line) and lists each subcommand with its help; each subcommand's flags have a help."""
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: orbitland ")
    assert cli.__doc__.splitlines()[0] in text
    parser = cli._parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    listed = {a.dest: a.help for a in sub._choices_actions}
    # the module docstring's list
    assert set(listed) == set(sub.choices) == {
        "presets", "simulate", "export-html", "figures", "video", "bench", "basin",
        "montecarlo", "map", "dashboard", "snapshot", "precompile"}
    for name, sp in sub.choices.items():
        assert listed[name], name
        if name == "dashboard":               # its own parser's flags (app.py)
            continue
        assert sp.prog == f"orbitland {name}"
        for action in sp._actions:
            if action.dest != "help":
                assert action.help, (name, action.dest)
    helps = {name: " ".join(sp.format_help().split()) for name, sp in sub.choices.items()}
    assert "--x-range LO HI" in helps["basin"] and "--xdot-range LO HI" in helps["basin"]
    assert "--x FIELD=LO:HI:N" in helps["map"] and "--y FIELD=LO:HI:N" in helps["map"]
    assert "--t SECONDS" in helps["snapshot"]


def test_a_refused_repeats_count_and_main_without_arguments_reads_sys_argv(monkeypatch,
                                                                          capsys):
    from orbitland_viz import bench

    monkeypatch.setattr(bench, "main", _Recorder(0))
    assert cli.main(["bench", "--repeats", "1"]) == 0
    monkeypatch.setattr(sys, "argv", ["orbitland", "bench", "--repeats", "3"])
    assert cli.main() == 0
    assert bench.main.calls[-1] == ((), {"repeats": 3, "check": False, "quick": False})


class _FakeClient:
    """distributed.Client: records its address and whether it was closed."""

    made: typing.ClassVar[list] = []

    def __init__(self, address):
        self.address, self.closed, self.executor = address, False, object()
        _FakeClient.made.append(self)

    def get_executor(self):
        return self.executor

    def close(self):
        self.closed = True


def _tty_progress(kw, term) -> str:
    """What the progress callback handed to a sweep draws on the terminal."""
    term.text = ""
    kw["progress"](1, 4)
    return term.text


def test_a_scheduler_address_runs_the_sweep_on_its_executor_and_closes_the_client(
        tmp_path, monkeypatch, capsys):
    from orbitland_viz import maps, montecarlo

    monkeypatch.setitem(sys.modules, "distributed", types.SimpleNamespace(Client=_FakeClient))
    _FakeClient.made = []
    term = _TTY()
    monkeypatch.setattr(sys, "stderr", term)
    run = _Recorder(_FakeSweep())
    monkeypatch.setattr(montecarlo, "run", run)
    assert cli.main(["montecarlo", *SRC, "--out", str(tmp_path / "m.npz"), "--spread",
                     "wind_x=1", "--scheduler", "tcp://127.0.0.1:8786"]) == 0
    (client,) = _FakeClient.made
    assert client.address == "tcp://127.0.0.1:8786" and client.closed
    assert run.calls[0][1]["executor"] is client.executor
    assert _tty_progress(run.calls[0][1], term) == "\r  1/4 runs"
    sweep = _Recorder(_FakeSweep())
    monkeypatch.setattr(maps, "sweep", sweep)
    assert cli.main(["map", *SRC, "--x", "platform.period=2:4:3", "--y",
                     "platform.amplitude=0.2:0.4:2", "--out", str(tmp_path / "p.npz"),
                     "--scheduler", "tcp://127.0.0.1:8787"]) == 0
    client = _FakeClient.made[-1]
    assert client.address == "tcp://127.0.0.1:8787" and client.closed
    assert sweep.calls[0][1]["executor"] is client.executor
    assert _tty_progress(sweep.calls[0][1], term) == "\r  1/4 cells"
    with cli._scheduler_executor(None) as ex:
        assert ex is None
    with cli._scheduler_executor("") as ex:
        assert ex is None


def test_the_basin_progress_counts_starts(tmp_path, monkeypatch, capsys):
    from orbitland_viz import basin

    sweep = _Recorder(_FakeSweep(ov.presets.get("paper-case1")))
    monkeypatch.setattr(basin, "sweep", sweep)
    term = _TTY()
    monkeypatch.setattr(sys, "stderr", term)
    assert cli.main(["basin", *SRC, "--out", str(tmp_path / "b.npz")]) == 0
    assert _tty_progress(sweep.calls[0][1], term) == "\r  1/4 starts"


def test_montecarlo_refuses_a_bad_worker_count_before_the_sweep(tmp_path, monkeypatch,
                                                                capsys):
    from orbitland_viz import montecarlo

    run = _Recorder(_FakeSweep())
    monkeypatch.setattr(montecarlo, "run", run)
    assert cli.main(["montecarlo", *SRC, "--out", str(tmp_path / "m.npz"), "--spread",
                     "wind_x=1", "--workers", "0"]) == 2
    (line,) = _lines(capsys)[1]
    assert line.startswith("orbitland: invalid configuration: workers = 0")
    assert run.calls == []


def test_an_output_that_cannot_be_written_names_its_flag_and_the_reason(tmp_path, capsys,
                                                                        no_computation,
                                                                        monkeypatch):
    import pathlib

    real = pathlib.Path.open

    def refuse(self, mode="r", *args, **kwargs):     # a folder the user may not write in
        if self.parent == tmp_path:
            raise PermissionError(13, "Permission denied")
        return real(self, mode, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "open", refuse)
    given = str(tmp_path / "r.npz")
    assert cli.main(["simulate", *SRC, "--out", given]) == 2
    assert _lines(capsys)[1] == [f"orbitland: --out {given}: cannot be written (Permission "
                                 f"denied)"]
    # an error without a strerror is shown whole
    monkeypatch.setattr(pathlib.Path, "open", _raises(OSError("quota exceeded")))
    assert cli.main(["simulate", *SRC, "--out", given]) == 2
    assert _lines(capsys)[1] == [f"orbitland: --out {given}: cannot be written (quota "
                                 f"exceeded)"]


def test_a_config_that_grows_after_its_size_check_is_read_to_the_cap_only(tmp_path,
                                                                         monkeypatch):
    import os
    import pathlib

    from orbitland_viz.scenario import MAX_JSON_BYTES

    path = tmp_path / "big.json"
    path.write_text("{" + " " * (3 * MAX_JSON_BYTES) + "}")
    real = pathlib.Path.stat

    def small(self, *args, **kwargs):             # the size when it was checked
        st = list(real(self, *args, **kwargs))
        st[6] = 10
        return os.stat_result(st)

    monkeypatch.setattr(pathlib.Path, "stat", small)
    with pytest.raises(ov.ScenarioError) as exc:
        cli.load_scenario(None, str(path))
    assert exc.value.value == f"<{MAX_JSON_BYTES + 1} bytes>"


def test_video_checks_for_matplotlib_only_with_a_chart(tmp_path, fake_run, monkeypatch,
                                                       capsys):
    import importlib

    from orbitland_viz import video

    real = importlib.import_module
    asked = []

    def without_matplotlib(name, *args):
        asked.append(name)
        if name == "matplotlib":
            raise ModuleNotFoundError("No module named 'matplotlib'", name="matplotlib")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", without_matplotlib)
    monkeypatch.setattr(video, "render", _Recorder(types.SimpleNamespace(frames=1,
                                                                         seconds=0.0)))
    out = str(tmp_path / "v.gif")
    assert cli.main(["video", *SRC, "--out", out, "--chart", "y1"]) == 2
    assert _lines(capsys)[1] == ["orbitland: video needs the 'figures' extra (matplotlib is "
                                 "not installed): pip install 'orbitland_viz[figures]'"]
    assert fake_run == []
    assert cli.main(["video", *SRC, "--out", out]) == 0
    assert "matplotlib" not in asked[asked.index("trimesh", asked.index("matplotlib")):]


def test_the_progress_bar_starts_and_ends_where_it_is_first_called(monkeypatch):
    log = _TTY(tty=False)
    monkeypatch.setattr(sys, "stderr", log)
    bar = cli._ProgressBar(450)
    bar._time = lambda: bar.t0
    bar(45, 450)                                  # first told at the first tenth
    assert log.text == "[###" + "-" * 27 + "] 45/450 frames, 0.0 s\n"
    one = cli._ProgressBar(1)
    one._time = lambda: one.t0
    log.text = ""
    one(1, 1)
    assert log.text == "[" + "#" * 30 + "] 1/1 frames, 0.0 s\n"


def test_a_reader_gone_without_a_usable_stdout_still_ends_quietly(monkeypatch):
    import io

    def closed():
        raise ValueError("I/O operation on closed file")

    def unsupported():
        raise io.UnsupportedOperation("fileno")

    def bad_fd():
        return 10_000                             # not open: dup2 raises OSError

    for fileno in (closed, unsupported, bad_fd):
        monkeypatch.setattr(sys, "stdout", types.SimpleNamespace(fileno=fileno))
        assert cli._reader_gone() == 0
    import os

    monkeypatch.setattr(os, "open", _raises(OSError(24, "Too many open files")))
    assert cli._reader_gone() == 0
