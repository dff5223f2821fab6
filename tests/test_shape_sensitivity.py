"""Flying the estimated shape of x's harmonics (issue 28; docs/estimation.md, "Flying the
estimated shape"): the first-order constraint of a plate whose shape is offset by δc from
the designed one is the inverse design made afresh for that plate, to O(|δc|²); zero
offsets fly the designed constraint bit for bit; the sensor sees the harmonics; and the
closed loop, designed for a shape 50 % off, lands on the true one where the constraint
of the guessed shape misses."""

from __future__ import annotations

import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import deck_motion, estimation, inverse_constraint, plate_motion, plate_shape
from orbitland_viz.loop import build
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.scenario import G, Platform, ScenarioError

#: a harmonic in phase with the fundamental's turning points (a symmetric plate) and one
#: that is not (the inverse design is then a compromise between the two branches)
SYMMETRIC = ((3, 0.05, 3 * math.pi / 4 + math.pi),)
ASYMMETRIC = ((2, 0.075, 0.3),)


def _fresh(p: Platform, coords: np.ndarray):
    rows = plate_shape.harmonics_of(p.amplitude, p.phase, [k for k, _, _ in p.harmonics], coords)
    return build.shape(inverse_constraint.realize(p.amplitude, p.period, p.phase, rows))


def _errors(p: Platform, direction: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """(first-order, zeroth-order) largest errors against the inverse design of the plate
    offset by size·direction: s, s′, h, q over the orbit; centre, radius, t_min; the
    vehicle's orbital phase and time τ; the plate's orbital angle."""
    form, series = build.estimated_shape(p)
    c0 = plate_shape.coordinates(p.amplitude, p.phase, p.harmonics)
    dc = np.zeros(cs.MAX_TERMS)
    dc[:c0.size] = size * direction
    flown = cs.flown(form, series, dc, 1.0, 1.0)
    fresh, fresh_series = _fresh(p, c0 + size * direction)
    out = []
    for sh in (flown, form):
        err = np.zeros(10)
        for x in np.linspace(fresh.centre - 0.9 * fresh.radius,
                             fresh.centre + 0.9 * fresh.radius, 37):
            a, b = cs.at(sh, series, x), cs.at(fresh, fresh_series, x)
            err[:4] = np.maximum(err[:4], np.abs(np.array([a.s - b.s, a.ds - b.ds,
                                                           a.h - b.h, a.q - b.q])))
            va = cs.vehicle_phase(sh, series, a, x, 0.2, 1.0)
            vb = cs.vehicle_phase(fresh, fresh_series, b, x, 0.2, 1.0)
            err[7:9] = np.maximum(err[7:9], np.abs(np.subtract(va, vb)))
        err[4:7] = np.abs([sh.centre - fresh.centre, sh.radius - fresh.radius,
                           sh.t_min - fresh.t_min])
        for arg in np.linspace(-3.0, 3.0, 13):
            err[9] = max(err[9], abs(cs.orbit_angle(sh, series, arg)
                                     - cs.orbit_angle(fresh, fresh_series, arg)))
        out.append(err)
    return out[0], out[1]


@pytest.mark.parametrize("rows, direction", [
    (SYMMETRIC, np.array([1.0, 0.0])),           # the harmonic's ratio grows
    (SYMMETRIC, np.array([0.6, 0.8])),           # and turns out of phase
    (ASYMMETRIC, np.array([0.3, -0.95])),        # (0.3, −0.95): along c itself
], ids=["symmetric-ratio", "symmetric-oblique", "asymmetric-ratio"])
def test_the_first_order_shape_is_the_inverse_design_of_the_offset_plate(rows, direction):
    """Against inverse designs made afresh for the plate whose shape is offset by δc: the
    first order's error falls at least 3x when δc halves (second order: 4x; the round-off
    of the designs' fits keeps some of it), and at |δc| = 0.005 it is at most a quarter of
    flying the designed shape unchanged, on every row the loop reads that moves at first
    order."""
    p = Platform(harmonics=rows)
    direction = direction / np.linalg.norm(direction)
    big, _ = _errors(p, direction, 0.01)
    small, zero_small = _errors(p, direction, 0.005)
    moved = zero_small > 1e-6                    # what the offset changes at first order
    assert moved[:4].all()                       # s, s′, h, q always move
    assert np.all(small[moved] <= big[moved] / 3.0 + 1e-12)    # (linear: round-off)
    assert np.all(small[moved] <= 0.25 * zero_small[moved])


def test_a_time_reversed_offset_moves_the_symmetric_plate_at_second_order_only():
    """On a symmetric plate (χ = π) the out-of-phase coordinate turns into its mirror
    image under time reversal, and the inverse design averages the two branches: s, s′,
    h and q do not move at first order (their sensitivity is zero) and flying them
    unchanged errs by O(δc²); only the timing (t_min, τ, θ) moves at first order."""
    p = Platform(harmonics=SYMMETRIC)
    form, series = build.estimated_shape(p)
    block, nx = form.x_panels + form.angle_panels + 1, form.x_panels
    x_cos = series[form.sens_row0:form.sens_row0 + nx]
    x_sin = series[form.sens_row0 + block:form.sens_row0 + block + nx]
    assert np.max(np.abs(x_sin)) < 1e-6 * np.max(np.abs(x_cos))
    t_min_row = series[form.sens_row0 + 2 * block - 1]
    assert abs(t_min_row[cs.T_MIN]) > 0.1
    _, zero_big = _errors(p, np.array([0.0, 1.0]), 0.01)
    _, zero_small = _errors(p, np.array([0.0, 1.0]), 0.005)
    assert np.all(zero_small[:4] <= zero_big[:4] / 3.0)          # second order


def test_zero_offsets_fly_the_designed_constraint_bit_for_bit():
    p = Platform(harmonics=ASYMMETRIC)
    form, series = build.estimated_shape(p)
    base, base_series = build.shape(inverse_constraint.for_platform(p))
    assert form.terms == 2 and form.sens_row0 == base_series.shape[0]
    np.testing.assert_array_equal(series[:base_series.shape[0]], base_series)
    flown = cs.flown(form, series, np.zeros(cs.MAX_TERMS), 1.3, 0.8)
    plain = cs.scaled(base, 1.3, 0.8)
    assert flown._replace(terms=0, sens_row0=0) == plain
    for x in np.linspace(-0.9, 0.9, 19):
        a, b = cs.at(flown, series, x), cs.at(plain, base_series, x)
        assert a == b
        assert cs.tilt_terms(flown, a, 1.1, G) == cs.tilt_terms(plain, b, 1.1, G)
        assert (cs.vehicle_phase(flown, series, a, x, 0.3, 1.1)
                == cs.vehicle_phase(plain, base_series, b, x, 0.3, 1.1))
    assert cs.orbit_angle(flown, series, 1.7) == cs.orbit_angle(plain, base_series, 1.7)


def test_the_plate_sensor_sees_the_harmonics():
    """The x sensor samples the deck's true x, harmonics included (it once sampled the
    fundamental alone, and the filter then estimated each harmonic near zero)."""
    s = ov.Scenario(platform=Platform(harmonics=SYMMETRIC, period_rate=0.01),
                    task=ov.Task(duration=20.0),
                    estimation=ov.Estimation(enabled=True, measurement_noise=0.0))
    y, h = estimation.measurements(s)
    t = np.arange(y.size) * h
    np.testing.assert_array_equal(y, deck_motion.true_x(s, t).position)
    fundamental, _ = plate_motion.position(s.platform, t)
    assert np.max(np.abs(y - fundamental)) > 0.9 * SYMMETRIC[0][1]


def _scenario(error: float) -> ov.Scenario:
    return ov.Scenario(platform=Platform(harmonics=SYMMETRIC, period_rate=0.01),
                       control=ov.Control(landing="phase-locked"),
                       task=ov.Task(duration=50.0),
                       estimation=ov.Estimation(enabled=True, initial_harmonics_error=error))


def _tracking(run) -> float:
    """RMS of x − λ*(t) from 15 s (locked) to half a second before touchdown, m."""
    lam = deck_motion.true_x(run.scenario, run.t).position
    w = (run.t > 15.0) & (run.t < run.metrics.touchdown.time - 0.5)
    return float(np.sqrt(np.mean((run.state[w, 0] - lam[w]) ** 2)))


@pytest.mark.parametrize("error", [-0.5, 0.5])
def test_phase_locked_flies_the_shape_it_estimates_not_the_one_it_guessed(monkeypatch,
                                                                          error):
    """A_3 = 10 % of A_λ, the period drifting 0.01 s/s, the controller's guess of the
    harmonic 50 % off (its constraint designed for that shape): flying the estimated shape
    it tracks the plate within 1 cm RMS and lands within 0.8 cm of the centre; the guessed
    shape's constraint (the offsets' sensitivities dropped) tracks 1.5 cm RMS or worse and
    lands more than 1.2 cm off. The family is coarsened to 2 × 2 as in
    tests/test_deck_harmonic_estimation.py."""
    monkeypatch.setattr(estimation, "FAMILY_PERIOD_STEP", 0.25)
    monkeypatch.setattr(estimation, "FAMILY_AMPLITUDE_STEP", 1.0)
    s = _scenario(error)
    flown = ov.run(s)
    family = estimation.design_family(s, ov.design)
    rec = build.records(s, ov.design(s), build.plate_model(s, family, s.n_steps))
    assert rec.shape.terms == 2                  # the constraint's and the gains' offsets
    assert rec.shape_gains.shape[0] == 2
    np.testing.assert_array_equal(rec.shape_gains, family.shape_tables)
    orig = build.flown_constraint

    def guessed(scenario, plate):
        form, series = orig(scenario, plate)
        return form._replace(terms=0), series

    monkeypatch.setattr(build, "flown_constraint", guessed)
    fixed = ov.run(s)
    a, b = flown.metrics.touchdown, fixed.metrics.touchdown
    assert a.landed and abs(a.offset_x) < 0.008 and _tracking(flown) < 0.010
    assert abs(b.offset_x) > 0.012 and _tracking(fixed) > 0.015


def test_the_guessed_shape_must_be_one_the_controller_can_design_for():
    """A guess that grows a harmonic past the one-maximum limit (A_3 = 0.105 m at ϑ_3 = π
    flies, 0.1125 m has three maxima a period) is refused by the field that makes it, with
    the plate's own reason; the same error without estimation, or on a sine, is inert."""
    rows = ((3, 0.075, math.pi),)
    Platform(harmonics=((3, 0.075 * 1.4, math.pi),))            # a 40 % larger guess flies
    with pytest.raises(ScenarioError):
        Platform(harmonics=((3, 0.075 * 1.5, math.pi),))
    plate = Platform(harmonics=rows)
    ov.Scenario(platform=plate,
                estimation=ov.Estimation(enabled=True, initial_harmonics_error=0.4))
    with pytest.raises(ScenarioError) as e:
        ov.Scenario(platform=plate,
                    estimation=ov.Estimation(enabled=True, initial_harmonics_error=0.5))
    assert e.value.path == "estimation.initial_harmonics_error" and e.value.value == 0.5
    assert "guessed shape" in str(e.value) and "3 maxima" in str(e.value)
    ov.Scenario(platform=plate, estimation=ov.Estimation(initial_harmonics_error=0.5))
    ov.Scenario(estimation=ov.Estimation(enabled=True, initial_harmonics_error=0.5))


def test_the_gains_follow_the_shape_to_first_order():
    """estimation.shape_gain_tables against designs made afresh for the offset shape (the
    asymmetric plate, δc along c): R0 + Σ δc_j ∂R/∂c_j errs at second order (≥ 3x less when
    δc halves) and at |δc| = 0.005 by at most a tenth of the designed gains' own error."""
    s = ov.Scenario(platform=Platform(harmonics=ASYMMETRIC),
                    control=ov.Control(landing="phase-locked"),
                    estimation=ov.Estimation(enabled=True))
    sens = estimation.shape_gain_tables(s, ov.design)
    r0 = ov.design(s).gain_table
    assert sens.shape == (2, *r0.shape)
    p = s.platform
    c0 = plate_shape.coordinates(p.amplitude, p.phase, p.harmonics)
    n = r0.shape[1] // 2                     # the rows (then their time derivatives)
    scale = np.max(np.abs(r0[:, :n]))
    errors = {}
    for size in (0.01, 0.005):
        d = size * c0 / np.linalg.norm(c0)
        rows = plate_shape.harmonics_of(p.amplitude, p.phase, [2], c0 + d)
        fresh = ov.design(s.replace(platform=Platform(harmonics=rows))).gain_table
        first = r0 + np.tensordot(d, sens, 1)
        errors[size] = (np.max(np.abs(first - fresh)[:, :n]) / scale,
                        np.max(np.abs(r0 - fresh)[:, :n]) / scale)
    assert errors[0.005][0] <= errors[0.01][0] / 3.0
    assert errors[0.005][0] <= 0.1 * errors[0.005][1]
    assert estimation.shape_gain_tables(ov.Scenario(estimation=ov.Estimation(enabled=True)),
                                        ov.design).shape[0] == 0


def test_the_family_read_adds_the_gains_shape_derivative_at_the_offsets():
    """modified_lqr.family_rows: zero offsets read the (T, A) family bit for bit; offsets δc
    add Σ δc_j times the derivative table read at the same orbit fraction over the start
    period (gain_rows)."""
    from orbitland_viz.loop import modified_lqr

    rng = np.random.default_rng(3)
    n, ncol = 16, 5
    periods, amps = np.array([4.0, 5.0]), np.array([0.3, 0.6])
    tables = rng.standard_normal((2, 2, n, 2 * ncol))
    derivs = rng.standard_normal((2, n, 2 * ncol))
    none = np.zeros((0, 1, 1))
    out, tmp = np.zeros(ncol), np.zeros(ncol)
    base = np.zeros(ncol)
    modified_lqr.family_rows(periods, amps, tables, none, np.zeros(cs.MAX_TERMS), 4.6, 0.37,
                             4.4, 0.5, base, tmp)
    modified_lqr.family_rows(periods, amps, tables, derivs, np.zeros(cs.MAX_TERMS), 4.6,
                             0.37, 4.4, 0.5, out, tmp)
    np.testing.assert_array_equal(out, base)
    offsets = np.zeros(cs.MAX_TERMS)
    offsets[:2] = (0.02, -0.03)
    modified_lqr.family_rows(periods, amps, tables, derivs, offsets, 4.6, 0.37, 4.4, 0.5,
                             out, tmp)
    want = base.copy()
    for k in range(2):
        modified_lqr.gain_rows(derivs[k], 0.37 * 4.6, 4.6, tmp)
        want = want + offsets[k] * tmp
    np.testing.assert_allclose(out, want, rtol=1e-14, atol=1e-15)
    assert not np.allclose(out, base)


def test_the_guessed_shape_must_keep_the_phase_locks_tilt_margin():
    """The guessed plate is checked as a whole scenario: a second harmonic the phase lock
    can modulate (A_2 = 0.065 m, T = 2.5 s) but whose guess 1.5x as large would tilt past
    30° at ε_max is refused by the shape error's field, naming the lock's limit."""
    plate = Platform(period=2.5, amplitude=0.4, harmonics=((2, 0.065, 1.0),))
    locked = ov.Control(landing="phase-locked")
    ov.Scenario(platform=plate, control=locked,
                estimation=ov.Estimation(enabled=True))
    with pytest.raises(ScenarioError) as e:
        ov.Scenario(platform=plate, control=locked,
                    estimation=ov.Estimation(enabled=True, initial_harmonics_error=0.5))
    assert e.value.path == "estimation.initial_harmonics_error"
    assert "control.lock_max_modulation" in str(e.value) and "30°" in str(e.value)
