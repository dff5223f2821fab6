"""The loop's driver (orbitland_viz/loop/driver.py) on the capabilities the reference loop
does not model (issue 33, the fifth pass of tests/loop_mutants.py,
docs/mutation_testing.md): the disturbance observer, the estimated plate, the heaving and
the tilted deck, the stop at touchdown. Each run is short (0.1 to 6 s, at most 1 200
steps) so that it also runs with the JIT disabled, and is held to an independent
computation or to the run the capability must reproduce. The capabilities the reference
loop does model are held by ``test_mutation_kills_simulate`` (the compiled loop against
``simulate_reference`` on every branch)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_mutation_kills_simulate import _case

import orbitland_viz as ov
from orbitland_viz.loop.constraint_shape import MAX_TERMS
from orbitland_viz.loop.plate_belief import NO_SHAPE_GAINS
from orbitland_viz.scenario import Control, G, Sim, Task, Uncertainty
from orbitland_viz.simulate import simulate

#: 0.5 s on the ramp, off the orbit in every coordinate (test_mutation_kills_simulate)
HALF_SECOND = Task(duration=0.5, ramp_start=0.0, ramp_end=2.0)

NO_OFFSETS = np.zeros(MAX_TERMS)


def test_without_a_disturbance_the_observer_changes_the_run_by_its_discretisation_only():
    """On the model itself (no error, no wind, exact sensor) the observer's d̂ is only the
    Euler prediction's error against the exact step: the run with ω_o = 4 rad/s stays
    within 1e-4 of the run without it, and differs from it (the observer runs)."""
    off = _case(task=HALF_SECOND)
    on = _case(task=HALF_SECOND, control=Control(disturbance_observer=4.0))
    d = ov.design(off)
    a, b = simulate(off, d), simulate(on, d)
    assert a.status == b.status == "ok" and a.t.shape == b.t.shape == (501,)
    gap = np.abs(b.state - a.state).max()
    assert 1e-9 < gap < 1e-4


def _crosswind(omega_o: float) -> ov.Scenario:
    """A 2 m/s steady crosswind on the lateral axis, a 10 % thrust shortfall, 6 s at 200 Hz
    on a still plate in y."""
    base = ov.presets.get("paper-case1")
    return base.replace(
        sim=Sim(control_rate=200.0), task=Task(duration=6.0, ramp_start=0.0, ramp_end=100.0),
        platform=dataclasses.replace(base.platform, amplitude_y=0.0),
        control=Control(lateral="stabilized", disturbance_observer=omega_o),
        uncertainty=Uncertainty(wind_mean=(0.0, 2.0, 0.0), thrust_gain_error=-0.1))


def test_a_slow_observer_cancels_a_steady_crosswind_through_the_steering_angle():
    """ω_o = 0.8 rad/s (l2 = ω_o² < 1): d̂_y → d_y as 1 − (1 + ω_o t)e^{−ω_o t} (0.95 at
    6 s), and the lateral axis steers it out: over the last second the vehicle sits within
    a fifth of the drag's offset without the observer (drag balance against the lateral
    LQR: 0.3 m)."""
    without, with_ = _crosswind(0.0), _crosswind(0.8)
    d = ov.design(without)
    a, b = simulate(without, d), simulate(with_, d)
    assert a.status == b.status == "ok"
    last = a.t > 5.0
    y_off, y_on = a.state[last, 1].mean(), b.state[last, 1].mean()
    assert y_off > 0.2
    assert abs(y_on) < 0.2 * y_off


def _filtered(plate) -> np.ndarray:
    """(samples, 3): Â (the shape's least-squares scale with harmonics), ω̂ and φ̂ after each
    sample, plate_estimator's filter run here sample by sample from the plate model's first
    guess (h = 0 before the first)."""
    from orbitland_viz import plate_estimator as pe

    rows = plate.rows
    m = rows.shape[0]
    est = np.empty(pe.harmonic_size(m) if m else pe.STATE_SIZE)
    if m:
        pe.init_harmonic(est, plate.amplitude0, plate.omega0, plate.phase0, rows)
    else:
        pe.init(est, plate.amplitude0, plate.omega0, plate.phase0)
    out = np.empty((plate.samples.shape[0], 3))
    for j, y in enumerate(plate.samples):
        h = plate.sample_period if j else 0.0
        if m:
            pe.step_harmonic(est, rows, y, h, plate.r, plate.q_ab, plate.q_w)
        else:
            pe.step(est, y, h, plate.r, plate.q_ab, plate.q_w)
        a, w, ph = pe.outputs(est)
        out[j] = (a, w, ph)
    return out


@pytest.mark.parametrize("harmonics", [(), ((2, 0.05, 0.3),)], ids=["sine", "harmonic"])
def test_the_estimated_plate_is_the_filter_of_the_samples_due_at_each_step(harmonics):
    """With ``estimation.enabled`` row k of the estimate is plate_estimator's filter over the
    samples taken by t_k = k·dt (j·h ≤ t_k), run here on the same samples: Â (with
    harmonics along x the scale of the design's shape) and T̂ clamped to the design
    family's range, the phase carried from the last sample at the clamped rate and wrapped
    to [−π, π)."""
    from orbitland_viz import estimation
    from orbitland_viz.loop import build
    from orbitland_viz.scenario import Estimation

    base = ov.presets.get("paper-case1")
    s = _case(estimation=Estimation(enabled=True), task=HALF_SECOND,
              platform=dataclasses.replace(base.platform, harmonics=harmonics))
    d = ov.design(s)
    plate = build.plate_model(s, estimation.design_family(s, ov.design), s.n_steps)
    assert plate.rows.shape == (len(harmonics), 5)
    tr = simulate(s, d, plate)
    assert tr.status == "ok" and tr.t.shape == (501,)
    h = plate.sample_period
    filt = _filtered(plate)
    j = np.floor(tr.t / h + 1e-9).astype(int)
    assert j[-1] > 10                                   # many samples taken
    amp = np.clip(filt[j, 0], plate.amplitudes[0], plate.amplitudes[-1])
    w = np.clip(filt[j, 1], 2 * math.pi / plate.periods[-1], 2 * math.pi / plate.periods[0])
    phase = filt[j, 2] + w * (tr.t - j * h)
    est = tr.platform_estimate
    np.testing.assert_allclose(est[:, 0], amp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(est[:, 1], 2 * math.pi / w, rtol=0, atol=1e-12)
    wrapped = (est[:, 2] - phase + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)
    assert np.all((est[:, 2] >= -math.pi) & (est[:, 2] < math.pi))
    if not harmonics:
        _flies_the_belief(s, d, plate, tr)


def _flies_the_belief(s, d, plate, tr) -> None:
    """The estimating run flew its belief: at each step I of (38) is ẋ² + ω̂²(x² − Â²)
    on the recorded estimate, and the thrust is m(g − v1)/(cφcθ) with v1 of (22) from the
    design family's gain rows at the estimate's phase fraction and (T̂, Â)
    (modified_lqr's stages, called here on the recorded ζ, state and estimate)."""
    from orbitland_viz.loop import build, modified_lqr
    from orbitland_viz.loop.attitude import trig
    from orbitland_viz.loop.constraint_shape import NO_SHAPE_AT
    from orbitland_viz.loop.plate_belief import Belief
    from orbitland_viz.loop.supervisor import Guidance

    est, x, xd = tr.platform_estimate, tr.state[:, 0], tr.state[:, 6]
    w = 2 * math.pi / est[:, 1]
    np.testing.assert_allclose(tr.zeta[:, 0], xd**2 + w**2 * (x**2 - est[:, 0] ** 2),
                               rtol=0, atol=1e-12)
    rec = build.records(s, d, plate)
    guide = Guidance(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0.0, 0.0, 0.0, NO_SHAPE_AT)
    n_rows = d.gain_table.shape[1] // 2
    rows, tmp, v = np.empty(n_rows), np.empty(n_rows), np.empty(4)
    m = s.vehicle.mass
    for k in range(0, tr.t.size, 7):
        a_hat, t_hat, phase = est[k]
        belief = Belief(w[k], t_hat, w[k] ** 2 / G, a_hat, phase, True, 1.0, 1.0, 0.0)
        _, frac = modified_lqr.schedule_time(rec.design, rec.lock, rec.shape, True, False,
                                             belief, guide, x[k], xd[k], tr.t[k])
        modified_lqr.family_rows(plate.periods, plate.amplitudes, plate.tables,
                                 NO_SHAPE_GAINS, NO_OFFSETS, 1.0, frac, t_hat,
                                 a_hat, rows, tmp)
        tg = trig(*tr.state[k, 3:6])
        modified_lqr.lqr_input(rec.controller, rows, tr.zeta[k].copy(), tg, xd[k], v)
        want = m * (G - v[0]) / (tg[0] * tg[2])
        assert tr.inputs[k, 0] == pytest.approx(want, rel=1e-9), k


@pytest.mark.parametrize("roll_phase", [0.0, 1.5])
def test_the_stop_at_touchdown_is_judged_on_the_tilted_surface_under_the_vehicle(roll_phase):
    """A rolling and pitching deck, the vehicle 1 m to the side of the plate's centre, 4 s
    at 200 Hz: the loop's own touchdown (``stop_at_touchdown``) is judged on the tilted
    plane under the vehicle's (x, y), as ``metrics.touchdown`` judges the full run from
    its states and the deck's motion: the run stops at the first step that is both at or
    after that touchdown and at or after the plan's arrival at the plate (ramp_end = 2 s;
    roll phase 0 touches down after it, 1.5 before it)."""
    from orbitland_viz import metrics
    from orbitland_viz import simulate as sim_mod
    from orbitland_viz.scenario import Platform, Scenario

    s = Scenario(platform=Platform(roll_amplitude=0.05, roll_phase=roll_phase,
                                   pitch_amplitude=0.04, pitch_phase=0.7),
                 task=Task(duration=4.0, plate_size=3.0, landing_altitude=1.0,
                           start_altitude=1.3, ramp_start=0.0, ramp_end=2.0),
                 initial_state=ov.InitialState(y=1.0, z=-1.3), sim=Sim(control_rate=200.0))
    d = ov.design(s)
    full = simulate(s, d)
    td = metrics.touchdown(s, full.t, full.state)
    assert td is not None and td.landed and abs(td.offset_y) > 0.99
    assert (td.time > 2.0) == (roll_phase == 0.0)
    runner = sim_mod.KernelRunner(s.n_steps, sim_mod.zeta_size(s))
    status, k = runner.run(s, d, stop_at_touchdown=True)
    assert status == "ok" and k < s.n_steps + 1
    np.testing.assert_array_equal(runner.state[:k], full.state[:k])
    assert runner.t[k - 1] == pytest.approx(max(td.time, 2.0), abs=1e-12)


def test_on_a_heaving_deck_z_star_carries_the_believed_heave():
    """A 0.3 m heave at 5 s (the designed deck, believed exactly): the recorded z* is
    −(the plan's altitude + 0.3 sin(ω_z t + ϑ_z)), and the vehicle started on it stays
    within 1 cm of it over 1 s."""
    from orbitland_viz.control import AltitudePlan
    from orbitland_viz.scenario import InitialState, Platform, Scenario

    w = 2 * math.pi / 5.0
    task = Task(duration=1.0, ramp_start=0.0, ramp_end=40.0)
    plan = AltitudePlan.from_task(task)
    z0 = plan.z_ref(0.0) - 0.3 * math.sin(0.4)
    zd0 = plan.z_ref_dot(0.0) - 0.3 * w * math.cos(0.4)
    s = Scenario(platform=Platform(amplitude_z=0.3, phase_z=0.4), task=task,
                 initial_state=InitialState(z=float(z0), zdot=float(zd0)))
    tr = simulate(s, ov.design(s))
    assert tr.status == "ok" and tr.t.shape == (1001,)
    want = plan.z_ref(tr.t) - 0.3 * np.sin(w * tr.t + 0.4)
    np.testing.assert_allclose(tr.z_ref, want, rtol=0, atol=1e-12)
    assert np.max(np.abs(tr.state[:, 2] - want)) < 1e-2


def test_the_lateral_axis_flies_the_sideways_harmonics():
    """With a harmonic row (``harmonics_y``) e_y = y − λ_y*(t) and ė_y = ẏ − λ̇_y*(t) of
    λ_y* = A_y sin(ωt + ϑ_y) + A_2 sin(2ωt + ϑ_2), written here. (simulate_reference's
    lateral reference flies the sine A_y sin(ωt + ϑ_y) alone, so it cannot be the
    comparison here.)"""
    base = ov.presets.get("paper-case1")
    s = _case(platform=dataclasses.replace(base.platform, amplitude_y=0.2, phase_y=0.3,
                                           harmonics_y=((2, 0.03, 0.1),)),
              control=Control(lateral="stabilized"))
    tr = simulate(s, ov.design(s))
    assert tr.status == "ok" and tr.zeta.shape == (101, 11)
    w, t = 2 * math.pi / s.platform.period, tr.t
    ly = 0.2 * np.sin(w * t + 0.3) + 0.03 * np.sin(2 * w * t + 0.1)
    lyd = 0.2 * w * np.cos(w * t + 0.3) + 0.06 * w * np.cos(2 * w * t + 0.1)
    np.testing.assert_allclose(tr.zeta[:, 9], tr.state[:, 1] - ly, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.zeta[:, 10], tr.state[:, 7] - lyd, rtol=0, atol=1e-9)


def test_the_lateral_axis_flies_the_estimated_sideways_motion():
    """With estimation, e_y = y − Â_y sin(ω̂ t_s + ϑ̂_y) and ė_y = ẏ − Â_y ω̂ cos(…) on the
    lateral belief's row k (lateral_belief.table), where ω̂ t_s = φ̂ − ϑ_λ on the
    estimated plate (the x estimate's phase against the design's)."""
    from orbitland_viz import estimation, lateral_belief
    from orbitland_viz.loop import build
    from orbitland_viz.scenario import Estimation

    base = ov.presets.get("paper-case1")
    s = _case(platform=dataclasses.replace(base.platform, amplitude_y=0.2, phase_y=0.3),
              control=Control(lateral="stabilized"), estimation=Estimation(enabled=True),
              task=HALF_SECOND)
    d = ov.design(s)
    plate = build.plate_model(s, estimation.design_family(s, ov.design), s.n_steps)
    tr = simulate(s, d, plate)
    assert tr.status == "ok" and tr.zeta.shape == (501, 11)
    yb = lateral_belief.table(s)
    est = tr.platform_estimate
    w = 2 * math.pi / est[:, 1]
    arg = est[:, 2] - d.orbit.phase + yb[:, 1]
    np.testing.assert_allclose(tr.zeta[:, 9], tr.state[:, 1] - yb[:, 0] * np.sin(arg),
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.zeta[:, 10],
                               tr.state[:, 7] - yb[:, 0] * w * np.cos(arg), rtol=0, atol=1e-9)
    assert np.ptp(yb[:, 0]) > 0.0                  # the belief moves: it is read per step
