"""Shared machinery of the real-browser tests and of ``benchmarks/bench_browser_latency.py``.

- :class:`DashboardServer` runs ``python app.py --host 127.0.0.1 --port N`` as a subprocess
  (the real server, as a user starts it) and knows its URL, pid, RSS and stderr.
- :func:`launch_chromium` starts Debian's headless Chromium through Playwright with a
  software GL stack (no GPU, no sandbox, no network side-channels).
- :class:`DashPage` drives one tab: it finds inputs by their visible label, reads the scene
  through ``window.__viserMutable.nodeRefFromName`` and the uPlot charts through
  ``window.__viserTestpoints.uplots`` (viser 1.1.1's own end-to-end hooks).
- :func:`png_pixels` decodes a PNG with zlib and numpy only (Pillow is not required).

Nothing here imports Playwright at module level, so collecting the tests works on a
machine without it; the fixtures in ``conftest.py`` decide whether to skip or fail.
"""

from __future__ import annotations

import os
import re
import shutil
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
from urllib.parse import urlparse

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "artifacts" / "browser"

#: Every wait in the browser tests is bounded by one of these (seconds).
START_TIMEOUT = float(os.environ.get("ORBITLAND_BROWSER_START_TIMEOUT", "300"))
RESULT_TIMEOUT = 60.0
VIEWPORT = {"width": 1280, "height": 800}
#: The 3D view's canvas size in CSS px, as [[width, height], ...] (uPlot's canvases left out).
JS_VIEW = """() => [...document.querySelectorAll('canvas')].filter((c) => !c.closest('.uplot'))
  .map((c) => [c.clientWidth, c.clientHeight]).filter(([w, h]) => w > 0 && h > 0)"""
PAGE_TIMEOUT = 60.0

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-default-apps",
]

#: The timing line of the status panel ("design … · simulate 51.2 ms · …"): shown for every
#: result, ok or flagged, so it marks "a result is on screen".
RESULT_RE = re.compile(r"simulate\s+[\d.]+\s*ms")
#: What the status panel says when there is no result at all.
FAILURE_RE = re.compile(r"No controller for this setting|the computation failed with")


# --- environment ------------------------------------------------------------------------

def chromium_path() -> str | None:
    """Debian's chromium (or ``$ORBITLAND_CHROMIUM``), or None when there is none."""
    explicit = os.environ.get("ORBITLAND_CHROMIUM")
    if explicit:
        return explicit if os.access(explicit, os.X_OK) else None
    for candidate in ("/usr/bin/chromium", "/usr/bin/chromium-browser"):
        if os.access(candidate, os.X_OK):
            return candidate
    return shutil.which("chromium") or shutil.which("chromium-browser")


def browser_unavailable() -> str | None:
    """Why the browser tests cannot run here, or None when they can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError as exc:
        return (f"the Python package 'playwright' is missing ({exc}); "
                "install the test extra: pip install -e '.[test]'")
    if chromium_path() is None:
        return ("no Chromium found (looked for $ORBITLAND_CHROMIUM, /usr/bin/chromium, "
                "chromium on PATH); install it with: apt-get install chromium "
                "(never 'playwright install')")
    return None


#: With ``gpu=True`` (a machine with a GPU): hardware GL instead of SwiftShader.
GPU_ARGS = [a for a in CHROMIUM_ARGS if "swiftshader" not in a] + [
    "--ignore-gpu-blocklist", "--enable-gpu-rasterization", "--use-gl=angle"]


#: With ``software_2d=True``: SwiftShader draws WebGL only; the page is composited and its
#: 2D canvases rasterized by Skia on the CPU, which is what Chromium does for everything but
#: WebGL on a machine without a usable GPU. With SwiftShader doing it all (the default
#: here) its GPU process is the bottleneck of a busy page (docs/browser_tests.md).
SOFTWARE_2D_ARGS = ["--disable-gpu-compositing", "--disable-accelerated-2d-canvas",
                    "--disable-gpu-rasterization"]


def chromium_args(*, gpu: bool = False, software_2d: bool = False) -> list[str]:
    """Chromium's flags: SwiftShader for everything (default), hardware GL (``gpu``), or
    SwiftShader for WebGL only (``software_2d``)."""
    if gpu and software_2d:
        raise ValueError("gpu and software_2d exclude each other")
    if gpu:
        return list(GPU_ARGS)
    return CHROMIUM_ARGS + SOFTWARE_2D_ARGS if software_2d else list(CHROMIUM_ARGS)


def launch_chromium(playwright: Any, *, gpu: bool = False, software_2d: bool = False) -> Any:
    path = chromium_path()
    assert path is not None, browser_unavailable()
    return playwright.chromium.launch(executable_path=path, headless=True,
                                      args=chromium_args(gpu=gpu, software_2d=software_2d),
                                      timeout=PAGE_TIMEOUT * 1e3)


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


def is_local_url(url: str) -> bool:
    """True for loopback http(s)/ws(s) URLs and for data:/blob: URLs."""
    if url.startswith(("data:", "blob:")):
        return True
    host = urlparse(url).hostname or ""
    return host in ("127.0.0.1", "localhost", "::1")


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

#: Looks a scene node up in nodeRefFromName, whatever its shape (plain object keyed by
#: name in viser 1.1.1; also accepts a Map, a React ref or a function).
JS_NODE = """
window.__e2eNode = (name) => {
  const m = window.__viserMutable;
  if (!m) return null;
  let r = m.nodeRefFromName;
  if (r && r.current !== undefined && !(r instanceof Map)) r = r.current;
  if (!r) return null;
  if (r instanceof Map) return r.get(name) || null;
  if (typeof r === 'function') return r(name) || null;
  return r[name] || null;
};
"""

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


class DashPage:
    """One browser tab on the dashboard, with recorders for requests and page errors."""

    def __init__(self, page: Any, url: str) -> None:
        self.page = page
        self.url = url
        self.requests: list[str] = []
        self.websockets: list[str] = []
        self.page_errors: list[str] = []
        self.console_errors: list[str] = []
        self.blocked: list[str] = []
        page.on("request", lambda r: self.requests.append(r.url))
        page.on("websocket", lambda ws: self.websockets.append(ws.url))
        page.on("pageerror", lambda e: self.page_errors.append(str(e)))
        page.on("console", lambda m: self.console_errors.append(m.text)
                if m.type == "error" else None)
        page.add_init_script(JS_NODE)
        page.set_default_timeout(PAGE_TIMEOUT * 1e3)

    # -- loading --

    def open(self, timeout: float = PAGE_TIMEOUT) -> DashPage:
        self.page.goto(self.url, wait_until="load", timeout=timeout * 1e3)
        self.wait_ready(timeout)
        return self

    def wait_ready(self, timeout: float = PAGE_TIMEOUT) -> None:
        """Scene nodes in place and a result (its timing line) on screen."""
        deadline = time.monotonic() + timeout
        text = ""
        while time.monotonic() < deadline:
            ok = self.page.evaluate(
                "() => !!(window.__e2eNode && window.__e2eNode('/quadrotor') && "
                "window.__e2eNode('/platform'))")
            text = self.text()
            if ok and RESULT_RE.search(text):
                return
            if FAILURE_RE.search(text):
                raise AssertionError("the dashboard shows no result: "
                                     + self._status_excerpt(text))
            time.sleep(0.25)
        raise TimeoutError(f"the page showed no scene/result within {timeout:.0f} s; "
                           f"page text: {self._status_excerpt(text)!r}")

    @staticmethod
    def _status_excerpt(text: str) -> str:
        i = text.find("orbitland —")
        return text[max(i, 0):max(i, 0) + 600]

    # -- reading --

    def text(self) -> str:
        return self.page.evaluate("() => document.body ? document.body.innerText : ''")

    def status_text(self) -> str:
        """The top of the main panel: title, result line, timings and messages."""
        text = self.text()
        i = text.find("orbitland —")
        j = text.find("Timeline", i)
        return text[i:j] if i >= 0 and j > i else self._status_excerpt(text)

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
    """A new context and tab on ``url`` (not yet loaded). External requests are aborted
    and recorded in ``DashPage.blocked``, so loopback is the only network the page has."""
    context = browser.new_context(viewport=viewport or VIEWPORT)
    page = context.new_page()
    dash = DashPage(page, url)
    if block_external:
        def route(r: Any) -> None:
            if is_local_url(r.request.url):
                r.continue_()
            else:
                dash.blocked.append(r.request.url)
                r.abort()

        context.route("**/*", route)
    return context, dash


# --- PNG --------------------------------------------------------------------------------

def decode_png(data: bytes) -> np.ndarray:
    """Pixels of a PNG as (h, w, c) uint8: Pillow when installed, else :func:`png_pixels`."""
    try:
        from PIL import Image
    except ImportError:
        return png_pixels(data)
    import io

    with Image.open(io.BytesIO(data)) as img:
        return np.asarray(img.convert("RGB"))


def png_pixels(data: bytes) -> np.ndarray:
    """Decode an 8-bit RGB/RGBA/grey PNG (non-interlaced) into an (h, w, c) uint8 array.

    A tiny decoder: zlib for the data, numpy for the Up filter, plain loops for the rest.
    """
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        raise ValueError("PNG without IHDR")
    width, height, depth, color, _, _, interlace = header
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(color)
    if depth != 8 or channels is None or interlace:
        raise ValueError(f"unsupported PNG: depth {depth}, colour type {color}, "
                         f"interlace {interlace}")
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    out = np.zeros((height, stride), dtype=np.uint8)
    prev = bytearray(stride)
    bpp = channels
    for y in range(height):
        start = y * (stride + 1)
        ftype = raw[start]
        line = bytearray(raw[start + 1:start + 1 + stride])
        if ftype == 1:    # Sub
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 0xFF
        elif ftype == 2:  # Up
            line = bytearray(((np.frombuffer(line, np.uint8).astype(np.uint16)
                               + np.frombuffer(prev, np.uint8)) & 0xFF).astype(np.uint8))
        elif ftype == 3:  # Average
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 0xFF
        elif ftype == 4:  # Paeth
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = prev[i]
                c = prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 0xFF
        elif ftype != 0:
            raise ValueError(f"bad PNG filter type {ftype} in row {y}")
        out[y] = np.frombuffer(bytes(line), np.uint8)
        prev = line
    return out.reshape(height, width, channels)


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
