"""``control.disturbance_observer``: integral action against the plant's errors in the
compiled loop (docs/robustness.md). Known answers: a steady wind's drag moves the orbit's
centre without it and not with it; a mass error leaves the closed-form steady altitude
error of the LQR's altitude loop without it and none with it; off, nothing changes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz.loop import build
from orbitland_viz.metrics import touchdown
from orbitland_viz.scenario import G, Scenario, ScenarioError, Uncertainty
from orbitland_viz.simulate import simulate, simulate_reference

OMEGA_O = 30.0      # rad/s, the setting docs/robustness.md measures


def _with(s: Scenario, observer: float = 0.0, duration: float | None = None, **un
          ) -> Scenario:
    s = s.replace(control=dataclasses.replace(s.control, disturbance_observer=observer),
                  uncertainty=Uncertainty(**un))
    if duration is not None:
        s = s.replace(task=dataclasses.replace(s.task, duration=duration))
    return s


@pytest.fixture(scope="module")
def design1(case1):
    return ov.design(case1)


def test_steady_wind_centres_the_orbit_only_with_the_observer(case1, design1):
    """Phase-locked (the phase loop takes up the small change of the orbit's frequency the
    observer's lag leaves). ẍ = −gνx − k(ẋ − w) on the constraint: the drag's mean k·w
    (k = c_d/m) moves the orbit's centre to k·w/(gν) = 15 cm for 1 m/s (the energy loop
    of (22) takes part of it back). With the observer d̂_x → k·w is cancelled through the
    tilt: the centre is on the plate, and the mean roll over whole periods is the force
    balance atan(k·w/g)."""
    w, T = 1.0, case1.platform.period
    k = case1.uncertainty.drag_coefficient / case1.vehicle.mass
    closed_form = k * w / (G * case1.platform.nu)
    last = None
    for obs in (0.0, OMEGA_O):
        s = _with(case1.with_values("control.landing", "phase-locked"), obs, duration=40.0,
                  wind_mean=(w, 0.0, 0.0))
        tr = simulate(s, design1)
        assert tr.status == "ok"
        tail = tr.t >= tr.t[-1] - 4 * T          # four whole periods
        centre = tr.state[tail, 0].mean()
        roll = tr.state[tail, 3].mean()
        if obs == 0.0:
            assert 0.4 * closed_form < centre < 1.05 * closed_form, centre
            last = centre
        else:
            # measured 4 mm against 92 mm without (the observer's lag on the drag's
            # velocity part leaves a little)
            assert abs(centre) < 0.04 * closed_form, (centre, last)
            assert roll == pytest.approx(math.atan(k * w / G), rel=0.03)


def test_steady_crosswind_is_cancelled_in_y_with_the_lateral_axis(case1):
    """The same in y (issue 33): a steady wind across the plate's motion, with
    ``control.lateral = "stabilized"``, pushes the held y = 0 off by the drag's mean k·w
    over the lateral loop's stiffness (measured 16 cm for 1 m/s) without the observer; with
    it d̂_y cancels the drag through the pitch, y stays on the plate's centre line and the
    mean pitch is the force balance atan(k·w/g). The x motion is not disturbed."""
    w = 1.0
    base = case1.with_values("control.landing", "phase-locked").with_values(
        "control.lateral", "stabilized")
    dsg = ov.design(base)
    k = base.uncertainty.drag_coefficient / base.vehicle.mass
    offsets = {}
    for obs in (0.0, OMEGA_O):
        s = _with(base, obs, duration=40.0, wind_mean=(0.0, w, 0.0))
        tr = simulate(s, dsg)
        assert tr.status == "ok"
        tail = tr.t >= tr.t[-1] - 4 * base.platform.period
        offsets[obs] = tr.state[tail, 1].mean()
        if obs:
            assert tr.state[tail, 4].mean() == pytest.approx(math.atan(k * w / G), rel=0.01)
            assert abs(tr.state[tail, 0].mean()) < 1e-3      # x: the orbit still centred
    assert offsets[0.0] > 0.05
    assert abs(offsets[OMEGA_O]) < 0.01 * offsets[0.0], offsets


def test_mass_error_altitude_offset_goes_to_zero(case1, design1):
    """Before the ramp (z* held), the LQR's altitude loop ÿ1 = −k_p y1 − k_d ẏ1 with the
    plant's thrust-to-mass ratio r = (1 + e_u)/(1 + e_m) settles at
    y1 = (1 − r) g / (r k_p), k_p = R[ẏ1, y1]/γ1 (1.26 cm for e_m = −10 %); the observer
    removes it."""
    e_m = -0.1
    r = 1.0 / (1.0 + e_m)
    R = design1.riccati(np.linspace(0.0, design1.orbit.period, 64, endpoint=False))
    k_p = R[:, 5, 1].mean() / case1.gains.gamma[0]
    closed_form = (1.0 - r) * G / (r * k_p)
    for obs in (0.0, OMEGA_O):
        s = _with(case1, obs, duration=5.0, mass_error=e_m)
        tr = simulate(s, design1)
        tail = tr.t >= 3.0
        y1 = (tr.state[tail, 2] - tr.z_ref[tail]).mean()
        if obs == 0.0:
            assert y1 == pytest.approx(closed_form, rel=0.03)
        else:
            assert abs(y1) < 0.01 * abs(closed_form), (y1, closed_form)


def test_thrust_gain_error_alone_is_removed_too(case1, design1):
    s = _with(case1, OMEGA_O, duration=5.0, thrust_gain_error=0.05)
    tr = simulate(s, design1)
    tail = tr.t >= 3.0
    assert abs((tr.state[tail, 2] - tr.z_ref[tail]).mean()) < 1e-4


def test_off_by_default_and_nothing_runs(case1, design1):
    """The default runs none of it: the loop's record is the no-observer one and a run
    with the field at 0 is bit for bit the default run (the golden paper-case tests hold
    the numbers)."""
    assert Scenario().control.disturbance_observer == 0.0
    assert build.controller(case1).observer.l2 == 0.0
    a = simulate(_with(case1, duration=5.0), design1)
    b = simulate(case1.replace(task=dataclasses.replace(case1.task, duration=5.0)), design1)
    assert np.array_equal(a.state, b.state) and np.array_equal(a.inputs, b.inputs)


def test_without_errors_the_observer_changes_the_paper_case_little(case1, design1):
    """The model is exact, so d̂ stays near 0 (the integration's own error): the paper's
    case 1 lands as it does without it."""
    s0 = _with(case1)
    s1 = _with(case1, OMEGA_O)
    t0, t1 = simulate(s0, design1), simulate(s1, design1)
    assert t1.status == "ok"
    # measured 1.3 mm at most over the 60 s (the one-step prediction holds the thrust
    # direction of the step's start: d̂ is that small error, not zero)
    assert np.abs(t1.state[:, :3] - t0.state[:, :3]).max() < 2e-3
    td0, td1 = touchdown(s0, t0.t, t0.state), touchdown(s1, t1.t, t1.state)
    assert td1 is not None and td1.landed
    assert abs(td1.time - td0.time) < 0.05


def test_the_documented_setting_lands_in_the_target_wind():
    """Three draws of the target's spread (docs/robustness.md): phase-locked, lateral
    stabilized, ω_o = 30 rad/s lands each; without the observer none lands."""
    base = ov.presets.get("paper-case1")
    ctl = dataclasses.replace(base.control, landing="phase-locked", lateral="stabilized")
    base = base.replace(control=ctl, sim=dataclasses.replace(base.sim, plant="rigid_body"))
    dsg = ov.design(base)
    for seed, (e_m, e_j, e_u) in enumerate([(0.1, -0.2, -0.05), (-0.1, 0.2, 0.05),
                                            (0.05, 0.1, 0.0)]):
        un = dict(mass_error=e_m, inertia_error=e_j, thrust_gain_error=e_u,
                  wind_mean=(1.0, 0.0, 0.0), wind_gust_intensity=0.5, gust_seed=seed,
                  measurement_delay=0.01)
        for obs, lands in ((OMEGA_O, True), (0.0, False)):
            s = _with(base, obs, **un)
            tr = simulate(s, dsg)
            td = touchdown(s, tr.t, tr.state)
            assert (td is not None and td.landed) == lands, (seed, obs)


@pytest.mark.parametrize("value", [0.49, -1.0, 50.01, 1e9])
def test_out_of_range_is_refused_naming_the_field(value):
    with pytest.raises(ScenarioError) as err:
        ov.Control(disturbance_observer=value)
    assert err.value.path == "control.disturbance_observer"
    assert "0 (off) or a number in [0.5, 50]" in str(err.value)


@pytest.mark.parametrize("value", [0.0, 0.5, 30.0, 50.0])
def test_off_and_the_range_are_accepted(value):
    assert ov.Control(disturbance_observer=value).disturbance_observer == value


def test_reference_loop_refuses_it(case1, design1):
    with pytest.raises(ValueError, match="disturbance_observer"):
        simulate_reference(_with(case1, OMEGA_O, duration=0.01), design1)


def test_on_a_heaving_deck_the_observer_cancels_the_wind_as_on_a_still_one(case1):
    """A vehicle that follows the deck's heave flies with v1 = −λ̂̈_z, so its horizontal
    force is (g + λ̂̈_z) tan φ: the tilt that cancels d̂_x is d̂_x/(g + λ̂̈_z). With d̂_x/g,
    0.3 m of heave at the plate's period (λ̈_z up to 4.8 % of g) left a residual force at
    the orbit's own frequency, and |I| (38) grew by ~40 % over the still deck's under the
    same wind; with it the two agree."""
    base = case1.with_values("control.landing", "phase-locked")
    peak = {}
    for heave in (0.0, 0.3):
        s = _with(base.with_values("platform.amplitude_z", heave), OMEGA_O, duration=40.0,
                  wind_mean=(1.0, 0.0, 0.0))
        tr = simulate(s, ov.design(s))
        assert tr.status == "ok"
        tail = tr.t > 15.0
        peak[heave] = np.abs(tr.zeta[tail, 0]).max()
    assert peak[0.3] < 1.15 * peak[0.0], peak
