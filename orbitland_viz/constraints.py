"""Virtual holonomic constraints (2) and every term built on them, by automatic differentiation.

A constraint family is data: four functions f_z, f_φ, f_θ, f_ψ of λ in (30), with x = λ.
Everything else follows from the general construction of Section II, differentiated by
casadi rather than copied from the closed forms printed in Section IV (several of those are
wrong, see ERRATA 2-6):

- ι(q) with ι(q)ᵀG(q) = 0, normalised so that its x entry is 1 (the passive equation then
  reads m λ̈ + … = …, as in ERRATA 6);
- α, β, γ of the virtual limit system (3), from (5);
- L and n of (11)-(12), K and w of (13) (with the n-term, ERRATA 2), the feedback
  transformation (14);
- g_y, g_ẏ, g_v of (15a), the first-order terms of (39)-(41);
- the transverse coefficients κ1, κ2, κ3, ρ of (19) and ρ̄ of (23);
- the integral of motion (6)-(7) and, for the harmonic limit system (33), its closed
  form (38) and the orbit (34);
- the lateral terms of ``control.lateral = "stabilized"`` (docs/lateral.md): the lateral
  acceleration ÿ of (28b) under the feedback transformation (14), its first-order terms
  a_y, b_y, c_y along the orbit (the two rows that extend (17)-(18)), and c̄_y at the
  measured state (the lateral column of V̄ in (22), as ρ̄ (23) is for I).

Coordinates: q = [x z φ θ ψ], ς = [y1 y2 y3 y4 λ] with y_i = q_{i+1} − f_i(λ) (9).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from .model import euler_rotation, lagrangian_terms
from .scenario import CONSTRAINT_FAMILIES, G

Shape = Callable[[ca.SX, ca.SX, ca.SX], tuple]


@dataclass(frozen=True)
class ConstraintFamily:
    """(30): x = λ, z = f_z(λ), φ = f_φ(λ), θ = f_θ(λ), ψ = f_ψ(λ).

    ``shape(λ, ν, z*)`` returns (f_z, f_φ, f_θ, f_ψ) as casadi expressions; it is the
    only definition the AD terms use. ``tilt_index`` (1, 2 or 3: the entry of y that
    carries atan(νλ)), ``rest_angles`` (φ, θ, ψ at λ = 0) and the lateral lever
    (``lateral_index``: the entry y_j that steers y, with ë_y ≈ ``lateral_sign``·g·y_j at
    λ = 0, docs/lateral.md) describe the same family in the form the compiled loop of
    :mod:`orbitland_viz.loop` takes; tests check them against the AD terms.
    """

    name: str
    description: str
    shape: Shape
    tilt_index: int
    rest_angles: tuple[float, float, float]
    lateral_index: int = 0          # 0: not declared; control.lateral then refuses it
    lateral_sign: float = 0.0


def _roll_shape(lam, nu, z_star):
    return z_star, ca.atan(nu * lam), 0 * lam, 0 * lam + np.pi / 2


def _pitch_shape(lam, nu, z_star):
    return z_star, 0 * lam, ca.atan(nu * lam), 0 * lam


FAMILIES: dict[str, ConstraintFamily] = {
    "roll": ConstraintFamily(
        "roll", "(32): z = z*, φ = atan(νλ), θ = 0, ψ = π/2 (the paper's choice)",
        _roll_shape, tilt_index=1, rest_angles=(0.0, 0.0, np.pi / 2),
        lateral_index=2, lateral_sign=-1.0),
    "pitch": ConstraintFamily(
        "pitch", "z = z*, φ = 0, θ = atan(νλ), ψ = 0 (tilts in pitch; same limit system (33))",
        _pitch_shape, tilt_index=2, rest_angles=(0.0, 0.0, 0.0),
        lateral_index=1, lateral_sign=1.0),
}
assert tuple(FAMILIES) == CONSTRAINT_FAMILIES


def family(name: str) -> ConstraintFamily:
    return FAMILIES[name]


@dataclass(frozen=True)
class ConstraintFunctions:
    """casadi Functions of one family. Parameters p = [m, ν, z*] come last in each call.

    - ``limit(λ, p) → (α, β, γ)`` of (5);
    - ``coords(ς, ς̇, p) → (q, q̇)`` and ``inverse(q, q̇, p) → (ς, ς̇)``, (9)-(11);
    - ``feedback(ς, ς̇, p) → (L, n, K, w)`` of (12)-(13);
    - ``iota(q, p) → ι`` and ``s(q, p)`` = −ι_z (ERRATA notation s(q));
    - ``first_order(y, ẏ, v, λ, λ̇, λ̈, p) → (g_y, g_ẏ, g_v)`` of (15a);
    - ``transverse(λ, λ̇, p) → (κ1, κ2, κ3, ρ)`` of (19) on the limit system;
    - ``rho_bar(ς, ς̇, p) → ρ̄`` of (23), on the measured state;
    - ``lateral_accel(ς, ς̇, v, p) → ÿ``: (28b) with u = τ1 of (14), τ = K⁻¹(v − w);
    - ``lateral(λ, λ̇, p) → (a_y, b_y, c_y, f, ∂f/∂λ, ∂f/∂λ̇)`` on the orbit (y = ẏ = v = 0):
      ë_y ≈ a_yᵀy + b_yᵀẏ + c_yᵀv + f(λ, λ̇) − λ̈_y*(t), with f the lateral acceleration
      on the constraint manifold (zero for both families, which the design checks);
    - ``lateral_bar(ς, ς̇, p) → c̄_y = ∂ÿ/∂v`` at the measured state.
    """

    family: ConstraintFamily
    limit: ca.Function
    coords: ca.Function
    inverse: ca.Function
    feedback: ca.Function
    iota: ca.Function
    first_order: ca.Function
    transverse: ca.Function
    rho_bar: ca.Function
    lateral_accel: ca.Function
    lateral: ca.Function
    lateral_bar: ca.Function


def _cofactor_null(Gm: ca.SX) -> ca.SX:
    """A vector ι with ιᵀG = 0 for an n×(n−1) matrix G: signed maximal minors."""
    n = Gm.shape[0]
    rows = []
    for i in range(n):
        keep = [r for r in range(n) if r != i]
        rows.append((-1) ** i * ca.det(Gm[keep, :]))
    return ca.vertcat(*rows)


def functions(which: str | ConstraintFamily = "roll") -> ConstraintFunctions:
    """The casadi Functions of the general construction for a family (by name or as data)."""
    return _functions(FAMILIES[which] if isinstance(which, str) else which)


def heave_functions(which: str | ConstraintFamily = "roll") -> ConstraintFunctions:
    """The family's Functions in the frame of a heaving deck that the vehicle follows
    (docs/deck.md): every Function takes p = [m, ν, z*, a], a = λ̈_z the deck's upward
    acceleration. Gravity becomes g + a (:func:`~orbitland_viz.model.lagrangian_terms`) and
    the tilt entry is levelled as the compiled loop flies it, tan φ* = r tan f(λ) with
    r = g/(g + a), so that (g + a) tan φ* is the still deck's force. At a = 0 they are
    :func:`functions`' (tests)."""
    return _functions(FAMILIES[which] if isinstance(which, str) else which, True)


def _levelled(shape: Shape, tilt_index: int, r: ca.SX) -> Shape:
    """``shape`` with its tilt entry (1: φ, 2: θ, 3: ψ) f replaced by atan(r tan f)."""
    def levelled(lam, nu, z_star):
        out = list(shape(lam, nu, z_star))
        out[tilt_index] = ca.atan(r * ca.tan(out[tilt_index]))
        return tuple(out)
    return levelled


def _build_functions(fam: ConstraintFamily, heave: bool = False) -> ConstraintFunctions:
    """Build the casadi Functions of the general construction (:func:`_functions` caches
    them per family; undecorated so that mutation testing can reach it); with ``heave``,
    in the heaving deck's frame (:func:`heave_functions`)."""
    m, nu, z_star = ca.SX.sym("m"), ca.SX.sym("nu"), ca.SX.sym("z_star")
    shape, gravity = fam.shape, G
    if heave:
        a = ca.SX.sym("a")
        p = ca.vertcat(m, nu, z_star, a)
        gravity = G + a
        shape = _levelled(fam.shape, fam.tilt_index, G / gravity)
    else:
        p = ca.vertcat(m, nu, z_star)
    y, yd, v = ca.SX.sym("y", 4), ca.SX.sym("yd", 4), ca.SX.sym("v", 4)
    lam, lamd, lamdd = ca.SX.sym("lam"), ca.SX.sym("lamd"), ca.SX.sym("lamdd")
    sig = ca.vertcat(y, lam)
    sigd = ca.vertcat(yd, lamd)

    # (9): q as a function of ς; the inverse is explicit because x = λ.
    def q_of(y_, lam_):
        fz, fphi, ftheta, fpsi = shape(lam_, nu, z_star)
        return ca.vertcat(lam_, fz + y_[0], fphi + y_[1], ftheta + y_[2], fpsi + y_[3])

    q = q_of(y, lam)
    L = ca.jacobian(q, sig)                      # (12a)
    qd = L @ sigd                                 # (11a)
    n_vec = ca.jacobian(qd, sig) @ sigd           # (12b): L̇ ς̇
    B, Cm, gvec, Gm = lagrangian_terms(q, m, gravity)
    E = ca.horzcat(ca.SX.eye(4), ca.SX.zeros(4, 1))
    Linv = ca.inv(L)
    Binv = ca.inv(B)
    K = E @ Linv @ Binv @ Gm                                    # (13a)
    w = -E @ Linv @ (Binv @ (Cm @ qd + gvec) + n_vec)           # (13b) with n, ERRATA 2

    iota_raw = _cofactor_null(Gm)
    iota = iota_raw / iota_raw[0]

    # (5): the limit system on q = φ(λ).
    zero4 = ca.SX.zeros(4)
    phi_l = q_of(zero4, lam)
    dphi = ca.jacobian(phi_l, lam)
    ddphi = ca.jacobian(dphi, lam)
    B0, C0, g0, _G0 = lagrangian_terms(phi_l, m, gravity)
    iota0 = ca.substitute(iota, y, zero4)
    alpha = iota0.T @ B0 @ dphi                                  # (5a)
    beta = iota0.T @ (C0 @ dphi + B0 @ ddphi)                    # (5b)
    gamma = iota0.T @ g0                                         # (5c)

    # (39): the passive equation with q̈ = L ς̈ + n and ÿ = v.
    sigdd = ca.vertcat(v, lamdd)
    passive = iota.T @ (B @ (L @ sigdd + n_vec) + Cm @ qd + gvec)
    g_y = -ca.jacobian(passive, y).T
    g_yd = -ca.jacobian(passive, yd).T
    g_v = -ca.jacobian(passive, v).T
    # g*(t): on the orbit y = ẏ = v = 0 and λ̈* = −(βλ̇² + γ)/α from (3).
    lamdd_star = -(beta * lamd**2 + gamma) / alpha
    on_orbit_syms = ca.vertcat(y, yd, v, lamdd)
    on_orbit_vals = ca.vertcat(zero4, zero4, zero4, lamdd_star)
    g_y0, g_yd0, g_v0 = (ca.substitute(e, on_orbit_syms, on_orbit_vals)
                         for e in (g_y, g_yd, g_v))
    kappa1 = -2 * lamd * beta / alpha                            # (19a)
    kappa2 = 2 * lamd * g_y0 / alpha                             # (19b)
    kappa3 = 2 * lamd * g_yd0 / alpha                            # (19c)
    rho = 2 * lamd * g_v0 / alpha                                # (19d)
    # (23): ρ̄ with g_v, λ̇ and α(λ) all at the measured state (ERRATA 7).
    rho_bar = 2 * lamd * g_v / alpha

    # The lateral axis (docs/lateral.md): (28b), m ÿ = −u e3_y(q), with u the first entry
    # of τ = K⁻¹(v − w) (14). Along the constraints this vanishes identically for both
    # families (e3_y = 0 there), so ë_y is driven by y and v alone at first order.
    tau = ca.solve(K, v - w)
    e3 = euler_rotation(q[2], q[3], q[4])[:, 2]
    y_acc = -tau[0] * e3[1] / m
    a_y = ca.jacobian(y_acc, y).T
    b_y = ca.jacobian(y_acc, yd).T
    c_y = ca.jacobian(y_acc, v).T
    on_lat = ca.vertcat(y, yd, v)
    zero12 = ca.SX.zeros(12)
    a_y0, b_y0, c_y0, f0 = (ca.substitute(e, on_lat, zero12) for e in (a_y, b_y, c_y, y_acc))
    df0_dlam = ca.jacobian(f0, lam)
    df0_dlamd = ca.jacobian(f0, lamd)
    c_y_free = ca.substitute(c_y, v, zero4)       # ÿ is affine in v: c_y does not depend on it

    # Inverse of (9)-(11a) from measurements: λ = x, y = q − φ(λ), ς̇ = L⁻¹ q̇.
    qm, qdm = ca.SX.sym("q", 5), ca.SX.sym("qd", 5)
    phi_m = q_of(zero4, qm[0])
    y_m = qm[1:] - phi_m[1:]
    sig_m = ca.vertcat(y_m, qm[0])
    L_m = ca.substitute(L, sig, sig_m)
    sigd_m = ca.solve(L_m, qdm)

    return ConstraintFunctions(
        family=fam,
        limit=ca.Function("limit", [lam, p], [alpha, beta, gamma]),
        coords=ca.Function("coords", [sig, sigd, p], [q, qd]),
        inverse=ca.Function("inverse", [qm, qdm, p], [sig_m, sigd_m]),
        feedback=ca.Function("feedback", [sig, sigd, p], [L, n_vec, K, w]),
        iota=ca.Function("iota", [sig, p], [iota]),
        first_order=ca.Function("first_order", [y, yd, v, lam, lamd, lamdd, p],
                                [g_y, g_yd, g_v]),
        transverse=ca.Function("transverse", [lam, lamd, p], [kappa1, kappa2, kappa3, rho]),
        rho_bar=ca.Function("rho_bar", [sig, sigd, p], [rho_bar]),
        lateral_accel=ca.Function("lateral_accel", [sig, sigd, v, p], [y_acc]),
        lateral=ca.Function("lateral", [lam, lamd, p],
                            [a_y0, b_y0, c_y0, f0, df0_dlam, df0_dlamd]),
        lateral_bar=ca.Function("lateral_bar", [sig, sigd, p], [c_y_free]),
    )


_functions = cache(_build_functions)


def params(mass: float, nu: float, z_star: float = -2.0) -> np.ndarray:
    """The parameter vector p = [m, ν, z*] that every Function takes last."""
    return np.array([mass, nu, z_star], dtype=float)


# --- the orbit (34) and the integral of motion (6), (38) --------------------------------

def orbit(t: np.ndarray, amplitude: float, period: float, phase: float
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """λ*(t), λ̇*(t), λ̈*(t) of (34), the periodic solution of (33) with ν from T."""
    w, arg = _orbit_angle(t, period, phase)
    sin = np.sin(arg)              # once: a run's orbit is 60 001 samples
    return amplitude * sin, amplitude * w * np.cos(arg), -amplitude * w**2 * sin


def orbit_position(t: np.ndarray, amplitude: float, period: float, phase: float
                   ) -> np.ndarray:
    """λ*(t) of (34) alone, as :func:`orbit` computes it (a run's plate column needs no
    rates: the cosine of 60 001 samples saved)."""
    return amplitude * np.sin(_orbit_angle(t, period, phase)[1])


def _orbit_angle(t: np.ndarray, period: float, phase: float) -> tuple[float, np.ndarray]:
    """ω = 2π/T and the orbit's angle ωt + ϑ_λ of (34)."""
    w = 2 * np.pi / period
    return w, w * np.asarray(t, dtype=float) + phase


def integral_of_motion_harmonic(lam, lamd, lam0: float, lamd0: float, nu: float):
    """The closed form (38): I = λ̇² − λ̇0² + gν(λ² − λ0²), for the limit system (33)."""
    lam = np.asarray(lam, dtype=float)
    lamd = np.asarray(lamd, dtype=float)
    return lamd**2 - lamd0**2 + G * nu * (lam**2 - lam0**2)


def integral_of_motion(lam: float, lamd: float, lam0: float, lamd0: float,
                       fns: ConstraintFunctions, p: np.ndarray, n_nodes: int = 64) -> float:
    """The general integral of motion (6)-(7), by Gauss-Legendre quadrature.

    I = λ̇² − ψ(λ0, λ)(λ̇0² − 2 ∫_{λ0}^{λ} ψ(s, λ0) γ(s)/α(s) ds),
    ψ(a, b) = exp(−2 ∫_a^b β(s)/α(s) ds).
    """
    x, wq = np.polynomial.legendre.leggauss(n_nodes)

    def ratio(a: float, b: float, which: int) -> tuple[np.ndarray, np.ndarray]:
        s = 0.5 * (b - a) * x + 0.5 * (a + b)
        out = fns.limit.map(n_nodes)(s.reshape(1, -1), np.tile(p.reshape(-1, 1), n_nodes))
        alpha, beta, gamma = (np.asarray(o).ravel() for o in out)
        return s, (beta if which == 1 else gamma) / alpha

    def psi(a: float, b: float) -> float:
        _, r = ratio(a, b, 1)
        return float(np.exp(-2 * 0.5 * (b - a) * np.dot(wq, r)))

    s, gam = ratio(lam0, lam, 2)
    psis = np.array([psi(si, lam0) for si in s])
    inner = 0.5 * (lam - lam0) * np.dot(wq, psis * gam)
    return float(lamd**2 - psi(lam0, lam) * (lamd0**2 - 2 * inner))
