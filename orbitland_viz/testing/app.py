"""A dashboard for tests: the real server in this process, driven as a user would.

:class:`OrbitlandApp` wraps :class:`~orbitland_viz.dashboard.DashboardApp` with what a
test needs and nothing of viser's: change a field through its control
(:meth:`~OrbitlandApp.set`), wait for the result (:meth:`~OrbitlandApp.wait_result`), and
read the scene the server sends to browsers (:meth:`~OrbitlandApp.scene`,
:meth:`~OrbitlandApp.pose`). It is what the ``orbitland_app`` fixture yields.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..pipeline import Run
from ..scenario import Scenario, ScenarioError
from .viser_state import SceneNode, scene_state

__all__ = ["NODE_NAMES", "OrbitlandApp", "Pose", "ResultFailed"]

#: The scene's node names and what each shows. They are stable: a rename is a breaking
#: change of this API. ``/ghost/*`` exist only while a run is pinned (Share → Pin).
NODE_NAMES: dict[str, str] = {
    "/quadrotor": "the vehicle (GLB mesh), posed at the timeline time",
    "/platform": "the plate on its cart (GLB mesh), at λ*(t), λ_y*(t) and the plate altitude",
    "/track": "the rail the cart runs on (GLB mesh), long enough for the plate's travel",
    "/ground": "the ground grid under the landing",
    "/trail": "the vehicle's path over the whole run (line segments)",
    "/orbit": "the designed orbit (λ*, λ̇*) drawn at the start altitude (line segments)",
    "/lights": "the lights' parent frame (viser's)",
    "/lights/sky": "the hemisphere light",
    "/WorldAxes": "viser's world axes, hidden",
    "/ghost/quadrotor": "the pinned run's vehicle, translucent, at the same time",
    "/ghost/trail": "the pinned run's path",
}

DEFAULT_TIMEOUT = 60.0


class ResultFailed(AssertionError):
    """The change was computed but gave no run: the message is the one on screen."""


class Pose:
    """A node's pose in the viewer's z-up frame: ``position`` (3,), ``wxyz`` (4,)."""

    __slots__ = ("position", "wxyz")

    def __init__(self, position: np.ndarray, wxyz: np.ndarray) -> None:
        self.position = np.asarray(position, dtype=float)
        self.wxyz = np.asarray(wxyz, dtype=float)

    def __iter__(self):  # position, wxyz = app.pose(...)
        return iter((self.position, self.wxyz))

    def __repr__(self) -> str:
        return f"Pose(position={self.position.tolist()}, wxyz={self.wxyz.tolist()})"


class OrbitlandApp:
    """One dashboard: its own viser server on a free loopback port, in this process.

    ``OrbitlandApp(preset="paper-case2")`` starts it and returns once the first result is
    on screen; :meth:`close` (or leaving a ``with`` block) stops it. ``dashboard`` is the
    underlying :class:`~orbitland_viz.dashboard.DashboardApp` for anything not covered here.
    ``deadline_s`` is how long the dashboard gives one computation before it abandons it
    (None, the default here: no limit, a test's own ``wait_result(timeout=...)`` bounds
    the wait; the interactive dashboard uses 5 s).
    """

    def __init__(self, preset: str = "paper-case1", scenario: Scenario | None = None, *,
                 host: str = "127.0.0.1", deadline_s: float | None = None) -> None:
        from ..dashboard import create_app

        self.dashboard = create_app(host=host, port=0, scenario=scenario, preset=preset,
                                    deadline_s=deadline_s)

    # --- life -------------------------------------------------------------------------

    @property
    def url(self) -> str:
        """``http://127.0.0.1:<port>``: open it in a browser (``orbitland_page`` does)."""
        return self.dashboard.url

    def close(self) -> None:
        self.dashboard.stop()

    def __enter__(self) -> OrbitlandApp:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- changing it ------------------------------------------------------------------

    @property
    def fields(self) -> tuple[str, ...]:
        """The paths :meth:`set` accepts, one per control, in display order."""
        return tuple(self.dashboard.controls.keys())

    def set(self, path: str, value: Any) -> None:
        """Change one field as its control in the Setup panel would.

        ``path`` is the field's Scenario path (``"platform.period"``), with an index for an
        entry of a vector (``"gains.theta[2]"``, ``"uncertainty.wind_mean[0]"``) or a
        harmonic row (``"platform.harmonics[0].amplitude"``); :attr:`fields` lists them.
        ``value`` is in the control's unit, which its label states: degrees for angles,
        milliseconds for ``uncertainty.measurement_delay``, SI units otherwise.

        The value is validated by the Scenario exactly as the GUI does it. A refused value
        raises :class:`~orbitland_viz.ScenarioError` (field, value, allowed range); the
        control is put back and the dashboard shows the refusal, as for a user.
        """
        from ..dashboard.controls import apply_value

        controls = self.dashboard.controls
        spec = controls.specs.get(path)
        if spec is None:
            raise ScenarioError(path, value, "is not a dashboard control; the controls are "
                                + ", ".join(controls.keys()))
        refusal: ScenarioError | None = None
        try:
            apply_value(controls.scenario, spec, value)
        except ScenarioError as exc:
            refusal = exc
        accepted = self.dashboard.set_value(path, value)  # the GUI's own path, either way
        if refusal is not None or not accepted:
            raise refusal or ScenarioError(path, value, "was refused by the control: "
                                           + str(self.dashboard.last_error))

    def load_preset(self, name: str) -> None:
        """Select a preset (``"paper-case2"``) as the Preset dropdown does."""
        self.dashboard.load_preset(name)

    def wait_result(self, timeout: float = DEFAULT_TIMEOUT) -> Run:
        """The run on screen once every change so far is computed and shown.

        Raises :class:`TimeoutError` after ``timeout`` s, and :class:`ResultFailed` (an
        AssertionError) when the last change gave no run (a design that does not exist,
        a computation that failed): the message is the one the dashboard shows, and the
        last good run stays on screen (:attr:`run`).
        """
        if not self.dashboard.wait_idle(timeout):
            raise TimeoutError(f"the dashboard was still computing after {timeout:g} s")
        outcome = self.dashboard.last_outcome
        run = self.dashboard.current_run
        if outcome is not None and outcome.run is None:
            raise ResultFailed(str(self.dashboard.last_error))
        if run is None:
            raise ResultFailed(f"no result on screen: {self.dashboard.last_error}")
        return run

    @property
    def run(self) -> Run | None:
        """The :class:`~orbitland_viz.Run` on screen (the last good one after a failure)."""
        return self.dashboard.current_run

    @property
    def scenario(self) -> Scenario:
        """The last valid scenario, as the controls show it."""
        return self.dashboard.scenario

    # --- the timeline and the scene ---------------------------------------------------

    def seek(self, t: float) -> None:
        """Pause the shared timeline at time ``t`` (s, clamped to the run) and show it."""
        playback = self.dashboard.playback
        playback.pause()
        playback.seek(t)

    def scene(self) -> dict[str, SceneNode]:
        """The scene as the server sends it to every browser: node name (see
        :data:`NODE_NAMES`) → :class:`SceneNode` (position, wxyz in the viewer's z-up
        frame, visibility, colour)."""
        return scene_state(self.dashboard.server)

    def pose(self, name: str, t: float) -> Pose:
        """The pose the server sends for node ``name`` at timeline time ``t``.

        The timeline is paused at ``t`` (:meth:`seek`) and stays there, so the scene and a
        page show that time afterwards. Nodes that do not move (``/track``, ``/orbit``…)
        give their fixed pose.
        """
        self.seek(t)
        node = self.scene().get(name)
        if node is None:
            raise KeyError(f"no scene node {name!r}; the scene has "
                           + ", ".join(sorted(self.scene())))
        return Pose(node.position, node.wxyz)
