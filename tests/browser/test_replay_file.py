"""The standalone HTML replay (``orbitland export-html``) played by headless Chromium from
``file://``, with no server and no network: the scene of the run must appear."""

from __future__ import annotations

import browser_helpers as bh
import pytest

import orbitland_viz as ov
from orbitland_viz import replay

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def replay_file(case1, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "replay.html"
    replay.export_html(ov.run(case1.with_values("task.duration", 8.0)), path, fps=10.0)
    return path


def test_headless_chromium_plays_the_file_offline(browser, replay_file):
    page = browser.new_page(viewport={"width": 640, "height": 480})
    errors: list[str] = []
    remote: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: None if r.url.startswith(("file:", "data:", "blob:"))
            else remote.append(r.url))
    page.add_init_script(bh.JS_NODE)
    try:
        page.goto(replay_file.as_uri())
        page.wait_for_function(
            "() => !!(window.__e2eNode && window.__e2eNode('/quadrotor')"
            " && window.__e2eNode('/platform'))", timeout=45_000)
        # The replay plays: the quadrotor and the plate move (by more than a centimetre:
        # at 10 fps of an 8 s run, a frame moves the plate by up to A_λ·ω/10 ≈ 6 cm).
        first = {n: page.evaluate(bh.JS_WORLD, n) for n in ("/quadrotor", "/platform")}
        page.wait_for_function(
            "([q, p]) => { const a = window.__e2eNode('/quadrotor').matrixWorld.elements;"
            " const b = window.__e2eNode('/platform').matrixWorld.elements;"
            " return Math.hypot(a[12] - q[0], a[13] - q[1], a[14] - q[2]) > 0.01"
            " && Math.hypot(b[12] - p[0], b[13] - p[1], b[14] - p[2]) > 0.01; }",
            arg=[first["/quadrotor"], first["/platform"]], timeout=45_000)
    finally:
        page.close()
    assert errors == []
    assert remote == []
