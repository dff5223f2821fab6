"""The time-series charts of a run, as data: which signals, which colours, which titles.

The dashboard's Plots tab draws them with uPlot (:mod:`orbitland_viz.dashboard.plots`)
and ``orbitland video --chart KEY`` puts one beside the scene; both read the run's
numbers through the same getters, so they show the same thing.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import deck_belief, deck_motion, estimation, plate_motion
from .pipeline import Run

BLUE, RED, GREEN, ORANGE, PURPLE, GREY = (
    "#1f5fd6", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#555555")


#: A trace's samples of a run at the sample indices given: only those are computed (the
#: plate's truth and belief are closed forms of t, so evaluating them at the shown times
#: gives the same numbers as evaluating the whole run and picking the indices).
Getter = Callable[[Run, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Trace:
    label: str
    get: Getter
    color: str


@dataclass(frozen=True)
class Chart:
    key: str
    title: str
    y_label: str
    traces: tuple[Trace, ...]
    #: Whether the chart says anything about a run of this scenario (None: always). The
    #: deck's charts of a deck that neither heaves nor tilts would be flat zeros.
    applies: Callable[[object], bool] | None = None

    def applies_to(self, scenario) -> bool:
        return self.applies is None or bool(self.applies(scenario))


def _col(name: str, j: int) -> Getter:
    return lambda r, i: getattr(r, name)[i, j]


def _truth(j: int) -> Getter:
    return lambda r, i: estimation.truth(r.scenario, r.t[i])[:, j]


def _belief(j: int) -> Getter:
    def get(r: Run, i: np.ndarray) -> np.ndarray:
        est = None if r.platform_estimate is None else r.platform_estimate[i]
        return estimation.belief(r.scenario, r.t[i], est)[:, j]
    return get


def _phase_error(r: Run, i: np.ndarray) -> np.ndarray:
    """Run.plate_phase_error at the indices ``i``."""
    t = r.t[i]
    est = None if r.platform_estimate is None else r.platform_estimate[i]
    return estimation.errors(r.scenario, t, estimation.belief(r.scenario, t, est))[:, 2]


@functools.lru_cache(maxsize=4)
def _belief_table(scenario) -> np.ndarray:
    """The deck's belief table of ``scenario`` (a sea's costs a forecast per model step):
    one computation serves every chart that reads it."""
    tab = deck_belief.table(scenario)
    tab.flags.writeable = False
    return tab


def _belief_column(column: int) -> Getter:
    """A column of the table the loop read (:mod:`orbitland_viz.deck_belief`) at the
    indices ``i``; zeros for a still deck (it has no table)."""
    def get(r: Run, i: np.ndarray) -> np.ndarray:
        tab = _belief_table(r.scenario)
        return tab[i, column] if tab.shape[0] else np.zeros(np.size(i))
    return get


_heave_belief = _belief_column(deck_belief.HEAVE)


def _plate_changes_or_is_estimated(scenario) -> bool:
    """The plate charts' condition: a plate of fixed A, T and phase that the controller is
    told exactly draws flat lines on top of each other."""
    return plate_motion.drifts(scenario.platform) or bool(scenario.estimation.enabled)


CHARTS: tuple[Chart, ...] = (
    Chart("y1", "Altitude error y1", "m", (Trace("y1 = z − z*", _col("zeta", 1), BLUE),)),
    Chart("y2", "Tilt error y2", "rad", (Trace("y2", _col("zeta", 2), BLUE),)),
    Chart("y34", "Errors y3, y4", "rad", (Trace("y3", _col("zeta", 3), BLUE),
                                          Trace("y4", _col("zeta", 4), ORANGE))),
    Chart("I", "Integral of motion I (38)", "m²/s²", (Trace("I", _col("zeta", 0), PURPLE),)),
    Chart("x", "x and the platform λ*(t)", "m",
          (Trace("x", _col("state", 0), BLUE),
           Trace("λ*(t)", lambda r, i: r.platform_x[i], RED))),
    Chart("y", "Lateral drift y (not controlled, ERRATA 11) and the plate λ_y*(t)", "m",
          (Trace("y", _col("state", 1), BLUE),
           Trace("λ_y*(t)", lambda r, i: r.platform_y[i], RED))),
    Chart("plate_T", "Plate period: true T(t) and as the controller flew it", "s",
          (Trace("T(t)", _truth(1), RED), Trace("T̂", _belief(1), BLUE)),
          _plate_changes_or_is_estimated),
    Chart("plate_A", "Plate amplitude: true A(t) and as the controller flew it", "m",
          (Trace("A(t)", _truth(0), RED), Trace("Â", _belief(0), BLUE)),
          _plate_changes_or_is_estimated),
    Chart("plate_phase", "Phase error of the controller's plate (φ̂ − φ)", "rad",
          (Trace("φ̂ − φ", _phase_error, PURPLE),),
          _plate_changes_or_is_estimated),
    Chart("deck_z", "Deck heave: true λ_z*(t), as the controller believed it, and the "
          "vehicle's altitude above the landing altitude", "m",
          (Trace("λ_z*(t)", lambda r, i: r.platform_z[i], RED),
           Trace("λ̂_z", _heave_belief, BLUE),
           Trace("altitude − landing altitude",
                 lambda r, i: -r.state[i, 2] - r.scenario.task.landing_altitude, GREY)),
          deck_motion.heaving),
    Chart("deck_go", "Predicted quiet windows (1: a descent started now lands in one) and "
          "the deck's true |heave rate|", "m/s",
          (Trace("go (predicted quiet)", _belief_column(deck_belief.GO), GREEN),
           Trace("|λ̇_z*| true",
                 lambda r, i: np.abs(deck_motion.true_heave(r.scenario, r.t[i]).velocity),
                 RED)),
          deck_motion.heaving),
    Chart("deck_tilt", "Deck roll and pitch", "°",
          (Trace("roll", lambda r, i: np.degrees(r.deck_attitude[i, 0]), BLUE),
           Trace("pitch", lambda r, i: np.degrees(r.deck_attitude[i, 1]), ORANGE)),
          deck_motion.tilting),
    Chart("u", "Thrust u", "N", (Trace("u", _col("inputs", 0), BLUE),)),
    Chart("tau", "Torques τ̄", "N·m", (Trace("τ̄φ", _col("inputs", 1), BLUE),
                                       Trace("τ̄θ", _col("inputs", 2), ORANGE),
                                       Trace("τ̄ψ", _col("inputs", 3), GREEN))),
)


def lateral_title(run: Run) -> str:
    """The lateral chart's title: what ``control.lateral`` did with y."""
    if run.scenario.control.lateral == "stabilized":
        return "Lateral y, stabilized, and the plate λ_y*(t)"
    return "Lateral drift y (not controlled, ERRATA 11) and the plate λ_y*(t)"


def title(chart: Chart, run: Run) -> str:
    """The chart's title for ``run``: y2 names the tilt of the constraint family, the
    lateral chart says what was done with y."""
    if chart.key == "y2":
        return f"{tilt_name(run)} error y2"
    return lateral_title(run) if chart.key == "y" else chart.title


def tilt_name(run: Run) -> str:
    return "Roll" if run.scenario.control.family == "roll" else "Pitch"


def chart(key: str) -> Chart:
    """The chart called ``key`` (KeyError naming the known keys otherwise)."""
    for c in CHARTS:
        if c.key == key:
            return c
    raise KeyError(f"unknown chart {key!r}; known: {', '.join(c.key for c in CHARTS)}")
