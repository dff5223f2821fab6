"""The camera of a page in real headless Chromium ends framed for its own 3D view.

viser reports the canvas's size (the whole window before the panels dock, the view between
them after), and the dashboard frames again on each new size
(orbitland_viz/dashboard/camera_framing.py): the camera must end where the scene's framing
for the docked view puts it. On a 2240 × 1000 window that view is 1328 px wide; reading
its report as a window and taking the panels off once more would frame for 416 px, which
frames differently (wider than ~0.9 of its height, the framing is set by the height).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from orbitland_viz.dashboard.app import DOCKED_PANELS_PX
from orbitland_viz.testing.browser import JS_CAMERA, JS_VIEW, new_tab

pytestmark = pytest.mark.browser

WIDE = {"width": 2240, "height": 1000}
STEADY_S = 1.5


def test_a_wide_page_ends_framed_for_the_view_between_its_docked_panels(orbitland_browser,
                                                                        orbitland_app):
    scene = orbitland_app.dashboard.scene
    context, tab = new_tab(orbitland_browser, orbitland_app.url, viewport=WIDE)
    try:
        tab.open()
        # docked, and framed for it, for STEADY_S on end: a framing for the window that
        # a later report of the docked view would undo does not count
        deadline = time.monotonic() + 60.0
        view = camera = want = since = None
        while time.monotonic() < deadline:
            sizes = tab.page.evaluate(JS_VIEW)
            view = max(sizes, key=lambda s: s[0] * s[1]) if sizes else None
            camera = tab.page.evaluate(JS_CAMERA)
            framed = False
            if view and camera is not None:
                want = scene.framing_for(view[0] / view[1]).position
                framed = (view[0] == WIDE["width"] - DOCKED_PANELS_PX
                          and np.allclose(camera, want, rtol=0.0, atol=1e-6))
            since = (since or time.monotonic()) if framed else None
            if since is not None and time.monotonic() - since > STEADY_S:
                break
            time.sleep(0.1)
        assert view == [WIDE["width"] - DOCKED_PANELS_PX, WIDE["height"]], view
        np.testing.assert_allclose(camera, want, rtol=0.0, atol=1e-6)
        (framing,) = scene.client_framings.values()
        np.testing.assert_allclose(framing.position, want, rtol=0.0, atol=1e-12)
        assert not tab.page_errors
    finally:
        context.close()
