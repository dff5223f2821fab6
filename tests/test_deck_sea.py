"""The sea state in the loop (issue 28 §3, §5; docs/deck.md): the deck's truth is the
periodic platform plus the sea on every axis, the controller knows it only through its
measurements, and ``phase-locked`` holds its clearance until a quiet window is predicted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import (
    deck_belief,
    deck_motion,
    estimation,
    montecarlo,
    plate_motion,
    presets,
    sea_state,
    sea_sweep,
    simulate,
)
from orbitland_viz.scenario import Scenario, ScenarioError


def _sea(name: str = "ship-deck-ss3", **values) -> Scenario:
    """A ship-deck preset with ``values`` (dotted paths) set together."""
    d = presets.get(name).to_dict()
    for path, v in values.items():
        group, field = path.split(".")
        d[group][field] = v
    return Scenario.from_dict(d)


T = np.linspace(0.0, 20.0, 2001)


def test_the_composed_truth_is_the_platform_plus_the_sea_on_every_axis():
    """The closed form of the platform's axes (sines) plus the sea's superposition, each
    computed on its own."""
    s = _sea(**{"platform.amplitude_y": 0.2, "platform.phase_y": 0.3,
                "platform.amplitude_z": 0.1, "platform.phase_z": 0.7,
                "platform.roll_amplitude": math.radians(1.0), "platform.roll_phase": 0.2,
                "platform.pitch_amplitude": math.radians(0.5), "platform.pitch_phase": 1.1})
    p, w = s.platform, s.platform.omega
    sea = sea_state.deck_motion(s.sea, T)
    assert np.ptp(sea.surge) > 0.1 and np.ptp(sea.heave) > 0.3      # a real sea

    def sine(a, ph):
        return a * np.sin(w * T + p.phase + ph - p.phase), a * w * np.cos(w * T + ph)

    x = deck_motion.true_x(s, T)
    np.testing.assert_allclose(x.position, p.amplitude * np.sin(w * T + p.phase) + sea.surge,
                               atol=1e-12)
    np.testing.assert_allclose(x.velocity, p.amplitude * w * np.cos(w * T + p.phase)
                               + sea.surge_rate, atol=1e-12)
    y = deck_motion.true_y(s, T)
    np.testing.assert_allclose(y.position, sine(0.2, 0.3)[0] + sea.sway, atol=1e-12)
    z = deck_motion.true_heave(s, T)
    np.testing.assert_allclose(z.position, sine(0.1, 0.7)[0] + sea.heave, atol=1e-12)
    np.testing.assert_allclose(z.velocity, sine(0.1, 0.7)[1] + sea.heave_rate, atol=1e-12)
    np.testing.assert_allclose(z.acceleration, -w * w * sine(0.1, 0.7)[0]
                               + sea.heave_acceleration, atol=1e-12)
    att = deck_motion.true_attitude(s, T)
    np.testing.assert_allclose(att[:, 0], sine(math.radians(1.0), 0.2)[0] + sea.roll,
                               atol=1e-14)
    np.testing.assert_allclose(att[:, 1], sine(math.radians(0.5), 1.1)[0] + sea.pitch,
                               atol=1e-14)
    pos, vel = deck_motion.true_centre(s, T)
    np.testing.assert_allclose(pos[:, 2], s.task.landing_altitude + z.position, atol=1e-12)
    np.testing.assert_allclose(vel[:, 0], x.velocity, atol=1e-12)
    # the run's platform columns read the same truth
    np.testing.assert_allclose(simulate.platform_x(s, None, T), x.position, atol=1e-12)
    np.testing.assert_allclose(simulate.platform_y(s, T), y.position, atol=1e-12)


def test_with_the_sea_off_the_truth_is_the_platform_bit_for_bit():
    s = _sea(**{"sea.enabled": False, "platform.amplitude_z": 0.1})
    p = s.platform
    assert not deck_motion.sea_on(s) and deck_motion.sea_motion(s, T) is None
    assert np.array_equal(deck_motion.true_x(s, T).position, deck_motion.x_axis(p, T).position)
    assert np.array_equal(deck_motion.true_heave(s, T).acceleration,
                          deck_motion.heave(p, T).acceleration)
    assert np.array_equal(deck_motion.true_attitude(s, T), deck_motion.attitude(p, T))


def test_the_x_sensor_sees_the_sea_surge():
    """The controller knows the deck only through its measurements: the x estimator's
    samples (noise off) are the platform's λ* plus the sea's surge, exactly."""
    s = _sea(**{"estimation.measurement_noise": 0.0})
    ys, h = estimation.measurements(s)
    t = np.arange(ys.size) * h
    lam, _ = plate_motion.position(s.platform, t)
    np.testing.assert_allclose(ys, lam + sea_state.deck_motion(s.sea, t).surge, atol=1e-12)
    assert np.max(np.abs(ys - lam)) > 0.1            # the surge is there, and large


@pytest.fixture(scope="module")
def ss3_table():
    s = _sea(**{"task.duration": 30.0})
    return s, deck_belief.table(s)


def test_the_sea_belief_is_the_nowcast_and_follows_the_deck(ss3_table):
    """HEAVE/RATE/ACCELERATION come from the forecast at t_k: within a few cm, cm/s of the
    true deck (1 cm sensor noise), far closer than the deck moves."""
    s, tab = ss3_table
    assert tab.shape == (s.n_steps + 1, deck_belief.COLUMNS) and deck_belief.GO == 5
    truth = deck_motion.true_heave(s, np.arange(tab.shape[0]) / s.sim.control_rate)
    np.testing.assert_array_equal(tab[:, deck_belief.TRUTH], truth.position)
    err = tab[:, deck_belief.HEAVE] - truth.position
    assert np.sqrt(np.mean(err**2)) < 0.03 < 0.2 * np.std(truth.position)
    rate_err = tab[:, deck_belief.RATE] - truth.velocity
    assert np.sqrt(np.mean(rate_err**2)) < 0.3 * np.std(truth.velocity)
    assert np.all(np.isnan(tab[:, deck_belief.TO_CREST]))
    go = tab[:, deck_belief.GO]
    assert set(np.unique(go)) == {0.0, 1.0}


def test_the_go_column_and_the_nowcast_are_causal(ss3_table, monkeypatch):
    """Replace every measurement after t_c by noise: no row at or before t_c changes. t_c
    sits 0.1 s after a model sample (4 Hz) inside a predicted quiet window, so that a row
    that looked even 0.2 s ahead would see the noise."""
    s, tab = ss3_table
    rate = s.sim.control_rate
    go = tab[:, deck_belief.GO]
    ones = np.convolve(go, np.ones(500), mode="valid") == 500      # 0.5 s of quiet ahead
    k_q = int(np.flatnonzero(ones[round(5 * rate):])[0]) + round(5 * rate)
    t_c = math.floor(k_q / rate * 4) / 4 + 0.1
    ys, h, t0 = deck_belief.sea_samples(s)
    later = t0 + np.arange(ys.shape[0]) * h > t_c + 1e-9
    rng = np.random.default_rng(1)
    forged = ys.copy()
    forged[later] = rng.standard_normal((int(later.sum()), 3))
    monkeypatch.setattr(deck_belief, "sea_samples", lambda _s: (forged, h, t0))
    changed = deck_belief.table(s)
    k_c = round(t_c * rate)
    assert tab[k_c, deck_belief.GO] == 1.0
    cols = [deck_belief.HEAVE, deck_belief.RATE, deck_belief.ACCELERATION, deck_belief.GO]
    np.testing.assert_array_equal(changed[:k_c + 1, cols], tab[:k_c + 1, cols])
    assert not np.array_equal(changed[k_c + 300:, cols], tab[k_c + 300:, cols])


def _scripted(monkeypatch, go_from: float | None):
    """build reads a belief table whose GO is 1 only from ``go_from`` s on (never: None)."""
    real = deck_belief.table

    def table(scenario):
        tab = real(scenario).copy()
        t = np.arange(tab.shape[0]) / scenario.sim.control_rate
        tab[:, deck_belief.GO] = 0.0 if go_from is None else (t >= go_from).astype(float)
        return tab

    monkeypatch.setattr(deck_belief, "table", table)


def _plan_altitude(run: ov.Run) -> np.ndarray:
    """altitude* above the deck's mean: z* = −(altitude* + λ̂_z)."""
    tab = deck_belief.table(run.scenario)
    return -run.z_ref - tab[:run.t.size, deck_belief.HEAVE]


def test_phase_locked_holds_the_clearance_until_go_on_a_scripted_deck(monkeypatch):
    s = _sea(**{"task.duration": 60.0})
    go_from = 35.0
    _scripted(monkeypatch, go_from)
    run = ov.run(s)
    td = run.metrics.touchdown
    hold = s.task.landing_altitude + s.control.lock_hold_height
    rate = (s.task.start_altitude - s.task.landing_altitude) / (s.task.ramp_end
                                                                  - s.task.ramp_start)
    alt = _plan_altitude(run)
    at_hold = s.task.ramp_start + (s.task.start_altitude - hold) / rate
    assert run.lock_time < at_hold < go_from - 10.0
    # from reaching the hold until GO the plan holds the clearance, exactly
    held = (run.t >= at_hold + 0.01) & (run.t < go_from)
    np.testing.assert_allclose(alt[held], hold, atol=1e-12)
    # then it closes the clearance at the plan's rate, from the first step with GO
    going = (run.t >= go_from) & (run.t <= go_from + 0.5 * s.control.lock_hold_height / rate)
    np.testing.assert_allclose(alt[going], hold - rate * (run.t[going] - go_from), atol=1e-9)
    assert td is not None and td.landed, run.metrics.verdict
    arrive = go_from + s.control.lock_hold_height / rate
    assert arrive - 0.5 < td.time < arrive + 0.5
    # the on-arrival baseline ignores GO: it goes down as soon as it is locked
    base = ov.run(s.with_values("control.deck_timing", "on-arrival"))
    assert base.metrics.touchdown.time < go_from - 5.0


def test_without_a_quiet_window_predicted_never_goes_down(monkeypatch):
    s = _sea(**{"task.duration": 40.0})
    _scripted(monkeypatch, None)
    run = ov.run(s)
    assert run.metrics.touchdown is None
    hold = s.task.landing_altitude + s.control.lock_hold_height
    assert np.min(_plan_altitude(run)) == pytest.approx(hold, abs=1e-12)


def test_a_fast_subset_of_the_ship_deck_benchmark():
    """benchmarks/bench_ship_deck.py on 3 sea seeds of sea state 4: the prediction lands
    every one within the targets; the baseline lands seed 0 hard on a tilted deck."""
    base = presets.get("ship-deck-ss4").with_values("task.duration", 60.0)
    pred = sea_sweep.sweep(base, range(3), deck_timing="predicted", workers=1).summary()
    arr = sea_sweep.sweep(base, range(3), deck_timing="on-arrival", workers=1)
    assert pred["landed"] == 3 and pred["sink_p95"] <= 0.5 and pred["tilt_max"] <= 3.0
    assert pred["wait_median"] <= 30.0
    assert arr.hard[0] and arr.tilt_deg[0] > 3.0 and not arr.landed[0]
    assert arr.summary()["wait_median"] < pred["wait_median"]


def test_montecarlo_draws_a_sea_seed_per_run_and_replays_it(tmp_path):
    s = _sea(**{"task.duration": 30.0})
    res = montecarlo.run(s, "none", n=2, seed=3, workers=1)
    res.save_npz(tmp_path / "mc.npz")
    back = montecarlo.MonteCarloResult.load_npz(tmp_path / "mc.npz")
    assert np.array_equal(back.sea_seeds, res.sea_seeds)
    assert res.sea_seeds is not None and res.sea_seeds[0] != res.sea_seeds[1]
    assert res.factors == () and res.counts()["not run"] == 0
    replay = res.scenario_of(1)
    assert replay.sea.seed == res.sea_seeds[1]
    td = ov.run(replay).metrics.touchdown
    assert (math.nan if td is None else td.time) == pytest.approx(res.touchdown_time[1],
                                                                  abs=1e-9, nan_ok=True)
    assert res.sea_seeds[0] != s.sea.seed and montecarlo.sea_seeds(s, 2, 3)[1] == replay.sea.seed
    # without a sea nothing else of the draw changes, and an empty spread is refused
    plain = presets.get("paper-case1")
    assert montecarlo.sea_seeds(plain, 2, 3) is None
    with pytest.raises(ScenarioError, match="empty for a sea scenario"):
        montecarlo.run(plain, {}, n=2)


def test_a_sea_deck_below_the_ground_or_above_the_start_is_refused_in_words():
    with pytest.raises(ScenarioError) as low:
        _sea("ship-deck-ss4", **{"task.landing_altitude": 0.8})
    assert low.value.path == "task.landing_altitude"
    assert "over the task in this sea (sea.seed = 0)" in str(low.value)
    assert "raise task.landing_altitude above" in str(low.value)
    with pytest.raises(ScenarioError) as start:
        _sea("ship-deck-ss4", **{"task.start_altitude": 2.5, "initial_state.z": -2.5})
    assert start.value.path == "initial_state.z" and "start higher" in str(start.value)
    with pytest.raises(ScenarioError) as timing:
        _sea(**{"control.deck_timing": "soon"})
    assert timing.value.path == "control.deck_timing" and "on-arrival" in str(timing.value)
    # harmonics compose with the sea's estimation (issue 28: the estimator estimates them)
    assert _sea(**{"platform.harmonics": [[2, 0.1, 0.0]]}).platform.harmonics == (
        (2, 0.1, 0.0),)
    # a sweep counts a sea whose pad dips to the sea as refused, not as run
    swept = sea_sweep.sweep(presets.get("ship-deck-ss4"), [57], workers=1)
    assert swept.refused[0] and not swept.landed[0] and swept.summary()["no_touchdown"] == 0


def test_the_deck_timing_field_is_in_the_options_folder():
    from orbitland_viz.dashboard.controls import field_specs
    specs = {f.path: f for f in field_specs()["Options"]}
    assert specs["control.deck_timing"].options == ("predicted", "on-arrival")


def test_the_quiet_window_chart_shows_the_go_column_the_loop_read():
    """charts' deck_go: the table's GO at the shown indices (not recomputed differently)
    and the true heave rate against the sea's own closed form."""
    from orbitland_viz import charts, deck_belief, sea_state

    s = ov.presets.get("ship-deck-ss3").with_values("task.duration", 20.0)
    run = ov.run(s)
    idx = np.arange(0, run.t.size, 997)
    go, rate = (tr.get(run, idx) for tr in charts.chart("deck_go").traces)
    np.testing.assert_array_equal(go, deck_belief.table(s)[idx, deck_belief.GO])
    assert set(np.unique(go)) <= {0.0, 1.0}
    sea = sea_state.deck_motion(s.sea, run.t[idx])
    p = s.platform
    periodic = p.amplitude_z * p.omega * np.cos(p.omega * run.t[idx] + p.phase_z)
    np.testing.assert_allclose(rate, np.abs(sea.heave_rate + periodic), atol=1e-12)
