"""The feedback transformation (14): the thrust u and the torques τ̄ from v.

For the class of constraint families used here (ERRATA 2-7): K = E L⁻¹ B⁻¹ G with
K[0,0] = −cφcθ/m and K[t,0] = c(λ)(cφsθcψ + sφsψ)/m on the tilt row t, identity elsewhere;
w = 2ν³λλ̇²/(1+ν²λ²)² on the tilt row (−f″(λ)λ̇² for a general plate motion). With the
disturbance observer the thrust also cancels d̂_z: u = m(g − v1 + d̂_z)/(cφcθ).
"""

from __future__ import annotations

from .jit import stage


@stage
def thrust_and_torques(ctrl, shape, deck, nu_p, c, f2, w_time, x, xd, v, d_z, trig, g):
    """(u, τ̄φ, τ̄θ, τ̄ψ) of (14) on the measured attitude ``trig``. With the heave's level
    force (``deck.level_force``, transverse_state.level_force) the tilt row's w is
    −f″λ̇² − ``w_time`` of the time-varying φ*(λ, t)."""
    cf, sf, ct, st, cp, sp = trig
    mass = ctrl.mass
    if ctrl.observer.l2 > 0.0:
        u = mass * (g - v[0] + d_z) / (cf * ct)
    else:
        u = mass * (g - v[0]) / (cf * ct)
    if deck.level_force:      # φ*(λ, t): w = −(∂²φ*/∂λ² λ̇² + its time terms)
        w_t = -f2 * xd * xd - w_time
    elif shape.general:       # w = −f″(λ)λ̇² on the tilt row
        w_t = -f2 * xd * xd
    else:
        w_t = 2.0 * nu_p**3 * x * xd * xd / (1.0 + nu_p * nu_p * x * x) ** 2
    k_t = c * (cf * st * cp + sf * sp) / mass
    tilt = ctrl.tilt
    tau_t = v[tilt] - w_t - k_t * u
    t1 = tau_t if tilt == 1 else v[1]
    t2 = tau_t if tilt == 2 else v[2]
    t3 = tau_t if tilt == 3 else v[3]
    return u, t1, t2, t3
