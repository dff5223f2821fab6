"""Transverse design diagnostics: R(t) and the gain over one period, Floquet multipliers.

R(t) is the stabilizing periodic solution of the Riccati equation (21); its diagonal spans
decades, so it is drawn on a log scale. The gain K(t) = Γ⁻¹ V(t)ᵀ R(t) of (22) has 4 rows
of 9 entries; one row at a time is drawn (a dropdown picks it) so the chart stays legible.
The closed-loop Floquet multipliers are listed as a table: for the paper's gains they sit
many decades inside the unit circle, where a scatter plot would show one dot at 0.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

import numpy as np

from ..pipeline import Design
from .plots import BLUE, GREEN, GREY, ORANGE, PURPLE, RED

#: Samples of R(t) and K(t) over one period.
PERIOD_POINTS = 400
#: ζ's entries; the last two only with control.lateral = "stabilized" (11 states).
ZETA_LABELS = ("I", "y1", "y2", "y3", "y4", "ẏ1", "ẏ2", "ẏ3", "ẏ4", "e_y", "ė_y")
COLORS = (PURPLE, BLUE, RED, GREEN, ORANGE, "#17becf", "#8c564b", "#e377c2", GREY,
          "#bcbd22", "#7f7f7f")
GAIN_ROWS = ("v1 (altitude)", "v2 (tilt)", "v3", "v4 (yaw)")


def _series(prefix: str, n: int = 9) -> tuple[dict[str, Any], ...]:
    return ({"label": "t (s)"},
            *({"label": f"{prefix}{name}", "stroke": c, "width": 1.25}
              for name, c in zip(ZETA_LABELS[:n], COLORS[:n], strict=True)))


def period_samples(design: Design) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t over [0, T], diag R(t) (k, n) and K(t) (k, 4, n), n = 9 or 11 (lateral)."""
    T = design.orbit.period
    t = np.linspace(0.0, T, PERIOD_POINTS)
    X = np.asarray(design.riccati(t))
    K = np.asarray(design.riccati.gain(t))
    return t, np.diagonal(X, axis1=1, axis2=2).copy(), K


def design_text(design: Design) -> str:
    d = design.diagnostics
    mults = np.asarray(d["floquet_multipliers"])
    order = np.argsort(-np.abs(mults))
    rows = "\n".join(f"| {k + 1} | {abs(m):.3e} | {m.real:+.3e} {m.imag:+.3e}i |"
                     for k, m in enumerate(mults[order]))
    stable = "inside" if d["max_abs_multiplier"] < 1 else "**outside**"
    lateral = design.theta.shape[0] > 9
    return (
        (f"**Lateral axis stabilized**: ζ has {design.theta.shape[0]} states, e_y and ė_y "
         f"appended (docs/lateral.md)  \n" if lateral else "")
        + f"**Periodic Riccati (21)** · residual {d['riccati_residual']:.2e} · periodicity "
        f"{d['riccati_periodicity']:.2e} · solved in {1e3 * design.elapsed:.0f} ms  \n"
        f"**Controllability Gramian (42)**: smallest eigenvalue "
        f"{design.gramian_min_eig:.4g}  \n"
        f"**ν** = {d['nu']:.4g} 1/m, T = {design.orbit.period:g} s\n\n"
        f"Closed-loop Floquet multipliers over one period (max |μ| = "
        f"{d['max_abs_multiplier']:.2e}, {stable} the unit circle):\n\n"
        f"| # | abs(μ) | μ |\n|---|---|---|\n{rows}"
    )


class DesignPanel:
    """The Design tab: R(t) diagonal, one gain row, the numbers of the design stage."""

    def __init__(self, gui: Any, design: Design | None, server: Any = None) -> None:
        self._lock = threading.Lock()
        self._server = server
        self._n = 9
        self._samples: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        empty = tuple(np.array([0.0, 1.0]) for _ in range(10))
        self.text = gui.add_markdown("*no design yet*")
        self.riccati = gui.add_uplot(
            data=empty, series=_series("R "), title="diag R(t) over one period (log scale)",
            scales={"x": {"time": False}, "y": {"distr": 3}},
            axes=({"label": "t (s)"}, {"label": "R_ii"}), aspect=1.6,
            # Room above the plot area: the top decade's tick label sits on its edge.
            padding=(16, 12, 0, 0))
        self.row = gui.add_dropdown("gain row", GAIN_ROWS, initial_value=GAIN_ROWS[1],
                                    hint="Which row of K(t) = Γ⁻¹ V(t)ᵀ R(t) to plot.")
        self.gain = gui.add_uplot(
            data=empty, series=_series("K "), title="gain K(t) over one period, row v2",
            scales={"x": {"time": False}}, axes=({"label": "t (s)"}, {"label": "K_ij"}),
            aspect=1.6)
        self.row.on_update(lambda _e: self._show_gain())
        if design is not None:
            self.show(design)

    def show(self, design: Design) -> None:
        samples = period_samples(design)
        with self._lock:
            self._samples = samples
        t, diag, _ = samples
        n = diag.shape[1]
        # A change of size (the lateral states) must send series and data together.
        with (self._server.atomic() if self._server is not None else contextlib.nullcontext()):
            if n != self._n:
                self._n = n
                self.riccati.series = _series("R ", n)
                self.gain.series = _series("K ", n)
            self.riccati.data = (t, *diag.T)
            self._show_gain()
        self.text.content = design_text(design)

    def _show_gain(self) -> None:
        with self._lock:
            samples = self._samples
        if samples is None:
            return
        t, _, K = samples
        j = GAIN_ROWS.index(self.row.value)
        self.gain.data = (t, *K[:, j, :].T)
        self.gain.title = f"gain K(t) over one period, row {GAIN_ROWS[j]}"
