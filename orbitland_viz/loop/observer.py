"""The disturbance observer (``control.disturbance_observer``, docs/robustness.md): integral
action against what the plant does that the model does not (its errors, the wind).

Per axis j of (28a)-(28c) the model is v̇_j = a_j + d_j, ḋ_j = 0, with a the acceleration
of the commanded thrust on the model's mass, a = g e_z − u e3/m. The observer
v̂̇ = a + d̂ + l1 (v − v̂), d̂̇ = l2 (v − v̂) on the measured v gives
d̂ = l2/(s² + l1 s + l2)·d (l1 = 2ω_o, l2 = ω_o²: a double pole at −ω_o).
:mod:`~orbitland_viz.loop.feedback`, :mod:`~orbitland_viz.loop.transverse_state` and
:mod:`~orbitland_viz.loop.lateral_axis` cancel d̂ through the thrust (z), the tilt
reference (x) and the steering angle (y). Off (l2 = 0), none of it runs.
"""

from __future__ import annotations

from typing import NamedTuple

from .attitude import e3
from .jit import helper, stage


class DisturbanceObserver(NamedTuple):
    """The observer's gains. Built by :func:`orbitland_viz.loop.build.disturbance_observer`."""

    l1: float
    l2: float
    #: |d̂_j| ≤ limit, m/s² (a bound against a wild start, far above any drag)
    limit: float


NO_OBSERVER = DisturbanceObserver(0.0, 0.0, 0.0)


@stage
def start(x0, v_hat, d_hat, ring):
    """The observer's state: v̂ (m/s) from the measured velocity at t = 0, d̂ = 0 (m/s²),
    and the ring of commanded thrusts aligned with the delayed measurement, (delay + 1, 2):
    [u, u without d̂_z] per slot."""
    for j in range(3):
        v_hat[j] = x0[6 + j]
        d_hat[j] = 0.0
    for i in range(ring.shape[0]):
        ring[i, 0] = 0.0
        ring[i, 1] = 0.0


@stage
def correct(dob, v_hat, d_hat, meas, dt):
    """The correction from the measured velocity ``meas[6:9]``."""
    if dob.l2 > 0.0:
        for j in range(3):
            e_v = meas[6 + j] - v_hat[j]
            d_hat[j] = min(max(d_hat[j] + dt * dob.l2 * e_v, -dob.limit), dob.limit)
            v_hat[j] += dt * dob.l1 * e_v


@stage
def predict(dob, v_hat, d_hat, ring, u, v0, mass, trig, k, dt, g):
    """The prediction over the step, with the thrust commanded when the measured state was
    the true one (the delay's ring), on the measured attitude ``trig``.

    The horizontal rows take the thrust without d̂_z, m(g − v0)/(cφcθ): d̂_z makes the
    delivered thrust the intended one (a mass or thrust gain error scales the whole
    thrust vector), and predicting x with the commanded one would make the x observer
    cancel the correction's horizontal part (a 10 % mass error would then soften the orbit
    by ~10 %).
    """
    if dob.l2 > 0.0:
        predicted(v_hat, d_hat, ring, u, v0, mass, trig, k, dt, g)


@helper
def predicted(v_hat, d_hat, ring, u, v0, mass, trig, k, dt, g):
    """:func:`predict` with the observer on."""
    cf, ct = trig[0], trig[2]
    n = ring.shape[0]
    slot = k % n
    ring[slot, 0] = u
    ring[slot, 1] = mass * (g - v0) / (cf * ct)
    old = (k + 1) % n
    u_z, u_h = ring[old, 0] / mass, ring[old, 1] / mass
    m_x, m_y, m_z = e3(trig)
    v_hat[0] += dt * (d_hat[0] - u_h * m_x)
    v_hat[1] += dt * (d_hat[1] - u_h * m_y)
    v_hat[2] += dt * (d_hat[2] + g - u_z * m_z)
