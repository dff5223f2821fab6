"""simulate.py held to independent computations, fast enough for mutmut (issue 33,
docs/mutation_testing.md): the readable reference loop against the compiled one on
0.1 s runs that take each of its branches (strategy, lateral axis, harmonics, plant,
noise, wind and delay, the exit statuses), the gain table against the periodic Riccati
equation (21) written out in full matrices, the plate's track against its closed forms,
and the refusals by message."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz.loop import build
from orbitland_viz.scenario import (
    Control,
    Estimation,
    InitialState,
    Noise,
    Platform,
    Sim,
    Task,
    Uncertainty,
)
from orbitland_viz.simulate import (
    GAIN_TABLE_SIZE,
    KernelRunner,
    Trajectory,
    _reason,
    first_lock,
    gain_table,
    gain_table_times,
    platform_x,
    platform_y,
    simulate,
    simulate_reference,
    zeta_size,
)

#: Off the orbit in every coordinate, so that every term of the loop moves the state.
START = InitialState(x=0.4, y=0.05, z=-1.9, phi=0.1, theta=-0.05, psi=1.4, xdot=0.2,
                     ydot=0.1, zdot=0.1, phidot=0.3, thetadot=-0.2, psidot=0.1)
#: The ramp already running, so that z* moves within the 0.1 s.
RAMP = Task(duration=0.1, ramp_start=0.0, ramp_end=2.0)


def _case(**groups) -> ov.Scenario:
    base = ov.presets.get("paper-case1")
    return base.replace(**{"task": RAMP, "initial_state": START, **groups})


def _agree(fast: Trajectory, ref: Trajectory, atol: float = 2e-8) -> None:
    """The compiled loop and the reference agree to their integrators' difference (~1e-9
    over 100 steps; a wrong term moves the state by 1e-6 or more in 0.1 s)."""
    assert fast.status == ref.status
    assert fast.reason == ref.reason
    assert fast.t.shape == ref.t.shape
    np.testing.assert_array_equal(fast.t, ref.t)
    np.testing.assert_allclose(ref.state, fast.state, rtol=0, atol=atol)
    np.testing.assert_allclose(ref.zeta, fast.zeta, rtol=0, atol=atol)
    np.testing.assert_allclose(ref.inputs, fast.inputs, rtol=0,
                               atol=atol * max(1.0, np.abs(fast.inputs).max()))
    np.testing.assert_allclose(ref.z_ref, fast.z_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.platform_x, fast.platform_x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.slope_modulation, fast.slope_modulation, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ref.locked, fast.locked)


@pytest.mark.parametrize("groups", [
    {},
    {"control": Control(family="pitch", schedule="phase")},
    {"control": Control(altitude_feedforward=True)},
    {"control": Control(landing="phase-locked")},
    {"noise": Noise(enabled=True, seed=4)},
    {"uncertainty": Uncertainty(mass_error=0.1, inertia_error=-0.1, thrust_gain_error=0.05,
                                wind_mean=(1.0, -0.5, 0.2), measurement_delay=0.005)},
    {"uncertainty": Uncertainty(wind_mean=(0.5, 0.0, 0.0), wind_gust_intensity=0.5,
                                gust_seed=3)},
    {"sim": Sim(plant="rigid_body")},
    {"sim": Sim(plant="rigid_body"),
     "uncertainty": Uncertainty(mass_error=0.1, inertia_error=-0.1, wind_mean=(1.0, -0.5, 0.2))},
    # z* reaching the plate within the run: phase-locked holds above it instead
    {"control": Control(landing="phase-locked"),
     "task": Task(duration=0.1, ramp_start=0.0, ramp_end=0.05)},
], ids=["paper", "pitch-phase", "feedforward", "phase-locked", "noise", "errors-wind-delay",
        "gusts", "rigid-body", "rigid-body-errors-wind", "phase-locked-hold"])
def test_the_reference_loop_follows_the_compiled_one_on_each_branch(groups):
    s = _case(**groups)
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    assert ref.status == "ok" and ref.t.shape == (101,)
    if "task" in groups:                          # held 25 cm above the plate, not on it
        plan = ov.control.AltitudePlan.from_task(s.task)
        assert np.abs(ref.z_ref - plan.z_ref(ref.t)).max() > 0.1
    np.testing.assert_allclose(ref.t, np.arange(101) * 1e-3, rtol=0, atol=1e-15)
    _agree(fast, ref)
    # δ of the paper's strategy: the phase on the design's orbit, wrapped (ERRATA 12)
    np.testing.assert_allclose(ref.phase_error, fast.phase_error, rtol=0, atol=1e-9)
    assert np.all((ref.phase_error >= -math.pi) & (ref.phase_error < math.pi))
    assert ref.platform_estimate is None


def test_the_reference_loop_with_the_lateral_axis_and_with_harmonics():
    lateral = _case(platform=dataclasses.replace(ov.presets.get("paper-case1").platform,
                                                 amplitude_y=0.2, phase_y=0.3),
                    control=Control(lateral="stabilized"))
    d = ov.design(lateral)
    fast, ref = simulate(lateral, d), simulate_reference(lateral, d)
    assert ref.zeta.shape == (101, 11)
    _agree(fast, ref)
    harm = _case(platform=dataclasses.replace(ov.presets.get("paper-case1").platform,
                                              harmonics=((2, 0.05, 0.3),)))
    d = ov.design(harm)
    fast, ref = simulate(harm, d), simulate_reference(harm, d)
    _agree(fast, ref)
    p = harm.platform
    w = 2 * math.pi / p.period
    np.testing.assert_allclose(ref.platform_x, p.amplitude * np.sin(w * ref.t + p.phase)
                               + 0.05 * np.sin(2 * w * ref.t + 0.3), rtol=0, atol=1e-12)


def test_the_rigid_body_plant_is_model_28_when_the_torques_are_recomputed_in_each_stage():
    """(26c) with τ_b^b of Section III inside every RK4 stage is (28d)-(28f) exactly; held
    over the 1 ms step it differs by O(dt)."""
    s = _case()
    d = ov.design(s)
    m28 = simulate_reference(s, d)
    exact = simulate_reference(s, d, plant="rigid_body", torque_hold=False)
    held = simulate_reference(s, d, plant="rigid_body", torque_hold=True)
    np.testing.assert_allclose(exact.state, m28.state, rtol=0, atol=1e-11)
    diff = np.abs(held.state - m28.state).max()
    assert 1e-7 < diff < 1e-4
    # the scenario's plant is the default: the same as naming it
    rigid = s.replace(sim=Sim(plant="rigid_body"))
    np.testing.assert_array_equal(simulate_reference(rigid, d).state, held.state)


def _until(s: ov.Scenario, **start) -> tuple[Trajectory, Trajectory]:
    s = s.replace(initial_state=InitialState(**start),
                  task=dataclasses.replace(s.task, duration=0.2))
    d = ov.design(s)
    return simulate(s, d), simulate_reference(s, d)


def test_the_reference_loop_ends_with_the_compiled_ones_status_and_reason():
    s = _case()
    fast, ref = _until(s, phi=math.radians(70), phidot=30.0)
    assert ref.status == "flipped"
    k = len(ref.t) - 1
    assert abs(ref.state[k, 3]) > math.radians(80) >= np.abs(ref.state[:k, 3]).max()
    assert ref.reason == f"the vehicle rolled past 80° at t = {ref.t[-1]:.2f} s"
    # 30 rad/s: the compiled loop's exact attitude and RK4 part by O(dt⁴ω⁵) per step
    assert (fast.status, fast.reason, fast.t.shape) == (ref.status, ref.reason, ref.t.shape)
    fast, ref = _until(s, theta=math.radians(79), thetadot=5.0)
    assert ref.status == "flipped"
    assert ref.reason == f"the vehicle pitched past 80° at t = {ref.t[-1]:.2f} s"
    assert (fast.status, fast.reason, fast.t.shape) == (ref.status, ref.reason, ref.t.shape)
    fast, ref = _until(s, z=-0.1, zdot=10.0)
    assert ref.status == "ground" and -ref.state[-1, 2] < 0 <= -ref.state[-2, 2]
    assert ref.reason == f"the vehicle hit the ground before touchdown at t = {ref.t[-1]:.2f} s"
    _agree(fast, ref, atol=1e-6)
    # within 1 cm of the landing altitude counts as a touchdown: going lower is no failure
    low = s.replace(task=dataclasses.replace(RAMP, landing_altitude=0.05))
    fast, ref = _until(low, z=-0.055, zdot=10.0)
    assert ref.status == "ok" and ref.t.shape == (201,) and (-ref.state[:, 2]).min() < 0
    _agree(fast, ref, atol=1e-6)


def test_the_reference_loops_reason_has_the_last_samples_time_and_axis():
    # at 100 Hz the flip is at the second sample, t = 0.01 s
    s = _case(sim=Sim(control_rate=100.0))
    fast, ref = _until(s, phi=math.radians(70), phidot=30.0)
    assert ref.t.shape == (2,) and ref.reason == "the vehicle rolled past 80° at t = 0.01 s"
    assert fast.reason == ref.reason
    # pitched more than rolled at the second sample, rolled past 80° at the last
    fast, ref = _until(_case(), phi=math.radians(50), phidot=30.0, theta=math.radians(60),
                       thetadot=-50.0)
    assert abs(ref.state[1, 4]) > abs(ref.state[1, 3]) and ref.t.shape[0] > 2
    assert ref.reason == f"the vehicle rolled past 80° at t = {ref.t[-1]:.2f} s"
    # rolled more than pitched at the sample before the last, pitched past 80° at the last
    fast, ref = _until(_case(), phi=math.radians(79.5), theta=math.radians(79.0),
                       thetadot=50.0)
    assert abs(ref.state[-2, 3]) > abs(ref.state[-2, 4])
    assert ref.reason == f"the vehicle pitched past 80° at t = {ref.t[-1]:.2f} s"
    assert fast.reason == ref.reason


def test_a_non_finite_gain_is_a_divergence_of_the_reference_loop_at_the_first_step():
    s = _case()
    d = ov.design(s)
    nan = dataclasses.replace(d, riccati=lambda t: np.full_like(d.riccati(t), np.nan))
    ref = simulate_reference(s, nan)
    assert ref.status == "diverged" and ref.t[-1] == pytest.approx(1e-3)
    assert ref.reason == "the state diverged (non-finite or beyond 10000) at t = 0.00 s"
    assert np.all(np.isfinite(ref.state[0])) and not np.all(np.isfinite(ref.state[1]))


def test_the_reference_loop_refuses_what_it_does_not_model():
    s = _case(control=Control(disturbance_observer=2.0))
    with pytest.raises(ValueError, match="no disturbance observer"):
        simulate_reference(s, ov.design(s))
    s = _case(estimation=Estimation(enabled=True))
    with pytest.raises(ValueError, match="no plate estimator"):
        simulate_reference(s, None)
    with pytest.raises(ValueError, match=r"estimation\.enabled needs the plate model"):
        simulate(s, None)
    # the lateral axis on a plate with sideways harmonics: its feed-forward is the sine's
    sideways = _case(control=Control(lateral="stabilized"),
                     platform=Platform(amplitude_y=0.2, harmonics_y=((2, 0.02, 0.0),)))
    with pytest.raises(ValueError, match=r"platform\.harmonics_y runs in the compiled loop"):
        simulate_reference(sideways, ov.design(sideways))
    plain = _case(control=Control(lateral="stabilized"), platform=Platform(amplitude_y=0.2))
    assert simulate_reference(plain, ov.design(plain)).status == "ok"


def test_the_gain_table_is_r_and_its_derivative_from_21_at_uniform_nodes():
    """Rows 0, 5-8 (and 10 with the lateral axis) of R and of
    Ṙ = −(AᵀR + RA + Θ − R Vᵀ Γ⁻¹ V R), written in full matrices from the scenario's Θ, Γ."""
    for s, used in ((_case(), [0, 5, 6, 7, 8]),
                    (_case(control=Control(lateral="stabilized")), [0, 5, 6, 7, 8, 10])):
        d = ov.design(s)
        n = 16
        table = gain_table(d, n)
        t = np.arange(n) * d.orbit.period / n
        np.testing.assert_allclose(gain_table_times(d.orbit.period, n), t, rtol=1e-15)
        size = len(used) * (9 if len(used) == 5 else 11)
        assert table.shape == (n, 2 * size)
        theta = np.diag(s.gains.theta + (s.gains.theta_lateral if len(used) == 6 else ()))
        gamma_inv = np.diag(1 / np.array(s.gains.gamma))
        for i, ti in enumerate(t):
            R = d.riccati(np.array([ti]))[0]
            A = d.system.A(np.array([ti]))[0]
            V = d.system.V(np.array([ti]))[0]
            rdot = -(A.T @ R + R @ A + theta - R @ V.T @ gamma_inv @ V @ R)
            np.testing.assert_allclose(table[i, :size], R[used].ravel(), rtol=1e-13,
                                       atol=1e-12 * np.abs(R).max())
            np.testing.assert_allclose(table[i, size:], rdot[used].ravel(), rtol=1e-9,
                                       atol=1e-9 * np.abs(rdot).max())
    assert gain_table_times(5.0).shape == (GAIN_TABLE_SIZE,) == (512,)
    assert gain_table_times(5.0)[1] == 5.0 / 512
    assert d.gain_table.shape[0] == 512


def test_the_plates_track_is_its_closed_form():
    t = np.linspace(0.0, 7.0, 71)
    s = _case()
    p = s.platform
    w = 2 * math.pi / p.period
    d = ov.design(s)
    np.testing.assert_allclose(platform_x(s, d, t), p.amplitude * np.sin(w * t + p.phase),
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(platform_y(s, t), np.zeros_like(t))
    lat = dataclasses.replace(p, amplitude_y=0.2, phase_y=0.3)
    np.testing.assert_allclose(platform_y(s.replace(platform=lat), t),
                               0.2 * np.sin(w * t + 0.3), rtol=0, atol=1e-12)
    # a second sideways harmonic, then a drifting period: φ(t) = ϑ + (2π/Ṫ) ln(1 + Ṫt/T)
    hy = dataclasses.replace(lat, harmonics_y=((2, 0.03, 0.5),))
    np.testing.assert_allclose(platform_y(s.replace(platform=hy), t),
                               0.2 * np.sin(w * t + 0.3) + 0.03 * np.sin(2 * w * t + 0.5),
                               rtol=0, atol=1e-12)
    drift = dataclasses.replace(lat, period_rate=0.02, amplitude_rate=0.01)
    phi = p.phase + (2 * math.pi / 0.02) * np.log1p(0.02 * t / p.period)
    sd = s.replace(platform=drift)
    np.testing.assert_allclose(platform_x(sd, d, t), (p.amplitude + 0.01 * t) * np.sin(phi),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(platform_y(sd, t), 0.2 * np.sin(phi - p.phase + 0.3),
                               rtol=0, atol=1e-12)


def test_zeta_size_and_the_first_lock():
    assert zeta_size(_case()) == 9
    assert zeta_size(_case(control=Control(lateral="stabilized"))) == 11
    t = np.arange(6) * 0.5
    assert first_lock(t, None) is None
    assert first_lock(t, np.zeros(6, bool)) is None
    locked = np.array([0, 0, 0, 1, 0, 1], bool)
    assert first_lock(t, locked) == 1.5
    tr = Trajectory(t, np.zeros((6, 12)), np.zeros((6, 9)), np.zeros((6, 4)), np.zeros(6),
                    np.zeros(6), "ok", "", locked=locked)
    assert tr.lock_time == 1.5


def test_the_exit_reasons_name_the_status_the_axis_and_the_time():
    state = np.zeros(12)
    assert _reason("ok", 3.0, state) == "the task ran to the end"
    assert _reason("diverged", 1.234, state) == (
        "the state diverged (non-finite or beyond 10000) at t = 1.23 s")
    state[3], state[4] = 0.5, -0.5
    assert _reason("flipped", 2.0, state) == "the vehicle rolled past 80° at t = 2.00 s"
    state[4] = -0.6
    assert _reason("flipped", 2.0, state) == "the vehicle pitched past 80° at t = 2.00 s"
    assert _reason("ground", 0.456, state) == (
        "the vehicle hit the ground before touchdown at t = 0.46 s")


def test_the_kernel_runner_refuses_another_shape_and_stops_at_touchdown():
    s = _case()
    d = ov.design(s)
    with pytest.raises(ValueError, match=r"^this runner holds 99 steps, the scenario needs 100$"):
        KernelRunner(99).run(s, d)
    with pytest.raises(ValueError, match=r"^this runner holds 11 transverse states, the "
                                         r"scenario needs 9 \(control.lateral = 'ignored'\)$"):
        KernelRunner(100, 11).run(s, d)
    lat = s.replace(control=Control(lateral="stabilized"))
    with pytest.raises(ValueError, match=r"^the design's gain table has 90 columns, not those "
                                         r"of a 11-state design"):
        KernelRunner(100, 11).run(lat, d)
    short = build.PAPER_PLATE._replace(enabled=True, estimate_out=np.zeros((51, 3)))
    with pytest.raises(ValueError, match=r"^the plate model's estimate buffer holds 51 steps, "
                                         r"the run needs 101$"):
        KernelRunner(100).run(s, d, plate=short)
    runner = KernelRunner(100)
    assert runner.run(s, d) == ("ok", 101)
    np.testing.assert_array_equal(runner.state[:101], simulate(s, d).state)
    # started 5 mm above the landing altitude, z* reaching it at 50 ms: touched down then
    low = s.replace(initial_state=dataclasses.replace(START, z=-0.755, zdot=0.0),
                    task=Task(duration=0.1, start_altitude=0.755, ramp_start=0.0,
                              ramp_end=0.05))
    status, k = runner.run(low, d, stop_at_touchdown=True)
    assert status == "ok" and k < 101
    assert runner.run(low, d) == ("ok", 101)


def test_an_estimating_run_flies_the_plate_model_and_returns_its_estimate():
    from orbitland_viz import estimation

    s = _case(estimation=Estimation(enabled=True))
    d = ov.design(s)
    plate = build.plate_model(s, estimation.design_family(s, ov.design), s.n_steps)
    tr = simulate(s, d, plate)
    est = tr.platform_estimate
    assert est.shape == (101, 3) and np.all(np.isfinite(est))
    assert not np.shares_memory(est, plate.estimate_out)
    np.testing.assert_array_equal(est, plate.estimate_out[:101])
    # what it believes, from noisy samples, is near the plate it flies over: A = 0.5 m,
    # T = 5 s (the first guess exact)
    np.testing.assert_allclose(est[:, 0], 0.5, atol=0.2)
    np.testing.assert_allclose(est[:, 1], 5.0, atol=1.0)
    runner = KernelRunner(100)
    assert runner.run(s, d, plate=plate) == ("ok", 101)
    assert runner.plate is plate
    # a disabled plate model is the paper's: nothing estimated
    assert simulate(_case(), d).platform_estimate is None


def test_a_lock_is_reported_from_the_loops_lock_flag():
    """A dwell of 0 locks at the first step inside the band: from a start on the plate's
    own orbit, x = A sin ϑ, ẋ = Aω cos ϑ, at once."""
    w = 2 * math.pi / 5.0
    s = _case(control=Control(landing="phase-locked", lock_dwell=0.0),
              initial_state=InitialState(x=0.5 * math.sin(math.pi / 4),
                                         xdot=0.5 * w * math.cos(math.pi / 4)))
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    assert fast.locked.dtype == bool and fast.locked.all()
    np.testing.assert_array_equal(fast.locked, ref.locked)
    assert fast.lock_time == ref.lock_time == 0.0


def test_the_reason_names_the_axis_past_the_limit_at_the_last_sample():
    """Rolled 79.5°, pitched 79° and pitching at 50 rad/s: at the last sample the pitch is
    past 80° and larger than the roll (at the one before, the roll was the larger)."""
    s = _case(initial_state=InitialState(phi=math.radians(79.5), theta=math.radians(79.0),
                                         thetadot=50.0))
    tr = simulate(s, ov.design(s))
    assert tr.status == "flipped" and tr.t.shape == (2,)
    assert abs(tr.state[0, 3]) > abs(tr.state[0, 4])
    assert tr.reason == "the vehicle pitched past 80° at t = 0.00 s"


def test_on_a_sea_the_plates_track_carries_the_ships_surge_and_sway():
    from orbitland_viz import deck_motion
    from orbitland_viz.sea_state import Sea

    s = _case()
    sea = s.replace(sea=Sea(enabled=True, seed=3, heading=150.0))      # bow-quartering
    t = np.linspace(0.0, 4.0, 41)
    d = ov.design(s)
    ship = deck_motion.sea_motion(sea, t)
    for got, calm, axis in ((platform_x(sea, d, t), platform_x(s, d, t), "surge"),
                            (platform_y(sea, t), platform_y(s, t), "sway")):
        moved = got - calm
        assert np.abs(moved).max() > 1e-3
        np.testing.assert_allclose(moved, getattr(ship, axis), rtol=0, atol=1e-12)
