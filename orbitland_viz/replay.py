"""A standalone HTML replay of a run: one file that plays the 3D landing from ``file://``.

viser records scenes: :meth:`viser.ViserServer.get_scene_serializer` snapshots the scene
and then records every scene message, :meth:`insert_sleep` advances the recording's
clock, and :meth:`as_html` embeds the recording (zstd-compressed, base64) in viser's
single-file client, which then offers play, pause and a time scrubber with no server and
no network. The GUI panel is not part of a recording.

:func:`export_html` starts a private viser server on 127.0.0.1 with an OS-assigned port
(port 0; no browser ever connects to it), draws the run with the dashboard's own
:class:`~orbitland_viz.dashboard.scene.SceneView` (so the replay shows exactly the
dashboard's scene: the same nodes, meshes, colours, z-up mapping and camera framing),
then moves the vehicle and the platform through the run at ``fps`` frames per second of
simulated time (the run is decimated: the frame at time k/fps shows the last sample at
or before it), and stops the server.

:func:`recorded_messages` decodes the recording inside such a file again (for tests and
for checking a file someone sent).
"""

from __future__ import annotations

import base64
import contextlib
import io
import re
from pathlib import Path
from typing import Any

import numpy as np

from .pipeline import Run

__all__ = [
    "DEFAULT_FPS",
    "MAX_FRAMES",
    "export_html",
    "playback_indices",
    "recorded_messages",
]

#: Frames per second of simulated time (20-30 play smoothly; 25 keeps files small).
DEFAULT_FPS = 25.0
#: Upper bound on recorded frames (a 600 s run at 25 fps is 15001 frames, ~2 MB).
MAX_FRAMES = 20_000

_EMBED = re.compile(r'window\.__VISER_EMBED_DATA__="([A-Za-z0-9+/=]*)"')


def playback_indices(t: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame times ``t0 + k/fps`` up to the run's end and the sample shown at each.

    Returns ``(times, indices)``; ``indices[k]`` is the last sample at or before
    ``times[k]``. The last frame is the run's last sample, even off the fps grid.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError("t must be a non-empty 1-D array")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    t0, t1 = float(t[0]), float(t[-1])
    n = int(np.floor((t1 - t0) * fps + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise ValueError(f"{n} frames at {fps:g} fps exceed MAX_FRAMES = {MAX_FRAMES}; "
                         f"lower fps")
    times = t0 + np.arange(n) / fps
    if times[-1] < t1:
        times = np.append(times, t1)
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 1)
    return times, idx


def export_html(run: Run, path: str | Path | None = None, *, fps: float = DEFAULT_FPS,
                speed: float = 1.0, dark_mode: bool = False) -> str:
    """The replay of ``run`` as one self-contained HTML document; written to ``path`` too.

    ``fps`` frames per second of simulated time; ``speed`` > 1 plays faster than real
    time (the recording's clock runs ``1/speed`` s per simulated second). Returns the
    HTML text (about 1 MB: viser's client plus the recording), e.g. for a download
    button. Takes ~1-2 s for a 60 s run.
    """
    if not isinstance(run, Run):
        raise TypeError(f"run must be an orbitland_viz Run, got {type(run).__name__}")
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be positive, got {speed}")
    out = None if path is None else Path(path)
    if out is not None and not out.parent.is_dir():
        raise FileNotFoundError(f"output folder not found: {out.parent}")
    times, idx = playback_indices(run.t, fps)
    html = _record(run, times, idx, speed, dark_mode)
    if out is not None:
        out.write_text(html, encoding="utf-8")
    return html


def _record(run: Run, times: np.ndarray, idx: np.ndarray, speed: float,
            dark_mode: bool) -> str:
    import viser

    from .dashboard.scene import SceneView

    # viser prints a banner and "Server stopped" with rich; keep library calls quiet.
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, label="orbitland replay",
                                   verbose=False)
    try:
        view = SceneView(server)
        track = view.show(run)
        framing = view.framing
        if framing is not None:
            server.initial_camera.up_direction = framing.up
            server.initial_camera.position = framing.position
            server.initial_camera.look_at = framing.look_at
        view.set_pose(track, int(idx[0]))
        serializer = server.get_scene_serializer()  # snapshot: nodes, camera, first pose
        for k in range(1, len(idx)):
            serializer.insert_sleep(float(times[k] - times[k - 1]) / speed)
            view.set_pose(track, int(idx[k]))
        return serializer.as_html(dark_mode=dark_mode)
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def recorded_messages(html: str) -> dict[str, Any]:
    """Decode the recording embedded in an :func:`export_html` file.

    Returns viser's payload: ``durationSeconds``, ``viserVersion``,
    ``binaryBufferLengths`` and ``messages``, a list of ``(time, message dict)`` whose
    dicts carry their ``"type"`` (e.g. ``"SetPositionMessage"``) and fields.
    """
    import msgspec
    import zstandard

    m = _EMBED.search(html)
    if m is None:
        raise ValueError("no viser recording (window.__VISER_EMBED_DATA__) in this HTML")
    blob = base64.b64decode(m.group(1))
    inner_size = int.from_bytes(blob[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(blob[8:], max_output_size=inner_size)
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8:8 + n])
