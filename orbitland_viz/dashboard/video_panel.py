"""Share → "Download video": the run on screen as an MP4, rendered in the background.

The video is :func:`orbitland_viz.video.render` of the current run at the command's
defaults (1280×720, 30 fps, 4× speed, time and verdict overlay): ~450 frames for the
paper's 60 s task, 20-40 s on this machine. It renders on a thread of its own, with a
progress bar and a Cancel button; the file is written to a private temporary folder,
sent to the browser that asked under a fixed name, and removed. One render at a time;
a failure is shown in the panel and leaves the dashboard as it was.
"""

from __future__ import annotations

import logging
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import viser

from .. import video
from ..pipeline import Run

log = logging.getLogger(__name__)

#: The download's file name: fixed here, never from user input.
VIDEO_NAME = "orbitland_landing.mp4"
SETTINGS = video.VideoSettings()


class VideoPanel:
    """The button, its progress bar, Cancel and a one-line note."""

    def __init__(self, gui: Any, *, get_run: Callable[[], Run | None],
                 send: Callable[[Any, str, bytes], bool]) -> None:
        self._get_run = get_run
        self._send = send
        self._lock = threading.Lock()
        self._cancel: threading.Event | None = None
        self.thread: threading.Thread | None = None
        #: What the render is asked for (tests shorten it).
        self.settings = SETTINGS
        self.button = gui.add_button(
            "Download video (MP4)", icon=viser.Icon.VIDEO,
            hint=f"The 3D scene of this run as a {SETTINGS.width}×{SETTINGS.height} MP4 "
                 f"at {SETTINGS.fps:g} fps and {SETTINGS.speed:g}× speed, with the time and "
                 f"the verdict, for slides. Rendered here in the background (about half a "
                 f"minute); `orbitland video` sets size, speed, span and a chart.")
        self.progress = gui.add_progress_bar(0.0, animated=False, visible=False)
        self.cancel_button = gui.add_button("Cancel video", icon=viser.Icon.X,
                                            visible=False, color="red")
        self.note = gui.add_markdown("", visible=False)
        self.button.on_click(lambda e: self.start(e.client))
        self.cancel_button.on_click(lambda _e: self.cancel())

    def _say(self, text: str) -> None:
        self.note.content = text
        self.note.visible = bool(text)

    @property
    def busy(self) -> bool:
        with self._lock:
            return self._cancel is not None

    def start(self, client: Any) -> threading.Thread | None:
        """Render the run on screen for ``client``; None when one is already rendering
        or there is no run."""
        run = self._get_run()
        if run is None:
            self._say("There is no result to make a video of yet.")
            return None
        with self._lock:
            if self._cancel is not None:
                self._say("A video is already being rendered; Cancel it first.")
                return None
            cancel = self._cancel = threading.Event()
        self.progress.value = 0.0
        self.progress.visible = True
        self.cancel_button.visible = True
        self.button.disabled = True
        self._say("Rendering the video…")
        self.thread = threading.Thread(target=self._job, args=(run, client, cancel),
                                       daemon=True, name="dashboard-video")
        self.thread.start()
        return self.thread

    def cancel(self) -> None:
        with self._lock:
            if self._cancel is not None:
                self._cancel.set()

    def _job(self, run: Run, client: Any, cancel: threading.Event) -> None:
        shown = [-1]

        def progress(done: int, total: int) -> None:
            pct = 100 * done // total
            if pct != shown[0]:     # a message per percent, not per frame
                shown[0] = pct
                self.progress.value = float(pct)
                self._say(f"Rendering the video… {done}/{total} frames")

        try:
            with tempfile.TemporaryDirectory(prefix="orbitland-video-") as tmp:
                path = Path(tmp) / VIDEO_NAME
                res = video.render(run, path, self.settings, progress=progress,
                                   cancel=cancel)
                data = path.read_bytes()
            if client is None or not self._send(client, VIDEO_NAME, data):
                self._say(f"Sending `{VIDEO_NAME}` failed; is the page still open?")
            else:
                self._say(f"Sent `{VIDEO_NAME}`: {res.frames} frames, "
                          f"{res.frames / self.settings.fps:.1f} s of video "
                          f"({len(data) / 1e6:.1f} MB), rendered in {res.seconds:.0f} s.")
        except video.Cancelled as exc:
            self._say(f"Video cancelled ({exc}).")
        except Exception as exc:
            log.exception("dashboard: rendering the video failed")
            self._say(f"The video failed: {type(exc).__name__}: {exc}")
        finally:
            with self._lock:
                self._cancel = None
            self.progress.visible = False
            self.cancel_button.visible = False
            self.button.disabled = False

    def stop(self) -> None:
        self.cancel()
