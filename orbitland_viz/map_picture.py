"""Pictures of a design map (:mod:`orbitland_viz.maps`): the cells coloured by their
outcome or by one metric, the base scenario's setting marked by a ring.

By outcome the colours are the basin's (:data:`orbitland_viz.basin.COLOURS`: landed
green, off the plate orange, never descended blue, diverged dark red), plus light grey
for a cell the Scenario refused and violet for one with no design. By a metric they run
along a viridis-like ramp from the good end (dark blue-violet: a short time, a small
offset, landed) to the bad one (yellow); a cell without that number (no touchdown, a
refusal) keeps its outcome's colour.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import basin
from .basin import LANDED
from .maps import LEGEND, METRICS, NO_DESIGN, REFUSED, STATUS_NAMES, MapResult

#: Outcome colours (RGB) of a map's cells, the dashboard's Map tab shares them.
COLOURS = {**basin.COLOURS, LANDED: tuple(int(v) for v in basin.LANDED_NEAR),
           REFUSED: (215, 215, 215), NO_DESIGN: (150, 90, 190)}
#: Viridis at 0, 1/4, … 1 (its published anchor colours): the metric ramp.
RAMP = np.array([(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)],
                dtype=float)


def ramp(u: np.ndarray) -> np.ndarray:
    """(…, 3) uint8 colours of u ∈ [0, 1] along :data:`RAMP` (linear between anchors)."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * (len(RAMP) - 1)
    k = np.minimum(u.astype(int), len(RAMP) - 2)
    f = (u - k)[..., None]
    return np.rint(RAMP[k] * (1 - f) + RAMP[k + 1] * f).astype(np.uint8)


def scale(res: MapResult, metric: str) -> tuple[np.ndarray, float, float]:
    """(nx, ny) of u ∈ [0, 1] (0: the good end; NaN where the cell has no value) and the
    metric's (lo, hi) that u = 0 and u = 1 stand for."""
    a = res.metric(metric)
    ok = np.isfinite(a)
    if metric == "landed" or not ok.any():
        lo, hi = 0.0, 1.0
    else:
        lo, hi = float(a[ok].min()), float(a[ok].max())
    u = (a - lo) / (hi - lo) if hi > lo else np.where(ok, 0.0, np.nan)
    if not METRICS[metric].lower_is_better:
        u = 1.0 - u
    return u, lo, hi


def cell_colours(res: MapResult, metric: str = "status") -> np.ndarray:
    """(ny, nx, 3) uint8, row 0 = the largest y value (top of the picture)."""
    st = res.status.T[::-1]
    rgb = np.zeros((*st.shape, 3), dtype=np.uint8)
    for code, col in COLOURS.items():
        rgb[st == code] = col
    if metric != "status":
        u = scale(res, metric)[0].T[::-1]
        ok = np.isfinite(u)
        rgb[ok] = ramp(u[ok])
    return rgb


def mark(res: MapResult) -> tuple[float, float]:
    """The base scenario's values of the two fields: where the ring goes."""
    from .maps import field_value

    return field_value(res.scenario, res.x.field), field_value(res.scenario, res.y.field)


def render(res: MapResult, metric: str = "status", cell: int = 16) -> np.ndarray:
    """The map as an RGB image (uint8), y up, x right, the base setting ringed."""
    return basin.picture(cell_colours(res, metric), res.x.values, res.y.values, mark(res),
                         cell)


def save_png(res: MapResult, path: str | Path, metric: str = "status", *,
             backend: str = "auto", cell: int = 16) -> str:
    """Write the map; ``"matplotlib"`` (axes, labels, legend or colour bar) when installed
    and asked for, else ``"numpy"`` (:func:`render`, the zlib PNG writer)."""
    if backend not in ("auto", "matplotlib", "numpy"):
        raise ValueError(f"backend must be 'auto', 'matplotlib' or 'numpy', got {backend!r}")
    res.metric(metric)                       # ScenarioError for an unknown metric
    if backend in ("auto", "matplotlib"):
        try:
            fig = figure(res, metric)
            with open(path, "wb") as f:
                fig.savefig(f, format="png")
            return "matplotlib"
        except ImportError:
            if backend == "matplotlib":
                raise
    basin.write_png(path, render(res, metric, cell))
    return "numpy"


def figure(res: MapResult, metric: str = "status"):
    """The map as a matplotlib Figure."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(7.2, 6.0), dpi=120)
    fig.subplots_adjust(left=0.11, right=0.97, top=0.93, bottom=0.27)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    xs, ys = res.x.values, res.y.values
    dx, dy = (xs[-1] - xs[0]) / (2 * (xs.size - 1)), (ys[-1] - ys[0]) / (2 * (ys.size - 1))
    extent = (xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy)
    ax.imshow(cell_colours(res, metric), extent=extent, aspect="auto",
              interpolation="nearest")
    m0, m1 = mark(res)
    ax.plot([m0], [m1], marker="o", markersize=10, markerfacecolor="none",
            markeredgecolor="black", markeredgewidth=2, linestyle="none",
            label=f"current setting ({m0:g}, {m1:g})")
    ax.set_xlabel(res.x.field)
    ax.set_ylabel(res.y.field)
    c = res.counts()
    ax.set_title(f"{res.scenario.control.landing}: " + ", ".join(
        f"{k} {v}" for k, v in c.items() if v) + f" of {res.status.size}", fontsize=9)
    present = [code for code in COLOURS if np.any(res.status == code)]
    handles = [Patch(color=np.array(COLOURS[code]) / 255,
                     label=LEGEND.get(code, STATUS_NAMES[code])) for code in present]
    if metric != "status":
        _, lo, hi = scale(res, metric)
        cmap = ListedColormap(ramp(np.linspace(0, 1, 256)) / 255)
        good_low = METRICS[metric].lower_is_better
        norm = Normalize(lo, hi) if good_low else Normalize(hi, lo)
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, fraction=0.05,
                           pad=0.02)
        unit = METRICS[metric].unit
        bar.set_label(METRICS[metric].label + (f" [{unit}]" if unit else ""))
        handles = [h for h, code in zip(handles, present, strict=True)
                   if not np.any(np.isfinite(res.metric(metric))[res.status == code])]
    ax.legend(handles=[*handles, *ax.get_legend_handles_labels()[0]], fontsize=8, ncol=2,
              loc="upper center", bbox_to_anchor=(0.5, -0.12), borderaxespad=0.0)
    return fig
