"""The ``orbitland_page`` fixture of the pytest plugin in real headless Chromium.

``scene_png`` is held to the 3D canvas (its size) and to ``assert_image_close``: the same
frame passes, a changed setting fails with its diff image written, and going back passes
again. ``wait_painted`` is held to the page itself: with the websocket from the server held
back (Playwright's websocket routing), it must time out and the page must still show the
old pose; once the messages are let through it returns with the page on the new pose.
"""

from __future__ import annotations

import contextlib
import socket
import threading

import numpy as np
import pytest

from orbitland_viz.testing import assert_image_close, image_difference
from orbitland_viz.testing.browser import JS_POSES, JS_VIEW, VIEWPORT, OrbitlandPage, new_tab
from orbitland_viz.testing.images import decode_png

pytestmark = pytest.mark.browser


def page_pose(page, name: str) -> np.ndarray:
    (got,) = page.page.evaluate(JS_POSES, [name])
    return np.array(got[:3])


class HoldingProxy:
    """A loopback TCP proxy in front of the app that holds back what the server sends
    while ``hold`` is set (in order; it all goes through on :meth:`release`). viser's page
    speaks websocket from a worker, out of Playwright's routing, hence a proxy."""

    def __init__(self, port: int) -> None:
        self.target = port
        self.hold = threading.Event()
        self.held_bytes = 0
        self._go = threading.Condition()
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.url = f"http://127.0.0.1:{self._listener.getsockname()[1]}"
        self._closed = False
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while not self._closed:
            try:
                client, _ = self._listener.accept()
            except OSError:
                return
            upstream = socket.create_connection(("127.0.0.1", self.target))
            threading.Thread(target=self._pipe, args=(client, upstream, False),
                             daemon=True).start()
            threading.Thread(target=self._pipe, args=(upstream, client, True),
                             daemon=True).start()

    def _pipe(self, src: socket.socket, dst: socket.socket, from_server: bool) -> None:
        try:
            while data := src.recv(65536):
                if from_server:
                    with self._go:
                        while self.hold.is_set():
                            self.held_bytes += len(data)
                            self._go.wait(0.05)
                dst.sendall(data)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                with contextlib.suppress(OSError):
                    s.shutdown(socket.SHUT_RDWR)

    def release(self) -> None:
        with self._go:
            self.hold.clear()
            self._go.notify_all()

    def close(self) -> None:
        self._closed = True
        self.release()
        self._listener.close()


@pytest.fixture
def proxied(orbitland_app, orbitland_browser):
    """(proxy, page): an OrbitlandPage, as ``orbitland_page`` builds it, loading the app
    through a :class:`HoldingProxy`."""
    proxy = HoldingProxy(orbitland_app.dashboard.port)
    context, page = new_tab(orbitland_browser, proxy.url,
                            make=lambda p: OrbitlandPage(p, orbitland_app, proxy.url))
    try:
        page.open()
        yield proxy, page
    finally:
        context.close()
        proxy.close()


def test_screenshots_golden_images_and_wait_painted(orbitland_app, proxied, tmp_path):
    proxy, page = proxied
    at_10 = orbitland_app.pose("/quadrotor", 10.0).position
    page.wait_painted()
    np.testing.assert_allclose(page_pose(page, "/quadrotor"), at_10, atol=1e-6)

    shot = decode_png(page.screenshot())
    assert shot.shape == (VIEWPORT["height"], VIEWPORT["width"], 3)
    scene = page.scene_png()
    (w, h), *_ = page.page.evaluate(JS_VIEW)
    assert decode_png(scene).shape == (h, w, 3) and w < VIEWPORT["width"]
    golden = tmp_path / "t10.png"
    golden.write_bytes(scene)
    assert_image_close(page.scene_png(), golden, out_dir=tmp_path)  # the same frame again

    # wait_painted waits for the page, not for the server: hold the server's bytes back
    proxy.hold.set()
    orbitland_app.set("platform.amplitude", 1.2)
    orbitland_app.wait_result()
    at_10_new = orbitland_app.pose("/quadrotor", 10.0).position
    assert np.abs(at_10_new - at_10).max() > 0.1
    with pytest.raises(TimeoutError, match=r"is at .* in the page"):
        page.wait_painted(timeout=3.0)
    np.testing.assert_allclose(page_pose(page, "/quadrotor"), at_10, atol=1e-6)
    assert proxy.held_bytes > 0, "nothing was held back"
    proxy.release()
    page.wait_painted()
    np.testing.assert_allclose(page_pose(page, "/quadrotor"), at_10_new, atol=1e-6)

    changed = page.scene_png()
    assert image_difference(changed, scene).fraction > 0.01
    with pytest.raises(AssertionError, match=r"t10\.diff\.png"):
        assert_image_close(changed, golden, out_dir=tmp_path)
    assert (tmp_path / "t10.diff.png").is_file()

    orbitland_app.set("platform.amplitude", 0.5)           # and back: the golden frame
    orbitland_app.wait_result()
    orbitland_app.seek(10.0)
    page.wait_painted()
    assert_image_close(page.scene_png(), golden, out_dir=tmp_path)
