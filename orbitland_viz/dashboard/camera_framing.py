"""Each browser's camera framed on the landing for its own 3D view, until its user moves it.

viser 1.1.1 reports a client's camera with the size of its canvas, at three moments:
- the report it connects the client on, sent as the page mounts, before the dashboard's
  panels are docked: the canvas is then the whole window;
- a report from the canvas's resize observer once the panels are docked: the window
  between them, the view the user will look at;
- a report after every change of the camera, the dashboard's own framings included.

The connect handler may be registered after the first of them has gone by, so no single
report can be trusted to be the docked view's. :class:`ClientFraming` frames the client at
once and again on every report of a new size, so it ends up framed for the docked view
whichever reports it saw. It stops for good at the first report whose position is none it
sent nor where the camera started (the user moved the camera, or the camera follows the
deck), or once something else framed the client (a result ready after the page opened,
a test harness framing for its screenshot).
"""

from __future__ import annotations

import logging
import threading
from typing import Any

import numpy as np

from .scene import SceneView

log = logging.getLogger(__name__)

#: How far a reported camera may lie from a position the dashboard sent and still be it
#: (m): the report comes back through three.js's Z-up transform, exact to ~1e-15 m; any
#: drag, zoom or pan moves it by millimetres at least.
SAME_POSITION_M = 1e-5
#: The narrowest view framed for (px); a report of a collapsed canvas frames as this wide.
MIN_VIEW_PX = 200


def view_aspect(width: int, height: int) -> float:
    """Width/height of a 3D view reported as ``width`` × ``height`` px (the canvas)."""
    return max(width, MIN_VIEW_PX) / max(height, 1)


def reported_size(camera: Any) -> tuple[int, int] | None:
    """The canvas size of the camera's last report; None before any report."""
    try:
        width, height = int(camera.image_width), int(camera.image_height)
    except Exception:        # a handle that raises before the first report
        return None
    return (width, height) if width > 0 and height > 0 else None


def reported_position(camera: Any) -> np.ndarray | None:
    """The camera position of the last report; None before any report."""
    try:
        position = np.asarray(camera.position, dtype=float)
    except Exception:
        return None
    return position if position.shape == (3,) and np.isfinite(position).all() else None


class ClientFraming:
    """The framing of one client's camera (see the module doc); :meth:`start` it."""

    def __init__(self, scene: SceneView, client: Any) -> None:
        self.scene = scene
        self.client = client
        #: the size framed for last, and every position this client was sent or started at
        self.size: tuple[int, int] | None = None
        self.known: list[np.ndarray] = []
        self.sent: Any = None
        #: the user has the camera (or something else framed it): never frame it again
        self.released = False
        self._lock = threading.Lock()

    def start(self) -> None:
        """Frame now, on the report the client connected with, and on each later one."""
        start = reported_position(self.client.camera)
        if start is not None:
            self.known.append(start)
        self.client.camera.on_update(self.on_report)
        self.on_report(self.client.camera)

    def on_report(self, camera: Any) -> None:
        """viser's camera callback: frame again for a new size, or let go for good."""
        try:
            with self._lock, self.scene.framing_lock:
                if self.released or self._taken(camera):
                    self.released = True
                    return
                size = reported_size(camera)
                if size is None:
                    if self.sent is None:
                        self._frame(None)
                elif size != self.size:
                    self._frame(size)
        except Exception:
            log.exception("dashboard: framing the camera failed")

    def refresh(self) -> None:
        """Frame for the last reported size again (a new scene to frame), unless let go."""
        with self._lock, self.scene.framing_lock:
            if not self.released:
                self._frame(reported_size(self.client.camera))

    def _taken(self, camera: Any) -> bool:
        """The user moved the camera, or something else framed this client since."""
        if self.scene.sent_framings.get(self.client.client_id) is not self.sent:
            return True
        position = reported_position(camera)
        return position is not None and bool(self.known) and not any(
            np.allclose(position, p, rtol=0.0, atol=SAME_POSITION_M) for p in self.known)

    def _frame(self, size: tuple[int, int] | None) -> None:
        aspect = None if size is None else view_aspect(*size)
        framing = self.scene.frame_camera(self.client, aspect)
        if framing is None:          # no run on screen yet: :meth:`refresh` frames it
            return
        self.sent = framing
        self.known.append(np.asarray(framing.position, dtype=float))
        if size is not None:
            self.size = size
            # what the client keeps until its user moves it (orbitland_viz.testing waits)
            self.scene.client_framings[self.client.client_id] = framing
