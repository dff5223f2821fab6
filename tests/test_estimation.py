"""Estimation inside the compiled loop (issue 13): the paper's controller is never told of
the drift, the estimating one never reads the truth and is causal, the design family's
interpolation error is bounded, and the vehicle lands on a drifting plate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import estimation, plate_motion
from orbitland_viz.loop import build, modified_lqr
from orbitland_viz.loop.constraint_shape import MAX_TERMS
from orbitland_viz.loop.plate_belief import NO_SHAPE_GAINS
from orbitland_viz.scenario import Control, Estimation, Platform, Scenario, Task
from orbitland_viz.simulate import simulate

DRIFT = Platform(period_rate=0.01, amplitude_rate=0.004)
EST = Estimation(enabled=True, initial_period_error=0.15)

NO_OFFSETS = np.zeros(MAX_TERMS)


@pytest.fixture(scope="module")
def est_scenario():
    return Scenario(platform=DRIFT, estimation=EST)


@pytest.fixture(scope="module")
def family(est_scenario):
    return estimation.design_family(est_scenario, ov.design)


def test_without_estimation_the_controller_is_never_told_of_the_drift():
    paper, drifting = ov.run(Scenario()), ov.run(Scenario(platform=DRIFT))
    assert np.array_equal(paper.state, drifting.state)       # the same flight, bit for bit
    assert not np.array_equal(paper.platform_x, drifting.platform_x)
    assert drifting.platform_estimate is None
    # judged against the true plate, that flight misses it (measured 67 cm)
    td = drifting.metrics.touchdown
    assert not td.landed and td.missed_by > 0.3
    assert paper.metrics.touchdown.landed


def test_the_estimating_controller_reads_only_the_samples(est_scenario, family):
    dsg = ov.design(est_scenario)
    plate = build.plate_model(est_scenario, family, est_scenario.n_steps)
    a = simulate(est_scenario, dsg, plate)
    # another truth, the same samples: the same flight
    other = est_scenario.replace(platform=Platform())
    b = simulate(other, dsg, plate._replace(estimate_out=np.full_like(plate.estimate_out,
                                                                      np.nan)))
    assert np.array_equal(a.state, b.state)
    assert np.array_equal(a.platform_estimate, b.platform_estimate)


def test_the_loop_is_causal(est_scenario, family):
    """Changing the samples from t* on leaves everything before t* unchanged."""
    dsg = ov.design(est_scenario)
    plate = build.plate_model(est_scenario, family, est_scenario.n_steps)
    a = simulate(est_scenario, dsg, plate)
    t_star = 20.0
    j = round(t_star / plate.sample_period)
    samples = plate.samples.copy()
    samples[j:] += 0.05
    b = simulate(est_scenario, dsg, plate._replace(
        samples=samples, estimate_out=np.full_like(plate.estimate_out, np.nan)))
    k = round(t_star * est_scenario.sim.control_rate)
    assert np.array_equal(a.state[:k + 1], b.state[:k + 1])
    assert np.array_equal(a.platform_estimate[:k], b.platform_estimate[:k])
    assert not np.array_equal(a.platform_estimate[k], b.platform_estimate[k])
    assert not np.array_equal(a.state[k + 2:], b.state[k + 2:])


def test_the_family_reads_its_nodes_exactly_and_its_midpoints_within_one_percent(
        est_scenario, family):
    plate = build.plate_model(est_scenario, family, 1)
    n_col = family.tables.shape[3] // 2
    rows, tmp, exact = np.empty(n_col), np.empty(n_col), np.empty(n_col)
    # at a node: the node's own table
    i, j = 2, 1
    T, A = family.periods[i], family.amplitudes[j]
    for frac in (0.0, 0.3, 0.77):
        modified_lqr.family_rows(plate.periods, plate.amplitudes, plate.tables,
                                 NO_SHAPE_GAINS, NO_OFFSETS, 1.0, frac, T, A,
                                 rows, tmp)
        modified_lqr.gain_rows(family.tables[i, j], frac * T, T, exact)
        assert np.array_equal(rows, exact)
    # between nodes: against the design solved there (measured worst 0.5 %)
    worst = 0.0
    for T in 0.5 * (family.periods[1:3] + family.periods[:2]):
        for A in 0.5 * (family.amplitudes[1:] + family.amplitudes[:-1]):
            tab = ov.design(est_scenario.replace(platform=Platform(
                period=float(T), amplitude=float(A)))).gain_table
            for frac in np.linspace(0.0, 1.0, 17, endpoint=False):
                modified_lqr.family_rows(plate.periods, plate.amplitudes, plate.tables,
                                 NO_SHAPE_GAINS, NO_OFFSETS, 1.0, frac, T, A,
                                 rows, tmp)
                modified_lqr.gain_rows(tab, frac * T, T, exact)
                worst = max(worst, np.max(np.abs(rows - exact)) / np.max(np.abs(exact)))
    assert 1e-4 < worst < 0.01


def test_the_family_covers_the_first_guess_and_the_drift(est_scenario, family):
    lo, hi = family.periods[0], family.periods[-1]
    assert lo < 5.0 and hi > 5.0 * 1.15 and hi > float(plate_motion.period_at(DRIFT, 60.0))
    ratios = family.periods[1:] / family.periods[:-1]
    assert np.all(ratios <= 1 + estimation.FAMILY_PERIOD_STEP + 1e-12)
    assert family.amplitudes[0] < 0.5 < family.amplitudes[-1]
    assert np.all(family.amplitudes[1:] / family.amplitudes[:-1]
                  <= 1 + estimation.FAMILY_AMPLITUDE_STEP + 1e-12)


@pytest.mark.parametrize("landing", ["paper", "phase-locked"])
def test_both_strategies_land_on_the_drifting_plate_with_estimation(landing):
    s = Scenario(platform=DRIFT, estimation=EST, noise=ov.Noise(seed=4),
                 control=Control(landing=landing),
                 task=Task(duration=90.0 if landing == "phase-locked" else 60.0))
    r = ov.run(s)
    td = r.metrics.touchdown
    assert r.status == "ok" and td.landed, r.metrics.verdict
    assert np.hypot(td.offset_x, td.offset_y) < 0.03
    # the estimate at touchdown is close to the true plate
    e = r.metrics.estimation
    assert abs(e.period_at_touchdown) < 0.08 and abs(e.phase_at_touchdown) < 0.05
    assert abs(e.amplitude_at_touchdown) < 0.02
    # and the same flight without estimation misses it
    blind = ov.run(dataclasses.replace(s, estimation=Estimation()))
    assert not blind.metrics.touchdown.landed


def test_the_estimate_is_exported(est_scenario, tmp_path):
    r = ov.run(est_scenario)
    assert r.platform_estimate.shape == (r.t.size, 3)
    assert np.all(np.isfinite(r.platform_estimate))
    r.save_npz(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz", allow_pickle=False) as z:
        assert np.array_equal(z["platform_estimate"], r.platform_estimate)
    lines = [ln for ln in r.csv_text().splitlines() if not ln.startswith("#")]
    header = lines[0].split(",")
    assert header[-3:] == ["amplitude_est", "period_est", "phase_est"]
    row = [float(v) for v in lines[1 + 30_000].split(",")]
    assert row[-2] == pytest.approx(r.platform_estimate[30_000, 1], rel=1e-8)
    d = r.metrics.to_dict()["estimation"]
    err = estimation.errors(est_scenario, r.t, r.platform_estimate)
    assert d["period_rms"] == pytest.approx(float(np.sqrt(np.mean(err[:, 1] ** 2))))


def test_the_readable_reference_refuses_estimation(est_scenario):
    from orbitland_viz.simulate import simulate_reference
    with pytest.raises(ValueError, match="compiled loop only"):
        simulate_reference(est_scenario, ov.design(est_scenario))
    with pytest.raises(ValueError, match="plate model"):
        simulate(est_scenario, ov.design(est_scenario))


def test_between_samples_the_plate_is_the_last_estimate_turned_at_its_rate(est_scenario,
                                                                           family):
    """What the loop believes at each control step (issue 33), computed independently: the
    plain-Python filter over the samples gives (Â, T̂, φ̂) after sample j (taken at
    j·h, used from that step on); clamped to the design family's range, the belief at t in
    [t_j, t_j + h) is (Â_j, T̂_j, φ̂_j + ω̂_j (t − t_j)) with ω̂ = 2π/T̂ the clamped rate."""
    import math

    from orbitland_viz.plate_estimator import EstimatorParams, filter_series

    dsg = ov.design(est_scenario)
    plate = build.plate_model(est_scenario, family, est_scenario.n_steps)
    tr = simulate(est_scenario, dsg, plate)
    h = plate.sample_period
    est = filter_series(plate.samples, h, plate.amplitude0, 2 * math.pi / plate.omega0,
                        plate.phase0, EstimatorParams(plate.r, plate.q_ab, plate.q_w))
    j = np.minimum(np.floor(tr.t / h + 1e-9).astype(int), est.shape[0] - 1)
    period = np.clip(est[j, 1], family.periods.min(), family.periods.max())
    amplitude = np.clip(est[j, 0], family.amplitudes.min(), family.amplitudes.max())
    phase = est[j, 2] + 2 * math.pi / period * (tr.t - j * h)
    # the clamp is reached early on (T̂ up to 6.7 s against the family's 6.04 s)
    assert np.any(est[j, 1] > family.periods.max())
    got = tr.platform_estimate
    np.testing.assert_allclose(got[:, 0], amplitude, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], period, rtol=0, atol=1e-12)
    wrapped = (got[:, 2] - phase + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(wrapped, 0.0, rtol=0, atol=1e-10)


# --- the helpers the charts and the loop read, by hand (issue 33: mutmut's survivors) -----

def test_the_first_guess_the_samples_and_the_design_plate_by_hand():
    import math

    e = Estimation(enabled=True, initial_period_error=0.1, initial_amplitude_error=-0.2,
                   initial_phase_error=0.3, measurement_rate=20.0)
    s = Scenario(platform=Platform(amplitude=0.4, period=6.0, phase=0.5), estimation=e,
                 task=Task(duration=3.0))
    a, t, ph = estimation.first_guess(s)
    assert (a, t, ph) == pytest.approx((0.4 * 0.8, 6.0 * 1.1, 0.8), rel=1e-15)
    samples, h = estimation.measurements(s)
    assert h == 1 / 20.0 and samples.shape == (61,)          # t = 0, 0.05, …, 3 s
    truth_at = plate_motion.position(s.platform, np.arange(61) * h)[0]
    sigma = e.measurement_noise
    assert 0.3 * sigma < np.std(samples - truth_at) < 3 * sigma
    again, _ = estimation.measurements(s)
    np.testing.assert_array_equal(samples, again)              # seeded by noise.seed
    other = s.replace(noise=dataclasses.replace(s.noise, seed=s.noise.seed + 1))
    assert not np.array_equal(samples, estimation.measurements(other)[0])
    tt = np.array([0.0, 1.7, 4.2, 11.9])
    p = s.platform
    want = (p.omega * tt + p.phase + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(estimation.belief(s, tt, None),
                               np.column_stack([np.full(4, 0.4), np.full(4, 6.0), want]),
                               rtol=0, atol=1e-12)
    tr = estimation.truth(s, np.linspace(0.0, 30.0, 301))
    assert tr[:, 2].min() >= -math.pi and tr[:, 2].max() < math.pi
    np.testing.assert_allclose(np.cos(tr[:, 2]), np.cos(p.omega * np.linspace(0, 30, 301)
                                                        + p.phase), atol=1e-9)
