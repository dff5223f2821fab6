"""Design maps: sweep any two numeric fields of the Scenario over a grid, designing and
running every cell (docs/maps.md)::

    from orbitland_viz import maps, presets

    s = presets.get("paper-case1")
    res = maps.sweep(s, x="platform.period=2:10:21", y="platform.amplitude=0.1:1.0:21",
                     strategy="phase-locked")
    res.metric("landed")          # (21, 21) 0/1
    res.save_npz("map.npz")
    res.save_png("map.png", metric="time_to_land")

**Fields.** A field is written as its path in :meth:`Scenario.to_dict`: ``group.key`` for
a number (``platform.period``, ``control.lock_gain``), ``group.key[i]`` for entry ``i``
(counted from 0) of a vector (``gains.theta[2]`` is Θ's third weight, the one on y2;
``vehicle.inertia[0]`` is Jxx). :func:`numeric_fields` lists them all. An axis is given
as :class:`Axis` or as the text ``FIELD=LO:HI:N`` (N points from LO to HI, both
included).

**Per cell** the scenario is the base one with the two fields set, validated as a whole;
a cell the Scenario refuses is kept, status REFUSED, with its message, and one whose
design fails (:class:`~orbitland_viz.pipeline.DesignError`) is kept as NO_DESIGN with the
design's reason. The others are designed with :func:`orbitland_viz.design` (cached: a
cell re-designs only where its :func:`~orbitland_viz.pipeline.design_key` differs from a
cell already designed in that process, so a field that does not enter the design, e.g.
``initial_state.x`` or ``task.plate_size``, costs no Riccati solve at all) and run with
:func:`orbitland_viz.run`, and keep: the outcome (LANDED, MISSED, NO_TOUCHDOWN,
DIVERGED as in :mod:`orbitland_viz.basin`) and ``landed``; the touchdown offset and
relative speed; the convergence time and the time to land; the largest |Floquet
multiplier| of (21)-(22) and the Riccati residual; the peak tilt and the peak thrust u.

**Executors** are those of :mod:`orbitland_viz.basin`: a local process pool by default,
any :class:`concurrent.futures.Executor` (a Dask ``client.get_executor()``), with the
same ``progress(done, total)`` and ``cancel``. Cells that share a design go to the same
chunk, so a worker designs each key it meets once.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import functools
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from . import basin, npz, pipeline
from .basin import DIVERGED, LANDED, MISSED, NO_TOUCHDOWN, NOT_RUN, REFUSED, Progress
from .scenario import Scenario, ScenarioError

#: A cell whose design fails (one the Scenario refuses is basin.REFUSED, its message kept).
NO_DESIGN = -3
STATUS_NAMES = {**basin.STATUS_NAMES, NO_DESIGN: "no design"}
#: Every outcome, in the order they are reported.
OUTCOMES = (LANDED, MISSED, NO_TOUCHDOWN, DIVERGED, NO_DESIGN, REFUSED, NOT_RUN)
LEGEND = {**basin.LEGEND, REFUSED: "refused by the Scenario",
          NO_DESIGN: "no controller: the design failed"}
#: Points per axis, as for the basin (101 × 101 at most).
MAX_POINTS = basin.MAX_GRID


@dataclass(frozen=True)
class Metric:
    """One per-cell quantity a map can be coloured by."""

    label: str
    unit: str
    #: lower is better (the colour scale runs from good to bad)
    lower_is_better: bool = True


#: The per-cell arrays of :class:`MapResult` (besides ``status``), by name.
METRICS: dict[str, Metric] = {
    "landed": Metric("landed", "", lower_is_better=False),
    "offset": Metric("touchdown offset", "m"),
    "rel_speed": Metric("relative speed at touchdown", "m/s"),
    "convergence_time": Metric("convergence time", "s"),
    "time_to_land": Metric("time to land", "s"),
    "max_multiplier": Metric("max |Floquet multiplier|", ""),
    "riccati_residual": Metric("Riccati residual", ""),
    "max_tilt": Metric("peak tilt", "deg"),
    "max_thrust": Metric("peak thrust u", "N"),
}
#: What a map is coloured by: the outcome, or one of :data:`METRICS`.
COLOUR_BY = ("status", *METRICS)
_FLOAT_FIELDS = tuple(m for m in METRICS if m != "landed")
_ENTRY = re.compile(r"^([a-z_]+)\.([a-z_0-9]+)(?:\[(\d+)\])?$")


# --- fields --------------------------------------------------------------------------------

def numeric_fields(scenario: Scenario | None = None) -> list[str]:
    """Every field path a map may sweep: numbers as ``group.key``, vector entries as
    ``group.key[i]`` (booleans, choices and the harmonics list are not numbers). The same
    for every scenario: validation fixes each vector's length."""
    return list(_numeric_fields())


@functools.cache
def _numeric_fields() -> tuple[str, ...]:
    out = []
    for group, values in Scenario().to_dict().items():
        for key, v in values.items():
            if _is_number(v):
                out.append(f"{group}.{key}")
            elif isinstance(v, list | tuple) and v and all(_is_number(e) for e in v):
                out.extend(f"{group}.{key}[{i}]" for i in range(len(v)))
    return tuple(out)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def check_field(path: Any, scenario: Scenario | None = None) -> str:
    """``path`` if a map may sweep it, else ScenarioError naming it and what is allowed."""
    if not isinstance(path, str) or _ENTRY.match(path.strip()) is None:
        raise ScenarioError("field", path, "must be a numeric field such as "
                            "'platform.period' or a vector entry such as 'gains.theta[2]' "
                            "(index from 0)")
    path = path.strip()
    allowed = _numeric_fields()
    if path not in allowed:
        group, key, index = _ENTRY.match(path).groups()
        vec = [p for p in allowed if p.startswith(f"{group}.{key}[")]
        if vec and index is None:
            why = f"is a vector: pick an entry, {vec[0]} … {vec[-1]}"
        elif vec:
            why = f"has entries {vec[0]} … {vec[-1]} (index from 0)"
        elif f"{group}.{key}" in allowed:
            why = "is a number, not a vector: drop the [index]"
        else:
            why = "is not a numeric field of the Scenario; see orbitland_viz.maps." \
                  "numeric_fields()"
        raise ScenarioError("field", path, why)
    return path


def field_value(scenario: Scenario, path: str) -> float:
    """The value of a :func:`numeric_fields` path in ``scenario``."""
    group, key, index = _ENTRY.match(check_field(path, scenario)).groups()
    v = scenario.to_dict()[group][key]
    return float(v if index is None else v[int(index)])


def with_fields(scenario: Scenario, values: dict[str, float]) -> Scenario:
    """The scenario with each field path set, validated as a whole (ScenarioError)."""
    d = scenario.to_dict()
    for path, value in values.items():
        group, key, index = _ENTRY.match(check_field(path, scenario)).groups()
        if index is None:
            d[group][key] = value
        else:
            vec = list(d[group][key])
            vec[int(index)] = value
            d[group][key] = vec
    return Scenario.from_dict(d)


@dataclass(frozen=True)
class Axis:
    """``points`` values of ``field`` from ``lo`` to ``hi``, both included."""

    field: str
    lo: float
    hi: float
    points: int = 21

    def __post_init__(self) -> None:
        object.__setattr__(self, "field", check_field(self.field))
        for name in ("lo", "hi"):
            v = getattr(self, name)
            if not _is_number(v) or not math.isfinite(v):
                raise ScenarioError(f"{self.field} {name}", v, "must be a finite number")
            object.__setattr__(self, name, float(v))
        if not self.lo < self.hi:
            raise ScenarioError(f"{self.field} range", f"{self.lo:g}:{self.hi:g}",
                                "must have LO < HI")
        n = self.points
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or \
                not 2 <= n <= MAX_POINTS:
            raise ScenarioError(f"{self.field} points", n,
                                f"must be a whole number in [2, {MAX_POINTS}]")
        object.__setattr__(self, "points", int(n))

    @property
    def values(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, self.points)

    def text(self) -> str:
        return f"{self.field}={self.lo:g}:{self.hi:g}:{self.points}"

    @classmethod
    def parse(cls, text: Any) -> Axis:
        """``FIELD=LO:HI:N``, e.g. ``platform.period=2:10:21`` (N defaults to 21)."""
        if isinstance(text, Axis):
            return text
        field, eq, rng = (text.partition("=") if isinstance(text, str) else ("", "", ""))
        parts = rng.split(":")
        if not eq or len(parts) not in (2, 3):
            raise ScenarioError("axis", text, "must be FIELD=LO:HI:N, e.g. "
                                "platform.period=2:10:21 or gains.theta[2]=50:400:15")
        try:
            lo, hi = float(parts[0]), float(parts[1])
            n = int(parts[2]) if len(parts) == 3 else 21
        except ValueError:
            raise ScenarioError("axis", text, "LO and HI must be numbers and N a whole "
                                "number, as in platform.period=2:10:21") from None
        return cls(field.strip(), lo, hi, n)


# --- the result ----------------------------------------------------------------------------

@dataclass(frozen=True)
class MapResult:
    """``status[i, j]`` etc. belong to the cell (x.values[i], y.values[j])."""

    scenario: Scenario          # the base: strategy and duration applied
    x: Axis
    y: Axis
    status: np.ndarray          # (nx, ny) int8: basin's outcomes, REFUSED, NO_DESIGN, NOT_RUN
    landed: np.ndarray          # (nx, ny) bool
    offset: np.ndarray          # (nx, ny) |vehicle − plate centre| at touchdown, m (NaN: none)
    rel_speed: np.ndarray       # (nx, ny) |relative velocity| at touchdown, m/s
    convergence_time: np.ndarray  # (nx, ny) s (NaN: never settled, see Metrics)
    time_to_land: np.ndarray    # (nx, ny) touchdown time, s (NaN: none)
    max_multiplier: np.ndarray  # (nx, ny) max |Floquet multiplier| of the design
    riccati_residual: np.ndarray  # (nx, ny) the design's relative residual of (21)
    max_tilt: np.ndarray        # (nx, ny) the largest |φ| or |θ| of the run, deg
    max_thrust: np.ndarray      # (nx, ny) the largest thrust u of the run, N
    sim_status: np.ndarray      # (nx, ny) int8: run.status as basin.SIM_STATUS (-1: none)
    message: np.ndarray         # (nx, ny) str: why a cell was refused or not designed
    designed: np.ndarray        # (nx, ny) bool: this cell ran a Riccati solve
    elapsed: float
    complete: bool

    @property
    def shape(self) -> tuple[int, int]:
        return self.status.shape

    @property
    def designs(self) -> int:
        """Riccati solves the sweep ran (cells that found their design cached: none)."""
        return int(np.sum(self.designed))

    def metric(self, name: str) -> np.ndarray:
        """(nx, ny) float: the cells' ``name`` (:data:`COLOUR_BY`); NaN where none."""
        if name == "status":
            return self.status.astype(float)
        if name not in METRICS:
            raise ScenarioError("metric", name, "must be one of " + ", ".join(COLOUR_BY))
        a = getattr(self, name).astype(float)
        if name == "landed":
            a[self.status < 0] = math.nan          # refused / no design / not run
        return a

    def counts(self) -> dict[str, int]:
        return {STATUS_NAMES[c]: int(np.sum(self.status == c)) for c in OUTCOMES
                if c != NOT_RUN or not self.complete}

    def cell(self, i: int, j: int) -> dict:
        """One cell's values as plain data (the dashboard's hover and the CLI's report)."""
        out = {self.x.field: float(self.x.values[i]), self.y.field: float(self.y.values[j]),
               "status": STATUS_NAMES[int(self.status[i, j])]}
        out.update({m: float(self.metric(m)[i, j]) for m in _FLOAT_FIELDS})
        out["landed"] = bool(self.landed[i, j])
        out["message"] = str(self.message[i, j])
        return out

    def cell_scenario(self, i: int, j: int) -> Scenario:
        """The cell's scenario (ScenarioError for a refused cell)."""
        return with_fields(self.scenario, {self.x.field: float(self.x.values[i]),
                                           self.y.field: float(self.y.values[j])})

    def summary_line(self) -> str:
        c = self.counts()
        parts = ", ".join(f"{k} {v}" for k, v in c.items() if v or k == "landed")
        return (f"{self.scenario.control.landing}: {self.status.size} cells over "
                f"{self.x.field} × {self.y.field}: {parts}; {self.designs} designs; "
                f"{self.elapsed:.1f} s ({1e3 * self.elapsed / self.status.size:.0f} ms "
                f"per cell)")

    # --- files -----------------------------------------------------------------------------

    def arrays(self) -> dict[str, np.ndarray]:
        out = {"x_values": self.x.values, "y_values": self.y.values,
               "axes": np.array([self.x.text(), self.y.text()])}
        out.update({f: getattr(self, f) for f in _CELL_FIELDS})
        out["message"] = np.asarray(self.message, dtype=str)
        out.update({"elapsed": np.array(self.elapsed), "complete": np.array(self.complete),
                    "status_names": np.array([f"{c}:{STATUS_NAMES[c]}" for c in OUTCOMES]),
                    "scenario_json": np.array(self.scenario.to_json(indent=None))})
        return out

    def save_npz(self, path: str | Path | BinaryIO) -> None:
        """Every array, the axes as ``FIELD=LO:HI:N`` text and the base scenario as JSON;
        loads with ``allow_pickle=False``."""
        npz.save(path, self.arrays())

    @classmethod
    def load_npz(cls, path: str | Path | BinaryIO) -> MapResult:
        with np.load(path, allow_pickle=False) as z:
            x, y = (Axis.parse(str(a)) for a in z["axes"])
            cells = {f: z[f] for f in (*_CELL_FIELDS, "message")}
            return cls(Scenario.from_json(str(z["scenario_json"])), x, y,
                       elapsed=float(z["elapsed"]), complete=bool(z["complete"]), **cells)

    def image(self, metric: str = "status", cell: int = 16) -> np.ndarray:
        """The map as an RGB image (:func:`orbitland_viz.map_picture.render`)."""
        from .map_picture import render  # map_picture imports this module: call back up
        return render(self, metric, cell)

    def save_png(self, path: str | Path, metric: str = "status", *, backend: str = "auto",
                 cell: int = 16) -> str:
        """The map coloured by ``metric``; returns the backend used, as
        :meth:`orbitland_viz.basin.BasinResult.save_png`."""
        from .map_picture import save_png  # map_picture imports this module: call back up
        return save_png(self, path, metric, backend=backend, cell=cell)


#: The per-cell arrays, in the order :func:`_run_chunk` returns them (after the index).
_CELL_FIELDS = ("status", "landed", "offset", "rel_speed", "convergence_time",
                "time_to_land", "max_multiplier", "riccati_residual", "max_tilt",
                "max_thrust", "sim_status", "designed")


def _empty(shape: tuple[int, int]) -> dict[str, np.ndarray]:
    res = {f: np.full(shape, np.nan) for f in _CELL_FIELDS}
    res["status"] = np.full(shape, NOT_RUN, dtype=np.int8)
    res["sim_status"] = np.full(shape, -1, dtype=np.int8)
    res["landed"] = np.zeros(shape, dtype=bool)
    res["designed"] = np.zeros(shape, dtype=bool)
    res["message"] = np.full(shape, "", dtype=object)
    return res


# --- the sweep -----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Spec:
    """One chunk's job: the base scenario (JSON data) and the two field paths."""

    scenario: dict
    fields: tuple[str, str]
    #: the values of the first cell, which :func:`_warm` runs
    first: tuple[float, float] = (math.nan, math.nan)


def cell_row(scenario: Scenario) -> tuple:
    """Design and run one valid cell: its :data:`_CELL_FIELDS` and its message."""
    before = pipeline.solve_count
    try:
        dsg = pipeline.design(scenario)
    except pipeline.DesignError as exc:
        return (NO_DESIGN, False, *([math.nan] * 8), -1, pipeline.solve_count != before,
                str(exc))
    designed = pipeline.solve_count != before
    run = pipeline.run(scenario, design_result=dsg)
    td = run.metrics.touchdown
    code, off, speed, t_td = DIVERGED, math.nan, math.nan, math.nan
    if run.status == "ok":
        code = NO_TOUCHDOWN
        if td is not None:
            code = LANDED if td.landed else MISSED
            off, speed, t_td = math.hypot(td.offset_x, td.offset_y), td.rel_speed, td.time
    conv = run.metrics.convergence_time
    d = dsg.diagnostics
    tilt = math.degrees(float(np.max(np.abs(run.state[:, 3:5])))) if run.t.size else math.nan
    thrust = float(np.max(run.inputs[:, 0])) if run.t.size else math.nan
    return (code, code == LANDED, off, speed, math.nan if conv is None else float(conv),
            t_td, float(d["max_abs_multiplier"]), float(d["riccati_residual"]), tilt,
            thrust, basin.SIM_STATUS.index(run.status), designed, "")


def _run_chunk(spec: _Spec, cells: list[tuple[tuple, tuple]]) -> list[tuple]:
    """Design and run the cells [(index, (x value, y value)), ...] (in any process)."""
    base = Scenario.from_dict(spec.scenario)
    out = []
    for index, values in cells:
        s = with_fields(base, dict(zip(spec.fields, values, strict=True)))
        out.append((index, *cell_row(s)))
    return out


def _warm(spec: _Spec) -> None:
    """Load the compiled loop here (one step of the first cell) before the pool forks."""
    s = with_fields(Scenario.from_dict(spec.scenario), dict(zip(spec.fields, spec.first,
                                                                strict=True)))
    with contextlib.suppress(pipeline.DesignError):
        pipeline.run(s.with_values("task.duration", 1.0 / s.sim.control_rate))


def sweep(scenario: Scenario, *, x: Axis | str, y: Axis | str, strategy: str | None = None,
          duration: float | None = None, executor: cf.Executor | None = None,
          workers: int | None = None, chunk_size: int | None = None,
          progress: Progress | None = None, cancel: Any = None) -> MapResult:
    """The map of ``scenario`` over the fields of ``x`` and ``y`` (:class:`Axis` or
    ``FIELD=LO:HI:N``); see the module docstring. ``strategy`` and ``duration`` override
    ``control.landing`` and ``task.duration`` as in :func:`orbitland_viz.basin.sweep`.
    Raises ScenarioError for bad arguments (fields, ranges, the two fields being one);
    a cell's own refusal is kept in the map, never raised."""
    t0 = time.perf_counter()
    scenario = basin._prepare(scenario, strategy, duration, workers)
    x, y = Axis.parse(x), Axis.parse(y)
    if x.field == y.field:
        raise ScenarioError("y", y.field, "must be another field than x")
    fields = (x.field, y.field)
    shape = (x.points, y.points)
    res = _empty(shape)
    # Validate every cell here (cheap), keep the refused ones with their message, and
    # order the rest by design key, so that a chunk's cells share their design.
    groups: dict[Any, list] = {}
    for i, xv in enumerate(x.values):
        for j, yv in enumerate(y.values):
            values = (float(xv), float(yv))
            try:
                s = with_fields(scenario, dict(zip(fields, values, strict=True)))
            except ScenarioError as exc:
                res["status"][i, j], res["message"][i, j] = REFUSED, str(exc)
                continue
            groups.setdefault(pipeline.design_key(s), []).append(((i, j), values, s))
    jobs = [(index, values) for cells in groups.values() for index, values, _ in cells]
    solved_here = None
    if jobs and executor is None:
        # The first cell's design is made here: forked workers inherit it, and with one
        # design for the whole map that is the only solve (a failure is each cell's to
        # report, with its message).
        index, _, s = next(iter(groups.values()))[0]
        before = pipeline.solve_count
        with contextlib.suppress(pipeline.DesignError):
            pipeline.design(s)
        solved_here = index if pipeline.solve_count != before else None
    if chunk_size is None and len(groups) > 1:
        size = max(len(c) for c in groups.values())
        if all(len(c) == size for c in groups.values()) and size <= 64:
            # whole designs per chunk, about as many cells as basin would give one
            default = basin.default_chunk(len(jobs), executor, workers)
            chunk_size = size * max(1, default // size)
    complete = True
    if jobs:
        def take(rows: list[tuple]) -> None:
            for index, *cells in rows:
                for f, value in zip((*_CELL_FIELDS, "message"), cells, strict=True):
                    res[f][index] = value

        spec = _Spec(scenario.to_dict(), fields, jobs[0][1])
        complete = basin._execute(spec, jobs, take,
                                  executor=executor, workers=workers, chunk_size=chunk_size,
                                  progress=progress, cancel=cancel, run_chunk=_run_chunk,
                                  warm=_warm)
    elif progress is not None:
        progress(0, 0)
    if solved_here is not None:          # the workers found that design cached
        res["designed"][solved_here] = True
    res["message"] = res["message"].astype(str)
    return MapResult(scenario, x, y, elapsed=time.perf_counter() - t0, complete=complete,
                     **res)
