"""Issue 7 in the dashboard: the landing strategy in Options, the touchdown panel's
comparison of the two strategies, and the Basin tab's map (headless, in-process server)."""

from __future__ import annotations

import dataclasses
import itertools
import json
import time

import dashboard_helpers as h
import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import basin
from orbitland_viz.dashboard.basin_panel import heat_scores, map_key

WAIT = 120.0


@pytest.fixture
def dash(app):
    app.basin.cancel()
    assert app.basin.wait(WAIT)
    app.basin.auto.value = False
    app.basin.axes.value = "x, ẋ"
    app.basin.grid.value = "7 × 7"
    app.basin.x_span.value = 1.0
    app.basin.xdot_span.value = 1.0
    app.load_preset("paper-case1")
    assert app.wait_idle(WAIT)
    return app


def _figure(app) -> dict:
    return json.loads(h.plotly_json(app.server, app.basin.plot))


def _heatmap(fig: dict) -> dict:
    return next(t for t in fig["data"] if t["type"] == "heatmap")


def _marker(fig: dict) -> tuple[float, float]:
    m = next(t for t in fig["data"] if t["type"] == "scatter")
    return float(h.plotly_array(m["x"])[0]), float(h.plotly_array(m["y"])[0])


# --- the strategy in Options and the touchdown panel ----------------------------------

def test_strategy_dropdown_runs_phase_locked_and_the_touchdown_panel_compares(dash):
    paper = dash.current_run
    assert paper.scenario.control.landing == "paper"
    assert dash.set_value("control.landing", "phase-locked")
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario.control.landing == "phase-locked"
    assert h.gui_prop(dash.server, dash.controls.handles["control.landing"],
                      "value") == "phase-locked"
    # The run on screen is the core's run of that scenario, number for number.
    ref = ov.run(run.scenario)
    np.testing.assert_array_equal(run.state, ref.state)
    assert run.lock_time == ref.lock_time is not None
    assert ref.lock_time > 0
    text = h.markdown(dash.server, dash.touchdown.text)
    assert "Strategy: phase-locked" in text
    # when the lock was reached and how long the landing took (the paper's start locks
    # before the ramp reaches the hold altitude, so it lands on the paper's plan)
    assert f"locked at t = {ref.lock_time:.2f} s" in text
    assert "the paper's plan" in text and "waited at the hold altitude" not in text
    assert f"The landing took {ref.metrics.touchdown.time:.2f} s" in text
    # Both columns, each with its own run's touchdown numbers, and the difference now − then.
    assert "| metric | paper (its last run) | phase-locked (now) | B − A |" in text
    assert f"*paper (its last run):* {paper.metrics.verdict}" in text
    td_pl, td_p = ref.metrics.touchdown, paper.metrics.touchdown
    row = next(line for line in text.splitlines() if line.startswith("| touchdown time |"))
    assert row == (f"| touchdown time | {_shown(td_p.time, 2)} s | {_shown(td_pl.time, 2)} s | "
                   f"{_shown(td_pl.time - td_p.time, 2, sign=True)} s |")
    row = next(line for line in text.splitlines() if line.startswith("| phase error |"))
    assert row == (f"| phase error | {_shown(td_p.phase_error_deg, 1)}° | "
                   f"{_shown(td_pl.phase_error_deg, 1)}° | "
                   f"{_shown(td_pl.phase_error_deg - td_p.phase_error_deg, 1, sign=True)}° |")


def _shown(v: float, decimals: int, sign: bool = False) -> str:
    """A number as the comparison table prints it: fixed decimals, never "-0.0"."""
    text = f"{v:.{decimals}f}"
    if float(text) == 0:
        text = text.lstrip("-")
    return "+" + text if sign and not text.startswith("-") else text


def test_comparison_is_dropped_once_anything_else_differs(dash):
    assert dash.set_value("control.landing", "phase-locked")
    assert dash.wait_idle(WAIT)
    assert "(its last run)" in h.markdown(dash.server, dash.touchdown.text)
    assert dash.set_value("initial_state.x", 0.2)
    assert dash.wait_idle(WAIT)
    text = h.markdown(dash.server, dash.touchdown.text)
    assert "(its last run)" not in text and "Strategy: phase-locked" in text


def test_paper_strategy_says_it_follows_the_time_plan(dash):
    text = h.markdown(dash.server, dash.touchdown.text)
    s = dash.scenario.task
    assert f"from t = {s.ramp_start:g} s to {s.ramp_end:g} s" in text


def test_the_phase_lock_parameters_have_controls_and_are_validated(dash):
    assert dash.set_value("control.lock_gain", 1.5)
    assert dash.wait_idle(WAIT)
    assert dash.current_run.scenario.control.lock_gain == 1.5
    assert not dash.set_value("control.lock_max_modulation", 0.9)
    assert "control.lock_max_modulation" in dash.last_error and "0.9" in dash.last_error
    assert dash.scenario.control.lock_max_modulation == 0.2
    assert "control.lock_hold_height" in dash.controls.handles
    assert dash.set_value("control.lock_hold_height", 0.5)
    assert dash.wait_idle(WAIT)
    assert dash.current_run.scenario.control.lock_hold_height == 0.5
    assert not dash.set_value("control.lock_hold_height", 0.01)     # below 0.05 m
    assert "control.lock_hold_height" in dash.last_error and "0.01" in dash.last_error
    assert dash.scenario.control.lock_hold_height == 0.5


# --- the Basin tab -------------------------------------------------------------------

def test_basin_map_is_the_sweep_of_the_current_setting_with_the_start_marked(dash):
    dash.set_value("control.landing", "phase-locked")
    assert dash.wait_idle(WAIT)
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    res = dash.basin.result
    assert res is not None and res.complete and res.status.shape == (7, 7)
    assert res.scenario == dash.scenario and res.strategy == "phase-locked"
    # The same map as the serial sweep in this process (one thread, no pool).
    serial = basin.sweep(dash.scenario, grid=7, workers=1, stop_at_touchdown=True)
    np.testing.assert_array_equal(res.status, serial.status)
    np.testing.assert_allclose(res.offset, serial.offset, rtol=0, atol=1e-12, equal_nan=True)
    # ...and individual runs agree with two of its cells (the corner and the centre).
    for i, j in ((0, 0), (3, 3)):
        s = dash.scenario.replace(initial_state=dataclasses.replace(
            dash.scenario.initial_state, x=float(res.x0[i]), xdot=float(res.xdot0[j])))
        td = ov.run(s).metrics.touchdown
        landed = td is not None and td.landed and ov.run(s).ok
        assert (res.status[i, j] == basin.LANDED) == landed
    # What the browser gets: the heat map of exactly these cells, the marker at the start.
    fig = _figure(dash)
    hm = _heatmap(fig)
    np.testing.assert_allclose(h.plotly_array(hm["z"]), heat_scores(res))
    np.testing.assert_allclose(h.plotly_array(hm["x"]), res.x0)
    np.testing.assert_allclose(h.plotly_array(hm["y"]), res.xdot0)
    s0 = dash.scenario.initial_state
    assert _marker(fig) == pytest.approx((s0.x, s0.xdot))
    assert h.gui_prop(dash.server, dash.basin.progress, "value") == pytest.approx(100.0)
    assert h.gui_prop(dash.server, dash.basin.progress, "visible") is False
    c = res.counts()
    assert f"landed **{c['landed']}**" in h.markdown(dash.server, dash.basin.summary)
    assert h.markdown(dash.server, dash.basin.state) == "Map of the current setting."


def _scale_colour(scale: list, z: float, zmax: float) -> str:
    """The colour a piecewise-constant Plotly scale gives z (the band's upper stop)."""
    u = z / zmax
    return next(c for (lo, _), (hi, c) in itertools.pairwise(scale) if lo <= u <= hi)


def test_legend_tells_off_the_plate_from_never_descended():
    """Every outcome has its own band, colour and legend entry (the figure as sent)."""
    from orbitland_viz.dashboard.basin_panel import _ZMAX, COLORSCALE, basin_figure

    s = ov.presets.get("paper-case1")
    codes = np.array([[basin.LANDED, basin.MISSED], [basin.NO_TOUCHDOWN, basin.DIVERGED]],
                     dtype=np.int8)
    nan = np.full((2, 2), np.nan)
    res = basin.BasinResult(s, np.array([-1.0, 1.0]), np.array([-1.0, 1.0]), codes,
                            np.where(codes == basin.LANDED, 0.0, nan), nan, nan, nan,
                            np.zeros((2, 2), np.int8), np.zeros((2, 2), bool), 0.0, True)
    fig = json.loads(basin_figure(res, (0.0, 0.0)).to_json())
    z = h.plotly_array(_heatmap(fig)["z"])
    for code in (basin.MISSED, basin.NO_TOUCHDOWN, basin.DIVERGED):
        i, j = np.argwhere(codes == code)[0]
        r, g, b = basin.COLOURS[code]
        assert _scale_colour(COLORSCALE, z[j, i], _ZMAX) == f"rgb({r},{g},{b})"
    legend = {t["name"]: t["marker"]["color"] for t in fig["data"]
              if t["type"] == "scatter" and t.get("showlegend", True)}
    assert legend[basin.LEGEND[basin.MISSED]] == "rgb(230,140,30)"
    assert legend[basin.LEGEND[basin.NO_TOUCHDOWN]] == "rgb(90,150,220)"
    assert basin.LEGEND[basin.MISSED] == "touched down off the plate, or hard"
    assert basin.LEGEND[basin.NO_TOUCHDOWN] == "never descended within the task"
    assert basin.LEGEND[basin.NOT_RUN] not in legend           # complete map
    assert fig["layout"]["showlegend"] is True


def test_a_task_too_short_to_descend_is_marked_never_descended(dash):
    dash.set_value("control.landing", "phase-locked")
    dash.set_value("task.duration", 40.0)          # the ramp ends at 45 s: no touchdown
    assert dash.wait_idle(WAIT)
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    res = dash.basin.result
    assert np.all(res.status == basin.NO_TOUCHDOWN)
    fig = _figure(dash)
    np.testing.assert_array_equal(h.plotly_array(_heatmap(fig)["z"]),
                                  heat_scores(res))
    hover = _heatmap(fig)["text"]
    assert all("never descended within the task" in cell for row in hover for cell in row)
    assert "never descended 49" in h.markdown(dash.server, dash.basin.summary)
    assert "time to land: median never" in h.markdown(dash.server, dash.basin.summary)


def test_marker_follows_the_initial_state_and_other_changes_mark_the_map_stale(dash):
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    computed = dash.basin.result
    assert dash.set_value("initial_state.x", 0.25)
    assert dash.wait_idle(WAIT)
    assert _marker(_figure(dash)) == pytest.approx((0.25, dash.scenario.initial_state.xdot))
    assert dash.basin.result is computed          # moving the start needs no new map
    assert h.markdown(dash.server, dash.basin.state) == "Map of the current setting."
    assert dash.set_value("platform.period", 4.5)
    assert dash.wait_idle(WAIT)
    state = h.markdown(dash.server, dash.basin.state)
    assert "Out of date" in state and "platform.period" in state
    assert dash.basin.result is computed


def test_auto_recompute_follows_a_change(dash):
    dash.basin.auto.value = True
    assert dash.set_value("platform.period", 4.5)
    assert dash.wait_idle(WAIT) and dash.basin.wait(WAIT)
    res = dash.basin.result
    assert res is not None and res.scenario.platform.period == 4.5
    assert map_key(res.scenario) == map_key(dash.scenario)


def test_cancel_keeps_what_is_done_and_the_server_goes_on(dash, monkeypatch):
    """A cancel stops the chunks not yet started: at most one per worker thread (the one
    it picked up before the sweep saw the cancel) starts after it. Counted, not timed:
    a chunk counts when it starts after the sweep's own cancel flag is set (a flag of the
    test's own, set before ``cancel()``, also counted the chunks started while the test's
    thread waited to call it)."""
    import inspect

    from orbitland_viz.dashboard.basin_panel import BasinPanel

    started_after: list[int] = []
    real_chunk = basin._run_chunk

    def counting_chunk(spec, starts):
        job = dash.basin._job
        if job is not None and job.cancel.is_set():
            started_after.append(len(starts))
        return real_chunk(spec, starts)

    monkeypatch.setattr(basin, "_run_chunk", counting_chunk)
    dash.basin.grid.value = "21 × 21"
    dash.basin.fast.value = False
    try:
        dash.basin.compute()
        deadline = time.monotonic() + WAIT
        while (h.gui_prop(dash.server, dash.basin.progress, "value") <= 0
               and time.monotonic() < deadline):
            time.sleep(0.05)
        dash.basin.cancel()
        assert dash.basin.wait(WAIT)
    finally:
        dash.basin.fast.value = True
    # The panel's pool runs its queue in order: once this no-op has run, every chunk that
    # was still queued has either run or been cancelled.
    dash.basin._executor.submit(lambda: None).result(timeout=WAIT)
    workers = inspect.signature(BasinPanel).parameters["workers"].default
    assert len(started_after) <= workers, started_after
    res = dash.basin.result
    assert res is not None and not res.complete
    assert 0 < np.sum(res.status != basin.NOT_RUN) < 441
    assert "cancelled" in h.markdown(dash.server, dash.basin.summary)
    assert dash.set_value("initial_state.x", 0.3) and dash.wait_idle(WAIT)
    assert dash.current_run.scenario.initial_state.x == 0.3


@pytest.mark.parametrize(("box", "value", "allowed"), [
    ("x_span", -1.0, "(0, 100] m"), ("x_span", 0.0, "(0, 100] m"),
    ("x_span", 500.0, "(0, 100] m"), ("xdot_span", 60.0, "(0, 50] m/s"),
])
def test_a_bad_range_is_refused_at_the_box_and_the_last_map_stays(dash, box, value, allowed):
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    good = dash.basin.result
    handle = getattr(dash.basin, box)
    handle.value = 0.5                       # a valid edit is kept...
    handle.value = value                     # ...an invalid one is put back to it
    assert h.gui_prop(dash.server, handle, "value") == 0.5
    state = h.markdown(dash.server, dash.basin.state)
    name = "x_range" if box == "x_span" else "xdot_range"
    assert f"basin.{name} = {value!r}" in state and allowed in state and "0.5" in state
    assert dash.basin.result is good
    np.testing.assert_allclose(h.plotly_array(_heatmap(_figure(dash))["z"]),
                               heat_scores(good))
    dash.basin.compute()                     # and the next map uses the kept range
    assert dash.basin.wait(WAIT)
    axis = dash.basin.result.x0 if box == "x_span" else dash.basin.result.xdot0
    assert axis[0] == pytest.approx(-0.5) and axis[-1] == pytest.approx(0.5)


def test_a_design_without_controller_is_reported_in_the_basin_tab(dash, monkeypatch):
    def no_controller(*_a, **_k):
        raise ov.pipeline.DesignError("injected: no stabilizing periodic solution",
                                      "gains.theta")

    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    good = dash.basin.result
    monkeypatch.setattr(basin, "sweep", no_controller)
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    state = h.markdown(dash.server, dash.basin.state)
    assert "injected: no stabilizing periodic solution" in state and "gains.theta" in state
    assert dash.basin.result is good


class _Client:
    """Stands in for a viser client: records what the page would be sent to save."""

    def __init__(self) -> None:
        self.files: dict[str, bytes] = {}

    def send_file_download(self, name, content, save_immediately=False):
        assert save_immediately
        self.files[name] = bytes(content)


def test_the_map_downloads_as_npz_and_png_with_the_current_start_ringed(dash, tmp_path):
    from orbitland_viz.dashboard.basin_panel import NPZ_NAME, PNG_NAME

    dash.basin.result = None
    client = _Client()
    assert dash.basin.download_npz(client) is None and client.files == {}
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    res = dash.basin.result
    assert h.gui_prop(dash.server, dash.basin.npz_button, "disabled") is False
    dash.basin.download_npz(client)
    (tmp_path / NPZ_NAME).write_bytes(client.files[NPZ_NAME])
    back = basin.BasinResult.load_npz(tmp_path / NPZ_NAME)
    np.testing.assert_array_equal(back.status, res.status)
    np.testing.assert_array_equal(back.offset, res.offset)
    assert back.scenario == res.scenario
    # The PNG rings the start the controls show now, not the one the map was made with.
    assert dash.set_value("initial_state.x", -0.5) and dash.wait_idle(WAIT)
    dash.basin.download_png(client)
    (tmp_path / PNG_NAME).write_bytes(client.files[PNG_NAME])
    img = basin.read_png(tmp_path / PNG_NAME)
    moved = dataclasses.replace(res, scenario=res.scenario.with_values("initial_state.x", -0.5))
    np.testing.assert_array_equal(img, moved.image())
    assert not np.array_equal(img, res.image())


def test_a_burst_of_changes_with_auto_recompute_ends_on_the_last_setting(dash):
    import threading

    before = threading.active_count()
    dash.basin.auto.value = True
    dash.basin.compute()                     # a map to be out of date
    periods = [4.0 + 0.1 * k for k in range(10)]
    for period in periods:
        assert dash.set_value("platform.period", period)
    assert dash.wait_idle(WAIT) and dash.basin.wait(WAIT)
    res = dash.basin.result
    assert res is not None and res.complete
    assert res.scenario.platform.period == pytest.approx(periods[-1])
    assert h.markdown(dash.server, dash.basin.state) == "Map of the current setting."
    # The cancelled sweeps' threads are gone (bounded wait: each stops within ~0.2 s
    # after its running chunk).
    deadline = time.monotonic() + 30
    while threading.active_count() > before + 1 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert threading.active_count() <= before + 1


def test_turning_auto_on_brings_an_out_of_date_map_up_to_date(dash):
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    assert dash.set_value("platform.amplitude", 0.4) and dash.wait_idle(WAIT)
    assert "Out of date" in h.markdown(dash.server, dash.basin.state)
    dash.basin.auto.value = True             # as a click on the checkbox does
    assert dash.basin.wait(WAIT)
    assert dash.basin.result.scenario.platform.amplitude == 0.4
    assert h.markdown(dash.server, dash.basin.state) == "Map of the current setting."


def test_the_axes_dropdown_maps_the_lateral_plane(dash):
    """Issue 12 §4: the Basin tab maps (y, ẏ) too; the map is basin.sweep over those axes,
    the boxes, the axis titles, the hover text and the cross follow the axes, and a map
    over other axes is out of date."""
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    over_x = dash.basin.result
    assert over_x.axes == ("x", "xdot")
    assert dash.set_value("control.lateral", "stabilized")
    assert dash.set_value("initial_state.y", 0.2)
    assert dash.set_value("initial_state.ydot", -0.1)
    assert dash.wait_idle(WAIT)
    dash.basin.axes.value = "y, ẏ"
    assert h.gui_prop(dash.server, dash.basin.x_span, "label") == "y(0) range ± (m)"
    assert h.gui_prop(dash.server, dash.basin.xdot_span, "label") == "ẏ(0) range ± (m/s)"
    state = h.markdown(dash.server, dash.basin.state)
    assert "Out of date" in state and "(x(0), ẋ(0))" in state
    assert _marker(_figure(dash)) == pytest.approx((0.2, -0.1))   # the cross on (y, ẏ)
    dash.basin.compute()
    assert dash.basin.wait(WAIT)
    res = dash.basin.result
    assert res.axes == ("y", "ydot") and res.status.shape == (7, 7)
    serial = basin.sweep(dash.scenario, grid=7, workers=1, stop_at_touchdown=True,
                         axes=("y", "ydot"))
    np.testing.assert_array_equal(res.status, serial.status)
    np.testing.assert_allclose(res.offset, serial.offset, rtol=0, atol=1e-12, equal_nan=True)
    # the swept starts really are lateral: y(0) and ẏ(0) of a corner cell
    s = dash.scenario.replace(initial_state=dataclasses.replace(
        dash.scenario.initial_state, y=float(res.x0[0]), ydot=float(res.xdot0[-1])))
    td = ov.run(s).metrics.touchdown
    assert (res.status[0, -1] == basin.LANDED) == (td is not None and td.landed)
    fig = _figure(dash)
    assert fig["layout"]["xaxis"]["title"]["text"] == "y(0) [m]"
    assert fig["layout"]["yaxis"]["title"]["text"] == "ẏ(0) [m/s]"
    assert _heatmap(fig)["text"][0][0].startswith("y(0) = -1.000 m, ẏ(0) = -1.000 m/s")
    assert _marker(fig) == pytest.approx((0.2, -0.1))
    assert "over (y(0), ẏ(0))" in h.markdown(dash.server, dash.basin.summary)
    assert h.markdown(dash.server, dash.basin.state) == "Map of the current setting."
    # moving y(0) moves the cross of a (y, ẏ) map; x(0), which it does not sweep, makes
    # it out of date
    assert dash.set_value("initial_state.y", -0.4) and dash.wait_idle(WAIT)
    assert _marker(_figure(dash)) == pytest.approx((-0.4, -0.1))
    assert h.markdown(dash.server, dash.basin.state) == "Map of the current setting."
    assert dash.set_value("initial_state.x", 0.3) and dash.wait_idle(WAIT)
    state = h.markdown(dash.server, dash.basin.state)
    assert "Out of date" in state and "initial_state.x" in state
    # a range box is checked against its axis: 60 m/s is no range for ẏ(0)
    dash.basin.xdot_span.value = 60.0
    assert "(0, 50] m/s" in h.markdown(dash.server, dash.basin.state)
