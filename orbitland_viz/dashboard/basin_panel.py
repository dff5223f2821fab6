"""The "Basin" tab: the landing-basin map of the current design, computed in the background.

Each cell is one start over the two initial-state fields the "axes" dropdown picks ((x, ẋ)
by default; (y, ẏ) and (x, y) map the lateral axis, docs/lateral.md); everything else is
the current setting, strategy included (Options → landing strategy), so switching the
strategy and computing again shows how far the phase-locked landing widens the basin
(issue 7, docs/phase_locked.md). The sweep is :func:`orbitland_viz.basin.sweep` with the
panel's own thread pool as executor: the compiled closed loop releases the GIL, so the map
fills on one core while the other keeps the sliders live. The current initial state is
marked on the map and follows the controls; a change of anything else (the axes included)
marks the map out of date (or recomputes it, when "recompute on every change" is on).

One sweep at a time: a new request cancels the running one (its chunks not yet started
are dropped, :func:`basin.sweep` returns within ~0.2 s), and a result that is no longer the
newest request is never shown. A failed sweep (a design with no controller, a bad range)
keeps the last map on screen and says why.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import io
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import plotly.graph_objects as go
import viser

from .. import basin
from ..basin import BasinResult
from ..scenario import Scenario, ScenarioError
from ..share import differences
from .share_panel import offer_download

log = logging.getLogger(__name__)

#: Fixed names of the map's downloads (never a name from the user).
NPZ_NAME = "orbitland_basin.npz"
PNG_NAME = "orbitland_basin.png"
#: Largest half-ranges of the map: those the initial state's x and ẋ accept.
SPAN_MAX_X, SPAN_MAX_XDOT = 100.0, 50.0
#: The maps the tab offers: the two initial-state fields of :data:`basin.AXES` they sweep.
AXIS_CHOICES: dict[str, tuple[str, str]] = {
    "x, ẋ": ("x", "xdot"), "y, ẏ": ("y", "ydot"), "x, y": ("x", "y")}
DEFAULT_AXES = "x, ẋ"
#: Half-range limit and unit of each axis (the initial state's own ranges).
_SPAN_LIMITS = {"x": (SPAN_MAX_X, "m"), "y": (SPAN_MAX_X, "m"),
                "xdot": (SPAN_MAX_XDOT, "m/s"), "ydot": (SPAN_MAX_XDOT, "m/s")}
#: How each axis reads in the hover text.
_AXIS_SYMBOL = {"x": ("x(0)", "m"), "y": ("y(0)", "m"), "xdot": ("ẋ(0)", "m/s"),
                "ydot": ("ẏ(0)", "m/s")}
GRID_CHOICES: dict[str, int] = {"7 × 7": 7, "11 × 11": 11, "21 × 21": 21}
DEFAULT_GRID = "11 × 11"
INTRO = (
    "Where can the vehicle start from and still land? Each cell is one start over the "
    "two initial-state fields of **axes** ((x(0), ẋ(0)), (y(0), ẏ(0)) or (x(0), y(0))); "
    "everything else is the current setting, the landing strategy of "
    "Options included. **Green**: landed on the plate (bright: at its centre, dark: at its "
    "edge); **orange**: touched down off the plate; **blue**: never descended within the "
    "task (phase-locked: never locked); **dark red**: diverged, flipped or hit the ground. "
    "The cross is the current initial state."
)

#: The outcomes other than landed, in the order of their bands on the colour scale.
_BANDS = (basin.MISSED, basin.NO_TOUCHDOWN, basin.DIVERGED, basin.NOT_RUN)
# Heat-map scores: landed ∈ [0, 1] (offset / half the plate), then one band per outcome.
_SCORE = {code: 1.5 + n for n, code in enumerate(_BANDS)}
_ZMAX = 1.0 + len(_BANDS)


def _rgb(c: Any) -> str:
    r, g, b = (int(v) for v in c)
    return f"rgb({r},{g},{b})"


#: The colours of :mod:`orbitland_viz.basin`'s PNG, as a piecewise Plotly colour scale.
COLORSCALE = [[0.0, _rgb(basin.LANDED_NEAR)], [1.0 / _ZMAX, _rgb(basin.LANDED_FAR)]]
for _n, _code in enumerate(_BANDS):
    COLORSCALE += [[(1.0 + _n) / _ZMAX, _rgb(basin.COLOURS[_code])],
                   [(2.0 + _n) / _ZMAX, _rgb(basin.COLOURS[_code])]]


def legend_entries(res: BasinResult | None) -> list[tuple[str, str]]:
    """(label, colour) of the map's legend: every outcome, "not run" only when some
    start was not run."""
    out = [(f"{basin.LEGEND[basin.LANDED]} (bright: centre)", _rgb(basin.LANDED_NEAR))]
    for code in _BANDS:
        if code != basin.NOT_RUN or (res is not None and not res.complete):
            out.append((basin.LEGEND[code], _rgb(basin.COLOURS[code])))
    return out


def map_key(scenario: Scenario, axes: tuple[str, str] = ("x", "xdot")) -> Scenario:
    """What a map over ``axes`` depends on: the scenario with the two swept fields taken
    out."""
    return scenario.replace(initial_state=dataclasses.replace(
        scenario.initial_state, **{a: 0.0 for a in axes}))


def start_of(scenario: Scenario, axes: tuple[str, str]) -> tuple[float, float]:
    """The scenario's start on the map's two axes (where the cross goes)."""
    return (float(getattr(scenario.initial_state, axes[0])),
            float(getattr(scenario.initial_state, axes[1])))


def heat_scores(res: BasinResult) -> np.ndarray:
    """(nv, nx) heat-map values, row j = ẋ0[j]: landed cells offset/(plate/2) in [0, 1]."""
    z = basin.plate_fraction(res)
    for code, score in _SCORE.items():
        z[res.status == code] = score
    return z.T


def hover_text(res: BasinResult) -> list[list[str]]:
    """One line per cell (rows: the second axis, columns: the first): outcome, offset,
    touchdown time."""
    (n0, u0), (n1, u1) = (_AXIS_SYMBOL[a] for a in res.axes)
    rows = []
    for j, v0 in enumerate(res.xdot0):
        row = []
        for i, x0 in enumerate(res.x0):
            code = int(res.status[i, j])
            text = (f"{n0} = {x0:+.3f} {u0}, {n1} = {v0:+.3f} {u1}: "
                    f"{basin.STATUS_NAMES[code]}")
            if code == basin.DIVERGED:
                text += f" ({basin.SIM_STATUS[int(res.sim_status[i, j])]})"
            elif code == basin.NO_TOUCHDOWN:
                text += " (never descended within the task)"
            if math.isfinite(res.offset[i, j]):
                text += (f", {100 * res.offset[i, j]:.1f} cm off the centre at "
                         f"t = {res.touchdown_time[i, j]:.1f} s")
            if math.isfinite(res.lock_time[i, j]):
                text += f", locked at t = {res.lock_time[i, j]:.1f} s"
            row.append(text)
        rows.append(row)
    return rows


def basin_figure(res: BasinResult | None, marker: tuple[float, float],
                 axes: tuple[str, str] | None = None) -> go.Figure:
    """The heat map (first axis right, second up; by default x0 and ẋ0) with the current
    initial state as a cross. ``axes`` defaults to the map's own."""
    axes = axes or (res.axes if res is not None else ("x", "xdot"))
    (n0, u0), (n1, u1) = (_AXIS_SYMBOL[a] for a in axes)
    fig = go.Figure(layout={"template": "plotly_white"})
    if res is not None:
        fig.add_trace(go.Heatmap(
            x=res.x0, y=res.xdot0, z=heat_scores(res), zmin=0.0, zmax=_ZMAX,
            colorscale=COLORSCALE, showscale=False, text=hover_text(res),
            hoverinfo="text", xgap=1, ygap=1, name="starts"))
    fig.add_trace(go.Scatter(
        x=[marker[0]], y=[marker[1]], mode="markers", name="current initial state",
        marker={"symbol": "x-thin", "size": 16, "line": {"width": 3, "color": "black"}},
        hovertemplate=f"current initial state<br>{n0} = %{{x:.3f}} {u0}<br>{n1} = "
                      f"%{{y:.3f}} {u1}<extra></extra>", showlegend=False))
    if res is not None:         # the legend: one square per outcome, no data of its own
        for label, colour in legend_entries(res):
            fig.add_trace(go.Scatter(
                x=[None], y=[None], mode="markers", name=label, hoverinfo="skip",
                marker={"symbol": "square", "size": 12, "color": colour}))
    fig.update_layout(
        margin={"l": 55, "r": 10, "t": 10, "b": 45}, showlegend=res is not None,
        legend={"orientation": "h", "yanchor": "top", "y": -0.15, "x": 0.0,
                "font": {"size": 10}},
        xaxis={"title": {"text": basin.AXIS_LABELS[axes[0]]}, "zeroline": False},
        yaxis={"title": {"text": basin.AXIS_LABELS[axes[1]]}, "zeroline": False})
    return fig


def summary_text(res: BasinResult) -> str:
    c = res.counts()
    med = res.median_offset
    med_s = "—" if math.isnan(med) else f"{1e3 * med:.1f} mm"
    done = "" if res.complete else (f" · **cancelled**: {c['not run']} starts not run "
                                    "(grey)")
    over = ", ".join(_AXIS_SYMBOL[a][0] for a in res.axes)
    return (f"**{res.strategy}**, {res.x0.size} × {res.xdot0.size} starts over ({over}): "
            f"landed "
            f"**{c['landed']}** ({100 * res.landed_fraction:.0f}%), off the plate "
            f"{c['missed']}, never descended {c['no touchdown']}, diverged "
            f"{c['diverged']} · median offset {med_s} · {_times(res)} · "
            f"{res.elapsed:.1f} s{done}")


def _times(res: BasinResult) -> str:
    """The time to land over every start: median and 95th percentile ("never" if more
    than that share did not land)."""
    t = res.landing_times()

    def show(v: float) -> str:
        return "never" if math.isinf(v) else f"{v:.1f} s"
    return f"time to land: median {show(t['median_s'])}, p95 {show(t['p95_s'])}"


def changed_fields(old: Scenario, new: Scenario) -> list[str]:
    """Dotted paths of the fields that differ (for the "out of date" line)."""
    return [f"{group}.{name}" for group, values in differences(new, old).items()
            for name in values]


@dataclasses.dataclass
class _Job:
    scenario: Scenario
    cancel: threading.Event
    axes: tuple[str, str] = ("x", "xdot")
    done: threading.Event = dataclasses.field(default_factory=threading.Event)


class BackgroundSweep:
    """One sweep at a time on a thread of its own, over the panel's own thread pool, with
    progress, cancel and "newest request wins" (the module docstring): the machinery of
    the Basin tab, shared by the Robustness tab (robustness_panel.py).

    A panel sets ``compute_button``, ``cancel_button``, ``progress``, ``state`` and
    ``result``, calls :meth:`_init_sweep`, and implements :meth:`_sweep` (compute, in the
    job's thread) and :meth:`_show` (put a new result on screen). ``NOUN`` names what it
    computes in the status texts."""

    NOUN = "map"

    def map_npz(self) -> bytes | None:
        """The result on screen as NPZ bytes (its ``save_npz``), or None."""
        with self._lock:
            res = self.result
        if res is None:
            return None
        buf = io.BytesIO()
        res.save_npz(buf)
        return buf.getvalue()

    def _init_sweep(self, get_scenario: Callable[[], Scenario], workers: int,
                    thread_name: str) -> None:
        self._get_scenario = get_scenario
        self._lock = threading.RLock()
        self._job: _Job | None = None
        self._executor = cf.ThreadPoolExecutor(max_workers=workers,
                                               thread_name_prefix=thread_name)
        self._workers = workers
        self._thread_name = thread_name

    def _make_job(self, scenario: Scenario) -> _Job:
        return _Job(scenario, threading.Event())

    def _sweep(self, job: _Job, progress: Callable[[int, int], None]) -> Any:
        raise NotImplementedError

    def _show(self, res: Any) -> None:
        raise NotImplementedError

    @property
    def busy(self) -> bool:
        with self._lock:
            return self._job is not None and not self._job.done.is_set()

    def compute(self) -> None:
        """Start a sweep of the current scenario (cancelling a running one)."""
        scenario = self._get_scenario()
        with self._lock:
            if self._job is not None:
                self._job.cancel.set()
            job = self._make_job(scenario)
            self._job = job
        self.compute_button.disabled = True
        self.cancel_button.disabled = False
        self.progress.value = 0.0
        self.progress.visible = True
        self.state.content = f"*Computing the {self.NOUN}…*"
        threading.Thread(target=self._run, args=(job,), name=f"{self._thread_name}-job",
                         daemon=True).start()

    def cancel(self) -> None:
        """Stop the running sweep; what is done stays."""
        with self._lock:
            if self._job is not None:
                self._job.cancel.set()

    def wait(self, timeout: float = 60.0) -> bool:
        """True once the newest requested sweep is finished (or failed, or cancelled)."""
        with self._lock:
            job = self._job
        return True if job is None else job.done.wait(timeout)

    def stop(self) -> None:
        self.cancel()
        self._executor.shutdown(wait=False, cancel_futures=True)

    def _newest(self, job: _Job) -> bool:
        with self._lock:
            return self._job is job

    def _run(self, job: _Job) -> None:
        try:
            last = [0.0]

            def progress(done: int, total: int) -> None:
                now = time.monotonic()
                if self._newest(job) and (now - last[0] > 0.1 or done == total):
                    last[0] = now
                    self.progress.value = 100.0 * done / max(total, 1)

            res = self._sweep(job, progress)
        except ScenarioError as exc:   # DesignError included: no controller, bad range
            self._finish(job, None, f"The {self.NOUN} was not computed: {exc}.")
        except Exception as exc:       # the server must survive anything a sweep raises
            log.exception("dashboard: the %s sweep failed", self.NOUN)
            self._finish(job, None, f"The {self.NOUN} failed with {type(exc).__name__}: "
                                    f"{exc}.")
        else:
            self._finish(job, res, None)

    def _finish(self, job: _Job, res: Any, error: str | None) -> None:
        try:
            with self._lock:
                newest = self._job is job
                if newest and res is not None:
                    self.result = res
                kept = self.result
            if not newest:          # a newer request owns the panel now
                return
            self.progress.visible = False
            self.compute_button.disabled = False
            self.cancel_button.disabled = True
            if res is not None:
                self._show(res)
            else:
                keep = (f" The last {self.NOUN} stays on screen." if kept is not None
                        else "")
                self.state.content = f"**{error}**{keep}"
        except Exception:
            log.exception("dashboard: showing the %s failed", self.NOUN)
        finally:
            job.done.set()


class BasinPanel(BackgroundSweep):
    """The Basin tab. ``get_scenario`` returns the dashboard's current (valid) scenario."""

    def __init__(self, gui: Any, get_scenario: Callable[[], Scenario], *,
                 workers: int = 1,
                 defer: Callable[[str, Callable[[], None]], None] | None = None) -> None:
        """``defer(name, update)``: run ``update`` later (the dashboard's
        :class:`~.deferred.Deferred`, since this tab is rarely the one on screen); None:
        at once."""
        self._init_sweep(get_scenario, workers, "orbitland-basin")
        self._defer = defer
        self.result: BasinResult | None = None
        self._axes: tuple[str, str] = AXIS_CHOICES[DEFAULT_AXES]
        self._marker = start_of(get_scenario(), self._axes)
        # (map, marker, axes) the figure on screen was drawn with
        self._drawn: tuple[Any, tuple[float, float], tuple[str, str]] = (
            None, self._marker, self._axes)

        gui.add_markdown(INTRO)
        self.axes = gui.add_dropdown(
            "axes", tuple(AXIS_CHOICES), initial_value=DEFAULT_AXES,
            hint="The two initial-state fields the map sweeps; (y, ẏ) and (x, y) show the "
                 "lateral axis (Options → lateral: stabilized steers it, ignored does not).")
        self.grid = gui.add_dropdown("grid", tuple(GRID_CHOICES), initial_value=DEFAULT_GRID,
                                     hint="Starts per axis; 21 × 21 is the map of issue 7.")
        # Each box is the range of one axis of the map: its label follows the axes.
        self.x_span = gui.add_number("x(0) range ± (m)", 1.0, step=0.05,
                                     hint="The map spans x(0) ∈ [−r, r].")
        self.xdot_span = gui.add_number("ẋ(0) range ± (m/s)", 1.0, step=0.05,
                                        hint="The map spans ẋ(0) ∈ [−r, r].")
        self.fast = gui.add_checkbox(
            "stop each run at touchdown", True,
            hint="Decide each start once it has touched down and the plan has reached the "
                 "plate: about twice as fast; the same map unless a run fails after "
                 "landing.")
        self.auto = gui.add_checkbox(
            "recompute on every change", False,
            hint="Off: a change marks the map out of date and the button computes it. "
                 "On: every change starts a new map (it shares the 2 cores with the "
                 "sliders).")
        self.compute_button = gui.add_button("Compute map", icon=viser.Icon.GRID_DOTS)
        self.cancel_button = gui.add_button("Cancel", color="gray", disabled=True)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.state = gui.add_markdown("*No map yet: press Compute map.*")
        self.plot = gui.add_plotly(basin_figure(None, self._marker), aspect=1.0,
                                   config={"displayModeBar": False})
        self.summary = gui.add_markdown("")
        self.npz_button = gui.add_button(
            "Download map (NPZ)", icon=viser.Icon.DOWNLOAD, disabled=True,
            hint=f"{NPZ_NAME}: status, offsets, touchdown times per start, the axes and the "
                 "configuration as JSON (numpy.load(..., allow_pickle=False)).")
        self.png_button = gui.add_button(
            "Download map (PNG)", icon=viser.Icon.PHOTO, disabled=True,
            hint=f"{PNG_NAME}: the heat map, ẋ(0) up, x(0) right, the current start "
                 "ringed.")
        self.compute_button.on_click(lambda _e: self.compute())
        self.cancel_button.on_click(lambda _e: self.cancel())
        self.auto.on_update(lambda _e: self._auto_toggled())
        self.axes.on_update(lambda e: self._axes_changed(e.target.value))
        self._spans = {"x": 1.0, "xdot": 1.0}
        self.x_span.on_update(lambda e: self._span_changed("x", e.target.value))
        self.xdot_span.on_update(lambda e: self._span_changed("xdot", e.target.value))
        self.npz_button.on_click(lambda e: self.download_npz(e.client))
        self.png_button.on_click(lambda e: self.download_png(e.client))

    # --- public API ---------------------------------------------------------------------

    def scenario_changed(self, scenario: Scenario, *, now: bool = False) -> None:
        """Follow a new valid setting: move the marker, mark the map out of date (later,
        through ``defer``, unless ``now``: a change made in this tab)."""
        with self._lock:
            axes = self._axes
            marker = start_of(scenario, axes)
            res = self.result
            self._marker = marker
            job = self._job
        running = job if job is not None and not job.done.is_set() else None
        # The map this change makes out of date: the one being computed, else the one shown.
        ref = running if running is not None else res
        if self.auto.value and ref is not None and (
                ref.axes != axes or map_key(ref.scenario, axes) != map_key(scenario, axes)):
            self.compute()
            return
        if self._defer is None or now:
            self.follow()
        else:
            self._defer("basin", self.follow)

    def follow(self) -> None:
        """Redraw the cross where the current initial state is (if it moved) and say
        whether the map is still the current setting's."""
        with self._lock:
            res, marker, axes = self.result, self._marker, self._axes
        drawn = self._drawn
        if drawn[0] is not res or drawn[1:] != (marker, axes):
            self._draw(res, marker, axes)
        if res is not None and not self.busy:
            self.state.content = self._state_text(res, self._get_scenario(), axes)

    def _draw(self, res: BasinResult | None, marker: tuple[float, float],
              axes: tuple[str, str]) -> None:
        self.plot.figure = basin_figure(res, marker, axes)
        self._drawn = (res, marker, axes)

    def _axes_changed(self, choice: Any) -> None:
        """A new pair of axes: the range boxes and the cross follow it, and the map on
        screen (over the old axes) is out of date, or recomputed with "auto"."""
        axes = AXIS_CHOICES.get(choice)
        if axes is None:            # not one of the dropdown's options: keep the axes
            self.axes.value = next(k for k, v in AXIS_CHOICES.items() if v == self._axes)
            return
        with self._lock:
            if axes == self._axes:
                return
            self._axes = axes
        for handle, axis in ((self.x_span, axes[0]), (self.xdot_span, axes[1])):
            name, unit = _AXIS_SYMBOL[axis]
            handle.label = f"{name} range ± ({unit})"
            handle.hint = f"The map spans {name} ∈ [−r, r]."
            hi = _SPAN_LIMITS[axis][0]
            if float(handle.value) > hi:     # e.g. 80 m of x is no range for ẏ
                handle.value = hi
        self.scenario_changed(self._get_scenario(), now=True)

    def _span_changed(self, which: str, value: Any) -> None:
        """Refuse a range the initial state could not take, and put the box back."""
        axis = self._axes[0] if which == "x" else self._axes[1]
        hi, unit = _SPAN_LIMITS[axis]
        handle = self.x_span if which == "x" else self.xdot_span
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if math.isfinite(v) and 0.0 < v <= hi:
            self._spans[which] = v
            return
        old = self._spans[which]
        self.state.content = (f"**Refused:** basin.{which}_range = {value!r}: the map spans "
                              f"[−r, r], with r in (0, {hi:g}] {unit} (the initial state's "
                              f"range). The box was put back to {old:g}.")
        if handle.value != old:
            handle.value = old      # its callback sees a valid value and returns

    def _auto_toggled(self) -> None:
        """Turning "recompute on every change" on brings an out-of-date map up to date."""
        if not self.auto.value or self.busy:
            return
        with self._lock:
            res = self.result
        if res is None or res.axes != self._axes or map_key(res.scenario, self._axes) != \
                map_key(self._get_scenario(), self._axes):
            self.compute()

    def map_png(self) -> bytes | None:
        """The map on screen as a PNG, the current start ringed, or None."""
        with self._lock:
            res = self.result
        if res is None:
            return None
        # the current start on the map's own axes (the dropdown may have moved on since)
        start = dataclasses.replace(res.scenario.initial_state, **dict(zip(
            res.axes, start_of(self._get_scenario(), res.axes), strict=True)))
        shown = dataclasses.replace(res, scenario=res.scenario.replace(initial_state=start))
        return basin.png_bytes(shown.image())

    def download_npz(self, client: Any) -> bytes | None:
        return offer_download(client, NPZ_NAME, self.map_npz())

    def download_png(self, client: Any) -> bytes | None:
        return offer_download(client, PNG_NAME, self.map_png())

    # --- the job ------------------------------------------------------------------------

    def _make_job(self, scenario: Scenario) -> _Job:
        return _Job(scenario, threading.Event(), self._axes)

    def _sweep(self, job: _Job, progress: Callable[[int, int], None]) -> BasinResult:
        n = GRID_CHOICES.get(self.grid.value, GRID_CHOICES[DEFAULT_GRID])
        rx, rv = float(self.x_span.value), float(self.xdot_span.value)
        return basin.sweep(job.scenario, grid=n, x_range=(-rx, rx), xdot_range=(-rv, rv),
                           executor=self._executor, workers=self._workers,
                           progress=progress, cancel=job.cancel,
                           stop_at_touchdown=bool(self.fast.value), axes=job.axes)

    def _show(self, res: BasinResult) -> None:
        with self._lock:
            marker, axes = self._marker, self._axes
        self.npz_button.disabled = self.png_button.disabled = False
        self._draw(res, marker, axes)
        self.summary.content = summary_text(res)
        self.state.content = self._state_text(res, self._get_scenario(), axes)

    @staticmethod
    def _state_text(res: BasinResult, current: Scenario, axes: tuple[str, str]) -> str:
        if res.axes != axes:
            shown = ", ".join(_AXIS_SYMBOL[a][0] for a in res.axes)
            return (f"**Out of date**: this map is over ({shown}). Press Compute map for "
                    "the axes chosen.")
        changed = changed_fields(map_key(res.scenario, axes), map_key(current, axes))
        if not changed:
            return "Map of the current setting."
        shown = ", ".join(changed[:4]) + (" …" if len(changed) > 4 else "")
        return (f"**Out of date**: computed before {shown} changed. Press Compute map for "
                "the current setting.")
