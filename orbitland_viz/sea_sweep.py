"""One ship-deck scenario over many sea states: each sea seed is a run, judged at its
touchdown against the deck (issue 28 §5; docs/deck.md, "Targets: ship decks";
``benchmarks/bench_ship_deck.py``).

::

    from orbitland_viz import presets, sea_sweep

    res = sea_sweep.sweep(presets.get("ship-deck-ss4"), range(200))
    res.landing_probability()      # (p̂, lower, upper): Wilson score interval, 95 %
    res.summary()                  # sink rate p95, tilt, wait median, ...

The design (and, with ``estimation.enabled``, its design family) is made once: the
controller does not know the sea, so every run shares them; each run estimates the deck
from its own measurements. The runs go to the executors of :mod:`orbitland_viz.basin`
(a local process pool by default) and stop at their touchdown (see :func:`_run_chunk`).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from . import basin
from .metrics import touchdown
from .montecarlo import wilson_interval
from .scenario import DECK_TIMINGS, Scenario, ScenarioError
from .simulate import zeta_size
from .transverse import Orbit


@dataclass(frozen=True)
class _Spec:
    """One chunk's job: the base scenario, the shared gain table and design family."""

    scenario: dict
    orbit: tuple[float, float, float]
    gain_table: np.ndarray
    family: tuple | None = None


def _run_chunk(spec: _Spec, runs: list[tuple[int, tuple[int]]]) -> list[tuple]:
    """Run [(index, (sea seed,)), ...]; one row per run: (index, refused, touched down,
    landed, hard, sink rate, tilt, wait, touchdown time). A sea seed whose deck the
    scenario refuses (it dips to the ground, or rises to the vehicle's start) is refused,
    not run: no landing."""
    base = Scenario.from_dict(spec.scenario)
    dsg = basin._KernelDesign(Orbit(*spec.orbit), spec.gain_table)
    runner = basin._runner(base.n_steps, zeta_size(base))
    out = []
    for index, (sea_seed,) in runs:
        try:
            s = base.replace(sea=dataclasses.replace(base.sea, seed=int(sea_seed)))
        except ScenarioError:
            out.append((index, True, False, False, False, *[math.nan] * 4))
            continue
        plate = basin._plate(spec, s)
        status, k = runner.run(s, dsg, stop_at_touchdown=True, plate=plate)
        td = touchdown(s, runner.t[:k], runner.state[:k]) if status == "ok" else None
        if td is None and status == "ok" and k <= s.n_steps:
            # The loop stopped at a touchdown that metrics.touchdown does not find in the
            # samples it kept (both judge the tilted surface under the vehicle, so this is
            # a safety net, not a path a run is known to take): run this one to the end.
            status, k = runner.run(s, dsg, plate=plate)
            td = touchdown(s, runner.t[:k], runner.state[:k]) if status == "ok" else None
        if td is None:
            out.append((index, False, False, False, False, *[math.nan] * 4))
            continue
        wait = math.nan if td.wait_time is None else td.wait_time
        out.append((index, False, True, td.landed, td.hard, td.rel_vertical_speed, td.deck_tilt_deg,
                    wait, td.time))
    return out


@dataclass(frozen=True)
class SeaSweep:
    """Per sea seed: whether the scenario refused its sea (the deck would dip to the
    ground, or rise to the start: counted as no landing), touched down, landed or landed
    hard, and the touchdown's sink rate (m/s), deck tilt (deg), wait (s) and time (s); NaN
    without a touchdown."""

    scenario: Scenario
    seeds: np.ndarray
    refused: np.ndarray
    touched: np.ndarray
    landed: np.ndarray
    hard: np.ndarray
    sink_rate: np.ndarray
    tilt_deg: np.ndarray
    wait: np.ndarray
    time: np.ndarray
    elapsed: float

    def landing_probability(self, confidence: float = 0.95) -> tuple[float, float, float]:
        """(p̂, lower, upper): the landed fraction and its two-sided Wilson interval."""
        n = int(self.seeds.size)
        k = int(np.sum(self.landed))
        return (k / n if n else math.nan, *wilson_interval(k, n, confidence))

    def summary(self) -> dict[str, float]:
        """The figures of the targets, over the runs that touched down."""
        p, lo, hi = self.landing_probability()

        def q(x: np.ndarray, pct: float) -> float:
            x = x[np.isfinite(x)]
            return float(np.percentile(x, pct)) if x.size else math.nan

        return {"runs": int(self.seeds.size), "landed": int(np.sum(self.landed)),
                "hard": int(np.sum(self.hard)), "refused": int(np.sum(self.refused)),
                "no_touchdown": int(np.sum(~self.touched & ~self.refused)), "p": p,
                "wilson_lower": lo, "wilson_upper": hi, "sink_p95": q(self.sink_rate, 95),
                "sink_max": q(self.sink_rate, 100), "tilt_p95": q(self.tilt_deg, 95),
                "tilt_max": q(self.tilt_deg, 100), "wait_median": q(self.wait, 50),
                "wait_p95": q(self.wait, 95), "elapsed": self.elapsed}


def sweep(scenario: Scenario, seeds: Iterable[int], *, deck_timing: str | None = None,
          executor: cf.Executor | None = None, workers: int | None = None,
          chunk_size: int | None = None, progress: basin.Progress | None = None,
          cancel=None) -> SeaSweep:
    """Run ``scenario`` once per ``sea.seed`` in ``seeds`` (with ``control.deck_timing``
    set to ``deck_timing`` if given); every argument is checked first (ScenarioError)."""
    from .pipeline import design_for

    t0 = time.perf_counter()
    if not isinstance(scenario, Scenario) or not scenario.sea.enabled:
        raise ScenarioError("sea.enabled", getattr(getattr(scenario, "sea", None), "enabled",
                                                   None),
                            "a sea sweep needs a Scenario with a sea (sea.enabled = true)")
    if deck_timing is not None:
        if deck_timing not in DECK_TIMINGS:
            raise ScenarioError("deck_timing", deck_timing, "must be one of "
                                + ", ".join(repr(d) for d in DECK_TIMINGS))
        scenario = scenario.with_values("control.deck_timing", deck_timing)
    seeds = np.array([int(s) for s in seeds], dtype=np.int64)
    if seeds.size == 0 or np.any(seeds < 0) or np.any(seeds >= 2**32):
        raise ScenarioError("seeds", seeds.tolist()[:5], "must be one or more sea seeds in "
                            "[0, 2³²−1]")
    dsg = design_for(scenario)
    orb = dsg.orbit
    spec = _Spec(scenario.to_dict(), (orb.amplitude, orb.period, orb.phase),
                 np.ascontiguousarray(dsg.gain_table), basin._family(scenario))
    n = seeds.size
    cols = {name: np.full(n, np.nan) for name in ("sink_rate", "tilt_deg", "wait", "time")}
    flags = {name: np.zeros(n, bool) for name in ("refused", "touched", "landed", "hard")}

    def take(rows: list[tuple]) -> None:
        for i, refused, touched, landed, hard, sink, tilt, wait, t_td in rows:
            flags["refused"][i], flags["touched"][i] = refused, touched
            flags["landed"][i], flags["hard"][i] = landed, hard
            cols["sink_rate"][i], cols["tilt_deg"][i] = sink, tilt
            cols["wait"][i], cols["time"][i] = wait, t_td

    basin._execute(spec, [(i, (int(seeds[i]),)) for i in range(n)], take,
                   executor=executor, workers=workers, chunk_size=chunk_size,
                   progress=progress, cancel=cancel, run_chunk=_run_chunk)
    return SeaSweep(scenario, seeds, **flags, **cols, elapsed=time.perf_counter() - t0)
