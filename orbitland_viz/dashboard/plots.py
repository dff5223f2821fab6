"""Time series (uPlot) and the phase portrait (Plotly) of one run.

uPlot suits the time series: updating a few thousand samples costs well under a
millisecond on the server. The browser gets at most ``MAX_POINTS`` samples per trace,
picked by :func:`decimation_indices` (evenly spaced sample indices, first and last kept);
the pushed numbers are exactly the run's arrays at those indices, nothing is averaged.

A pinned run (the "ghost" of :mod:`.share_panel`) adds one dashed, faded series per trace
to every chart: the pinned run's numbers at the same decimated time base as the current
run. When both runs have the same sample times (the usual case: a parameter changed,
not the duration) these are exactly the pinned run's arrays at the same indices;
otherwise the pinned run is interpolated linearly onto the current run's times, and is
NaN (a gap) outside its own time span.

uPlot only draws data whose x increases, so the phase portrait (x, ẋ) — the paper's
Fig. 3 — is a Plotly figure; Plotly re-sends the whole figure on every update, so it is
updated only when a new result arrives, with a decimated trajectory.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

import numpy as np
import plotly.graph_objects as go

from .. import plate_motion
from ..charts import BLUE, CHARTS, ORANGE, RED, Chart, lateral_title, tilt_name
from ..pipeline import Run
from ..scene_model import even_indices

#: Samples per trace sent to the browser (a 60 s run at 1 kHz has 60001).
MAX_POINTS = 2000
#: Samples of the trajectory in the phase portrait (Plotly sends JSON text).
PHASE_POINTS = 1500



def decimation_indices(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """At most ``max_points`` evenly spaced indices into ``n`` samples, first and last kept."""
    return even_indices(n, max_points)




def chart_data(run: Run, chart: Chart, idx: np.ndarray) -> tuple[np.ndarray, ...]:
    """(t, y1, …) at the sample indices ``idx``: exactly the run's numbers."""
    return (np.asarray(run.t[idx], dtype=np.float64),
            *(np.asarray(tr.get(run, idx), dtype=np.float64) for tr in chart.traces))


def same_data(a: tuple[np.ndarray, ...] | None, b: tuple[np.ndarray, ...]) -> bool:
    """Whether two charts' data are equal array by array (NaN equal to NaN): viser
    re-sends a tuple of arrays on every assignment, so an unchanged chart is skipped."""
    return a is not None and len(a) == len(b) and all(
        x.shape == y.shape and np.array_equal(x, y, equal_nan=True)
        for x, y in zip(a, b, strict=True))


#: How a ghost series is drawn: the trace's colour, faded, dashed.
GHOST_ALPHA = 0.5
GHOST_DASH = (6.0, 4.0)
GHOST_SUFFIX = " (pinned)"


def _faded(color: str, alpha: float = GHOST_ALPHA) -> str:
    r, g, b = (int(color[i:i + 2], 16) for i in (1, 3, 5))
    return f"rgba({r}, {g}, {b}, {alpha})"


def series_options(chart: Chart, ghost: bool = False) -> tuple[dict[str, Any], ...]:
    """uPlot series of a chart: x, the traces, and with ``ghost`` the pinned run's."""
    series: list[dict[str, Any]] = [{"label": "t (s)"}]
    series += [{"label": tr.label, "stroke": tr.color, "width": 1.5} for tr in chart.traces]
    if ghost:
        series += [{"label": tr.label + GHOST_SUFFIX, "stroke": _faded(tr.color),
                    "width": 1.5, "dash": GHOST_DASH} for tr in chart.traces]
    return tuple(series)


def ghost_data(ghost: Run, chart: Chart, t: np.ndarray,
               idx: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """The pinned run's traces at the times ``t`` of the chart shown.

    ``idx`` are the current run's decimation indices; when the pinned run has the same
    sample times, its own samples at ``idx`` are used (no interpolation). Otherwise it is
    interpolated onto ``t``, NaN outside its time span.
    """
    same = (idx is not None and len(ghost.t) > (int(idx[-1]) if len(idx) else -1)
            and np.array_equal(np.asarray(ghost.t[idx], dtype=np.float64), t))
    out = []
    every = np.arange(len(ghost.t))
    for tr in chart.traces:
        if same:
            out.append(np.asarray(tr.get(ghost, idx), dtype=np.float64))
            continue
        y = np.asarray(tr.get(ghost, every), dtype=np.float64)
        gt = np.asarray(ghost.t, dtype=np.float64)
        v = np.interp(t, gt, y)
        v[(t < gt[0]) | (t > gt[-1])] = np.nan
        out.append(v)
    return tuple(out)


def uplot_options(chart: Chart) -> dict[str, Any]:
    """Series, scales and axes for one chart (x is time in s, not a UNIX date)."""
    return {
        "series": series_options(chart),
        "scales": {"x": {"time": False}},
        "axes": ({"label": "t (s)"}, {"label": chart.y_label}),
        # Hovering one chart shows the cursor at the same time in all of them.
        "cursor": {"sync": {"key": "orbitland-t"}},
    }


class TimeSeries:
    """The uPlot charts of the Plots tab (and the pinned run's ghost series)."""

    def __init__(self, gui: Any, run: Run | None, server: Any = None) -> None:
        self.handles: dict[str, Any] = {}
        self.indices = np.zeros(0, dtype=int)
        self._server = server
        self._run: Run | None = run
        self._ghost: Run | None = None
        self._sent: dict[str, tuple[np.ndarray, ...]] = {}
        self._shown: dict[str, bool] = {}
        self._lock = threading.RLock()
        for chart in CHARTS:
            data = (self._data(run, chart) if run is not None
                    else tuple(np.zeros(2) for _ in range(len(chart.traces) + 1)))
            # before the first run: the charts of any run (the default deck is still)
            shown = chart.applies is None if run is None else chart.applies_to(run.scenario)
            self._shown[chart.key] = shown
            self.handles[chart.key] = gui.add_uplot(
                data=data, title=f"{chart.title} ({chart.y_label})", aspect=2.0,
                visible=shown, **uplot_options(chart))

    def _data(self, run: Run, chart: Chart) -> tuple[np.ndarray, ...]:
        self.indices = decimation_indices(len(run.t))
        return chart_data(run, chart, self.indices)

    @property
    def ghost(self) -> Run | None:
        with self._lock:
            return self._ghost

    def shows(self, run: Run) -> bool:
        """Whether the charts already show ``run``'s trajectory (drawn from the preview
        that :func:`pipeline.run` handed over before the metrics existed)."""
        with self._lock:
            shown = self._run
            return (shown is not None and shown.t is run.t and shown.state is run.state
                    and shown.scenario == run.scenario)

    def show(self, run: Run) -> None:
        with self._lock:
            if self.shows(run):          # nothing to compute or send
                self._run = run
                return
            self._run = run
            self._render(run, series_changed=False)

    def set_ghost(self, ghost: Run | None) -> None:
        """Pin ``ghost`` (its traces stay, dashed) or remove the ghost series (None)."""
        with self._lock:
            self._ghost = ghost
            if self._run is not None:
                self._render(self._run, series_changed=True)

    def _render(self, run: Run, *, series_changed: bool) -> None:
        idx = decimation_indices(len(run.t))
        tilt = tilt_name(run)
        ghost = self._ghost
        # Series and data of a chart must arrive together (uPlot needs one array per
        # series), so they go out in one atomic batch.
        with self._atomic():
            for chart in CHARTS:
                handle = self.handles[chart.key]
                data = chart_data(run, chart, idx)
                if ghost is not None:
                    data = (*data, *ghost_data(ghost, chart, data[0], idx))
                if series_changed:
                    handle.series = series_options(chart, ghost is not None)
                if series_changed or not same_data(self._sent.get(chart.key), data):
                    handle.data = data
                    self._sent[chart.key] = data
                shown = chart.applies_to(run.scenario)
                if self._shown.get(chart.key) != shown:
                    handle.visible = shown
                    self._shown[chart.key] = shown
                if chart.key == "y2":
                    handle.title = f"{tilt} error y2 ({chart.y_label})"
                elif chart.key == "y":
                    handle.title = f"{lateral_title(run)} ({chart.y_label})"
        self.indices = idx

    def _atomic(self) -> Any:
        return self._server.atomic() if self._server is not None else contextlib.nullcontext()


#: The two phase portraits: state columns, names, title.
PORTRAITS = {
    "x": (0, 6, "(x, ẋ)", "(λ*, λ̇*)", "Phase portrait (x, ẋ), cf. Fig. 3", "x (m)", "ẋ (m/s)"),
    "y": (1, 7, "(y, ẏ)", "(λ_y*, λ̇_y*)",
          "Lateral phase portrait (y, ẏ) and the plate's lateral orbit", "y (m)",
          "ẏ (m/s)"),
}


#: The phase portrait's trace of the plate's own curve when it has harmonics.
PLATE_TRACE = "plate (λ*, λ̇*), true"
REALIZED_TRACE = "realized orbit (limit system)"


def _empty_phase_figure(axis: str = "x") -> go.Figure:
    _, _, traj, orb, title, xl, yl = PORTRAITS[axis]
    fig = go.Figure(layout={"template": "plotly_white"})
    fig.add_trace(go.Scatter(x=[], y=[], mode="lines", name=f"trajectory {traj}",
                             line={"color": BLUE, "width": 1}))
    fig.add_trace(go.Scatter(x=[], y=[], mode="lines", name=f"orbit {orb}",
                             line={"color": RED, "width": 2}))
    fig.add_trace(go.Scatter(x=[], y=[], mode="markers", name="start",
                             marker={"symbol": "x", "size": 11, "color": "black"}))
    fig.update_layout(
        title={"text": title, "font": {"size": 13}},
        xaxis_title=xl, yaxis_title=yl,
        margin={"l": 50, "r": 10, "t": 40, "b": 45},
        legend={"orientation": "h", "y": -0.2},
    )
    return fig


def phase_data(run: Run, max_points: int = PHASE_POINTS, axis: str = "x"
               ) -> dict[str, np.ndarray]:
    """The traces of a phase portrait: trajectory, orbit, start point (and the plate).

    ``axis="x"``: (x, ẋ) and the design's orbit, (34) or, with ``platform.harmonics``, the
    realized orbit of the inverse design, whose plate curve (λ*, λ̇*) is then ``"plate"``
    (2 × n; 2 × 0 otherwise); ``"y"``: (y, ẏ) and the plate's lateral orbit
    λ_y*(t) = A_y sin(2πt/T + ϑ_y) (a point at 0 for the paper's plate).
    """
    p = run.scenario.platform
    t = np.linspace(0.0, p.period, 241)
    if axis == "x":
        lam, lamd, _ = run.design.orbit(t)
    else:
        lam = p.amplitude_y * np.sin(p.omega * t + p.phase_y)
        lamd = p.amplitude_y * p.omega * np.cos(p.omega * t + p.phase_y)
    plate = np.zeros((2, 0))
    if axis == "x" and p.harmonics:
        # the orbit above is the realized one; the plate's own curve is λ*(t) itself
        lp, lpd, _ = plate_motion.motion(t, p.amplitude, p.period, p.phase, p.harmonics)
        plate = np.array([lp, lpd])
    i, j = PORTRAITS[axis][:2]
    idx = decimation_indices(len(run.t), max_points)
    # 5 decimals (10 µm) is far below what the figure resolves and halves the JSON.
    return {
        "x": np.round(run.state[idx, i], 5), "xdot": np.round(run.state[idx, j], 5),
        "lam": np.round(np.asarray(lam), 5), "lamdot": np.round(np.asarray(lamd), 5),
        "start": np.array([run.state[0, i], run.state[0, j]]),
        "plate": np.round(plate, 5),
    }


class PhasePortrait:
    """The Plotly phase portrait; its traces are updated in place (building a fresh
    figure with a template costs ~35 ms, updating the data ~3 ms)."""

    def __init__(self, gui: Any, run: Run | None, axis: str = "x") -> None:
        self.axis = axis
        self.figure = _empty_phase_figure(axis)
        self.handle = gui.add_plotly(self.figure, aspect=1.0,
                                     config={"displayModeBar": False})
        if run is not None:
            self.show(run)

    def show(self, run: Run) -> None:
        d = phase_data(run, axis=self.axis)
        fig = self.figure
        has_plate = d["plate"].shape[1] > 0
        # The plate's true (λ*, λ̇*) is a fourth trace only when it differs from the
        # orbit (harmonics): the paper's figure keeps its three traces.
        if has_plate and len(fig.data) == 3:
            fig.add_trace(go.Scatter(x=[], y=[], mode="lines", name=PLATE_TRACE,
                                     line={"color": ORANGE, "width": 1.5, "dash": "dash"}))
        elif not has_plate and len(fig.data) > 3:
            fig.data = fig.data[:3]
        with fig.batch_update():
            fig.data[0].x, fig.data[0].y = d["x"], d["xdot"]
            fig.data[1].x, fig.data[1].y = d["lam"], d["lamdot"]
            fig.data[2].x, fig.data[2].y = d["start"][:1], d["start"][1:]
            if has_plate:
                fig.data[3].x, fig.data[3].y = d["plate"][0], d["plate"][1]
            fig.data[1].name = (REALIZED_TRACE if has_plate
                                else f"orbit {PORTRAITS[self.axis][3]}")
            note = still_note(d, self.axis)
            fig.layout.annotations = () if note is None else (go.layout.Annotation(
                text=note, showarrow=False, xref="paper", yref="paper", x=0.5, y=0.62,
                font={"size": 12}),)
        self.handle.figure = fig


#: How far a portrait's traces must spread to be more than the start point, m and m/s.
STILL_SPAN = 1e-9


def still_note(d: dict[str, np.ndarray], axis: str) -> str | None:
    """The line a portrait shows when nothing in it moves (the paper's plate has no
    lateral motion, so with y0 = ẏ0 = 0 and no wind the (y, ẏ) portrait is one point):
    a lone start marker on a zoomed-in grid would otherwise read as a broken plot."""
    horizontal = np.concatenate([d["x"], d["lam"], d["plate"][0], d["start"][:1]])
    vertical = np.concatenate([d["xdot"], d["lamdot"], d["plate"][1], d["start"][1:]])
    if max(np.ptp(horizontal), np.ptp(vertical)) > STILL_SPAN:
        return None
    name = PORTRAITS[axis][2]
    return (f"{name} stays at its start ({d['start'][0]:.3g}, {d['start'][1]:.3g}): "
            "nothing moves on this axis in this setting")
