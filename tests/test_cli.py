"""The `orbitland` command: outputs, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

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
