"""Headless Chromium on the dashboard: launching it, and one tab that reads the page.

Debian's Chromium (``/usr/bin/chromium``, ``apt-get install chromium``) is driven through
Playwright (``pip install playwright``; never ``playwright install``: no browser is
downloaded) with a software GL stack, no sandbox and no background networking.
:func:`browser_unavailable` says why a browser cannot run here, or None.

:class:`DashboardTab` is one tab on a dashboard URL: it records requests and page errors
from the first byte, waits for the scene and a result, and takes screenshots of the page
(:meth:`~DashboardTab.screenshot`) or of the 3D view alone
(:meth:`~DashboardTab.scene_png`). :class:`OrbitlandPage`, what the ``orbitland_page``
fixture yields, adds :meth:`~OrbitlandPage.wait_painted`, which compares what the page
draws with what the in-process server sent.

Nothing here imports Playwright at module level.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from typing import Any
from urllib.parse import urlparse

import numpy as np

__all__ = [
    "CHROMIUM_ARGS",
    "PAGE_TIMEOUT",
    "VIEWPORT",
    "DashboardTab",
    "OrbitlandPage",
    "browser_unavailable",
    "chromium_args",
    "chromium_path",
    "is_local_url",
    "launch_chromium",
    "new_tab",
]

#: Every page wait is bounded by this (s).
PAGE_TIMEOUT = 60.0
#: The window of every tab (CSS px); screenshots and golden images have this size.
VIEWPORT = {"width": 1280, "height": 800}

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
#: With ``gpu=True`` (a machine with a GPU): hardware GL instead of SwiftShader.
GPU_ARGS = [a for a in CHROMIUM_ARGS if "swiftshader" not in a] + [
    "--ignore-gpu-blocklist", "--enable-gpu-rasterization", "--use-gl=angle"]
#: With ``software_2d=True``: SwiftShader draws WebGL only; the page is composited and its
#: 2D canvases rasterized by Skia on the CPU, which is what Chromium does for everything but
#: WebGL on a machine without a usable GPU. With SwiftShader doing it all (the default
#: here) its GPU process is the bottleneck of a busy page (docs/browser_tests.md).
SOFTWARE_2D_ARGS = ["--disable-gpu-compositing", "--disable-accelerated-2d-canvas",
                    "--disable-gpu-rasterization"]

#: The status panel's timing line ("design … · simulate 51.2 ms · …"): shown for every
#: result, ok or flagged, so it marks "a result is on screen".
RESULT_RE = re.compile(r"simulate\s+[\d.]+\s*ms")
#: What the status panel says when there is no result at all.
FAILURE_RE = re.compile(r"No controller for this setting|the computation failed with")

#: The 3D view's canvas size in CSS px, as [[width, height], ...] (uPlot's canvases left out).
JS_VIEW = """() => [...document.querySelectorAll('canvas')].filter((c) => !c.closest('.uplot'))
  .map((c) => [c.clientWidth, c.clientHeight]).filter(([w, h]) => w > 0 && h > 0)"""

#: Looks a scene node up in nodeRefFromName (viser 1.1.1's end-to-end hook), whatever its
#: shape (a plain object keyed by name; also a Map, a React ref or a function).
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

#: Local position and quaternion (w first) of each named node, null where there is none.
JS_POSES = """(names) => names.map((name) => {
  const o = window.__e2eNode && window.__e2eNode(name);
  if (!o) return null;
  return [o.position.x, o.position.y, o.position.z,
          o.quaternion.w, o.quaternion.x, o.quaternion.y, o.quaternion.z, o.visible];
})"""

#: The trail's vertex count and sum (its line geometry), to tell one run's trail from another.
JS_LINE_SUM = """(name) => {
  const o = window.__e2eNode && window.__e2eNode(name);
  if (!o) return null;
  let n = 0, s = 0;
  o.traverse((c) => {
    const g = c.geometry;
    if (!g || !g.attributes) return;
    const a = g.attributes.instanceStart || g.attributes.position;
    if (!a) return;
    const arr = a.data ? a.data.array : a.array;
    for (let i = 0; i < arr.length; i++) s += arr[i];
    n += arr.length;
  });
  return [n, s];
}"""

#: viser's toasts cover the 3D view; pictures leave them out.
HIDE_NOTIFICATIONS_CSS = '[class*="mantine-Notification"] { display: none !important; }'

#: The camera's position in viser's world frame (the scene root's transform undone).
JS_CAMERA = """() => {
  const m = window.__viserMutable;
  const c = m && m.camera;
  if (!c) return null;
  const p = c.position.clone();
  const root = window.__e2eNode && window.__e2eNode('');
  if (root) { root.updateMatrixWorld(); p.applyMatrix4(root.matrixWorld.clone().invert()); }
  return [p.x, p.y, p.z];
}"""

#: Two animation frames: what the page has applied is then on the canvas.
JS_TWO_FRAMES = """() => new Promise((resolve) =>
  requestAnimationFrame(() => requestAnimationFrame(() => resolve(true))))"""

#: The rectangle of the 3D view that no docked panel covers, in CSS px (x, y, w, h).
JS_VIEW_CLIP = """() => {
  const canvas = [...document.querySelectorAll('canvas')].filter((c) => !c.closest('.uplot'))
    .map((c) => [c, c.getBoundingClientRect()]).filter(([, r]) => r.width > 0 && r.height > 0)
    .sort((a, b) => b[1].width * b[1].height - a[1].width * a[1].height)[0];
  if (!canvas) return null;
  const r = canvas[1];
  let left = r.left, right = r.right;
  for (const p of document.querySelectorAll('.mantine-Paper-root, [class*="Panel"]')) {
    const q = p.getBoundingClientRect();
    if (q.height < 0.8 * r.height || q.width >= 0.8 * r.width) continue;
    if (q.left <= left + 1 && q.right > left) left = Math.max(left, q.right);
    if (q.right >= right - 1 && q.left < right) right = Math.min(right, q.left);
  }
  return [left, r.top, Math.max(right - left, 1), r.height];
}"""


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
    """Why headless Chromium cannot run here, or None when it can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError as exc:
        return (f"the Python package 'playwright' is missing ({exc}); "
                "install it with: pip install 'orbitland_viz[testing]'")
    if chromium_path() is None:
        return ("no Chromium found (looked for $ORBITLAND_CHROMIUM, /usr/bin/chromium, "
                "chromium on PATH); install it with: apt-get install chromium "
                "(never 'playwright install')")
    return None


def chromium_args(*, gpu: bool = False, software_2d: bool = False) -> list[str]:
    """Chromium's flags: SwiftShader for everything (default), hardware GL (``gpu``), or
    SwiftShader for WebGL only (``software_2d``)."""
    if gpu and software_2d:
        raise ValueError("gpu and software_2d exclude each other")
    if gpu:
        return list(GPU_ARGS)
    return CHROMIUM_ARGS + SOFTWARE_2D_ARGS if software_2d else list(CHROMIUM_ARGS)


def launch_chromium(playwright: Any, *, gpu: bool = False, software_2d: bool = False) -> Any:
    """Headless Chromium (a Playwright Browser) from :func:`chromium_path`."""
    path = chromium_path()
    if path is None:
        raise RuntimeError(browser_unavailable())
    return playwright.chromium.launch(executable_path=path, headless=True,
                                      args=chromium_args(gpu=gpu, software_2d=software_2d),
                                      timeout=PAGE_TIMEOUT * 1e3)


def is_local_url(url: str) -> bool:
    """True for loopback http(s)/ws(s) URLs and for data:/blob: URLs."""
    if url.startswith(("data:", "blob:")):
        return True
    host = urlparse(url).hostname or ""
    return host in ("127.0.0.1", "localhost", "::1")


class DashboardTab:
    """One browser tab on the dashboard at ``url``, recording requests and page errors."""

    def __init__(self, page: Any, url: str) -> None:
        self.page = page
        self.url = url
        self.requests: list[str] = []
        self.websockets: list[str] = []
        self.page_errors: list[str] = []
        self.console_errors: list[str] = []
        #: External requests aborted by :func:`new_tab` (loopback is the only network).
        self.blocked: list[str] = []
        page.on("request", lambda r: self.requests.append(r.url))
        page.on("websocket", lambda ws: self.websockets.append(ws.url))
        page.on("pageerror", lambda e: self.page_errors.append(str(e)))
        page.on("console", lambda m: self.console_errors.append(m.text)
                if m.type == "error" else None)
        page.add_init_script(JS_NODE)
        page.set_default_timeout(PAGE_TIMEOUT * 1e3)

    def open(self, timeout: float = PAGE_TIMEOUT) -> DashboardTab:
        """Load the page and wait until the scene and a result are on screen."""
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

    def text(self) -> str:
        """The page's visible text."""
        return self.page.evaluate("() => document.body ? document.body.innerText : ''")

    def status_text(self) -> str:
        """The top of the main panel: title, result line, timings and messages."""
        text = self.text()
        i = text.find("orbitland —")
        j = text.find("Timeline", i)
        return text[i:j] if i >= 0 and j > i else self._status_excerpt(text)

    def open_tab(self, name: str) -> None:
        """Show one tab of the results panel ("Plots", "Phase", "Design", …)."""
        self.page.get_by_role("tab", name=re.compile(rf"^\s*{re.escape(name)}\s*$")).click()
        self.page.evaluate(JS_TWO_FRAMES)

    def hide_notifications(self) -> None:
        """Hide viser's toasts (e.g. "Software WebGL rendering detected") from pictures."""
        self.page.add_style_tag(content=HIDE_NOTIFICATIONS_CSS)

    def screenshot(self) -> bytes:
        """PNG bytes of the whole page (the window, :data:`VIEWPORT` by default), without
        viser's notification toasts."""
        self.hide_notifications()
        self.page.evaluate(JS_TWO_FRAMES)
        return self.page.screenshot(type="png", animations="disabled", caret="hide")

    def scene_png(self) -> bytes:
        """PNG bytes of the 3D view alone: the part of its canvas between the panels."""
        self.hide_notifications()
        self.page.evaluate(JS_TWO_FRAMES)
        clip = self.page.evaluate(JS_VIEW_CLIP)
        if clip is None:
            raise AssertionError("the page has no 3D canvas")
        x, y, w, h = (round(v) for v in clip)
        return self.page.screenshot(type="png", animations="disabled", caret="hide",
                                    clip={"x": x, "y": y, "width": w, "height": h})


class OrbitlandPage(DashboardTab):
    """A tab on an in-process :class:`~orbitland_viz.testing.OrbitlandApp`.

    Knowing the server's scene, it can tell when the page shows the current result
    (:meth:`wait_painted`). ``page`` is the Playwright Page for anything else.
    """

    def __init__(self, page: Any, app: Any, url: str | None = None) -> None:
        """``url``: where the page loads the app from, if not ``app.url`` (a proxy)."""
        super().__init__(page, url or app.url)
        self.app = app

    def open(self, timeout: float = PAGE_TIMEOUT) -> OrbitlandPage:
        """Load the page; return once the scene and a result are on screen and the camera
        frames the landing for this page's 3D view (:meth:`frame`)."""
        server = self.app.dashboard.server
        before = set(server.get_clients())
        super().open(timeout)
        deadline = time.monotonic() + timeout
        while True:
            # the dashboard frames a client once more on its first camera report
            framed = set(self.app.dashboard.scene.client_framings) - before
            if framed:
                break
            if time.monotonic() > deadline:
                raise TimeoutError("the server never framed this page's camera")
            time.sleep(0.05)
        self.client = server.get_clients()[max(framed)]
        self.frame(timeout)
        return self

    def frame(self, timeout: float = PAGE_TIMEOUT) -> None:
        """Frame the landing for the 3D view's own width/height and wait until the page's
        camera is there. The dashboard frames a page on its first camera report, which
        carries either the window's size or the 3D view's, whichever the browser sends
        first; a picture needs one camera, so the page is framed again here."""
        sizes = self.page.evaluate(JS_VIEW)
        if not sizes:
            raise AssertionError("the page has no 3D canvas")
        w, h = max(sizes, key=lambda s: s[0] * s[1])
        framing = self.app.dashboard.scene.frame_camera(self.client, w / h)
        deadline = time.monotonic() + timeout
        camera = None
        while time.monotonic() < deadline:
            camera = self.page.evaluate(JS_CAMERA)
            if camera is not None and np.allclose(camera, framing.position, atol=1e-6):
                self.page.evaluate(JS_TWO_FRAMES)
                return
            time.sleep(0.05)
        raise TimeoutError(f"the page's camera did not reach {framing.position} within "
                           f"{timeout:.0f} s: it is at {camera}")

    def wait_painted(self, timeout: float = PAGE_TIMEOUT) -> None:
        """Return once the page draws what the server holds now.

        Every node the server has exists in the page with the server's pose and
        visibility, the trail has the server's vertices (so it is the current run's), and
        two animation frames have been drawn since. Call it after :meth:`OrbitlandApp.set`
        and ``wait_result``, or after ``seek``/``pose``, before a screenshot.
        """
        from .viser_state import scene_node_message

        deadline = time.monotonic() + timeout
        why = "not checked yet"
        while time.monotonic() < deadline:
            self.app.wait_result(max(deadline - time.monotonic(), 0.1))
            why = self._differs(self.app.scene(), scene_node_message)
            if why is None:
                self.page.evaluate(JS_TWO_FRAMES)
                return
            time.sleep(0.1)
        raise TimeoutError(f"the page did not show the server's scene within "
                           f"{timeout:.0f} s: {why}; status: {self.status_text()!r}")

    def _differs(self, scene: dict[str, Any], node_message: Any) -> str | None:
        names = sorted(scene)
        got = self.page.evaluate(JS_POSES, names)
        for name, page_node in zip(names, got, strict=True):
            node = scene[name]
            if page_node is None:
                return f"{name} is not in the page yet"
            pos, quat, visible = (np.array(page_node[:3]), np.array(page_node[3:7]),
                                  page_node[7])
            if not np.allclose(pos, node.position, atol=1e-6):
                return f"{name} is at {pos.tolist()} in the page, {node.position.tolist()} sent"
            if min(np.abs(quat - node.wxyz).max(), np.abs(quat + node.wxyz).max()) > 1e-6:
                return f"{name} has orientation {quat.tolist()}, {node.wxyz.tolist()} sent"
            if bool(visible) != node.visible:
                return f"{name} visible={visible} in the page, {node.visible} sent"
        if "/trail" in scene:
            points = np.asarray(node_message(self.app.dashboard.server, "/trail").props.points,
                                dtype=np.float32)
            drawn = self.page.evaluate(JS_LINE_SUM, "/trail")
            want = float(points.astype(np.float64).sum())
            if drawn is None or drawn[0] != points.size or not np.isclose(
                    drawn[1], want, rtol=1e-9, atol=1e-6):
                return f"the trail in the page ({drawn}) is not the run's ({points.size}, {want})"
        return None


def new_tab(browser: Any, url: str, *, viewport: dict[str, int] | None = None,
            block_external: bool = True, make: Any = None) -> tuple[Any, Any]:
    """A new browser context and a tab (not yet loaded) on ``url``: (context, tab).

    ``make(page)`` builds the tab object (default: a :class:`DashboardTab` on ``url``).
    External requests are aborted and recorded in ``tab.blocked``, so loopback is the
    only network the page has.
    """
    context = browser.new_context(viewport=viewport or VIEWPORT)
    page = context.new_page()
    dash = make(page) if make is not None else DashboardTab(page, url)
    if block_external:
        def route(r: Any) -> None:
            if is_local_url(r.request.url):
                r.continue_()
            else:
                dash.blocked.append(r.request.url)
                r.abort()

        context.route("**/*", route)
    return context, dash
