"""Monte-Carlo sweeps over the ``uncertainty`` group: how often does the landing succeed
when the plant is not the model (docs/robustness.md)?

::

    from orbitland_viz import montecarlo, presets

    s = presets.get("paper-case1")
    spread = montecarlo.parse_spread("mass_error=0.1,inertia_error=0.2,measurement_delay=0.02")
    res = montecarlo.run(s, spread, n=1000, strategy="phase-locked", seed=0)
    res.landing_probability()        # (p̂, lower, upper): Wilson score interval, 95 %
    res.worst(5)                     # the worst runs, each with its scenario for replay
    res.sensitivity()                # Spearman rank correlation of each factor

**Sampling** (seeded, numpy's default generator): each field of the spread is drawn
independently and uniformly around the base scenario's value, ``base ± s`` for the
signed errors (``mass_error``, ``inertia_error``, ``thrust_gain_error``, ``wind_x``,
``wind_y``, ``wind_z``: the components of ``wind_mean``), ``[base, base + s]`` for the
magnitudes (``wind_gust_intensity``, ``drag_coefficient``, ``measurement_delay``; the
delay in whole control steps, every step count in the range equally likely). Each run has
its own gust seed (and noise seed, with noise on) from the same generator. On a sea deck
(``sea.enabled``) each run also draws its own ``sea.seed``, from a stream of its own
(``[seed, SEA_STREAM]``, so the other draws stay those of the same sweep without a sea):
the sweep then samples sea states as well, and the spread may be empty (``"none"``) to
sample only them. A spread whose range leaves a field's allowed range is refused, before
any computation, naming it. With ``estimation.enabled`` every run estimates the plate
from its own measurements, on the design family made once.

**Execution**: the design is made once (the controller does not know the errors, so every
run shares it) and the runs go to the executors of :mod:`orbitland_viz.basin`: a local
process pool by default, any :class:`concurrent.futures.Executor` (a Dask cluster's
``client.get_executor()``), with the same progress and cancel.

**Statistics**: the landing probability with the Wilson score interval (Wilson 1927;
two-sided, 95 % by default: its lower end is the "lower 95 % bound" of the targets, a
conservative one), the touchdown offset and relative-speed distributions (quantiles over
the runs that touched down), the worst runs (failures first, by how they failed, then the
landed ones by offset), and the **sensitivity**: Spearman's rank correlation of each
factor with the failure indicator (1: did not land) and with the offset over the runs
that landed; a factor with no effect scores near 0, one that decides the outcome near ±1.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import basin, npz
from .metrics import touchdown
from .scenario import Scenario, ScenarioError, Uncertainty, delay_steps
from .simulate import zeta_size
from .transverse import Orbit

#: spread name → (uncertainty field, component of a vector or None, signed)
FACTORS: dict[str, tuple[str, int | None, bool]] = {
    "mass_error": ("mass_error", None, True),
    "inertia_error": ("inertia_error", None, True),
    "thrust_gain_error": ("thrust_gain_error", None, True),
    "wind_x": ("wind_mean", 0, True),
    "wind_y": ("wind_mean", 1, True),
    "wind_z": ("wind_mean", 2, True),
    "wind_gust_intensity": ("wind_gust_intensity", None, False),
    "drag_coefficient": ("drag_coefficient", None, False),
    "measurement_delay": ("measurement_delay", None, False),
}
MAX_RUNS = 100_000
#: the stream of the sea seeds next to the sweep's seed (the other draws keep theirs)
SEA_STREAM = 29
#: How a run failed, worst first, for :meth:`MonteCarloResult.worst`. A run whose sea state
#: the Scenario refuses (basin.REFUSED: that sea would take the deck to the ground or up to
#: the vehicle's start during the task) is not a landing (it counts in the landing
#: probability, as in ``sea_sweep``), has nothing to replay and cannot be told apart by
#: the factors (the sea seed alone decides).
_SEVERITY = {basin.DIVERGED: 0, basin.NO_TOUCHDOWN: 1, basin.MISSED: 2, basin.LANDED: 3,
             basin.REFUSED: 4, basin.NOT_RUN: 5}
#: The outcomes, in the order they are reported.
_OUTCOMES = (basin.LANDED, basin.MISSED, basin.NO_TOUCHDOWN, basin.DIVERGED, basin.REFUSED,
             basin.NOT_RUN)


def parse_spread(text: str) -> dict[str, float]:
    """``"mass_error=0.1,inertia_error=0.2"`` → {name: half-width or width}; ScenarioError
    naming the item for anything else (unknown name, not a number, negative, repeated)."""
    if isinstance(text, str) and text.strip().lower() == "none":
        return {}       # no factor: a sea scenario's sweep over sea seeds alone
    if not isinstance(text, str) or not text.strip():
        raise ScenarioError("spread", text, "must be name=value pairs separated by commas, "
                            "e.g. mass_error=0.1 (or none, on a sea deck, for its sea "
                            "states alone); names: " + ", ".join(FACTORS))
    out: dict[str, float] = {}
    for item in text.split(","):
        name, eq, value = (part.strip() for part in item.partition("="))
        if not eq or not name:
            raise ScenarioError("spread", item.strip(), "must be name=value, e.g. "
                                "mass_error=0.1")
        if name not in FACTORS:
            raise ScenarioError(f"spread.{name}", value, "unknown factor; allowed: "
                                + ", ".join(FACTORS))
        if name in out:
            raise ScenarioError(f"spread.{name}", value, "is given twice")
        try:
            x = float(value)
        except ValueError:
            raise ScenarioError(f"spread.{name}", value, "must be a number ≥ 0") from None
        if not math.isfinite(x) or x < 0:
            raise ScenarioError(f"spread.{name}", value, "must be a finite number ≥ 0")
        out[name] = x
    return out


def _base_value(un: Uncertainty, name: str) -> float:
    field, comp, _ = FACTORS[name]
    v = getattr(un, field)
    return float(v[comp]) if comp is not None else float(v)


def _ranges(scenario: Scenario, spread: Mapping[str, float]) -> dict[str, tuple[float, float]]:
    """Each factor's sampling range, checked against the field's allowed range: both ends
    must make a valid scenario (ScenarioError names the spread and the field)."""
    if not isinstance(spread, Mapping) or not (spread or scenario.sea.enabled):
        raise ScenarioError("spread", spread, "must name at least one factor (or be empty "
                            "for a sea scenario, whose runs draw their own sea.seed): "
                            + ", ".join(FACTORS))
    out = {}
    for name, s in spread.items():
        if name not in FACTORS:
            raise ScenarioError(f"spread.{name}", s, "unknown factor; allowed: "
                                + ", ".join(FACTORS))
        if isinstance(s, bool) or not isinstance(s, int | float) or not math.isfinite(s) \
                or s < 0:
            raise ScenarioError(f"spread.{name}", s, "must be a finite number ≥ 0")
        base = _base_value(scenario.uncertainty, name)
        lo, hi = (base - s, base + s) if FACTORS[name][2] else (base, base + s)
        for end in (lo, hi):
            try:
                _with_factors(scenario, {name: end}, snap=True)
            except ScenarioError as exc:
                raise ScenarioError(f"spread.{name}", s, f"takes {FACTORS[name][0]} to "
                                    f"{end:g}, which is refused: {exc}") from None
        out[name] = (lo, hi)
    return out


def _with_factors(scenario: Scenario, values: Mapping[str, float], *, snap: bool = False,
                  gust_seed: int | None = None, noise_seed: int | None = None,
                  sea_seed: int | None = None) -> Scenario:
    """The scenario with the factors set (``snap``: a delay onto the nearest whole step)
    and the seeds given (the noise's with noise on, the sea's with a sea)."""
    un = scenario.uncertainty
    changes: dict[str, Any] = {}
    wind = list(un.wind_mean)
    for name, v in values.items():
        field, comp, _ = FACTORS[name]
        if comp is not None:
            wind[comp] = float(v)
            changes["wind_mean"] = tuple(wind)
        elif field == "measurement_delay" and snap:
            changes[field] = _whole_steps(float(v), scenario.sim.control_rate) \
                / scenario.sim.control_rate
        else:
            changes[field] = float(v)
    if gust_seed is not None:
        changes["gust_seed"] = int(gust_seed)
    out = scenario.replace(uncertainty=Uncertainty(**{**dataclasses.asdict(un), **changes}))
    if noise_seed is not None and out.noise.enabled:
        out = out.replace(noise=dataclasses.replace(out.noise, seed=int(noise_seed)))
    if sea_seed is not None and sea_seed >= 0 and out.sea.enabled:
        out = out.replace(sea=dataclasses.replace(out.sea, seed=int(sea_seed)))
    return out


def _whole_steps(delay: float, rate: float) -> int:
    """The whole control steps in ``delay`` (rounded down, to 10⁻⁹ of a step)."""
    return math.floor(delay * rate + 1e-9)


def draw(scenario: Scenario, spread: Mapping[str, float], n: int, seed: int = 0
         ) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """(factor names, (n, k) sampled values, (n, 2) gust and noise seeds), reproducible
    from ``seed``; the delay's values are whole control steps."""
    rng = np.random.default_rng(seed)
    ranges = _ranges(scenario, spread)
    names = tuple(ranges)
    values = np.empty((n, len(names)))
    rate = scenario.sim.control_rate
    for j, name in enumerate(names):
        lo, hi = ranges[name]
        if name == "measurement_delay":
            k_lo, k_hi = delay_steps(lo, rate), _whole_steps(hi, rate)
            values[:, j] = rng.integers(k_lo, k_hi + 1, size=n) / rate
        else:
            values[:, j] = lo + (hi - lo) * rng.random(n)
    seeds = rng.integers(0, 2**32, size=(n, 2), dtype=np.uint64).astype(np.int64)
    return names, values, seeds


def sea_seeds(scenario: Scenario, n: int, seed: int = 0) -> np.ndarray | None:
    """(n,) each run's ``sea.seed`` from the stream ``[seed, SEA_STREAM]``, or None without a
    sea."""
    if not scenario.sea.enabled:
        return None
    rng = np.random.default_rng([seed, SEA_STREAM])
    return rng.integers(0, 2**32, size=n, dtype=np.uint64).astype(np.int64)


@dataclass(frozen=True)
class _Spec:
    """One chunk's job (see basin._Spec): the base scenario, the shared gain table, and
    the factors each run sets."""

    scenario: dict
    orbit: tuple[float, float, float]
    gain_table: np.ndarray
    stop_at_touchdown: bool
    factors: tuple[str, ...]
    #: with ``estimation.enabled``: the design family, as basin ships it
    family: tuple | None = None


def _run_chunk(spec: _Spec, runs: list[tuple[tuple, tuple]]) -> list[tuple]:
    """Run [(index, (values..., gust seed, noise seed, sea seed)), ...] (a sea seed < 0:
    none); one row per run: (index, outcome, offset, relative speed, touchdown time, sim
    status, nonfinite)."""
    base = Scenario.from_dict(spec.scenario)
    dsg = basin._KernelDesign(Orbit(*spec.orbit), spec.gain_table)
    runner = basin._runner(base.n_steps, zeta_size(base))
    out = []
    k_f = len(spec.factors)
    for index, row in runs:
        try:
            s = _with_factors(base, dict(zip(spec.factors, row[:k_f], strict=True)),
                              gust_seed=row[k_f], noise_seed=row[k_f + 1],
                              sea_seed=row[k_f + 2])
        except ScenarioError:
            if row[k_f + 2] < 0:   # the factors' ranges were checked: only a sea refuses
                raise
            out.append((index, basin.REFUSED, math.nan, math.nan, math.nan, 0, False))
            continue
        status, k = runner.run(s, dsg, stop_at_touchdown=spec.stop_at_touchdown,
                               plate=basin._plate(spec, s))
        nonfinite = not (np.isfinite(runner.state[:k]).all()
                         and np.isfinite(runner.inputs[:k]).all())
        code, off, speed, t_td = basin.DIVERGED, math.nan, math.nan, math.nan
        if status == "ok":
            td = touchdown(s, runner.t[:k], runner.state[:k])
            code = basin.NO_TOUCHDOWN
            if td is not None:
                code = basin.LANDED if td.landed else basin.MISSED
                off, speed, t_td = math.hypot(td.offset_x, td.offset_y), td.rel_speed, td.time
        out.append((index, code, off, speed, t_td, basin.SIM_STATUS.index(status),
                    nonfinite))
    return out


@dataclass(frozen=True)
class MonteCarloResult:
    """Per run k: ``values[k]`` of ``factors``, the outcome and the touchdown figures."""

    scenario: Scenario           # the base scenario (strategy and duration applied)
    factors: tuple[str, ...]
    values: np.ndarray           # (n, k)
    seeds: np.ndarray            # (n, 2) gust seed, noise seed
    status: np.ndarray           # (n,) basin.LANDED … NOT_RUN, or REFUSED (its sea)
    offset: np.ndarray           # (n,) |offset| from the plate's centre at touchdown, m
    rel_speed: np.ndarray        # (n,) |relative velocity| at touchdown, m/s
    touchdown_time: np.ndarray   # (n,) s
    sim_status: np.ndarray       # (n,) the kernel's 0 ok 1 diverged 2 flipped 3 ground
    nonfinite: np.ndarray        # (n,) bool
    elapsed: float
    complete: bool
    seed: int = 0
    #: (n,) each run's sea.seed (None without a sea)
    sea_seeds: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.status.size)

    def counts(self) -> dict[str, int]:
        return {basin.STATUS_NAMES[c]: int(np.sum(self.status == c)) for c in _OUTCOMES}

    def landing_probability(self, confidence: float = 0.95) -> tuple[float, float, float]:
        """(p̂, lower, upper): the landed fraction of the runs that ran and its two-sided
        Wilson score interval."""
        ran = self.status != basin.NOT_RUN
        return (float(np.mean(self.status[ran] == basin.LANDED)) if ran.any() else math.nan,
                *wilson_interval(int(np.sum(self.status == basin.LANDED)), int(ran.sum()),
                                 confidence))

    def quantiles(self, qs: tuple[float, ...] = (0.05, 0.5, 0.95, 1.0)) -> dict[str, dict]:
        """Offset (m) and relative speed (m/s) quantiles over the runs that touched down."""
        out = {}
        for name, x in (("offset_m", self.offset), ("rel_speed_m_s", self.rel_speed)):
            x = x[np.isfinite(x)]
            out[name] = {f"q{round(100 * q)}": (float(np.quantile(x, q)) if x.size
                                                else math.nan) for q in qs}
        return out

    def worst(self, k: int = 5) -> list[dict]:
        """The k worst runs: failures first (diverged, no touchdown, off the plate), then
        the landed ones by offset, largest first; each with its factors and its scenario
        as JSON data. A run whose sea was refused has no scenario to replay: it is not
        listed."""
        sev = np.array([_SEVERITY[int(c)] for c in self.status])
        off = np.nan_to_num(self.offset, nan=np.inf)
        order = np.lexsort((-off, sev))
        out = []
        for i in order[:k]:
            if self.status[i] in (basin.REFUSED, basin.NOT_RUN):
                break
            out.append({"run": int(i), "outcome": basin.STATUS_NAMES[int(self.status[i])],
                        "sim_status": basin.SIM_STATUS[int(self.sim_status[i])],
                        "offset_m": float(self.offset[i]),
                        "rel_speed_m_s": float(self.rel_speed[i]),
                        "factors": {f: float(v) for f, v in zip(self.factors, self.values[i],
                                                                strict=True)},
                        "scenario": self.scenario_of(int(i)).to_dict()})
        return out

    def scenario_of(self, i: int) -> Scenario:
        """Run i's scenario, to replay it (``orbitland simulate --config``)."""
        return _with_factors(self.scenario, dict(zip(self.factors, self.values[i],
                                                     strict=True)),
                             gust_seed=int(self.seeds[i, 0]), noise_seed=int(self.seeds[i, 1]),
                             sea_seed=None if self.sea_seeds is None
                             else int(self.sea_seeds[i]))

    def sensitivity(self) -> dict[str, dict[str, float]]:
        """Spearman's rank correlation of each factor with the failure indicator (1: did
        not land) and with the offset of the runs that landed (NaN where undefined: a
        constant factor or outcome). A refused sea is left out: the factors do not decide
        it."""
        ran = (self.status != basin.NOT_RUN) & (self.status != basin.REFUSED)
        fail = (self.status[ran] != basin.LANDED).astype(float)
        landed = self.status == basin.LANDED
        return {f: {"failure": spearman(self.values[ran, j], fail),
                    "offset": spearman(self.values[landed, j], self.offset[landed])}
                for j, f in enumerate(self.factors)}

    def most_sensitive(self) -> str | None:
        """The factor with the largest |rank correlation| with failure, or with the offset
        when nothing failed."""
        sens = self.sensitivity()
        for key in ("failure", "offset"):
            scores = {f: abs(v[key]) for f, v in sens.items() if math.isfinite(v[key])}
            if scores:
                return max(scores, key=scores.get)
        return None

    def summary(self) -> dict:
        p, lo, hi = self.landing_probability()
        return {"runs": self.n, **self.counts(), "landing_probability": p,
                "ci95_wilson": [lo, hi], "complete": self.complete,
                "strategy": self.scenario.control.landing, "seed": self.seed,
                "elapsed_s": self.elapsed, **self.quantiles(),
                "sensitivity_spearman": self.sensitivity(),
                "most_sensitive": self.most_sensitive()}

    def summary_line(self) -> str:
        p, lo, hi = self.landing_probability()
        c = self.counts()
        q = self.quantiles()
        med = q["offset_m"]["q50"]
        med_s = "n/a" if math.isnan(med) else f"{1e3 * med:.1f} mm"
        return (f"{self.scenario.control.landing}: {self.n} runs, landed {c['landed']} "
                f"(p = {100 * p:.1f}%, 95% Wilson [{100 * lo:.1f}%, {100 * hi:.1f}%]), "
                f"missed {c['missed']}, no touchdown {c['no touchdown']}, diverged "
                f"{c['diverged']}"
                + (f", refused {c['refused']} (their sea state)" if c["refused"] else "")
                + ("" if self.complete else f", not run {c['not run']} (cancelled)")
                + f"; median offset {med_s}; most sensitive: {self.most_sensitive()}; "
                f"{self.elapsed:.1f} s")

    # --- files -------------------------------------------------------------------------

    def save_npz(self, path: str | Path) -> None:
        """The per-run arrays, the factors, the base scenario as JSON (no pickle)."""
        import json

        arrays = {"factors": np.array(self.factors), "values": self.values,
                  "seeds": self.seeds, "status": self.status, "offset": self.offset,
                  "rel_speed": self.rel_speed, "touchdown_time": self.touchdown_time,
                  "sim_status": self.sim_status, "nonfinite": self.nonfinite,
                  "elapsed": np.array(self.elapsed), "complete": np.array(self.complete),
                  "seed": np.array(self.seed),
                  "scenario_json": np.array(self.scenario.to_json(indent=None)),
                  "worst_json": np.array(json.dumps(self.worst(5)))}
        if self.sea_seeds is not None:
            arrays["sea_seeds"] = self.sea_seeds
        npz.save(path, arrays)

    @classmethod
    def load_npz(cls, path: str | Path) -> MonteCarloResult:
        with np.load(path, allow_pickle=False) as z:
            return cls(Scenario.from_json(str(z["scenario_json"])),
                       tuple(str(f) for f in z["factors"]), z["values"], z["seeds"],
                       z["status"], z["offset"], z["rel_speed"], z["touchdown_time"],
                       z["sim_status"], z["nonfinite"], float(z["elapsed"]),
                       bool(z["complete"]), int(z["seed"]),
                       z["sea_seeds"] if "sea_seeds" in z.files else None)

    def save_png(self, path: str | Path) -> None:
        """Histograms of the offset and the relative speed, the outcome counts and the
        sensitivity (needs matplotlib, the ``figures`` extra)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11, 3.6), dpi=110)
        FigureCanvasAgg(fig)
        axs = fig.subplots(1, 3)
        p, lo, hi = self.landing_probability()
        for ax, x, label in ((axs[0], 1e3 * self.offset, "touchdown offset [mm]"),
                             (axs[1], self.rel_speed, "relative speed at touchdown [m/s]")):
            x = x[np.isfinite(x)]
            if x.size:
                ax.hist(x, bins=30, color="#3a7")
            ax.axvline(1e3 * self.scenario.task.plate_size / 2, color="k", ls="--",
                       lw=0.8) if "offset" in label else None
            ax.set_xlabel(label)
            ax.set_ylabel("runs")
        sens = self.sensitivity()
        names = list(sens)
        axs[2].barh(names, [sens[f]["failure"] if math.isfinite(sens[f]["failure"]) else 0.0
                            for f in names], color="#c53", label="failure")
        axs[2].barh(names, [sens[f]["offset"] if math.isfinite(sens[f]["offset"]) else 0.0
                            for f in names], color="#37a", alpha=0.5, label="offset")
        axs[2].set_xlim(-1, 1)
        axs[2].set_xlabel("Spearman rank correlation")
        axs[2].legend(fontsize=7)
        fig.suptitle(f"{self.scenario.control.landing}: {self.n} runs, landing probability "
                     f"{100 * p:.1f}% (95% Wilson [{100 * lo:.1f}, {100 * hi:.1f}])",
                     fontsize=10)
        fig.tight_layout()
        with open(path, "wb") as f:
            fig.savefig(f, format="png")


def wilson_interval(successes: int, n: int, confidence: float = 0.95
                    ) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion, two-sided at ``confidence``:
    (p̂ + z²/2n ± z √(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n). (NaN, NaN) for n = 0."""
    from scipy.stats import norm

    if n <= 0:
        return math.nan, math.nan
    z = float(norm.ppf(0.5 + confidence / 2))
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation (average ranks for ties); NaN if either is constant or
    there are fewer than 3 pairs."""
    from scipy.stats import rankdata

    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan
    rx, ry = rankdata(x), rankdata(y)
    return float(np.corrcoef(rx, ry)[0, 1])


def validate(scenario: Scenario, spread: Mapping[str, float], n: Any, seed: Any, *,
             strategy: str | None = None, duration: float | None = None,
             workers: int | None = None) -> Scenario:
    """Check every argument of :func:`run` (ScenarioError naming it) without computing;
    returns the scenario the runs start from (strategy and duration applied)."""
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_RUNS:
        raise ScenarioError("n", n, f"must be a whole number of runs in [1, {MAX_RUNS}]")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ScenarioError("seed", seed, "must be a whole number ≥ 0")
    scenario = basin._prepare(scenario, strategy, duration, workers)
    _ranges(scenario, spread)
    return scenario


def run(scenario: Scenario, spread: Mapping[str, float] | str, n: int = 1000, *,
        strategy: str | None = None, duration: float | None = None, seed: int = 0,
        executor: cf.Executor | None = None, workers: int | None = None,
        chunk_size: int | None = None, progress: basin.Progress | None = None,
        cancel: Any = None, stop_at_touchdown: bool = True, design_result=None
        ) -> MonteCarloResult:
    """``n`` runs of ``scenario`` with the factors of ``spread`` sampled (module docstring).

    ``stop_at_touchdown`` (default on, as a sweep has its answer at touchdown) ends each
    run there: the loop judges the touchdown where :mod:`orbitland_viz.metrics` does, on
    the deck's surface under the vehicle, tilted or not. Every argument is validated before
    any computation (ScenarioError)."""
    from .pipeline import design_for

    t0 = time.perf_counter()
    if isinstance(spread, str):
        spread = parse_spread(spread)
    scenario = validate(scenario, spread, n, seed, strategy=strategy, duration=duration,
                        workers=workers)
    names, values, seeds = draw(scenario, spread, int(n), int(seed))
    seas = sea_seeds(scenario, int(n), int(seed))
    dsg = design_for(scenario, design_result)
    orb = dsg.orbit
    stop = bool(stop_at_touchdown)
    spec = _Spec(scenario.to_dict(), (orb.amplitude, orb.period, orb.phase),
                 np.ascontiguousarray(dsg.gain_table), stop, names, basin._family(scenario))
    jobs = [(k, (*map(float, values[k]), int(seeds[k, 0]), int(seeds[k, 1]),
                 -1 if seas is None else int(seas[k])))
            for k in range(int(n))]
    res = {"status": np.full(n, basin.NOT_RUN, dtype=np.int8),
           "offset": np.full(n, np.nan), "rel_speed": np.full(n, np.nan),
           "touchdown_time": np.full(n, np.nan),
           "sim_status": np.full(n, -1, dtype=np.int8), "nonfinite": np.zeros(n, bool)}

    def take(rows: list[tuple]) -> None:
        for k, code, off, speed, t_td, sim, nonfinite in rows:
            res["status"][k], res["offset"][k], res["rel_speed"][k] = code, off, speed
            res["touchdown_time"][k], res["sim_status"][k] = t_td, sim
            res["nonfinite"][k] = nonfinite

    complete = basin._execute(spec, jobs, take, executor=executor, workers=workers,
                              chunk_size=chunk_size, progress=progress, cancel=cancel,
                              run_chunk=_run_chunk)
    return MonteCarloResult(scenario, names, values, seeds, elapsed=time.perf_counter() - t0,
                            complete=complete, seed=int(seed), sea_seeds=seas, **res)
