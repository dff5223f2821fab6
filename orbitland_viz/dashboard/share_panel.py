"""The Share folder: downloads, loading a configuration, configuration codes, compare.

What it offers (issue 6), each with a plain label:

- **Downloads** of the run on screen, sent to the browser that asked: the standalone
  HTML replay (:func:`orbitland_viz.replay.export_html`, a few seconds: built on a
  background thread while a progress bar shows), the trajectories as CSV
  (``Run.csv_text()``, the metrics as ``#`` lines on top), the run summary as JSON, and
  the configuration as JSON (:func:`orbitland_viz.share.scenario_json`).
- **Load a configuration** through an upload: JSON only, at most
  :data:`MAX_UPLOAD_BYTES`, validated by :func:`orbitland_viz.share.load_json`; a refusal
  is shown in the status panel and the last good result stays on screen.
- **Configuration code**: the short code of :func:`orbitland_viz.share.encode` to copy,
  and a field to paste one (or a whole ``?config=`` link) with an Apply button. viser
  does not give the server the page's address, so links are not read when a page opens.
- **Compare with a pinned run**: Pin keeps the run on screen as a ghost (translucent
  quadrotor and faded trail in the 3D scene, dashed traces in the plots) and shows the
  difference of the key metrics (:func:`orbitland_viz.compare.metric_diff`) against
  every later run; Unpin removes it. The pin itself is done by the app
  (:meth:`~.app.DashboardApp.pin`), which owns the views.

Security (issue 8): download file names are constants of this module, never taken from
the user; an uploaded file's name is only displayed, and refused if it holds a path
separator or ``..``; uploads are parsed as JSON text, never executed or unpickled.
viser 1.1.1 has no size limit for uploads, so :func:`cap_uploads` drops an oversized
transfer as soon as it announces its size (or outgrows it), before it is buffered.
"""

from __future__ import annotations

import json
import logging
import re
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import viser

from .. import compare, replay, share
from ..pipeline import Run
from ..scenario import MAX_JSON_BYTES, Scenario, ScenarioError
from . import viser_internals
from .video_panel import VIDEO_NAME, VideoPanel

log = logging.getLogger(__name__)

#: File names of the downloads: fixed here, never from user input.
REPLAY_NAME = "replay.html"
CSV_NAME = "orbitland_run.csv"
SUMMARY_NAME = "orbitland_summary.json"
CONFIG_NAME = "orbitland_config.json"
DOWNLOAD_NAMES = (REPLAY_NAME, CSV_NAME, SUMMARY_NAME, CONFIG_NAME, VIDEO_NAME)

#: Largest configuration file accepted (the same cap as share.load_json).
MAX_UPLOAD_BYTES = MAX_JSON_BYTES
#: Longest uploaded file name accepted (it is only displayed).
MAX_NAME_CHARS = 255

CODE_HINT = (
    "Copy this code to reproduce the whole configuration: paste it below (here or in "
    "another dashboard) and press Apply. It holds only what differs from the defaults."
)
LINK_NOTE = (
    "<small>A link `…/?config=<code>` (as `orbitland` prints) is not read when the page "
    "opens: viser does not give the server the page's address. Paste the code, or the "
    "whole link, into the field below.</small>"
)
NO_PIN = (
    "*Nothing pinned.* **Pin current run** keeps it on screen as a ghost — a "
    "translucent quadrotor and a faded trail in the 3D view, dashed traces in the "
    "plots — and compares every later run with it."
)

_NAME_BAD = re.compile(r"[/\\\x00-\x1f\x7f]")
_MD_SAFE = re.compile(r"[^A-Za-z0-9 ._()+-]")


def check_upload_name(name: str) -> str:
    """``name`` if it is a plain file name; ScenarioError for a path or control chars.

    The name is never used as a path; refusing separators and ``..`` keeps it that way.
    """
    if not isinstance(name, str) or len(name) > MAX_NAME_CHARS:
        raise ScenarioError("file name", name, f"must be text of at most {MAX_NAME_CHARS} "
                            "characters")
    if _NAME_BAD.search(name) or ".." in name:
        raise ScenarioError("file name", name, "must be a plain file name, without path "
                            "separators, '..' or control characters")
    return name


def shown_name(name: str) -> str:
    """A file name as it may appear in Markdown (letters, digits and . _ - ( ) +)."""
    return _MD_SAFE.sub("_", name)[:80] or "file"


def config_json_bytes(scenario: Scenario) -> bytes:
    return share.scenario_json(scenario).encode("utf-8")


def summary_json_bytes(run: Run) -> bytes:
    return json.dumps(run.summary(), indent=2, default=str).encode("utf-8")


def compare_text(pinned: Run | None, current: Run | None) -> str:
    """The Compare folder's Markdown: the pinned run and the metric differences."""
    if pinned is None:
        return NO_PIN
    head = (f"**A (pinned):** {pinned.metrics.verdict}  \n"
            f"<small>code `{share.encode(pinned.scenario)}`</small>\n\n")
    if current is None:
        return head + "*No current run yet.*"
    rows = compare.metric_diff(pinned, current)
    return head + compare.markdown_table(rows, labels=("A (pinned)", "B (current)"))


def cap_uploads(server: Any, button: Any, max_bytes: int,
                on_refused: Callable[[int, Any], None]) -> bool:
    """Drop uploads to ``button`` larger than ``max_bytes`` before viser buffers them.

    viser 1.1.1 has no upload size option and buffers every part it is sent. This adds
    two message handlers after viser's own: one forgets a transfer that announces more
    than ``max_bytes`` (its parts are then ignored), one forgets a transfer whose parts
    outgrow the cap. The uploading browser is then told the transfer is over (else its
    upload button stays disabled, waiting for acknowledgements that never come), and
    ``on_refused(size, client)`` is called on a separate thread. Uses viser internals
    (listed in :mod:`.viser_internals`); returns False and leaves viser alone when they
    are not there (the upload callback checks the size too).
    """
    from viser import _messages

    try:
        ws, states, uuid = viser_internals.upload_hooks(server, button)
    except viser_internals.UnsupportedViserError as exc:
        log.warning("dashboard: cannot cap upload sizes: %s", exc)
        return False

    def release(client_id: Any, transfer: str, size: int) -> None:
        client = server.get_clients().get(client_id)
        if client is not None:
            try:
                viser_internals.queue_to_client(client, _messages.FileTransferPartAck(
                    source_component_uuid=uuid, transfer_uuid=transfer,
                    transferred_bytes=size, total_bytes=size))
            except Exception:
                log.exception("dashboard: releasing a refused upload failed")
        on_refused(size, client)

    def refuse(client_id: Any, transfer: str, size: int) -> None:
        threading.Thread(target=release, args=(client_id, transfer, size), daemon=True,
                         name="dashboard-upload-refusal").start()

    def on_start(client_id: Any, message: Any) -> None:
        if message.source_component_uuid != uuid:
            return
        too_big = (message.size_bytes > max_bytes
                   or message.part_count > max_bytes // 1024 + 2)
        if too_big and states.pop(message.transfer_uuid, None) is not None:
            refuse(client_id, message.transfer_uuid, int(message.size_bytes))

    def on_part(client_id: Any, message: Any) -> None:
        if message.source_component_uuid != uuid:
            return
        state = states.get(message.transfer_uuid)
        if state is not None and state["transferred_bytes"] > max_bytes:
            states.pop(message.transfer_uuid, None)
            refuse(client_id, message.transfer_uuid, int(state["total_bytes"]))

    ws.register_handler(_messages.FileTransferStartUpload, on_start)
    ws.register_handler(_messages.FileTransferPart, on_part)
    return True


def send_download(client: Any, name: str, content: bytes) -> bool:
    """Have ``client``'s browser save ``content`` as ``name`` (a fixed name, never the
    user's); False, logged, when it cannot be sent (the page may have gone away)."""
    try:
        client.send_file_download(name, content, save_immediately=True)
    except Exception:
        log.exception("dashboard: sending %s failed", name)
        return False
    return True


def offer_download(client: Any, name: str, data: bytes | None) -> bytes | None:
    """:func:`send_download` of a map's ``data`` (None: no map yet): the bytes sent, or
    None when there was nothing to send, no client or the sending failed."""
    if data is None or client is None or not send_download(client, name, data):
        return None
    return data


class SharePanel:
    """The Share folder's widgets and handlers.

    ``get_run()`` is the run on screen, ``get_scenario()`` the controls' scenario,
    ``apply(scenario, reason)`` shows and computes a scenario, ``refuse(message)`` shows a
    refusal, ``pin()``/``unpin()`` pin and unpin the current run.
    """

    def __init__(self, gui: Any, server: Any, *, get_run: Callable[[], Run | None],
                 get_scenario: Callable[[], Scenario],
                 apply: Callable[[Scenario, str], None],
                 refuse: Callable[[str], None],
                 pin: Callable[[], None], unpin: Callable[[], None]) -> None:
        self.server = server
        self._get_run = get_run
        self._get_scenario = get_scenario
        self._apply = apply
        self._refuse = refuse
        self._lock = threading.Lock()
        self._local = threading.local()
        self._executor = ThreadPoolExecutor(max_workers=1,
                                            thread_name_prefix="dashboard-export")
        self._pending_exports = 0
        self._replay_pending = False
        #: Frames per second of simulated time in the HTML replay (tests lower it).
        self.replay_fps = replay.DEFAULT_FPS
        self._code = share.encode(get_scenario())

        gui.add_markdown("<small>Files of the run on screen, for this browser. Their names "
                         "are fixed: " + ", ".join(f"`{n}`" for n in DOWNLOAD_NAMES)
                         + ".</small>")
        self.replay_button = gui.add_button(
            "Download HTML replay", icon=viser.Icon.MOVIE,
            hint="One self-contained file that plays this run's 3D landing offline "
                 "(takes a few seconds to build).")
        self.video = VideoPanel(gui, get_run=get_run, send=send_download)
        self.csv_button = gui.add_button(
            "Download trajectories (CSV)", icon=viser.Icon.TABLE_EXPORT,
            hint="Every sample of t, the state, ζ, the inputs, λ*(t) and z*; the metrics "
                 "as # comment lines on top.")
        self.summary_button = gui.add_button(
            "Download run summary (JSON)", icon=viser.Icon.FILE_ANALYTICS,
            hint="Status, metrics, design diagnostics, timings and the configuration.")
        self.config_button = gui.add_button(
            "Download configuration (JSON)", icon=viser.Icon.DOWNLOAD,
            hint="Every field of the configuration; load it again with the button below.")
        self.upload_button = gui.add_upload_button(
            "Load configuration (JSON)", icon=viser.Icon.UPLOAD,
            mime_type="application/json,.json",
            hint=f"A configuration (or run summary) JSON file of at most "
                 f"{MAX_UPLOAD_BYTES // 1024} KiB. It is validated; if it is refused, "
                 f"the last good result stays.")
        self.progress = gui.add_progress_bar(100.0, animated=True, visible=False)
        self.note = gui.add_markdown("", visible=False)

        with gui.add_folder("Configuration code", expand_by_default=False):
            self.code_text = gui.add_text("Code (copy)", self._code, hint=CODE_HINT)
            gui.add_markdown(LINK_NOTE)
            self.paste_text = gui.add_text("Paste a code", "",
                                           hint="A code (ol1.…) or a link with ?config=.")
            self.apply_button = gui.add_button("Apply code", icon=viser.Icon.CHECK,
                                               hint="Load the pasted configuration.")
        with gui.add_folder("Compare with a pinned run"):
            self.pin_button = gui.add_button(
                "Pin current run", icon=viser.Icon.PIN,
                hint="Keep this run as a ghost in the 3D view and the plots, then change "
                     "a setting to compare.")
            self.unpin_button = gui.add_button("Unpin", icon=viser.Icon.PINNED_OFF,
                                               disabled=True, hint="Remove the ghost.")
            self.compare = gui.add_markdown(NO_PIN)

        self.replay_button.on_click(lambda e: self.download_replay(e.client))
        self.csv_button.on_click(lambda e: self.download_csv(e.client))
        self.summary_button.on_click(lambda e: self.download_summary(e.client))
        self.config_button.on_click(lambda e: self.download_config(e.client))
        self.upload_button.on_upload(lambda e: self.load_upload(e.target.value, e.client))
        self.code_text.on_update(self._code_edited)
        self.apply_button.on_click(lambda _e: self.apply_code(self.paste_text.value))
        self.pin_button.on_click(lambda _e: pin())
        self.unpin_button.on_click(lambda _e: unpin())
        cap_uploads(server, self.upload_button, MAX_UPLOAD_BYTES, self._upload_too_large)

    # --- downloads ----------------------------------------------------------------------

    def _say(self, text: str) -> None:
        self.note.content = text
        self.note.visible = bool(text)

    def _run_or_say(self) -> Run | None:
        run = self._get_run()
        if run is None:
            self._say("There is no result to download yet.")
        return run

    def _send(self, client: Any, name: str, content: bytes) -> bool:
        assert name in DOWNLOAD_NAMES  # never a name from the user
        if client is None:
            self._say(f"No browser to send `{name}` to.")
            return False
        if not send_download(client, name, content):
            self._say(f"Sending `{name}` failed; is the page still open?")
            return False
        self._say(f"Sent `{name}` ({_size(len(content))}).")
        return True

    def download_config(self, client: Any) -> bytes:
        """Send the configuration JSON (the controls' scenario) to ``client``."""
        data = config_json_bytes(self._get_scenario())
        self._send(client, CONFIG_NAME, data)
        return data

    def download_summary(self, client: Any) -> bytes | None:
        run = self._run_or_say()
        if run is None:
            return None
        data = summary_json_bytes(run)
        self._send(client, SUMMARY_NAME, data)
        return data

    def download_csv(self, client: Any) -> Future | None:
        """Build the CSV (~0.5 s for 60001 samples) off the callback thread and send it."""
        run = self._run_or_say()
        if run is None:
            return None
        return self._export(client, CSV_NAME, lambda: run.csv_text().encode("utf-8"),
                            "Writing the CSV…")

    def download_replay(self, client: Any) -> Future | None:
        """Build the HTML replay (1-4 s) off the callback thread and send it."""
        run = self._run_or_say()
        if run is None:
            return None
        with self._lock:
            if self._replay_pending:
                self._say("The HTML replay is already being prepared…")
                return None
            self._replay_pending = True
        fps = self.replay_fps

        def build() -> bytes:
            try:
                return replay.export_html(run, fps=fps).encode("utf-8")
            finally:
                with self._lock:
                    self._replay_pending = False

        return self._export(client, REPLAY_NAME, build,
                            "Preparing the HTML replay (a few seconds)…")

    def _export(self, client: Any, name: str, build: Callable[[], bytes],
                busy_text: str) -> Future:
        with self._lock:
            self._pending_exports += 1
            self.progress.visible = True
        self._say(busy_text)

        def job() -> bytes | None:
            try:
                data = build()
            except Exception as exc:
                log.exception("dashboard: building %s failed", name)
                self._say(f"Building `{name}` failed: {type(exc).__name__}: {exc}")
                return None
            finally:
                with self._lock:
                    self._pending_exports -= 1
                    self.progress.visible = self._pending_exports > 0
            self._send(client, name, data)
            return data

        return self._executor.submit(job)

    # --- loading ------------------------------------------------------------------------

    def _upload_too_large(self, size: int, client: Any = None) -> None:
        self._refuse_load("configuration file", ScenarioError(
            "scenario", f"<{size} bytes>", f"JSON must be at most {MAX_UPLOAD_BYTES} bytes"),
            client)

    def _refuse_load(self, what: str, exc: ScenarioError, client: Any = None) -> None:
        text = (f"{what}: {exc}. Nothing was loaded; the last good result stays on "
                f"screen.")
        self._say(f"**Not loaded:** {text}")
        self._refuse(text)
        if client is not None:  # next to viser's own upload toast, in the same corner
            try:
                client.add_notification("Not loaded", f"{what}: {exc}", color="red",
                                        auto_close_seconds=12.0)
            except Exception:
                log.exception("dashboard: showing a notification failed")

    def load_upload(self, uploaded: Any, client: Any = None) -> bool:
        """Validate and apply an uploaded configuration (a viser ``UploadedFile``);
        ``client``, the browser that sent it, also gets a notification if it is refused."""
        name = getattr(uploaded, "name", "")
        content = getattr(uploaded, "content", b"")
        try:
            check_upload_name(name)
            if not isinstance(content, bytes | bytearray):
                raise ScenarioError("scenario", type(content).__name__, "must be a file")
            if len(content) > MAX_UPLOAD_BYTES:
                raise ScenarioError("scenario", f"<{len(content)} bytes>",
                                    f"JSON must be at most {MAX_UPLOAD_BYTES} bytes")
            scenario = share.load_json(bytes(content))
        except ScenarioError as exc:
            self._refuse_load(f"configuration file `{shown_name(str(name))}`", exc, client)
            return False
        self._apply(scenario, "upload")
        self._say(f"Loaded `{shown_name(name)}`.")
        return True

    def apply_code(self, text: str) -> bool:
        """Apply a pasted configuration code (or a link holding one)."""
        try:
            scenario = share.decode(text)
        except ScenarioError as exc:
            self._refuse_load("configuration code", exc)
            return False
        self._apply(scenario, "code")
        self._say("Applied the configuration code.")
        return True

    # --- the code field -----------------------------------------------------------------

    @property
    def code(self) -> str:
        with self._lock:
            return self._code

    def show_code(self, scenario: Scenario) -> Callable[[], None]:
        """Make ``scenario``'s code the current one (called on every accepted change);
        returns the update of the code field, for the caller to run when it suits it (the
        dashboard defers it: the field sits in a folder that is usually closed, and its
        message is not what a change is waited for)."""
        code = share.encode(scenario)
        with self._lock:
            self._code = code
        return lambda: self._set_code_field(code)

    def _set_code_field(self, code: str) -> None:
        self._local.internal = True
        try:
            self.code_text.value = code
        finally:
            self._local.internal = False

    def _code_edited(self, event: Any) -> None:
        # Read-only: an edit in a browser is put back (the field stays selectable, which a
        # disabled field is not).
        if getattr(self._local, "internal", False):
            return
        code = self.code
        if event.target.value != code:
            self._set_code_field(code)

    # --- compare ------------------------------------------------------------------------

    def show_compare(self, pinned: Run | None, current: Run | None) -> None:
        self.compare.content = compare_text(pinned, current)
        self.unpin_button.disabled = pinned is None

    def stop(self) -> None:
        self.video.stop()
        self._executor.shutdown(wait=False, cancel_futures=True)


def _size(n: int) -> str:
    if n < 1024:
        return f"{n} B"
    if n < 1024 * 1024:
        return f"{n / 1024:.0f} kB"
    return f"{n / (1024 * 1024):.1f} MB"
