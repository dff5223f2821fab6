"""The loop's records as orbitland_viz/loop/build.py makes them from a scenario and a design
(issue 33, the fifth pass of tests/loop_mutants.py, docs/mutation_testing.md): each record
field against the scenario's own field in SI units or the documented formula (the
observer's double pole, the phase lock's ε filter on a flattened orbit, the plan's rate,
the plant's errors), the arrays' shapes and types the compiled loop is specialized for, and
the workspace's sizes. What the records do in a run is held by
``test_mutation_kills_simulate`` and ``test_mutation_kills_driver``."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import deck_belief, landing, plate_estimator, turning_points
from orbitland_viz.loop import build, exits
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.scenario import (
    Control,
    Estimation,
    G,
    InitialState,
    Noise,
    Sim,
    Task,
    Uncertainty,
)

CASE1 = ov.presets.get("paper-case1")


def _exact_types(record, types):
    """Every field of ``record`` has exactly the given Python type (numba specializes on
    them: an int where a float is expected would compile the loop again)."""
    for name, typ in zip(record._fields, types, strict=True):
        assert type(getattr(record, name)) is typ, (name, getattr(record, name))


def test_the_task_is_the_scenarios_length_step_and_end_conditions():
    s = CASE1.replace(sim=Sim(control_rate=250.0),
                      task=Task(duration=2.0, landing_altitude=0.6))
    t = build.task(s)
    assert t == (500, 1 / 250.0, G, math.radians(80.0), 0.6, False)
    _exact_types(t, (int, float, float, float, float, bool))
    assert build.task(s, stop_at_touchdown=True).stop_at_touchdown is True


def test_the_noise_table_is_seeded_per_step_with_sigma_per_coordinate():
    nz = Noise(enabled=True, sigma_translational=0.02, sigma_rotational=0.003, seed=11)
    s = CASE1.replace(noise=nz)
    out = build.noise_samples(s, 7)
    raw = np.random.default_rng(11).standard_normal((7, 12))
    sig = np.array([0.02] * 3 + [0.003] * 3 + [0.02] * 3 + [0.003] * 3)
    np.testing.assert_array_equal(out, raw * sig)
    off = build.noise_samples(CASE1.replace(noise=Noise(enabled=False)), 7)
    assert off.shape == (0, 12) and off.dtype == np.float64


@pytest.mark.parametrize("noisy,delay,want", [(False, 0.0, (0, True)), (True, 0.0, (0, False)),
                                              (False, 0.003, (3, False))])
def test_the_sensor_is_exact_only_without_noise_and_delay(noisy, delay, want):
    s = CASE1.replace(noise=Noise(enabled=noisy),
                      uncertainty=Uncertainty(measurement_delay=delay))
    m = build.measurement(s, build.noise_samples(s, 3))
    assert m == want
    _exact_types(m, (int, bool))


def test_the_design_plate_is_the_orbit_at_t0_and_the_platforms_fields(design1):
    p = build.design_plate(CASE1, design1)
    lam0, lamd0, _ = design1.orbit(0.0)
    assert p == (design1.orbit.period, design1.orbit.phase, CASE1.platform.nu,
                 CASE1.platform.amplitude, lam0, lamd0)
    _exact_types(p, (float,) * 6)


def test_the_plate_estimator_record_and_its_harmonic_phase_at_the_minimum():
    """The estimator's numbers from the plate model, typed; with harmonics along x the
    fundamental's phase at the realized orbit's minimum, ϑ_λ + ω t_min."""
    plate = build.PAPER_PLATE._replace(
        enabled=True, sample_period=0.02, r=1e-4, q_ab=2e-5, q_w=3e-6, amplitude0=0.45,
        omega0=1.3, phase0=0.2, periods=np.array([4.0, 5.0, 6.0]),
        amplitudes=np.array([0.3, 0.7]), rows=np.zeros((1, 5)))
    harm = CASE1.replace(platform=dataclasses.replace(CASE1.platform,
                                                      harmonics=((2, 0.05, 0.3),)))
    form, _ = build.shape(ov.inverse_constraint.for_platform(harm.platform))
    e = build.estimator(plate, form, harm)
    p = harm.platform
    assert e == (True, 0.02, 1e-4, 2e-5, 3e-6, 0.45, 1.3, 0.2, 1,
                 pytest.approx(p.phase + p.omega * form.t_min, abs=1e-15), 4.0, 6.0, 0.3, 0.7,
                 pytest.approx(1.0 / (harm.sim.control_rate * plate_estimator.SHAPE_SMOOTHING
                                      * p.period), rel=1e-15))
    assert e.phase_min != 0.0
    _exact_types(e, (bool,) + (float,) * 7 + (int,) + (float,) * 6)
    sine = build.estimator(plate._replace(rows=np.zeros((0, 5))), *build.shape(None)[:1],
                           CASE1)
    assert sine.harmonics == 0 and sine.phase_min == 0.0 and sine.shape_gain == 0.0
    off = build.estimator(build.PAPER_PLATE)
    assert off.enabled is False and off.harmonics == 0
    assert build.filter_size(0) == plate_estimator.STATE_SIZE
    assert build.filter_size(2) == plate_estimator.harmonic_size(2)


def test_the_plate_model_is_the_sensors_samples_first_guess_and_the_family():
    from orbitland_viz import estimation

    s = CASE1.replace(estimation=Estimation(enabled=True),
                      task=Task(duration=1.0, ramp_start=0.0, ramp_end=2.0))
    fam = estimation.design_family(s, ov.design)
    m = build.plate_model(s, fam, s.n_steps)
    samples, h = estimation.measurements(s)
    a0, t0, ph0 = estimation.first_guess(s)
    prm = plate_estimator.EstimatorParams.from_noise(s.estimation.measurement_noise, t0)
    assert m.enabled is True and m.sample_period == h
    np.testing.assert_array_equal(m.samples, samples)
    assert (m.r, m.q_ab, m.q_w) == (prm.r, prm.q_ab, prm.q_w)
    assert (m.amplitude0, m.omega0, m.phase0) == (a0, pytest.approx(2 * math.pi / t0), ph0)
    assert m.periods is fam.periods and m.amplitudes is fam.amplitudes
    assert m.tables is fam.tables
    assert m.estimate_out.shape == (s.n_steps + 1, 3) and np.all(np.isnan(m.estimate_out))
    assert m.rows.shape == (0, 5)
    off = build.disabled_plate_model()
    assert off.enabled is False and off.samples.shape == (0,)
    assert off.estimate_out.shape == (0, 3) and off.tables.ndim == 4


def test_the_paper_shape_is_not_general_and_has_one_coefficient_per_row():
    shape, series = build.shape(None)
    assert shape.general is False and series.shape == (7, 1) and not np.any(series)
    assert shape.lengths == (1,) * 7 and (shape.alpha, shape.beta) == (1.0, 1.0)


def test_the_phase_lock_is_the_scenarios_in_si_units_and_off_for_the_paper():
    off = build.phase_lock(CASE1)
    assert off.enabled is False and off.dwell_steps == 0
    _exact_types(off, (bool,) + (float,) * 4 + (int,) + (float,) * 10)
    s = CASE1.replace(control=Control(landing="phase-locked"))
    dt = 1.0 / s.sim.control_rate
    p = landing.PhaseLockParams.from_scenario(s)
    lock = build.phase_lock(s)
    assert lock == (True, p.gain, p.eps_max, p.eps_keep(dt), p.tolerance, p.dwell_steps(dt),
                    p.energy_tolerance, p.energy_bound, p.lock_keep(dt), p.ki_dt(dt),
                    math.radians(landing.INTEGRAL_BAND_DEG), landing.INTEGRAL_LIMIT,
                    p.hold_altitude, landing.UNLOCK_FACTOR, 0.0, 0.0)
    _exact_types(lock, (bool,) + (float,) * 4 + (int,) + (float,) * 10)


@pytest.mark.parametrize("harmonics,period,amplitude",
                         [(((8, 0.0046, math.pi / 2),), 5.0, 0.5),
                          (((2, 0.005, 0.3),), 5.0, 0.5),
                          (((2, 0.004, 0.3),), 2.5, 0.2)])
def test_on_a_flattened_orbit_the_lock_filters_eps_slower_and_times_the_touchdown(
        harmonics, period, amplitude):
    """docs/harmonics.md §6: τ_ε = τ₀ + flat·max(0.5 T − τ₀, 0), flat = (1 − κ)/(1 −
    κ_min) clipped to [0, 1]; the touchdown band and the pull-in's wrap band on; the
    altitude feed-forward on. A zero-amplitude row keeps the sine's lock."""
    p = dataclasses.replace(CASE1.platform, harmonics=harmonics, period=period,
                            amplitude=amplitude)
    s = CASE1.replace(platform=p, control=Control(landing="phase-locked"))
    dt = 1.0 / s.sim.control_rate
    kappa = turning_points.sharpness(p.amplitude, p.period, p.phase, p.harmonics)
    assert kappa < 1.0
    flat = min(max((1 - kappa) / (1 - turning_points.MIN_SHARPNESS), 0.0), 1.0)
    tau = landing.EPS_FILTER_TIME + flat * max(0.5 * p.period - landing.EPS_FILTER_TIME, 0.0)
    lock = build.phase_lock(s)
    assert lock.eps_keep == pytest.approx(math.exp(-dt / tau), rel=1e-15)
    assert lock.eps_keep > landing.PhaseLockParams.from_scenario(s).eps_keep(dt)
    assert lock.touchdown_height == exits.TOUCHDOWN_BAND
    assert lock.wrap_band == pytest.approx(math.pi / 4)
    assert build.controller(s).feedforward is True
    zero = CASE1.replace(platform=dataclasses.replace(p, harmonics=((8, 0.0, 0.0),)),
                         control=Control(landing="phase-locked"))
    assert build.shaped_orbit_lock(zero) is False
    assert build.phase_lock(zero).wrap_band == 0.0
    assert build.shaped_orbit_lock(s.replace(control=Control())) is False


def test_the_plan_descends_at_the_ramps_rate():
    plan = build.plan(Task(start_altitude=2.0, landing_altitude=0.5, ramp_start=4.0,
                           ramp_end=10.0))
    assert plan == (2.0, 0.5, 4.0, 10.0, -0.25, 0.25)


def test_the_lateral_axis_the_observer_and_the_controller_from_the_scenario():
    p = dataclasses.replace(CASE1.platform, amplitude_y=0.2, phase_y=0.3,
                            harmonics_y=((2, 0.03, 0.1), (3, 0.01, -0.2)))
    s = CASE1.replace(platform=p, control=Control(lateral="stabilized", family="pitch",
                                                  disturbance_observer=3.0, schedule="phase"))
    fam = ov.constraints.family("pitch")
    ax = build.lateral_axis(s)
    assert ax[:6] == (True, fam.lateral_index, fam.lateral_sign * G, 0.2, 0.3, True)
    assert ax.estimated is False
    np.testing.assert_array_equal(build.lateral_rows(s), [[2, 0.03, 0.1], [3, 0.01, -0.2]])
    assert build.lateral_rows(CASE1).shape == (0, 3)
    dob = build.disturbance_observer(s)
    assert dob == (6.0, 9.0, 0.5 * G)
    assert build.disturbance_observer(CASE1) == (0.0, 0.0, 0.0)
    c = build.controller(s)
    gamma = np.array(s.gains.gamma)
    assert c.mass == s.vehicle.mass and c.tilt == fam.tilt_index
    np.testing.assert_allclose(c.gamma_inv, 1 / gamma, rtol=1e-15)
    assert c.ref_angles == tuple(fam.rest_angles)
    assert c.feedforward is False and c.phase_schedule is True
    assert c.lateral == ax and c.observer == dob
    assert build.controller(CASE1).phase_schedule is False
    assert build.controller(CASE1.replace(control=Control(altitude_feedforward=True))
                            ).feedforward is True


def test_the_plants_errors_are_the_uncertainty_fields():
    un = Uncertainty(mass_error=0.1, inertia_error=-0.2, thrust_gain_error=0.05,
                     wind_mean=(1.0, -0.5, 0.2), wind_gust_intensity=0.5, gust_seed=3,
                     drag_coefficient=0.3, measurement_delay=0.002)
    s = CASE1.replace(uncertainty=un, task=Task(duration=0.05), sim=Sim(plant="rigid_body"))
    err = build.plant_errors(s)
    assert (err.mass_scale, err.inertia_scale, err.thrust_scale) == (1.1, 0.8, 1.05)
    assert err.drag == 0.3 and err.delay_steps == 2
    gusts = ov.dryden.gusts(51, 1e-3, 0.5, (1.0, -0.5, 0.2), s.task.start_altitude, 3)
    np.testing.assert_allclose(err.wind, gusts + np.array([1.0, -0.5, 0.2]), rtol=0,
                               atol=1e-15)
    body, wind = build.plant(s)
    m = s.vehicle.mass * 1.1
    jx, jy, jz = s.vehicle.inertia
    assert body == (True, pytest.approx(m), 1.05, jx, jy, jz, pytest.approx(0.8 * jx),
                    pytest.approx(0.8 * jy), pytest.approx(0.8 * jz), pytest.approx(0.3 / m),
                    True)
    np.testing.assert_array_equal(wind, err.wind)
    calm, calm_wind = build.plant(CASE1)
    assert calm[0] is False and calm.windy is False and calm_wind.shape == (0, 3)
    assert calm.drag_rate == 0.0 and calm.mass == CASE1.vehicle.mass


def test_the_deck_record_flags_what_the_deck_does():
    still, table = build.deck_heave(CASE1)
    assert tuple(still) == (False, False, False, False, False) and table.shape[0] == 0
    heave = CASE1.replace(platform=dataclasses.replace(CASE1.platform, amplitude_z=0.1),
                          control=Control(landing="phase-locked"))
    deck, table = build.deck_heave(heave)
    assert tuple(deck) == (True, True, False, False, True)
    np.testing.assert_array_equal(table, deck_belief.table(heave))
    paper = heave.replace(control=Control())
    assert tuple(build.deck_heave(paper)[0]) == (True, False, False, False, True)
    sea = CASE1.replace(sea=ov.scenario.Sea(enabled=True),
                        control=Control(landing="phase-locked"))
    assert tuple(build.deck_heave(sea)[0]) == (True, True, True, True, False)
    # a run of one step: the heave's table has its one row
    one = heave.replace(task=Task(duration=1e-4))
    assert one.n_steps == 0 and build.deck_heave(one)[0].enabled is True
    rolling = CASE1.replace(platform=dataclasses.replace(CASE1.platform, roll_amplitude=0.05),
                            task=dataclasses.replace(CASE1.task, plate_size=3.0))
    assert build.deck_heave(rolling)[0].tilted is True
    np.testing.assert_array_equal(build.deck_surface(rolling), deck_belief.surface(rolling))


def test_the_workspace_is_sized_from_the_records(design1):
    s = CASE1.replace(uncertainty=Uncertainty(measurement_delay=0.003),
                      task=Task(duration=0.01))
    rec = build.records(s, design1)
    w = build.workspace(rec, 9)
    n_rows = design1.gain_table.shape[1] // 2
    shapes = ((12,), (12,), (9,), (4,), (n_rows,), (n_rows,), (4, 12), (3,), (3,), (4, 2),
              (4, 12), (12,), (plate_estimator.STATE_SIZE,), (cs.MAX_TERMS,))
    assert tuple(a.shape for a in w) == shapes
    np.testing.assert_array_equal(w.shape_offsets, 0.0)     # the flown shape starts at the guess
    assert rec.task.n_steps == 10 and rec.sensor.delay_steps == 3
    assert rec.table is design1.gain_table and rec.noise.shape == (0, 12)
    assert rec.estimator.enabled is False and rec.shape.general is False
    assert rec.lateral_belief.shape[0] == 0 and rec.lateral_rows.shape == (0, 3)
    stop = build.records(s, design1, stop_at_touchdown=True)
    assert stop.task.stop_at_touchdown is True


def test_a_start_value_is_not_needed_by_the_records():
    """The records of a run do not depend on the initial state (it goes to the loop
    beside them): the same records for two starts."""
    a = build.records(CASE1, ov.design(CASE1))
    b = build.records(CASE1.replace(initial_state=InitialState(x=0.3)), ov.design(CASE1))
    assert a.task == b.task and a.design == b.design and a.controller == b.controller


def test_the_records_carry_every_array_of_a_run_with_everything_on():
    """A noisy, windy run over a heaving, rolling deck with the lateral axis and the
    estimated plate: each array of the records is the one its maker gives for the
    scenario (the noise of n_steps + 1 steps, the gusts, the deck's belief and surface
    tables, the sideways rows and belief, the plate model's own arrays), and the flags
    say so; by default a run does not stop at touchdown."""
    from orbitland_viz import estimation, lateral_belief

    p = dataclasses.replace(CASE1.platform, amplitude_z=0.1, roll_amplitude=0.03,
                            amplitude_y=0.2, harmonics_y=((2, 0.03, 0.1),))
    s = CASE1.replace(platform=p, task=Task(duration=0.05, plate_size=3.0),
                      noise=Noise(enabled=True, seed=5), estimation=Estimation(enabled=True),
                      control=Control(lateral="stabilized"),
                      uncertainty=Uncertainty(wind_mean=(0.5, 0.0, 0.0),
                                              wind_gust_intensity=0.3, gust_seed=2))
    d = ov.design(s)
    plate = build.plate_model(s, estimation.design_family(s, ov.design), s.n_steps)
    rec = build.records(s, d, plate)
    n = s.n_steps + 1
    assert rec.task.stop_at_touchdown is False and rec.task.n_steps == 50
    np.testing.assert_array_equal(rec.noise, build.noise_samples(s, n))
    assert rec.noise.shape == (n, 12) and rec.sensor.exact is False
    np.testing.assert_array_equal(rec.wind, build.plant_errors(s).wind)
    assert rec.plant.windy is True
    np.testing.assert_array_equal(rec.deck_table, deck_belief.table(s))
    np.testing.assert_array_equal(rec.deck_surface, deck_belief.surface(s))
    assert rec.deck_table.shape[0] == n and rec.deck_surface.shape[0] == n
    assert rec.deck.enabled is True and rec.deck.tilted is True
    np.testing.assert_array_equal(rec.lateral_rows, [[2, 0.03, 0.1]])
    np.testing.assert_array_equal(rec.lateral_belief, lateral_belief.table(s))
    assert rec.lateral_belief.shape[0] == n and rec.controller.lateral.estimated is True
    for name in ("samples", "rows", "periods", "amplitudes", "tables", "estimate_out"):
        want = getattr(plate, name)
        got = getattr(rec, "plate_rows" if name == "rows" else name)
        assert got is want, name
    assert rec.estimator == build.estimator(plate, rec.shape, s)
    assert rec.design == build.design_plate(s, d) and rec.table is d.gain_table
    assert rec.lock == build.phase_lock(s) and rec.plan == build.plan(s.task)
    np.testing.assert_array_equal(rec.series, build.shape(None)[1])


def test_an_estimated_plate_with_harmonics_gets_its_phase_at_the_minimum_and_its_filter():
    """records() hands the constraint and the scenario to the estimator (the fundamental's
    phase at the realized orbit's minimum, ϑ_λ + ω t_min) and the workspace sizes the
    filter for the harmonics (plate_estimator.harmonic_size)."""
    p = dataclasses.replace(CASE1.platform, harmonics=((2, 0.05, 0.3),))
    s = CASE1.replace(platform=p, task=Task(duration=0.01))
    d = ov.design(s)
    plate = build.PAPER_PLATE._replace(enabled=True, rows=np.zeros((1, 5)),
                                       estimate_out=np.zeros((s.n_steps + 1, 3)))
    rec = build.records(s, d, plate)
    assert rec.shape.general is True
    assert rec.estimator.harmonics == 1
    assert rec.estimator.phase_min == pytest.approx(p.phase + p.omega * rec.shape.t_min,
                                                    abs=1e-15)
    assert rec.estimator.phase_min != 0.0
    w = build.workspace(rec, 9)
    assert w.filter.shape == (plate_estimator.harmonic_size(1),)


def test_the_plate_model_of_a_plate_with_harmonics_holds_the_design_shape_rows():
    """Each harmonic row (k, A_k, ϑ_k) of ``platform.harmonics`` with its shape against the
    fundamental, ρ_k (cos χ_k, sin χ_k), ρ_k = A_k/A_λ, χ_k = ϑ_k − kϑ_λ (what
    plate_estimator.shape_offsets reads)."""
    from orbitland_viz import estimation

    p = dataclasses.replace(CASE1.platform, harmonics=((2, 0.05, 0.3),))
    s = CASE1.replace(platform=p, estimation=Estimation(enabled=True),
                      task=Task(duration=0.01))
    m = build.plate_model(s, estimation.design_family(s, ov.design), s.n_steps)
    rho, chi = 0.05 / p.amplitude, 0.3 - 2 * p.phase
    np.testing.assert_allclose(m.rows, [[2, 0.05, 0.3, rho * math.cos(chi),
                                         rho * math.sin(chi)]], rtol=0, atol=1e-15)
