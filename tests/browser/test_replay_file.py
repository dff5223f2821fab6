"""The standalone HTML replay (``orbitland export-html``) played by headless Chromium from
``file://``, with no server and no network: the scene of the run must appear."""

from __future__ import annotations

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
    try:
        page.goto(replay_file.as_uri())
        page.wait_for_function(
            "() => { const m = window.__viserMutable?.nodeRefFromName;"
            " return !!(m && m['/quadrotor'] && m['/platform']); }", timeout=45_000)
        page.wait_for_timeout(500)
    finally:
        page.close()
    assert errors == []
    assert remote == []
