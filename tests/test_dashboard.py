"""Headless tests of the dashboard: the server runs in-process, no browser.

Controls are changed programmatically (assigning ``handle.value`` runs the callbacks
synchronously in viser 1.1.1, exactly as a browser event would), the worker is awaited
with a bounded ``wait_idle``, and the assertions read what the server would send to a
browser, through :mod:`dashboard_helpers`.
"""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import dashboard_helpers as h
import numpy as np
import pytest
import viser.transforms as vtf

import orbitland_viz as ov
import orbitland_viz.compare
import orbitland_viz.scenario
import orbitland_viz.share
from orbitland_viz import pipeline, scene_model
from orbitland_viz.dashboard import app as app_module
from orbitland_viz.dashboard import create_app
from orbitland_viz.dashboard.plots import CHARTS, MAX_POINTS, decimation_indices

WAIT = 60.0  # s; every wait below is bounded by this
NODES = {"/quadrotor", "/platform", "/track", "/ground", "/trail", "/orbit"}
F = np.diag([1.0, -1.0, -1.0])


@pytest.fixture
def dash(app):
    """The shared app, back on paper case 1, unpinned and playing, before each test."""
    h.back_to_case1(app, WAIT)
    app.playback.set_speed(1.0)
    app.playback.set_loop(True)
    app.playback.play()
    return app


def _assert_plots_show(app, run):
    idx = decimation_indices(len(run.t))
    assert len(idx) <= MAX_POINTS
    assert idx[0] == 0 and idx[-1] == len(run.t) - 1
    h.assert_charts_show(app.server, app.plots.handles, run)


# --- start-up --------------------------------------------------------------------------

def test_opens_on_paper_case1_with_all_nodes(dash):
    run = dash.current_run
    assert run is not None and run.status == "ok"
    assert dash.scenario == ov.presets.get("paper-case1")
    assert run.scenario == dash.scenario
    assert h.scene_node_names(dash.server) >= NODES
    assert dash.url == f"http://127.0.0.1:{dash.port}"
    assert dash.port == dash.server.get_port() != 0
    assert "landed" in h.markdown(dash.server, dash.status.result)
    _assert_plots_show(dash, run)


def test_quadrotor_and_platform_meshes_come_from_assets(dash):
    from orbitland_viz.meshes import load_asset

    quad = h.scene_node_message(dash.server, "/quadrotor")
    assert bytes(quad.props.glb_data) == load_asset("quadrotor")
    plat = h.scene_node_message(dash.server, "/platform")
    assert bytes(plat.props.glb_data) == load_asset("platform")


def test_playback_runs_at_start_and_loops(dash):
    t0 = dash.playback.time
    ticks = dash.playback.ticks
    time.sleep(0.5)
    assert dash.playback.playing and dash.playback.loop
    assert dash.playback.ticks > ticks
    assert dash.playback.time != t0


# --- a change reaches the plots and the scene --------------------------------------------

def test_change_updates_plots_and_trail(dash):
    old = dash.current_run
    pipeline.clear_cache()   # the timings must say "re-solved" whatever ran before here
    dash.controls.handles["platform.period"].value = 4.0
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run is not old
    assert run.scenario.platform.period == 4.0
    assert dash.last_error is None
    _assert_plots_show(dash, run)
    trail = h.scene_node_message(dash.server, "/trail").props.points
    assert trail.shape[1:] == (2, 3)
    # The trail starts where the vehicle starts, in the z-up frame (ERRATA 10).
    np.testing.assert_allclose(trail[0, 0], run.state[0, :3] * np.diag(F), atol=1e-6)
    timings = h.markdown(dash.server, dash.status.result)
    for stage in ("design", "re-solved", "simulate", "push"):
        assert stage in timings


def test_phase_portrait_shows_orbit_trajectory_and_start(dash):
    import json

    dash.set_value("initial_state.x", 0.2)
    assert dash.wait_idle(WAIT)
    fig = json.loads(h.plotly_json(dash.server, dash.phase.handle))
    names = [tr["name"] for tr in fig["data"]]
    assert names == ["trajectory (x, ẋ)", "orbit (λ*, λ̇*)", "start"]
    start = fig["data"][2]
    assert h.plotly_array(start["x"])[0] == pytest.approx(0.2)
    run = dash.current_run
    assert h.plotly_array(start["y"])[0] == pytest.approx(run.state[0, 6])
    traj = fig["data"][0]
    assert h.plotly_array(traj["x"])[-1] == pytest.approx(run.state[-1, 0], abs=1e-5)
    assert fig["data"][1]["line"]["color"] == "#d62728"  # red orbit
    assert fig["data"][2]["marker"]["symbol"] == "x"


def test_pose_at_playback_time_equals_state_mapped_to_z_up(dash):
    run = dash.current_run
    dash.playback.pause()
    for t in (0.0, 12.3456, 44.9, 60.0):
        dash.playback.seek(t)
        i = int(np.searchsorted(run.t, t, side="right")) - 1
        assert dash.playback.index == i
        pos, wxyz = h.scene_pose(dash.server, "/quadrotor")
        x, y, z, phi, theta, psi = run.state[i, :6]
        np.testing.assert_allclose(pos, [x, -y, -z], atol=1e-12)
        # R_b = Rz(ψ) Ry(θ) Rx(φ) of (24), shown as F R F (ERRATA 10); q and −q agree.
        R = (vtf.SO3.from_z_radians(psi) @ vtf.SO3.from_y_radians(theta)
             @ vtf.SO3.from_x_radians(phi)).as_matrix()
        expected = vtf.SO3.from_matrix(F @ R @ F).wxyz
        assert min(np.abs(wxyz - expected).max(), np.abs(wxyz + expected).max()) < 1e-9
        ppos, _ = h.scene_pose(dash.server, "/platform")
        p = run.scenario.platform
        lam = p.amplitude * math.sin(2 * math.pi * run.t[i] / p.period + p.phase)
        np.testing.assert_allclose(ppos, [run.platform_x[i], 0.0,
                                          run.scenario.task.landing_altitude], atol=1e-12)
        assert ppos[0] == pytest.approx(lam, abs=1e-12)
        readout = h.markdown(dash.server, dash.playback.readout)
        assert f"t = {run.t[i]:.2f} s" in readout
        assert f"altitude = {-z:.3f} m" in readout
    assert not dash.playback.playing


class _ThreadClock:
    """``time`` for the playback module with a simulated ``monotonic`` for one thread.

    The test's thread reads the simulated clock; every other thread (the playback's own
    tick loop) keeps the real one, so its pacing is not disturbed."""

    def __init__(self, start: float) -> None:
        self.now = start
        self._owner = threading.get_ident()

    def monotonic(self) -> float:
        return self.now if threading.get_ident() == self._owner else time.monotonic()

    def __getattr__(self, name):
        return getattr(time, name)


@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_readout_follows_at_10_hz_while_poses_follow_every_tick(dash, speed):
    """Two simulated seconds of 30 Hz ticks, driven by the test on a simulated clock: the
    playback time advances by the simulated time × speed, every tick whose sample changed
    moves the poses, and the readout is refreshed at most every 1/READOUT_HZ s and at
    least once per 1/READOUT_HZ + one tick period. No wall-clock rate is involved."""
    from orbitland_viz.dashboard import playback as playback_mod

    pb = dash.playback
    calls = {"readout": 0, "pose": 0}
    readout_text, set_pose = playback_mod.readout_text, dash.scene.set_pose

    def counted_readout(run, i):
        calls["readout"] += 1
        return readout_text(run, i)

    def counted_pose(track, i):
        calls["pose"] += 1
        return set_pose(track, i)

    tick = 1.0 / playback_mod.RATE_HZ
    n_ticks = 60
    with pb.held(), pytest.MonkeyPatch.context() as mp:   # the tick thread waits meanwhile
        # In the past, so that no stamp it leaves (last readout, ...) lies in the future.
        clock = _ThreadClock(time.monotonic() - 10.0)
        mp.setattr(playback_mod, "time", clock)
        pb.set_speed(speed)
        pb.seek(1.0)                       # sets the tick reference on the simulated clock
        pb.play()
        t0 = pb.time
        mp.setattr(playback_mod, "readout_text", counted_readout)
        mp.setattr(dash.scene, "set_pose", counted_pose)
        indices = []
        for _ in range(n_ticks):
            clock.now += tick
            pb._advance_locked()
            indices.append(pb.index)
        advanced = pb.time - t0
        mp.undo()
        pb.pause()                         # on the real clock again: shows the exact sample
    assert advanced == pytest.approx(n_ticks * tick * speed, rel=1e-9)
    moved = sum(1 for a, b in zip([-1, *indices], indices, strict=False) if a != b)
    assert moved == n_ticks                # 1 kHz samples: every 33 ms tick is a new one
    assert calls["pose"] == moved
    span = n_ticks * tick
    per = 1.0 / playback_mod.READOUT_HZ
    assert span / (per + tick) - 1 <= calls["readout"] <= span / per + 1, calls
    i = dash.playback.index
    assert f"t = {dash.current_run.t[i]:.2f} s" in h.markdown(dash.server,
                                                             dash.playback.readout)


def test_scrub_slider_assignment_seeks(dash):
    dash.playback.pause()
    dash.playback.scrub.value = 7.5
    run = dash.current_run
    i = int(np.searchsorted(run.t, 7.5, side="right")) - 1
    pos, _ = h.scene_pose(dash.server, "/quadrotor")
    np.testing.assert_allclose(pos, run.state[i, :3] * np.diag(F), atol=1e-12)


# --- the worker --------------------------------------------------------------------------

def test_fifty_rapid_changes_end_showing_the_last(dash):
    done_before = dash.worker.jobs_done
    values = np.linspace(0.30, 0.55, 50)
    handle = dash.controls.handles["initial_state.x"]
    for v in values:
        handle.value = float(v)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario.initial_state.x == pytest.approx(values[-1])
    assert run.state[0, 0] == pytest.approx(values[-1])
    assert dash.worker.shown_generation == dash.worker.generation
    assert dash.worker.jobs_done - done_before < 50  # coalesced, not 50 simulations
    _assert_plots_show(dash, run)


def test_concurrent_changes_from_the_thread_pool_end_consistent(dash):
    """viser runs callbacks on a pool; many at once must leave one consistent state."""
    keys = ["initial_state.x", "initial_state.xdot", "task.plate_size"]
    with ThreadPoolExecutor(8) as pool:
        list(pool.map(lambda k_v: dash.set_value(*k_v),
                      [(keys[i % 3], 0.3 + 0.001 * i) for i in range(60)]))
    dash.set_value("initial_state.x", 0.41)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario == dash.scenario
    assert run.scenario.initial_state.x == 0.41
    _assert_plots_show(dash, run)


def _record_pushes(dash, monkeypatch) -> list[tuple[int, int, float]]:
    """What the worker hands to the views: (generation pushed, newest generation submitted
    at that moment, x(0) of the pushed run), for every call of its ``push``."""
    pushed: list[tuple[int, int, float]] = []
    worker = dash.worker
    real_push = worker._push

    def recording_push(outcome):
        pushed.append((outcome.job.generation, worker.generation,
                       outcome.run.scenario.initial_state.x))
        return real_push(outcome)

    monkeypatch.setattr(worker, "_push", recording_push)
    return pushed


def test_stale_result_is_never_shown_over_a_newer_one(dash, monkeypatch):
    gate = threading.Event()
    real_run = pipeline.run
    started = threading.Event()

    def slow_run(s, **kw):    # pipeline.run's signature (on_trajectory)
        if s.initial_state.x == 0.33:
            started.set()
            gate.wait(WAIT)
        return real_run(s, **kw)

    monkeypatch.setattr(pipeline, "run", slow_run)
    pushed = _record_pushes(dash, monkeypatch)
    dash.set_value("initial_state.x", 0.33)      # the worker blocks on this one
    assert started.wait(WAIT)
    old = dash.worker.generation
    dash.set_value("initial_state.x", 0.44)      # newer, queued behind it
    new = dash.worker.generation
    gate.set()
    assert dash.wait_idle(WAIT)
    assert dash.current_run.scenario.initial_state.x == 0.44
    assert dash.worker.jobs_dropped >= 1
    # The views received the newer result only: the older one never reached them.
    assert pushed == [(new, new, 0.44)], pushed
    assert old < new


def test_no_older_generation_ever_reaches_the_views(dash, monkeypatch):
    """A chain of changes, each made while the previous one is still computing: every
    computation but the last finishes out of date, so the views get the last one only.
    The computations are released by the test, one at a time, so this is deterministic."""
    import queue

    entered: queue.Queue[float] = queue.Queue()
    tokens: queue.Queue[None] = queue.Queue()
    real_run = pipeline.run

    def gated_run(s, **kw):
        entered.put(s.initial_state.x)
        tokens.get(timeout=WAIT)
        return real_run(s, **kw)

    monkeypatch.setattr(pipeline, "run", gated_run)
    pushed = _record_pushes(dash, monkeypatch)
    values = [round(0.30 + 0.01 * i, 2) for i in range(8)]
    dash.set_value("initial_state.x", values[0])
    assert entered.get(timeout=WAIT) == values[0]
    for v in values[1:]:
        dash.set_value("initial_state.x", v)     # newer, while the previous one computes
        tokens.put(None)                         # the previous one finishes, out of date
        assert entered.get(timeout=WAIT) == v    # ... and the worker moves on to v
    last = dash.worker.generation
    tokens.put(None)
    assert dash.wait_idle(WAIT)
    assert pushed == [(last, last, values[-1])], pushed
    assert dash.current_run.scenario.initial_state.x == values[-1]


def test_initial_state_change_does_not_resolve_riccati(dash):
    before = pipeline.solve_count
    dash.controls.handles["initial_state.xdot"].value = 0.2
    dash.controls.handles["task.duration"].value = 50.0
    dash.controls.handles["noise.enabled"].value = True
    assert dash.wait_idle(WAIT)
    assert pipeline.solve_count == before
    assert dash.current_run.timings["design_cached"] is True
    assert dash.current_run.scenario.noise.enabled
    assert "(cached)" in h.markdown(dash.server, dash.status.result)


# --- refusals and failures ----------------------------------------------------------------

def test_invalid_value_is_refused_reverted_and_explained(dash):
    good = dash.current_run
    handle = dash.controls.handles["platform.period"]
    handle.value = 0.6  # the amplitude 0.5 m is too large for T = 0.6 s
    assert dash.wait_idle(WAIT)
    assert handle.value == 5.0
    assert h.gui_prop(dash.server, handle, "value") == 5.0
    assert dash.scenario.platform.period == 5.0
    assert dash.current_run is good
    msg = dash.last_error
    assert msg is not None and "platform.amplitude" in msg and "0.6" in msg
    shown = h.markdown(dash.server, dash.status.message)
    assert "platform.amplitude" in shown
    assert h.gui_prop(dash.server, dash.status.message, "visible") is True
    # The message stays until a later change is accepted and shown.
    time.sleep(0.1)
    assert dash.last_error == msg
    dash.set_value("initial_state.x", 0.4)
    assert dash.wait_idle(WAIT)
    assert dash.last_error is None


@pytest.mark.parametrize("key,value,frag", [
    ("gains.gamma[0]", 0.0, "gains.gamma[0]"),
    ("gains.theta[8]", -1.0, "gains.theta[8]"),
    ("initial_state.z", 1.0, "initial_state.z"),
    ("initial_state.phi", 85.0, "initial_state.phi"),
    ("task.ramp_end", 2.0, "task.ramp_end"),
    ("task.landing_altitude", 0.0, "task.landing_altitude"),
    ("noise.sigma_translational", 5.0, "noise.sigma_translational"),
    ("platform.amplitude", 1e6, "platform.amplitude"),
])
def test_controls_never_hold_a_rejected_value(dash, key, value, frag):
    before = dash.scenario
    assert dash.set_value(key, value) is False
    assert dash.scenario == before
    for k, handle in dash.controls.handles.items():
        from orbitland_viz.dashboard.controls import scenario_value

        assert handle.value == pytest.approx(scenario_value(before, dash.controls.specs[k])), k
    assert frag in dash.last_error


@pytest.mark.parametrize(("theta", "gamma", "why", "shown"), [
    # Θ ≈ 0: nothing to detect, so (21) has no stabilizing periodic solution.
    ([1e-300] * 9, None, "gains: the periodic Riccati equation (21) has no stabilizing "
                         "periodic solution", "Riccati"),
    # Weights this stiff are refused before the solve: no 1 kHz loop can close them.
    ([1e6] * 9, [1e-6] * 4, "gains: these weights close the transverse loop at about",
     "sim.control_rate = 1000 Hz"),
])
def test_design_error_keeps_last_good_result_and_says_why(dash, theta, gamma, why, shown):
    good = dash.current_run
    bad = dash.scenario.with_values("gains.theta", theta)
    if gamma is not None:
        bad = bad.with_values("gains.gamma", gamma)
    dash.set_scenario(bad)
    assert dash.wait_idle(WAIT)
    assert dash.current_run is good
    assert dash.last_error.startswith("No controller for this setting: " + why)
    assert "last good result stays on screen" in dash.last_error
    assert shown in h.markdown(dash.server, dash.status.message)
    _assert_plots_show(dash, good)
    # The next change works.
    dash.load_preset("paper-case1")
    assert dash.wait_idle(WAIT)
    assert dash.current_run is not good and dash.current_run.status == "ok"
    assert dash.last_error is None


def test_monkeypatched_design_error(dash, monkeypatch):
    good = dash.current_run

    def fail(_s, **_kw):
        raise pipeline.DesignError("the periodic Riccati equation (21) has no stabilizing "
                                   "periodic solution for these gains and this orbit: test")

    monkeypatch.setattr(pipeline, "design", fail)
    dash.set_value("platform.period", 4.5)
    assert dash.wait_idle(WAIT)
    assert dash.current_run is good
    assert "no stabilizing periodic solution" in dash.last_error
    monkeypatch.undo()
    dash.set_value("platform.period", 4.4)
    assert dash.wait_idle(WAIT)
    assert dash.current_run.scenario.platform.period == 4.4


def test_exceptions_never_stop_the_worker(dash, monkeypatch, caplog):
    good = dash.current_run

    def boom(_s, **_kw):
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(pipeline, "run", boom)
    dash.set_value("initial_state.x", 0.35)
    assert dash.wait_idle(WAIT)
    assert dash.current_run is good
    assert "RuntimeError" in dash.last_error and "simulated crash" in dash.last_error
    assert any("design/run failed" in r.getMessage() for r in caplog.records)
    monkeypatch.undo()

    # A failing view (push) is caught too.
    monkeypatch.setattr(dash.plots, "show", lambda _r: (_ for _ in ()).throw(ValueError("x")))
    dash.set_value("initial_state.x", 0.36)
    assert dash.wait_idle(WAIT)
    assert "showing the result failed" in dash.last_error
    monkeypatch.undo()

    dash.set_value("initial_state.x", 0.37)
    assert dash.wait_idle(WAIT)
    assert dash.current_run.scenario.initial_state.x == 0.37
    assert dash.last_error is None
    assert dash.worker._thread.is_alive()


def test_flagged_run_is_shown_up_to_the_failure(dash):
    dash.set_value("initial_state.xdot", 3.0)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.status == "flipped" and run.scenario.initial_state.xdot == 3.0
    assert run.t[-1] < 60.0
    text = h.markdown(dash.server, dash.status.result)
    assert "flipped" in text and "rolled past 80°" in text
    assert "flipped" in h.markdown(dash.server, dash.touchdown.text)
    _assert_plots_show(dash, run)
    assert h.gui_prop(dash.server, dash.playback.scrub, "max") == pytest.approx(run.t[-1])


# --- presets, panels ----------------------------------------------------------------------

def test_preset_and_reset(dash):
    dash.controls.preset.value = "paper case 2"
    assert dash.wait_idle(WAIT)
    assert dash.scenario == ov.presets.get("paper-case2")
    assert dash.controls.handles["noise.enabled"].value is True
    assert dash.current_run.scenario.noise.enabled
    dash.set_value("initial_state.x", 0.1)
    dash.set_value("platform.phase", 10.0)
    assert dash.wait_idle(WAIT)
    dash.controls.reset_button.value = True  # a click
    assert dash.wait_idle(WAIT)
    assert dash.scenario == ov.presets.get("paper-case2")
    assert dash.controls.handles["initial_state.x"].value == 0.46
    assert dash.controls.handles["platform.phase"].value == pytest.approx(45.0)


def test_every_preset_loads_and_its_lesson_is_shown_under_the_dropdown(dash):
    """The dropdown offers every preset; choosing one sets its scenario and shows its
    lesson (as the page receives it) under the dropdown; reset keeps both."""
    from orbitland_viz.dashboard.controls import PRESET_LABELS

    assert sorted(PRESET_LABELS.values()) == sorted(ov.presets.names())
    shown = h.gui_prop(dash.server, dash.controls.preset, "options")
    assert tuple(shown) == tuple(PRESET_LABELS)
    try:
        for name in ("rigid-body", "sideways-plate"):
            dash.controls.preset.value = name
            assert dash.wait_idle(WAIT)
            assert dash.scenario == ov.presets.get(name)
            assert ov.presets.describe(name) in h.markdown(dash.server, dash.controls.lesson)
        # the plant of rigid-body is a Setup field (Options → plant)
        dash.controls.preset.value = "rigid-body"
        assert dash.wait_idle(WAIT)
        assert dash.controls.handles["sim.plant"].value == "rigid_body"
        assert dash.current_run.scenario.sim.plant == "rigid_body"
    finally:
        dash.controls.preset.value = "paper case 1"
        assert dash.wait_idle(WAIT)
    assert ov.presets.describe("paper-case1") in h.markdown(dash.server, dash.controls.lesson)
    assert dash.controls.handles["sim.plant"].value == "model28"


def test_nu_and_theta_hint_are_shown(dash):
    dash.set_value("platform.period", 4.0)
    assert dash.wait_idle(WAIT)
    nu = ov.Platform(period=4.0).nu
    assert f"{nu:.4g}" in dash.controls.nu_text.content
    hint = dash.controls.handles["gains.theta[8]"].hint
    assert "ERRATA 1" in hint and "8 values" in hint
    assert dash.controls.handles["gains.theta[8]"].value == 10.0


def test_design_and_touchdown_panels(dash):
    run = dash.current_run
    text = h.markdown(dash.server, dash.design_panel.text)
    assert "residual" in text and "Gramian" in text and "Floquet" in text
    assert f"{run.design.gramian_min_eig:.4g}" in text
    R = h.uplot_data(dash.server, dash.design_panel.riccati)
    assert len(R) == 10
    t = R[0]
    np.testing.assert_allclose(t[[0, -1]], [0.0, run.scenario.platform.period])
    np.testing.assert_allclose(R[1], np.asarray(run.design.riccati(t))[:, 0, 0])
    dash.design_panel.row.value = "v1 (altitude)"
    K = h.uplot_data(dash.server, dash.design_panel.gain)
    np.testing.assert_allclose(K[3], np.asarray(run.design.riccati.gain(t))[:, 0, 2])
    td = h.markdown(dash.server, dash.touchdown.text)
    assert "landed" in td and "offset x" in td and "cm" in td and "phase error" in td
    assert "ERRATA 12" in td


# --- traffic ------------------------------------------------------------------------------

def test_playback_traffic_per_client_stays_small(dash):
    counter = h.ByteCounter(dash.port)
    try:
        assert counter.wait_quiet(timeout=WAIT)  # the replay backlog (plotly.js etc.)
        b0, _ = counter.snapshot()
        k0 = dash.playback.ticks
        assert counter.wait_frames(30, timeout=WAIT)   # the poses do move
        b1, _ = counter.snapshot()
        per_tick = (b1 - b0) / max(dash.playback.ticks - k0, 1)
        # 200 kB/s at the 30 Hz tick rate, as bytes per tick: a slow machine ticks less
        # often but sends no more per tick.
        assert per_tick < 200_000 / 30, per_tick
        dash.playback.pause()
        time.sleep(0.2)
        paused, _ = counter.rate(1.0)
        assert paused < 5_000
    finally:
        counter.close()


def _wire_batches(dash, counter, period: float) -> list[list[tuple[str, str]]]:
    """The websocket batches one change of the period sends, as decoded by ``counter``."""
    start = counter.batch_count()
    assert dash.set_value("platform.period", period)
    assert dash.wait_idle(WAIT)
    time.sleep(0.3)  # the last batches of the push are on their way
    return counter.batches_since(start)


def test_charts_reach_the_browser_in_a_batch_of_their_own(dash):
    """The new charts come before the new scene, in a batch with no scene message.

    The browser applies a GUI-only batch at once but holds one that touches the 3D scene
    for its next rendered frame; playback keeps streaming poses meanwhile, so this is
    checked while playing, on the wire, for every change.
    """
    counter = h.ByteCounter(dash.port, decode=True)
    x_uuid = dash.plots.handles["x"]._impl.uuid
    phase_uuid = dash.phase.handle._impl.uuid
    try:
        counter.announce_camera()
        # The replay of the page's state holds charts and the trail in one batch; under
        # load it can still be arriving after a quiet spell, so wait for its end marker.
        deadline = time.monotonic() + WAIT
        while not any(t == "ReplayDoneMessage" for b in counter.batches_since(0)
                      for t, _ in b):
            assert time.monotonic() < deadline, "no ReplayDoneMessage"
            time.sleep(0.05)
        assert counter.wait_quiet(timeout=WAIT)
        assert dash.playback.playing
        for i in range(8):
            batches = _wire_batches(dash, counter, 4.0 if i % 2 == 0 else 5.0)
            chart = [k for k, b in enumerate(batches) if any(u == x_uuid for _, u in b)]
            trail = [k for k, b in enumerate(batches) if any(n == "/trail" for _, n in b)]
            assert chart and trail, (i, [sorted({t for t, _ in b}) for b in batches])
            assert chart[0] < trail[0], (i, chart, trail)
            kinds = {t for t, _ in batches[chart[0]]}
            assert all(t.startswith("Gui") for t in kinds), (i, kinds)
            # The phase portrait (Plotly, slow to redraw) follows instead of riding along.
            phase = [k for k, b in enumerate(batches) if any(u == phase_uuid for _, u in b)]
            assert phase and phase[0] > chart[0], (i, chart, phase)
    finally:
        counter.close()


def test_a_mesh_that_only_moves_is_moved_not_sent_again(dash):
    """The track's length and centre differ in the last digits from run to run. Its GLB,
    which the browser parses and compiles anew, goes out again only when the drawn mesh
    (length in TRACK_STEP steps) changes; a new centre is a move of the same node."""
    counter = h.ByteCounter(dash.port, decode=True)
    try:
        counter.announce_camera()
        assert counter.wait_quiet(timeout=WAIT)
        glb = bytes(h.scene_node_message(dash.server, "/track").props.glb_data)
        unchanged = 0
        for i, period in enumerate((4.0, 5.0, 4.0, 5.0)):
            batches = _wire_batches(dash, counter, period)
            sent = [n for b in batches for t, n in b if t == "GlbMessage"]
            now = bytes(h.scene_node_message(dash.server, "/track").props.glb_data)
            if now == glb:
                unchanged += 1
                assert sent == [], (i, period, sent)
            glb = now
            # Wherever the mesh came from, it sits on this run's platform travel.
            px = dash.current_run.platform_x
            pos, _ = h.scene_pose(dash.server, "/track")
            assert abs(pos[0] - (px.min() + px.max()) / 2) < 0.01, (i, pos, px.min(), px.max())
        assert unchanged >= 3, unchanged  # T = 4 s and 5 s draw the same track
    finally:
        counter.close()


# --- server construction ------------------------------------------------------------------

def test_busy_port_moves_and_says_so(caplog):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        with caplog.at_level("WARNING"):
            a = create_app(port=busy)
        try:
            assert a.port != busy
            assert a.url.endswith(f":{a.port}")
            assert any(f"port {busy} is busy" in r.getMessage() for r in caplog.records)
        finally:
            a.stop()


def test_loopback_detection():
    assert app_module.is_loopback("127.0.0.1")
    assert app_module.is_loopback("localhost")
    assert app_module.is_loopback("::1")
    assert not app_module.is_loopback("0.0.0.0")
    assert not app_module.is_loopback("192.168.1.2")


def test_cli_flags():
    args = app_module._parser().parse_args([])
    assert (args.host, args.port) == ("127.0.0.1", 8080)
    args = app_module._parser().parse_args(["--host", "0.0.0.0", "--port", "9000"])
    assert (args.host, args.port) == ("0.0.0.0", 9000)


def test_deadline_flag_and_argument_are_validated_and_reach_the_worker(capsys):
    assert app_module._parser().parse_args([]).deadline == app_module.DEFAULT_DEADLINE_S
    for bad in ("0", "nan", "-1", "1e9"):
        assert app_module.main(["--port", "0", "--deadline", bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"--deadline {float(bad):g}: must be") and "3600" in err
    for bad in (0.0, float("nan"), True, "5", 1e9):
        with pytest.raises(ov.ScenarioError, match="deadline_s") as e:
            create_app(port=0, deadline_s=bad)
        assert e.value.path == "deadline_s"
    a = create_app(port=0, deadline_s=12.5)
    try:
        assert a.worker.deadline_s == 12.5
    finally:
        a.stop()


def test_core_never_imports_the_dashboard():
    code = ("import sys, orbitland_viz, orbitland_viz.pipeline, orbitland_viz.cli; "
            "assert not any(m.startswith('orbitland_viz.dashboard') for m in sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_busy_state_is_visible_while_computing(dash, monkeypatch):
    gate = threading.Event()
    started = threading.Event()
    real_run = pipeline.run

    def slow_run(s, **kw):    # pipeline.run's signature (on_trajectory)
        started.set()
        gate.wait(10)
        return real_run(s, **kw)

    monkeypatch.setattr(pipeline, "run", slow_run)
    dash.set_value("initial_state.x", 0.31)
    assert started.wait(WAIT)
    t0 = time.monotonic()
    try:
        # shown once the computation has run the status panel's delay (a shorter one
        # shows nothing: test_dashboard_status.py)
        while not h.gui_prop(dash.server, dash.status.progress, "visible"):
            assert time.monotonic() - t0 < WAIT, "the busy state never showed"
            time.sleep(0.01)
        assert "computing" in h.markdown(dash.server, dash.status.result)
        assert not dash.wait_idle(0.2)  # bounded: returns False instead of hanging
    finally:
        gate.set()
    assert dash.wait_idle(WAIT)
    assert h.gui_prop(dash.server, dash.status.progress, "visible") is False
    assert "computing" not in h.markdown(dash.server, dash.status.result)


def test_python_app_py_prints_the_address_and_moves_off_a_busy_port(tmp_path):
    import os
    import pathlib
    import signal

    root = pathlib.Path(__file__).resolve().parents[1]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        proc = subprocess.Popen([sys.executable, str(root / "app.py"), "--port", str(busy)],
                                cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        lines: list[str] = []
        try:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                line = proc.stdout.readline()
                if not line:
                    break
                lines.append(line)
                if "orbitland dashboard: http://" in line:
                    break
            out = "".join(lines)
            assert f"port {busy} is busy; using port" in out, out
            url = next(x for x in lines if "orbitland dashboard: http://" in x)
            used = int(url.split("http://127.0.0.1:")[1].split()[0])
            assert used != busy
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)


def test_decimation_keeps_first_last_and_bounds_points():
    for n in (1, 2, 1999, 2000, 2001, 60001):
        idx = decimation_indices(n)
        assert idx[0] == 0 and idx[-1] == n - 1
        assert len(idx) == min(n, MAX_POINTS)
        assert np.all(np.diff(idx) > 0)


# --- the look of the 3D scene -------------------------------------------------------------

def test_scene_is_lit_without_the_fading_environment_map(dash):
    """viser keeps the canvas at 5 % opacity until its HDR map loads: turned off."""
    env = h.messages_named(dash.server, "EnvironmentMapMessage")
    assert env and env[-1].hdri_data is None
    lights = h.messages_named(dash.server, "EnableLightsMessage")
    assert lights and lights[-1].enabled
    assert "/lights/sky" in h.scene_node_names(dash.server)
    for name in ("/trail", "/orbit"):
        props = h.scene_node_message(dash.server, name).props
        assert props.thickness_units == "screen" and props.thickness >= 3.0


def test_camera_framing_shows_every_point_of_the_landing(dash):
    from orbitland_viz.dashboard import scene as scene_module

    frames = scene_module.outline_frames(dash.current_run)
    pts = scene_module.extent_points(frames)
    for aspect in (0.6, 1.0, 1.6):
        fr = dash.scene.framing_for(aspect)
        pos, look = np.array(fr.position), np.array(fr.look_at)
        f = (look - pos) / np.linalg.norm(look - pos)
        r = np.cross(f, [0, 0, 1.0])
        r /= np.linalg.norm(r)
        c = np.cross(r, f)
        rel = pts - pos
        depth = rel @ f
        tv = math.tan(scene_module.VIEWER_FOV / 2)
        assert np.all(depth > 0)
        assert np.all(np.abs(rel @ r) / depth <= tv * aspect)
        assert np.all(np.abs(rel @ c) / depth <= tv)
        # Tight: some point (padded by the vehicle's size) touches an edge of the view.
        pad = scene_module.FRAME_PAD
        fill = max(np.max((np.abs(rel @ r) + pad) / depth) / (tv * aspect),
                   np.max((np.abs(rel @ c) + pad) / depth) / tv)
        assert fill > 0.9
        # Closer than the bounding-sphere framing of scene_model.
        fov = min(scene_module.VIEWER_FOV, 2 * math.atan(tv * aspect))
        sphere = scene_model.camera_framing(frames, fov=fov)
        assert np.linalg.norm(pos - look) < np.linalg.norm(
            np.subtract(sphere.position, sphere.look_at))


def test_set_value_from_code_also_moves_the_control(dash):
    assert dash.set_value("platform.period", 4.0)
    assert dash.controls.handles["platform.period"].value == 4.0
    assert h.gui_prop(dash.server, dash.controls.handles["platform.period"], "value") == 4.0
    assert dash.wait_idle(WAIT)


# --- Share: pin and compare -----------------------------------------------------------------

GHOST = {"/ghost/quadrotor", "/ghost/trail"}


def _assert_ghost_series(app, main, pinned):
    """Every chart: x and the main traces of ``main``, then ``pinned``'s, dashed."""
    h.assert_charts_show(app.server, app.plots.handles, main, pinned=pinned)
    for chart in CHARTS:
        handle = app.plots.handles[chart.key]
        k = len(chart.traces)
        series = h.gui_prop(app.server, handle, "series")
        assert len(series) == 1 + 2 * k
        assert all("dash" in s_ and "(pinned)" in s_["label"] for s_ in series[1 + k:])
        assert all("dash" not in s_ for s_ in series[:1 + k])


def test_pin_keeps_a_ghost_in_scene_and_plots(dash):
    pinned = dash.current_run
    assert dash.pin() is pinned and dash.pinned_run is pinned
    assert h.scene_node_names(dash.server) >= NODES | GHOST
    ghost = h.scene_node_message(dash.server, "/ghost/quadrotor")
    assert bytes(ghost.props.glb_data) != bytes(
        h.scene_node_message(dash.server, "/quadrotor").props.glb_data)
    _assert_ghost_series(dash, pinned, pinned)
    # The ghost follows the pinned run at the shared playback time.
    dash.playback.pause()
    dash.playback.seek(12.5)
    i = int(np.searchsorted(pinned.t, 12.5, side="right")) - 1
    pos, _ = h.scene_pose(dash.server, "/ghost/quadrotor")
    np.testing.assert_allclose(pos, pinned.state[i, :3] * np.diag(F), atol=1e-12)
    trail = h.scene_node_message(dash.server, "/ghost/trail").props.points
    np.testing.assert_allclose(trail[0, 0], pinned.state[0, :3] * np.diag(F), atol=1e-6)


def test_after_a_change_the_ghost_stays_the_pinned_run(dash):
    pinned = dash.pin()
    dash.set_value("platform.period", 4.0)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run is not pinned and run.scenario.platform.period == 4.0
    assert dash.pinned_run is pinned
    _assert_ghost_series(dash, run, pinned)
    dash.playback.pause()
    dash.playback.seek(30.0)
    i = int(np.searchsorted(run.t, 30.0, side="right")) - 1
    pos, _ = h.scene_pose(dash.server, "/quadrotor")
    np.testing.assert_allclose(pos, run.state[i, :3] * np.diag(F), atol=1e-12)
    gpos, _ = h.scene_pose(dash.server, "/ghost/quadrotor")
    np.testing.assert_allclose(gpos, pinned.state[i, :3] * np.diag(F), atol=1e-12)
    assert not np.allclose(pos, gpos)
    # The compare table: B − A of every key metric, as compare.metric_diff says.
    table = h.markdown(dash.server, dash.share.compare)
    rows = ov.compare.metric_diff(pinned, run)
    assert any(r[3] not in ("same", "—") and not r[3].startswith(("+0.00", "0.00"))
               for r in rows)
    for name, a, b, diff in rows:
        assert f"| {name} | {a} | {b} | {diff} |" in table
    assert "A (pinned)" in table and "B (current)" in table


def test_ghost_is_interpolated_when_the_time_bases_differ(dash):
    pinned = dash.pin()
    dash.set_value("task.duration", 70.0)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    idx = decimation_indices(len(run.t))
    t = run.t[idx]
    x = h.uplot_data(dash.server, dash.plots.handles["x"])
    assert len(x) == 5
    np.testing.assert_array_equal(x[0], t)
    inside = t <= pinned.t[-1]
    np.testing.assert_allclose(x[3][inside], np.interp(t[inside], pinned.t, pinned.state[:, 0]))
    np.testing.assert_allclose(x[4][inside], np.interp(t[inside], pinned.t, pinned.platform_x))
    assert np.all(np.isnan(x[3][~inside])) and (~inside).any()


def test_unpin_removes_the_ghost(dash):
    dash.pin()
    dash.set_value("initial_state.x", 0.4)
    assert dash.wait_idle(WAIT)
    dash.unpin()
    assert dash.pinned_run is None
    names = h.scene_node_names(dash.server)
    assert names >= NODES and not names & GHOST
    _assert_plots_show(dash, dash.current_run)
    for chart in CHARTS:
        series = h.gui_prop(dash.server, dash.plots.handles[chart.key], "series")
        assert len(series) == 1 + len(chart.traces)
    assert "Nothing pinned" in h.markdown(dash.server, dash.share.compare)
    assert h.gui_prop(dash.server, dash.share.unpin_button, "disabled") is True
    # A later result brings nothing back.
    dash.set_value("initial_state.x", 0.41)
    assert dash.wait_idle(WAIT)
    assert not h.scene_node_names(dash.server) & GHOST


def test_pin_and_unpin_buttons(dash):
    dash.share.pin_button.value = True  # a click
    assert dash.pinned_run is dash.current_run
    assert h.gui_prop(dash.server, dash.share.unpin_button, "disabled") is False
    dash.share.unpin_button.value = True
    assert dash.pinned_run is None


# --- Share: loading a configuration ----------------------------------------------------------

class _Upload:
    """What viser hands an upload callback (viser.UploadedFile: name, content)."""

    def __init__(self, name, content):
        self.name, self.content = name, content


def test_uploading_a_valid_json_loads_it(dash):
    case2 = ov.presets.get("paper-case2").with_values("initial_state.x", 0.3)
    data = ov.share.scenario_json(case2).encode()
    assert dash.share.load_upload(_Upload("my case.json", data)) is True
    assert dash.wait_idle(WAIT)
    assert dash.scenario == case2
    assert dash.current_run.scenario == case2
    assert dash.last_error is None
    assert dash.controls.handles["initial_state.x"].value == 0.3
    assert dash.controls.handles["noise.enabled"].value is True
    assert dash.share.code == ov.share.encode(case2)
    assert h.gui_prop(dash.server, dash.share.code_text, "value") == ov.share.encode(case2)
    # A run summary is accepted too (its "scenario" is used).
    summary = json.dumps(dash.current_run.summary(), default=str).encode()
    dash.load_preset("paper-case1")
    assert dash.wait_idle(WAIT)
    assert dash.share.load_upload(_Upload("summary.json", summary))
    assert dash.wait_idle(WAIT)
    assert dash.scenario == case2


@pytest.mark.parametrize("name,content,frag", [
    ("bad.json", b"{not json", "is not valid JSON"),
    ("big.json", b" " * (ov.scenario.MAX_JSON_BYTES + 1), "at most 65536 bytes"),
    ("neg.json", b'{"platform": {"period": -1}}', "platform.period"),
    ("extra.json", b'{"platform": {"colour": 1}}', "platform"),
    ("../../etc/passwd.json", b"{}", "plain file name"),
    ("dir/x.json", b"{}", "plain file name"),
    ("x.pkl", b"\x80\x04K\x01.", "is not valid JSON"),
])
def test_a_bad_upload_is_refused_and_the_last_good_result_stays(dash, name, content, frag):
    good, before = dash.current_run, dash.scenario
    client = _Client()
    assert dash.share.load_upload(_Upload(name, content), client) is False
    assert len(client.notes) == 1 and client.notes[0][0] == "Not loaded"
    assert frag in client.notes[0][1]
    assert dash.wait_idle(WAIT)
    assert dash.current_run is good and dash.scenario == before
    assert frag in dash.last_error and "last good result stays" in dash.last_error
    shown = h.markdown(dash.server, dash.status.message)
    assert frag in shown and "Refused" in shown
    assert frag in h.markdown(dash.server, dash.share.note)


def test_an_oversized_upload_is_dropped_before_it_is_buffered(dash):
    good = dash.current_run
    big = ov.scenario.MAX_JSON_BYTES + 1
    try:
        assert not h.simulate_upload_start(dash.server, dash.share.upload_button,
                                           transfer="too-big", size=big)
        deadline = time.monotonic() + WAIT
        while "65536 bytes" not in (dash.last_error or "") and time.monotonic() < deadline:
            time.sleep(0.02)
        assert "65536 bytes" in dash.last_error
        # A client that announces a small file but sends more is dropped too.
        assert h.simulate_upload_start(dash.server, dash.share.upload_button,
                                       transfer="liar", size=100, parts=2)
        assert not h.simulate_upload_part(dash.server, dash.share.upload_button,
                                          transfer="liar", index=0, content=b" " * big)
        # A file within the cap is buffered as usual.
        assert h.simulate_upload_start(dash.server, dash.share.upload_button,
                                       transfer="fine", size=1000, parts=2)
        assert h.simulate_upload_part(dash.server, dash.share.upload_button,
                                      transfer="fine", index=0, content=b" " * 500)
    finally:
        for t in ("too-big", "liar", "fine"):
            h.drop_upload(dash.server, t)
    assert dash.current_run is good


# --- Share: configuration codes -------------------------------------------------------------

def test_applying_a_share_code_reproduces_the_scenario(dash):
    target = (ov.presets.get("paper-case2").with_values("platform.period", 6.5)
              .with_values("gains.theta", [20.0, 600, 100, 100, 2000, 1, 1, 10, 10]))
    code = ov.share.encode(target)
    dash.share.paste_text.value = code
    dash.share.apply_button.value = True  # a click
    assert dash.wait_idle(WAIT)
    assert dash.scenario == target and dash.current_run.scenario == target
    assert dash.share.code == code
    # A whole link works too.
    dash.load_preset("paper-case1")
    assert dash.wait_idle(WAIT)
    assert dash.share.apply_code(ov.share.link("http://127.0.0.1:8080/", target))
    assert dash.wait_idle(WAIT)
    assert dash.scenario == target


def test_a_bad_code_is_refused(dash):
    good = dash.current_run
    for bad, frag in (("ol1.!!!", "only letters"), ("hello", "starts with 'ol1.'"),
                      ("ol1." + "A" * 5000, "at most 4096 characters")):
        assert dash.share.apply_code(bad) is False
        assert frag in dash.last_error and "last good result stays" in dash.last_error
    assert dash.wait_idle(WAIT)
    assert dash.current_run is good


def test_the_code_field_follows_the_controls_and_is_read_only(dash):
    assert dash.share.code == ov.share.encode(ov.presets.get("paper-case1"))
    before = dash.deferred.calls["share"]
    for phase in (10.0, 20.0, 30.0):         # a burst: the field follows once it pauses
        dash.set_value("platform.phase", phase)
    code = ov.share.encode(dash.scenario)
    assert dash.share.code == code           # the link and the download use it at once
    assert dash.wait_idle(WAIT)
    assert dash.deferred.calls["share"] - before == 1
    assert dash.share.code_text.value == code
    dash.share.code_text.value = "typed over"  # as an edit from a browser
    assert dash.share.code_text.value == code
    assert h.gui_prop(dash.server, dash.share.code_text, "value") == code
    assert ov.share.decode(code) == dash.scenario
    assert dash.wait_idle(WAIT)


# --- Share: downloads -----------------------------------------------------------------------

class _Client:
    """Stands in for a viser ClientHandle: records send_file_download."""

    def __init__(self):
        self.files: list[tuple[str, bytes]] = []
        self.notes: list[tuple[str, str]] = []

    def add_notification(self, title, body, **_kw):
        self.notes.append((title, body))

    def send_file_download(self, filename, content, chunk_size=1 << 20,
                           save_immediately=False):
        self.files.append((filename, bytes(content)))


def test_json_downloads(dash):
    from orbitland_viz.dashboard.share_panel import CONFIG_NAME, SUMMARY_NAME

    client = _Client()
    dash.share.download_config(client)
    dash.share.download_summary(client)
    run = dash.current_run
    assert client.files == [
        (CONFIG_NAME, ov.share.scenario_json(dash.scenario).encode()),
        (SUMMARY_NAME, json.dumps(run.summary(), indent=2, default=str).encode()),
    ]
    assert ov.share.load_json(client.files[0][1]) == dash.scenario
    assert "orbitland_summary.json" in h.markdown(dash.server, dash.share.note)


def test_csv_download(dash):
    from orbitland_viz.dashboard.share_panel import CSV_NAME

    client = _Client()
    future = dash.share.download_csv(client)
    assert future.result(timeout=WAIT) is not None
    run = dash.current_run
    assert client.files == [(CSV_NAME, run.csv_text().encode())]
    text = client.files[0][1].decode()
    assert text.startswith("# metrics:") and "\nt,x,y,z," in text
    assert h.gui_prop(dash.server, dash.share.progress, "visible") is False


def test_html_replay_download(dash, monkeypatch):
    from orbitland_viz import replay
    from orbitland_viz.dashboard.share_panel import REPLAY_NAME

    monkeypatch.setattr(dash.share, "replay_fps", 0.5)  # a fast export: ~31 frames
    client = _Client()
    future = dash.share.download_replay(client)
    assert dash.share.download_replay(client) is None  # one at a time
    assert future.result(timeout=WAIT) is not None
    assert [name for name, _ in client.files] == [REPLAY_NAME]
    html = client.files[0][1].decode()
    assert "window.__VISER_EMBED_DATA__" in html
    payload = replay.recorded_messages(html)
    created = {m.get("name") for _, m in payload["messages"]}
    assert {"/quadrotor", "/platform", "/trail"} <= created
    assert not created & GHOST
    assert "replay.html" in h.markdown(dash.server, dash.share.note)
    assert h.gui_prop(dash.server, dash.share.progress, "visible") is False


def test_video_download_renders_in_the_background_with_progress_and_cancel(dash, monkeypatch,
                                                                           tmp_path):
    """Share → Download video: the current run's MP4 arrives in the browser that asked,
    with the frames promised; the progress bar shows while it renders; Cancel stops it
    and sends nothing; a second click while one renders is refused."""
    import imageio_ffmpeg

    from orbitland_viz import video
    from orbitland_viz.dashboard.video_panel import VIDEO_NAME

    panel = dash.share.video
    # a short video: 6 s of the run at 2x, 10 fps, small: 30 frames
    monkeypatch.setattr(panel, "settings", video.VideoSettings(
        width=320, height=180, fps=10, speed=2, end=6.0))
    gate, seen = threading.Event(), []
    real = video.Composer.frame

    def slow_frame(self, t):
        seen.append(t)
        if len(seen) == 3:
            gate.wait(WAIT)       # hold the render at frame 3 while the GUI is checked
        return real(self, t)
    monkeypatch.setattr(video.Composer, "frame", slow_frame)
    client = _Client()
    thread = panel.start(client)
    deadline = time.monotonic() + WAIT
    while len(seen) < 3:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    assert "2/30 frames" in h.markdown(dash.server, panel.note)
    assert h.gui_prop(dash.server, panel.progress, "value") == pytest.approx(100 * 2 // 30)
    assert thread is not None and panel.start(client) is None   # one at a time
    assert h.gui_prop(dash.server, panel.progress, "visible") is True
    assert h.gui_prop(dash.server, panel.cancel_button, "visible") is True
    assert "already being rendered" in h.markdown(dash.server, panel.note)
    gate.set()
    thread.join(WAIT)
    assert [name for name, _ in client.files] == [VIDEO_NAME]
    path = tmp_path / VIDEO_NAME
    path.write_bytes(client.files[0][1])
    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    assert tuple(meta["size"]) == (320, 180) and sum(1 for _ in frames) == 30
    assert "30 frames" in h.markdown(dash.server, panel.note)
    assert h.gui_prop(dash.server, panel.progress, "visible") is False
    assert h.gui_prop(dash.server, panel.progress, "value") == 100.0

    # cancel: nothing is sent, the panel says so and is ready again
    seen.clear()
    gate.clear()
    client = _Client()
    thread = panel.start(client)
    while len(seen) < 3:
        time.sleep(0.01)
    panel.cancel()
    gate.set()
    thread.join(WAIT)
    assert client.files == [] and not panel.busy
    assert "cancelled after 3 of 30" in h.markdown(dash.server, panel.note)
    assert h.gui_prop(dash.server, panel.cancel_button, "visible") is False


def test_download_names_are_fixed_and_upload_names_checked():
    from orbitland_viz.dashboard import share_panel as sp

    assert sp.DOWNLOAD_NAMES == ("replay.html", "orbitland_run.csv",
                                 "orbitland_summary.json", "orbitland_config.json",
                                 "orbitland_landing.mp4")
    for name in sp.DOWNLOAD_NAMES:
        assert "/" not in name and "\\" not in name and ".." not in name
    assert sp.check_upload_name("case 2 (copy).json") == "case 2 (copy).json"
    for bad in ("../x.json", "a/b.json", "a\\b.json", "..", "x\x00.json", "x" * 300):
        with pytest.raises(ov.ScenarioError):
            sp.check_upload_name(bad)
    assert sp.shown_name("`evil`**.json") == "_evil___.json"


def test_reset_view_follows_a_new_framing_and_is_not_resent_unchanged(dash, monkeypatch):
    """The Reset View target (viser's ``initial_camera``) is the scene's framing after each
    result; viser broadcasts every assignment, so an unchanged framing sends nothing."""
    sent: list[str] = []
    initial = dash.server.initial_camera
    real = initial._broadcast
    monkeypatch.setattr(initial, "_broadcast",
                        lambda msg: (sent.append(type(msg).__name__), real(msg)))
    outcome = dash.last_outcome
    dash._push(outcome)                            # the same run again: the same framing
    assert sent == []
    dash.set_value("platform.period", 4.0)         # a new orbit: a new framing
    assert dash.wait_idle(WAIT)
    fr = dash.scene.framing
    assert sent.count("SetCameraPositionMessage") == 1, sent
    assert sent.count("SetCameraLookAtMessage") == 1, sent
    np.testing.assert_allclose(initial.position, fr.position)
    np.testing.assert_allclose(initial.look_at, fr.look_at)


# --- what the user reads: units, the lateral portrait, the ghost's attitude (issue 33) ------

#: The physical unit of every chart's y axis, written from the quantities (m, rad, N, ...).
CHART_UNITS = {"y1": "m", "y2": "rad", "y34": "rad", "I": "m²/s²", "x": "m", "y": "m",
               "plate_T": "s", "plate_A": "m", "plate_phase": "rad", "deck_z": "m",
               "deck_go": "m/s", "deck_tilt": "°", "u": "N", "tau": "N·m"}


def _expected_wxyz(phi, theta, psi):
    """R_b = Rz(ψ) Ry(θ) Rx(φ) of (24), shown z-up as F R F (ERRATA 10)."""
    R = (vtf.SO3.from_z_radians(psi) @ vtf.SO3.from_y_radians(theta)
         @ vtf.SO3.from_x_radians(phi)).as_matrix()
    return vtf.SO3.from_matrix(F @ R @ F).wxyz


def _same_rotation(wxyz, expected) -> bool:
    return min(np.abs(wxyz - expected).max(), np.abs(wxyz + expected).max()) < 1e-9


def test_every_chart_and_portrait_names_its_quantity_with_its_unit(dash):
    assert set(dash.plots.handles) == set(CHART_UNITS)    # a new chart needs its unit here
    for key, unit in CHART_UNITS.items():
        handle = dash.plots.handles[key]
        axes = h.gui_prop(dash.server, handle, "axes")
        assert [a["label"] for a in axes] == ["t (s)", unit], key
        assert h.gui_prop(dash.server, handle, "series")[0]["label"] == "t (s)"
    for portrait, (xl, yl) in ((dash.phase, ("x (m)", "ẋ (m/s)")),
                               (dash.phase_y, ("y (m)", "ẏ (m/s)"))):
        layout = json.loads(h.plotly_json(dash.server, portrait.handle))["layout"]
        assert (layout["xaxis"]["title"]["text"], layout["yaxis"]["title"]["text"]) == (xl, yl)


def test_the_lateral_portrait_is_the_runs_y_and_ydot_and_the_plates_lateral_orbit(dash):
    dash.set_scenario(dash.scenario.with_values("platform.amplitude_y", 0.2)
                      .with_values("initial_state.y", 0.1))
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    fig = json.loads(h.plotly_json(dash.server, dash.phase_y.handle))
    traj, orbit, start = fig["data"][:3]
    idx = decimation_indices(len(run.t), 1500)
    np.testing.assert_allclose(h.plotly_array(traj["x"]), run.state[idx, 1], atol=6e-6)
    np.testing.assert_allclose(h.plotly_array(traj["y"]), run.state[idx, 7], atol=6e-6)
    assert h.plotly_array(start["x"])[0] == pytest.approx(0.1)
    p = run.scenario.platform
    # λ_y* = A_y sin(ωt + ϑ_y) over one period: an ellipse of half-axes A_y and A_y ω
    lam, lamd = h.plotly_array(orbit["x"]), h.plotly_array(orbit["y"])
    np.testing.assert_allclose((lam / 0.2) ** 2 + (lamd / (0.2 * p.omega)) ** 2, 1.0,
                               atol=1e-3)


def test_the_ghost_shows_the_pinned_runs_attitude_as_well_as_its_position(dash):
    pinned = dash.pin()
    dash.set_value("initial_state.x", -0.3)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    dash.playback.pause()
    differs = 0
    for t in (0.5, 3.3, 17.25):
        dash.playback.seek(t)
        i = int(np.searchsorted(pinned.t, t, side="right")) - 1
        gpos, gwxyz = h.scene_pose(dash.server, "/ghost/quadrotor")
        x, y, z, phi, theta, psi = pinned.state[i, :6]
        np.testing.assert_allclose(gpos, [x, -y, -z], atol=1e-12)
        assert _same_rotation(gwxyz, _expected_wxyz(phi, theta, psi)), t
        _, wxyz = h.scene_pose(dash.server, "/quadrotor")
        assert _same_rotation(wxyz, _expected_wxyz(*run.state[i, 3:6])), t
        differs += not _same_rotation(gwxyz, wxyz)
    assert differs == 3          # the two flights are tilted differently at those times
