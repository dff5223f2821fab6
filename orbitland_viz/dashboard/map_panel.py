"""The "Map" tab: a design map of the current setting over any two numeric fields
(:func:`orbitland_viz.maps.sweep`), computed in the background.

Pick the two fields (any number of the Scenario, vector entries as ``gains.theta[2]``),
their ranges and points, and what to colour by (the outcome or one metric). Each cell is
the current setting with the two fields set, designed (where the fields change the
design) and run. It runs on the Basin tab's machinery (:class:`~.basin_panel.
BackgroundSweep`: one map at a time on the panel's thread pool, progress, Cancel, the
newest request wins, a failure keeps the last map). The cross marks the current setting's
values of the two fields and follows the controls; a change of anything else marks the
map out of date. Hovering a cell shows its numbers, or why the Scenario refused it.

Loading a cell: viser's Plotly element sends no click events to Python (viser 1.1), but
its 3D scene does (:mod:`.map_board`): *Map in the 3D view* puts the map in front of the
viewer's camera, and a click on a cell there loads it. In the tab itself a cell is picked
with the two *cell* dropdowns (the grid's values; the pick is ringed on the map) and
*Load cell into Setup* makes it the dashboard's setting.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import plotly.graph_objects as go
import viser

from .. import basin, maps
from ..map_picture import COLOURS, RAMP
from ..maps import COLOUR_BY, METRICS, STATUS_NAMES, Axis, MapResult
from ..scenario import Scenario, ScenarioError
from .basin_panel import BackgroundSweep, _Job, changed_fields
from .map_board import MapBoards
from .share_panel import offer_download

NPZ_NAME = "orbitland_map.npz"
PNG_NAME = "orbitland_map.png"
POINT_CHOICES: dict[str, int] = {"5": 5, "11": 11, "21": 21}
DEFAULT_POINTS = "11"
DEFAULT_X = ("platform.period", 2.0, 10.0)
DEFAULT_Y = ("platform.amplitude", 0.1, 1.0)
NO_CELL = "(no map yet)"
INTRO = (
    "For which values of two fields does the current setting land, and how well? Each "
    "cell is the current setting with the two fields set (a vector entry is written "
    "with its index from 0, e.g. gains.theta[2] = Θ's weight on y2), designed where the "
    "fields change the design, and run. **Colour by** the outcome (green landed, orange "
    "off the plate, blue never descended, dark red diverged, violet no design, light grey "
    "refused: hover for why) or one metric (dark: the good end). The cross is the current "
    "setting; pick a cell below the map, or tick *Map in the 3D view* and click one "
    "there, to load it."
)
#: The outcomes in the order of the status heat map's colour bands.
_ORDER = tuple(COLOURS)


def _rgb(c: Any) -> str:
    r, g, b = (int(v) for v in c)
    return f"rgb({r},{g},{b})"


def _band_scale() -> list:
    n = len(_ORDER)
    out = []
    for k, code in enumerate(_ORDER):
        out += [[k / n, _rgb(COLOURS[code])], [(k + 1) / n, _rgb(COLOURS[code])]]
    return out


STATUS_SCALE = _band_scale()
METRIC_SCALE = [[k / (len(RAMP) - 1), _rgb(c)] for k, c in enumerate(RAMP)]


def _fmt(v: float) -> str:
    return "—" if not math.isfinite(v) else f"{v:.4g}"


def hover_text(res: MapResult) -> list[list[str]]:
    """One text per cell (rows: y values, columns: x values)."""
    rows = []
    for j, yv in enumerate(res.y.values):
        row = []
        for i, xv in enumerate(res.x.values):
            head = f"{res.x.field} = {xv:.4g}, {res.y.field} = {yv:.4g}"
            code = int(res.status[i, j])
            msg = str(res.message[i, j])
            if msg:
                row.append(f"{head}<br><b>{STATUS_NAMES[code]}</b>: " + _wrap(msg))
                continue
            lines = [f"{head}<br><b>{STATUS_NAMES[code]}</b>"]
            for name, m in METRICS.items():
                if name != "landed":
                    unit = f" {m.unit}" if m.unit else ""
                    lines.append(f"{m.label}: {_fmt(float(getattr(res, name)[i, j]))}{unit}")
            row.append("<br>".join(lines))
        rows.append(row)
    return rows


def _wrap(text: str, width: int = 70) -> str:
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + len(w) + 1 > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    return "<br>".join([*lines, line])


def map_figure(res: MapResult | None, metric: str, marker: tuple[float, float] | None,
               picked: tuple[int, int] | None = None) -> go.Figure:
    """The heat map: outcome colours underneath, the metric's ramp over the cells that
    have it; the cross at the current setting, a ring round the picked cell."""
    fig = go.Figure(layout={"template": "plotly_white"})
    if res is None:
        fig.add_annotation(text="No map yet: press Compute map.", showarrow=False,
                           xref="paper", yref="paper", x=0.5, y=0.5, font={"size": 14})
        fig.update_layout(margin={"l": 10, "r": 10, "t": 10, "b": 10},
                          xaxis={"visible": False}, yaxis={"visible": False})
        return fig
    text = hover_text(res)
    band = np.vectorize(lambda c: _ORDER.index(int(c)) + 0.5)(res.status).T.astype(float)
    fig.add_trace(go.Heatmap(x=res.x.values, y=res.y.values, z=band, zmin=0,
                             zmax=len(_ORDER), colorscale=STATUS_SCALE, showscale=False,
                             text=text, hoverinfo="text", xgap=1, ygap=1, name="outcome"))
    if metric != "status":
        m = METRICS[metric]
        z = res.metric(metric).T
        fig.add_trace(go.Heatmap(
            x=res.x.values, y=res.y.values, z=z, colorscale=METRIC_SCALE,
            reversescale=not m.lower_is_better, text=text, hoverinfo="text", xgap=1, ygap=1,
            name=metric, colorbar={"title": {"text": m.label + (f" [{m.unit}]" if m.unit
                                                                else ""), "side": "right"},
                                   "thickness": 12}))
    if marker is not None:
        fig.add_trace(go.Scatter(
            x=[marker[0]], y=[marker[1]], mode="markers", name="current setting",
            marker={"symbol": "x-thin", "size": 16, "line": {"width": 3, "color": "black"}},
            hovertemplate="current setting<br>%{x:.4g}, %{y:.4g}<extra></extra>",
            showlegend=False))
    if picked is not None:
        i, j = picked
        fig.add_trace(go.Scatter(
            x=[res.x.values[i]], y=[res.y.values[j]], mode="markers", name="picked cell",
            marker={"symbol": "circle-open", "size": 18, "line": {"width": 3,
                                                                   "color": "white"}},
            hoverinfo="skip", showlegend=False))
    fig.update_layout(margin={"l": 60, "r": 10, "t": 10, "b": 45},
                      xaxis={"title": {"text": res.x.field}, "zeroline": False},
                      yaxis={"title": {"text": res.y.field}, "zeroline": False})
    return fig


def summary_text(res: MapResult) -> str:
    c = res.counts()
    parts = ", ".join(f"{k} **{v}**" if k == "landed" else f"{k} {v}"
                      for k, v in c.items() if v or k == "landed")
    done = "" if res.complete else " · **cancelled** (grey: not run)"
    return (f"**{res.scenario.control.landing}**, {res.shape[0]} × {res.shape[1]} cells over "
            f"({res.x.field}, {res.y.field}): {parts} · {res.designs} designs · "
            f"{res.elapsed:.1f} s{done}")


def map_key(scenario: Scenario, res: MapResult) -> Scenario | None:
    """What the map depends on: the scenario with its two fields set to the map's first
    cell (None when even that is refused)."""
    try:
        return maps.with_fields(scenario, {res.x.field: res.x.lo, res.y.field: res.y.lo})
    except ScenarioError:
        return None


def _cell_label(field: str, v: float) -> str:
    return f"{field} = {v:.4g}"


class MapPanel(BackgroundSweep):
    """The Map tab. ``get_scenario`` returns the dashboard's current (valid) scenario;
    ``apply(scenario, reason)`` makes a scenario the dashboard's setting."""

    def __init__(self, gui: Any, get_scenario: Callable[[], Scenario],
                 apply: Callable[[Scenario, str], None], *, workers: int = 1) -> None:
        self._init_sweep(get_scenario, workers, "orbitland-map")
        self._apply = apply
        self.result: MapResult | None = None
        self._fields = maps.numeric_fields(get_scenario())
        # (map, colour, cross, picked cell) of the figure on screen
        self._drawn: tuple = (None, "status", None, None)
        gui.add_markdown(INTRO)
        self.inputs: dict[str, tuple[Any, Any, Any, Any]] = {}
        for name, (field, lo, hi) in (("x", DEFAULT_X), ("y", DEFAULT_Y)):
            f = gui.add_dropdown(f"{name} field", tuple(self._fields), initial_value=field)
            a = gui.add_number(f"{name} from", lo, step=0.01)
            b = gui.add_number(f"{name} to", hi, step=0.01)
            n = gui.add_dropdown(f"{name} points", tuple(POINT_CHOICES),
                                 initial_value=DEFAULT_POINTS)
            f.on_update(lambda e, name=name: self._field_changed(name, e.target.value))
            self.inputs[name] = (f, a, b, n)
        self.metric = gui.add_dropdown("colour by", COLOUR_BY, initial_value="status",
                                       hint="The outcome, or one metric of each cell.")
        self.compute_button = gui.add_button("Compute map", icon=viser.Icon.GRID_DOTS)
        self.cancel_button = gui.add_button("Cancel", color="gray", disabled=True)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.state = gui.add_markdown("*No map yet: press Compute map.*")
        self.plot = gui.add_plotly(map_figure(None, "status", None), aspect=1.0,
                                   config={"displayModeBar": False})
        self.summary = gui.add_markdown("")
        self.board_box = gui.add_checkbox(
            "Map in the 3D view", False, disabled=True,
            hint="Show the map in front of your camera in the 3D view: a click on a cell "
                 "there loads it into the Setup.")
        self.boards = MapBoards(self._board_clicked)
        self.cell_x = gui.add_dropdown("cell x", (NO_CELL,), initial_value=NO_CELL)
        self.cell_y = gui.add_dropdown("cell y", (NO_CELL,), initial_value=NO_CELL)
        self.cell_info = gui.add_markdown("")
        self.load_button = gui.add_button(
            "Load cell into Setup", icon=viser.Icon.PLAYER_PLAY, disabled=True,
            hint="Make the picked cell (ringed on the map) the dashboard's setting.")
        self.npz_button = gui.add_button(
            "Download map (NPZ)", icon=viser.Icon.DOWNLOAD, disabled=True,
            hint=f"{NPZ_NAME}: every cell's numbers and messages, the axes and the "
                 "configuration as JSON (numpy.load(..., allow_pickle=False)).")
        self.png_button = gui.add_button(
            "Download map (PNG)", icon=viser.Icon.PHOTO, disabled=True,
            hint=f"{PNG_NAME}: the map coloured as shown, the current setting ringed.")
        self.compute_button.on_click(lambda _e: self.compute())
        self.cancel_button.on_click(lambda _e: self.cancel())
        self.metric.on_update(lambda _e: self.redraw())
        self.cell_x.on_update(lambda _e: self.redraw())
        self.cell_y.on_update(lambda _e: self.redraw())
        self.load_button.on_click(lambda _e: self.load_cell())
        self.board_box.on_update(lambda e: self.toggle_board(e.client, e.target.value))
        self.npz_button.on_click(lambda e: offer_download(e.client, NPZ_NAME, self.map_npz()))
        self.png_button.on_click(lambda e: offer_download(e.client, PNG_NAME, self.map_png()))

    # --- the axes -----------------------------------------------------------------------

    def axes(self) -> tuple[Axis, Axis]:
        """The two axes the inputs describe (ScenarioError naming what is wrong)."""
        out = []
        for name in ("x", "y"):
            f, a, b, n = self.inputs[name]
            out.append(Axis(f.value, float(a.value), float(b.value),
                            POINT_CHOICES.get(n.value, POINT_CHOICES[DEFAULT_POINTS])))
        if out[0].field == out[1].field:
            raise ScenarioError("map.y field", out[1].field, "must be another field than x")
        return out[0], out[1]

    def _field_changed(self, name: str, field: Any) -> None:
        """A new field: its range starts at the current value ± 50 % (± 1 at zero)."""
        try:
            v = maps.field_value(self._get_scenario(), field)
        except ScenarioError as exc:
            self.state.content = f"**Refused:** {exc}."
            return
        lo, hi = (0.5 * v, 1.5 * v) if v > 0 else (1.5 * v, 0.5 * v) if v < 0 else (-1, 1)
        _, a, b, _ = self.inputs[name]
        a.value, b.value = float(f"{lo:.6g}"), float(f"{hi:.6g}")
        self.follow()

    def compute(self) -> None:
        """Refuse bad axes at once (the message names them), else start the map."""
        try:
            self.axes()
        except ScenarioError as exc:
            self.state.content = f"**Refused:** {exc}."
            return
        super().compute()

    # --- following the setting ----------------------------------------------------------

    def scenario_changed(self, scenario: Scenario) -> None:
        """A new valid setting: move the cross, say whether the map is still current."""
        self.follow(scenario)

    def follow(self, scenario: Scenario | None = None) -> None:
        self.redraw(scenario)
        with self._lock:
            res = self.result
        if res is not None and not self.busy:
            self.state.content = self._state_text(res, scenario or self._get_scenario())

    def _marker(self, res: MapResult, scenario: Scenario) -> tuple[float, float]:
        return (maps.field_value(scenario, res.x.field), maps.field_value(scenario, res.y.field))

    def picked(self) -> tuple[int, int] | None:
        """The (i, j) of the cell the two cell dropdowns name, or None."""
        with self._lock:
            res = self.result
        if res is None:
            return None
        labels = ([_cell_label(res.x.field, v) for v in res.x.values],
                  [_cell_label(res.y.field, v) for v in res.y.values])
        try:
            return labels[0].index(self.cell_x.value), labels[1].index(self.cell_y.value)
        except ValueError:
            return None

    def redraw(self, scenario: Scenario | None = None) -> None:
        with self._lock:
            res = self.result
        metric = self.metric.value if self.metric.value in COLOUR_BY else "status"
        picked = self.picked()
        marker = None if res is None else self._marker(res, scenario or self._get_scenario())
        drawn = (res, metric, marker, picked)
        # a change elsewhere leaves the figure as it is (the map compared by identity)
        if res is not self._drawn[0] or drawn[1:] != self._drawn[1:]:
            self.plot.figure = map_figure(res, metric, marker, picked)
            self._drawn = drawn
            self.boards.update(res, metric, picked, marker)
        if res is not None and picked is not None:
            cell = res.cell(*picked)
            if cell["message"]:
                self.cell_info.content = f"Picked cell: **{cell['status']}**: {cell['message']}"
            else:
                self.cell_info.content = (
                    f"Picked cell: **{cell['status']}**, time to land "
                    f"{_fmt(cell['time_to_land'])} s, offset {_fmt(cell['offset'])} m, peak "
                    f"tilt {_fmt(cell['max_tilt'])}°, max |μ| {_fmt(cell['max_multiplier'])}")
            self.load_button.disabled = int(res.status[picked]) == maps.REFUSED

    def toggle_board(self, client: Any, on: bool) -> None:
        """Show the map in ``client``'s 3D view, in front of its camera, or take it away."""
        with self._lock:
            res = self.result
        if client is None:
            return
        if on and res is not None:
            metric = self.metric.value if self.metric.value in COLOUR_BY else "status"
            self.boards.show(client, res, metric, self.picked(),
                             self._marker(res, self._get_scenario()))
        else:
            self.boards.hide(client)

    def _board_clicked(self, cell: tuple[int, int]) -> None:
        """A click on the board's cell (i, j): pick it below the map and load it."""
        with self._lock:
            res = self.result
        if res is None or not (0 <= cell[0] < res.shape[0] and 0 <= cell[1] < res.shape[1]):
            return
        self.cell_x.value = _cell_label(res.x.field, res.x.values[cell[0]])
        self.cell_y.value = _cell_label(res.y.field, res.y.values[cell[1]])
        self.redraw()
        self.load_cell(cell)

    def load_cell(self, cell: tuple[int, int] | None = None) -> Scenario | None:
        """Make the cell (default: the picked one) the dashboard's setting; None (and
        the reason on screen) for a refused cell."""
        with self._lock:
            res = self.result
        cell = self.picked() if cell is None else cell
        if res is None or cell is None:
            return None
        try:
            scenario = res.cell_scenario(*cell)
        except ScenarioError as exc:
            self.state.content = f"**Refused:** {exc}."
            return None
        i, j = cell
        self._apply(scenario, f"map cell {res.x.field} = {res.x.values[i]:.4g}, "
                              f"{res.y.field} = {res.y.values[j]:.4g}")
        return scenario

    # --- files --------------------------------------------------------------------------

    def map_png(self) -> bytes | None:
        """The map as shown (its colouring), the current setting ringed, or None."""
        with self._lock:
            res = self.result
        if res is None:
            return None
        try:
            current = maps.with_fields(res.scenario, dict(zip(
                (res.x.field, res.y.field), self._marker(res, self._get_scenario()),
                strict=True)))
        except ScenarioError:
            current = res.scenario
        metric = self.metric.value if self.metric.value in COLOUR_BY else "status"
        return basin.png_bytes(dataclasses.replace(res, scenario=current).image(metric))

    # --- the job ------------------------------------------------------------------------

    def _make_job(self, scenario: Scenario) -> _Job:
        return _Job(scenario, threading.Event())

    def _sweep(self, job: _Job, progress: Callable[[int, int], None]) -> MapResult:
        x, y = self.axes()
        return maps.sweep(job.scenario, x=x, y=y, executor=self._executor,
                          workers=self._workers, progress=progress, cancel=job.cancel)

    def _show(self, res: MapResult) -> None:
        xs = tuple(_cell_label(res.x.field, v) for v in res.x.values)
        ys = tuple(_cell_label(res.y.field, v) for v in res.y.values)
        marker = self._marker(res, self._get_scenario())
        # pick the cell nearest the current setting
        i = int(np.argmin(np.abs(res.x.values - marker[0])))
        j = int(np.argmin(np.abs(res.y.values - marker[1])))
        self.cell_x.options, self.cell_y.options = xs, ys
        self.cell_x.value, self.cell_y.value = xs[i], ys[j]
        self.npz_button.disabled = self.png_button.disabled = False
        self.board_box.disabled = False
        self.summary.content = summary_text(res)
        self.redraw()
        self.state.content = self._state_text(res, self._get_scenario())

    @staticmethod
    def _state_text(res: MapResult, current: Scenario) -> str:
        a, b = map_key(res.scenario, res), map_key(current, res)
        changed = changed_fields(a, b) if a is not None and b is not None else ["the setting"]
        if not changed:
            return "Map of the current setting."
        shown = ", ".join(changed[:4]) + (" …" if len(changed) > 4 else "")
        return (f"**Out of date**: computed before {shown} changed. Press Compute map for "
                "the current setting.")

