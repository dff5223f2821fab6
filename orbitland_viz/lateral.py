"""The lateral axis of ``control.lateral = "stabilized"``: the plate's sideways motion and
the tilt feed-forward that follows it (docs/lateral.md).

The paper drops (28b) for control (ERRATA 11). Here the transverse state is extended by
e_y = y − λ_y*(t_s) and ė_y (:mod:`orbitland_viz.transverse`), with
λ_y*(t) = A_y sin(2πt/T + ϑ_y) at the orbit's period and t_s the schedule time of (22)
(the time, or the vehicle's orbital phase for ``phase-locked``).

Along the constraints the lateral acceleration under (14) is ÿ = −(g − v1)·s_y(q),
s_y = e3_y/(cφcθ), and its first-order lever at λ = 0 is ë_y ≈ a·y_j with a = −g on θ
(y3) for the roll family (32), a = +g on φ (y2) for the pitch family. To follow a plate
that moves sideways the angle y_j is referred to the feed-forward

    r(t_s) = λ̈_y*(t_s)/a,   angle atan(r), its rate ṙ/(1 + r²), its acceleration
    r̈/(1 + r²) − 2 r ṙ²/(1 + r²)²,

which is exact for the roll family (ÿ = −g tanθ with v1 = 0 at ψ = π/2) and exact to first
order for pitch (ÿ = g tanφ/cθ). It depends on the schedule, not on a coordinate: a
feed-forward, not a new holonomic constraint. The acceleration is added to v_j so that the
angle follows its reference under ÿ_j = v_j. For the roll family it reads atan(ν λ_y*).

:class:`LateralReference` is the readable form; the compiled loop of
:mod:`orbitland_viz.loop.lateral_axis` computes the same (tests hold the two together).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constraints import ConstraintFamily
from .scenario import G, Scenario


@dataclass(frozen=True)
class LateralReference:
    """λ_y*(t_s) and the feed-forward of the angle y_j (``index``) with lever ``lever``."""

    amplitude: float      # A_y, m
    period: float         # T, s (the orbit's)
    phase: float          # ϑ_y, rad
    index: int            # j: 1 φ, 2 θ, 3 ψ (the entry of y)
    lever: float          # a = ∂ÿ/∂y_j at λ = 0, m/s² per rad

    @classmethod
    def from_scenario(cls, scenario: Scenario, fam: ConstraintFamily) -> LateralReference:
        p = scenario.platform
        return cls(p.amplitude_y, p.period, p.phase_y, fam.lateral_index,
                   fam.lateral_sign * G)

    @property
    def omega(self) -> float:
        return 2 * math.pi / self.period

    def plate(self, ts: float) -> tuple[float, float, float]:
        """λ_y*, λ̇_y*, λ̈_y* at the schedule time ts."""
        w = self.omega
        arg = w * ts + self.phase
        y = self.amplitude * math.sin(arg)
        return y, self.amplitude * w * math.cos(arg), -w * w * y

    def feedforward(self, ts: float) -> tuple[float, float, float]:
        """The angle atan(λ̈_y*/a), its rate and its acceleration at ts."""
        w = self.omega
        _, yd, ydd = self.plate(ts)
        r, rd = ydd / self.lever, -w * w * yd / self.lever
        rdd = -w * w * r
        q = 1.0 + r * r
        return math.atan(r), rd / q, rdd / q - 2.0 * r * rd * rd / (q * q)

    def extend(self, ts: float, zeta: np.ndarray, y: float, ydot: float
               ) -> tuple[np.ndarray, float]:
        """ζ of 9 entries → 11: the angle y_j referred to the feed-forward, e_y, ė_y
        appended. Returns the new ζ and the acceleration to add to v_j."""
        angle, rate, acc = self.feedforward(ts)
        ly, lyd, _ = self.plate(ts)
        out = np.concatenate([zeta, [y - ly, ydot - lyd]])
        out[1 + self.index] -= angle
        out[5 + self.index] -= rate
        return out, acc
