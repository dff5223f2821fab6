"""Every exit path of ``orbitland``: a refused input exits 2 with one line on every
subcommand and every refusal path, before any computation and writing nothing; a failed
design exits 1; Ctrl-C exits 130; a reader that closes the pipe ends the command quietly.

In-process (``cli.main``) with the computing stages replaced by ones that fail the test
if they are reached (conftest's ``no_computation``), so each case takes milliseconds.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from orbitland_viz import cli

BAD_CONFIGS = {
    "missing": None,                                   # no file there
    "folder": "folder",
    "not-json": "{not json",
    "bad-field": '{"platform": {"period": -1}}',
    "too-big": " " * 70_000,
}

#: One command line per subcommand that takes a scenario, good except for the scenario.
GOOD_REST = {
    "simulate": ["--out", "{tmp}/r.npz"],
    "export-html": ["--out", "{tmp}/r.html"],
    "video": ["--out", "{tmp}/v.gif"],
    "figures": ["--out", "{tmp}/figs"],
    "basin": ["--out", "{tmp}/b.npz"],
    "montecarlo": ["--out", "{tmp}/m.npz", "--spread", "mass_error=0.1"],
    "map": ["--out", "{tmp}/m.npz", "--x", "platform.period=2:4:3",
            "--y", "platform.amplitude=0.2:0.4:3"],
    "snapshot": ["--out", "{tmp}/s.png"],
}


def _argv(args: list[str], tmp: Path) -> list[str]:
    return [a.replace("{tmp}", str(tmp)) for a in args]


def _one_line_refusal(capsys, needle: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert needle in lines[0], err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("command", sorted(GOOD_REST))
@pytest.mark.parametrize("kind", sorted(BAD_CONFIGS))
def test_a_refused_config_exits_2_on_every_subcommand(tmp_path, capsys, no_computation,
                                                      command, kind):
    work = tmp_path / "work"
    work.mkdir()
    config = tmp_path / "c.json"
    if BAD_CONFIGS[kind] == "folder":
        config.mkdir()
    elif BAD_CONFIGS[kind] is not None:
        config.write_text(BAD_CONFIGS[kind])
    argv = [command, "--config", str(config), *_argv(GOOD_REST[command], work)]
    assert cli.main(argv) == cli.EXIT_USAGE
    needle = {"missing": "not found", "folder": "not a regular file",
              "not-json": "not valid JSON", "bad-field": "platform.period",
              "too-big": "at most"}[kind]
    _one_line_refusal(capsys, needle)
    assert no_computation == []
    assert list(work.iterdir()) == []


def test_a_preset_that_does_not_exist_exits_2_on_every_subcommand(tmp_path, capsys,
                                                                  no_computation):
    for command, rest in GOOD_REST.items():
        assert cli.main([command, "--preset", "nope", *_argv(rest, tmp_path)]) == 2, command
        _one_line_refusal(capsys, "preset")
    assert no_computation == [] and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        # video: every setting before the run and the render
        (["video", "--out", "{tmp}/v.avi"], "--out"),
        (["video", "--out", "{tmp}/v.gif", "--fps", "0"], "--fps"),
        (["video", "--out", "{tmp}/v.gif", "--width", "641"], "--width"),
        (["video", "--out", "{tmp}/v.gif", "--speed", "-1"], "--speed"),
        (["video", "--out", "{tmp}/v.gif", "--chart", "bogus"], "--chart"),
        (["video", "--out", "{tmp}/v.gif", "--from", "5", "--to", "2"], "--"),
        (["video", "--out", "{tmp}/v.gif", "--from", "1e6"], "--from"),
        (["video", "--out", "{tmp}/v.gif", "--to", "1e6"], "--to"),
        (["video", "--out", "{tmp}/no/v.gif"], "does not exist"),
        # montecarlo: the outputs, the spread, the counts
        (["montecarlo", "--out", "{tmp}/m.csv", "--spread", "mass_error=0.1"], ".npz"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--png", "{tmp}/m.jpg",
          "--spread", "mass_error=0.1"], ".png"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--worst", "{tmp}/w.txt",
          "--spread", "mass_error=0.1"], ".json"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--worst", "{tmp}/no/w.json",
          "--spread", "mass_error=0.1"], "does not exist"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--spread", "mass=0.1"], "spread.mass"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--spread", "mass_error=-1"],
         "spread.mass_error"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--spread", "mass_error=0.1",
          "--n", "0"], "n"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--spread", "mass_error=0.1",
          "--workers", "0"], "workers"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--spread", "mass_error=0.1",
          "--duration", "-1"], "duration"),
        (["montecarlo", "--out", "{tmp}/m.npz", "--spread", "mass_error=0.1",
          "--n", "ten"], "invalid int"),
        # map: the outputs and the two axes
        (["map", "--out", "{tmp}/m.csv", "--x", "platform.period=2:4:3",
          "--y", "platform.amplitude=0.2:0.4:3"], ".npz"),
        (["map", "--out", "{tmp}/m.npz", "--png", "{tmp}/m.jpg", "--x",
          "platform.period=2:4:3", "--y", "platform.amplitude=0.2:0.4:3"], ".png"),
        (["map", "--out", "{tmp}/m.npz", "--x", "platform.period",
          "--y", "platform.amplitude=0.2:0.4:3"], "FIELD=LO:HI:N"),
        (["map", "--out", "{tmp}/m.npz", "--x", "platform.nope=2:4:3",
          "--y", "platform.amplitude=0.2:0.4:3"], "platform.nope"),
        (["map", "--out", "{tmp}/m.npz", "--x", "platform.period=2:4:3",
          "--y", "platform.period=2:4:3"], "another field"),
        (["map", "--out", "{tmp}/m.npz", "--x", "platform.period=2:4:3",
          "--y", "platform.amplitude=0.2:0.4:3", "--metric", "colour"], "invalid choice"),
        # snapshot: the output, the tab, the window, the time
        (["snapshot", "--out", "{tmp}/s.jpg"], ".png"),
        (["snapshot", "--out", "{tmp}/s.png", "--tab", "Plots"], "--tab"),
        (["snapshot", "--out", "{tmp}/s.png", "--width", "100"], "--width"),
        (["snapshot", "--out", "{tmp}/s.png", "--height", "5000"], "--height"),
        (["snapshot", "--out", "{tmp}/s.png", "--t", "-1"], "--t"),
        (["snapshot", "--out", "{tmp}/s.png", "--t", "nan"], "--t"),
        (["snapshot", "--out", "{tmp}/s.png", "--t", "1e6"], "--t"),
        # simulate, export-html
        (["simulate", "--out", "{tmp}/r.npz", "--summary", "{tmp}/r.npz"], "same file"),
        (["export-html", "--out", "{tmp}/r.html", "--fps", "500"], "--fps"),
        (["export-html", "--out", "{tmp}/r.html", "--speed", "1000"], "--speed"),
        (["figures", "--out", "{tmp}/file.txt", "--case", "3"], "invalid choice"),
    ],
)
def test_each_refusal_exits_2_with_one_line_before_any_computation(
        tmp_path, capsys, no_computation, args, needle):
    argv = [args[0], "--preset", "paper-case1", *_argv(args[1:], tmp_path)]
    assert cli.main(argv) == cli.EXIT_USAGE
    _one_line_refusal(capsys, needle)
    assert no_computation == []
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--axes", "x,q"], "axes"),
        (["--grid", "1"], "grid"),
        (["--workers", "0"], "workers"),
        (["--x-range", "1", "-1"], "range"),
        (["--duration", "-1"], "duration"),
    ],
)
def test_the_basin_sweeps_own_checks_exit_2_before_any_run(tmp_path, capsys, monkeypatch,
                                                           args, needle):
    """basin.sweep checks its arguments itself (the dashboard's panel calls it too); no
    design and no run happen before."""
    from orbitland_viz import pipeline

    def reached(*_args, **_kwargs):
        raise AssertionError("a design or a run before the checks")

    for name in ("run", "design", "simulate"):
        monkeypatch.setattr(pipeline, name, reached)
    argv = ["basin", "--preset", "paper-case1", "--out", str(tmp_path / "b.npz"), *args]
    assert cli.main(argv) == cli.EXIT_USAGE
    _one_line_refusal(capsys, needle)
    assert list(tmp_path.iterdir()) == []


def test_figures_into_a_file_and_a_missing_source_and_two_sources_exit_2(tmp_path, capsys,
                                                                         no_computation):
    (tmp_path / "file.txt").write_text("keep")
    assert cli.main(["figures", "--preset", "paper-case1", "--out",
                     str(tmp_path / "file.txt")]) == 2
    _one_line_refusal(capsys, "is a file")
    assert cli.main(["simulate", "--out", str(tmp_path / "r.npz")]) == 2
    _one_line_refusal(capsys, "--preset")
    assert cli.main(["simulate", "--preset", "paper-case1", "--config", "c.json",
                     "--out", str(tmp_path / "r.npz")]) == 2
    _one_line_refusal(capsys, "not allowed with")
    assert cli.main([]) == 2
    _one_line_refusal(capsys, "command")
    assert (tmp_path / "file.txt").read_text() == "keep"
    assert no_computation == []


def test_bench_and_dashboard_refuse_their_flags(capsys, no_computation):
    assert cli.main(["bench", "--repeats", "0"]) == 2
    _one_line_refusal(capsys, "--repeats")
    assert cli.main(["dashboard", "--port", "70000"]) == 2
    _one_line_refusal(capsys, "--port")
    assert cli.main(["dashboard", "--deadline", "0"]) == 2
    _one_line_refusal(capsys, "--deadline")
    assert no_computation == []


def test_a_design_that_fails_exits_1_on_every_command_that_runs_one(tmp_path, capsys,
                                                                     monkeypatch):
    from orbitland_viz import basin, montecarlo, pipeline

    def fail(*_args, **_kwargs):
        raise pipeline.DesignError("control.tau_scale", 1.0, "the Riccati solution blew up")

    for module, name in ((pipeline, "run"), (basin, "sweep"), (montecarlo, "run")):
        monkeypatch.setattr(module, name, fail)
    for command in ("simulate", "export-html", "video", "figures", "basin", "montecarlo"):
        argv = [command, "--preset", "paper-case1", *_argv(GOOD_REST[command], tmp_path)]
        assert cli.main(argv) == 1, command
        line = _one_line_refusal(capsys, "design failed")
        assert "control.tau_scale" in line, command
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_exits_130_with_one_line(monkeypatch, capsys):
    def interrupted() -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_presets", interrupted)
    try:
        code = cli.main(["presets"])
    except KeyboardInterrupt:   # not caught: it would end the test session instead
        pytest.fail("Ctrl-C came out of cli.main as a KeyboardInterrupt")
    assert code == cli.EXIT_INTERRUPTED == 130
    assert capsys.readouterr().err.strip() == "orbitland: interrupted"


def test_a_closed_pipe_ends_the_command_quietly(tmp_path):
    """``orbitland presets | head``: the reader is gone before the output is written."""
    proc = subprocess.Popen([sys.executable, "-m", "orbitland_viz", "presets"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()              # before the command has imported, let alone printed
    err = proc.stderr.read().decode()
    assert proc.wait(60) == 0, err
    assert err == ""

