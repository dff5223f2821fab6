"""Dryden turbulence: seeded gust velocities at the control instants, made before the loop.

The spectra are the Dryden forms of MIL-F-8785C and MIL-HDBK-1797 (low altitude), in the
temporal frequency ω = VΩ (V the airspeed that carries the frozen turbulence past the
vehicle), one-sided so that ∫₀^∞ Φ dω = σ²::

    Φ_u(ω) = σ_u² (2 L_u / (π V)) / (1 + (L_u ω / V)²)
    Φ_v(ω) = σ_v² (L_v / (π V)) (1 + 3 (L_v ω / V)²) / (1 + (L_v ω / V)²)²      (same for w)

i.e. the shaping filters H_u(s) = σ_u √(2L_u/(πV)) / (1 + (L_u/V)s) and
H_v(s) = σ_v √(L_v/(πV)) (1 + √3 (L_v/V)s) / (1 + (L_v/V)s)², driven by white noise of
two-sided intensity π. They are realised in state space and discretised exactly over the
control step (the covariance of the discrete noise by Van Loan's method), started in their
stationary distribution, so each component is a stationary Gaussian process with exactly
the variance σ² and the spectrum above (tests/test_dryden.py checks both).

Low-altitude parameters (MIL-HDBK-1797, h in ft, valid for 10 ft ≤ h ≤ 1000 ft; a hovering
quadrotor is below that, so h is clamped to 10 ft):

    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
    σ_u = σ_v = σ (``uncertainty.wind_gust_intensity``),  σ_w = σ (0.177 + 0.000823 h)^0.4.

u lies along the mean horizontal wind (x when there is none), v across it, w vertical
(+z, down, in the paper's frame). V = max(|wind_mean|, V_MIN): a hovering vehicle has no
airspeed of its own, and the frozen-turbulence picture needs the air to move past it.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy.linalg import expm

FT = 0.3048             # m per ft
H_MIN_FT = 10.0         # the low-altitude model's lowest height
V_MIN = 1.0             # m/s, the least airspeed that carries the turbulence


def scales(altitude: float, sigma: float) -> tuple[tuple[float, float, float],
                                                     tuple[float, float, float]]:
    """((L_u, L_v, L_w) in m, (σ_u, σ_v, σ_w) in m/s) at ``altitude`` (m)."""
    h = max(altitude / FT, H_MIN_FT)
    q = 0.177 + 0.000823 * h
    lu = h / q ** 1.2 * FT
    lw = h * FT
    return (lu, lu, lw), (sigma, sigma, sigma * q ** 0.4)


def psd(omega: np.ndarray, sigma: float, length: float, airspeed: float, *,
        longitudinal: bool) -> np.ndarray:
    """The one-sided Dryden spectrum Φ(ω) of one component, (m/s)²/(rad/s)."""
    a = length * np.asarray(omega, dtype=float) / airspeed
    if longitudinal:
        return sigma**2 * 2 * length / (math.pi * airspeed) / (1 + a * a)
    return sigma**2 * length / (math.pi * airspeed) * (1 + 3 * a * a) / (1 + a * a) ** 2


def _filter(sigma: float, length: float, airspeed: float, longitudinal: bool):
    """(A, B, C) of the shaping filter H(s), unit-intensity-π white noise in."""
    tau = length / airspeed
    if longitudinal:
        k = sigma * math.sqrt(2 * length / (math.pi * airspeed))
        return np.array([[-1 / tau]]), np.array([[1 / tau]]), np.array([[k]])
    k = sigma * math.sqrt(length / (math.pi * airspeed))
    # H = k (1 + √3 τ s)/(1 + τ s)² in controllable canonical form
    a = np.array([[0.0, 1.0], [-1 / tau**2, -2 / tau]])
    b = np.array([[0.0], [1.0]])
    c = k * np.array([[1 / tau**2, math.sqrt(3) / tau]])
    return a, b, c


def _component(n: int, dt: float, sigma: float, length: float, airspeed: float,
               longitudinal: bool, rng: np.random.Generator) -> np.ndarray:
    a, b, c = _filter(sigma, length, airspeed, longitudinal)
    m = a.shape[0]
    qc = math.pi * (b @ b.T)                 # white noise of two-sided intensity π
    # Van Loan: exp([[-A, Qc], [0, Aᵀ]] dt) gives Φ = e^{A dt} and Q_d = Φ ∫ e^{-As}Qc e^{-Aᵀs}
    big = np.zeros((2 * m, 2 * m))
    big[:m, :m], big[:m, m:], big[m:, m:] = -a, qc, a.T
    e = expm(big * dt)
    phi = e[m:, m:].T
    qd = phi @ e[:m, m:]
    qd = 0.5 * (qd + qd.T)
    p = _stationary(phi, qd)             # start in the stationary distribution
    lq = np.linalg.cholesky(qd)
    lp = np.linalg.cholesky(p)
    x0 = lp @ rng.standard_normal(m)
    white = rng.standard_normal((n, m)) @ lq.T
    return _recursion(phi, c[0].copy(), x0, white)


@nb.njit(cache=True)
def _recursion(phi, c, x0, white):
    """y_k = c·x_k, x_{k+1} = Φ x_k + e_k."""
    n, m = white.shape
    x = x0.copy()
    nxt = np.empty(m)
    out = np.empty(n)
    for k in range(n):
        acc = 0.0
        for i in range(m):
            acc += c[i] * x[i]
        out[k] = acc
        for i in range(m):
            v = white[k, i]
            for j in range(m):
                v += phi[i, j] * x[j]
            nxt[i] = v
        for i in range(m):
            x[i] = nxt[i]
    return out


def _stationary(phi: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """P with P = Φ P Φᵀ + Q_d (vectorised: (I − Φ⊗Φ) vec P = vec Q_d)."""
    m = phi.shape[0]
    vec = np.linalg.solve(np.eye(m * m) - np.kron(phi, phi), qd.reshape(-1))
    p = vec.reshape(m, m)
    return 0.5 * (p + p.T)


def gusts(n: int, dt: float, sigma: float, wind_mean: tuple[float, float, float],
          altitude: float, seed: int) -> np.ndarray:
    """(n, 3) gust velocities at t = k dt in the paper's frame (x, y, z), m/s; zeros for
    σ = 0. Reproducible from ``seed``."""
    out = np.zeros((n, 3))
    if sigma <= 0.0 or n == 0:
        return out
    wm = np.asarray(wind_mean, dtype=float)
    airspeed = max(float(np.linalg.norm(wm)), V_MIN)
    (lu, lv, lw), (su, sv, sw) = scales(altitude, sigma)
    rng = np.random.default_rng(seed)
    u = _component(n, dt, su, lu, airspeed, True, rng)
    v = _component(n, dt, sv, lv, airspeed, False, rng)
    w = _component(n, dt, sw, lw, airspeed, False, rng)
    heading = math.atan2(wm[1], wm[0]) if math.hypot(wm[0], wm[1]) > 0 else 0.0
    ch, sh = math.cos(heading), math.sin(heading)
    out[:, 0] = ch * u - sh * v
    out[:, 1] = sh * u + ch * v
    out[:, 2] = w
    return out
