"""The live browser dashboard on viser (``python app.py``, ``orbitland dashboard``).

Modules, one idea each:

- :mod:`.app`: server construction (:func:`create_app`, :class:`DashboardApp`) and the CLI;
- :mod:`.controls`: one validated GUI input per Scenario field, presets, reset;
- :mod:`.worker`: the single background thread (coalescing, newest wins, generations);
- :mod:`.deferred`: the other tabs' views, brought up to date once the changes pause;
- :mod:`.scene`: the 3D nodes (/quadrotor, /platform, /track, /ground, /trail, /orbit,
  and /ghost/quadrotor, /ghost/trail for a pinned run), lighting and camera framing;
- :mod:`.playback`: the shared timeline and its thread;
- :mod:`.plots`: uPlot time series and the Plotly phase portrait;
- :mod:`.diagnostics`: R(t), the gain, Floquet multipliers, the Gramian;
- :mod:`.touchdown`: the landing verdict and numbers;
- :mod:`.status`: busy state, timings and messages;
- :mod:`.share_panel`: the Share folder — downloads (HTML replay, CSV, summary and
  configuration JSON), loading a configuration (upload, code) and pin/compare;
- :mod:`.viser_internals`: every viser internal relied on, and the check of them.

One server, one scenario, one result and one timeline are shared by every connected
browser. The GUI-free core (:mod:`orbitland_viz`) never imports this package.
"""

from .app import DashboardApp, create_app, main

__all__ = ["DashboardApp", "create_app", "main"]
