"""Fixtures of the real-browser tests: headless Chromium against ``python app.py``.

- ``browser`` (session): Debian's Chromium driven by Playwright, the pytest plugin's
  ``orbitland_browser`` (:mod:`orbitland_viz.testing.plugin`). Without Chromium or the
  ``playwright`` package the browser tests are skipped with the reason; with
  ``ORBITLAND_REQUIRE_BROWSER=1`` (set by ``.ci/run``) they fail instead.
- ``server`` (session): ``python app.py --host 127.0.0.1 --port <free port>`` as a
  subprocess, ready once it answers HTTP on its port; stopped (Ctrl-C, then kill) in
  teardown. When a test fails, the server's stdout and the tail of its stderr are attached
  to the report. One server for the session: it starts in 10-70 s (first result, numba).
- ``dash`` (module): one browser context and tab on the server, recording every request,
  websocket and page error from the first byte, and ready once the scene and a result are
  shown. Tests in a module share it (a page load costs seconds with software GL); each
  leaves the dashboard as it found it.

Every wait is bounded (see the constants in :mod:`browser_helpers`).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import browser_helpers as bh
import pytest

from orbitland_viz.testing.plugin import browser_required, no_browser

#: ORBITLAND_REQUIRE_BROWSER=1 (set by .ci/run): no browser fails instead of skipping.
REQUIRE = browser_required()

#: Servers started by this session, newest last: the report hook shows their logs.
_SERVERS: list[bh.DashboardServer] = []


@pytest.fixture(scope="session")
def browser_ready() -> None:
    reason = bh.browser_unavailable()
    if reason:
        no_browser(reason)


@pytest.fixture(scope="session")
def playwright_driver(browser_ready, orbitland_playwright) -> Any:
    """Playwright, started once: the plugin's (orbitland_viz.testing.plugin)."""
    return orbitland_playwright


@pytest.fixture(scope="session")
def browser(orbitland_browser) -> Any:
    """The session's Chromium: the plugin's, shared with ``orbitland_page``."""
    return orbitland_browser


def start_server(*extra_args: str) -> bh.DashboardServer:
    server = bh.DashboardServer(tuple(extra_args))
    _SERVERS.append(server)
    try:
        server.wait_ready()
    except Exception:
        server.stop()
        raise
    return server


def stop_server(server: bh.DashboardServer) -> None:
    server.stop()
    if server in _SERVERS:
        _SERVERS.remove(server)
    server.cleanup()


@pytest.fixture(scope="session")
def server(browser_ready) -> Iterator[bh.DashboardServer]:
    s = start_server()
    try:
        yield s
    finally:
        stop_server(s)


@pytest.fixture(scope="module")
def dash(browser, server) -> Iterator[bh.DashPage]:
    context, d = bh.new_dash(browser, server.url)
    try:
        d.open()
        yield d
    finally:
        context.close()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    if report.failed and _SERVERS and "browser" in item.keywords:
        server = _SERVERS[-1]
        state = "running" if server.alive() else f"exited ({server.proc.returncode})"
        report.sections.append((f"dashboard server (pid {server.pid}, {state})",
                                server.log_tail()))
    return report
