"""The pytest plugin (entry point ``pytest11``: ``orbitland``): fixtures for your tests.

- ``orbitland_app`` (function scope): an :class:`~orbitland_viz.testing.OrbitlandApp` on
  paper case 1, stopped after the test. A test module or a conftest can choose another
  start by overriding the ``orbitland_preset`` fixture (a preset name).
- ``orbitland_page`` (function scope): an :class:`~orbitland_viz.testing.OrbitlandPage`,
  ``orbitland_app`` opened in a fresh context of headless Chromium and ready (scene and
  result on screen).
- ``orbitland_browser`` (session scope): the Chromium that the pages share.

No browser (no Playwright, no Chromium, or one that does not start) skips a test that
asks for ``orbitland_page`` with the reason; ``ORBITLAND_REQUIRE_BROWSER=1`` makes it a
failure instead (set it in CI, where a skip would hide a broken setup).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest

REQUIRE_BROWSER_ENV = "ORBITLAND_REQUIRE_BROWSER"


def browser_required() -> bool:
    """``ORBITLAND_REQUIRE_BROWSER`` is set to anything but "" or "0"."""
    return os.environ.get(REQUIRE_BROWSER_ENV, "") not in ("", "0")


def no_browser(reason: str) -> None:
    """Skip the test with ``reason``, or fail it when a browser is required."""
    if browser_required():
        pytest.fail(f"{REQUIRE_BROWSER_ENV}=1 but no browser can run: {reason}",
                    pytrace=False)
    pytest.skip(reason)


@pytest.fixture
def orbitland_preset() -> str:
    """The preset ``orbitland_app`` opens with; override it to start elsewhere."""
    return "paper-case1"


@pytest.fixture
def orbitland_app(orbitland_preset: str) -> Iterator[Any]:
    """An :class:`~orbitland_viz.testing.app.OrbitlandApp` on ``orbitland_preset``, in this
    process on a free loopback port, with its first result on screen; stopped after the
    test."""
    from .app import OrbitlandApp

    try:
        app = OrbitlandApp(preset=orbitland_preset)
    except ModuleNotFoundError as exc:  # the plugin is registered even without the extra
        pytest.fail(f"orbitland_app needs the dashboard ({exc.name} is not installed): "
                    "pip install 'orbitland_viz[testing]'", pytrace=False)
    try:
        yield app
    finally:
        app.close()


@pytest.fixture(scope="session")
def orbitland_playwright() -> Iterator[Any]:
    """Playwright's driver for the session (skips, or fails when a browser is required,
    where Playwright or Chromium is missing)."""
    from .browser import browser_unavailable

    reason = browser_unavailable()
    if reason:
        no_browser(reason)
    from playwright.sync_api import sync_playwright

    driver = sync_playwright().start()
    try:
        yield driver
    finally:
        driver.stop()


@pytest.fixture(scope="session")
def orbitland_browser(orbitland_playwright: Any) -> Iterator[Any]:
    """Debian's headless Chromium for the session, shared by every ``orbitland_page``."""
    from .browser import chromium_path, launch_chromium

    try:
        browser = RelaunchingBrowser(lambda: launch_chromium(orbitland_playwright))
    except Exception as exc:  # a broken install counts as "no browser"
        no_browser(f"Chromium at {chromium_path()} did not start: {exc}")
    try:
        yield browser
    finally:
        browser.close()


class RelaunchingBrowser:
    """A Playwright Browser that starts a new Chromium when the last one has died.

    A session shares one Chromium. Under load a renderer or the browser itself can crash
    (seen once in CI, mid-module): without this every later test of the session failed
    on the dead browser. The tests that held a context of the dead one still fail, and
    say so; the next ``new_context`` gets a live browser, and the relaunch is reported as
    a warning with the count."""

    def __init__(self, launch: Any) -> None:
        self._launch = launch
        self._browser = launch()
        self.relaunches = 0

    def _live(self) -> Any:
        if not self._browser.is_connected():
            import warnings

            self.relaunches += 1
            warnings.warn(f"Chromium had died; relaunched it ({self.relaunches} so far "
                          f"this session)", RuntimeWarning, stacklevel=3)
            self._browser = self._launch()
        return self._browser

    def __getattr__(self, name: str) -> Any:
        return getattr(self._live(), name)

    def close(self) -> None:
        if self._browser.is_connected():
            self._browser.close()


@pytest.fixture
def orbitland_page(orbitland_browser: Any, orbitland_app: Any) -> Iterator[Any]:
    """An :class:`~orbitland_viz.testing.browser.OrbitlandPage`: ``orbitland_app`` in a
    fresh browser context (1280 x 800, loopback only), with the scene, a result and the
    camera's framing on screen; closed after the test."""
    from .browser import OrbitlandPage, new_tab

    context, page = new_tab(orbitland_browser, orbitland_app.url,
                            make=lambda p: OrbitlandPage(p, orbitland_app))
    try:
        page.open()
        yield page
    finally:
        context.close()
