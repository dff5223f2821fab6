"""Fault injection in the live dashboard (issue 8 §4): every fault is survived, in bounded time.

Each test breaks one thing on purpose — the design stage, the run stage, the push to the
views, a computation that never ends, a client that vanishes mid-update, a client that
never reads its socket — and then asserts, on numbers, that

- the server keeps serving: the page is still served over HTTP, and a new protocol-level
  client still connects (it appears in ``server.get_clients()``) and receives the state;
- the last good result stays: ``current_run`` is unchanged and so is what viser would send
  (plot data, scene node data, phase portrait, touchdown text);
- the fault is explained: ``last_error`` holds a plain-language message and the status
  message element shows it;
- nothing escapes: the worker thread is alive, the fault was logged, no exception reached
  ``threading.excepthook``;
- the next change works: the fault is removed, a control changes, the new result is shown.

Every wait is bounded (``WAIT``); slow computations are gated by events the test releases.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import threading
import time
import urllib.request

import dashboard_helpers as h
import numpy as np
import pytest

from orbitland_viz import pipeline
from orbitland_viz.dashboard.plots import phase_data
from orbitland_viz.dashboard.worker import DEFAULT_DEADLINE_S

WAIT = 30.0  # s; every wait below is bounded by this
NODES = ("/quadrotor", "/platform", "/track", "/ground", "/trail", "/orbit")
KEPT = "The last good result stays on screen."
WORKER_LOG = "orbitland_viz.dashboard.worker"


@pytest.fixture
def escaped():
    """Exceptions that reach threading.excepthook (i.e. killed a thread) during the test."""
    seen: list[threading.ExceptHookArgs] = []
    previous = threading.excepthook
    threading.excepthook = seen.append
    try:
        yield seen
    finally:
        threading.excepthook = previous


@pytest.fixture
def dash(app, escaped, caplog):
    """The shared app on paper case 1, playing, default deadline, before each test."""
    caplog.set_level(logging.INFO)
    app.worker.deadline_s = DEFAULT_DEADLINE_S
    app.load_preset("paper-case1")
    assert app.wait_idle(WAIT)
    _wait_for(lambda: not app.worker.abandoned_running, "a leftover abandoned computation")
    app.playback.set_loop(True)
    app.playback.play()
    yield app
    app.worker.deadline_s = DEFAULT_DEADLINE_S
    assert escaped == [], [f"{a.exc_type.__name__} in {a.thread}" for a in escaped]


# --- helpers ------------------------------------------------------------------------------

def _wait_for(cond, what: str, timeout: float = WAIT) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


def _compute_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate()
            if t.name.startswith("dashboard-compute-") and t.is_alive()]


def _digest(value):
    if isinstance(value, np.ndarray):
        return (value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (bytes, bytearray, memoryview)):
        return bytes(value)
    if isinstance(value, (tuple, list)):
        return tuple(_digest(v) for v in value)
    return repr(value)


def _views(app) -> dict[str, object]:
    """What a connecting browser would be sent for the result (not the moving poses)."""
    s = app.server
    out: dict[str, object] = {}
    for key, handle in app.plots.handles.items():
        out[f"plot {key}"] = _digest(h.uplot_data(s, handle))
    for name in NODES:
        props = h.scene_node_message(s, name).props
        out[f"node {name}"] = tuple((f.name, _digest(getattr(props, f.name)))
                                    for f in dataclasses.fields(props))
    out["phase"] = h.plotly_json(s, app.phase.handle)
    out["touchdown"] = h.markdown(s, app.touchdown.text)
    out["scrub max"] = h.gui_prop(s, app.playback.scrub, "max")
    return out


def _assert_views_unchanged(app, before: dict[str, object]) -> None:
    after = _views(app)
    changed = [k for k in before if after[k] != before[k]]
    assert changed == [], f"views changed after a fault: {changed}"


def _assert_shows(app, run) -> None:
    """The plots and the trail hold ``run``'s own numbers."""
    h.assert_charts_show(app.server, app.plots.handles, run)
    trail = h.scene_node_message(app.server, "/trail").props.points
    # z-up display of the NED start point (x, y, z) -> (x, -y, -z), ERRATA 10.
    np.testing.assert_allclose(trail[0, 0], run.state[0, :3] * [1.0, -1.0, -1.0],
                               atol=1e-6)
    assert h.gui_prop(app.server, app.playback.scrub, "max") == pytest.approx(run.t[-1])


def _assert_message_shown(app, *fragments: str) -> str:
    msg = app.last_error
    assert msg is not None
    shown = h.markdown(app.server, app.status.message)
    assert h.gui_prop(app.server, app.status.message, "visible") is True
    for frag in fragments:
        assert frag in msg, (frag, msg)
        assert frag in shown, (frag, shown)
    return msg


def _assert_serving(app) -> None:
    """The page is served, and a new protocol-level client connects and gets the state."""
    assert app.worker.is_alive()
    assert app.playback._thread.is_alive()
    assert app.server._websock_server._background_event_loop.is_running()
    with urllib.request.urlopen(app.url + "/", timeout=10) as resp:
        assert resp.status == 200
        assert b"<html" in resp.read().lower()
    clients_before = set(app.server.get_clients())
    counter = h.ByteCounter(app.port)
    try:
        counter.announce_camera()
        _wait_for(lambda: len(set(app.server.get_clients()) - clients_before) == 1,
                  "the new client to be listed by viser", timeout=10)
        # The replay of the current state (meshes, plots, plotly.js figure) is MBs.
        _wait_for(lambda: counter.snapshot()[0] > 500_000, "the state replay", timeout=10)
        # Stay until the replay is in (and the camera framing for it has run).
        assert counter.wait_quiet(quiet=0.2, timeout=10)
    finally:
        counter.close()
    _wait_for(lambda: set(app.server.get_clients()) <= clients_before,
              "the new client to leave", timeout=10)


def _raiser(exc: BaseException):
    def fail(*_args, **_kwargs):
        raise exc
    return fail


def _worker_errors(caplog, exc_type: type[BaseException]) -> list[logging.LogRecord]:
    return [r for r in caplog.records if r.name == WORKER_LOG and r.exc_info is not None
            and r.exc_info[0] is exc_type]


# --- a stage raises -------------------------------------------------------------------------

def _fault_design(app, monkeypatch):
    monkeypatch.setattr(pipeline, "design",
                        _raiser(RuntimeError("injected fault in the design stage")))


def _fault_run(app, monkeypatch):
    monkeypatch.setattr(pipeline, "run",
                        _raiser(ValueError("injected fault in the run stage")))


def _fault_scene(app, monkeypatch):
    monkeypatch.setattr(app.scene, "show",
                        _raiser(MemoryError("injected fault pushing to the scene")))


def _fault_plots(app, monkeypatch):
    # The scene has already taken the new run when the plots fail: the worker must put
    # the last good result back so the views agree again.
    monkeypatch.setattr(app.plots, "show",
                        _raiser(RuntimeError("injected fault pushing to the plots")))


def _fault_scene_part_way(app, monkeypatch):
    # Once, on the worker thread, after the new trail node was sent: part-way through
    # the scene update (the playback thread's own set_pose calls are left alone).
    real = app.scene.set_pose
    fired = threading.Event()

    def set_pose(track, i):
        if threading.current_thread().name == "dashboard-worker" and not fired.is_set():
            fired.set()
            raise OSError("injected fault part-way through the scene update")
        return real(track, i)

    monkeypatch.setattr(app.scene, "set_pose", set_pose)


FAULTS = [
    pytest.param(_fault_design, RuntimeError,
                 "the computation failed with RuntimeError: injected fault in the design "
                 "stage", id="design-RuntimeError"),
    pytest.param(_fault_run, ValueError,
                 "the computation failed with ValueError: injected fault in the run stage",
                 id="run-ValueError"),
    pytest.param(_fault_scene, MemoryError,
                 "showing the result failed with MemoryError: injected fault pushing to "
                 "the scene", id="push-scene-MemoryError"),
    pytest.param(_fault_plots, RuntimeError,
                 "showing the result failed with RuntimeError: injected fault pushing to "
                 "the plots", id="push-plots-RuntimeError"),
    pytest.param(_fault_scene_part_way, OSError,
                 "showing the result failed with OSError: injected fault part-way through "
                 "the scene update", id="push-scene-part-way-OSError"),
]


@pytest.mark.parametrize("inject,exc_type,message", FAULTS)
def test_a_raising_stage_keeps_the_last_good_result(dash, monkeypatch, caplog, inject,
                                                    exc_type, message):
    good = dash.current_run
    before = _views(dash)
    shown_before = dash.worker.shown_generation
    inject(dash, monkeypatch)

    dash.set_value("initial_state.x", 0.30)  # re-sends the trail and every plot
    assert dash.wait_idle(WAIT)

    assert dash.current_run is good
    _assert_views_unchanged(dash, before)
    _assert_shows(dash, good)
    _assert_message_shown(dash, message, KEPT)
    assert dash.worker.shown_generation > shown_before  # the message is this job's
    assert dash.worker.is_alive()
    assert len(_worker_errors(caplog, exc_type)) >= 1  # logged with its traceback
    _assert_serving(dash)

    monkeypatch.undo()
    dash.set_value("initial_state.x", 0.31)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run is not good and run.scenario.initial_state.x == 0.31
    assert run.state[0, 0] == pytest.approx(0.31)
    assert dash.last_error is None
    assert h.gui_prop(dash.server, dash.status.message, "visible") is False
    _assert_shows(dash, run)
    assert dash.worker.is_alive()


def test_fault_on_every_job_in_a_burst_then_recovery(dash, monkeypatch):
    """Twenty failing changes in a row: still one worker, still the same result."""
    good = dash.current_run
    before = _views(dash)
    monkeypatch.setattr(pipeline, "run", _raiser(RuntimeError("injected, every time")))
    handle = dash.controls.handles["initial_state.x"]
    for v in np.linspace(0.30, 0.40, 20):
        handle.value = float(v)
    assert dash.wait_idle(WAIT)
    assert dash.current_run is good
    _assert_views_unchanged(dash, before)
    _assert_message_shown(dash, "RuntimeError: injected, every time", KEPT)
    assert dash.worker.is_alive()
    assert _compute_threads() == []
    monkeypatch.undo()
    dash.set_value("initial_state.x", 0.41)
    assert dash.wait_idle(WAIT)
    assert dash.current_run.scenario.initial_state.x == 0.41
    _assert_shows(dash, dash.current_run)


# --- a run takes too long -------------------------------------------------------------------

def _slow_on(monkeypatch, gates: dict[float, threading.Event]) -> dict[float, threading.Event]:
    """pipeline.run blocks (bounded) for the initial x values in ``gates``."""
    real_run = pipeline.run
    started = {x: threading.Event() for x in gates}

    def slow_run(s, **kw):    # pipeline.run's signature (on_trajectory)
        x = s.initial_state.x
        if x in gates:
            started[x].set()
            gates[x].wait(WAIT)  # like time.sleep, but the test decides when it ends
        return real_run(s, **kw)

    monkeypatch.setattr(pipeline, "run", slow_run)
    return started


def test_a_run_past_the_deadline_is_abandoned_and_its_late_result_discarded(
        dash, monkeypatch, caplog):
    dash.worker.deadline_s = 0.5
    release = threading.Event()
    _slow_on(monkeypatch, {0.33: release})
    good = dash.current_run
    before = _views(dash)
    abandoned0 = dash.worker.jobs_abandoned
    late0 = dash.worker.late_results_discarded
    try:
        t0 = time.monotonic()
        dash.set_value("initial_state.x", 0.33)
        assert dash.wait_idle(WAIT)
        waited = time.monotonic() - t0
        assert 0.45 <= waited < 0.5 + 5.0, waited  # cut off at the deadline, not at the end
        assert dash.worker.jobs_abandoned == abandoned0 + 1
        assert dash.worker.abandoned_running  # it cannot be interrupted: still running
        assert dash.current_run is good
        _assert_views_unchanged(dash, before)
        _assert_message_shown(dash, "the computation took longer than 0.5 s and was "
                              "abandoned", KEPT)
        assert any("abandoned" in r.getMessage() for r in caplog.records
                   if r.name == WORKER_LOG)
        _assert_serving(dash)

        # The next change works even while the abandoned computation is still running.
        dash.set_value("initial_state.x", 0.34)
        assert dash.wait_idle(WAIT)
        assert dash.worker.abandoned_running
        run = dash.current_run
        assert run.scenario.initial_state.x == 0.34 and dash.last_error is None
        _assert_shows(dash, run)
        shown = _views(dash)
    finally:
        release.set()
    # The late result arrives ... and is discarded: the newer one stays on screen.
    _wait_for(lambda: dash.worker.late_results_discarded == late0 + 1, "the late result")
    _wait_for(lambda: not dash.worker.abandoned_running, "the abandoned thread to end")
    time.sleep(0.1)
    assert dash.current_run is run
    _assert_views_unchanged(dash, shown)
    assert dash.last_error is None
    assert _compute_threads() == []
    assert any("discarded" in r.getMessage() for r in caplog.records if r.name == WORKER_LOG)
    assert dash.worker.is_alive()


def test_abandoned_work_cannot_pile_up(dash, monkeypatch):
    """At most one abandoned computation: a second slow one is waited for, not abandoned,
    and no new computation thread starts meanwhile (changes only coalesce)."""
    dash.worker.deadline_s = 0.3
    gate35, gate36 = threading.Event(), threading.Event()
    started = _slow_on(monkeypatch, {0.35: gate35, 0.36: gate36})
    good = dash.current_run
    abandoned0 = dash.worker.jobs_abandoned
    late0 = dash.worker.late_results_discarded
    try:
        dash.set_value("initial_state.x", 0.35)
        assert dash.wait_idle(WAIT)
        assert dash.worker.jobs_abandoned == abandoned0 + 1
        assert len(_compute_threads()) == 1

        dash.set_value("initial_state.x", 0.36)
        assert started[0.36].wait(WAIT)
        _wait_for(lambda: "still finishing in the background" in (dash.last_error or ""),
                  "the still-waiting message", timeout=10)
        _assert_message_shown(dash, "taking longer than 0.3 s", KEPT)
        assert not dash.wait_idle(0.3)           # busy with 0.36, bounded
        assert dash.worker.jobs_abandoned == abandoned0 + 1  # not abandoned: cap is one
        assert len(_compute_threads()) == 2

        for v in (0.37, 0.38):                   # these coalesce; no thread starts
            dash.set_value("initial_state.x", v)
        time.sleep(0.3)
        assert len(_compute_threads()) == 2
        assert dash.current_run is good
        _assert_serving(dash)

        # The first abandoned one ends: 0.36 (past its deadline) is abandoned in turn,
        # and the newest setting is computed and shown while 0.36 still runs.
        gate35.set()
        assert dash.wait_idle(WAIT)
        assert dash.worker.late_results_discarded >= late0 + 1
        assert dash.worker.jobs_abandoned == abandoned0 + 2
        run = dash.current_run
        assert run.scenario.initial_state.x == 0.38
        assert dash.last_error is None
        _assert_shows(dash, run)
        assert len(_compute_threads()) <= 1
    finally:
        gate35.set()
        gate36.set()
    _wait_for(lambda: dash.worker.late_results_discarded == late0 + 2, "both late results")
    _wait_for(lambda: _compute_threads() == [], "the computation threads to end")
    assert dash.current_run is run
    assert dash.worker.is_alive()


def test_the_newest_setting_waited_for_is_shown_not_abandoned(dash, monkeypatch):
    """When the earlier abandoned computation ends, the newest one waited for gets a fresh
    deadline instead of being thrown away just before it finishes."""
    dash.worker.deadline_s = 1.0
    gate35, gate36 = threading.Event(), threading.Event()
    started = _slow_on(monkeypatch, {0.35: gate35, 0.36: gate36})
    abandoned0 = dash.worker.jobs_abandoned
    late0 = dash.worker.late_results_discarded
    try:
        dash.set_value("initial_state.x", 0.35)
        assert dash.wait_idle(WAIT)
        dash.set_value("initial_state.x", 0.36)
        assert started[0.36].wait(WAIT)
        _wait_for(lambda: "still finishing in the background" in (dash.last_error or ""),
                  "the still-waiting message", timeout=10)
        gate35.set()
        _wait_for(lambda: dash.worker.late_results_discarded == late0 + 1,
                  "the abandoned result", timeout=10)
        gate36.set()  # well within its fresh 1 s
        assert dash.wait_idle(WAIT)
    finally:
        gate35.set()
        gate36.set()
    run = dash.current_run
    assert run.scenario.initial_state.x == 0.36 and dash.last_error is None
    assert dash.worker.jobs_abandoned == abandoned0 + 1
    _assert_shows(dash, run)
    _wait_for(lambda: _compute_threads() == [], "the computation threads to end")


# --- clients that misbehave -----------------------------------------------------------------

def _live_connections(app) -> set[int]:
    return set(h.write_backlog(app.server))


def test_client_vanishing_mid_update_leaves_the_others_unaffected(dash, monkeypatch,
                                                                  caplog):
    healthy = h.ByteCounter(dash.port)
    victims: list[h.RawClient] = []
    try:
        healthy.announce_camera()
        assert healthy.wait_quiet(timeout=WAIT, min_bytes=500_000)
        baseline = _live_connections(dash)
        # Three clients: one has read part of the replay, two have read nothing.
        victims = [h.RawClient(dash.port) for _ in range(3)]
        victims[0].read(200_000)
        victims[1].send_frame(h.camera_message())
        _wait_for(lambda: len(_live_connections(dash)) == len(baseline) + 3,
                  "the victims to connect", timeout=10)

        real_show = dash.plots.show
        vanished = threading.Event()

        def show_after_vanishing(run):
            # Between the scene update and the plots update of one result: all three
            # victims reset their connections (no close frame).
            for v in victims:
                v.abort()
            vanished.set()
            return real_show(run)

        monkeypatch.setattr(dash.plots, "show", show_after_vanishing)
        bytes0, _ = healthy.snapshot()
        dash.set_value("initial_state.x", 0.39)
        assert dash.wait_idle(WAIT)
        assert vanished.is_set()
        run = dash.current_run
        assert run.scenario.initial_state.x == 0.39 and dash.last_error is None
        _assert_shows(dash, run)
        _wait_for(lambda: _live_connections(dash) == baseline, "the victims to be dropped",
                  timeout=10)
        monkeypatch.undo()

        # The healthy client got the new result (trail + eight plots: tens of kB) and
        # keeps getting the playback's poses.
        _wait_for(lambda: healthy.snapshot()[0] - bytes0 > 30_000, "the new result",
                  timeout=10)
        assert healthy.wait_frames(10, timeout=WAIT)     # the poses keep coming
        dash.set_value("initial_state.x", 0.40)
        assert dash.wait_idle(WAIT)
        assert dash.current_run.scenario.initial_state.x == 0.40
        _assert_shows(dash, dash.current_run)
        _assert_serving(dash)
    finally:
        for v in victims:
            v.abort()
        healthy.close()
    assert dash.worker.is_alive()
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert errors == [], [r.getMessage() for r in errors]


def test_slow_client_does_not_hold_back_the_others(dash):
    """A client that never reads its socket: its send buffer fills, the rest goes on."""
    healthy = h.ByteCounter(dash.port)
    slow: h.RawClient | None = None
    try:
        healthy.announce_camera()
        assert healthy.wait_quiet(timeout=WAIT, min_bytes=500_000)
        before = _live_connections(dash)
        slow = h.RawClient(dash.port, rcvbuf=4096)
        slow.send_frame(h.camera_message())   # listed by viser like any browser
        _wait_for(lambda: len(_live_connections(dash) - before) == 1, "the slow client",
                  timeout=10)
        (slow_id,) = _live_connections(dash) - before

        # New results until the server holds bytes it cannot hand to the slow client
        # (the kernel buffers take a few MB first).
        values = iter(np.round(np.linspace(0.30, 0.45, 16), 4))
        while h.write_backlog(dash.server).get(slow_id, 0) == 0:
            x = float(next(values))
            dash.set_value("initial_state.x", x)
            assert dash.wait_idle(WAIT)
        assert h.write_backlog(dash.server)[slow_id] > 0
        buffer_size = len(h.broadcast_messages(dash.server))

        # Meanwhile: the healthy client keeps receiving, new results are computed and
        # shown, quickly, and nothing accumulates for the slow one.
        for x in (0.46, 0.47, 0.48):
            b0, _ = healthy.snapshot()
            dash.set_value("initial_state.x", x)
            assert dash.wait_idle(WAIT)
            run = dash.current_run
            assert run.scenario.initial_state.x == x and dash.last_error is None
            assert dash.worker.last_latency < 5.0
            _assert_shows(dash, run)
            _wait_for(lambda b0=b0: healthy.snapshot()[0] - b0 > 30_000,
                      f"the healthy client to receive x = {x}", timeout=10)
        assert healthy.wait_frames(10, timeout=WAIT)     # the poses keep coming
        assert slow_id in _live_connections(dash)          # still connected, still stuck
        backlog = h.write_backlog(dash.server)[slow_id]
        assert 0 < backlog < 8_000_000, backlog              # awaited, not queued for ever
        # The broadcast buffer keeps one message per node/property: a stuck client does
        # not make it grow with every result.
        assert len(h.broadcast_messages(dash.server)) <= buffer_size + 20
        _assert_serving(dash)
    finally:
        if slow is not None:
            slow.abort()
        healthy.close()
    _wait_for(lambda: slow_id not in _live_connections(dash), "the slow client to go",
              timeout=10)
    assert dash.worker.is_alive()


def test_a_fault_in_a_deferred_view_is_said_and_the_view_recovers(dash, monkeypatch):
    """A fault in a view of another tab (the phase portrait, deferred: .deferred): the new
    result stays in the views a change waits for (plots, scene, timeline), the phase
    figure keeps the last one it drew, the status line says which view failed and why,
    and the next change shows in it again."""
    before = h.plotly_json(dash.server, dash.phase.handle)
    monkeypatch.setattr(dash.phase, "show", _raiser(ValueError("injected in the phase view")))
    dash.set_value("initial_state.xdot", 0.1)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario.initial_state.xdot == 0.1
    _assert_shows(dash, run)
    assert h.plotly_json(dash.server, dash.phase.handle) == before
    _assert_message_shown(dash, "Phase tab", "ValueError: injected in the phase view",
                          "still shows the previous one")
    monkeypatch.undo()
    dash.set_value("initial_state.xdot", 0.12)
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario.initial_state.xdot == 0.12 and dash.last_error is None
    _assert_shows(dash, run)
    fig = json.loads(h.plotly_json(dash.server, dash.phase.handle))
    np.testing.assert_array_equal(h.plotly_array(fig["data"][0]["x"]),
                                  phase_data(run)["x"])


# --- viser 1.1.1's Event.set() race on the playback thread ------------------------------

def _real_push_race() -> RuntimeError:
    """The RuntimeError CPython raises when asyncio.Event.set() iterates its waiters while
    another thread changes them (what viser's AsyncMessageBuffer.push meets under churn)."""
    import asyncio

    event = asyncio.Event()

    class Waiter:       # a waiter whose check removes it, as the event loop may meanwhile
        def done(self):
            event._waiters.clear()
            return True

    event._waiters.extend([Waiter(), Waiter()])
    try:
        event.set()
    except RuntimeError as exc:
        return exc
    raise AssertionError("Event.set() did not raise")


def test_viser_push_race_is_recognised_by_its_real_message():
    from orbitland_viz.dashboard import viser_internals

    assert viser_internals.is_push_race(_real_push_race())
    assert not viser_internals.is_push_race(RuntimeError("injected: another failure"))
    assert not viser_internals.is_push_race(ValueError("deque mutated during iteration"))


@pytest.mark.parametrize("race", [True, False], ids=["viser-race", "other-RuntimeError"])
def test_playback_survives_a_failed_frame_and_logs_a_race_without_traceback(
        dash, monkeypatch, caplog, race):
    """A frame cut short by viser's push race is one warning line (the churn test's clean
    log); any other failed frame keeps its traceback. The timeline goes on either way."""
    real = dash.scene.set_pose
    calls = {"after": 0}
    fired = threading.Event()
    error = _real_push_race() if race else RuntimeError("injected: a broken frame")

    def set_pose(track, i):
        if threading.current_thread() is dash.playback._thread:
            if not fired.is_set():
                fired.set()
                raise error
            calls["after"] += 1
        return real(track, i)

    races0 = dash.playback.push_races
    caplog.clear()
    monkeypatch.setattr(dash.scene, "set_pose", set_pose)
    _wait_for(lambda: calls["after"] >= 3, "three playback frames after the failed one")
    records = [r for r in caplog.records if r.name == "orbitland_viz.dashboard.playback"]
    if race:
        assert dash.playback.push_races == races0 + 1
        assert [r.levelname for r in records] == ["WARNING"]
        assert records[0].exc_info is None and "race" in records[0].getMessage()
    else:
        assert dash.playback.push_races == races0
        assert [r.levelname for r in records] == ["ERROR"]
        assert records[0].exc_info is not None and "a frame failed" in records[0].getMessage()
