"""The attitude's kinematics and dynamics the loop needs: R_b's third column (24), the Euler
rates ω = Q η̇ (25), the body torque of Section III and the rigid body (26c)-(27a).

The same formulas as :mod:`orbitland_viz.model` (casadi/numpy), in scalar form for numba;
tests/test_plant.py holds the two together.
"""

from __future__ import annotations

import math

from .jit import helper, stage


@stage
def trig(phi: float, theta: float, psi: float):
    """(cφ, sφ, cθ, sθ, cψ, sψ)."""
    return (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi),
            math.sin(psi))


@stage
def e3(tr) -> tuple[float, float, float]:
    """Third column of R_b (24): the thrust direction, from ``tr`` = :func:`trig`."""
    cf, sf, ct, st, cp, sp = tr
    return cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct


@stage
def euler_rates(phi, theta, dphi, dtheta, dpsi):
    """ω = Q η̇ (25) and Q̇ η̇, for roll-pitch-yaw angles (model.euler_rate_matrix[_dot])."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    w0 = dphi - st * dpsi
    w1 = cf * dtheta + sf * ct * dpsi
    w2 = -sf * dtheta + cf * ct * dpsi
    q0 = -ct * dtheta * dpsi
    q1 = -sf * dphi * dtheta + (cf * ct * dphi - sf * st * dtheta) * dpsi
    q2 = -cf * dphi * dtheta + (-sf * ct * dphi - cf * st * dtheta) * dpsi
    return w0, w1, w2, q0, q1, q2


@helper
def body_torque(s, t1, t2, t3, jx, jy, jz):
    """τ_b of Section III, Q^{-T}(M τ̄ + D η̇) with M = QᵀJQ and D of (27b), which
    simplifies to J(Q τ̄ + Q̇ η̇) + ω × Jω (model.body_torque)."""
    cf, sf, ct, st = math.cos(s[3]), math.sin(s[3]), math.cos(s[4]), math.sin(s[4])
    w0, w1, w2, q0, q1, q2 = euler_rates(s[3], s[4], s[9], s[10], s[11])
    a0 = t1 - st * t3 + q0
    a1 = cf * t2 + sf * ct * t3 + q1
    a2 = -sf * t2 + cf * ct * t3 + q2
    return (jx * a0 + w1 * jz * w2 - w2 * jy * w1,
            jy * a1 + w2 * jx * w0 - w0 * jz * w2,
            jz * a2 + w0 * jy * w1 - w1 * jx * w0)


@helper
def rigid_body_rhs(s, u, tb, jx, jy, jz, mass, g, out):
    """(27a) with (26c), J_b ω̇ = −ω × J_b ω + τ_b, η̈ = Q⁻¹(ω̇ − Q̇ η̇) (model.rigid_body_rhs)."""
    phi, theta = s[3], s[4]
    cf, sf, ct, st, cp, sp = trig(phi, theta, s[5])
    w0, w1, w2, q0, q1, q2 = euler_rates(phi, theta, s[9], s[10], s[11])
    r0 = (tb[0] - (w1 * jz * w2 - w2 * jy * w1)) / jx - q0
    r1 = (tb[1] - (w2 * jx * w0 - w0 * jz * w2)) / jy - q1
    r2 = (tb[2] - (w0 * jy * w1 - w1 * jx * w0)) / jz - q2
    ex, ey, ez = e3((cf, sf, ct, st, cp, sp))
    for j in range(6):
        out[j] = s[6 + j]
    out[6] = -u * ex / mass
    out[7] = -u * ey / mass
    out[8] = g - u * ez / mass
    tt = st / ct                              # Q⁻¹ in closed form
    out[9] = r0 + sf * tt * r1 + cf * tt * r2
    out[10] = cf * r1 - sf * r2
    out[11] = (sf * r1 + cf * r2) / ct
