"""The paper's figures (orbitland_viz.figures): panels, axes, data, files."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.colors import to_hex

from orbitland_viz import figures
from orbitland_viz.cli import main


def _lines(ax):
    return {ln.get_label(): ln for ln in ax.get_lines()}


def _panel_titles(fig):
    return [ax.get_title(loc="left") for ax in fig.axes]


@pytest.fixture(scope="module")
def figs1(run1):
    return figures.paper_figures(run1)


@pytest.fixture(scope="module")
def figs2(run2):
    return figures.paper_figures(run2)


def test_case1_gives_fig2_and_fig3(figs1, run1):
    assert figures.paper_case(run1) == 1
    assert list(figs1) == ["fig2", "fig3"]
    fig2 = figs1["fig2"]
    assert len(fig2.axes) == 4
    assert [t.split(")")[0] for t in _panel_titles(fig2)] == ["(a", "(b", "(c", "(d"]
    a, b, c, d = fig2.axes
    assert "altitude error" in a.get_ylabel() and "[m]" in a.get_ylabel()
    assert "roll error" in b.get_ylabel() and "[rad]" in b.get_ylabel()
    assert "$I$" in c.get_ylabel()
    assert "[m]" in d.get_ylabel() and "lambda^*" in d.get_ylabel()
    for ax in (c, d):
        assert ax.get_xlabel() == "time [s]"


def test_case1_time_histories_plot_the_run(figs1, run1):
    idx = figures.decimation_indices(len(run1.t))
    assert len(idx) == figures.MAX_POINTS and idx[0] == 0 and idx[-1] == len(run1.t) - 1
    a, b, c, d = figs1["fig2"].axes
    t = run1.t[idx]
    for ax, y in ((a, run1.zeta[idx, 1]), (b, run1.zeta[idx, 2]), (c, run1.zeta[idx, 0])):
        (line,) = ax.get_lines()
        np.testing.assert_array_equal(line.get_xdata(), t)
        np.testing.assert_array_equal(line.get_ydata(), y)
    x, lam = d.get_lines()
    np.testing.assert_array_equal(x.get_ydata(), run1.state[idx, 0])
    np.testing.assert_array_equal(lam.get_ydata(), run1.platform_x[idx])
    assert to_hex(x.get_color()) == figures.BLUE and to_hex(lam.get_color()) == figures.RED


def _check_phase_portrait(fig, run):
    (ax,) = fig.axes
    assert ax.get_xlabel() == r"$x$ [m]" and ax.get_ylabel() == r"$\dot{x}$ [m/s]"
    traj, orbit, start = ax.get_lines()
    idx = figures.decimation_indices(len(run.t))
    np.testing.assert_array_equal(traj.get_xdata(), run.state[idx, 0])
    np.testing.assert_array_equal(traj.get_ydata(), run.state[idx, 6])
    assert to_hex(traj.get_color()) == figures.BLUE
    lam, lamd = figures.orbit_curve(run)
    np.testing.assert_array_equal(orbit.get_xdata(), lam)
    np.testing.assert_array_equal(orbit.get_ydata(), lamd)
    assert to_hex(orbit.get_color()) == figures.RED
    # The orbit is (34): an ellipse λ̇²/ω² + λ² = A².
    p = run.scenario.platform
    np.testing.assert_allclose(lam**2 + (lamd / p.omega) ** 2, p.amplitude**2, rtol=1e-12)
    assert start.get_marker() == "x" and to_hex(start.get_color()) == "#000000"
    assert list(start.get_xdata()) == [run.state[0, 0]]
    assert list(start.get_ydata()) == [run.state[0, 6]]


def test_fig3_phase_portrait(figs1, run1):
    _check_phase_portrait(figs1["fig3"], run1)
    assert "Fig. 3" in figs1["fig3"].axes[0].get_title()


def test_case2_gives_fig4_and_fig5(figs2, run2):
    assert figures.paper_case(run2) == 2
    assert list(figs2) == ["fig4", "fig5"]
    a, b, c, d = figs2["fig4"].axes
    idx = figures.decimation_indices(len(run2.t))
    assert "(c) roll error" in c.get_title(loc="left")
    assert "(d) pitch error" in d.get_title(loc="left")
    (y2,) = c.get_lines()
    (y3,) = d.get_lines()
    np.testing.assert_array_equal(y2.get_ydata(), run2.zeta[idx, 2])
    np.testing.assert_array_equal(y3.get_ydata(), run2.zeta[idx, 3])
    (i_line,) = b.get_lines()
    np.testing.assert_array_equal(i_line.get_ydata(), run2.zeta[idx, 0])
    measured, true = a.get_lines()
    np.testing.assert_array_equal(measured.get_ydata(), run2.zeta[idx, 1])
    np.testing.assert_array_equal(true.get_ydata(), run2.state[idx, 2] - run2.z_ref[idx])
    _check_phase_portrait(figs2["fig5"], run2)


def test_case_can_be_forced(run1):
    assert list(figures.paper_figures(run1, case=2, max_points=500)) == ["fig4", "fig5"]
    with pytest.raises(ValueError):
        figures.paper_figures(run1, case=3)


def _png_std(path):
    from matplotlib.image import imread

    img = imread(path)
    return float(np.std(img[..., :3]))


def test_files_are_written_and_not_blank(run1, tmp_path):
    small = figures.paper_figures(run1, max_points=1500)
    paths = figures.save_figures({"fig3": small["fig3"]}, tmp_path)
    assert sorted(p.name for p in paths) == ["fig3.png", "fig3.svg"]
    png = tmp_path / "fig3.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _png_std(png) > 0.05
    svg = (tmp_path / "fig3.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg and "<path" in svg
    with pytest.raises(FileNotFoundError):
        figures.save_figures(small, tmp_path / "missing")
    with pytest.raises(ValueError):
        figures.save_figures(small, tmp_path, formats=("pdf",))


def test_cli_figures(tmp_path, capsys):
    assert main(["figures", "--preset", "paper-case2", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["fig4.png", "fig4.svg", "fig5.png", "fig5.svg"]
    for name in ("fig4.png", "fig5.png"):
        assert _png_std(tmp_path / name) > 0.05, name
    for name in ("fig4.svg", "fig5.svg"):
        text = (tmp_path / name).read_text()
        assert "<svg" in text and text.count("<path") > 20, name
    assert "fig4.png" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["figures", "--preset", "paper-case1"], "--out"),
        (["figures", "--preset", "nope", "--out", "."], "preset"),
        (["figures", "--preset", "paper-case1", "--out", "no/such/dir"], "does not exist"),
        (["figures", "--preset", "paper-case1", "--out", ".", "--case", "7"], "case"),
    ],
)
def test_cli_figures_bad_input_exits_2(args, needle, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
