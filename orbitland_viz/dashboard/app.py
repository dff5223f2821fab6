"""Server construction and the command line of the live dashboard.

    python app.py [--host 127.0.0.1] [--port 8080] [--preset paper-case1]

:func:`create_app` builds everything in-process and returns a :class:`DashboardApp`;
tests and browser tests use it directly. The server serves the page at once and the first
result is computed on a thread of its own (:meth:`DashboardApp.open_with`): on a fresh
install that compiles the numba closed loop, which takes seconds, so the page says it is
preparing meanwhile. A change made before the first result is shown wins over it.
``create_app(wait=True)`` (the default, for tests and scripts) returns once it is shown;
``python app.py`` does not wait (benchmarks/bench_first_start.py measures both starts).

What is shared: one server, one scenario, one result, one timeline. Every connected browser
sees and drives the same state (see :mod:`orbitland_viz.dashboard.playback`).

Data flows one way: control change → :class:`~.controls.Controls` (validate) →
:class:`~.worker.Worker` (design, simulate; newest wins) → views (scene, plots, panels)
→ viser → browsers. Only the playback thread writes poses afterwards.

The Share folder (:mod:`.share_panel`) downloads the run on screen, loads configurations
(upload or code) through the same Controls path, and pins a run: :meth:`DashboardApp.pin`
hands it to the scene (ghost nodes), the plots (dashed series) and the compare table;
every later result is compared with it until :meth:`DashboardApp.unpin`.
"""

from __future__ import annotations

import argparse
import dataclasses
import ipaddress
import logging
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import viser

from .. import pipeline, presets
from ..pipeline import DesignError, Run
from ..scenario import Scenario, ScenarioError
from . import shutdown
from .basin_panel import BasinPanel
from .camera_framing import ClientFraming
from .controls import PRESET_LABELS, Controls
from .deferred import Deferred
from .diagnostics import DesignPanel
from .map_panel import MapPanel
from .playback import Playback
from .plots import PhasePortrait, TimeSeries
from .robustness_panel import RobustnessPanel
from .scene import SceneView
from .share_panel import SharePanel
from .status import StatusPanel
from .touchdown import TouchdownPanel
from .viser_internals import wait_batched
from .worker import DEFAULT_DEADLINE_S, Job, Outcome, StageClock, Worker, run_timings

log = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
RESULTS_PANEL_PX = 520
#: The main panel's width: viser's "large" controls (24 em of 16 px). Set explicitly,
#: because viser 1.1.1 docks the panel at the theme width it has when the page mounts,
#: which now and then is still the default 20 em (seen in CI: a 3D view 64 px wider).
MAIN_PANEL_PX = 24 * 16
#: Width of both docked panels as Chromium lays them out, each with its 4 px divider
#: (388 px and 524 px at 1600 x 1000, measured).
DOCKED_PANELS_PX = MAIN_PANEL_PX + 4 + RESULTS_PANEL_PX + 4
MAX_DEADLINE_S = 3600.0
#: The longest :func:`send_alone` waits, after each ``flush()``, for every connection to
#: take the pending messages into a batch (s); a browser whose socket is backed up is not
#: waited for beyond it.
BATCH_CUT_S = 0.2
DEADLINE_ALLOWED = f"must be a number of seconds in [0.1, {MAX_DEADLINE_S:g}]"
TITLE = "orbitland — VToL landing on an oscillating platform"
PREPARING = ("preparing the first result… (the first start after an install compiles "
             "the simulation once, which takes a few seconds)")
#: The deferred views (:mod:`.deferred`) by name, as a message names them.
DEFERRED_VIEWS = {"phase": "Phase tab", "design": "Design tab", "touchdown": "Touchdown tab",
                  "basin": "Basin tab's marker", "share": "Share panel's code field"}
#: What ``python app.py`` prints once the first result is on screen.
FIRST_RESULT_MARK = "first result on screen"


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _first_result(scenario: Scenario) -> tuple[Run | None, str | None, str | None]:
    """Compute the opening result (and compile numba) before serving.

    Returns (run, error message, error kind "design"/"exception").
    """
    try:
        return pipeline.run(scenario), None, None
    except DesignError as exc:
        return None, str(exc), "design"
    except Exception as exc:  # the server must still come up and say why
        log.exception("dashboard: the first computation failed")
        return None, f"the computation failed with {type(exc).__name__}: {exc}", "exception"


class DashboardApp:
    """A running dashboard: the viser server, its views and the worker.

    Attributes: ``server`` (viser.ViserServer), ``url``, ``host``, ``port``,
    ``requested_port``, ``controls``, ``playback``, ``scene``, ``plots``, ``phase``,
    ``design_panel``, ``touchdown``, ``basin``, ``map_panel``, ``robustness``, ``status``,
    ``share``, ``worker``.
    """

    def __init__(self, server: viser.ViserServer, scenario: Scenario, first: Run | None,
                 first_error: str | None, *, requested_port: int, preset_label: str,
                 first_error_kind: str | None = "design",
                 deadline_s: float | None = DEFAULT_DEADLINE_S) -> None:
        """``first``/``first_error``: the opening result or why there is none; both None:
        it is still being computed, the status says so, and :meth:`open_with` shows it."""
        self.server = server
        self.host = server.get_host()
        self.port = server.get_port()
        self.requested_port = requested_port
        self._state_lock = threading.Lock()
        self._current_run: Run | None = None
        self._last_error: str | None = None
        self._last_outcome: Outcome | None = None
        self._shown_design: Any = None
        self._pinned: Run | None = None
        # The last run of each landing strategy: the touchdown panel compares them.
        self._by_strategy: dict[str, Run] = {}
        # Serializes whole-view updates: a new result (worker) against pin/unpin (GUI).
        self._view_lock = threading.RLock()
        self._opened = threading.Event()  # the opening result (or its failure) is shown
        # The other tabs' views follow once the changes pause (see .deferred).
        self.deferred = Deferred(self._view_lock, on_error=self._deferred_failed)

        gui = server.gui
        gui.configure_theme(control_width="large", show_share_button=False,
                            titlebar_content=None, dark_mode=False)
        gui.set_panel_label("orbitland")

        # Main panel (left): what is on screen, the timeline, then the setup.
        gui.add_markdown(f"**{TITLE}**")
        self.status = StatusPanel(gui)
        self.scene = SceneView(server)
        #: by client id, the framing of each connected client's camera (.camera_framing)
        self._framers: dict[int, ClientFraming] = {}
        with gui.add_folder("Timeline (shared by all viewers)"):
            self.playback = Playback(server, self.scene)
        with gui.add_folder("Setup"):
            self.controls = Controls(gui, scenario, self._changed, self._refused,
                                     preset=preset_label)
        with gui.add_folder("Share"):
            self.share = SharePanel(gui, server, get_run=lambda: self.current_run,
                                    get_scenario=lambda: self.scenario,
                                    apply=self._load_scenario, refuse=self._refused,
                                    pin=self.pin, unpin=self.unpin)

        # Results panel (right): plots and diagnostics, in tabs.
        panel = gui.add_panel()
        with panel.add_tab("Plots", viser.Icon.CHART_LINE):
            self.plots = TimeSeries(gui, None, server)
        with panel.add_tab("Phase", viser.Icon.CHART_DOTS):
            self.phase = PhasePortrait(gui, None)
            self.phase_y = PhasePortrait(gui, None, axis="y")
        with panel.add_tab("Design", viser.Icon.MATH_FUNCTION):
            self.design_panel = DesignPanel(gui, None, server)
        with panel.add_tab("Touchdown", viser.Icon.PLANE_ARRIVAL):
            self.touchdown = TouchdownPanel(gui, None)
        with panel.add_tab("Basin", viser.Icon.GRID_DOTS):
            self.basin = BasinPanel(gui, lambda: self.scenario, defer=self.deferred.submit)
        with panel.add_tab("Map", viser.Icon.MAP):
            self.map_panel = MapPanel(gui, lambda: self.scenario, self._load_scenario)
        with panel.add_tab("Robustness", viser.Icon.SHIELD_CHECK):
            self.robustness = RobustnessPanel(gui, lambda: self.scenario,
                                              self._load_scenario)
        dock_panels(gui, panel)

        server.on_client_connect(self._client_connected)
        server.on_client_disconnect(self._client_left)
        self.worker = Worker(self._push, self._fail, self.status.busy, deadline_s=deadline_s,
                             preview=self._preview)
        self._opening_scenario = scenario
        if first is None and first_error is None:
            self.status.preparing(PREPARING)
        else:
            self.open_with(first, first_error, first_error_kind)

    # --- public API ---------------------------------------------------------------------

    @property
    def url(self) -> str:
        host = self.host
        if host in ("0.0.0.0", "::", ""):
            host = "127.0.0.1"
        if ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{self.port}"

    @property
    def scenario(self) -> Scenario:
        """The last valid scenario, as the controls show it."""
        return self.controls.scenario

    @property
    def current_run(self) -> Run | None:
        """The run on screen (the last good one after a failure)."""
        with self._state_lock:
            return self._current_run

    @property
    def last_error(self) -> str | None:
        """The refusal or failure message on screen; None once a newer result is shown."""
        with self._state_lock:
            return self._last_error

    @property
    def last_outcome(self) -> Outcome | None:
        with self._state_lock:
            return self._last_outcome

    def set_value(self, key: str, value: Any) -> bool:
        """Change one control (key as in ``controls.handles``, GUI units) like a user."""
        return self.controls.set_value(key, value)

    def set_scenario(self, scenario: Scenario) -> None:
        """Show a whole scenario in the controls and compute it."""
        self.controls.apply_scenario(scenario)

    def load_preset(self, name: str) -> None:
        """"paper-case1"/"paper-case2" or their labels "paper case 1"/"paper case 2"."""
        self.controls.load_preset(name)

    def reset(self) -> None:
        self.controls.reset()

    @property
    def pinned_run(self) -> Run | None:
        """The run pinned as the ghost, or None."""
        with self._state_lock:
            return self._pinned

    def pin(self) -> Run | None:
        """Pin the run on screen: ghost in the scene and the plots, metrics compared."""
        with self._view_lock:
            run = self.current_run
            if run is None:
                self.share.show_compare(None, None)
                return None
            self.scene.show_ghost(run)
            self.plots.set_ghost(run)
            with self._state_lock:
                self._pinned = run
            self.share.show_compare(run, run)
            self.playback.refresh()
            return run

    def unpin(self) -> None:
        """Remove the ghost and the comparison."""
        with self._view_lock:
            with self._state_lock:
                self._pinned = None
            self.scene.clear_ghost()
            self.plots.set_ghost(None)
            self.share.show_compare(None, None)

    def open_with(self, first: Run | None, error: str | None,
                  error_kind: str | None = "design") -> bool:
        """Show the opening result (or why there is none); False when a change made
        meanwhile has superseded it (its own result is shown instead)."""
        opening = Job(0, self._opening_scenario, time.perf_counter())
        try:
            # Under the view lock, so a change submitted meanwhile is pushed after this.
            with self._view_lock:
                if self.worker.generation > 0:
                    return False
                if first is not None:
                    self._push(Outcome(opening, run=first, timings=run_timings(first)))
                    self.worker.last_good = self.last_outcome  # put back after a failed push
                    # A page opened while preparing had nothing to frame its camera on.
                    for client in self.server.get_clients().values():
                        self._reframe(client)
                else:
                    self._fail(Outcome(opening, error=error, error_kind=error_kind))
                if self.worker.is_idle():  # the preparing bar; the worker owns it after
                    self.status.busy(False)
                return True
        finally:
            self._opened.set()

    def wait_opened(self, timeout: float | None = None) -> bool:
        """True once the opening result (or its failure) is on screen or superseded."""
        return self._opened.wait(timeout)

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """True once every submitted change has been computed and shown (or failed), the
        deferred views (the other tabs) included: they are brought up to date at once."""
        t0 = time.monotonic()
        if not self.worker.wait_idle(timeout):
            return False
        return self.deferred.wait_idle(max(timeout - (time.monotonic() - t0), 0.1))

    def stop(self) -> None:
        self.deferred.stop()
        self.playback.stop()
        self.basin.stop()
        self.map_panel.stop()
        self.robustness.stop()
        self.worker.stop()
        self.share.stop()
        self.server.stop()

    # --- wiring -------------------------------------------------------------------------

    def _changed(self, scenario: Scenario, _key: str) -> None:
        self.worker.submit(scenario)
        self.deferred.submit("share", self.share.show_code(scenario))
        self.basin.scenario_changed(scenario)
        self.deferred.submit("map", lambda: self.map_panel.scenario_changed(scenario))

    def _load_scenario(self, scenario: Scenario, reason: str) -> None:
        self.controls.apply_scenario(scenario, reason)

    def _refused(self, message: str) -> None:
        with self._state_lock:
            self._last_error = f"Refused: {message}"
        self.status.show_message(message, title="Refused:")

    def _client_connected(self, client: Any) -> None:
        framer = ClientFraming(self.scene, client)
        self._framers[client.client_id] = framer
        framer.start()

    def _reframe(self, client: Any) -> None:
        framer = self._framers.get(client.client_id)
        if framer is not None:
            framer.refresh()
        else:
            self.scene.frame_camera(client)

    def _client_left(self, client: Any) -> None:
        self._framers.pop(client.client_id, None)
        self.scene.client_framings.pop(client.client_id, None)
        self.scene.sent_framings.pop(client.client_id, None)
        self.map_panel.boards.forget(client.client_id)

    def _push(self, outcome: Outcome) -> None:
        """Hand a new run to every view (runs on the worker thread).

        What a change is waited for goes out first: the charts in a batch of their own
        (already sent by :meth:`_preview` while the metrics were computed, as a rule), then
        the scene and the timeline. The other tabs' views are deferred
        (:mod:`.deferred`): they follow once the changes pause.
        """
        run = outcome.run
        assert run is not None
        t0 = time.perf_counter()
        stage = StageClock()
        with self._view_lock:
            if self.plots.shows(run):
                self.plots.show(run)     # the preview sent them: only the run is swapped
            else:
                with stage("charts"), self.playback.held():
                    send_alone(self.server, lambda: self.plots.show(run))
            with stage("scene"):
                track = self.scene.show(run)
            with stage("playback"):
                self.playback.set_run(run, track)
            reset_view_to(self.server, self.scene.framing)
            with self._state_lock:
                self._current_run = run
                self._last_error = None
                self._last_outcome = outcome
                pinned = self._pinned
            if pinned is not None:
                with stage("compare"):
                    self.share.show_compare(pinned, run)
            with stage("defer"):
                self._defer_tabs(run, self._other_strategy(run))
        # the charts' hand-off before the metrics (Worker's preview) is part of the push
        early = float(outcome.timings.get("preview_ms", 0.0))
        if early:
            stage.ms["charts before the metrics"] = early
        outcome.timings["push_ms"] = 1e3 * (time.perf_counter() - t0) + early
        with stage("status"):
            self.status.show_result(run, outcome.timings)
        stage.record(outcome.timings)

    def _preview(self, outcome: Outcome) -> None:
        """The charts of a new run, before its metrics are computed (on the computation's
        thread, while it is the newest job): what a change is waited for goes out first."""
        run = outcome.run
        assert run is not None
        with self._view_lock, self.playback.held():
            send_alone(self.server, lambda: self.plots.show(run))

    def _defer_tabs(self, run: Run, other: Run | None) -> None:
        """The Phase, Design and Touchdown tabs follow ``run`` once the changes pause."""
        def phase() -> None:
            self.phase.show(run)
            self.phase_y.show(run)

        def design() -> None:
            if run.design is not self._shown_design:  # it changes on a re-solve only
                self.design_panel.show(run.design)
                self._shown_design = run.design

        self.deferred.submit("phase", phase)
        self.deferred.submit("design", design)
        self.deferred.submit("touchdown", lambda: self.touchdown.show(run, other))

    def _deferred_failed(self, name: str, exc: Exception) -> None:
        message = (f"the {DEFERRED_VIEWS.get(name, name)} could not show the new result "
                   f"({type(exc).__name__}: {exc}); it still shows the previous one.")
        with self._state_lock:
            self._last_error = f"Error: {message}"
        self.status.show_message(message, title="Error:")

    def _other_strategy(self, run: Run) -> Run | None:
        """The last run of the other strategy, if it differs from ``run`` in nothing else."""
        control = run.scenario.control
        self._by_strategy[control.landing] = run
        for landing, other in self._by_strategy.items():
            if landing != control.landing and other.scenario == run.scenario.replace(
                    control=dataclasses.replace(control, landing=landing)):
                return other
        return None

    def _fail(self, outcome: Outcome) -> None:
        kept = ("The last good result stays on screen." if self.current_run is not None
                else "There is no result to show yet.")
        prefix = ("No controller for this setting: " if outcome.error_kind == "design"
                  else "Error: ")
        message = f"{prefix}{outcome.error} {kept}"
        with self._state_lock:
            self._last_error = message
            self._last_outcome = outcome
        self.status.show_message(message)
        # A job dropped as out of date may have previewed its charts before this one
        # failed: the charts go back to the run on screen, as every other view shows it.
        good = self.current_run
        if good is not None and not self.plots.shows(good):
            with self._view_lock, self.playback.held():
                send_alone(self.server, lambda: self.plots.show(good))


def reset_view_to(server: viser.ViserServer, framing: Any) -> None:
    """Make ``framing`` (a :class:`CameraFraming`, or None: nothing) the pose that new
    clients start from and that "Reset View" returns to (viser's ``initial_camera``)."""
    initial = server.initial_camera
    # viser broadcasts every assignment, equal or not: only a new framing is sent
    if framing is not None and not (np.array_equal(initial.position, framing.position)
                                    and np.array_equal(initial.look_at, framing.look_at)):
        initial.position = framing.position
        initial.look_at = framing.look_at


def dock_panels(gui: Any, results: Any) -> None:
    """The page's layout: the main panel docked left at :data:`MAIN_PANEL_PX`, the
    ``results`` panel docked right at :data:`RESULTS_PANEL_PX` (the charts' width, hence
    what drawing them costs)."""
    gui.main_panel.dock_left()
    gui.main_panel.set_width(MAIN_PANEL_PX)
    results.dock_right()
    results.set_width(RESULTS_PANEL_PX)


def send_alone(server: viser.ViserServer, send: Callable[[], object]) -> None:
    """Send the messages of ``send()`` to the browsers in a websocket batch of their own.

    The browser applies a batch of GUI messages at once, but holds a batch that touches the
    3D scene until its next rendered frame (viser 1.1.1, client/src/messageQueue.ts); with
    software GL a frame takes ~100 ms, most of the keypress-to-plot latency. So the charts
    are not let into a batch with a pose of the timeline or the new trail. viser cuts a
    batch when its event loop next runs after ``flush()``: before and after ``send()``
    this waits until every connection has taken all that was queued into a batch
    (:func:`.viser_internals.wait_batched`; a fixed sleep was not enough on a loaded
    machine, where a pose queued just before slipped into the charts' batch). The caller
    holds back whatever else might send meanwhile (the dashboard: :meth:`Playback.held`).
    The viser internals this relies on are listed in :mod:`.viser_internals`.
    """
    server.flush()
    wait_batched(server, BATCH_CUT_S)
    send()
    server.flush()
    wait_batched(server, BATCH_CUT_S)


def _valid_deadline(value: Any) -> bool:
    """A worker deadline in [0.1, MAX_DEADLINE_S] s (NaN, bools and strings are not)."""
    return (not isinstance(value, bool) and isinstance(value, int | float)
            and 0.1 <= value <= MAX_DEADLINE_S)


def create_app(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
               scenario: Scenario | None = None, *,
               preset: str = "paper-case1",
               deadline_s: float | None = DEFAULT_DEADLINE_S,
               wait: bool = True) -> DashboardApp:
    """Start the viser server, build the dashboard and compute the first result.

    The first result is computed on a thread of its own, with no deadline (on a fresh
    install it compiles the closed loop); ``wait`` returns only once it is on screen.
    ``deadline_s``: how long the dashboard waits for each later computation before it
    abandons it and says so (None: for ever); see :mod:`.worker`. ``port=0`` lets the OS
    pick a free port. viser silently moves to the next port when the requested one is
    busy; ``app.port`` is the one actually used and a warning is logged.
    """
    if deadline_s is not None and not _valid_deadline(deadline_s):
        raise ScenarioError("deadline_s", deadline_s, DEADLINE_ALLOWED + " or None")
    if preset not in presets.names():
        raise ScenarioError("preset", preset, "must be one of " + ", ".join(presets.names()))
    if scenario is None:
        scenario = presets.get(preset)
    label = next(k for k, v in PRESET_LABELS.items() if v == preset)
    if not is_loopback(host):
        log.warning("the dashboard listens on %s, which is not loopback: anyone who can "
                    "reach this machine can open it and change its settings", host)
    # The opening computation starts first: compiling the closed loop on a fresh install
    # then overlaps the server's start and the construction of the views.
    built: list[DashboardApp] = []
    ready = threading.Event()

    def opening() -> None:
        first = _first_result(scenario)
        ready.wait()
        if built:
            try:
                built[0].open_with(*first)
            except Exception:  # e.g. the app was stopped meanwhile; the thread just ends
                log.exception("dashboard: showing the first result failed")

    threading.Thread(target=opening, name="dashboard-opening", daemon=True).start()
    try:
        server = viser.ViserServer(host=host, port=port, label="orbitland", verbose=False)
        try:
            app = DashboardApp(server, scenario, None, None, requested_port=port,
                               preset_label=label, deadline_s=deadline_s)
        except BaseException:  # Ctrl-C or a failure while building: leave no server
            server.stop()
            raise
        built.append(app)
    finally:
        ready.set()
    if port != 0 and app.port != port:
        log.warning("port %d is busy; using port %d instead: %s", port, app.port, app.url)
    if wait:
        app.wait_opened()
    return app


def _parser(prog: str = "python app.py") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=TITLE)
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="address to listen on (default 127.0.0.1, loopback only)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help="port (default 8080; the next free one if it is busy)")
    p.add_argument("--preset", default="paper-case1", choices=presets.names(),
                   help="scenario to open with")
    p.add_argument("--deadline", type=float, default=DEFAULT_DEADLINE_S, metavar="SECONDS",
                   help=f"abandon a computation after this long, with a message (default "
                        f"{DEFAULT_DEADLINE_S:g}; at most {MAX_DEADLINE_S:g})")
    return p


def main(argv: Sequence[str] | None = None, prog: str = "python app.py") -> int:
    """``python app.py``, ``orbitland dashboard`` (``prog``): serve until Ctrl-C.

    Returns 2 for a refused flag. Once serving, Ctrl-C (at any moment, the start
    included) ends the process itself with status 0 within :data:`.shutdown.STOP_BOUND_S`
    (see :mod:`.shutdown`): this function does not return then.
    """
    args = _parser(prog).parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if not 0 <= args.port <= 65535:
        print(f"--port {args.port}: must be in [0, 65535]", file=sys.stderr)
        return 2
    if not _valid_deadline(args.deadline):
        print(f"--deadline {args.deadline:g}: {DEADLINE_ALLOWED}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    app: DashboardApp | None = None
    try:
        # create_app logs (to stderr) a busy port and a host that is not loopback.
        app = create_app(args.host, args.port, preset=args.preset,
                         deadline_s=args.deadline, wait=False)
        print(f"orbitland dashboard: {app.url}  (Ctrl-C to stop)", flush=True)
        app.wait_opened()
        print(f"orbitland dashboard: {FIRST_RESULT_MARK} "
              f"({time.perf_counter() - t0:.1f} s after the start of main)", flush=True)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        shutdown.arm_backstop()
        print("stopping", flush=True)
        if app is not None:
            shutdown.stop_within(app.stop)
        shutdown.end_process(0)
    finally:  # an exception other than Ctrl-C: stop, then let it propagate
        if app is not None:
            shutdown.stop_within(app.stop)
    return 0
