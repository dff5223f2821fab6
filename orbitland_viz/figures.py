"""The paper's figures of Section V, from a run: Figs. 2-3 (case 1) and Figs. 4-5 (case 2).

Library: matplotlib with its Agg backend, installed as the optional extra ``figures``
(``pip install orbitland_viz[figures]``). Plotly, which the dashboard uses, can only
export PNG/SVG through kaleido, which drives a headless browser; matplotlib renders both
formats in-process and offline, so ``orbitland figures`` works on a machine with no
browser and no network. matplotlib is imported inside the functions, so ``import
orbitland_viz`` never needs it.

The panels, as the paper describes them (its plots are not in the text we have, so
line styles are ours; axes and quantities are the paper's):

- Fig. 2 (case 1, time histories, t in s): (a) altitude error y1 = z − z* [m],
  (b) roll error y2 [rad], (c) integral of motion I of (38) [m²/s²], (d) x and the
  platform's λ*(t) [m].
- Fig. 3 / Fig. 5 (phase portrait): x [m] against ẋ [m/s] of the vehicle in blue, the
  orbit (λ*(t), λ̇*(t)) of (34) in red, the start (x(0), ẋ(0)) as a black cross.
- Fig. 4 (case 2): the paper names only its panels (c) y2 and (d) y3 and says "the same
  comments given for the first case study hold"; we take (a) and (b) from Fig. 2:
  (a) altitude error y1 [m], (b) integral of motion I, (c) roll error y2 [rad],
  (d) pitch error y3 [rad].

y1, y2, y3 and I are the run's ζ, i.e. as the controller measured them (the same
signals as the dashboard's plots): in case 2 they carry the measurement noise. Since the
noise (σ = 1 cm) hides the constant altitude error of the ramp, Fig. 4(a) also draws the
true z − z* from the state, in dark blue over the measured y1 in light blue. x and ẋ are
the true states. Long runs are thinned to at most
``max_points`` evenly spaced samples per line (first and last kept, no averaging), see
:func:`decimation_indices`.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .pipeline import Run
from .scene_model import even_indices

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "BLUE",
    "FORMATS",
    "LIGHT_BLUE",
    "MAX_POINTS",
    "RED",
    "decimation_indices",
    "orbit_curve",
    "paper_case",
    "paper_figures",
    "require_matplotlib",
    "save_figures",
    "write_paper_figures",
]

#: Samples per line in a figure (a 60 s run at 1 kHz has 60001; SVG stays ~1 MB).
MAX_POINTS = 6000
FORMATS = ("png", "svg")
BLUE, LIGHT_BLUE, RED, BLACK = "#1f5fd6", "#9db8ec", "#d62728", "black"
_DPI = 150

# Rows of ζ = [I, y1, y2, y3, y4, ẏ1..ẏ4] (simulate.Trajectory.zeta).
_I, _Y1, _Y2, _Y3 = 0, 1, 2, 3


def require_matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError("the paper's figures need matplotlib: pip install "
                          "'orbitland_viz[figures]' (or pip install matplotlib)") from exc
    return matplotlib


def decimation_indices(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """At most ``max_points`` evenly spaced indices into ``n`` samples, first and last kept
    (:func:`orbitland_viz.scene_model.even_indices`, as every view thins a run)."""
    return even_indices(n, max_points)


def paper_case(run: Run) -> int:
    """1 for ideal measurements (Figs. 2-3), 2 with measurement noise (Figs. 4-5)."""
    return 2 if run.scenario.noise.enabled else 1


def orbit_curve(run: Run, points: int = 721) -> tuple[np.ndarray, np.ndarray]:
    """(λ*(t), λ̇*(t)) of (34) over one period, closed: the red curve of Figs. 3 and 5."""
    p = run.scenario.platform
    phase = np.linspace(0.0, 2 * np.pi, points)
    return (p.amplitude * np.sin(phase + p.phase),
            p.amplitude * p.omega * np.cos(phase + p.phase))


def _figure(figsize: tuple[float, float]) -> Figure:
    """A Figure drawn by Agg (no pyplot, so no global state and no GUI backend)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _time_axes(fig: Figure, title: str) -> list[Any]:
    axes = fig.subplots(2, 2, sharex=True).ravel()
    fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("time [s]")
    return list(axes)


def _panel(ax: Any, letter: str, title: str, ylabel: str) -> None:
    ax.set_title(f"({letter}) {title}", loc="left", fontsize="medium")
    ax.set_ylabel(ylabel)


def _time_histories(run: Run, case: int, idx: np.ndarray) -> Figure:
    t, zeta = run.t[idx], run.zeta[idx]
    fig = _figure(figsize=(10, 7))
    number = 2 if case == 1 else 4
    axes = _time_axes(fig, f"Fig. {number}. Time histories for the "
                           f"{'first' if case == 1 else 'second'} case study")
    a, b, c, d = axes
    if case == 1:
        a.plot(t, zeta[:, _Y1], color=BLUE, lw=1.0, label=r"$y_1 = z - z^*$")
    else:
        # The noise (σ = 1 cm) hides the constant ramp error of the measured y1; the
        # true z − z* from the state shows it.
        a.plot(t, zeta[:, _Y1], color=LIGHT_BLUE, lw=0.6, label=r"measured $y_1$")
        a.plot(t, run.state[idx, 2] - run.z_ref[idx], color=BLUE, lw=1.2,
               label=r"true $z - z^*$")
        a.legend(loc="upper right", fontsize="small")
    _panel(a, "a", "altitude error", r"altitude error $y_1 = z - z^*$ [m]")
    if case == 1:
        b.plot(t, zeta[:, _Y2], color=BLUE, lw=1.0, label=r"$y_2$")
        _panel(b, "b", "roll error", r"roll error $y_2$ [rad]")
        c.plot(t, zeta[:, _I], color=BLUE, lw=1.0, label=r"$I$")
        _panel(c, "c", "integral of motion (38)", r"$I$ [m²/s²]")
        d.plot(t, run.state[idx, 0], color=BLUE, lw=1.0, label=r"$x$")
        d.plot(t, run.platform_x[idx], color=RED, lw=1.0, ls="--", label=r"$\lambda^*(t)$")
        _panel(d, "d", r"$x$ and the platform $\lambda^*$", r"$x$, $\lambda^*$ [m]")
        d.legend(loc="upper right", fontsize="small")
    else:
        b.plot(t, zeta[:, _I], color=BLUE, lw=1.0, label=r"$I$")
        _panel(b, "b", "integral of motion (38)", r"$I$ [m²/s²]")
        c.plot(t, zeta[:, _Y2], color=BLUE, lw=1.0, label=r"$y_2$")
        _panel(c, "c", "roll error", r"roll error $y_2$ [rad]")
        d.plot(t, zeta[:, _Y3], color=BLUE, lw=1.0, label=r"$y_3$")
        _panel(d, "d", "pitch error", r"pitch error $y_3$ [rad]")
    for ax in axes:
        ax.set_xlim(float(run.t[0]), float(run.t[-1]))
    return fig


def _phase_portrait(run: Run, case: int, idx: np.ndarray) -> Figure:
    fig = _figure(figsize=(6.5, 5.5))
    ax = fig.subplots()
    lam, lamd = orbit_curve(run)
    ax.plot(run.state[idx, 0], run.state[idx, 6], color=BLUE, lw=0.8,
            label=r"$(x(t), \dot{x}(t))$")
    ax.plot(lam, lamd, color=RED, lw=2.0, label=r"orbit $(\lambda^*(t), \dot{\lambda}^*(t))$")
    ax.plot([run.state[0, 0]], [run.state[0, 6]], marker="x", color=BLACK, ms=10, mew=2,
            ls="none", label=r"start $(x(0), \dot{x}(0))$")
    ax.set_xlabel(r"$x$ [m]")
    ax.set_ylabel(r"$\dot{x}$ [m/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    number = 3 if case == 1 else 5
    ax.set_title(f"Fig. {number}. Phase portrait, "
                 f"{'first' if case == 1 else 'second'} case study")
    return fig


def paper_figures(run: Run, case: int | None = None,
                  max_points: int = MAX_POINTS) -> dict[str, Figure]:
    """The paper's figures of ``run`` as matplotlib Figures, before saving.

    ``case`` 1 gives ``{"fig2": ..., "fig3": ...}``, case 2 ``{"fig4": ..., "fig5": ...}``;
    by default it follows the run's noise setting (:func:`paper_case`). The Figures are
    built with ``matplotlib.figure.Figure`` (no pyplot, no global state, thread-safe).
    """
    require_matplotlib()
    case = paper_case(run) if case is None else case
    if case not in (1, 2):
        raise ValueError(f"case must be 1 or 2, got {case!r}")
    idx = decimation_indices(len(run.t), max_points)
    a, b = (2, 3) if case == 1 else (4, 5)
    return {f"fig{a}": _time_histories(run, case, idx),
            f"fig{b}": _phase_portrait(run, case, idx)}


def save_figures(figures: dict[str, Figure], out_dir: str | Path,
                 formats: Iterable[str] = FORMATS) -> list[Path]:
    """Write each figure as ``out_dir/<name>.<format>``; returns the paths written."""
    out = Path(out_dir)
    if not out.is_dir():
        raise FileNotFoundError(f"output folder not found: {out}")
    formats = tuple(formats)
    for fmt in formats:
        if fmt not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    paths = []
    for name, fig in figures.items():
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            # Agg for PNG, matplotlib's own SVG writer for SVG; metadata without a date
            # so the same run gives the same files.
            meta = {"Date": None} if fmt == "svg" else {}
            fig.savefig(path, format=fmt, dpi=_DPI, metadata=meta)
            paths.append(path)
    return paths


def write_paper_figures(run: Run, out_dir: str | Path, case: int | None = None,
                        formats: Iterable[str] = FORMATS) -> list[Path]:
    """:func:`paper_figures` then :func:`save_figures`."""
    return save_figures(paper_figures(run, case), out_dir, formats)
