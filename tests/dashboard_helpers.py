"""The tests' reading of viser 1.1.1 internals, beyond the public testing API.

What a browser would receive is the server's persistent broadcast buffer: the package's
:mod:`orbitland_viz.testing.viser_state` rebuilds the scene and GUI state from it (the
readers below come from there, the same code the ``orbitland_app`` fixture uses). What
only this suite needs is added here: chart data, markdown, Plotly JSON, file uploads and
the protocol-level clients.

:class:`ByteCounter` measures the traffic to one client with a real websocket client
speaking viser's protocol (subprotocol ``viser-v<version>``), with no browser.
"""

from __future__ import annotations

import base64
import os
import socket
import struct
import threading
import time
from typing import Any

import msgspec
import numpy as np
import viser
import websockets.sync.client
from viser import _messages

from orbitland_viz.testing.viser_state import (  # noqa: F401 - the tests read them from here
    broadcast_messages,
    gui_prop,
    scene_node_message,
    scene_node_names,
    scene_pose,
    scene_state,
)


def uplot_data(server: viser.ViserServer, handle: Any) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(a, dtype=float) for a in gui_prop(server, handle, "data"))


def markdown(server: viser.ViserServer, handle: Any) -> str:
    return str(gui_prop(server, handle, "_markdown"))


def plotly_json(server: viser.ViserServer, handle: Any) -> str:
    return str(gui_prop(server, handle, "_plotly_json_str"))


def plotly_array(value: Any) -> np.ndarray:
    """A data array of a Plotly figure's JSON: a plain list, or Plotly's typed array
    ``{"dtype": "f8", "bdata": <base64>, "shape": "2, 3"}`` (how numpy arrays travel)."""
    if isinstance(value, dict) and "bdata" in value:
        out = np.frombuffer(base64.b64decode(value["bdata"]), dtype=np.dtype(value["dtype"]))
        if "shape" in value:
            out = out.reshape(tuple(int(n) for n in str(value["shape"]).split(",")))
        return out.astype(float)
    return np.asarray(value, dtype=float)


class ByteCounter:
    """A protocol-level viser client that counts the bytes the server sends it."""

    def __init__(self, port: int, host: str = "127.0.0.1", *, decode: bool = False) -> None:
        self._ws = websockets.sync.client.connect(
            f"ws://{host}:{port}", subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None, open_timeout=10)
        self._lock = threading.Lock()
        self.bytes = 0
        self.frames = 0
        self.last_frame = time.monotonic()
        #: With ``decode``: every frame's messages as (type, uuid or node name), in order.
        self.batches: list[list[tuple[str, str]]] | None = [] if decode else None
        self._thread = threading.Thread(target=self._recv, daemon=True)
        self._thread.start()

    def _recv(self) -> None:
        try:
            for data in self._ws:
                batch = None if self.batches is None else decode_batch(data)
                with self._lock:
                    self.bytes += len(data)
                    self.frames += 1
                    self.last_frame = time.monotonic()
                    if batch is not None:
                        self.batches.append(batch)
        except Exception:
            pass

    def batch_count(self) -> int:
        with self._lock:
            return len(self.batches) if self.batches is not None else 0

    def batches_since(self, start: int) -> list[list[tuple[str, str]]]:
        with self._lock:
            return list(self.batches[start:]) if self.batches is not None else []

    def announce_camera(self, width: int = 1280, height: int = 800) -> None:
        """Send a camera report, as a browser does first: viser lists a client in
        ``server.get_clients()`` (and runs on_client_connect) only after it."""
        self._ws.send(camera_message(width, height))

    def click_node(self, name: str, owner: str, ray_origin: tuple[float, float, float],
                   ray_direction: tuple[float, float, float]) -> None:
        """Send a click on scene node ``name`` (``owner``: "" for the server's scene, the
        client id for a client's own), as the browser sends it after its ray cast."""
        msg = _messages.SceneNodeClickMessage(
            name=name, instance_index=None, ray_origin=tuple(map(float, ray_origin)),
            ray_direction=tuple(map(float, ray_direction)), screen_pos=(0.5, 0.5),
            modifier=None, owner=owner)
        self._ws.send(msgspec.msgpack.encode(msg.as_serializable_dict()))

    def snapshot(self) -> tuple[int, int]:
        with self._lock:
            return self.bytes, self.frames

    def wait_quiet(self, quiet: float = 0.3, timeout: float = 20.0,
                   min_bytes: int = 1) -> bool:
        """Wait until the replay backlog is in: ``quiet`` s without a large frame."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            b, _ = self.snapshot()
            before = b
            time.sleep(quiet)
            b, _ = self.snapshot()
            if b >= min_bytes and b - before < 20_000:
                return True
        return False

    def wait_frames(self, n: int, timeout: float = 60.0) -> bool:
        """True once ``n`` more frames have arrived (a count: no rate is assumed)."""
        _, f0 = self.snapshot()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.snapshot()[1] - f0 >= n:
                return True
            time.sleep(0.02)
        return False

    def rate(self, seconds: float) -> tuple[float, float]:
        """(bytes/s, frames/s) received over the next ``seconds``."""
        b0, f0 = self.snapshot()
        t0 = time.monotonic()
        time.sleep(seconds)
        b1, f1 = self.snapshot()
        dt = time.monotonic() - t0
        return (b1 - b0) / dt, (f1 - f0) / dt

    def close(self) -> None:
        try:
            self._ws.close()
        finally:
            self._thread.join(timeout=5)


def decode_batch(frame: bytes) -> list[tuple[str, str]]:
    """(type, uuid or scene node name) of each message in one server frame.

    viser 1.1.1's wire format: two little-endian uint64 sizes (msgpack, zstd-compressed
    msgpack), the compressed msgpack of ``{"messages": [...], ...}``, then raw array
    buffers that the messages refer to by placeholder.
    """
    import zstandard

    size, compressed = struct.unpack_from("<QQ", frame, 0)
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + compressed],
                                                    max_output_size=size)
    messages = msgspec.msgpack.decode(inner)["messages"]
    return [(m.get("type", "?"), str(m.get("uuid", m.get("name", "")))) for m in messages]


def camera_message(width: int = 1280, height: int = 800) -> bytes:
    """A ViewerCameraMessage as a browser sends it (msgpack of its serializable dict)."""
    msg = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(3.0, 3.0, 3.0), fov=1.3, near=0.01,
        far=1000.0, image_height=height, image_width=width, look_at=(0.0, 0.0, 0.0),
        up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(msg.as_serializable_dict())


def write_backlog(server: viser.ViserServer) -> dict[int, int]:
    """Bytes queued in the server's transport for each live websocket, by client id.

    A client that does not read its socket shows a growing number here once the kernel
    buffers are full (the server then awaits that one connection's drain).
    """
    live = dict(server._websock_server._live_connections)
    return {cid: conn.transport.get_write_buffer_size() for cid, conn in live.items()}


class RawClient:
    """A websocket client at the socket level: it completes viser's handshake
    (subprotocol ``viser-v<version>``) and then reads only when told to, so it can be
    slow (never reads: the server's send buffer to it fills) or vanish abruptly
    (:meth:`abort` closes with a TCP reset, no close frame)."""

    def __init__(self, port: int, host: str = "127.0.0.1", rcvbuf: int = 4096,
                 timeout: float = 10.0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(timeout)
        self.sock.connect((host, port))
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((
            f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
            f"Sec-WebSocket-Version: 13\r\n"
            f"Sec-WebSocket-Protocol: viser-v{viser.__version__}\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:  # byte by byte: leave the frames unread
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError("the server closed during the handshake")
            head += chunk
        self.status_line = head.split(b"\r\n", 1)[0].decode()
        if " 101 " not in self.status_line:
            raise ConnectionError(self.status_line)

    def send_frame(self, payload: bytes) -> None:
        """One masked binary frame (clients must mask, RFC 6455)."""
        mask = os.urandom(4)
        n = len(payload)
        if n < 126:
            header = bytes([0x82, 0x80 | n])
        elif n < 1 << 16:
            header = bytes([0x82, 0x80 | 126]) + n.to_bytes(2, "big")
        else:
            header = bytes([0x82, 0x80 | 127]) + n.to_bytes(8, "big")
        body = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(header + mask + body)

    def read(self, nbytes: int) -> int:
        """Read up to ``nbytes`` (bounded by the socket timeout); returns bytes read."""
        got = 0
        while got < nbytes:
            chunk = self.sock.recv(min(65536, nbytes - got))
            if not chunk:
                break
            got += len(chunk)
        return got

    def abort(self) -> None:
        """Vanish: close with SO_LINGER 0, i.e. a TCP reset, no websocket close frame."""
        if self.sock.fileno() == -1:  # already closed
            return
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER,
                                 struct.pack("ii", 1, 0))
        finally:
            self.sock.close()

    close = abort


def messages_named(server: viser.ViserServer, type_name: str) -> list[Any]:
    """The buffered messages whose class is called ``type_name`` (e.g. "FogMessage")."""
    return [m for m in broadcast_messages(server) if type(m).__name__ == type_name]


def _dispatch(server: viser.ViserServer, message: Any, client_id: int = 0) -> None:
    """Run the server's (synchronous) handlers of an incoming message, as the event loop
    would for a message from client ``client_id``."""
    for cb in list(server._websock_server._incoming_handlers.get(type(message), [])):
        cb(client_id, message)


def upload_buffered(server: viser.ViserServer, transfer: str) -> bool:
    """Whether viser still buffers the upload ``transfer``."""
    return transfer in server.gui._current_file_upload_states


def simulate_upload_start(server: viser.ViserServer, button: Any, *, transfer: str,
                          size: int, parts: int = 1, name: str = "config.json") -> bool:
    """A client announcing an upload to ``button``; True if viser buffers it."""
    _dispatch(server, _messages.FileTransferStartUpload(
        source_component_uuid=button._impl.uuid, transfer_uuid=transfer, filename=name,
        mime_type="application/json", part_count=parts, size_bytes=size))
    return upload_buffered(server, transfer)


def simulate_upload_part(server: viser.ViserServer, button: Any, *, transfer: str,
                         index: int, content: bytes) -> bool:
    """A client sending one part of an upload; True if viser still buffers it."""
    _dispatch(server, _messages.FileTransferPart(
        source_component_uuid=button._impl.uuid, transfer_uuid=transfer,
        part_index=index, content=content))
    return upload_buffered(server, transfer)


def drop_upload(server: viser.ViserServer, transfer: str) -> None:
    server.gui._current_file_upload_states.pop(transfer, None)


# --- what each chart must show, written from the run's own arrays ----------------------------

def _truth(r: Any) -> np.ndarray:
    """A(t), T(t), φ(t) from the closed form of docs/estimation.md, written out here."""
    p = r.scenario.platform
    t = r.t
    if p.period_rate == 0.0:
        phi = 2 * np.pi / p.period * t + p.phase
    else:
        phi = p.phase + 2 * np.pi / p.period_rate * np.log(1 + p.period_rate * t / p.period)
    return np.column_stack([p.amplitude + p.amplitude_rate * t,
                            p.period + p.period_rate * t, _wrap(phi)])


def _belief(r: Any) -> np.ndarray:
    if r.platform_estimate is not None:
        return r.platform_estimate
    p = r.scenario.platform
    return np.column_stack([np.full(r.t.shape, p.amplitude), np.full(r.t.shape, p.period),
                            _wrap(2 * np.pi / p.period * r.t + p.phase)])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


#: The chart keys and, for each, the run's arrays its traces plot, in order. Written here
#: from the meaning of each chart (its title), not read from the table in plots.py that
#: builds the charts, so a trace that reads the wrong column is caught.
RUN_SERIES: dict[str, Any] = {
    "y1": lambda r: [r.zeta[:, 1]],                          # altitude error y1 = z − z*
    "y2": lambda r: [r.zeta[:, 2]],                          # tilt error
    "y34": lambda r: [r.zeta[:, 3], r.zeta[:, 4]],
    "I": lambda r: [r.zeta[:, 0]],                           # integral of motion (38)
    "x": lambda r: [r.state[:, 0], r.platform_x],            # x against λ*(t)
    "y": lambda r: [r.state[:, 1], r.platform_y],            # y against λ_y*(t)
    # the plate: truth against what the controller flew (docs/estimation.md)
    "plate_T": lambda r: [_truth(r)[:, 1], _belief(r)[:, 1]],
    "plate_A": lambda r: [_truth(r)[:, 0], _belief(r)[:, 0]],
    "plate_phase": lambda r: [_wrap(_belief(r)[:, 2] - _truth(r)[:, 2])],
    # the deck's heave: the truth, the design's sine the controller flew (no estimation
    # in these tests), the vehicle's altitude above the landing altitude; its roll, pitch
    "deck_z": lambda r: [r.platform_z, r.scenario.platform.amplitude_z * np.sin(
        r.scenario.platform.omega * r.t + r.scenario.platform.phase_z),
        -r.state[:, 2] - r.scenario.task.landing_altitude],
    # a still deck has no table (go 0) and no heave rate; a periodic deck is always quiet
    "deck_go": lambda r: [np.full(r.t.size, 1.0 if r.scenario.platform.amplitude_z else 0.0),
                          np.abs(r.scenario.platform.amplitude_z * r.scenario.platform.omega
                                 * np.cos(r.scenario.platform.omega * r.t
                                          + r.scenario.platform.phase_z))],
    "deck_tilt": lambda r: [np.degrees(r.deck_attitude[:, 0]),
                            np.degrees(r.deck_attitude[:, 1])],
    "u": lambda r: [r.inputs[:, 0]],                         # thrust
    "tau": lambda r: [r.inputs[:, 1], r.inputs[:, 2], r.inputs[:, 3]],
}


def assert_charts_show(server: viser.ViserServer, handles: dict, run: Any,
                       pinned: Any = None) -> None:
    """Every chart holds ``run``'s own samples at the thinned indices (then ``pinned``'s at
    its own, if given; the same time base is assumed). The thinning, plots'
    decimation_indices, is tested with known answers in test_scene_model."""
    from orbitland_viz.dashboard.plots import decimation_indices

    assert set(handles) == set(RUN_SERIES), "a chart without its expected series here"
    idx = decimation_indices(len(run.t))
    for key, series in RUN_SERIES.items():
        sent = uplot_data(server, handles[key])
        want = [run.t[idx], *(a[idx] for a in series(run))]
        if pinned is not None:
            pidx = decimation_indices(len(pinned.t))
            want += [a[pidx] for a in series(pinned)]
        assert len(sent) == len(want), (key, len(sent), len(want))
        for j, (got, expected) in enumerate(zip(sent, want, strict=True)):
            np.testing.assert_array_equal(np.asarray(got, dtype=float), expected,
                                          err_msg=f"chart {key!r}, series {j}")


def back_to_case1(app, wait: float):
    """The module's shared dashboard, unpinned and back on paper case 1 (a test's first
    step), waited on for at most ``wait`` s."""
    app.unpin()
    app.load_preset("paper-case1")
    assert app.wait_idle(wait)
    return app
