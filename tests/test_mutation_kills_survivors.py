"""The survivors of issue 33's mutation passes that were left "not killed"
(docs/mutation_testing.md, "Fifth pass"): each test shows, on the smallest scenario that
has it, a behaviour the earlier fast tests never reached. A runaway of the readable
reference loop, a sweep whose starts miss the plate and move sideways, the pool loop's
cancel and its poll, a Monte-Carlo spread given as text, a sea sweep's seeds, an
estimating sweep's design family, the design family's ranges, nodes and tilt cap, and the
replay's default theme.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import re
import threading
import time

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import basin, estimation, montecarlo, plate_motion, replay
from orbitland_viz.loop.exits import RUNAWAY
from orbitland_viz.scenario import (
    MAX_TILT_DEG,
    Control,
    Estimation,
    Platform,
    Scenario,
    Task,
    nu_from_period,
)
from orbitland_viz.sea_state import Sea
from orbitland_viz.simulate import FLIP_LIMIT_DEG, simulate, simulate_reference


def _low(base: Scenario, altitude: float, duration: float, ramp_end: float) -> Scenario:
    """``base`` started at rest-height ``altitude``, z* ramped to the landing altitude by
    ``ramp_end``: a run that touches down within ``duration``."""
    return base.replace(
        task=dataclasses.replace(base.task, duration=duration, start_altitude=altitude,
                                 ramp_start=0.0, ramp_end=ramp_end),
        initial_state=dataclasses.replace(base.initial_state, z=-altitude))


# -- simulate.simulate_reference: a finite runaway is "diverged" --------------------------

def test_a_finite_runaway_of_the_reference_loop_is_named_diverged(case1):
    """The yaw row of R made unstable (ψ̈ = v_ψ ∋ +k·(ψ − ψ*), k = 10⁵ s⁻²): ψ̇ passes the
    runaway bound 10⁴ while roll and pitch stay under 1°, so the state is finite, not
    flipped, and beyond the bound: the reference loop must name it "diverged", as the
    compiled loop does (yaw does not enter the flip check)."""
    s = case1.replace(task=dataclasses.replace(case1.task, duration=0.3),
                      initial_state=dataclasses.replace(case1.initial_state,
                                                        psi=case1.initial_state.psi + 0.1))
    d = ov.design(s)
    k, row, col = 1e5, 8, 4                 # v_ψ = −γ_ψ⁻¹ (R[8, :] ζ): ζ[4] is σ_ψ
    shift = np.zeros((9, 9))
    shift[row, col] = -k * s.gains.gamma[3]
    table = d.gain_table.copy()             # rows 0, 5, 6, 7, 8 of R, then their Ṙ
    table[:, [0, 5, 6, 7, 8].index(row) * 9 + col] += shift[row, col]
    unstable = dataclasses.replace(d, riccati=lambda t: d.riccati(t) + shift,
                                   gain_table=table)
    ref = simulate_reference(s, unstable)
    assert ref.status == "diverged"
    assert ref.reason == (f"the state diverged (non-finite or beyond 10000) at "
                          f"t = {ref.t[-1]:.2f} s")
    assert RUNAWAY == 1e4
    last = np.abs(ref.state[-1])
    assert np.all(np.isfinite(ref.state)) and last.max() > 1e4
    assert np.abs(ref.state[:-1]).max() <= 1e4          # it ended at the first sample past
    assert np.degrees(np.abs(ref.state[:, 3:5]).max()) < min(1.0, FLIP_LIMIT_DEG)
    assert ref.t[-1] < s.task.duration
    fast = simulate(s, unstable)
    assert (fast.status, fast.reason, fast.t.shape) == (ref.status, ref.reason, ref.t.shape)


# -- basin._run_chunk: a miss is a miss, the offset is 2-D --------------------------------

def test_a_sample_whose_starts_move_sideways_and_miss_is_each_starts_run(case1):
    """Two starts 5 mm above the landing altitude, 10 cm and 30 cm to the side (y): both
    touch down at once, the first on the 0.5 m plate, the second 5 cm past its edge. Each
    cell is ``ov.run`` of its start: the outcome (landed, missed) and the 2-D offset
    √(Δx² + Δy²) with its two components."""
    s = _low(case1, 0.755, 0.6, 0.5)
    starts = [[0.3, 0.1], [0.3, -0.3]]
    smp = basin.sample(s, starts, "x,y", workers=1)
    want = []
    for i, (x, y) in enumerate(starts):
        r = ov.run(s.replace(initial_state=dataclasses.replace(s.initial_state, x=x, y=y)))
        td = r.metrics.touchdown
        assert r.ok and td is not None
        want.append(td.landed)
        assert smp.status[i] == (basin.LANDED if td.landed else basin.MISSED)
        assert (smp.offset_x[i], smp.offset_y[i]) == (td.offset_x, td.offset_y)
        assert smp.offset[i] == pytest.approx(math.hypot(td.offset_x, td.offset_y),
                                              rel=1e-15)
        assert abs(td.offset_y) >= 0.1
    assert want == [True, False]            # one of each: a miss counted landed shows
    assert smp.status.tolist() == [basin.LANDED, basin.MISSED]


# -- basin._execute: the pool loop's cancel and its poll ---------------------------------

def _blocking_chunk(gate: threading.Event, finished: list):
    """A chunk runner that waits for ``gate`` (at most 5 s), then returns its rows."""
    def run_chunk(spec, chunk):
        gate.wait(5.0)
        finished.append(chunk[0][0])
        return list(chunk)
    return run_chunk


def test_a_pool_sweep_cancelled_while_every_chunk_runs_stops_within_its_poll():
    """Every chunk blocks; the cancel comes 0.1 s in, while the loop waits on the pool.
    The loop sees it at its next poll (CANCEL_POLL, 0.2 s): it returns False (not
    complete) before any chunk has finished, takes nothing and leaves the queued chunks
    cancelled. Without the poll's timeout the wait would last until a chunk finished."""
    gate, finished, taken = threading.Event(), [], []
    cancel = threading.Event()
    starts = [((i,), (float(i),)) for i in range(4)]
    timer = threading.Timer(0.1, cancel.set)
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        timer.start()
        try:
            t0 = time.perf_counter()
            done = basin._execute(None, starts, taken.extend, executor=pool, workers=None,
                                  chunk_size=1, progress=None, cancel=cancel,
                                  run_chunk=_blocking_chunk(gate, finished))
            wall = time.perf_counter() - t0
            assert finished == [] and taken == []
        finally:
            gate.set()
            timer.cancel()
    assert done is False
    assert basin.CANCEL_POLL == 0.2 and wall < 4.0
    assert len(finished) == 2               # the two running chunks ended, the queued not


def test_a_pool_sweep_counts_each_chunk_as_it_finishes_and_stops_at_a_cancel():
    """Chunk 0 returns at once, chunk 1 waits (5 s at most) until chunk 0's rows were
    counted (told by progress), and the cancel is set once 2 of 4 are done: the loop must
    count each chunk when it finishes (not when the poll times out or all have ended),
    stop there with False, and never take the queued chunks 2 and 3."""
    told, taken = [], []
    cancel = threading.Event()
    counted = threading.Event()
    saw = {}

    def run_chunk(spec, chunk):
        i = chunk[0][0]
        if i == 1:
            saw[1] = counted.wait(5.0)
        elif i >= 2:
            cancel.wait(5.0)
        return list(chunk)

    def progress(done, total):
        told.append((done, total))
        if done == 1:
            counted.set()
        if done >= 2:
            cancel.set()

    starts = [(i, (float(i),)) for i in range(4)]
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        old, basin.CANCEL_POLL = basin.CANCEL_POLL, 10.0   # a long poll: only a finished
        try:                                                # chunk may wake the loop
            done = basin._execute(None, starts, taken.extend, executor=pool, workers=None,
                                  chunk_size=1, progress=progress, cancel=cancel,
                                  run_chunk=run_chunk)
        finally:
            basin.CANCEL_POLL = old
    assert saw == {1: True}                 # chunk 0 was counted while chunk 1 still ran
    assert done is False
    assert told[:3] == [(0, 4), (1, 4), (2, 4)]
    assert sorted(taken)[:2] == [(0, (0.0,)), (1, (1.0,))]


# -- montecarlo.run: a spread as text, a sea's seeds, an estimating family ---------------

def test_a_spread_given_as_text_is_the_spread_it_names(case1):
    s = case1.replace(task=dataclasses.replace(case1.task, duration=0.1))
    text = montecarlo.run(s, "thrust_gain_error=0.2, mass_error=0.1", 2, seed=9, workers=1)
    mapping = montecarlo.run(s, {"thrust_gain_error": 0.2, "mass_error": 0.1}, 2, seed=9,
                             workers=1)
    assert text.factors == ("thrust_gain_error", "mass_error")
    np.testing.assert_array_equal(text.values, mapping.values)
    assert np.all(np.abs(text.values[:, 0]) <= 0.2) and np.all(np.abs(text.values[:, 1]) <= 0.1)
    assert np.unique(text.values[:, 0]).size == 2
    none = montecarlo.run(s.replace(sea=Sea(enabled=True, significant_height=0.05,
                                            n_components=16)), "none", 1, workers=1)
    assert none.factors == () and none.values.shape == (1, 0)


def test_a_sweep_runs_the_strategy_duration_and_seed_asked_and_seed_0_by_default(case1):
    """``strategy`` and ``duration`` override the scenario's, ``seed`` draws the factors
    (``draw``'s stream, recorded on the result), 0 when not given."""
    locked = case1.with_values("control.landing", "phase-locked")
    spread = {"thrust_gain_error": 0.2}
    res = montecarlo.run(locked, spread, 2, strategy="paper", duration=0.05, seed=11,
                         workers=1)
    assert res.scenario.control.landing == "paper" and res.scenario.task.duration == 0.05
    assert res.seed == 11
    names, values, seeds = montecarlo.draw(res.scenario, spread, 2, 11)
    assert res.factors == names
    np.testing.assert_array_equal(res.values, values)
    np.testing.assert_array_equal(res.seeds, seeds)
    default = montecarlo.run(locked.with_values("task.duration", 0.05), spread, 2, workers=1)
    assert default.seed == 0 and default.scenario.control.landing == "phase-locked"
    np.testing.assert_array_equal(default.values,
                                  montecarlo.draw(default.scenario, spread, 2, 0)[1])
    assert not np.array_equal(default.values, res.values)


def test_by_default_a_sweep_is_1000_runs_from_seed_0_each_judged_at_its_touchdown(case1):
    """The defaults (``n = 1000``, ``seed = 0``, ``stop_at_touchdown = True``). Started
    5 mm over the landing altitude, z* there after 1 ms, and rolling at 30 rad/s from 70°:
    each run touches down at t = 0 and flips 80° a few steps later. Judged at its
    touchdown (the default) it landed; run on (``stop_at_touchdown=False``) it is a
    divergence with the flip ``ov.run`` reports."""
    s = case1.replace(
        task=dataclasses.replace(case1.task, duration=0.3, start_altitude=0.755,
                                 ramp_start=0.0, ramp_end=0.001),
        initial_state=dataclasses.replace(case1.initial_state, z=-0.755,
                                          phi=math.radians(70.0), phidot=30.0))
    spread = {"mass_error": 0.01}
    judged = montecarlo.run(s, spread, 2, seed=1, workers=1)
    assert np.all(judged.status == basin.LANDED) and np.all(judged.touchdown_time == 0.0)
    assert np.all(judged.sim_status == basin.SIM_STATUS.index("ok"))
    run_on = montecarlo.run(s, spread, 2, seed=1, workers=1, stop_at_touchdown=False)
    flip = ov.run(run_on.scenario_of(0))
    assert flip.status == "flipped" and flip.metrics.touchdown.time == 0.0
    assert np.all(run_on.status == basin.DIVERGED)
    assert np.all(run_on.sim_status == basin.SIM_STATUS.index("flipped"))
    many = montecarlo.run(case1.with_values("task.duration", 0.002), spread, workers=1)
    assert many.n == 1000 and many.complete and many.seed == 0
    np.testing.assert_array_equal(many.values,
                                  montecarlo.draw(many.scenario, spread, 1000, 0)[1])
    # the codes as compact as basin's maps (int8, −1 for not run) and the flag a bool, as
    # MonteCarloResult documents it and its npz files carry them
    assert many.status.dtype == np.int8 and many.sim_status.dtype == np.int8
    assert many.nonfinite.dtype == bool


def test_a_design_given_is_flown_without_designing_again(case1):
    """``design_result`` re-uses a design of this scenario: with the design cache cleared,
    a Monte-Carlo sweep, a basin map and a sample given the design solve no design
    (``pipeline.solve_count``)."""
    from orbitland_viz import pipeline

    s = case1.with_values("task.duration", 0.05)
    d = ov.design(s)
    for sweep in (lambda: montecarlo.run(s, {"mass_error": 0.1}, 2, workers=1,
                                         design_result=d),
                  lambda: basin.sweep(s, grid=2, workers=1, design_result=d),
                  lambda: basin.sample(s, [[0.3]], "x", workers=1, design_result=d)):
        pipeline.clear_cache()
        before = pipeline.solve_count
        assert sweep().complete and pipeline.solve_count == before


def test_a_run_whose_inputs_turn_non_finite_is_flagged_in_a_sweep_and_a_map(case1):
    """A design whose gain table is NaN (the design's key and poles are the scenario's, so
    it is accepted as its ``design_result``): every run's first input is NaN and the loop
    stops it there, diverged. Monte-Carlo and the basin flag each such run ``nonfinite``
    (its state is still finite: the flag must read the inputs too); a finite run is not."""
    s = case1.with_values("task.duration", 0.05)
    d = ov.design(s)
    nan = dataclasses.replace(d, gain_table=np.full_like(d.gain_table, np.nan))
    ref = ov.run(s, design_result=nan)
    assert ref.status == "diverged" and np.isfinite(ref.state).all()
    assert not np.isfinite(ref.inputs).all()
    res = montecarlo.run(s, {"mass_error": 0.1}, 2, workers=1, design_result=nan)
    assert np.all(res.status == basin.DIVERGED) and res.nonfinite.tolist() == [True, True]
    ok = montecarlo.run(s, {"mass_error": 0.1}, 2, workers=1, design_result=d)
    assert ok.nonfinite.tolist() == [False, False]
    smp = basin.sample(s, [[0.3], [0.4]], "x", workers=1, design_result=nan)
    assert np.all(smp.status == basin.DIVERGED) and smp.nonfinite.tolist() == [True, True]
    assert not basin.sample(s, [[0.3]], "x", workers=1, design_result=d).nonfinite.any()


def _no_pool():
    raise AssertionError("a process pool was started")


def test_a_sweep_with_one_worker_runs_in_this_process(case1, monkeypatch):
    """``workers=1`` is the serial sweep, in the calling process: no process pool starts
    (as ``basin.sample``'s own test holds for the maps)."""
    monkeypatch.setattr(basin, "_mp_context", _no_pool)
    res = montecarlo.run(case1.with_values("task.duration", 0.05), {"mass_error": 0.1}, 3,
                         workers=1, chunk_size=1)
    assert res.complete and np.all(res.status != basin.NOT_RUN)


@pytest.fixture
def sea_sweep(case1):
    """A small sea (Hs 5 cm, 16 components) under case 1's plate, started 0.8 m up and
    brought down in 0.3 s: three 0.6 s runs that touch down on a deck each run's sea seed
    moves its own way. No factor: the sea seeds are the sweep. Made per test (0.1 s):
    mutmut credits a fixture's calls to the test that made it only."""
    sea = case1.replace(sea=Sea(enabled=True, significant_height=0.05, n_components=16))
    s = _low(sea, 0.8, 0.6, 0.3)
    return s, montecarlo.run(s, {}, 3, seed=7, workers=1)


def test_a_sea_sweep_draws_its_sea_seeds_from_the_seeds_stream(sea_sweep):
    """``sea_seeds``: (n,) from the stream [seed, SEA_STREAM] (its docstring), recorded on
    the result, distinct, and another seed draws others."""
    s, res = sea_sweep
    want = np.random.default_rng([7, montecarlo.SEA_STREAM]).integers(
        0, 2**32, size=3, dtype=np.uint64).astype(np.int64)
    assert res.sea_seeds is not None and res.sea_seeds.shape == (3,)
    np.testing.assert_array_equal(res.sea_seeds, want)
    assert np.unique(res.sea_seeds).size == 3
    other = montecarlo.run(s.with_values("task.duration", 0.01), {}, 3, seed=8, workers=1)
    assert not np.intersect1d(other.sea_seeds, res.sea_seeds).size


def test_each_sea_runs_touchdown_is_the_replay_of_its_sea_seed(sea_sweep):
    s, res = sea_sweep
    assert res.complete and np.all(res.status == basin.LANDED)
    offsets = []
    for k in range(3):
        replayed = res.scenario_of(k)
        assert replayed.sea.seed == int(res.sea_seeds[k]) != s.sea.seed
        r = ov.run(replayed)
        td = r.metrics.touchdown
        assert res.offset[k] == pytest.approx(math.hypot(td.offset_x, td.offset_y), abs=1e-12)
        assert res.rel_speed[k] == pytest.approx(td.rel_speed, abs=1e-12)
        assert res.touchdown_time[k] == pytest.approx(td.time, abs=1e-12)
        offsets.append(res.offset[k])
    # the sea seed matters: the base scenario's own seed lands elsewhere
    base = ov.run(s).metrics.touchdown
    assert min(abs(o - math.hypot(base.offset_x, base.offset_y)) for o in offsets) > 1e-4
    assert len(set(np.round(offsets, 6))) == 3


def test_an_estimating_sweep_flies_each_run_on_the_design_family(case1):
    """Two 0.6 s runs with the plate estimated (first guess 20 % short), brought down from
    0.8 m in 0.3 s:
    each touches down where ``ov.run`` of its scenario (which flies the family) does."""
    est = case1.replace(estimation=Estimation(enabled=True, initial_period_error=-0.2,
                                              initial_phase_error=0.5))
    s = _low(est, 0.8, 0.6, 0.3)
    res = montecarlo.run(s, {"thrust_gain_error": 0.2}, 2, seed=3, workers=1)
    assert res.complete
    for k in range(2):
        r = ov.run(res.scenario_of(k))
        td = r.metrics.touchdown
        assert r.family is not None and td is not None
        assert res.status[k] == (basin.LANDED if td.landed else basin.MISSED)
        assert res.offset[k] == pytest.approx(math.hypot(td.offset_x, td.offset_y), abs=1e-12)
        assert res.rel_speed[k] == pytest.approx(td.rel_speed, abs=1e-12)
    # the estimate matters here: the paper's exact plate gives another touchdown
    exact = ov.run(res.scenario_of(0).replace(estimation=Estimation(enabled=False)))
    td = exact.metrics.touchdown
    assert abs(res.rel_speed[0] - td.rel_speed) > 1e-6


# -- estimation: the family's ranges, nodes and tilt cap ---------------------------------

#: T drifts up and A down over the 60 s task; the first guess is 10 % short in T and 20 %
#: large in A, so each end of each range comes from a different source.
CROSSED = Scenario(platform=Platform(period=5.0, amplitude=0.5, period_rate=0.01,
                                     amplitude_rate=-0.002),
                   estimation=Estimation(enabled=True, initial_period_error=-0.1,
                                         initial_amplitude_error=0.2),
                   task=Task(duration=60.0))
#: The other way round: T drifts down, A up, the first guess long in T and short in A.
OPPOSED = Scenario(platform=Platform(period=5.0, amplitude=0.4, period_rate=-0.005,
                                     amplitude_rate=0.002),
                   estimation=Estimation(enabled=True, initial_period_error=0.15,
                                         initial_amplitude_error=-0.1),
                   task=Task(duration=60.0))
#: No drift and a first guess close by: the A range is narrow, and its bottom is set by
#: the rule "at least a factor 2 below the top".
STEADY = Scenario(platform=Platform(period=5.0, amplitude=0.5),
                  estimation=Estimation(enabled=True, initial_period_error=0.05,
                                        initial_amplitude_error=0.05))


def _spans(s: Scenario) -> tuple[list[float], list[float]]:
    """Every period and amplitude the family must cover: the plate over the task (the
    linear drift T0 + Ṫt, A0 + Ȧt, sampled densely) and the first guess T(1 + e_T),
    A(1 + e_A)."""
    p, e = s.platform, s.estimation
    t = np.linspace(0.0, s.task.duration, 601)
    return ([*(p.period + p.period_rate * t), p.period * (1 + e.initial_period_error)],
            [*(p.amplitude + p.amplitude_rate * t),
             p.amplitude * (1 + e.initial_amplitude_error)])


@pytest.mark.parametrize("s", [CROSSED, OPPOSED, STEADY], ids=["crossed", "opposed", "steady"])
def test_the_family_covers_the_drift_and_the_first_guess_widened_by_its_margins(s):
    """docs/estimation.md: the grid covers the first guess and the plate's whole drift
    over the task, widened by 5 % in T and 20 % in A (the room the estimate needs to err
    at the range's edge without being clamped)."""
    periods, amps = _spans(s)
    (t_lo, t_hi), (a_lo, a_hi) = estimation.family_ranges(s)
    assert t_lo == pytest.approx(min(periods) * 0.95, rel=1e-12)
    assert t_hi == pytest.approx(max(periods) * 1.05, rel=1e-12)
    assert a_lo == pytest.approx(min(amps) * 0.80, rel=1e-12)
    assert a_hi == pytest.approx(max(amps) * 1.20, rel=1e-12)
    grid_t, grid_a = estimation.family_grid(s)
    assert grid_t[0] == pytest.approx(t_lo, rel=1e-12)
    assert grid_t[-1] == pytest.approx(t_hi, rel=1e-12)
    assert grid_a[-1] == pytest.approx(a_hi, rel=1e-12)      # far below the tilt cap here
    # ... and, at the bottom, at least a factor 2 below the top
    assert grid_a[0] <= min(a_lo, grid_a[-1] / 2) * (1 + 1e-12)
    assert grid_a[0] == pytest.approx(min(a_lo, grid_a[-1] / 2), rel=1e-12)


@pytest.mark.parametrize("s", [CROSSED, OPPOSED, STEADY], ids=["crossed", "opposed", "steady"])
def test_the_familys_nodes_are_the_fewest_geometric_ones_within_its_steps(s):
    """Nodes 10 % apart in T and 25 % in A (docs/estimation.md): a geometric grid whose
    neighbours are at most 1 + step apart, with the fewest nodes that allow it (one node
    fewer would need a larger step)."""
    for nodes, step in zip(estimation.family_grid(s), (estimation.FAMILY_PERIOD_STEP,
                                                       estimation.FAMILY_AMPLITUDE_STEP),
                           strict=True):
        ratios = nodes[1:] / nodes[:-1]
        np.testing.assert_allclose(ratios, ratios[0], rtol=1e-12)
        assert ratios[0] <= 1 + step + 1e-12
        fewer = (nodes[-1] / nodes[0]) ** (1 / (nodes.size - 2))
        assert fewer > 1 + step


def test_the_node_count_at_an_exact_power_of_the_step_and_at_one_point():
    """A span of exactly (1 + step)³ needs 4 nodes (neighbours "at most" 1 + step apart),
    not 5; a span of nothing still gives the 2 nodes a bilinear read needs."""
    lo = 0.7
    span = lo * (1 + 0.25) ** 3
    nodes = estimation._geometric(lo, span, 0.25)
    np.testing.assert_allclose(nodes, lo * 1.25 ** np.arange(4), rtol=1e-12)
    np.testing.assert_array_equal(estimation._geometric(2.0, 2.0, 0.1), [2.0, 2.0])
    three = estimation._geometric(1.0, 1.21 * (1 - 1e-7), 0.1)
    assert three.size == 3


def _tilt_deg(s: Scenario, period: float, amplitude: float) -> float:
    """The plate's largest tilt at (T, A) (ν A for a sine, max|λ̈*|/g with harmonics),
    with phase-locked's ε_max on top: what (34) and the family's designs must stay under."""
    p = s.platform
    slope = (nu_from_period(period) * amplitude if not p.harmonics else
             plate_motion.max_tilt_slope(amplitude, period, p.phase,
                                         estimation.scaled_harmonics(p, amplitude)))
    eps = s.control.lock_max_modulation if s.control.landing == "phase-locked" else 0.0
    return math.degrees(math.atan(slope * (1 + eps)))


CAPPED = {
    "sine": Scenario(platform=Platform(period=5.0, amplitude=2.0),
                     estimation=Estimation(enabled=True, initial_period_error=-0.1,
                                           initial_amplitude_error=0.3)),
    "phase-locked": Scenario(platform=Platform(period=5.0, amplitude=1.8),
                             control=Control(landing="phase-locked", lock_max_modulation=0.2),
                             estimation=Estimation(enabled=True, initial_period_error=-0.1,
                                                   initial_amplitude_error=0.3)),
    "harmonics": Scenario(platform=Platform(period=5.0, amplitude=1.5,
                                            harmonics=((2, 0.1, 0.3),)),
                          estimation=Estimation(enabled=True, initial_period_error=-0.1,
                                                initial_amplitude_error=0.3)),
}


@pytest.mark.parametrize("name", list(CAPPED))
def test_the_tilt_cap_keeps_every_node_below_the_tilt_limit_and_binds_near_it(name):
    """A plate near the 30° cap with a first guess 30 % too large and 10 % too short:
    the widened range would put the top nodes over the tilt limit at the shortest period.
    Every node (T, A) stays below MAX_TILT_DEG there (with ε_max for phase-locked, the
    harmonics' own largest acceleration), and the top A node is where the cap binds, within
    0.2° of the limit: the family is cut at the cap, not short of it."""
    s = CAPPED[name]
    (_, _), (_, a_hi) = estimation.family_ranges(s)
    periods, amps = estimation.family_grid(s)
    assert _tilt_deg(s, periods[0], a_hi) > MAX_TILT_DEG       # the cap has work to do
    tilts = [_tilt_deg(s, T, A) for T in periods for A in amps]
    assert max(tilts) < MAX_TILT_DEG
    assert _tilt_deg(s, periods[0], amps[-1]) > MAX_TILT_DEG - 0.2
    assert np.all(np.diff(amps) > 0) and amps[0] <= amps[-1] / 2 * (1 + 1e-12)


def test_a_first_guess_far_too_short_still_gives_an_increasing_family_under_the_cap():
    """A first guess 30 % short puts the shortest period's cap below the range's bottom:
    the family then runs from half the cap up to the cap, still increasing."""
    s = Scenario(platform=Platform(period=5.0, amplitude=2.0),
                 estimation=Estimation(enabled=True, initial_period_error=-0.3))
    (_, _), (a_lo, _) = estimation.family_ranges(s)
    periods, amps = estimation.family_grid(s)
    assert amps[-1] < a_lo                                     # the cap is below the range
    assert np.all(np.diff(amps) > 0)
    assert amps[0] == pytest.approx(amps[-1] / 2, rel=1e-12)
    assert _tilt_deg(s, periods[0], amps[-1]) < MAX_TILT_DEG


def test_design_family_designs_each_node_for_its_steady_plate_and_times_itself(monkeypatch):
    """With a recording design and a clock that ticks 1 s a reading: one design per node,
    in the order (T, A), each for the steady plate (T, A) (no drift, the heave scaled by
    A/A₀); the tables stacked [T][A]; the family at the plate's phase; elapsed 1 s."""
    s = Scenario(platform=Platform(period=5.0, amplitude=0.5, phase=0.4, period_rate=0.01,
                                   amplitude_rate=-0.002, amplitude_z=0.1),
                 estimation=Estimation(enabled=True, initial_period_error=-0.1))
    seen = []

    def design(node: Scenario):
        p = node.platform
        seen.append(p)
        return type("D", (), {"gain_table": np.full((3, 2), 10 * p.period + p.amplitude)})

    clock = iter(range(5, 100))            # t0 = 5 s: elapsed is t1 − t0, not t1 + t0
    monkeypatch.setattr(time, "perf_counter", lambda: float(next(clock)))
    fam = estimation.design_family(s, design)
    monkeypatch.undo()
    periods, amps = estimation.family_grid(s)
    np.testing.assert_array_equal(fam.periods, periods)
    np.testing.assert_array_equal(fam.amplitudes, amps)
    assert fam.tables.shape == (periods.size, amps.size, 3, 2)
    for i, T in enumerate(periods):
        for j, A in enumerate(amps):
            p = seen[i * amps.size + j]
            assert (p.period, p.amplitude) == (T, A)
            assert (p.period_rate, p.amplitude_rate) == (0.0, 0.0)
            assert p.phase == 0.4
            assert p.amplitude_z == pytest.approx(0.1 * A / 0.5, rel=1e-12)
            assert np.all(fam.tables[i, j] == 10 * T + A)
    assert len(seen) == periods.size * amps.size
    assert fam.phase == 0.4 and fam.elapsed == 1.0


def test_a_family_nodes_plate_scales_every_amplitude_and_keeps_the_phases():
    """The node (T, A) of a plate with harmonics, a lateral and a heaving motion: every
    A_k of x and of the heave scaled by A/A₀ with its phase kept, the lateral motion and
    the phases untouched, no drift."""
    p = Platform(period=5.0, amplitude=0.5, phase=0.4, period_rate=0.01,
                 harmonics=((2, 0.05, 0.2), (3, 0.02, -0.1)), amplitude_z=0.1,
                 harmonics_z=((2, 0.02, 0.5),), amplitude_y=0.2, phase_y=0.3)
    node = estimation.scaled_platform(p, 5.5, 0.75)
    r = 0.75 / 0.5
    assert (node.period, node.amplitude, node.phase) == (5.5, 0.75, 0.4)
    assert (node.period_rate, node.amplitude_rate) == (0.0, 0.0)
    np.testing.assert_allclose(node.harmonics, [(2, 0.05 * r, 0.2), (3, 0.02 * r, -0.1)],
                               rtol=1e-15)
    np.testing.assert_allclose(node.harmonics_z, [(2, 0.02 * r, 0.5)], rtol=1e-15)
    assert node.amplitude_z == pytest.approx(0.1 * r, rel=1e-15)
    assert (node.amplitude_y, node.phase_y) == (0.2, 0.3)


# -- replay.export_html: the default theme -----------------------------------------------

def test_the_replay_is_in_the_dashboards_light_theme_at_real_time_unless_asked(case1):
    """The dashboard runs viser's light theme (``configure_theme(dark_mode=False)``), and
    so does the replay by default (the CLI's and the share panel's, which pass no theme),
    at real time (speed 1: the recording lasts the run); ``dark_mode=True`` asks for the
    dark one. viser writes the theme into the page's embed config."""
    run = ov.run(case1.with_values("task.duration", 0.2))
    theme = re.compile(r"window\.__VISER_EMBED_CONFIG__=\{darkMode:(true|false)\}")
    default = replay.export_html(run, fps=10.0)
    assert theme.findall(default) == ["false"]
    assert replay.recorded_messages(default)["durationSeconds"] == pytest.approx(
        float(run.t[-1] - run.t[0]), rel=1e-9)
    assert theme.findall(replay.export_html(run, fps=10.0, dark_mode=True)) == ["true"]
