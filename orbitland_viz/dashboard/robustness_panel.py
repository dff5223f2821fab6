"""The "Robustness" tab: a small Monte-Carlo sweep of the current setting over the
``uncertainty`` group (:mod:`orbitland_viz.montecarlo`), in the background.

It runs on the Basin tab's machinery (:class:`~.basin_panel.BackgroundSweep`: one sweep
at a time on the panel's thread pool, progress, cancel, the newest request wins, a failure
keeps the last result). It shows the landing probability with its Wilson interval, the
histogram of the touchdown offsets, the factor that matters most, and the worst runs: pick
one and *Load worst case* makes it the dashboard's setting (replayed in every view).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import plotly.graph_objects as go
import viser

from .. import montecarlo
from ..montecarlo import MonteCarloResult
from ..scenario import Scenario, ScenarioError
from .basin_panel import BackgroundSweep, _Job

DEFAULT_SPREAD = "mass_error=0.1,inertia_error=0.2,thrust_gain_error=0.05"
RUN_CHOICES: dict[str, int] = {"20": 20, "50": 50, "100": 100}
DEFAULT_RUNS = "100"
N_WORST = 5
NO_WORST = "(no sweep yet)"
EMPTY_HISTOGRAM = "No sweep yet: press Run sweep to see the touchdown offsets here."
INTRO = (
    "How often does the current setting land when the plant is not the model? Each run "
    "draws the factors of the spread (uniform: errors ± the value, gusts, drag and delay "
    "from the current value up by it) on top of the current setting, the landing strategy "
    "included. The probability's interval is Wilson's (95 %); the sensitivity is "
    "Spearman's rank correlation with failure."
)


def histogram_figure(res: MonteCarloResult | None) -> go.Figure:
    """Touchdown offsets of the runs that touched down, mm; the plate's edge dashed."""
    fig = go.Figure(layout={"template": "plotly_white"})
    if res is None:
        # Empty axes with Plotly's default range (−1..4) would read as data; say what fills
        # them instead.
        fig.add_annotation(text=EMPTY_HISTOGRAM, showarrow=False, xref="paper",
                           yref="paper", x=0.5, y=0.5, font={"size": 14})
        fig.update_layout(margin={"l": 10, "r": 10, "t": 10, "b": 10},
                          xaxis={"visible": False}, yaxis={"visible": False})
        return fig
    off = 1e3 * res.offset[np.isfinite(res.offset)]
    fig.add_trace(go.Histogram(x=off, nbinsx=30, name="offset",
                               marker={"color": "rgb(50,160,90)"}))
    fig.add_vline(x=1e3 * res.scenario.task.plate_size / 2, line_dash="dash")
    fig.update_layout(margin={"l": 55, "r": 10, "t": 10, "b": 45}, showlegend=False,
                      xaxis={"title": {"text": "touchdown offset [mm]"}},
                      yaxis={"title": {"text": "runs"}})
    return fig


def summary_text(res: MonteCarloResult) -> str:
    p, lo, hi = res.landing_probability()
    c = res.counts()
    q = res.quantiles((0.5, 0.95))
    med = q["offset_m"]["q50"]
    med_s = "—" if math.isnan(med) else f"{1e3 * med:.1f} mm"
    done = "" if res.complete else f" · **cancelled**: {c['not run']} runs not run"
    # a sweep cancelled before its first run ends has no probability to show, not "nan %"
    prob = ("— (no run finished)" if math.isnan(p) else
            f"**{100 * p:.1f} %** (95 % Wilson [{100 * lo:.1f}, {100 * hi:.1f}] %)")
    return (f"**{res.scenario.control.landing}**, {res.n} runs: landing probability "
            f"{prob}, landed "
            f"{c['landed']}, missed {c['missed']}, no touchdown {c['no touchdown']}, diverged "
            f"{c['diverged']}"
            + (f", refused {c['refused']} (sea states the Scenario refuses)" if c["refused"]
               else "")
            + " · median offset "
            f"{med_s} · most sensitive: {res.most_sensitive() or '—'} · "
            f"{res.elapsed:.1f} s{done}")


def worst_label(k: int, w: dict) -> str:
    factors = ", ".join(f"{f} {v:+.3g}" for f, v in w["factors"].items())
    off = "" if math.isnan(w["offset_m"]) else f", {1e3 * w['offset_m']:.1f} mm"
    return f"{k + 1}. {w['outcome']}{off} ({factors})"


class RobustnessPanel(BackgroundSweep):
    """The Robustness tab. ``get_scenario`` returns the dashboard's current scenario;
    ``apply(scenario, reason)`` makes a scenario the dashboard's setting."""

    NOUN = "sweep"

    def __init__(self, gui: Any, get_scenario: Callable[[], Scenario],
                 apply: Callable[[Scenario, str], None], *, workers: int = 1) -> None:
        self._init_sweep(get_scenario, workers, "orbitland-robustness")
        self._apply = apply
        self.result: MonteCarloResult | None = None
        self._worst: dict[str, Scenario] = {}
        gui.add_markdown(INTRO)
        self.spread = gui.add_text("spread", DEFAULT_SPREAD,
                                   hint="factor=value pairs: " + ", ".join(montecarlo.FACTORS)
                                   + ". On a sea deck each run also draws its own sea state "
                                   "(sea.seed); 'none' sweeps the sea states alone.")
        self.runs = gui.add_dropdown("runs", tuple(RUN_CHOICES), initial_value=DEFAULT_RUNS)
        self.compute_button = gui.add_button("Run sweep", icon=viser.Icon.DICE)
        self.cancel_button = gui.add_button("Cancel", color="gray", disabled=True)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.state = gui.add_markdown("*No sweep yet: press Run sweep.*")
        self.plot = gui.add_plotly(histogram_figure(None), aspect=1.3,
                                   config={"displayModeBar": False})
        self.summary = gui.add_markdown("")
        self.worst = gui.add_dropdown("worst runs", (NO_WORST,), initial_value=NO_WORST)
        self.load_button = gui.add_button("Load worst case", icon=viser.Icon.PLAYER_PLAY,
                                          disabled=True,
                                          hint="Make the chosen run the dashboard's setting.")
        self.compute_button.on_click(lambda _e: self.compute())
        self.cancel_button.on_click(lambda _e: self.cancel())
        self.load_button.on_click(lambda _e: self.load_worst())

    def compute(self) -> None:
        """Refuse a bad spread at once (the message names it), else start the sweep."""
        try:
            spread = montecarlo.parse_spread(self.spread.value)
            montecarlo.validate(self._get_scenario(), spread, self._n(), 0)
        except ScenarioError as exc:
            self.state.content = f"**Refused:** {exc}."
            return
        super().compute()

    def load_worst(self, label: str | None = None) -> Scenario | None:
        """Make the worst run ``label`` (default: the one chosen) the dashboard's setting."""
        scenario = self._worst.get(self.worst.value if label is None else label)
        if scenario is not None:
            self._apply(scenario, "worst case of the robustness sweep")
        return scenario

    def _n(self) -> int:
        return RUN_CHOICES.get(self.runs.value, RUN_CHOICES[DEFAULT_RUNS])

    def _sweep(self, job: _Job, progress: Callable[[int, int], None]) -> MonteCarloResult:
        return montecarlo.run(job.scenario, self.spread.value, self._n(),
                              executor=self._executor, workers=self._workers,
                              progress=progress, cancel=job.cancel)

    def _show(self, res: MonteCarloResult) -> None:
        self.plot.figure = histogram_figure(res)
        self.summary.content = summary_text(res)
        self.state.content = "Sweep of the setting it was started on."
        worst = res.worst(N_WORST)
        self._worst = {worst_label(k, w): Scenario.from_dict(w["scenario"])
                       for k, w in enumerate(worst)}
        labels = tuple(self._worst) or (NO_WORST,)
        self.worst.options = labels
        self.worst.value = labels[0]
        self.load_button.disabled = not self._worst
