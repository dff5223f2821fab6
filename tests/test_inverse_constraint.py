"""Inverse design (docs/harmonics.md): the constraint f(λ) = atan(−h′/(2g)) from λ*(t).

Checked against closed forms ((32c) for a sine), an independent integration of the limit
system λ̈ = −g tan f(λ), the AD terms of constraints.py and the compiled loop's series.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from orbitland_viz import inverse_constraint as ic
from orbitland_viz import pipeline, plate_motion
from orbitland_viz.constraints import family, functions, params
from orbitland_viz.loop import build
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.scenario import Control, G, Platform, Scenario

A, T, PH = 0.5, 5.0, math.pi / 4
NU = (2 * math.pi / T) ** 2 / G
#: time-symmetric about the turning points: odd harmonics at k·ϑ_λ or k·ϑ_λ + π, and an
#: even harmonic at 2ϑ_λ + π/2 (cos-like about the base's peak: symmetric as well)
SYMMETRIC = [((3, 0.1 * A, 3 * PH + math.pi),),
             ((3, 0.05, 3 * PH + math.pi), (5, 0.01, 5 * PH)),
             ((2, 0.075, 2 * PH + math.pi / 2),)]
ASYMMETRIC = [((2, 0.15 * A, 0.3),),
              ((2, 0.05, 2 * PH),),
              ((3, 0.04, 3 * PH + 1.0),)]


def test_pure_sine_returns_32c():
    r = ic.realize(A, T, PH, ())
    lam = np.linspace(-A, A, 41)
    s, ds, _dds = r.tilt.slope(lam)
    # round-off: differentiating a degree-256 Chebyshev series amplifies it by ~n²
    assert np.max(np.abs(s - NU * lam)) < 1e-10
    assert np.max(np.abs(ds - NU)) < 1e-8
    assert np.max(np.abs(r.tilt.energy(lam) - (2 * math.pi / T) ** 2 * (A**2 - lam**2))) < 1e-12
    assert r.symmetric and abs(r.period_raw - T) < 1e-10 and abs(r.period_scale - 1) < 1e-10
    t = np.linspace(0, T, 200)
    lo, ldo, lddo = r.orbit(t)
    lp, ldp, lddp = plate_motion.motion(t, A, T, PH)
    assert max(np.max(np.abs(lo - lp)), np.max(np.abs(ldo - ldp)) / 10,
               np.max(np.abs(lddo - lddp)) / 100) < 1e-10


def _limit_system_orbit(r, t):
    """λ̈ = −g s(λ) integrated from the plate's minimum, independently of θ(t)."""
    sol = solve_ivp(lambda _t, y: [y[1], -G * float(r.tilt.slope(y[0])[0])],
                    (r.t_min, r.t_min + T), [r.tilt.lo, 0.0], t_eval=t, rtol=1e-12,
                    atol=1e-13, method="DOP853")
    return sol.y


@pytest.mark.parametrize("harm", SYMMETRIC)
def test_symmetric_sum_is_realized_exactly(harm):
    r = ic.realize(A, T, PH, harm)
    assert r.symmetric and r.residual_v2 < 1e-12
    t = r.t_min + np.linspace(0, T, 400)
    lam, lamd = _limit_system_orbit(r, t)
    lp, ldp, _ = plate_motion.motion(t, A, T, PH, harm)
    # the bound is 1 mm and 1 cm/s; the construction reaches ~1e-8
    assert np.max(np.abs(lam - lp)) < 1e-6 and np.max(np.abs(lamd - ldp)) < 1e-5
    lo, ldo, _ = r.orbit(t)
    assert np.max(np.abs(lo - lp)) < 1e-6 and np.max(np.abs(ldo - ldp)) < 1e-5
    assert abs(ic.period_of(r.tilt) - T) < 1e-9


@pytest.mark.parametrize("harm", ASYMMETRIC)
def test_asymmetric_sum_reports_a_residual_and_keeps_the_period(harm):
    r = ic.realize(A, T, PH, harm)
    assert not r.symmetric
    assert r.residual_v2 > 1e-3 and r.residual_v > 1e-3 and r.residual_x > 1e-3
    assert abs(ic.period_of(r.tilt) - T) < 1e-9       # after the correction
    # the realized orbit solves the limit system: λ̈ = −g s(λ) along θ(t)
    t = r.t_min + np.linspace(0, T, 300)
    lo, ldo, lddo = r.orbit(t)
    assert np.max(np.abs(lddo + G * r.tilt.slope(lo)[0])) < 1e-8
    assert np.max(np.abs(ldo**2 - r.tilt.energy(lo))) < 1e-9
    lam, _lamd = _limit_system_orbit(r, t)
    assert np.max(np.abs(lam - lo)) < 1e-7
    # the criterion: h is the mean of the two branches' λ̇², so at each λ the two
    # squared speeds straddle h
    tt = r.t_min + np.linspace(0, T, 2001)[1:-1]
    lp, ldp, _ = plate_motion.motion(tt, A, T, PH, harm)
    gap = ldp**2 - r.tilt.energy(lp) / r.period_scale
    assert gap.max() > 0 > gap.min()


def test_ad_terms_and_the_compiled_series_agree():
    harm = ASYMMETRIC[0]
    r = ic.realize(A, T, PH, harm)
    fns = functions(ic.constraint_family(family("roll"), r.tilt))
    p = params(1.25, NU, -2.0)
    shape, series = build.shape(r)
    for lam in np.r_[np.linspace(r.tilt.lo, r.tilt.hi, 9), r.tilt.lo - 0.07, r.tilt.hi + 0.05]:
        alpha, beta, gamma = (float(v) for v in fns.limit(lam, p))
        s, _ds, _dds = r.tilt.slope(lam)
        assert abs(beta) < 1e-12 and abs(gamma / alpha - G * s) < 1e-10          # (5)
        lamd = 0.4
        sig = np.r_[0.0, 0.0, 0.0, 0.0, lam]
        sigd = np.r_[0.0, 0.0, 0.0, 0.0, lamd]
        q, qd = (np.asarray(o).ravel() for o in fns.coords(sig, sigd, p))
        _, _, _K, w = (np.asarray(o) for o in fns.feedback(sig, sigd, p))
        f, f1, f2, h = cs.tilt_terms(shape, cs.at(shape, series, lam), 1.0, G)
        assert abs(q[2] - f) < 1e-12 and abs(math.tan(f) - s) < 1e-12
        assert abs(qd[2] - f1 * lamd) < 1e-10                 # c(λ) = f′
        assert abs(w.ravel()[1] - (-f2 * lamd**2)) < 1e-8      # w's tilt row = −f″λ̇²
        assert abs(h - float(r.tilt.energy(lam))) < 1e-12
        # the same with the phase lock's ν' = 1.1ν
        f_b, _, _, h_b = cs.tilt_terms(shape, cs.at(shape, series, lam), 1.1, G)
        qb, _ = (np.asarray(o).ravel() for o in fns.coords(sig, sigd, params(1.25, 1.1 * NU,
                                                                              -2.0)))
        assert abs(qb[2] - f_b) < 1e-12 and abs(h_b - 1.1 * h) < 1e-12
    # the continuation is C¹ and restoring past the turning points
    e = 1e-7
    for edge in (r.tilt.lo, r.tilt.hi):
        for side in (-1, 1):
            x = edge + side * e
            num = (r.tilt.slope(x + e)[0] - r.tilt.slope(x - e)[0]) / (2 * e)
            assert abs(num - r.tilt.slope(x)[1]) < 1e-4
    assert r.tilt.slope(r.tilt.hi + 0.5)[0] > r.tilt.slope(r.tilt.hi)[0] > 0


def test_compiled_phase_follows_the_orbit_time():
    r = ic.realize(A, T, PH, ASYMMETRIC[0])
    shape, series = build.shape(r)
    w = 2 * math.pi / T
    for t in np.linspace(0, 2 * T, 23):
        lam, lamd, _ = r.orbit(t)
        ang, tau = cs.vehicle_phase(shape, series, cs.at(shape, series, float(lam)),
                                      float(lam), float(lamd), 1.0)
        assert abs((r.t_min + tau - t + T / 2) % T - T / 2) < 1e-9
        d = (ang - cs.plate_phase(shape, series, t, w) + math.pi) % (2 * math.pi) - math.pi
        assert abs(d) < 1e-9


def test_general_path_with_a_zero_harmonic_reproduces_the_paper():
    """A zero-amplitude row sends everything through the series (AD, design, compiled loop)
    and must give the paper's run: same constraint, same orbit. Phase-locked, the two agree
    until the lock; then the general path times its touchdown at the orbit's minimum."""
    for control in (Control(), Control(landing="phase-locked")):
        a = pipeline.run(Scenario(control=control))
        b = pipeline.run(Scenario(platform=Platform(harmonics=((3, 0.0, 0.0),)),
                                  control=control))
        assert a.status == b.status == "ok" and a.t.size == b.t.size
        n = a.t.size if a.lock_time is None else int(np.searchsorted(a.t, a.lock_time)) + 1
        assert n > 5000 and a.lock_time == b.lock_time
        assert np.max(np.abs(a.state[:n] - b.state[:n])) < 1e-6
        assert np.max(np.abs(a.zeta[:n] - b.zeta[:n])) < 1e-6
        assert b.design.diagnostics["residual_v2"] < 1e-12
        if a.lock_time is not None:     # landed, at the orbit's minimum: x = −A, ẋ = 0
            td = b.metrics.touchdown
            assert td.landed and abs(td.offset_x) < 0.01
            assert abs(b.state[b.t.searchsorted(td.time), 0] + A) < 0.01


@pytest.mark.parametrize("control", [Control(), Control(schedule="phase"),
                                     Control(family="pitch")],
                         ids=["time", "phase", "pitch"])
def test_compiled_loop_equals_reference_with_harmonics(control):
    """The compiled series (f, f′, f″, h, orbit time) against the readable controller on
    the AD terms of the same constraint, for an asymmetric motion."""
    from orbitland_viz.scenario import Task
    from orbitland_viz.simulate import simulate, simulate_reference
    s = Scenario(platform=Platform(harmonics=ASYMMETRIC[0]), control=control,
                 task=Task(duration=2.0, ramp_start=0.5, ramp_end=10.0))
    d = pipeline.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    assert fast.status == ref.status == "ok"
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-5)
    np.testing.assert_allclose(fast.inputs, ref.inputs, atol=1e-3 * np.abs(ref.inputs).max())
    # the true plate, not the realized orbit, is what the run reports
    lp = plate_motion.motion(fast.t, A, T, PH, ASYMMETRIC[0])[0]
    assert np.array_equal(fast.platform_x, lp)
