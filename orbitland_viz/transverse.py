"""Transverse linearization (16)-(19) along the orbit (34), and its Gramian (42)-(43).

ζ = [I, y, ẏ] ∈ R^{2m+1}; ζ̇ = A(t) ζ + V(t)ᵀ v (17) with A and V of (18). The
coefficients κ1, κ2, κ3, ρ come from the AD terms g_y*, g_ẏ*, g_v* of
:mod:`orbitland_viz.constraints`, evaluated on the orbit, never from the printed (37)
(whose κ2 is half the right value, ERRATA 6). Only for teaching, ``kappa2_scale = 0.5``
(``control.kappa2 = "printed"``) builds A(t) with the printed κ2; :meth:`coefficients`
stays the derived one, and :func:`closed_loop_multipliers` tells what gains designed on
that A(t) do to the true one.

With ``lateral=True`` (``control.lateral = "stabilized"``, docs/lateral.md) ζ gains
e_y = y − λ_y*(t) and ė_y, 2m+3 = 11 states. The extra rows of A and the extra column
of V are the first-order terms a_y, b_y, c_y of the lateral acceleration (28b) under (14),
also by AD:

    d/dt e_y = ė_y,   d/dt ė_y = a_y(t)ᵀ y + b_y(t)ᵀ ẏ + c_y(t)ᵀ v.

The lateral acceleration vanishes on the constraint manifold, so I does not enter it and
the I-row does not see e_y: the extension is a cascade y → e_y.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from .constraints import ConstraintFunctions, orbit, orbit_position
from .vectorize import VectorizedFunction, vectorize

M_INPUTS = 4
N_STATES = 2 * M_INPUTS + 1
#: ζ with the lateral states e_y, ė_y appended (``control.lateral = "stabilized"``).
N_STATES_LATERAL = N_STATES + 2


@dataclass(frozen=True)
class Orbit:
    """λ*(t) = A_λ sin(2πt/T + ϑ_λ) of (34)."""

    amplitude: float
    period: float
    phase: float

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return orbit(t, self.amplitude, self.period, self.phase)

    def position(self, t) -> np.ndarray:
        """λ*(t) alone, bit for bit ``self(t)[0]``."""
        return orbit_position(t, self.amplitude, self.period, self.phase)


@cache
def vectorized_transverse(fns: ConstraintFunctions) -> VectorizedFunction:
    """κ1, κ2, κ3, ρ of (19) as a numpy-vectorised replay of the AD Function."""
    return vectorize(fns.transverse)


@cache
def vectorized_limit(fns: ConstraintFunctions) -> VectorizedFunction:
    """α, β, γ of the limit system (3) as a numpy-vectorised replay: the design checks
    them on every call, where building a casadi ``map`` would cost ~0.3 ms."""
    return vectorize(fns.limit)


@cache
def vectorized_lateral(fns: ConstraintFunctions) -> VectorizedFunction:
    """a_y, b_y, c_y and the on-manifold lateral acceleration of ConstraintFunctions.lateral."""
    return vectorize(fns.lateral)


class TransverseSystem:
    """A(t) (18a) and V(t) (18b) of the periodic linear system (17), vectorised over t.

    ``lateral``: the 11-state extension by e_y, ė_y (module docstring). ``kappa2_scale``
    multiplies κ2 in A(t): 1 is (19b); 0.5 is the typo printed in (36a)/(37b), ERRATA 6.
    ``heave``: on a deck that heaves periodically, the coefficients in its frame
    (docs/deck.md): κ2's tilt entry times (g + a)/g·(1 + r²s²)/(1 + s²) and ρ times r, with
    r = g/(g + a) and s the tilt's tangent, from the AD terms of the levelled constraint.
    """

    #: time arrays whose coefficients are kept: a design's five (see :meth:`prefetch`) and
    #: the Riccati solver's further refinements
    MEMO_SIZE = 8

    def __init__(self, fns: ConstraintFunctions, p: np.ndarray, orb: Orbit, *,
                 lateral: bool = False, kappa2_scale: float = 1.0,
                 heave: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self.fns = fns
        #: a(t) = λ̈_z*(t), the heaving deck's upward acceleration, with ``fns`` from
        #: :func:`~orbitland_viz.constraints.heave_functions` (p's fourth entry per time)
        self.heave = heave
        self.kappa2_scale = float(kappa2_scale)
        self.p = np.asarray(p, dtype=float)
        n_p = self.p.size + (heave is not None)
        if fns.transverse.size1_in(2) != n_p:
            raise ValueError(f"these constraint Functions take {fns.transverse.size1_in(2)} "
                             f"parameters, the system hands {n_p}: a heaving deck needs "
                             f"constraints.heave_functions, a still one constraints.functions")
        self.orbit = orb
        self.period = orb.period
        self.lateral = bool(lateral)
        self.n_states = N_STATES_LATERAL if self.lateral else N_STATES
        self._fn = vectorized_transverse(fns)
        self._lat = vectorized_lateral(fns) if self.lateral else None
        # A(t) and B(t) are asked for on the same times: keep the last few, by their bytes.
        self._memo: OrderedDict[bytes, tuple] = OrderedDict()

    def coefficients(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """κ1 (k,), κ2 (k,m), κ3 (k,m), ρ (k,m) of (19) at the times t."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        hit = self._memo.get(t.tobytes())
        if hit is not None:
            return hit[0]
        self.prefetch(t)
        return self._memo[t.tobytes()][0]

    def prefetch(self, *times: np.ndarray) -> None:
        """Evaluate the coefficients (and the lateral ones) at several time arrays in one
        replay of the AD functions; later calls at exactly these times find them.

        A replay costs per instruction, nearly whatever the batch (~0.15 ms on the paper's
        family), and a design asks at five sets of times (the Gramian's, the pole
        estimate's, the Riccati solver's probe and first grids, the gain table's). The
        orbit is evaluated per array, as alone: a realized orbit (docs/harmonics.md) is
        not batch-invariant to the bit, while the replay is elementwise.
        """
        ts = [np.atleast_1d(np.asarray(t, dtype=float)) for t in times]
        orbs = [self.orbit(t) for t in ts]
        lam = np.concatenate([o[0] for o in orbs])[None, :]
        lamd = np.concatenate([o[1] for o in orbs])[None, :]
        p = self.p[:, None]
        if self.heave is not None:
            acc = np.concatenate([np.broadcast_to(self.heave(t), t.shape) for t in ts])
            p = np.vstack([np.repeat(p, acc.size, axis=1), acc[None, :]])
        k1, k2, k3, rho = self._fn(lam, lamd, p)
        lat = self._lat(lam, lamd, p)[:4] if self._lat is not None else None
        start = 0
        for t in ts:
            sl = slice(start, start + t.size)
            start += t.size
            coef = (k1[0, 0, sl], k2[:, 0, sl].T, k3[:, 0, sl].T, rho[:, 0, sl].T)
            lateral = (None if lat is None else
                       (lat[0][:, 0, sl].T, lat[1][:, 0, sl].T, lat[2][:, 0, sl].T,
                        lat[3][0, 0, sl]))
            self._memo[t.tobytes()] = (coef, lateral)
            self._memo.move_to_end(t.tobytes())
        while len(self._memo) > self.MEMO_SIZE:
            self._memo.popitem(last=False)

    def lateral_coefficients(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                np.ndarray]:
        """a_y, b_y, c_y (k, m) and the on-manifold lateral acceleration f (k,) at t."""
        if self._lat is None:
            raise ValueError("this transverse system has no lateral states (lateral=False)")
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.tobytes() not in self._memo:
            self.prefetch(t)
        return self._memo[t.tobytes()][1]

    def A(self, t) -> np.ndarray:
        """(18a): [[κ1, κ2ᵀ, κ3ᵀ], [0, O, I], [0, O, O]], shape (k, n, n).

        Lateral: two more rows and columns, d/dt e_y = ė_y, d/dt ė_y = a_yᵀy + b_yᵀẏ.
        """
        k1, k2, k3, _ = self.coefficients(t)
        k = k1.size
        m = M_INPUTS
        n = self.n_states
        out = np.zeros((k, n, n))
        out[:, 0, 0] = k1
        out[:, 0, 1:1 + m] = self.kappa2_scale * k2     # × 1.0 is exact
        out[:, 0, 1 + m:N_STATES] = k3
        out[:, 1:1 + m, 1 + m:N_STATES] = np.eye(m)
        if self.lateral:
            a, b, _, _ = self.lateral_coefficients(t)
            out[:, N_STATES, N_STATES + 1] = 1.0
            out[:, N_STATES + 1, 1:1 + m] = a
            out[:, N_STATES + 1, 1 + m:N_STATES] = b
        return out

    def V(self, t) -> np.ndarray:
        """(18b): [ρ, O, I], shape (k, m, n); lateral: [ρ, O, I, 0, c_y]."""
        _, _, _, rho = self.coefficients(t)
        k = rho.shape[0]
        m = M_INPUTS
        out = np.zeros((k, m, self.n_states))
        out[:, :, 0] = rho
        out[:, :, 1 + m:N_STATES] = np.eye(m)
        if self.lateral:
            _, _, c, _ = self.lateral_coefficients(t)
            out[:, :, N_STATES + 1] = c
        return out

    def B(self, t) -> np.ndarray:
        """V(t)ᵀ, the input matrix of (17), shape (k, 2m+1, m)."""
        return np.transpose(self.V(t), (0, 2, 1))


def _expm_small(M: np.ndarray, order: int = 12) -> np.ndarray:
    """Batched matrix exponential by a Taylor series with scaling and squaring.

    The Magnus steps here have norms around 1, where a 12th-order series after scaling
    to norm ≤ 1/2 is accurate to the first term it leaves out, 0.5¹³/13! ≈ 2e-14 relative
    at worst (~1e-16 when the powers of the matrix shrink, as they usually do), and far
    cheaper than scipy's expm over a batch.
    """
    norm = float(np.max(np.abs(M).sum(axis=-1)))
    squarings = max(0, int(np.ceil(np.log2(max(norm, 1e-300) / 0.5))))
    X = M / 2.0**squarings
    # Σ X^k / k! by Paterson-Stockmeyer in powers of X^4: 5 products instead of 12
    c = [1.0 / math.factorial(k) for k in range(order + 1)] + [0.0] * 3
    powers = [None, X, X @ X]
    powers.append(powers[2] @ X)
    X4 = powers[2] @ powers[2]
    diag = np.arange(M.shape[-1])

    def cubic(i: int) -> np.ndarray:
        P = c[i + 1] * X + c[i + 2] * powers[2] + c[i + 3] * powers[3]
        P[..., diag, diag] += c[i]
        return P

    top = 4 * (order // 4)
    E = cubic(top)
    for i in range(top - 4, -1, -4):
        E = cubic(i) + X4 @ E
    for _ in range(squarings):
        E = E @ E
    return E


def _prefix_products(steps: np.ndarray) -> np.ndarray:
    """Y_0 = I, Y_k+1 = Y_k S_k for a stack S of K matrices: (K + 1, n, n).

    In blocks of L ~ sqrt(K): the products within each block, all blocks at once (L
    batched products), then each block's start (B sequential ones) applied to its block
    (one batched product), instead of K single products.
    """
    K, n, _ = steps.shape
    L = max(1, math.isqrt(K - 1) + 1)
    B = -(-K // L)
    pad = np.broadcast_to(np.eye(n), (B * L - K, n, n))
    S = np.concatenate([steps, pad]).reshape(B, L, n, n)
    within = np.empty_like(S)                  # within[b, i] = S[b, 0] … S[b, i]
    within[:, 0] = S[:, 0]
    for i in range(1, L):
        within[:, i] = within[:, i - 1] @ S[:, i]
    starts = np.empty((B, n, n))               # Y at the start of each block
    starts[0] = np.eye(n)
    for b in range(1, B):
        starts[b] = starts[b - 1] @ within[b - 1, L - 1]
    Y = np.empty((K + 1, n, n))
    Y[0] = np.eye(n)
    Y[1:] = (starts[:, None] @ within).reshape(-1, n, n)[:K]
    return Y


def gramian_times(period: float, n_steps: int) -> np.ndarray:
    """Where :func:`controllability_gramian` evaluates (17): both Gauss points of each of
    the ``n_steps`` Magnus steps, then the ``n_steps + 1`` nodes of Simpson's rule."""
    h = period / n_steps
    t = np.linspace(0.0, period, n_steps + 1)
    c = np.sqrt(3) / 6
    return np.concatenate([t[:-1] + (0.5 - c) * h, t[:-1] + (0.5 + c) * h, t])


def controllability_gramian(system: TransverseSystem, n_steps: int = 128
                            ) -> tuple[np.ndarray, float]:
    """Z of (42) with X of (43), and its smallest eigenvalue.

    Y = X⁻¹ solves Ẏ = −Y A, integrated with the 4th-order Gauss-Legendre Magnus step
    (A(t) is nilpotent here, strictly upper triangular without the lateral rows, but the
    step does not rely on that), and
    Z = ∫ Y Vᵀ V Yᵀ dt by the composite Simpson rule on the same grid.
    """
    if n_steps % 2:
        raise ValueError("n_steps must be even for Simpson's rule")
    T = system.period
    h = T / n_steps
    # A at both Gauss points and V at the nodes from one evaluation of the coefficients
    # (the system keeps the last few, so V below finds them): it costs as much for 385
    # times as for 128
    times = gramian_times(T, n_steps)
    A_all = system.A(times)
    A1, A2 = A_all[:n_steps], A_all[n_steps:2 * n_steps]
    omega = 0.5 * h * (A1 + A2) + (np.sqrt(3) / 12) * h**2 * (A2 @ A1 - A1 @ A2)
    steps = _expm_small(-omega)                    # Y_{k+1} = Y_k expm(−Ω_k)
    Y = _prefix_products(steps)
    V = system.V(times)[2 * n_steps:]
    YVt = Y @ np.transpose(V, (0, 2, 1))
    integrand = YVt @ np.transpose(YVt, (0, 2, 1))
    wts = np.ones(n_steps + 1)
    wts[1:-1:2] = 4
    wts[2:-1:2] = 2
    Z = (h / 3) * np.tensordot(wts, integrand, axes=1)
    Z = 0.5 * (Z + Z.T)
    return Z, float(np.linalg.eigvalsh(Z)[0])


def closed_loop_multipliers(system: TransverseSystem, gain: Callable[[float], np.ndarray],
                            rtol: float = 1e-10) -> np.ndarray:
    """Floquet multipliers of ζ̇ = (A(t) − B(t) K(t)) ζ over one period, with the gain
    ``gain(t)`` = K(t) of (22) (a design's ``riccati.gain``, Γ⁻¹ B(t)ᵀ R(t)): the
    eigenvalues of the monodromy matrix, integrated by scipy's DOP853.

    With the design's own ``system`` they are the solver's multipliers (an independent
    check of them); with the true system under gains designed on a wrong A(t) (the printed
    κ2, which leaves B(t) as it is), they say whether the real loop is still stable.
    """
    from scipy.integrate import solve_ivp

    n = system.n_states

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        A, B = system.A(t)[0], system.B(t)[0]
        K = np.asarray(gain(t), dtype=float).reshape(B.shape[1], n)
        return ((A - B @ K) @ y.reshape(n, n)).ravel()

    sol = solve_ivp(rhs, (0.0, system.period), np.eye(n).ravel(), method="DOP853",
                    rtol=rtol, atol=rtol * 1e-2)
    if not sol.success:
        raise ArithmeticError(f"the monodromy integration failed: {sol.message}")
    return np.linalg.eigvals(sol.y[:, -1].reshape(n, n))
