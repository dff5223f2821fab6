"""The compiled plant's rigid-body step with wind against the exact solution of the drag
ODE (issue 33: the sample of the compiled loop run through tests/loop_mutants.py,
docs/mutation_testing.md; ``plant._add_drag`` had no test of its own, only the
reference-vs-compiled simulations)."""

from __future__ import annotations

import numpy as np
import pytest
from closed_forms import exact_drag_step

from orbitland_viz.loop import build, plant
from orbitland_viz.loop.attitude import trig
from orbitland_viz.scenario import G, Uncertainty


@pytest.mark.parametrize("wind", [(2.0, -1.0, 0.5), (-0.7, 1.3, -0.4)])
def test_the_rigid_body_step_with_wind_is_the_exact_drag_solution(case1, wind):
    """(26c) at rest (η̇ = 0, τ̄ = 0: the attitude stays), so v̇ = a − k(v − w) with a held
    a = g e_z − u e3/m: v(h) = c + (v0 − c)e^{−kh}, p(h) = p0 + ch + (v0 − c)(1 − e^{−kh})/k
    with c = w + a/k; classic RK4 over h = 10 ms is exact to ~1e-13 here."""
    s_w = case1.replace(uncertainty=Uncertainty(wind_mean=wind)).with_values(
        "sim.plant", "rigid_body")
    body, _ = build.plant(s_w)
    assert body.rigid_body and body.windy and body.drag_rate > 0
    k = body.drag_rate
    w = np.array(wind)
    s0 = np.zeros(12)
    s0[3], s0[4], s0[5] = 0.1, -0.05, 0.3
    s0[6:9] = (0.4, 0.2, -0.3)
    u, h = 12.0, 0.01
    s = s0.copy()
    rk = (np.empty((4, 12)), np.empty(12))
    plant.step(body, np.tile(w, (3, 1)), s, u, 0.0, 0.0, 0.0, s0.copy(),
               trig(s0[3], s0[4], s0[5]), 0, h, G, rk)
    p_exact, v_exact = exact_drag_step(s0, u, body.mass, k, w, h)
    np.testing.assert_allclose(s[3:6], s0[3:6], atol=1e-15)        # the attitude stays
    np.testing.assert_allclose(s[6:9], v_exact, atol=1e-11)
    np.testing.assert_allclose(s[0:3], p_exact, atol=1e-11)


@pytest.mark.parametrize("rigid", [False, True])
def test_a_step_with_wind_moves_the_position_from_where_it_was(case1, rigid):
    """The drag steps away from the origin: p(h) = p0 + ch + (v0 − c)(1 − e^{−kh})/k (the
    tests above start at p0 = 0, where a step that forgets p0 looks right)."""
    s_w = case1.replace(uncertainty=Uncertainty(wind_mean=(1.0, 0.5, -0.2)))
    if rigid:
        s_w = s_w.with_values("sim.plant", "rigid_body")
    body, _ = build.plant(s_w)
    k, w = body.drag_rate, np.array([1.0, 0.5, -0.2])
    s0 = np.zeros(12)
    s0[0:3] = (0.3, -0.6, -1.8)
    s0[6:9] = (0.1, -0.2, 0.05)
    u, h = 11.0, 0.01
    s = s0.copy()
    plant.step(body, np.tile(w, (3, 1)), s, u, 0.0, 0.0, 0.0, s0.copy(), trig(0.0, 0.0, 0.0),
               0, h, G, (np.empty((4, 12)), np.empty(12)))
    p_exact, v_exact = exact_drag_step(s0, u, body.mass, k, w, h)
    np.testing.assert_allclose(s[0:3], p_exact, atol=1e-11)
    np.testing.assert_allclose(s[6:9], v_exact, atol=1e-11)


def test_the_rigid_body_step_is_classic_rk4_of_the_models_26c_with_drag(case1):
    """A tumbling start with torques, wind, a 20 % inertia and a 15 % thrust gain error:
    the compiled step against classic RK4 written here on
    :func:`orbitland_viz.model.rigid_body_rhs` (the plant's J) plus the drag, with τ_b from
    :func:`orbitland_viz.model.body_torque` on the measured state (the controller's J)."""
    from orbitland_viz.model import body_torque, rigid_body_rhs

    w = np.array([1.5, -0.8, 0.3])
    s_w = case1.replace(uncertainty=Uncertainty(wind_mean=tuple(w), inertia_error=0.2,
                                                mass_error=0.1, thrust_gain_error=0.15)
                       ).with_values(
        "sim.plant", "rigid_body")
    body, _ = build.plant(s_w)
    j_ctrl = np.array([body.jx, body.jy, body.jz])
    j_plant = np.array([body.jx_plant, body.jy_plant, body.jz_plant])
    assert np.allclose(j_plant, 1.2 * j_ctrl) and body.thrust_scale == pytest.approx(1.15)
    s0 = np.array([0.2, -0.1, -1.5, 0.15, -0.1, 0.6, 0.4, -0.3, 0.2, 0.9, -0.7, 0.5])
    meas = s0 + 0.01 * np.arange(12)               # τ_b comes from the measured state
    tau, u, h = np.array([1.2, -0.8, 0.4]), 11.5, 0.01
    tb = body_torque(meas[3:6], meas[9:12], tau, j_ctrl)

    def f(x):
        out = rigid_body_rhs(x, u * body.thrust_scale, tb, body.mass, j_plant)
        out[6:9] -= body.drag_rate * (x[6:9] - w)
        return out

    k1 = f(s0)
    k2 = f(s0 + 0.5 * h * k1)
    k3 = f(s0 + 0.5 * h * k2)
    k4 = f(s0 + h * k3)
    want = s0 + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    s = s0.copy()
    tr = plant.step(body, np.tile(w, (3, 1)), s, u, *tau, meas, trig(*s0[3:6]), 0, h, G,
                    (np.empty((4, 12)), np.empty(12)))
    np.testing.assert_allclose(s, want, rtol=0, atol=1e-12)
    # it returns the new attitude's trigonometry, which the next step reads
    np.testing.assert_allclose(tr, trig(*s[3:6]), rtol=0, atol=1e-15)


def test_a_calm_step_moves_the_position_from_where_it_was(case1):
    """(28) without wind, level and without torques: p(h) = p0 + v0 h + a h²/2 exactly,
    from a position away from the origin."""
    body, _ = build.plant(case1)
    assert not body.windy and not body.rigid_body
    s0 = np.zeros(12)
    s0[0:3] = (0.3, -0.6, -1.8)
    s0[6:9] = (0.1, -0.2, 0.05)
    u, h = 11.0, 0.01
    a = np.array([0.0, 0.0, G - u / body.mass])
    s = s0.copy()
    plant.step(body, np.zeros((3, 3)), s, u, 0.0, 0.0, 0.0, s0.copy(), trig(0.0, 0.0, 0.0),
               0, h, G, (np.empty((4, 12)), np.empty(12)))
    np.testing.assert_allclose(s[0:3], s0[0:3] + s0[6:9] * h + a * h * h / 2, atol=1e-14)
    np.testing.assert_allclose(s[6:9], s0[6:9] + a * h, atol=1e-14)
