"""``orbitland snapshot`` refuses bad input before it starts anything (exit code 2, one
line naming the flag and what is allowed); the picture itself is checked by
tests/test_packaging.py (the docs' golden image from the installed wheel) and
tests/browser/test_testing_page.py."""

from __future__ import annotations

import pytest

from orbitland_viz import cli


@pytest.mark.parametrize(("args", "message"), [
    (["--t", "100"], "--t 100: must be in [0, 60] s (the task's duration)"),
    (["--t", "-1"], "--t -1: must be in [0, 60] s"),
    (["--t", "nan"], "--t nan: must be in [0, 60] s"),
    (["--tab", "Phase"], "--tab Phase: only with --page"),
    (["--width", "50"], "--width 50: must be in [200, 4096] px"),
    (["--height", "99999"], "--height 99999: must be in [200, 4096] px"),
    (["--tab", "Nowhere", "--page"], "invalid choice: 'Nowhere'"),
])
def test_bad_flags_exit_2_naming_the_flag(args, message, tmp_path, capsys):
    out = tmp_path / "frame.png"
    assert cli.main(["snapshot", "--preset", "paper-case1", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not out.exists()


def test_the_output_must_be_a_png_in_an_existing_folder(tmp_path, capsys):
    assert cli.main(["snapshot", "--preset", "paper-case1", "--out",
                     str(tmp_path / "frame.jpg")]) == 2
    assert "the file must end in .png" in capsys.readouterr().err
    assert cli.main(["snapshot", "--preset", "paper-case1", "--out",
                     str(tmp_path / "no" / "frame.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(["snapshot", "--preset", "nope", "--out", str(tmp_path / "f.png")]) == 2
    assert "invalid configuration" in capsys.readouterr().err


def test_no_browser_is_a_clear_refusal(tmp_path, capsys, monkeypatch):
    from orbitland_viz.testing import browser

    monkeypatch.setattr(browser, "chromium_path", lambda: None)
    assert cli.main(["snapshot", "--preset", "paper-case1", "--out",
                     str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err
    assert "snapshot needs headless Chromium: no Chromium found" in err
    assert "apt-get install chromium" in err


def test_a_presets_snapshot_opens_the_dashboard_on_that_preset(tmp_path, monkeypatch):
    """The Setup of a ``--preset`` snapshot shows that preset and its lesson, not the
    default's: the CLI hands the name on, with the preset's scenario."""
    from orbitland_viz import presets
    from orbitland_viz.testing import browser, snapshot

    seen = {}

    def fake(scenario, t, **kw):
        seen.update(kw, scenario=scenario)
        return b"\\x89PNG"

    monkeypatch.setattr(browser, "browser_unavailable", lambda: None)
    monkeypatch.setattr(snapshot, "take_snapshot", fake)
    out = tmp_path / "f.png"
    assert cli.main(["snapshot", "--preset", "heaving-deck", "--out", str(out)]) == 0
    assert seen["preset"] == "heaving-deck"
    assert seen["scenario"] == presets.get("heaving-deck")
