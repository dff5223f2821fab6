"""``orbitland snapshot``: one frame of the dashboard as a PNG, for golden images and docs.

The dashboard runs in this process (:class:`~.app.OrbitlandApp`), headless Chromium opens
it exactly as the ``orbitland_page`` fixture does (same window, same flags, same camera
framing), the timeline is paused at ``t`` and the picture is taken once the page shows the
server's scene (:meth:`~.browser.OrbitlandPage.wait_painted`). So a golden image made with

    orbitland snapshot --preset paper-case1 --t 10 --out frame.png

is what ``orbitland_page.scene_png()`` gives in a test after ``orbitland_app.seek(10)``.
"""

from __future__ import annotations

import time

from ..scenario import Scenario

#: The results panel's tabs, as ``--tab`` takes them.
TABS = ("Plots", "Phase", "Design", "Touchdown", "Basin", "Map", "Robustness")
#: How long a tab's charts get to draw after it is shown (Plotly lays out asynchronously).
TAB_SETTLE_S = 1.5


def take_snapshot(scenario: Scenario, t: float, *, page: bool = False,
                  tab: str | None = None, viewport: dict[str, int] | None = None,
                  preset: str | None = None) -> bytes:
    """PNG bytes of the dashboard on ``scenario`` paused at timeline time ``t``: the 3D
    view alone, or with ``page`` the whole window showing results tab ``tab``. ``preset``
    names the preset the scenario comes from, so that the Setup shows it and its lesson."""
    from playwright.sync_api import sync_playwright

    from .app import OrbitlandApp
    from .browser import OrbitlandPage, browser_unavailable, launch_chromium, new_tab

    reason = browser_unavailable()
    if reason:
        raise RuntimeError(reason)
    with OrbitlandApp(preset=preset or "paper-case1", scenario=scenario) as app, \
            sync_playwright() as driver:
        browser = launch_chromium(driver)
        try:
            context, tab_page = new_tab(browser, app.url, viewport=viewport,
                                        make=lambda p: OrbitlandPage(p, app))
            tab_page.open()
            if tab is not None:
                tab_page.open_tab(tab)
            app.seek(t)
            tab_page.wait_painted()
            if tab is not None:
                time.sleep(TAB_SETTLE_S)
            png = tab_page.screenshot() if page else tab_page.scene_png()
            context.close()
            return png
        finally:
            browser.close()
