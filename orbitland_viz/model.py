"""The VToL UAV model of Section III, in casadi so that it can be differentiated.

- :func:`euler_rotation` is R_b(η_b) of (24).
- :func:`lagrangian_terms` gives B, C, g, G of (29) for q = [x z φ θ ψ], τ = [u τ̄φ τ̄θ τ̄ψ].
- :func:`plant_rhs` is the full feedback-linearized model (28), all 12 states, including the
  y equation (28b) that the controller ignores (ERRATA 11).
- :func:`euler_rate_matrix` is Q(η_b) of (25); :func:`rigid_body_rhs` integrates (26c) with
  J_b instead of assuming η̈ = τ̄, and :func:`body_torque` is the choice of τ_b^b in
  Section III that makes the two agree.

States are ordered x y z φ θ ψ ẋ ẏ ż φ̇ θ̇ ψ̇; z points down (gravity along +e3, ERRATA 10).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from .scenario import G


def euler_rotation(phi, theta, psi):
    """R_b(η_b) of (24), roll-pitch-yaw: Rz(ψ) Ry(θ) Rx(φ). Works on casadi symbols."""
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, st = ca.cos(theta), ca.sin(theta)
    cp, sp = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
        ca.horzcat(ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
        ca.horzcat(-st, sf * ct, cf * ct),
    )


def lagrangian_terms(q, m, gravity=G):
    """B(q), C(q, q̇) (zero), g(q) and G(q) of (29) for the reduced q = [x z φ θ ψ].

    ``gravity``: g, or g + a for a vehicle whose altitude constraint accelerates upwards by
    a (the heaving deck's frame, docs/deck.md): its z row m z̈ − m g with z̈ = −a is
    m·0 − m(g + a), so the frame's acceleration adds to gravity.
    """
    _, _, phi, theta, psi = (q[i] for i in range(5))
    B = ca.diag(ca.vertcat(m, m, 1, 1, 1))
    C = ca.SX.zeros(5, 5)
    g = ca.vertcat(0, -m * gravity, 0, 0, 0)
    rot = euler_rotation(phi, theta, psi)
    Gm = ca.SX.zeros(5, 4)
    Gm[0, 0] = -rot[0, 2]
    Gm[1, 0] = -rot[2, 2]
    Gm[2, 1] = 1
    Gm[3, 2] = 1
    Gm[4, 3] = 1
    return B, C, g, Gm


def plant_rhs(state, inputs, m):
    """(28a)-(28f): the 12-state model with η̈ = τ̄, including ÿ of (28b)."""
    phi, theta, psi = state[3], state[4], state[5]
    u = inputs[0]
    rot = euler_rotation(phi, theta, psi)
    acc = ca.vertcat(0, 0, G) - u * rot[:, 2] / m
    return ca.vertcat(state[6:12], acc, inputs[1:4])


@lru_cache(maxsize=1)
def plant_function() -> ca.Function:
    """casadi Function (state, inputs, m) → ṡ of (28)."""
    s = ca.SX.sym("s", 12)
    u = ca.SX.sym("u", 4)
    m = ca.SX.sym("m")
    return ca.Function("plant28", [s, u, m], [plant_rhs(s, u, m)])


# --- rigid-body rotational dynamics (25)-(27b), numpy -----------------------------------

def euler_rate_matrix(eta: np.ndarray) -> np.ndarray:
    """Q(η_b) of (25): ω_b^b = Q η̇_b for roll-pitch-yaw angles (singular at θ = ±π/2)."""
    phi, theta, _ = eta
    sf, cf = np.sin(phi), np.cos(phi)
    st, ct = np.sin(theta), np.cos(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def euler_rate_matrix_dot(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Q̇(η_b, η̇_b)."""
    phi, theta, _ = eta
    dphi, dtheta, _ = eta_dot
    sf, cf = np.sin(phi), np.cos(phi)
    st, ct = np.sin(theta), np.cos(theta)
    return np.array([
        [0.0, 0.0, -ct * dtheta],
        [0.0, -sf * dphi, cf * ct * dphi - sf * st * dtheta],
        [0.0, -cf * dphi, -sf * ct * dphi - cf * st * dtheta],
    ])


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def body_torque(eta: np.ndarray, eta_dot: np.ndarray, tau_bar: np.ndarray,
                inertia: np.ndarray) -> np.ndarray:
    """τ_b^b = Q^{-T}(M τ̄ + D η̇) of Section III, with M = QᵀJQ and D of (27b)."""
    Q = euler_rate_matrix(eta)
    Qd = euler_rate_matrix_dot(eta, eta_dot)
    J = np.diag(inertia)
    M = Q.T @ J @ Q
    D = Q.T @ _skew(Q @ eta_dot) @ J @ Q + Q.T @ J @ Qd
    return np.linalg.solve(Q.T, M @ tau_bar + D @ eta_dot)


def rigid_body_rhs(state: np.ndarray, thrust: float, torque_b: np.ndarray, m: float,
                   inertia: np.ndarray) -> np.ndarray:
    """(27a) with the rigid-body attitude dynamics (26c), J_b ω̇ = −ω×J_bω + τ_b.

    The Euler accelerations follow from ω = Q η̇: η̈ = Q⁻¹(ω̇ − Q̇ η̇).
    """
    eta, eta_dot = state[3:6], state[9:12]
    Q = euler_rate_matrix(eta)
    Qd = euler_rate_matrix_dot(eta, eta_dot)
    J = np.diag(inertia)
    w = Q @ eta_dot
    w_dot = np.linalg.solve(J, torque_b - np.cross(w, J @ w))
    eta_ddot = np.linalg.solve(Q, w_dot - Qd @ eta_dot)
    phi, theta, psi = eta
    e3 = np.array([
        np.cos(phi) * np.sin(theta) * np.cos(psi) + np.sin(phi) * np.sin(psi),
        np.cos(phi) * np.sin(theta) * np.sin(psi) - np.sin(phi) * np.cos(psi),
        np.cos(phi) * np.cos(theta),
    ])
    acc = np.array([0.0, 0.0, G]) - thrust * e3 / m
    return np.concatenate([state[6:12], acc, eta_ddot])
