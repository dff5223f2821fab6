"""The timeline: play, pause, scrub, speed and loop, shared by every connected client.

There is one playback thread on the server and one playback state. Every browser that is
connected sees the same time, and anyone's play, pause, scrub or speed change applies to
all of them — the dashboard is a shared demo (a teacher drives, the class watches), not a
set of private views. The setup controls and the results are shared the same way.

Each tick (``RATE_HZ``, 30 Hz) sends only what moves: the quadrotor's and the platform's
poses, and at ``READOUT_HZ`` (and at once on a seek or a pause) a short readout (t, x, ẋ,
altitude, I and the errors y1…y4), all in one ``server.atomic()`` batch. The scrub
slider follows at a lower rate (``SLIDER_HZ``). Whole plot traces are never re-sent
during playback; that keeps the traffic at a few kB/s per client (see
``benchmarks/bench_dashboard.py``).

Playback time is wall-clock time multiplied by the speed, so 1x is real time whatever the
tick rate. It starts playing, in a loop, when the server starts.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Iterator
from typing import Any

import viser

from ..pipeline import Run
from . import viser_internals
from .scene import PoseTrack, SceneView

log = logging.getLogger(__name__)

RATE_HZ = 30.0
READOUT_HZ = 10.0
SLIDER_HZ = 4.0
SPEED_MIN, SPEED_MAX = 0.25, 4.0


#: The readout's box: CSS containment at a fixed height, so that its table, redrawn at
#: READOUT_HZ while playing, is laid out and painted on its own. Without it each redraw
#: re-laid out the panel below it (the whole Setup panel): ~55-120 ms more per change and
#: 1-2 frames/s fewer while playing with SwiftShader (docs/browser_tests.md, fourth pass).
READOUT_BOX = '<div style="contain: strict; height: 7.8em; overflow: auto">'


def in_readout_box(markdown: str) -> str:
    """``markdown`` inside :data:`READOUT_BOX` (the blank lines let it parse as markdown)."""
    return f"{READOUT_BOX}\n\n{markdown}\n\n</div>"


def readout_text(run: Run, i: int) -> str:
    """The numbers at sample ``i`` as a small table (altitude = −z, ERRATA 10), in
    :data:`READOUT_BOX`."""
    s, z = run.state[i], run.zeta[i]
    return in_readout_box(
        f"| t = {run.t[i]:.2f} s | altitude = {-s[2]:.3f} m |\n|---|---|\n"
        f"| x = {s[0]:+.3f} m | λ* = {run.platform_x[i]:+.3f} m |\n"
        f"| ẋ = {s[6]:+.3f} m/s | I = {z[0]:+.2e} m²/s² |\n"
        f"| y1 = {z[1]:+.2e} m | y2 = {z[2]:+.2e} rad |\n"
        f"| y3 = {z[3]:+.2e} rad | y4 = {z[4]:+.2e} rad |"
    )


class Playback:
    """The shared timeline and its thread; :meth:`seek` renders synchronously."""

    def __init__(self, server: Any, scene: SceneView, *, rate_hz: float = RATE_HZ,
                 slider_hz: float = SLIDER_HZ) -> None:
        self.server = server
        self.scene = scene
        self.rate_hz = rate_hz
        self.slider_hz = slider_hz
        self._lock = threading.RLock()
        self._local = threading.local()
        self._run: Run | None = None
        self._track: PoseTrack | None = None
        self._time = 0.0
        self._playing = True
        self._speed = 1.0
        self._loop = True
        self._last_index = -1
        self._readout_index = -1
        self._last_readout = 0.0
        self._last_slider = 0.0
        self._last_tick = time.monotonic()
        self.ticks = 0
        self._stop = threading.Event()
        #: frames cut short by viser's Event.set() race (viser_internals.is_push_race)
        self.push_races = 0

        gui = server.gui
        self.play_button = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE,
                                          hint="Play or pause the shared timeline.")
        self.scrub = gui.add_slider("time (s)", min=0.0, max=1.0, step=0.01,
                                    initial_value=0.0, hint="Scrub the timeline.")
        self.speed_slider = gui.add_slider(
            "speed (×)", min=SPEED_MIN, max=SPEED_MAX, step=0.25, initial_value=1.0,
            marks=((0.25, "¼"), (1.0, "1"), (2.0, "2"), (3.0, "3"), (4.0, "4")))
        self.loop_box = gui.add_checkbox("loop", True, hint="Start again at the end.")
        self.follow_box = gui.add_checkbox(
            "camera follows the deck", False,
            hint="Move every viewer's camera with the plate (a ship's deck moves metres): "
                 "the view keeps its angle and distance to the deck.")
        self.readout = gui.add_markdown(in_readout_box("`t = —`"))
        self.play_button.on_click(lambda _e: self.toggle())
        self.scrub.on_update(self._scrubbed)
        self.speed_slider.on_update(lambda e: self.set_speed(e.target.value))
        self.loop_box.on_update(lambda e: self.set_loop(e.target.value))
        self.follow_box.on_update(lambda e: scene.follow_deck(bool(e.target.value)))
        self._thread = threading.Thread(target=self._tick_loop, name="dashboard-playback",
                                        daemon=True)
        self._thread.start()

    # --- state --------------------------------------------------------------------------

    @property
    def time(self) -> float:
        with self._lock:
            return self._time

    @property
    def playing(self) -> bool:
        with self._lock:
            return self._playing

    @property
    def speed(self) -> float:
        with self._lock:
            return self._speed

    @property
    def loop(self) -> bool:
        with self._lock:
            return self._loop

    @property
    def index(self) -> int:
        """The sample shown now (−1 before the first run)."""
        with self._lock:
            return self._last_index

    def set_run(self, run: Run, track: PoseTrack) -> None:
        """Swap in a new result, keeping the playback time (clamped to its duration)."""
        with self._lock:
            self._run, self._track = run, track
            end = track.end
            self._time = min(max(self._time, 0.0), end)
            self._internal(lambda: self._set_scrub_range(end))
            self._last_index = self._readout_index = -1
            self._render_locked(force_slider=True)

    def _set_scrub_range(self, end: float) -> None:
        if self.scrub.value > end:
            self.scrub.value = end
        self.scrub.max = max(end, 0.01)

    def play(self) -> None:
        with self._lock:
            if self._track is not None and self._time >= self._track.end:
                self._time = 0.0  # play at the end starts over
            self._playing = True
            self._last_tick = time.monotonic()
            self.play_button.label, self.play_button.icon = "Pause", viser.Icon.PLAYER_PAUSE

    def pause(self) -> None:
        with self._lock:
            self._playing = False
            self.play_button.label, self.play_button.icon = "Play", viser.Icon.PLAYER_PLAY
            self._render_locked(force_slider=True)

    def toggle(self) -> None:
        with self._lock:
            if self._playing:
                self.pause()
            else:
                self.play()

    def seek(self, t: float) -> None:
        """Jump to playback time ``t`` (s) and show it now, on every client."""
        with self._lock:
            end = self._track.end if self._track is not None else 0.0
            self._time = min(max(float(t), 0.0), end)
            self._last_tick = time.monotonic()
            self._render_locked(force_slider=True)

    def refresh(self) -> None:
        """Send the poses at the current time again (e.g. after a ghost was pinned)."""
        with self._lock:
            self._last_index = self._readout_index = -1
            self._render_locked(force_slider=True)

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self._speed = min(max(float(speed), SPEED_MIN), SPEED_MAX)
            if self.speed_slider.value != self._speed:
                self._internal(lambda: setattr(self.speed_slider, "value", self._speed))

    def set_loop(self, loop: bool) -> None:
        with self._lock:
            self._loop = bool(loop)
            if self.loop_box.value != self._loop:
                self._internal(lambda: setattr(self.loop_box, "value", self._loop))

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        """No frame of the timeline goes out inside this block (it waits, then resumes)."""
        with self._lock:
            yield

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    # --- internals ----------------------------------------------------------------------

    def _internal(self, fn: Any) -> None:
        """Run a server-side GUI assignment whose synchronous callbacks must be ignored."""
        self._local.internal = True
        try:
            fn()
        finally:
            self._local.internal = False

    def _scrubbed(self, event: Any) -> None:
        if getattr(self._local, "internal", False):
            return
        self.seek(event.target.value)

    def _render_locked(self, *, force_slider: bool = False) -> None:
        track, run = self._track, self._run
        if track is None or run is None:
            return
        i = track.index_at(self._time)
        now = time.monotonic()
        with self.server.atomic():
            if i != self._last_index:
                self.scene.set_pose(track, i)
                self._last_index = i
            # Numbers are read, not watched: 10 updates a second is as fast as they can be
            # read, and each one re-renders a markdown table in every browser. A seek or
            # a pause shows the exact sample at once.
            if i != self._readout_index and (
                    force_slider or now - self._last_readout >= 1.0 / READOUT_HZ):
                self.readout.content = readout_text(run, i)
                self._readout_index = i
                self._last_readout = now
            if force_slider or now - self._last_slider >= 1.0 / self.slider_hz:
                value = round(self._time, 2)
                if self.scrub.value != value:
                    self._internal(lambda: setattr(self.scrub, "value", value))
                self._last_slider = now

    def _advance_locked(self) -> None:
        now = time.monotonic()
        dt = now - self._last_tick
        self._last_tick = now
        if not self._playing or self._track is None:
            return
        end = self._track.end
        self._time += dt * self._speed
        if self._time > end:
            if self._loop:
                self._time = 0.0
            else:
                self._time = end
                self._playing = False
                self.play_button.label, self.play_button.icon = ("Play",
                                                                 viser.Icon.PLAYER_PLAY)
        self._render_locked(force_slider=not self._playing)
        self.ticks += 1

    def _tick_loop(self) -> None:
        period = 1.0 / self.rate_hz
        next_tick = time.monotonic()
        while not self._stop.is_set():
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay < -period:  # fell behind (a long push): do not try to catch up
                next_tick = time.monotonic()
                delay = 0.0
            if self._stop.wait(max(delay, 0.0)):
                return
            try:
                with self._lock:
                    self._advance_locked()
            except RuntimeError as exc:
                if not viser_internals.is_push_race(exc):
                    log.exception("dashboard playback: a frame failed")
                else:           # viser's thread race: the pose is queued, the next one wakes
                    self.push_races += 1
                    log.warning("dashboard playback: viser's Event.set() race while a "
                                "client connected or left (%d so far); the frame's poses "
                                "are queued, the next frame goes on", self.push_races)
            except Exception:  # the timeline must keep running after a bad frame
                log.exception("dashboard playback: a frame failed")
