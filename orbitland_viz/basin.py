"""Landing-basin maps: sweep two initial-state fields over a grid (by default (x, ẋ); also
(y, ẏ), (x, y), any two of :data:`AXES`), or run a list of starts in any of them
(:func:`sample`, e.g. the 4-D box of docs/lateral.md), and classify every landing.

One design is shared by every start (only the initial state changes), so the sweep designs
once, in the calling process, and ships the gain table R with each chunk of starts. The
workers need neither casadi nor the Riccati solver: they run the compiled closed loop of
:mod:`orbitland_viz.loop` through one :class:`~orbitland_viz.simulate.KernelRunner`
per thread, re-using its buffers, and classify each run with
:func:`orbitland_viz.metrics.touchdown`, the verdict :func:`orbitland_viz.run` gives::

    from orbitland_viz import basin, presets

    s = presets.get("paper-case1")
    res = basin.sweep(s, strategy="phase-locked", grid=21, duration=90.0)
    res.counts()               # {'landed': 441, 'missed': 0, 'no touchdown': 0, 'diverged': 0}
    res.save_npz("basin.npz")
    res.save_png("basin.png")

Per start: ``status`` LANDED (touched down on the plate), MISSED (touched down off the
plate), NO_TOUCHDOWN (never descended to the landing altitude within the task: for
phase-locked, never locked) or DIVERGED (the run ended early: diverged, flipped or hit the
ground; ``sim_status`` keeps which); at touchdown the offset from the plate's centre, the
phase error, the relative speed and whether the phase was locked (NaN / False where there
was no touchdown); when the phase first locked; the largest tilt and |ε| of the run; and
``nonfinite``: whether the run produced any non-finite number (the loop stops at the first
one, so they never spread).

**Executors.** ``executor=None`` (the default) runs a local process pool over the cores
(``workers`` processes; ``workers=1`` runs serially in this process). Any
:class:`concurrent.futures.Executor` works instead, and is left running for the caller:

- *Dask* (``pip install 'orbitland_viz[dask]'``), when one machine is not enough::

      from dask.distributed import Client
      client = Client("tcp://scheduler:8786")        # or Client(LocalCluster(...))
      res = basin.sweep(s, grid=101, executor=client.get_executor())

  The workers need ``orbitland_viz`` installed (same version), nothing else: each chunk
  carries its scenario and gain table (~0.4 MB). ``chunk_size`` sets the starts per task.
- Any other :class:`concurrent.futures.Executor` whose ``submit`` returns a future of
  ``fn(*args)`` run in a process with ``orbitland_viz`` installed. (No Ray adapter is
  documented: none is tested here.)

**Progress and cancellation** (e.g. for a dashboard panel, from a worker thread):
``progress(done, total)`` is called in the calling thread with the number of starts
finished, after each chunk; ``cancel`` is a :class:`threading.Event` (anything with
``is_set()``) or a callable returning True to stop. A cancelled sweep stops waiting within
~0.2 s, cancels the chunks not started, and returns what it has, with ``complete=False``
and status NOT_RUN for the rest.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import multiprocessing
import os
import threading
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from . import npz
from . import scenario as scenario_mod
from .loop import build
from .metrics import touchdown
from .scenario import LANDINGS, Scenario, ScenarioError
from .simulate import KernelRunner, first_lock, zeta_size
from .transverse import Orbit

LANDED, MISSED, DIVERGED, NO_TOUCHDOWN, NOT_RUN = 0, 1, 2, 3, -1
OUTCOMES = (LANDED, MISSED, NO_TOUCHDOWN, DIVERGED)     # in the order they are reported
#: A map cell or a Monte-Carlo run whose scenario the Scenario refuses (never a basin's:
#: its starts are checked before the sweep).
REFUSED = -2
STATUS_NAMES = {LANDED: "landed", MISSED: "missed", DIVERGED: "diverged",
                NO_TOUCHDOWN: "no touchdown", NOT_RUN: "not run", REFUSED: "refused"}
#: What each outcome means, for the legends of the PNG and of the dashboard's map.
LEGEND = {
    LANDED: "landed on the plate",
    MISSED: "touched down off the plate, or hard",
    NO_TOUCHDOWN: "never descended within the task",
    DIVERGED: "diverged, flipped or hit the ground",
    NOT_RUN: "not run (cancelled)",
}
SIM_STATUS = ("ok", "diverged", "flipped", "ground")     # the kernel's codes 0-3
#: Grid points per axis (101 × 101 ≈ 10k runs at most).
MAX_GRID = getattr(scenario_mod, "MAX_BASIN_GRID", 101)
#: How often a waiting sweep looks at ``cancel``, s.
CANCEL_POLL = 0.2

Progress = Callable[[int, int], Any]
#: The initial-state fields a sweep or a sample may vary.
AXES = ("x", "y", "xdot", "ydot")
#: How the axes read in labels.
AXIS_LABELS = {"x": "x(0) [m]", "y": "y(0) [m]", "xdot": "ẋ(0) [m/s]", "ydot": "ẏ(0) [m/s]"}


class _Outcomes:
    """What a map and a list of starts both report from their ``status`` and ``offset``."""

    status: np.ndarray
    offset: np.ndarray

    @property
    def landed_fraction(self) -> float:
        return float(np.mean(self.status == LANDED))

    @property
    def median_offset(self) -> float:
        """Median touchdown offset over the starts that landed, m (NaN if none did)."""
        sel = self.status == LANDED
        return float(np.median(self.offset[sel])) if np.any(sel) else math.nan


@dataclass(frozen=True)
class BasinResult(_Outcomes):
    """The map: ``status[i, j]`` etc. belong to the start (x0[i], xdot0[j]).

    ``x0`` and ``xdot0`` hold the values of the first and second of ``axes`` (by default
    x(0) and ẋ(0), hence the names; with ``axes=("y", "ydot")`` they are y(0) and ẏ(0)).
    """

    scenario: Scenario           # the base scenario: strategy, duration, everything else
    x0: np.ndarray               # (nx,) the first axis (m or m/s)
    xdot0: np.ndarray            # (nv,) the second axis
    status: np.ndarray           # (nx, nv) int8: LANDED, MISSED, NO_TOUCHDOWN, DIVERGED, NOT_RUN
    offset: np.ndarray           # (nx, nv) |vehicle − plate centre| at touchdown, m (NaN: none)
    offset_x: np.ndarray         # (nx, nv) vehicle x − plate x at touchdown, m (NaN: none)
    touchdown_time: np.ndarray   # (nx, nv) s (NaN: none)
    lock_time: np.ndarray        # (nx, nv) s: the phase first locked (NaN: never / paper)
    sim_status: np.ndarray       # (nx, nv) int8: the kernel's 0 ok 1 diverged 2 flipped 3 ground
    nonfinite: np.ndarray        # (nx, nv) bool: the run produced a non-finite number
    elapsed: float               # s of wall time for the sweep (design included)
    complete: bool
    #: (nx, nv) at touchdown: the vehicle's orbital phase − the plate's, deg (NaN: none)
    touchdown_phase_error: np.ndarray | None = None
    #: (nx, nv) at touchdown: |relative velocity| to the plate, m/s (NaN: none)
    touchdown_rel_speed: np.ndarray | None = None
    #: (nx, nv) bool: phase-locked and locked at touchdown (False: no touchdown / paper)
    touchdown_locked: np.ndarray | None = None
    #: (nx, nv) the largest |φ| or |θ| of the run, deg
    max_tilt: np.ndarray | None = None
    #: (nx, nv) the largest |ε| of the run (0 for paper)
    max_modulation: np.ndarray | None = None
    #: the two initial-state fields of the map (:data:`AXES`)
    axes: tuple[str, str] = ("x", "xdot")
    #: (nx, nv) vehicle y − plate y at touchdown, m (NaN: none)
    offset_y: np.ndarray | None = None
    #: (nx, nv) the sink rate onto the deck at touchdown, m/s (NaN: none; docs/deck.md)
    touchdown_sink_rate: np.ndarray | None = None

    @property
    def strategy(self) -> str:
        return self.scenario.control.landing

    @property
    def n_starts(self) -> int:
        return int(self.status.size)

    def counts(self) -> dict[str, int]:
        out = {STATUS_NAMES[c]: int(np.sum(self.status == c)) for c in OUTCOMES}
        if not self.complete:
            out["not run"] = int(np.sum(self.status == NOT_RUN))
        return out

    def landing_times(self) -> dict[str, float]:
        """The time to land, s: median and 95th percentile over every start (a start that
        did not land counts as never, +inf) and over the starts that landed (NaN if none)."""
        t = np.where(self.status == LANDED, self.touchdown_time, np.inf).ravel()
        landed = t[np.isfinite(t)]
        out = {"median_s": float(np.quantile(t, 0.5, method="higher")),
               "p95_s": float(np.quantile(t, 0.95, method="higher"))}
        for q, key in ((0.5, "landed_median_s"), (0.95, "landed_p95_s")):
            out[key] = float(np.quantile(landed, q)) if landed.size else math.nan
        return out

    @property
    def nan_runs(self) -> int:
        """Runs that produced a non-finite state, ζ or input."""
        return int(np.sum(self.nonfinite))

    def summary(self) -> dict:
        c = self.counts()
        return {"strategy": self.strategy, "starts": self.n_starts, **c,
                "landed_fraction": self.landed_fraction, "median_offset_m": self.median_offset,
                **{f"time_to_land_{k}": v for k, v in self.landing_times().items()},
                "nan_runs": self.nan_runs, "elapsed_s": self.elapsed,
                "duration_s": self.scenario.task.duration, "complete": self.complete}

    def summary_line(self) -> str:
        c = self.counts()
        med = self.median_offset
        med_s = "n/a" if math.isnan(med) else f"{1e3 * med:.1f} mm"
        extra = "" if self.complete else f", NOT RUN {c['not run']} (cancelled)"
        return (f"{self.strategy}: {self.n_starts} starts, landed {c['landed']} "
                f"({100 * self.landed_fraction:.1f}%), missed {c['missed']}, no touchdown "
                f"{c['no touchdown']}, diverged {c['diverged']}{extra}; median offset "
                f"{med_s}; NaN runs {self.nan_runs}; "
                f"{self.elapsed:.1f} s")

    def ascii(self) -> str:
        """The map as text: rows ẋ0 (top: largest), columns x0; L landed, m missed (off the
        plate), n no touchdown, D diverged."""
        sym = {LANDED: "L", MISSED: "m", NO_TOUCHDOWN: "n", DIVERGED: "D", NOT_RUN: "."}
        lines = []
        for j in range(self.xdot0.size - 1, -1, -1):
            lines.append(f"{self.xdot0[j]:+6.2f} " + " ".join(sym[int(c)] for c in
                                                                self.status[:, j]))
        return "\n".join(lines)

    # --- files -----------------------------------------------------------------------------

    def arrays(self) -> dict[str, np.ndarray]:
        """The NPZ's arrays: the per-start fields, ``axes``, ``status_names`` (index = code)
        and the scenario as JSON."""
        out = {"x0": self.x0, "xdot0": self.xdot0}
        out.update({f: getattr(self, f) for f in _CELL_FIELDS if getattr(self, f) is not None})
        out.update({
            "elapsed": np.array(self.elapsed), "complete": np.array(self.complete),
            "axes": np.array(self.axes),
            "status_names": np.array([STATUS_NAMES[c] for c in sorted(OUTCOMES)]),
            "scenario_json": np.array(self.scenario.to_json(indent=None)),
        })
        return out

    def save_npz(self, path: str | Path | BinaryIO) -> None:
        """Every array above plus the scenario as JSON; exactly at ``path`` (or into an
        open binary file)."""
        npz.save(path, self.arrays())

    @classmethod
    def load_npz(cls, path: str | Path) -> BasinResult:
        """Read :meth:`save_npz`'s file (also one written before issue 18, whose
        ``descent_start`` is the lock time and which lacks the touchdown columns)."""
        with np.load(path, allow_pickle=False) as z:
            s = Scenario.from_json(str(z["scenario_json"]))
            cells = {f: z[f] for f in _CELL_FIELDS if f in z.files}
            if "lock_time" not in cells and "descent_start" in z.files:
                cells["lock_time"] = z["descent_start"]
            axes = tuple(str(a) for a in z["axes"]) if "axes" in z.files else ("x", "xdot")
            return cls(s, z["x0"], z["xdot0"], elapsed=float(z["elapsed"]),
                       complete=bool(z["complete"]), axes=axes, **cells)

    def image(self, cell: int = 16) -> np.ndarray:
        """The heat map as an RGB image (uint8), ẋ0 up, x0 right, the start of the base
        scenario (for the presets: the paper's initial state) marked by a ring.

        Landed cells go from bright green (on the centre) to dark green (25 cm off);
        touched down off the plate is orange, never descended blue, diverged dark red, not
        run grey.
        """
        return _render(self, cell)

    def save_png(self, path: str | Path, *, backend: str = "auto", cell: int = 16) -> str:
        """Write the heat map; returns the backend used: ``"matplotlib"`` (when installed,
        the optional extra ``figures``: axes, labels, colour bar) or ``"numpy"`` (the plain
        image of :meth:`image`, written by a small zlib PNG writer)."""
        if backend not in ("auto", "matplotlib", "numpy"):
            raise ValueError(f"backend must be 'auto', 'matplotlib' or 'numpy', got {backend!r}")
        if backend in ("auto", "matplotlib"):
            try:
                _save_png_matplotlib(self, path)
                return "matplotlib"
            except ImportError:
                if backend == "matplotlib":
                    raise
        write_png(path, self.image(cell))
        return "numpy"


#: The per-start arrays of a map, in the order :func:`_run_chunk` returns them.
_CELL_FIELDS = ("status", "offset", "offset_x", "offset_y", "touchdown_time", "lock_time",
                "sim_status", "nonfinite", "touchdown_phase_error", "touchdown_rel_speed",
                "touchdown_locked", "max_tilt", "max_modulation", "touchdown_sink_rate")


# --- the sweep -----------------------------------------------------------------------------

@dataclass(frozen=True)
class _KernelDesign:
    """What the compiled loop needs of a design: the orbit and the gain table."""

    orbit: Orbit
    gain_table: np.ndarray


@dataclass(frozen=True)
class _Spec:
    """One chunk's job: the base scenario (as JSON data), the shared gain table and the
    initial-state fields each start sets."""

    scenario: dict
    orbit: tuple[float, float, float]
    gain_table: np.ndarray
    stop_at_touchdown: bool = False
    fields: tuple[str, ...] = ("x", "xdot")
    #: with ``estimation.enabled``: the design family (periods, amplitudes, tables,
    #: shape_tables) of orbitland_viz.estimation, shared by every start
    family: tuple | None = None


def _plate(spec: _Spec, base: Scenario):
    """The compiled loop's plate model for the spec's scenario (None: the paper's)."""
    if not base.estimation.enabled:
        return None
    from . import estimation

    periods, amps, tables, shape_tables = spec.family
    fam = estimation.DesignFamily(periods, amps, tables, base.platform.phase, 0.0,
                                  shape_tables)
    return build.plate_model(base, fam, base.n_steps)


def _family(scenario: Scenario) -> tuple | None:
    """The design family a sweep of ``scenario`` ships to its workers."""
    if not scenario.estimation.enabled:
        return None
    from . import estimation
    from .pipeline import design

    fam = estimation.design_family(scenario, design)
    return (fam.periods, fam.amplitudes, np.ascontiguousarray(fam.tables),
            np.ascontiguousarray(fam.shape_tables))


_local = threading.local()


def _runner(n_steps: int, n_zeta: int) -> KernelRunner:
    """One runner (buffers) per thread and run length: safe under threaded executors."""
    r = getattr(_local, "runner", None)
    if r is None or r.n_steps != n_steps or r.n_zeta != n_zeta:
        r = KernelRunner(n_steps, n_zeta)
        _local.runner = r
    return r


def _run_chunk(spec: _Spec, starts: list[tuple[tuple, tuple]]) -> list[tuple]:
    """Run the starts [(index, values of spec.fields), ...]; one result tuple per start
    (in any process): the index, then the fields of :data:`_CELL_FIELDS` in order."""
    base = Scenario.from_dict(spec.scenario)
    dsg = _KernelDesign(Orbit(*spec.orbit), spec.gain_table)
    runner = _runner(base.n_steps, zeta_size(base))
    plate = _plate(spec, base)
    out = []
    for index, values in starts:
        s = base.replace(initial_state=dataclasses.replace(
            base.initial_state, **dict(zip(spec.fields, values, strict=True))))
        status, k = runner.run(s, dsg, stop_at_touchdown=spec.stop_at_touchdown,
                               plate=plate)
        nonfinite = not (np.isfinite(runner.state[:k]).all() and np.isfinite(
            runner.inputs[:k]).all() and np.isfinite(runner.zeta[:k]).all())
        locked = runner.landing[:k, 2] > 0.5
        t_lock = first_lock(runner.t[:k], locked)
        code, off, off_x, off_y, t_td, err, speed, td_locked, sink = (
            DIVERGED, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, False,
            math.nan)
        if status == "ok":
            td = touchdown(s, runner.t[:k], runner.state[:k])
            if td is None:
                code = NO_TOUCHDOWN
            else:
                code = LANDED if td.landed else MISSED
                off, off_x, off_y = math.hypot(td.offset_x, td.offset_y), td.offset_x, \
                    td.offset_y
                t_td = td.time
                err, speed, sink = td.phase_error_deg, td.rel_speed, td.rel_vertical_speed
                td_locked = bool(locked[int(np.searchsorted(runner.t[:k], td.time))])
        tilt = math.degrees(float(np.max(np.abs(runner.state[:k, 3:5]))))   # NaN if non-finite
        out.append((index, code, off, off_x, off_y, t_td,
                    math.nan if t_lock is None else t_lock, SIM_STATUS.index(status),
                    nonfinite, err, speed, td_locked, tilt,
                    float(np.max(np.abs(runner.landing[:k, 1]))), sink))
    return out


def _warm(spec: _Spec) -> None:
    """Load the compiled loop in this process (one step), before the pool forks."""
    base = Scenario.from_dict(spec.scenario)
    one = base.with_values("task.duration", 1.0 / base.sim.control_rate)
    KernelRunner(one.n_steps, zeta_size(one)).run(one, _KernelDesign(Orbit(*spec.orbit),
                                                                      spec.gain_table),
                                                  plate=_plate(spec, one))


def grid_axes(grid: int | tuple[int, int], x_range: tuple[float, float],
              xdot_range: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The x0 and ẋ0 axes of the map, validated (ScenarioError names the argument)."""
    if isinstance(grid, tuple | list):
        if len(grid) != 2:
            raise ScenarioError("grid", grid, "must be one number of points per axis or two "
                                "(nx, nv)")
        nx, nv = grid
    else:
        nx, nv = grid, grid
    for name, n in (("grid", nx), ("grid", nv)):
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 2 <= n <= MAX_GRID:
            raise ScenarioError(name, grid, f"must be a whole number of points per axis in "
                                            f"[2, {MAX_GRID}]")
    axes = []
    for name, rng, n in (("x_range", x_range, nx), ("xdot_range", xdot_range, nv)):
        try:
            lo, hi = (float(v) for v in rng)
        except (TypeError, ValueError):
            raise ScenarioError(name, rng, "must be two numbers (lo, hi)") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ScenarioError(name, rng, "must be finite with lo < hi")
        axes.append(np.linspace(lo, hi, int(n)))
    return axes[0], axes[1]


def _cancelled(cancel: Any) -> bool:
    if cancel is None:
        return False
    if hasattr(cancel, "is_set"):
        return bool(cancel.is_set())
    return bool(cancel())


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def default_chunk(total: int, executor: cf.Executor | None, workers: int | None) -> int:
    """Starts per task: about 8 tasks per worker (so that they finish together), 32 at
    most (so that progress and cancel stay responsive)."""
    n_par = workers or getattr(executor, "_max_workers", None) or default_workers()
    return max(1, min(32, math.ceil(total / (8 * n_par))))


def _axes(axes: Any, name: str = "axes", n: int | None = 2) -> tuple[str, ...]:
    """Validated initial-state fields: distinct names from :data:`AXES`."""
    if isinstance(axes, str):
        axes = tuple(a.strip() for a in axes.split(","))
    try:
        out = tuple(axes)
    except TypeError:
        raise ScenarioError(name, axes, "must name initial-state fields, e.g. 'x,xdot'") \
            from None
    if (n is not None and len(out) != n) or not out or len(set(out)) != len(out) or any(
            a not in AXES for a in out):
        count = f"{n} distinct" if n is not None else "distinct"
        raise ScenarioError(name, axes, f"must be {count} of " + ", ".join(AXES))
    return out


def _prepare(scenario: Scenario, strategy: str | None, duration: float | None,
             workers: int | None) -> Scenario:
    """The scenario a sweep or a sample runs: strategy and duration applied, validated."""
    if not isinstance(scenario, Scenario):
        raise ScenarioError("scenario", type(scenario).__name__, "must be a Scenario")
    if strategy is not None:
        if strategy not in LANDINGS:
            raise ScenarioError("strategy", strategy, "must be one of "
                                + ", ".join(repr(a) for a in LANDINGS))
        scenario = scenario.replace(control=dataclasses.replace(scenario.control,
                                                                landing=strategy))
    if duration is not None:
        scenario = scenario.with_values("task.duration", duration)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ScenarioError("workers", workers, "must be a whole number ≥ 1")
    return scenario


def _execute(spec: _Spec, starts: list[tuple[tuple, tuple]], take: Callable[[list], None],
             *, executor: cf.Executor | None, workers: int | None, chunk_size: int | None,
             progress: Progress | None, cancel: Any,
             run_chunk: Callable[[Any, list], list] | None = None,
             warm: Callable[[Any], None] | None = None) -> bool:
    """Run the starts in chunks on the executor; ``take`` each chunk's rows. Returns
    whether every chunk ran (False: cancelled). ``run_chunk(spec, chunk)`` (a module-level
    function, so that it pickles; default :func:`_run_chunk`) runs one chunk: the
    Monte-Carlo sweeps of :mod:`orbitland_viz.montecarlo` bring their own, as do the
    design maps of :mod:`orbitland_viz.maps` and their ``warm(spec)``, which loads what the
    local pool's forked workers should inherit (default :func:`_warm`)."""
    run_chunk = _run_chunk if run_chunk is None else run_chunk
    warm = _warm if warm is None else warm
    total = len(starts)
    if chunk_size is None:
        chunk_size = default_chunk(total, executor, workers)
    elif isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ScenarioError("chunk_size", chunk_size, "must be a whole number ≥ 1")
    chunks = [starts[a:a + chunk_size] for a in range(0, total, chunk_size)]
    done = 0

    def count(rows: list[tuple]) -> None:
        nonlocal done
        take(rows)
        done += len(rows)
        if progress is not None:
            progress(done, total)

    if progress is not None:
        progress(0, total)
    complete = True
    if executor is None and (workers or default_workers()) == 1:
        for chunk in chunks:
            if _cancelled(cancel):
                complete = False
                break
            count(run_chunk(spec, chunk))
    else:
        own = executor is None
        if own:
            warm(spec)              # forked workers inherit the compiled loop
        pool = executor if not own else cf.ProcessPoolExecutor(
            max_workers=min(workers or default_workers(), len(chunks)),
            mp_context=_mp_context())
        pending: set = set()
        finished_ok = False
        try:
            pending = {pool.submit(run_chunk, spec, chunk) for chunk in chunks}
            while pending:
                if _cancelled(cancel):
                    complete = False
                    break
                finished, pending = cf.wait(pending, timeout=CANCEL_POLL,
                                            return_when=cf.FIRST_COMPLETED)
                for fut in finished:
                    count(fut.result())
            finished_ok = complete
        finally:
            for fut in pending:         # cancelled, or a chunk raised: drop the rest
                fut.cancel()
            if own:
                pool.shutdown(wait=finished_ok, cancel_futures=True)
    if complete and done != total:      # pragma: no cover - a bug, not a user error
        raise RuntimeError(f"the sweep finished {done} of {total} starts")
    return complete


def sweep(scenario: Scenario, *, strategy: str | None = None,
          grid: int | tuple[int, int] = 21, x_range: tuple[float, float] = (-1.0, 1.0),
          xdot_range: tuple[float, float] = (-1.0, 1.0), duration: float | None = None,
          executor: cf.Executor | None = None, workers: int | None = None,
          chunk_size: int | None = None, progress: Progress | None = None,
          cancel: Any = None, stop_at_touchdown: bool = False, design_result=None,
          axes: tuple[str, str] | str = ("x", "xdot")) -> BasinResult:
    """The landing basin of ``scenario`` over a grid of two initial-state fields.

    ``axes`` names them (two of :data:`AXES`; default (x, ẋ), the map of
    docs/phase_locked.md; (y, ẏ) and (x, y) are the lateral maps of docs/lateral.md);
    ``x_range`` and ``xdot_range`` are the ranges of the first and the second.
    ``strategy`` (``paper`` or ``phase-locked``) and ``duration`` (s) override the
    scenario's ``control.landing`` and ``task.duration``; everything else is the
    scenario's. Every start runs to the end of the task and is classified as
    :func:`orbitland_viz.run` would: a run that touched down but failed later counts as
    diverged. ``stop_at_touchdown=True`` instead stops each run once it has touched down
    and z* has reached the plate, deciding its outcome there (there is no contact model
    beyond it): about twice as fast, and the same map unless a run fails after landing
    (the paper's strategy does, from 6 of the 441 starts of the 21×21 map).
    ``design_result`` re-uses a design of this scenario. See the module docstring for
    ``executor``, ``workers``, ``progress`` and ``cancel``. Raises :class:`ScenarioError`
    for bad arguments and :class:`~orbitland_viz.pipeline.DesignError` when the design
    fails.
    """
    from .pipeline import design_for

    t0 = time.perf_counter()
    scenario = _prepare(scenario, strategy, duration, workers)
    axes = _axes(axes)
    xs, vs = grid_axes(grid, x_range, xdot_range)
    # Every start must be a valid initial state: check the corners now, not in a worker.
    for x0 in (xs[0], xs[-1]):
        for v0 in (vs[0], vs[-1]):
            dataclasses.replace(scenario.initial_state, **{axes[0]: float(x0),
                                                           axes[1]: float(v0)})
    dsg = design_for(scenario, design_result)
    orb = dsg.orbit
    spec = _Spec(scenario.to_dict(), (orb.amplitude, orb.period, orb.phase),
                 np.ascontiguousarray(dsg.gain_table), bool(stop_at_touchdown), axes,
                 _family(scenario))
    starts = [((i, j), (float(x0), float(v0))) for i, x0 in enumerate(xs)
              for j, v0 in enumerate(vs)]
    shape = (xs.size, vs.size)
    res = _empty(shape)
    complete = _execute(spec, starts, lambda rows: _fill(res, rows), executor=executor,
                        workers=workers, chunk_size=chunk_size, progress=progress,
                        cancel=cancel)
    return BasinResult(scenario, xs, vs, elapsed=time.perf_counter() - t0, complete=complete,
                       axes=axes, **res)


def _empty(shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Every per-start field of :data:`_CELL_FIELDS`, not run yet."""
    res = {f: np.full(shape, np.nan) for f in _CELL_FIELDS}
    res["status"] = np.full(shape, NOT_RUN, dtype=np.int8)
    res["sim_status"] = np.full(shape, -1, dtype=np.int8)
    res["nonfinite"] = np.zeros(shape, dtype=bool)
    res["touchdown_locked"] = np.zeros(shape, dtype=bool)
    return res


def _fill(res: dict[str, np.ndarray], rows: list[tuple]) -> None:
    """Put :func:`_run_chunk`'s rows (index, then the fields of :data:`_CELL_FIELDS`)."""
    for index, *cells in rows:
        for f, value in zip(_CELL_FIELDS, cells, strict=True):
            res[f][index] = value


@dataclass(frozen=True)
class SampleResult(_Outcomes):
    """Outcomes of a list of starts: ``status[k]`` etc. belong to ``starts[k]`` (values of
    ``fields``)."""

    scenario: Scenario
    fields: tuple[str, ...]
    starts: np.ndarray           # (n, len(fields))
    status: np.ndarray           # (n,) LANDED, MISSED, NO_TOUCHDOWN, DIVERGED, NOT_RUN
    offset: np.ndarray           # (n,) 2-D offset from the plate's centre at touchdown, m
    offset_x: np.ndarray
    offset_y: np.ndarray
    touchdown_time: np.ndarray
    lock_time: np.ndarray
    sim_status: np.ndarray
    nonfinite: np.ndarray
    touchdown_phase_error: np.ndarray
    touchdown_rel_speed: np.ndarray
    touchdown_locked: np.ndarray
    max_tilt: np.ndarray
    max_modulation: np.ndarray
    touchdown_sink_rate: np.ndarray
    elapsed: float
    complete: bool

    def counts(self) -> dict[str, int]:
        return {STATUS_NAMES[c]: int(np.sum(self.status == c)) for c in (*OUTCOMES, NOT_RUN)}

    def summary_line(self) -> str:
        c = self.counts()
        med = self.median_offset
        med_s = "n/a" if math.isnan(med) else f"{1e3 * med:.2f} mm"
        return (f"{self.scenario.control.landing}, lateral {self.scenario.control.lateral}: "
                f"{self.status.size} starts over ({', '.join(self.fields)}), landed "
                f"{c['landed']} ({100 * self.landed_fraction:.1f}%), missed {c['missed']}, "
                f"no touchdown {c['no touchdown']}, diverged {c['diverged']}; median 2-D "
                f"offset {med_s}; NaN runs {int(np.sum(self.nonfinite))}; "
                f"{self.elapsed:.1f} s")


def box_starts(n: int, box: dict[str, tuple[float, float]], seed: int = 0) -> np.ndarray:
    """``n`` starts drawn uniformly in the box {field: (lo, hi)}, reproducible from ``seed``
    (numpy's default generator); columns in the box's order."""
    rng = np.random.default_rng(seed)
    lo = np.array([v[0] for v in box.values()], dtype=float)
    hi = np.array([v[1] for v in box.values()], dtype=float)
    return lo + (hi - lo) * rng.random((int(n), lo.size))


def sample(scenario: Scenario, starts: np.ndarray, fields: tuple[str, ...] | str, *,
           strategy: str | None = None, duration: float | None = None,
           executor: cf.Executor | None = None, workers: int | None = None,
           chunk_size: int | None = None, progress: Progress | None = None,
           cancel: Any = None, stop_at_touchdown: bool = False, design_result=None
           ) -> SampleResult:
    """Run and classify each start (a row of ``starts``: values of ``fields``, any of
    :data:`AXES`) on the same executors as :func:`sweep`, e.g. the 4-D box of
    docs/lateral.md with :func:`box_starts`."""
    from .pipeline import design_for

    t0 = time.perf_counter()
    scenario = _prepare(scenario, strategy, duration, workers)
    fields = _axes(fields, "fields", None)
    starts = np.asarray(starts, dtype=float)
    if starts.ndim != 2 or starts.shape[1] != len(fields) or starts.shape[0] < 1 or \
            starts.shape[0] > MAX_GRID * MAX_GRID:
        raise ScenarioError("starts", f"<array {starts.shape}>",
                            f"must be (n, {len(fields)}) with 1 ≤ n ≤ {MAX_GRID * MAX_GRID}")
    for lo_hi in (starts.min(axis=0), starts.max(axis=0)):
        dataclasses.replace(scenario.initial_state, **dict(zip(fields, map(float, lo_hi),
                                                               strict=True)))
    dsg = design_for(scenario, design_result)
    orb = dsg.orbit
    spec = _Spec(scenario.to_dict(), (orb.amplitude, orb.period, orb.phase),
                 np.ascontiguousarray(dsg.gain_table), bool(stop_at_touchdown), fields,
                 _family(scenario))
    jobs = [((k,), tuple(float(v) for v in row)) for k, row in enumerate(starts)]
    res = _empty((starts.shape[0],))
    complete = _execute(spec, jobs, lambda rows: _fill(res, rows), executor=executor,
                        workers=workers, chunk_size=chunk_size, progress=progress,
                        cancel=cancel)
    return SampleResult(scenario, fields, starts, elapsed=time.perf_counter() - t0,
                        complete=complete, **res)


def _mp_context():
    """How the local pool starts its workers.

    ``fork`` when this process runs no other Python thread (a script, the CLI): it starts
    fastest and needs no ``if __name__ == "__main__"`` guard. Otherwise (a dashboard
    calling from a worker thread) ``forkserver``, never forking a process that runs
    threads; it, like ``spawn`` where there is no ``forkserver``, re-imports the main
    module, which must then be guarded.
    """
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


# --- pictures ------------------------------------------------------------------------------

#: The map's colours (RGB): the PNG here and the dashboard's Basin tab share them.
COLOURS = {MISSED: (230, 140, 30), NO_TOUCHDOWN: (90, 150, 220), DIVERGED: (120, 20, 30),
           NOT_RUN: (150, 150, 150)}
LANDED_NEAR, LANDED_FAR = np.array([120, 230, 110]), np.array([20, 90, 40])


def plate_fraction(res: BasinResult) -> np.ndarray:
    """(nx, nv) touchdown offset over half the plate, clipped to [0, 1] (0 where none):
    where a landed cell sits between the map's bright and dark greens."""
    half = res.scenario.task.plate_size / 2
    return np.clip(np.nan_to_num(res.offset, nan=0.0) / half, 0.0, 1.0)


def _cell_colours(res: BasinResult) -> np.ndarray:
    """(nv, nx, 3) uint8, row 0 = largest ẋ0 (top of the picture)."""
    st = res.status.T[::-1]
    frac = plate_fraction(res).T[::-1][..., None]
    rgb = (LANDED_NEAR * (1 - frac) + LANDED_FAR * frac).astype(np.uint8)
    for code, col in COLOURS.items():
        rgb[st == code] = col
    return rgb


def _render(res: BasinResult, cell: int) -> np.ndarray:
    # the marker: the base scenario's (x0, ẋ0), at its place on the continuous axes
    mark = tuple(getattr(res.scenario.initial_state, a) for a in res.axes)
    return picture(_cell_colours(res), res.x0, res.xdot0, mark, cell)


def picture(rgb: np.ndarray, xs: np.ndarray, ys: np.ndarray, mark: tuple[float, float],
            cell: int) -> np.ndarray:
    """A map's image: the (ny, nx, 3) cell colours (row 0 = largest y) as ``cell``-pixel
    squares, with :func:`draw_ring` at ``mark`` = (x, y) on the continuous axes."""
    if isinstance(cell, bool) or not isinstance(cell, int) or not 1 <= cell <= 64:
        raise ValueError(f"cell must be a whole number of pixels in [1, 64], got {cell!r}")
    img = np.repeat(np.repeat(rgb, cell, axis=0), cell, axis=1)
    px = (mark[0] - xs[0]) / (xs[-1] - xs[0]) * (xs.size - 1) * cell + cell / 2
    py = (ys[-1] - mark[1]) / (ys[-1] - ys[0]) * (ys.size - 1) * cell + cell / 2
    draw_ring(img, px, py, cell)
    return img


def draw_ring(img: np.ndarray, px: float, py: float, cell: int) -> None:
    """Mark the pixel position (px, py) of ``img`` with a white ring edged in black and a
    black dot (nothing when it lies more than a cell outside the picture)."""
    h, w = img.shape[:2]
    if -cell <= px <= w + cell and -cell <= py <= h + cell:
        yy, xx = np.mgrid[0:h, 0:w]
        r = np.hypot(xx + 0.5 - px, yy + 0.5 - py)
        radius = max(3.0, 0.45 * cell)
        img[np.abs(r - radius) < max(1.0, cell / 10)] = (255, 255, 255)
        img[np.abs(r - radius - max(1.0, cell / 10)) < max(0.6, cell / 16)] = (0, 0, 0)
        img[r < max(1.0, cell / 10)] = (0, 0, 0)


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write :func:`png_bytes` of ``rgb`` exactly at ``path``."""
    data = png_bytes(rgb)
    with open(path, "wb") as f:
        f.write(data)


def png_bytes(rgb: np.ndarray) -> bytes:
    """A truecolour 8-bit PNG of an (h, w, 3) uint8 array: zlib and the PNG chunks, no
    dependencies beyond numpy."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] < 1 or rgb.shape[1] < 1:
        raise ValueError(f"need an (h, w, 3) image, got shape {rgb.shape}")
    h, w = rgb.shape[:2]
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, 3 * w)], axis=1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return (len(data).to_bytes(4, "big") + body
                + (zlib.crc32(body) & 0xFFFFFFFF).to_bytes(4, "big"))

    ihdr = w.to_bytes(4, "big") + h.to_bytes(4, "big") + bytes([8, 2, 0, 0, 0])
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), 9)) + chunk(b"IEND", b""))


def read_png(path: str | Path) -> np.ndarray:
    """Read back what :func:`write_png` writes (8-bit RGB, filter 0); for tests."""
    data = Path(path).read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        n = int.from_bytes(data[pos:pos + 4], "big")
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        crc = int.from_bytes(data[pos + 8 + n:pos + 12 + n], "big")
        if zlib.crc32(kind + body) & 0xFFFFFFFF != crc:
            raise ValueError(f"bad CRC in chunk {kind!r}")
        if kind == b"IHDR":
            w, h = int.from_bytes(body[:4], "big"), int.from_bytes(body[4:8], "big")
            if body[8:10] != bytes([8, 2]):
                raise ValueError("only 8-bit RGB is supported")
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    if np.any(raw[:, 0] != 0):
        raise ValueError("only filter type 0 is supported")
    return raw[:, 1:].reshape(h, w, 3).copy()


def _save_png_matplotlib(res: BasinResult, path: str | Path) -> None:
    fig = matplotlib_figure(res)
    with open(path, "wb") as f:
        fig.savefig(f, format="png")


def matplotlib_figure(res: BasinResult):
    """The heat map as a matplotlib Figure: axes, title and the outcomes' legend."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(8.4, 5.2), dpi=120)
    fig.subplots_adjust(left=0.09, right=0.66)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    dx = (res.x0[-1] - res.x0[0]) / (2 * (res.x0.size - 1))
    dv = (res.xdot0[-1] - res.xdot0[0]) / (2 * (res.xdot0.size - 1))
    extent = (res.x0[0] - dx, res.x0[-1] + dx, res.xdot0[0] - dv, res.xdot0[-1] + dv)
    ax.imshow(_cell_colours(res), extent=extent, aspect="auto", interpolation="nearest")
    s0 = res.scenario.initial_state
    m0, m1 = (getattr(s0, a) for a in res.axes)
    ax.plot([m0], [m1], marker="o", markersize=10, markerfacecolor="none",
            markeredgecolor="black", markeredgewidth=2, linestyle="none",
            label=f"initial state ({m0:g}, {m1:g})")
    ax.set_xlabel(AXIS_LABELS[res.axes[0]])
    ax.set_ylabel(AXIS_LABELS[res.axes[1]])
    c = res.counts()
    med = res.median_offset
    med_s = "n/a" if math.isnan(med) else f"{1e3 * med:.1f} mm"
    ax.set_title(f"{res.strategy}: landed {c['landed']}/{res.n_starts}, off the plate "
                 f"{c['missed']}, never descended {c['no touchdown']}, diverged "
                 f"{c['diverged']}, median offset {med_s}", fontsize=9)
    handles = [Patch(color=np.array(LANDED_NEAR) / 255,
                     label=f"{LEGEND[LANDED]} (bright: centre)"),
               Patch(color=np.array(LANDED_FAR) / 255, label=f"{LEGEND[LANDED]}, 25 cm off")]
    handles += [Patch(color=np.array(COLOURS[c]) / 255, label=LEGEND[c])
                for c in (MISSED, NO_TOUCHDOWN, DIVERGED)]
    if not res.complete:
        handles.append(Patch(color=np.array(COLOURS[NOT_RUN]) / 255, label=LEGEND[NOT_RUN]))
    ax.legend(handles=[*handles, *ax.get_legend_handles_labels()[0]], fontsize=8,
              loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return fig
