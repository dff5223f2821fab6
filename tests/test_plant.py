"""sim.plant = "rigid_body": (26c) with J_b in the compiled loop, against the reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz.loop import attitude
from orbitland_viz.model import body_torque, rigid_body_rhs
from orbitland_viz.scenario import ScenarioError
from orbitland_viz.simulate import simulate, simulate_reference


def test_the_compiled_rigid_body_terms_are_the_models():
    """attitude.body_torque and attitude.rigid_body_rhs against model.body_torque/rigid_body_rhs."""
    rng = np.random.default_rng(5)
    J = np.array([1.25, 1.4, 2.5])
    for _ in range(20):
        s = rng.normal(size=12)
        s[3:5] = rng.uniform(-1.2, 1.2, 2)
        tau = rng.normal(size=3)
        tb = np.array(attitude.body_torque(s, *tau, *J))
        np.testing.assert_allclose(tb, body_torque(s[3:6], s[9:12], tau, J), atol=1e-12)
        out = np.empty(12)
        attitude.rigid_body_rhs(s, 13.0, tb, *J, 1.25, 9.81, out)
        np.testing.assert_allclose(out, rigid_body_rhs(s, 13.0, tb, 1.25, J), atol=1e-12)


@pytest.mark.parametrize("lateral", ["ignored", "stabilized"])
def test_compiled_rigid_body_loop_equals_reference(case1, lateral):
    """Off the principal axes (ψ ≠ π/2, pitch rate): the plants differ, the loops agree."""
    s = case1.replace(task=dataclasses.replace(case1.task, duration=1.0),
                      initial_state=ov.InitialState(phi=0.2, theta=-0.1, psi=1.3, y=0.2,
                                                    phidot=0.5, thetadot=0.3))
    s = s.with_values("sim.plant", "rigid_body").with_values("control.lateral", lateral)
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    m28 = simulate(s.with_values("sim.plant", "model28"), d)
    assert fast.status == ref.status == "ok"
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-7)
    np.testing.assert_allclose(fast.inputs, ref.inputs, atol=1e-5 * np.abs(ref.inputs).max())
    # not vacuous: holding τ_b over the step makes the two plants differ
    assert np.abs(fast.state - m28.state).max() > 1e-6


def _compare(s: ov.Scenario, label: str) -> tuple[float, np.ndarray]:
    a, b = ov.run(s), ov.run(s.with_values("sim.plant", "rigid_body"))
    ta, tb = a.metrics.touchdown, b.metrics.touchdown
    assert b.ok and tb.landed, b.metrics.verdict
    diff = np.abs(b.state - a.state).max(axis=0)
    print(f"\n{label}: rigid_body vs model28: touchdown {tb.time:.3f} vs {ta.time:.3f} s, "
          f"offset x {1e3 * tb.offset_x:.3f} vs {1e3 * ta.offset_x:.3f} mm, y "
          f"{1e3 * tb.offset_y:.3f} vs {1e3 * ta.offset_y:.3f} mm; largest state difference: "
          f"x {diff[0]:.1e} m, y {diff[1]:.1e} m, z {diff[2]:.1e} m, φ {diff[3]:.1e}, "
          f"θ {diff[4]:.1e}, ψ {diff[5]:.1e} rad")
    return abs(tb.offset_x - ta.offset_x) + abs(tb.offset_y - ta.offset_y), diff


def test_case1_still_lands_with_the_rigid_body_plant(case1, case2):
    """Case 1 is a pure roll about a principal axis (θ = 0, ψ̇ = 0): ω × J_bω = 0 and
    Q̇η̇ = 0, so the held body torque is exact and the two plants agree to rounding. With
    the case-2 noise, or a lateral manoeuvre that pitches, they do differ, by a little."""
    d_off, diff = _compare(case1, "case 1")
    assert d_off < 1e-9 and diff.max() < 1e-12
    d_off, diff = _compare(case2, "case 2")
    assert 1e-9 < diff[3] < 1e-4 and d_off < 1e-4
    d_off, diff = _compare(case1.with_values("control.lateral", "stabilized")
                           .with_values("initial_state.y", 0.3)
                           .with_values("initial_state.psi", 1.3),
                           "case 1, stabilized, y0 = 0.3 m, ψ0 = 1.3")
    assert 1e-9 < diff[4] < 1e-4 and d_off < 1e-4


def test_plant_is_validated():
    with pytest.raises(ScenarioError, match=r"sim\.plant"):
        ov.Scenario().with_values("sim.plant", "rigid")
