"""The general tilt constraint of the compiled loop (orbitland_viz/loop/constraint_shape.py)
called directly (issue 33, the fifth pass of tests/loop_mutants.py,
docs/mutation_testing.md), scaled by α in amplitude and β in rate (the estimate of a
drifting plate) and at the turning points and past them, against the realization's own
numpy series (``TiltSeries.slope``/``energy``: the global Chebyshev series and the
restoring continuation written in numpy) and its orbit (``Realization.orbit``/``theta``):

s_αβ(λ) = βα s(λ/α), s′_αβ = β s′(λ/α), s″_αβ = (β/α) s″(λ/α), h_αβ = βα² h(λ/α),
q_αβ = β q(λ/α); on the scaled orbit λ(t) = α λ₀(√β t) the vehicle's phase is θ(√β t).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev as C

from orbitland_viz import inverse_constraint
from orbitland_viz.loop import build
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.scenario import G

A, T, PH = 0.5, 5.0, math.pi / 4
HARM = ((3, 0.05, 3 * PH + math.pi),)         # peaked, asymmetric in time
ALPHA, BETA = 1.3, 0.5


@pytest.fixture(scope="module")
def real():
    return inverse_constraint.realize_cached(A, T, PH, HARM)


@pytest.fixture(scope="module")
def design_shape(real):
    return build.shape(real)


def test_scaled_replaces_alpha_and_beta_and_keeps_every_other_field(design_shape):
    shape, _ = design_shape
    got = cs.scaled(shape, ALPHA, BETA)
    assert tuple(got) == tuple(shape._replace(alpha=ALPHA, beta=BETA))
    assert (shape.alpha, shape.beta) == (1.0, 1.0)        # the design's own


def _lambdas(tilt, alpha):
    """λ inside, on both turning points and 2 and 6 cm past them, on the α-scaled orbit."""
    inner = tilt.lo + (tilt.hi - tilt.lo) * np.array([0.03, 0.31, 0.5, 0.77, 0.98])
    edges = np.array([tilt.lo, tilt.hi])
    past = np.array([tilt.lo - 0.02, tilt.lo - 0.06, tilt.hi + 0.02, tilt.hi + 0.06])
    return alpha * np.r_[inner, edges], alpha * past


@pytest.mark.parametrize("alpha,beta", [(1.0, 1.0), (ALPHA, BETA)])
def test_at_is_the_scaled_series_and_dl_how_far_past_the_edge(real, design_shape, alpha, beta):
    shape, series = design_shape
    sh = cs.scaled(shape, alpha, beta)
    tilt = real.tilt
    q_c = np.array(real.q_coeffs)
    for group, outside in zip(_lambdas(tilt, alpha), (False, True), strict=True):
        for lam in group:
            here = cs.at(sh, series, float(lam))
            mu = lam / alpha                               # the design's λ
            u = min(max((mu - tilt.centre) / tilt.radius, -1.0), 1.0)
            edge = tilt.centre + tilt.radius * u
            # inside dl = 0 exactly; outside the distance to the nearer edge on the orbit
            assert here.dl == (pytest.approx(lam - alpha * edge, abs=1e-12) if outside
                               else 0.0)
            s_e, d_e, dd_e = (float(v) for v in tilt.slope(edge))
            h_e = float(tilt.energy(edge))
            q_e = float(C.chebval(u, q_c))
            want = (beta * alpha * s_e, beta * d_e, beta / alpha * dd_e,
                    beta * alpha**2 * h_e, beta * q_e)
            got = (here.s, here.ds, here.dds, here.h, here.q)
            for name, g_, w_ in zip(["s", "ds", "dds", "h", "q"], got, want, strict=True):
                assert g_ == pytest.approx(w_, rel=1e-9, abs=1e-11), (name, lam)


@pytest.mark.parametrize("alpha,beta", [(1.0, 1.0), (ALPHA, BETA)])
def test_tilt_terms_and_energy_follow_the_continued_series(real, design_shape, alpha, beta):
    """f = atan(w), w = κ s_αβ(λ), its first two derivatives in λ (chain rule on the
    realization's own s, s′, s″, continuation included) and h·κ with h_αβ = βα²
    h(λ/α) (continued as −2g∫s); ``energy`` is tilt_terms' h bit for bit."""
    shape, series = design_shape
    sh = cs.scaled(shape, alpha, beta)
    kappa = 1.1
    for lam in np.concatenate(_lambdas(real.tilt, alpha)):
        here = cs.at(sh, series, float(lam))
        f, f1, f2, h = cs.tilt_terms(sh, here, kappa, G)
        s, ds, dds = (float(v) for v in real.tilt.slope(lam / alpha))
        w = kappa * beta * alpha * s
        w1 = kappa * beta * ds
        w2 = kappa * beta / alpha * dds
        assert f == pytest.approx(math.atan(w), abs=1e-10)
        assert f1 == pytest.approx(w1 / (1 + w * w), rel=1e-8, abs=1e-10)
        assert f2 == pytest.approx(w2 / (1 + w * w) - 2 * w * w1 * w1 / (1 + w * w) ** 2,
                                   rel=1e-7, abs=1e-9)
        want_h = kappa * beta * alpha**2 * float(real.tilt.energy(lam / alpha))
        assert h == pytest.approx(want_h, rel=1e-9, abs=1e-10)
        assert cs.energy(sh, here, kappa, G) == h


def test_past_the_edge_the_continuation_is_c1_and_its_energy_is_minus_2g_times_its_integral(
        real, design_shape):
    """By finite differences on the scaled shape 5 cm past each edge: f′ is the slope of f,
    f″ the slope of f′, and dh/dλ = −2gκ s (h = −2g∫s)."""
    shape, series = design_shape
    sh = cs.scaled(shape, ALPHA, BETA)
    e = 1e-5
    for lam in (ALPHA * real.tilt.lo - 0.05, ALPHA * real.tilt.hi + 0.05):
        def terms(x):
            return cs.tilt_terms(sh, cs.at(sh, series, x), 1.0, G)
        lo, mid, hi = terms(lam - e), terms(lam), terms(lam + e)
        assert (hi[0] - lo[0]) / (2 * e) == pytest.approx(mid[1], rel=1e-6, abs=1e-8)
        assert (hi[1] - lo[1]) / (2 * e) == pytest.approx(mid[2], rel=1e-5, abs=1e-7)
        assert (hi[3] - lo[3]) / (2 * e) == pytest.approx(-2 * G * math.tan(mid[0]),
                                                         rel=1e-6, abs=1e-8)


@pytest.mark.parametrize("harm", [HARM, ((2, 0.075, 0.3),)], ids=["odd3", "even2"])
def test_on_the_scaled_orbit_the_vehicles_phase_is_the_plates_at_root_beta_t(harm):
    """λ(t) = α λ₀(√β t), λ̇ = α√β λ̇₀(√β t) flies the α, β shape's orbit: its phase θ_v is
    the realization's θ(√β t) and τ(θ_v) the design's time since its minimum, (√β t −
    t_min) mod T. On the ν' = κν orbit (h·κ) the rate is √κ times: the same phase.
    plate_phase is θ at ω(t − t_min) of the plate's fundamental. (An even harmonic moves
    the orbit's centre off 0, where α scales it.)"""
    real = inverse_constraint.realize_cached(A, T, PH, harm)
    shape, series = build.shape(real)
    w = 2 * math.pi / T
    for alpha, beta, kappa in ((1.0, 1.0, 1.0), (ALPHA, BETA, 1.0), (ALPHA, BETA, 1.2)):
        sh = cs.scaled(shape, alpha, beta)
        for t in np.linspace(0.1, 2 * T, 17):
            ts = math.sqrt(beta) * t
            lam0, lamd0, _ = (float(v) for v in real.orbit(ts))
            x, xd = alpha * lam0, alpha * math.sqrt(beta * kappa) * lamd0
            ang, tau = cs.vehicle_phase(sh, series, cs.at(sh, series, x), x, xd, kappa)
            theta = float(real.theta(ts)[0])
            assert (ang - theta + math.pi) % (2 * math.pi) - math.pi == pytest.approx(
                0.0, abs=1e-8)
            assert (real.t_min + tau - ts + T / 2) % T - T / 2 == pytest.approx(0.0, abs=1e-8)
            got = cs.plate_phase(sh, series, ts, w)
            assert got == pytest.approx(theta, abs=1e-9)


def test_the_orbit_angle_wraps_its_table_argument_but_not_its_result(real, design_shape):
    """θ = arg + Σ θ_k sin(k·arg) for any arg, many turns either way (the table is read
    at arg reduced to [−π, π), the result keeps the turns)."""
    shape, series = design_shape
    b = series[cs.THETA, :shape.lengths[cs.THETA]]
    for arg in (-40.3, -9.0, -math.pi, -3.0, 0.0, 2.5, math.pi, 7.5, 31.0):
        want = arg + float(np.sin(arg * np.arange(1, b.size + 1)) @ b)
        assert cs.orbit_angle(shape, series, arg) == pytest.approx(want, abs=1e-11)
