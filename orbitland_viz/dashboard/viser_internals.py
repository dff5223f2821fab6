"""Every viser internal that the dashboard and its tests rely on, in one place.

viser's public API has no upload size limit, no way to release a refused upload, and no
control over how messages are cut into websocket batches, so a few features use private
attributes of viser 1.1. They are listed in :data:`INTERNALS` with what uses them and why.
pyproject.toml caps viser below the next minor release (:data:`SUPPORTED`), and
:func:`problems` checks a live server against the list, so that a viser that moved one of
them fails in ``tests/test_viser_internals.py`` with one message naming what is gone,
instead of deep inside a feature.

What the dashboard uses:

- upload cap (:func:`.share_panel.cap_uploads`): the websocket server's message handlers,
  the GUI's table of uploads in progress, the upload button's uuid, a client's
  connection (to acknowledge a refused transfer), and three upload message classes;
- batching (:func:`.app.send_alone`): viser cuts outgoing messages into batches in an
  ``AsyncMessageBuffer`` that ``flush()`` tells to send what it holds at once; the
  browser applies a batch of GUI messages at once and holds a batch that touches the 3D
  scene until its next frame (viser 1.1.1, ``client/src/messageQueue.ts``). The client
  side cannot be checked from Python; ``test_charts_reach_the_browser_in_a_batch_of_their_own``
  in tests/test_dashboard.py checks the batches on the wire.

A known race of viser 1.1.1 that the dashboard absorbs (:func:`is_push_race`): a message
queued from a thread other than the event loop's calls ``asyncio.Event.set()`` on the
buffer's event from that thread (``AsyncMessageBuffer.push``), while the event loop may be
adding or removing a waiter (a client connecting or leaving). ``Event.set`` then raises
``RuntimeError: deque mutated during iteration``. The message itself is already queued, and
the next push wakes the waiters, so the playback thread drops nothing by skipping the rest
of that frame; it logs one line instead of a traceback.

The tests also read the broadcast buffer, the live connections, the handler table and the
server's event loop (tests/dashboard_helpers.py); those are listed here too, so one check
covers everything that a viser upgrade can break.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from typing import Any

import viser

#: The viser versions the dashboard is written against (the same range as pyproject.toml).
SUPPORTED = ">=1.1.1,<1.2"
MIN_VERSION = (1, 1, 1)
BELOW_VERSION = (1, 2)


@dataclass(frozen=True)
class Internal:
    """One private attribute: ``path`` from its root object, who uses it, and why."""

    root: str        # "server", "server.gui", "client", "upload button", "module"
    path: str        # dotted attributes from the root
    used_by: str
    why: str


INTERNALS: tuple[Internal, ...] = (
    Internal("server", "_websock_server.register_handler", "share_panel.cap_uploads",
             "adds handlers after viser's own for upload start and part messages"),
    Internal("server.gui", "_current_file_upload_states", "share_panel.cap_uploads",
             "forgets a transfer over the size cap before viser buffers its parts"),
    Internal("upload button", "_impl.uuid", "share_panel.cap_uploads",
             "tells this button's upload messages from other components'"),
    Internal("client", "_websock_connection.queue_message", "share_panel.cap_uploads",
             "acknowledges a refused upload, else the browser's button stays disabled"),
    Internal("module", "viser._messages.FileTransferStartUpload", "share_panel.cap_uploads",
             "message announcing an upload (size, part count)"),
    Internal("module", "viser._messages.FileTransferPart", "share_panel.cap_uploads",
             "message carrying one part of an upload"),
    Internal("module", "viser._messages.FileTransferPartAck", "share_panel.cap_uploads",
             "acknowledgement that releases the browser's upload button"),
    Internal("server", "_websock_server._broadcast_buffer.flush", "app.send_alone",
             "server.flush() ends up here: the pending messages leave as one batch"),
    Internal("server", "_websock_server._broadcast_buffer.message_counter",
             "app.send_alone", "the id of the next message queued: what a batch must reach"),
    Internal("server", "_websock_server._broadcast_buffer.generator_cursors",
             "app.send_alone", "per connection, the last message id taken into a batch"),
    Internal("server", "_websock_server._broadcast_buffer.message_from_id",
             "testing.viser_state", "what a connecting browser would be sent"),
    Internal("server", "_websock_server._broadcast_buffer.buffer_lock",
             "testing.viser_state", "a consistent snapshot of the buffer"),
    *(Internal("module", f"viser._messages.{name}", "testing.viser_state",
               "a message of the buffer that changes a node's pose, props or existence")
      for name in ("SceneNodeUpdateMessage", "SetPositionMessage", "SetOrientationMessage",
                   "SetSceneNodeVisibilityMessage", "GuiUpdateMessage")),
    Internal("server", "_websock_server._live_connections", "tests (dashboard_helpers)",
             "the per-client write backlog"),
    Internal("server", "_websock_server._incoming_handlers", "tests (dashboard_helpers)",
             "dispatches a message as if a browser had sent it"),
    Internal("server", "_websock_server._background_event_loop", "tests (test_dashboard_faults)",
             "the server's event loop survives a failing callback"),
)


class UnsupportedViserError(RuntimeError):
    """The installed viser lacks internals the dashboard relies on."""


def version_tuple(version: str) -> tuple[int, ...]:
    """(1, 1, 1) from "1.1.1"; what follows the leading numbers ("rc1", "+local") is ignored."""
    match = re.match(r"\d+(?:\.\d+)*", version)
    return tuple(int(p) for p in match.group(0).split(".")) if match else ()


def version_supported(version: str | None = None) -> bool:
    """Whether ``version`` (default: the installed viser) is in :data:`SUPPORTED`."""
    found = version_tuple(viser.__version__ if version is None else version)
    return MIN_VERSION <= found < BELOW_VERSION


def _resolve(obj: Any, path: str) -> Any:
    for name in path.split("."):
        obj = getattr(obj, name)
    return obj


def _module_attr(path: str) -> Any:
    import importlib

    module_name, _, rest = path.rpartition(".")
    return getattr(importlib.import_module(module_name), rest)


def problems(server: viser.ViserServer, *, upload_button: Any = None) -> list[str]:
    """The internals missing on this viser, one line each; [] when all are there.

    ``server`` is a running :class:`viser.ViserServer`; the client internals are checked on
    every connected client, the upload button's on ``upload_button`` when given.
    """
    roots: dict[str, list[Any]] = {
        "server": [server],
        "server.gui": [server.gui],
        "client": list(server.get_clients().values()),
        "upload button": [upload_button] if upload_button is not None else [],
    }
    missing = []
    for item in INTERNALS:
        try:
            if item.root == "module":
                _module_attr(item.path)
            else:
                for root in roots[item.root]:
                    _resolve(root, item.path)
        except (AttributeError, ImportError):
            missing.append(f"{item.root}.{item.path} (used by {item.used_by}: {item.why})")
    return missing


def report(missing: list[str], version: str | None = None) -> str:
    """The message for an unsupported viser: its version, the range, what is missing."""
    version = viser.__version__ if version is None else version
    lines = [f"viser {version} is not supported by the orbitland dashboard, which relies on "
             f"internals of viser {SUPPORTED} (pip install 'viser{SUPPORTED}')."]
    if missing:
        lines.append("Missing in this viser:")
        lines += [f"  - {m}" for m in missing]
    return "\n".join(lines)


def require(server: viser.ViserServer, *, upload_button: Any = None) -> None:
    """Raise :class:`UnsupportedViserError` with :func:`report` unless all is in place."""
    missing = problems(server, upload_button=upload_button)
    if missing or not version_supported():
        raise UnsupportedViserError(report(missing))


def upload_hooks(server: viser.ViserServer, button: Any) -> tuple[Any, dict[str, Any], str]:
    """(websocket server, uploads in progress, the button's uuid) for the upload cap.

    Raises :class:`UnsupportedViserError` when this viser does not have them.
    """
    try:
        return (server._websock_server, server.gui._current_file_upload_states,
                button._impl.uuid)
    except AttributeError as exc:
        raise UnsupportedViserError(report([str(exc)])) from exc


def queue_to_client(client: Any, message: Any) -> None:
    """Send ``message`` to one client only (viser has no public per-client send)."""
    client._websock_connection.queue_message(message)


def is_push_race(exc: BaseException) -> bool:
    """True for viser 1.1.1's ``Event.set()`` race when a message is queued from a thread
    (see the module docstring): a ``RuntimeError`` about a deque mutated during iteration."""
    return isinstance(exc, RuntimeError) and "deque mutated during iteration" in str(exc)


def wait_batched(server: viser.ViserServer, timeout: float) -> bool:
    """Wait until every connection has taken every message queued so far into a batch
    (its window generator's cursor has reached the last id), at most ``timeout`` s.
    Messages queued after this returns True go out in a later batch. False: a connection
    still lags (a backed-up socket), and the caller goes on without it."""
    buf = server._websock_server._broadcast_buffer
    last = buf.message_counter - 1
    deadline = time.monotonic() + timeout
    while True:
        # dict(...) copies at once: connections come and go on the event loop's thread
        if all(c >= last for c in dict(buf.generator_cursors).values()):
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.0005)

