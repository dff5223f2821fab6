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

from ..charts import BLUE, GREEN, GREY, ORANGE, PURPLE, RED
from ..pipeline import Design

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


#: Samples of the constraint f_φ(λ) across the orbit's range.
CONSTRAINT_POINTS = 201
CONSTRAINT_SERIES = ({"label": "λ (m)"},
                     {"label": "f_φ(λ) (°)", "stroke": RED, "width": 1.5},
                     {"label": "atan(νλ) (32c) (°)", "stroke": GREY, "width": 1.0,
                      "dash": (6.0, 4.0)})


def constraint_samples(design: Design) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """λ over the orbit's range, the design's tilt f_φ(λ) and the paper's atan(νλ) (32c),
    both in degrees. With harmonics f_φ = atan(s(λ)) from the inverse design (the realized
    series, docs/harmonics.md); without, it is (32c) itself."""
    d = design.diagnostics
    real = d.get("realization")
    nu = float(d["nu"])
    if real is None:
        a = float(design.orbit.amplitude)
        lam = np.linspace(-a, a, CONSTRAINT_POINTS)
        f = np.arctan(nu * lam)
    else:
        lam = np.linspace(real.tilt.lo, real.tilt.hi, CONSTRAINT_POINTS)
        f = np.arctan(real.tilt.slope(lam)[0])
    return lam, np.degrees(f), np.degrees(np.arctan(nu * lam))


def realization_text(design: Design) -> str:
    """The inverse design's residuals (empty for the paper's sine)."""
    d = design.diagnostics
    if d.get("realization") is None:
        return ""
    kind = ("symmetric in time: realized exactly" if d["symmetric"]
            else "not symmetric in time: the closest realizable orbit (least squares on λ̇²)")
    return (f"**Plate harmonics** ({kind}) · realizability residual ½|Δλ̇²| max = "
            f"{d['residual_v2']:.3e} m²/s² · |√h − |λ̇*|| max = {d['residual_v']:.3e} m/s · "
            f"|λ_orbit − λ*| max = {d['residual_x']:.3e} m · period scale "
            f"{d['period_scale']:.6f} (docs/harmonics.md)  \n")


def printed_kappa2_text(design: Design) -> str:
    """The warning a design with the paper's printed κ2 carries (empty otherwise)."""
    d = design.diagnostics
    if d.get("kappa2") != "printed":
        return ""
    plant = d["plant_max_abs_multiplier"]
    verdict = "still stable" if plant < 1 else "**unstable**"
    return (f"**κ2 as printed in (36a)/(37b): the paper's typo, half the derived value "
            f"(ERRATA 6), for teaching only.** The multipliers below are of the design's "
            f"wrong model; the true loop under these gains has max |μ| = {plant:.2e} over "
            f"one period ({verdict}).  \n")


def design_text(design: Design) -> str:
    d = design.diagnostics
    mults = np.asarray(d["floquet_multipliers"])
    order = np.argsort(-np.abs(mults))
    rows = "\n".join(f"| {k + 1} | {abs(m):.3e} | {m.real:+.3e} {m.imag:+.3e}i |"
                     for k, m in enumerate(mults[order]))
    stable = "inside" if d["max_abs_multiplier"] < 1 else "**outside**"
    lateral = design.theta.shape[0] > 9
    return (
        printed_kappa2_text(design)
        + realization_text(design)
        + (f"**Lateral axis stabilized**: ζ has {design.theta.shape[0]} states, e_y and ė_y "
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
        self.constraint = gui.add_uplot(
            data=tuple(np.array([0.0, 1.0]) for _ in range(3)), series=CONSTRAINT_SERIES,
            title="constraint f_φ(λ) across the orbit, and (32c)",
            scales={"x": {"time": False}},
            axes=({"label": "λ (m)"}, {"label": "f_φ (°)"}), aspect=1.6)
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
            self.constraint.data = constraint_samples(design)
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
