"""The `orbitland` command: outputs, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import presets
from orbitland_viz.cli import main


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "orbitland_viz.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_presets_lists_both_cases(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert "paper-case1" in out and "paper-case2" in out


def test_simulate_preset_to_npz_with_summary(tmp_path, run1):
    out, summ = tmp_path / "run.npz", tmp_path / "s.json"
    assert main(["simulate", "--preset", "paper-case1", "--out", str(out),
                 "--summary", str(summ)]) == 0
    with np.load(out, allow_pickle=False) as z:
        assert {"t", "state", "zeta", "inputs", "platform_x", "z_ref", "prde_t",
                "prde_R"} <= set(z.files)
        np.testing.assert_array_equal(z["state"], run1.state)
    s = json.loads(summ.read_text())
    assert s["status"] == "ok" and s["metrics"]["touchdown"]["landed"]
    assert s["timings"]["simulate_s"] > 0


def test_simulate_config_to_csv(tmp_path):
    cfg = tmp_path / "c.json"
    sc = presets.get("paper-case1").with_values("task.duration", 3.0)
    cfg.write_text(sc.to_json())
    out = tmp_path / "run.csv"
    assert main(["simulate", "--config", str(cfg), "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    body = [ln for ln in lines if not ln.startswith("#")]
    assert body[0].startswith("t,x,y,z,phi,theta,psi")
    assert len(body) == 1 + 3001
    assert lines[0].startswith("# ")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["simulate", "--preset", "nope", "--out", "x.npz"], "preset"),
        (["simulate", "--config", "missing.json", "--out", "x.npz"], "not found"),
        (["simulate", "--preset", "paper-case1", "--out", "x.txt"], ".npz or .csv"),
        (["simulate", "--preset", "paper-case1"], "--out"),
        (["simulate", "--preset", "paper-case1", "--out", "x.npz", "--bogus"], "unrecognized"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    r = _cli(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert needle in lines[0]
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        ('{"platform": {"period": -1}}', "platform.period"),
        ('{"gains": {"theta": [1, 2, 3]}}', "gains.theta"),
        ('{"platform": {"period": "five"}}', "platform.period"),
        ('{"sneaky": 1}', "sneaky"),
        ("[1, 2]", "scenario"),
        ("{not json", "not valid JSON"),
    ],
)
def test_bad_config_names_the_field(tmp_path, doc, field):
    cfg = tmp_path / "bad.json"
    cfg.write_text(doc)
    r = _cli("simulate", "--config", str(cfg), "--out", str(tmp_path / "r.npz"))
    assert r.returncode == 2
    assert field in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.npz").exists()


def test_simulate_strategy_flag_switches_the_landing(tmp_path):
    out, summ = tmp_path / "r.npz", tmp_path / "s.json"
    assert main(["simulate", "--preset", "paper-case1", "--strategy", "phase-locked",
                 "--out", str(out), "--summary", str(summ)]) == 0
    s = json.loads(summ.read_text())
    assert s["scenario"]["control"]["landing"] == "phase-locked"
    assert abs(s["metrics"]["touchdown"]["offset_x"]) < 0.01


# --- bad flags are refused before any computation -----------------------------------------

UNWRITABLE = "/proc/self/orbitland-summary.json"   # procfs takes no new files, even from root


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["simulate", "--out", "{tmp}/run.npz", "--summary", "{tmp}/missing/s.json"],
         "does not exist"),
        (["simulate", "--out", "{tmp}/run.npz", "--summary", "{tmp}"], "is a folder"),
        (["simulate", "--out", "{tmp}/run.npz", "--summary", "{tmp}/run.npz"], "same file"),
        (["simulate", "--out", "{tmp}/run.npz", "--summary", UNWRITABLE], "cannot be written"),
        (["simulate", "--out", "{tmp}/run.txt"], ".npz or .csv"),
        (["simulate", "--out", "{tmp}/no/run.npz"], "does not exist"),
        (["simulate", "--out", "{tmp}/run.npz", "--strategy", "hover"], "invalid choice"),
        (["export-html", "--out", "{tmp}/r.html", "--fps", "0"], "--fps"),
        (["export-html", "--out", "{tmp}/r.html", "--speed", "nan"], "--speed"),
        (["export-html", "--out", "{tmp}/r.txt"], ".html"),
        (["basin", "--out", "{tmp}/b.npz", "--png", "{tmp}/no/b.png"], "does not exist"),
        (["basin", "--out", "{tmp}/b.npz", "--grid", "x"], "invalid int"),
        (["basin", "--out", "{tmp}/b.npz", "--png", "{tmp}/b.jpg"], ".png"),
        (["basin", "--out", "{tmp}/b.csv"], ".npz"),
        (["figures", "--out", "{tmp}/missing/figs"], "does not exist"),
    ],
)
def test_bad_flags_are_refused_before_any_computation(tmp_path, capsys, no_computation, args,
                                                      needle):
    if args[-1] == UNWRITABLE and not Path("/proc/self").is_dir():
        pytest.skip("needs Linux procfs for a path that nobody can create")
    argv = [args[0], "--preset", "paper-case1",
            *(a.replace("{tmp}", str(tmp_path)) for a in args[1:])]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err
    assert no_computation == []
    assert list(tmp_path.iterdir()) == []            # nothing written, nothing left behind


def test_the_writability_probe_leaves_an_existing_file_as_it_was(tmp_path, capsys,
                                                                   no_computation):
    """An existing --summary is opened for update, not truncated, when the flags are checked."""
    summary = tmp_path / "s.json"
    summary.write_text("keep me")
    argv = ["simulate", "--preset", "paper-case1", "--out", str(tmp_path / "x.txt"),
            "--summary", str(summary)]
    assert main(argv) == 2                                     # refused: the .txt suffix
    assert summary.read_text() == "keep me"
    assert no_computation == []


def test_the_counting_fixture_sees_a_computation(tmp_path, capsys, no_computation):
    """The fixture above is not vacuous: a good command line does reach pipeline.run."""
    with pytest.raises(AssertionError, match=r"pipeline\.run ran"):
        main(["simulate", "--preset", "paper-case1", "--out", str(tmp_path / "r.npz")])
    assert no_computation == ["orbitland_viz.pipeline.run"]


# --- exit code 3: a run that ends with a failure status -----------------------------------

def test_a_failed_run_writes_its_trajectory_and_exits_3(tmp_path, capsys):
    """README: a simulation ending with a failure status still writes its trajectory and
    exits with code 3. A start tilted 70° and spinning at 30 rad/s flips (past 80°)."""
    cfg = tmp_path / "flip.json"
    sc = presets.get("paper-case1").replace(
        initial_state=ov.InitialState(phi=math.radians(70), phidot=30.0),
        task=ov.Task(duration=2.0))
    cfg.write_text(sc.to_json())
    out, summ = tmp_path / "r.npz", tmp_path / "s.json"
    assert main(["simulate", "--config", str(cfg), "--out", str(out),
                 "--summary", str(summ)]) == 3
    assert capsys.readouterr().out.startswith("flipped: no landing: ")
    s = json.loads(summ.read_text())
    assert s["status"] == "flipped" and "past 80°" in s["reason"]
    with np.load(out, allow_pickle=False) as z:
        assert z["t"][-1] < 2.0 and np.all(np.isfinite(z["state"]))
        assert abs(z["state"][-1, 3]) > math.radians(80)


def test_phase_locked_note_follows_the_recommended_duration(tmp_path, capsys):
    """The paper's 60 s task is enough for phase-locked (no note); 40 s is not, and the note
    says the recommended 50 s (landing.recommended_duration)."""
    cfg = tmp_path / "short.json"
    cfg.write_text(json.dumps({"control": {"landing": "phase-locked"},
                               "task": {"duration": 40.0}}))
    out = tmp_path / "r.npz"
    assert main(["simulate", "--config", str(cfg), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "note: task.duration = 40 s; phase-locked needs about 50 s" in text
    assert "waits 0.25 m above the plate" in text
    assert main(["simulate", "--preset", "paper-case1", "--strategy", "phase-locked",
                 "--out", str(out)]) == 0
    assert "note:" not in capsys.readouterr().out
    assert main(["basin", "--config", str(cfg), "--grid", "2", "--workers", "1",
                 "--stop-at-touchdown", "--out", str(tmp_path / "b.npz")]) == 0
    text = capsys.readouterr().out
    assert "needs about 50 s" in text and "(--duration 50)" in text
    assert "no touchdown 4" in text                   # the ramp ends at 45 s
