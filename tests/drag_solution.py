"""The exact step of the drag ODE, the closed form the plant's tests hold its step to.

Under a held attitude and thrust, v̇ = a − k(v − w) with a = g e_z − u e3/m (z down), so
with c = w + a/k: v(h) = c + (v0 − c)e^{−kh} and p(h) = p0 + ch + (v0 − c)(1 − e^{−kh})/k.
"""

from __future__ import annotations

import math

import numpy as np

from orbitland_viz.loop.attitude import trig
from orbitland_viz.scenario import G


def exact_drag_step(s0: np.ndarray, u: float, mass: float, k: float, wind: np.ndarray,
                    h: float) -> tuple[np.ndarray, np.ndarray]:
    """(p(h), v(h)) from the state s0 (12,: p, the Euler angles, v, ...) after h s."""
    cf, sf, ct, st, cp, sp = trig(s0[3], s0[4], s0[5])
    e3 = np.array([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct])
    c = np.asarray(wind) + (np.array([0.0, 0.0, G]) - u * e3 / mass) / k
    v0 = s0[6:9]
    return (s0[0:3] + c * h + (v0 - c) * (1 - math.exp(-k * h)) / k,
            c + (v0 - c) * math.exp(-k * h))
