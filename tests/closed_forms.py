"""Closed forms written by hand from the plant (28) and the definitions (9), (38), ERRATA 6-7,
shared by the tests that hold the AD terms and the controller to them."""

from __future__ import annotations

import math

import numpy as np

from orbitland_viz.loop.attitude import trig
from orbitland_viz.scenario import G as SCENARIO_G

G = 9.81


def s_and_gradient(q):
    """s(q) = cosψ tanθ + sinψ tanφ / cosθ (ERRATA notation) and ∂s/∂(φ, θ, ψ)."""
    _, _, ph, th, ps = q
    s = np.cos(ps) * np.tan(th) + np.sin(ps) * np.tan(ph) / np.cos(th)
    ds_dphi = np.sin(ps) / (np.cos(ph) ** 2 * np.cos(th))
    ds_dtheta = (np.cos(ps) / np.cos(th) ** 2
                 + np.sin(ps) * np.tan(ph) * np.sin(th) / np.cos(th) ** 2)
    ds_dpsi = -np.sin(ps) * np.tan(th) + np.cos(ps) * np.tan(ph) / np.cos(th)
    return s, np.array([ds_dphi, ds_dtheta, ds_dpsi])


def ydd_from_plant(tilt_index: int, q, qd, tau, mass: float, nu: float):
    """ÿ straight from (28) and the definition (9) of a family z = z*, angle_j = rest +
    atan(νx) (j = ``tilt_index``), without L, n, K or w (z* constant)."""
    x, _, ph, th, ps = q
    u = tau[0]
    xdd = -u * (np.cos(ph) * np.sin(th) * np.cos(ps) + np.sin(ph) * np.sin(ps)) / mass
    zdd = G - u * np.cos(ph) * np.cos(th) / mass
    lamd = qd[0]
    c = nu / (1 + nu**2 * x**2)
    dc = -2 * nu**3 * x / (1 + nu**2 * x**2) ** 2
    tilt_dd = c * xdd + dc * lamd**2         # d²/dt² atan(νx)
    ydd = np.array([zdd, *np.asarray(tau[1:], dtype=float)])
    ydd[tilt_index] -= tilt_dd
    return ydd


def lateral_accel_from_plant(q, u: float, mass: float) -> float:
    """ÿ of (28b): −u (cφ sθ sψ − sφ cψ)/m."""
    _, _, ph, th, ps = q
    return -u * (np.cos(ph) * np.sin(th) * np.sin(ps) - np.sin(ph) * np.cos(ps)) / mass


def exact_drag_step(s0: np.ndarray, u: float, mass: float, k: float, wind: np.ndarray,
                    h: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact step of the drag ODE the plant's tests hold its step to: under a held
    attitude and thrust v̇ = a − k(v − w), a = g e_z − u e3/m (z down, g the scenario's),
    so with c = w + a/k, v(h) = c + (v0 − c)e^{−kh} and p(h) = p0 + ch + (v0 − c)(1 −
    e^{−kh})/k. Returns (p(h), v(h)) from the state s0 (12,: p, the Euler angles, v, ...)."""
    cf, sf, ct, st, cp, sp = trig(s0[3], s0[4], s0[5])
    e3 = np.array([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct])
    c = np.asarray(wind) + (np.array([0.0, 0.0, SCENARIO_G]) - u * e3 / mass) / k
    v0 = s0[6:9]
    return (s0[0:3] + c * h + (v0 - c) * (1 - math.exp(-k * h)) / k,
            c + (v0 - c) * math.exp(-k * h))
