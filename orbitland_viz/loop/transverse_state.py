"""The transverse coordinates ζ = [I, y, ẏ] of (9)-(11a) from the measured state, with the
integral of motion I (38), for the constraint family's class used here (ERRATA 2-7):
z = z*, one angle (the tilt row) equal to atan(νλ), the other two constant.

The tilt entry's reference is atan(ν'λ) (the paper's sine, ν' = ν(1 + ε) while phase
locking) or f(λ) of a general plate motion (:mod:`~orbitland_viz.loop.constraint_shape`);
its rate reference is c(λ)λ̇ with c(λ) = ν'/(1 + ν'²λ²) (or f′(λ)).
"""

from __future__ import annotations

import math

from . import constraint_shape as cs
from .jit import helper, stage


@stage
def energy_error(design, lock, shape, estimated, belief, guide, x, xd, h_x, g):
    """I of (38) as the LQR sees it.

    Phase-locked: I' on the ν' orbit through the plate's amplitude, bounded by
    I_max·tanh(I'/I_max) (docs/phase_locked.md (d)). A general motion: λ̇² − h(λ). On the
    estimated plate: the orbit of amplitude Â, λ̇0² + gνλ0² = gνÂ². Else the paper's (38),
    against the orbit's start (λ*(0), λ̇*(0)).
    """
    if lock.enabled:
        i_max = lock.energy_bound
        return i_max * math.tanh(guide.i_raw / i_max) if i_max > 0.0 else guide.i_raw
    if shape.general:
        return xd * xd - h_x
    if estimated:
        amp = belief.amplitude
        return xd * xd + g * belief.nu * (x * x - amp * amp)
    lam0, lamd0 = design.lam0, design.lamd0
    return xd * xd - lamd0 * lamd0 + g * belief.nu * (x * x - lam0 * lam0)


@helper
def level_force(shape, tilt_ref, c, f2, nu_p, x, xd, force):
    """The tilt reference φ* = atan(r·s(λ)) of a vehicle that follows a heaving deck
    (:func:`~orbitland_viz.loop.deck_heave.tilt_factor`, r(t) = g/(g + λ̂̈_z)), from the
    still deck's f = atan(s), f′ and f″ (the sine's s = ν'λ in closed form): (φ*, ∂φ*/∂λ,
    ∂²φ*/∂λ², ∂φ*/∂t, the feedback's time terms 2∂²φ*/∂λ∂t·λ̇ + ∂²φ*/∂t²). With S = r s,
    q = 1 + S²: ∂φ*/∂λ = r s′/q, ∂²φ*/∂λ² = r s″/q − 2S(r s′)²/q², ∂φ*/∂t = ṙ s/q,
    ∂²φ*/∂λ∂t = ṙ s′/q − 2S(r s′)(ṙ s)/q², ∂²φ*/∂t² = r̈ s/q − 2S(ṙ s)²/q²."""
    r, rd, rdd = force.r, force.r_dot, force.r_ddot
    if shape.general:
        s = math.tan(tilt_ref)
        q0 = 1.0 + s * s
        s1 = c * q0
        s2 = q0 * f2 + 2.0 * s * s1 * s1 / q0
    else:
        s, s1, s2 = nu_p * x, nu_p, 0.0
    big = r * s
    q = 1.0 + big * big
    lam = r * s1
    tim = rd * s
    f_l = lam / q
    f_ll = r * s2 / q - 2.0 * big * lam * lam / (q * q)
    f_t = tim / q
    f_lt = rd * s1 / q - 2.0 * big * lam * tim / (q * q)
    f_tt = rdd * s / q - 2.0 * big * tim * tim / (q * q)
    return math.atan(big), f_l, f_ll, f_t, 2.0 * f_lt * xd + f_tt


@stage
def transverse_state(ctrl, design, lock, shape, series, estimated, belief, guide, meas,
                     d_hat, g, zeta, deck, force):
    """Fill ζ[0:9] (9)-(11a); return (c(λ), f″(λ), the feedback's time terms) for the
    feedback (14) (f″ = 0 for the paper's sine, unless the deck's heave levels the force:
    :func:`level_force`). ``d_hat`` is the disturbance observer's d̂ (used when it is on);
    ``force`` the heave's :class:`~orbitland_viz.loop.deck_heave.HeaveForce`."""
    x, z, phi, theta, psi = meas[0], meas[2], meas[3], meas[4], meas[5]
    xd, zd, phid, thetad, psid = meas[6], meas[8], meas[9], meas[10], meas[11]
    nu_p = guide.nu_p
    f2 = h_x = 0.0
    if shape.general:
        tilt_ref, c, f2, h_x = cs.tilt_terms(shape, guide.here, nu_p / belief.nu, g)
    else:
        c = nu_p / (1.0 + nu_p * nu_p * x * x)
        tilt_ref = math.atan(nu_p * x)
    f_t = w_time = 0.0
    if deck.level_force:
        tilt_ref, c, f2, f_t, w_time = level_force(shape, tilt_ref, c, f2, nu_p, x, xd,
                                                   force)
    if ctrl.observer.l2 > 0.0:      # ẍ ≈ −(g + λ̂̈_z) tan(tilt): the tilt that cancels d̂_x
        tilt_ref += d_hat[0] / g * force.ratio
    zeta[0] = energy_error(design, lock, shape, estimated, belief, guide, x, xd, h_x, g)
    tilt, ref = ctrl.tilt, ctrl.ref_angles
    z_star = -guide.altitude
    zeta[1] = z - z_star
    zeta[5] = zd + (guide.altitude_rate if ctrl.feedforward else 0.0)   # ż* = −(its rate)
    if guide.heaving:
        # the deck's believed heave and the whole ż* (ERRATA 8's ẏ1 = ż − ż*, whatever
        # control.altitude_feedforward says): the timed touchdown needs the vehicle where
        # the plan is, not a ramp's lag behind it (deck_heave)
        zeta[1] += guide.heave
        zeta[5] = zd + guide.altitude_rate + guide.heave_rate
    zeta[2] = phi - ref[0] - (tilt_ref if tilt == 1 else 0.0)
    zeta[3] = theta - ref[1] - (tilt_ref if tilt == 2 else 0.0)
    zeta[4] = psi - ref[2] - (tilt_ref if tilt == 3 else 0.0)
    zeta[6] = phid - (c * xd if tilt == 1 else 0.0)
    zeta[7] = thetad - (c * xd if tilt == 2 else 0.0)
    zeta[8] = psid - (c * xd if tilt == 3 else 0.0)
    if deck.level_force:
        zeta[5 + tilt] -= f_t
    return c, f2, w_time
