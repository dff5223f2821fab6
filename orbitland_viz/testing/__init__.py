"""Headless tests of the dashboard's scene, for your own CI: a pytest plugin.

``pip install 'orbitland_viz[testing]'`` registers the plugin (entry point ``pytest11``,
name ``orbitland``), which gives every test in your project these fixtures:

- ``orbitland_app`` → :class:`OrbitlandApp`: a dashboard in this process on a free
  loopback port, closed after the test. ``set(path, value)`` changes a field as its
  control would (a refused value raises :class:`~orbitland_viz.ScenarioError`),
  ``wait_result()`` returns the new :class:`~orbitland_viz.Run`, ``scene()`` is the scene
  the server sends (node name → :class:`SceneNode`), ``pose(name, t)`` a node's pose at
  timeline time t, ``run`` the run on screen. Node names: :data:`NODE_NAMES`.
- ``orbitland_page`` → :class:`OrbitlandPage`: the same app in headless Chromium
  (Debian's, through Playwright). ``screenshot()`` and ``scene_png()`` give PNG bytes,
  ``wait_painted()`` returns once the page shows the current result. Without a browser
  the test is skipped with the reason; with ``ORBITLAND_REQUIRE_BROWSER=1`` it fails.

and :func:`assert_image_close` compares a screenshot with a golden image made by
``orbitland snapshot``. docs/testing.md has the examples.

Importing this package imports neither viser nor Playwright; the classes load them when
used.
"""

from __future__ import annotations

from typing import Any

from ..scenario import ScenarioError
from .images import ImageDifference, assert_image_close, image_difference

__all__ = [
    "NODE_NAMES",
    "ImageDifference",
    "OrbitlandApp",
    "OrbitlandPage",
    "Pose",
    "ResultFailed",
    "ScenarioError",
    "SceneNode",
    "assert_image_close",
    "browser_unavailable",
    "image_difference",
]

_LAZY = {
    "NODE_NAMES": ".app", "OrbitlandApp": ".app", "Pose": ".app", "ResultFailed": ".app",
    "SceneNode": ".viser_state", "OrbitlandPage": ".browser",
    "browser_unavailable": ".browser",
}


def __getattr__(name: str) -> Any:
    # The dashboard's modules import viser: only when a test asks for them.
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
