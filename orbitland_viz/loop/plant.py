"""The plant over one hold interval: the model (28), or the rigid body (26c), with the
plant's errors and the wind (docs/robustness.md).

(28) under zero-order hold: the attitude (28d)-(28f) is a double integrator, integrated
exactly; the translational part (28a)-(28c) then depends on time only through the
attitude, so RK4 reduces to Simpson's rule on it (4th order). With wind the drag
−c_d(v − w)/m makes the acceleration depend on the velocity: classic RK4 on (p, v) with the
thrust's part at the step's start, middle and end. The rigid body: τ_b from the measured
state with the controller's J_b, held over the step, the plant's J_b(1 + e), classic RK4.
"""

from __future__ import annotations

from typing import NamedTuple

from .attitude import body_torque, e3, rigid_body_rhs, trig
from .jit import helper, stage


class Plant(NamedTuple):
    """The plant as it is, which the controller's model may not be. Built by
    :func:`orbitland_viz.loop.build.plant`; scales 1 and no wind are the paper's plant."""

    #: (26c) instead of (28)
    rigid_body: bool
    #: the plant's mass m(1 + e_m), kg, and its thrust over the commanded: 1 + e_u
    mass: float
    thrust_scale: float
    #: the controller's J_b (for τ_b) and the plant's J_b(1 + e_J), kg·m²
    jx: float
    jy: float
    jz: float
    jx_plant: float
    jy_plant: float
    jz_plant: float
    #: c_d/m of the drag, 1/s, and whether there is wind (its velocity, (n_steps + 1, 3),
    #: travels beside the record: ``LoopRecords.wind``)
    drag_rate: float
    windy: bool


@stage
def _add_drag(s, kd, wx, wy, wz, out):
    """The drag acceleration −(c_d/m)(v − w) added to the velocity rows of ``out``."""
    out[6] -= kd * (s[6] - wx)
    out[7] -= kd * (s[7] - wy)
    out[8] -= kd * (s[8] - wz)


@helper
def _drag_step(s, h, kd, w, a0, am, a1):
    """One RK4 step of ṗ = v, v̇ = a(t) − k_d (v − w) on the translational rows of s, with
    a(t) known at the step's start, middle and end (the attitude is integrated exactly)."""
    for i in range(3):
        v = s[6 + i]
        k1 = a0[i] - kd * (v - w[i])
        v2 = v + 0.5 * h * k1
        k2 = am[i] - kd * (v2 - w[i])
        v3 = v + 0.5 * h * k2
        k3 = am[i] - kd * (v3 - w[i])
        v4 = v + h * k3
        k4 = a1[i] - kd * (v4 - w[i])
        s[i] += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        s[6 + i] += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@helper
def _rigid_step(plant, s, u_p, tb, w, h, g, work):
    """Classic RK4 of (27a) with (26c) over h, τ_b held."""
    rk, stage = work
    windy = plant.windy
    kd, m = plant.drag_rate, plant.mass
    jx, jy, jz = plant.jx_plant, plant.jy_plant, plant.jz_plant
    rigid_body_rhs(s, u_p, tb, jx, jy, jz, m, g, rk[0])
    if windy:
        _add_drag(s, kd, w[0], w[1], w[2], rk[0])
    for j in range(12):
        stage[j] = s[j] + 0.5 * h * rk[0, j]
    rigid_body_rhs(stage, u_p, tb, jx, jy, jz, m, g, rk[1])
    if windy:
        _add_drag(stage, kd, w[0], w[1], w[2], rk[1])
    for j in range(12):
        stage[j] = s[j] + 0.5 * h * rk[1, j]
    rigid_body_rhs(stage, u_p, tb, jx, jy, jz, m, g, rk[2])
    if windy:
        _add_drag(stage, kd, w[0], w[1], w[2], rk[2])
    for j in range(12):
        stage[j] = s[j] + h * rk[2, j]
    rigid_body_rhs(stage, u_p, tb, jx, jy, jz, m, g, rk[3])
    if windy:
        _add_drag(stage, kd, w[0], w[1], w[2], rk[3])
    for j in range(12):
        s[j] += h / 6.0 * (rk[0, j] + 2.0 * rk[1, j] + 2.0 * rk[2, j] + rk[3, j])


@stage
def _model28_step(plant, s, u_p, t1, t2, t3, w, tr, h, g):
    """(28) over h: the attitude exactly, the translation by Simpson's rule (RK4 with drag)."""
    m = plant.mass
    ex, ey, ez = e3(tr)
    hm = 0.5 * h
    a0 = (-u_p * ex / m, -u_p * ey / m, g - u_p * ez / m)
    mx, my, mz = e3(trig(s[3] + s[9] * hm + 0.5 * t1 * hm * hm,
                          s[4] + s[10] * hm + 0.5 * t2 * hm * hm,
                          s[5] + s[11] * hm + 0.5 * t3 * hm * hm))
    s[3] += s[9] * h + 0.5 * t1 * h * h
    s[4] += s[10] * h + 0.5 * t2 * h * h
    s[5] += s[11] * h + 0.5 * t3 * h * h
    s[9] += t1 * h
    s[10] += t2 * h
    s[11] += t3 * h
    tr = trig(s[3], s[4], s[5])
    ex, ey, ez = e3(tr)
    am = (-u_p * mx / m, -u_p * my / m, g - u_p * mz / m)
    a1 = (-u_p * ex / m, -u_p * ey / m, g - u_p * ez / m)
    if plant.windy:
        _drag_step(s, h, plant.drag_rate, w, a0, am, a1)
        return tr
    s[0] += h * s[6] + h * h / 6.0 * (a0[0] + 2.0 * am[0])
    s[1] += h * s[7] + h * h / 6.0 * (a0[1] + 2.0 * am[1])
    s[2] += h * s[8] + h * h / 6.0 * (a0[2] + 2.0 * am[2])
    s[6] += h / 6.0 * (a0[0] + 4.0 * am[0] + a1[0])
    s[7] += h / 6.0 * (a0[1] + 4.0 * am[1] + a1[1])
    s[8] += h / 6.0 * (a0[2] + 4.0 * am[2] + a1[2])
    return tr


@stage
def step(plant, wind, s, u, t1, t2, t3, meas, tr, k, h, g, work):
    """Advance the true state s over the hold interval h of step k under (u, τ̄); return
    the trigonometry of the new attitude. ``tr`` is that of s's attitude now, ``meas`` the
    measured state (the rigid body's τ_b is computed from it)."""
    u_p = u * plant.thrust_scale      # ×1.0 is exact: the paper's run unchanged
    w = (wind[k, 0], wind[k, 1], wind[k, 2]) if plant.windy else (0.0, 0.0, 0.0)
    if plant.rigid_body:
        tb = body_torque(meas, t1, t2, t3, plant.jx, plant.jy, plant.jz)
        _rigid_step(plant, s, u_p, tb, w, h, g, work)
        return trig(s[3], s[4], s[5])
    return _model28_step(plant, s, u_p, t1, t2, t3, w, tr, h, g)
