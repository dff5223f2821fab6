"""The closed loop: compiled path vs the readable reference, plants, noise, exit statuses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz.scenario import Control, InitialState, Noise, Task
from orbitland_viz.simulate import simulate, simulate_reference


def _short(s: ov.Scenario, duration=2.0, **task) -> ov.Scenario:
    return s.replace(task=dataclasses.replace(s.task, duration=duration, **task))


@pytest.mark.parametrize(
    "control",
    [Control(), Control(family="pitch", schedule="phase"), Control(altitude_feedforward=True)],
    ids=["paper", "pitch-phase", "feedforward"],
)
def test_compiled_loop_equals_reference(case1, control):
    s = _short(case1, 2.0, ramp_start=0.5, ramp_end=10.0).replace(control=control)
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    assert fast.status == ref.status == "ok"
    assert fast.t.shape == ref.t.shape == (2001,)
    # The reference uses the dense R(t) and RK4; the compiled loop a 4096-point R table and
    # exact attitude + Simpson: agreement to ~1e-6 is the table's interpolation error.
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-5)
    np.testing.assert_allclose(fast.inputs, ref.inputs, atol=1e-3 * np.abs(ref.inputs).max())


def test_compiled_loop_equals_reference_with_noise(case2):
    s = _short(case2, 1.0)
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-5)


def test_rigid_body_plant_agrees_when_the_transformation_is_exact(case1):
    """(26c) with τ_b^b from Section III reproduces (28d)-(28f)."""
    s = _short(case1, 1.0).replace(initial_state=InitialState(phi=0.2, theta=-0.1, psi=1.3,
                                                              phidot=0.5, thetadot=0.3))
    d = ov.design(s)
    m28 = simulate_reference(s, d)
    exact = simulate_reference(s, d, plant="rigid_body", torque_hold=False)
    held = simulate_reference(s, d, plant="rigid_body", torque_hold=True)
    np.testing.assert_allclose(exact.state, m28.state, atol=1e-9)
    # Holding τ_b^b over a 1 ms step breaks exactness by O(dt): small but visible.
    diff = np.abs(held.state - m28.state).max()
    assert 1e-9 < diff < 1e-3


def test_noise_is_reproducible_from_the_seed(case2):
    s = _short(case2, 1.0)
    d = ov.design(s)
    a, b = simulate(s, d), simulate(s, d)
    np.testing.assert_array_equal(a.state, b.state)
    other = s.replace(noise=dataclasses.replace(s.noise, seed=7))
    c = simulate(other, d)
    assert np.abs(c.state - a.state).max() > 1e-6


def test_flip_is_a_named_status_without_nans(case1):
    s = _short(case1, 5.0).replace(initial_state=InitialState(phi=math.radians(70),
                                                              phidot=30.0))
    tr = simulate(s, ov.design(s))
    assert tr.status == "flipped"
    assert "past 80°" in tr.reason and "t = " in tr.reason
    assert np.all(np.isfinite(tr.state)) and np.all(np.isfinite(tr.inputs))
    assert tr.t[-1] < 5.0 and abs(tr.state[-1, 3]) > math.radians(80)
    assert np.all(np.abs(tr.state[:-1, 3]) <= math.radians(80))


def test_euler_singularity_never_produces_nans(case1):
    s = _short(case1, 3.0).replace(initial_state=InitialState(theta=math.radians(79),
                                                              thetadot=5.0))
    for fn in (simulate, simulate_reference):
        tr = fn(s, ov.design(s))
        assert tr.status == "flipped"
        assert np.all(np.isfinite(tr.state))
        assert abs(tr.state[:, 4]).max() < math.pi / 2


def test_ground_is_a_named_status(case1):
    s = _short(case1, 3.0).replace(initial_state=InitialState(z=-0.1, zdot=10.0))
    tr = simulate(s, ov.design(s))
    assert tr.status == "ground"
    assert "ground" in tr.reason
    assert -tr.state[-1, 2] < 0


def test_divergence_is_a_named_status(case1, design1):
    s = _short(case1, 5.0)
    # Blow up only the thrust channel (R rows 0 and 5 enter v1): the altitude runs away
    # while the attitude stays level, so the status must be "diverged", not "flipped".
    table = design1.gain_table.copy()
    table[:, :18] *= 1e6
    tr = simulate(s, dataclasses.replace(design1, gain_table=table))
    assert tr.status == "diverged", tr.reason
    assert "diverged" in tr.reason and "beyond" in tr.reason
    assert np.all(np.isfinite(tr.state))
    # A non-finite gain makes non-finite inputs: also "diverged", caught at once.
    nan_table = np.full_like(design1.gain_table, np.nan)
    tr = simulate(s, dataclasses.replace(design1, gain_table=nan_table))
    assert tr.status == "diverged" and tr.t[-1] == 0.0


def test_noise_statistics(case2, design1):
    """σ on positions and velocities, σ on angles and rates, fresh at every step."""
    from orbitland_viz.simulate import noise_samples

    n = noise_samples(case2, 20000)
    std = n.std(axis=0)
    np.testing.assert_allclose(std[[0, 1, 2, 6, 7, 8]], 1e-2, rtol=0.05)
    np.testing.assert_allclose(std[[3, 4, 5, 9, 10, 11]], 1e-3, rtol=0.05)
    assert abs(np.corrcoef(n[:-1, 0], n[1:, 0])[0, 1]) < 0.05
    assert noise_samples(case2.replace(noise=Noise(enabled=False)), 10).shape == (0, 12)


def test_task_and_plan(case1):
    from orbitland_viz.control import AltitudePlan

    plan = AltitudePlan.from_task(Task())
    np.testing.assert_allclose(plan.z_ref([0, 5, 25, 45, 60]), [-2, -2, -1.375, -0.75, -0.75])
    assert plan.z_ref_dot(25.0) == pytest.approx(1.25 / 40)
    assert plan.z_ref_dot(50.0) == 0
