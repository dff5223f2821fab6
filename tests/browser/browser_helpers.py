"""Shared machinery of the real-browser tests and of ``benchmarks/bench_browser_latency.py``.

The parts a project building on orbitland_viz needs too (launching Chromium, one tab that
loads the dashboard and takes screenshots, PNG decoding) are in the package,
:mod:`orbitland_viz.testing.browser` and :mod:`orbitland_viz.testing.images`, and are
imported here from there; this module adds what only this suite uses.

- :class:`DashboardServer` runs ``python app.py --host 127.0.0.1 --port N`` as a subprocess
  (the real server, as a user starts it) and knows its URL, pid, RSS and stderr.
- :func:`launch_chromium` starts Debian's headless Chromium through Playwright with a
  software GL stack (no GPU, no sandbox, no network side-channels).
- :class:`DashPage` drives one tab: it finds inputs by their visible label, reads the scene
  through ``window.__viserMutable.nodeRefFromName`` and the uPlot charts through
  ``window.__viserTestpoints.uplots`` (viser 1.1.1's own end-to-end hooks).
- :func:`png_pixels` (the package's) decodes a PNG with zlib and numpy only.

Nothing here imports Playwright at module level, so collecting the tests works on a
machine without it; the fixtures in ``conftest.py`` decide whether to skip or fail.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from orbitland_viz.testing.browser import (  # noqa: F401 - the tests read them from here
    CHROMIUM_ARGS,
    FAILURE_RE,
    GPU_ARGS,
    JS_NODE,
    JS_VIEW,
    PAGE_TIMEOUT,
    RESULT_RE,
    SOFTWARE_2D_ARGS,
    VIEWPORT,
    DashboardTab,
    browser_unavailable,
    chromium_args,
    chromium_path,
    is_local_url,
    launch_chromium,
    new_tab,
)
from orbitland_viz.testing.images import decode_png, png_pixels  # noqa: F401

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "artifacts" / "browser"

#: Every wait in the browser tests is bounded by one of these (seconds).
START_TIMEOUT = float(os.environ.get("ORBITLAND_BROWSER_START_TIMEOUT", "300"))
RESULT_TIMEOUT = 60.0


#: The "Graphics Feature Status" lines of chrome://gpu, as {feature: status}.
JS_GPU_FEATURES = r"""() => {
  const root = document.querySelector('info-view')?.shadowRoot;
  const out = {};
  for (const li of (root ? root.querySelectorAll('li') : [])) {
    const m = li.textContent.match(/^[\s*]*([^:]+):\s*(.+?)\s*$/);
    if (m) out[m[1]] = m[2];
  }
  return out;
}"""


def gpu_features(browser: Any) -> dict[str, str]:
    """chrome://gpu's feature status of ``browser`` ("Compositing": "Software only…")."""
    page = browser.new_page()
    try:
        page.goto("chrome://gpu")
        page.wait_for_function(f"() => Object.keys(({JS_GPU_FEATURES})()).length > 0",
                               timeout=PAGE_TIMEOUT * 1e3)
        return page.evaluate(JS_GPU_FEATURES)
    finally:
        page.close()


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_kb(pid: int) -> int:
    """VmRSS of process ``pid`` in kB, from /proc/<pid>/status."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for pid {pid}")


# --- the server subprocess --------------------------------------------------------------

class DashboardServer:
    """``python app.py --host 127.0.0.1 --port <free port>`` in a subprocess.

    ``script`` runs another server that takes the same flags and announces its URL the
    same way (the latency benchmark's viser-only floor); ``env`` adds to its environment.
    """

    URL_RE = re.compile(r"orbitland (?:dashboard|latency floor): (http://\S+)")

    def __init__(self, extra_args: tuple[str, ...] = (), cwd: Path = ROOT,
                 script: str = "app.py", env: dict[str, str] | None = None) -> None:
        self.requested_port = free_port()
        self._stderr = tempfile.NamedTemporaryFile(  # noqa: SIM115 - closed in stop()
            prefix="orbitland-server-", suffix=".stderr", delete=False)
        self.stderr_path = Path(self._stderr.name)
        self._stdout_lines: list[str] = []
        self._url: str | None = None
        self._lock = threading.Lock()
        env = dict(os.environ, **(env or {}), PYTHONUNBUFFERED="1")
        # Let glibc hand large freed blocks (each new client's multi-MB replay) straight
        # back to the OS. With its default sliding threshold they stay in the heap, and RSS
        # wanders by tens of MB with no live object behind it (measured: +63 MB after 400
        # connections, back to +26 MB at 550); with this setting RSS tracks live memory,
        # so the churn test sees leaks, not allocator slack.
        env.setdefault("MALLOC_MMAP_THRESHOLD_", "131072")
        self.proc = subprocess.Popen(
            [sys.executable, "-u", script, "--host", "127.0.0.1",
             "--port", str(self.requested_port), *extra_args],
            cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=self._stderr, text=True, encoding="utf-8", errors="replace")
        self._reader = threading.Thread(target=self._read_stdout, daemon=True)
        self._reader.start()

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def url(self) -> str:
        assert self._url is not None, "the server has not announced its URL yet"
        return self._url

    def _read_stdout(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._lock:
                self._stdout_lines.append(line.rstrip("\n"))
                m = self.URL_RE.search(line)
                if m and self._url is None:
                    self._url = m.group(1)

    def stdout_text(self) -> str:
        with self._lock:
            return "\n".join(self._stdout_lines)

    def stderr_text(self) -> str:
        try:
            return self.stderr_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""

    def log_tail(self, lines: int = 60) -> str:
        err = self.stderr_text().splitlines()
        return ("--- server stdout ---\n" + self.stdout_text()
                + f"\n--- server stderr (last {lines} lines) ---\n" + "\n".join(err[-lines:]))

    def wait_ready(self, timeout: float = START_TIMEOUT) -> str:
        """Wait until the URL is announced and its port accepts connections; the URL.

        The server computes the first result (and compiles numba, once per machine)
        before it listens, so this can take a while on a cold cache.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the dashboard exited with code {self.proc.returncode} "
                                   f"before serving\n{self.log_tail()}")
            with self._lock:
                url = self._url
            if url is not None:
                # A real HTTP request: a bare TCP probe makes the websocket server log a
                # failed handshake with a traceback.
                try:
                    with urllib.request.urlopen(url, timeout=5) as response:
                        if response.status == 200:
                            return url
                except OSError:
                    pass
            time.sleep(0.2)
        raise TimeoutError(f"the dashboard did not serve within {timeout:.0f} s\n"
                           f"{self.log_tail()}")

    def rss_kb(self) -> int:
        return rss_kb(self.pid)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 10.0) -> None:
        """Ctrl-C (the app stops its threads), then terminate, then kill: bounded."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                try:
                    self.proc.wait(5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait(5)
        self._reader.join(timeout=5)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._stderr.close()

    def cleanup(self) -> None:
        self.stderr_path.unlink(missing_ok=True)


# --- a protocol-level client ------------------------------------------------------------

class WsClient:
    """A viser client without a browser: the websocket with viser's subprotocol.

    It receives what a tab would (the replay of the scene and GUI, then playback updates)
    and counts the frames on a reader thread. It sends ``hello`` once, if given (a camera
    report, for a server that frames each client's camera on its first one), and nothing
    else. With ``keep_frames`` it also keeps every frame with its arrival time
    (``time.perf_counter()``), for :meth:`since` (``benchmarks/profile_change.py``).
    """

    def __init__(self, url: str, timeout: float = 30.0, *, hello: bytes | None = None,
                 keep_frames: bool = False) -> None:
        import viser
        import websockets.sync.client

        self._ws = websockets.sync.client.connect(
            url.replace("http://", "ws://", 1), subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None, open_timeout=timeout, close_timeout=5)
        if hello is not None:
            self._ws.send(hello)
        self._lock = threading.Lock()
        self.frames = 0
        self.bytes = 0
        self.last_frame = time.monotonic()
        self._kept: list[tuple[float, bytes]] | None = [] if keep_frames else None
        self._first = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for data in self._ws:
                with self._lock:
                    self.frames += 1
                    self.bytes += len(data)
                    self.last_frame = time.monotonic()
                    if self._kept is not None:
                        self._kept.append((time.perf_counter(), data))
                self._first.set()
        except Exception:  # closed by us or by the server
            pass

    def since(self, start: int) -> list[tuple[float, bytes]]:
        """The kept frames from the ``start``-th on (a count from :meth:`snapshot`)."""
        if self._kept is None:
            raise RuntimeError("WsClient(keep_frames=True) keeps the frames")
        with self._lock:
            return list(self._kept[start:])

    def wait_first_frame(self, timeout: float = 30.0) -> bool:
        return self._first.wait(timeout)

    def snapshot(self) -> tuple[int, int]:
        with self._lock:
            return self.frames, self.bytes

    def wait_quiet(self, quiet: float = 0.3, timeout: float = 30.0) -> bool:
        """Until the replay is in: ``quiet`` s in which under 20 kB arrive."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            _, b0 = self.snapshot()
            time.sleep(quiet)
            _, b1 = self.snapshot()
            if b1 > 0 and b1 - b0 < 20_000:
                return True
        return False

    def close(self) -> None:
        try:
            self._ws.close()
        finally:
            self._thread.join(timeout=5)


# --- one tab ----------------------------------------------------------------------------

JS_NODE_INFO = """(name) => {
  const o = window.__e2eNode(name);
  if (!o) return null;
  let meshes = 0;
  o.traverse((c) => { if (c.isMesh) meshes += 1; });
  const e = o.matrixWorld.elements;
  return {meshes, visible: o.visible, world: [e[12], e[13], e[14]],
          local: [o.position.x, o.position.y, o.position.z]};
}"""

JS_WORLD = """(name) => {
  const o = window.__e2eNode(name);
  if (!o) return null;
  const e = o.matrixWorld.elements;
  return [e[12], e[13], e[14]];
}"""

#: A fingerprint of the trail's line geometry: segment count and sums of its vertex data.
JS_TRAIL = """(name) => {
  const o = window.__e2eNode(name);
  if (!o) return null;
  const out = [];
  o.traverse((c) => {
    const g = c.geometry;
    if (!g || !g.attributes) return;
    const a = g.attributes.instanceStart || g.attributes.position;
    if (!a) return;
    const arr = a.data ? a.data.array : a.array;
    let s = 0, s2 = 0;
    for (let i = 0; i < arr.length; i++) { s += arr[i]; s2 += arr[i] * arr[i] * (1 + (i % 7)); }
    out.push([a.count, s, s2]);
  });
  return out;
}"""

#: A fingerprint of one uPlot chart, found by a regex on its title.
JS_UPLOT = """(pattern) => {
  const reg = window.__viserTestpoints && window.__viserTestpoints.uplots;
  if (!reg) return null;
  const rx = new RegExp(pattern);
  for (const tp of Object.values(reg)) {
    const u = tp.chart;
    const title = u.root.querySelector('.u-title');
    if (!title || !rx.test(title.textContent)) continue;
    const sums = u.data.map((s) => {
      let a = 0;
      for (let i = 0; i < s.length; i++) a += s[i] * (1 + (i % 5));
      return a;
    });
    return {title: title.textContent, n: u.data[0].length, sums};
  }
  return null;
}"""

#: Tags the number box that sits next to the label matching ``pattern`` with
#: ``data-e2e-box=<tag>`` (viser renders ``<label for=uuid>`` in a row whose input is a
#: Mantine NumberInput, for sliders and number fields alike). Returns its value.
#: Tag the one input in the row of the label whose text is ``name`` (viser's labels are
#: not <label for>, so Playwright's get_by_label does not find these).
JS_TAG_INPUT = """([name, tag]) => {
  for (const label of document.querySelectorAll('label')) {
    if (label.textContent.trim() !== name) continue;
    let row = label.parentElement;
    for (let depth = 0; depth < 8 && row; depth++, row = row.parentElement) {
      const inputs = row.querySelectorAll('input:not([type="hidden"])');
      if (inputs.length === 1) { inputs[0].setAttribute('data-e2e-input', tag); return true; }
      if (inputs.length > 1) break;
    }
  }
  return false;
}"""
JS_TAG_BOX = """([pattern, tag]) => {
  const rx = new RegExp(pattern, 'i');
  const labels = Array.from(document.querySelectorAll('label'))
    .filter((l) => rx.test(l.textContent));
  for (const label of labels) {
    let row = label.parentElement;
    for (let depth = 0; depth < 8 && row; depth++, row = row.parentElement) {
      const inputs = row.querySelectorAll('input.mantine-NumberInput-input');
      if (inputs.length === 1) {
        inputs[0].setAttribute('data-e2e-box', tag);
        return inputs[0].value;
      }
      if (inputs.length > 1) break;
    }
  }
  return null;
}"""

#: The slider value next to a label (aria-valuenow of its thumb), or null.
JS_SLIDER_VALUE = """(pattern) => {
  const rx = new RegExp(pattern, 'i');
  const label = Array.from(document.querySelectorAll('label')).find((l) => rx.test(l.textContent));
  if (!label) return null;
  const root = document.getElementById(label.htmlFor);
  const thumb = root && root.querySelector('[role=slider]');
  return thumb ? thumb.getAttribute('aria-valuenow') : null;
}"""

#: Frames the page draws per second over ``ms`` (the viser client applies messages on
#: animation frames, so this bounds how fast anything can appear).
JS_FPS = """(ms) => new Promise((resolve) => {
  let n = 0; const t0 = performance.now();
  const f = (t) => {
    n++;
    if (t - t0 < ms) requestAnimationFrame(f); else resolve(1000 * n / (t - t0));
  };
  requestAnimationFrame(f);
})"""


class DashPage(DashboardTab):
    """One browser tab on the dashboard (the package's :class:`DashboardTab`: recorders,
    loading, text and screenshots) with the readers and actions of this suite."""

    # -- reading --

    def node_info(self, name: str) -> dict[str, Any] | None:
        return self.page.evaluate(JS_NODE_INFO, name)

    def world_position(self, name: str = "/quadrotor") -> tuple[float, float, float]:
        pos = self.page.evaluate(JS_WORLD, name)
        assert pos is not None, f"no scene node {name} in nodeRefFromName"
        return tuple(pos)

    def trail(self) -> Any:
        return self.page.evaluate(JS_TRAIL, "/trail")

    def uplot(self, title_pattern: str) -> dict[str, Any]:
        fp = self.page.evaluate(JS_UPLOT, title_pattern)
        assert fp is not None, (f"no uPlot chart titled /{title_pattern}/ in "
                                "window.__viserTestpoints.uplots")
        return fp

    def slider_value(self, label_pattern: str) -> str | None:
        return self.page.evaluate(JS_SLIDER_VALUE, label_pattern)

    def fps(self, ms: int = 1000) -> float:
        return float(self.page.evaluate(JS_FPS, ms))

    # -- acting --

    def box(self, label_pattern: str) -> Any:
        """The number box next to the label matching ``label_pattern`` (a locator)."""
        tag = re.sub(r"\W+", "_", label_pattern)
        value = self.page.evaluate(JS_TAG_BOX, [label_pattern, tag])
        assert value is not None, f"no number box next to a label matching /{label_pattern}/"
        return self.page.locator(f'input[data-e2e-box="{tag}"]')

    def type_into(self, label_pattern: str, text: str, key: str = "Enter") -> None:
        """Type ``text`` into a number box as a user would: click, select all, type, key."""
        box = self.box(label_pattern)
        box.click()
        box.press("Control+a")
        box.press_sequentially(text)
        if key:
            box.press(key)

    def choose(self, box: Any, option: str, tries: int = 3) -> None:
        """Pick ``option`` in the dropdown whose input is ``box`` as a user would: open it,
        click the option. Checked on the box's value, and tried again if the click did not
        take: under load the first click can land while the dropdown is still opening."""
        for _ in range(tries):
            box.click()
            self.page.get_by_role("option", name=option, exact=True).click()
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline:
                if box.input_value() == option:
                    return
                time.sleep(0.1)
            self.page.keyboard.press("Escape")
        raise AssertionError(f"the dropdown did not take {option!r}: it shows "
                             f"{box.input_value()!r}")

    def input_next_to(self, name: str) -> Any:
        """The one input (text box, dropdown) in the row of the label whose text is
        exactly ``name`` (a locator)."""
        tag = name.replace(" ", "_")
        assert self.page.evaluate(JS_TAG_INPUT, [name, tag]), f"no input next to {name!r}"
        return self.page.locator(f'input[data-e2e-input="{tag}"]')

    def choose_labelled(self, name: str, option: str) -> None:
        """Pick ``option`` in the dropdown labelled exactly ``name``, as :meth:`choose`."""
        self.choose(self.input_next_to(name), option)

    def expand_folder(self, name: str) -> None:
        """Open a collapsed GUI folder by clicking its title (a no-op when open)."""
        self.page.evaluate(
            """(name) => {
              for (const el of document.querySelectorAll('.mantine-Paper-root')) {
                if (el.childNodes.length && el.childNodes[0].nodeType === 3 &&
                    el.childNodes[0].textContent.trim() === name) {
                  const box = el.nextElementSibling;
                  const open = box && box.getAttribute('aria-hidden') === 'false';
                  if (!open) el.click();
                  return true;
                }
              }
              return false;
            }""", name)

    def play_button(self) -> Any:
        return self.page.get_by_role("button", name=re.compile(r"^\s*(Play|Pause)\s*$"))

    def timeline_paused(self) -> bool:
        """The shared timeline is paused: its button offers Play."""
        return self.play_button().inner_text().strip() == "Play"

    def wait_text(self, pattern: str | re.Pattern[str], timeout: float = RESULT_TIMEOUT,
                  where: str = "page") -> str:
        """Wait until the page (or the status panel) text matches; returns that text."""
        rx = re.compile(pattern) if isinstance(pattern, str) else pattern
        deadline = time.monotonic() + timeout
        text = ""
        while time.monotonic() < deadline:
            text = self.status_text() if where == "status" else self.text()
            if rx.search(text):
                return text
            time.sleep(0.1)
        raise TimeoutError(f"/{rx.pattern}/ did not appear within {timeout:.0f} s; "
                           f"status: {self.status_text()!r}")

    def wait_change(self, read: Any, before: Any, timeout: float = RESULT_TIMEOUT) -> Any:
        """Poll ``read()`` until it differs from ``before``; returns the new value."""
        deadline = time.monotonic() + timeout
        now = read()
        while now == before and time.monotonic() < deadline:
            time.sleep(0.1)
            now = read()
        if now == before:
            raise TimeoutError(f"no change within {timeout:.0f} s; status: "
                               f"{self.status_text()!r}")
        return now

    def wait_idle(self, timeout: float = RESULT_TIMEOUT) -> None:
        """Until the busy line ("computing…") is gone and a result is shown. The line
        shows only once a computation has run the status panel's delay (0.2 s), so right
        after a change this may return before its result: wait for what the change
        changes (``wait_change``) first."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            text = self.status_text()
            if "computing" not in text and RESULT_RE.search(text):
                return
            time.sleep(0.1)
        raise TimeoutError(f"still busy after {timeout:.0f} s: {self.status_text()!r}")

    def reset_to_defaults(self) -> None:
        """Click "Reset to defaults" and wait for paper case 1 to be back on screen."""
        self.page.get_by_role("button", name=re.compile("Reset to defaults")).click()
        deadline = time.monotonic() + RESULT_TIMEOUT
        while time.monotonic() < deadline:
            if self.box("period").input_value() in ("5", "5.0"):
                break
            time.sleep(0.1)
        time.sleep(0.3)
        self.wait_idle()


def new_dash(browser: Any, url: str, *, viewport: dict[str, int] | None = None,
             block_external: bool = True) -> tuple[Any, DashPage]:
    """A new context and tab on ``url`` (not yet loaded); see the package's new_tab."""
    return new_tab(browser, url, viewport=viewport, block_external=block_external,
                   make=lambda page: DashPage(page, url))


# --- PNG --------------------------------------------------------------------------------

def encode_png(pixels: np.ndarray, filters: tuple[int, ...] = (0, 1, 2, 3, 4)) -> bytes:
    """A PNG of (h, w, 3|4) uint8 ``pixels``, cycling through ``filters`` row by row.

    Only for testing :func:`png_pixels` on every filter type without Pillow.
    """
    h, w, c = pixels.shape
    color = {3: 2, 4: 6}[c]
    bpp, stride = c, w * c
    rows = pixels.reshape(h, stride).astype(np.int32)
    raw = bytearray()
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(h):
        f = filters[y % len(filters)]
        line = rows[y]
        left = np.concatenate([np.zeros(bpp, np.int32), line[:-bpp]])
        upleft = np.concatenate([np.zeros(bpp, np.int32), prev[:-bpp]])
        if f == 0:
            enc = line
        elif f == 1:
            enc = line - left
        elif f == 2:
            enc = line - prev
        elif f == 3:
            enc = line - ((left + prev) >> 1)
        else:
            p = left + prev - upleft
            pa, pb, pc = abs(p - left), abs(p - prev), abs(p - upleft)
            pred = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, prev, upleft))
            enc = line - pred
        raw.append(f)
        raw.extend((enc & 0xFF).astype(np.uint8).tobytes())
        prev = line

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, color, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(bytes(raw)))
            + chunk(b"IEND", b""))
