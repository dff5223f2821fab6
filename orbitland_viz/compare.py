"""Metric differences between two runs, for the dashboard's pin/compare feature.

:func:`metric_diff` gives rows ``(name, value A, value B, difference)`` as display
strings with units; :func:`markdown_table` lays them out for ``gui.add_markdown``. The
difference is B − A for numbers ("—" when either side has no value, e.g. no
touchdown), and "same" / "changed" for the status and the landed flag.

Units follow the metrics' sizes in the paper's case: centimetres for the ramp altitude
error and the touchdown offsets, milliradians for the roll error, degrees for the phase
error. The ramp altitude error is altitude − reference (positive up), the offsets are
vehicle − plate at touchdown (:mod:`orbitland_viz.metrics`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .pipeline import Run

__all__ = ["DASH", "METRICS", "Row", "markdown_table", "metric_diff", "metric_values"]

#: Shown for a value that does not exist (no convergence, no touchdown).
DASH = "—"

Row = tuple[str, str, str, str]


@dataclass(frozen=True)
class _Metric:
    name: str
    get: Callable[[Run], Any]   # a float, str or bool, or None when it does not exist
    unit: str = ""
    scale: float = 1.0          # display value = scale × SI value
    decimals: int = 2           # digits after the decimal point
    kind: str = "number"        # "number", "text" or "flag"


def _td(attr: str) -> Callable[[Run], Any]:
    def get(run: Run) -> Any:
        td = run.metrics.touchdown
        return None if td is None else getattr(td, attr)
    return get


#: The rows, in order.
METRICS: tuple[_Metric, ...] = (
    _Metric("status", lambda r: r.status, kind="text"),
    _Metric("convergence time", lambda r: r.metrics.convergence_time, "s"),
    _Metric("ramp altitude error", lambda r: r.metrics.ramp_altitude_error, "cm", 100.0),
    _Metric("roll error RMS", lambda r: r.metrics.roll_error_rms, "mrad", 1e3, 3),
    _Metric("touchdown time", _td("time"), "s"),
    _Metric("touchdown offset x", _td("offset_x"), "cm", 100.0),
    _Metric("touchdown offset y", _td("offset_y"), "cm", 100.0),
    _Metric("relative speed", _td("rel_speed"), "m/s", 1.0, 3),
    _Metric("phase error", _td("phase_error_deg"), "°", 1.0, 1),
    _Metric("landed", _td("landed"), kind="flag"),
)


def _number(x: Any) -> float | None:
    if x is None or isinstance(x, bool):
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _fmt(v: float, m: _Metric, sign: bool = False) -> str:
    text = f"{v:.{m.decimals}f}"
    if float(text) == 0:
        text = text.lstrip("-")  # no "-0.00"
    if sign and not text.startswith("-"):
        text = "+" + text
    if not m.unit:
        return text
    return f"{text}{m.unit}" if m.unit == "°" else f"{text} {m.unit}"


def _value_text(raw: Any, m: _Metric) -> str:
    if m.kind == "text":
        return DASH if raw is None else str(raw)
    if m.kind == "flag":
        return DASH if raw is None else ("yes" if raw else "no")
    v = _number(raw)
    if v is None:
        return DASH if raw is None else str(raw)  # "nan" stays visible as such
    return _fmt(m.scale * v, m)


def metric_values(run: Run) -> dict[str, str]:
    """The formatted metrics of one run, by row name."""
    return {m.name: _value_text(m.get(run), m) for m in METRICS}


def metric_diff(run_a: Run, run_b: Run) -> list[Row]:
    """Rows ``(name, value A, value B, difference B − A)`` for the key metrics."""
    rows: list[Row] = []
    for m in METRICS:
        a, b = m.get(run_a), m.get(run_b)
        ta, tb = _value_text(a, m), _value_text(b, m)
        if m.kind in ("text", "flag"):
            diff = DASH if a is None or b is None else ("same" if a == b else "changed")
        else:
            va, vb = _number(a), _number(b)
            diff = DASH if va is None or vb is None else _fmt(m.scale * (vb - va), m, True)
        rows.append((m.name, ta, tb, diff))
    return rows


def markdown_table(rows: list[Row], labels: tuple[str, str] = ("A (pinned)", "B (current)"),
                   ) -> str:
    """The rows as a Markdown table with a header (for ``gui.add_markdown``)."""
    def cell(s: str) -> str:
        return s.replace("|", "\\|").replace("\n", " ")

    lines = [f"| metric | {cell(labels[0])} | {cell(labels[1])} | B − A |",
             "| --- | --- | --- | --- |"]
    lines += [f"| {' | '.join(cell(c) for c in row)} |" for row in rows]
    return "\n".join(lines)
