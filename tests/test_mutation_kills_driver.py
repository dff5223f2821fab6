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
from orbitland_viz.scenario import Control, Sim, Task, Uncertainty
from orbitland_viz.simulate import simulate

#: 0.5 s on the ramp, off the orbit in every coordinate (test_mutation_kills_simulate)
HALF_SECOND = Task(duration=0.5, ramp_start=0.0, ramp_end=2.0)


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
        out[j] = (pe.shape_amplitude(est, rows) if m else a, w, ph)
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
