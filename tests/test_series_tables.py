"""The loop reads the constraint's series through piecewise Chebyshev tables (issue 29's
speed, orbitland_viz/loop/series_tables.py): each table must agree with the global series
it replaces (the closed form the design and the docs use) to ≤ 1e-12 of the row's largest
value, everywhere, including the 150-coefficient q of an asymmetric motion (or to the
row's own round-off, n²·ε·Σ|c|, where that is larger: a 150-term f″ at the edges)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev as C

from orbitland_viz import inverse_constraint
from orbitland_viz.loop import build, series_tables
from orbitland_viz.loop import constraint_shape as cs

A, PH = 0.5, math.pi / 4
MOTIONS = {
    "odd3-peaked": (5.0, ((3, 0.05, 3 * PH + math.pi),)),
    "even2-A0.15": (5.0, ((2, 0.075, 0.3),)),           # q: 151 coefficients
    "k4-sharp-T3": (3.0, ((4, 0.023, math.pi),)),
    "k8-flat": (5.0, ((8, 0.0046, math.pi / 2),)),       # 153 coefficients, 1024 panels
}


def _sines(b: np.ndarray, ang: np.ndarray) -> np.ndarray:
    """Σ b[k−1] sin(k·ang), summed directly."""
    return np.sin(np.multiply.outer(ang, np.arange(1, b.size + 1))) @ b


@pytest.mark.parametrize("name", list(MOTIONS))
def test_the_loops_tables_agree_with_the_global_series(name):
    period, harmonics = MOTIONS[name]
    real = inverse_constraint.realize_cached(A, period, PH, harmonics)
    shape, series = build.shape(real)
    rng = np.random.default_rng(3)
    # λ across the orbit, both edges exactly, and past them (clamped to the edge's values)
    lam = np.r_[shape.centre + shape.radius * rng.uniform(-1.0, 1.0, 400),
                shape.centre - shape.radius, shape.centre + shape.radius,
                shape.centre + 1.3 * shape.radius]
    got = np.array([tuple(cs.at(shape, series, float(x)))[1:] for x in lam])
    u = np.clip((lam - shape.centre) / shape.radius, -1.0, 1.0)
    for r in range(cs.X_ROWS):
        coeffs = series[r, :shape.lengths[r]]
        want = C.chebval(u, coeffs)
        scale = np.max(np.abs(C.chebval(np.linspace(-1, 1, 2001), coeffs)))
        # or the row's own round-off where that is larger (a 150-term f″ near u = ±1)
        allowed = max(1e-12 * scale, series_tables.chebyshev_floors([coeffs])[0])
        assert np.max(np.abs(got[:, r] - want)) <= allowed, r
    # the angle tables: τ(θ) of the vehicle's phase and the plate's θ(t)
    tau_b = series[cs.TAU, :shape.lengths[cs.TAU]]
    theta_b = series[cs.THETA, :shape.lengths[cs.THETA]]
    ang = np.r_[rng.uniform(-math.pi, math.pi, 300), -math.pi, math.pi]
    for row, col in ((tau_b, 0), (theta_b, series_tables.DEGREE + 1)):
        got_a = np.array([cs.angle_sum(shape, series, col, float(a)) for a in ang])
        scale = np.max(np.abs(_sines(row, np.linspace(-math.pi, math.pi, 2001))))
        assert np.max(np.abs(got_a - _sines(row, ang))) <= 1e-12 * scale
    omega = 2 * math.pi / period
    for t in rng.uniform(0.0, 90.0, 50):
        arg = omega * (t - shape.t_min)
        want = arg + float(_sines(theta_b, np.array([arg]))[0])
        assert abs(cs.plate_phase(shape, series, float(t), omega) - want) <= 1e-12 * abs(want)


def test_a_diverged_state_reads_a_panel_not_memory_outside_the_table():
    """A NaN x (a run that diverged) gives NaN rows, and a NaN angle a NaN sum."""
    period, harmonics = MOTIONS["odd3-peaked"]
    shape, series = build.shape(inverse_constraint.realize_cached(A, period, PH, harmonics))
    assert all(math.isnan(v) for v in tuple(cs.at(shape, series, math.nan))[1:])
    assert math.isnan(cs.angle_sum(shape, series, 0, math.nan))


def test_the_panels_double_until_the_tolerance_holds():
    """A smooth row needs the fewest panels; a row of high degree more; a row that cannot
    be tabulated is refused, not tabulated badly."""
    edges = series_tables.chebyshev_edges
    smooth, _, err = series_tables.tabulate([np.cos], edges)
    assert smooth.shape[1] == series_tables.MIN_PANELS and err <= 1.0
    t300 = np.zeros(301)
    t300[300] = 1.0                                  # T_300: cos(300θ) on u = cos θ
    high, e300, err = series_tables.tabulate(series_tables.chebyshev_rows([t300]), edges,
                                            series_tables.chebyshev_floors([t300]))
    assert high.shape[1] >= 8 * series_tables.MIN_PANELS and err <= 1.0
    u = np.cos(np.linspace(0.0, np.pi, 5001))
    assert np.max(np.abs(series_tables.evaluate(high[0], e300, u)
                         - np.cos(300 * np.arccos(u)))) < 1e-10
    with pytest.raises(ValueError, match="cannot be tabulated"):
        series_tables.tabulate([lambda x: np.abs(x - 0.1234567)],
                               series_tables.uniform_edges(-1.0, 1.0))


def test_the_sine_rows_are_their_sums_and_the_wrap_is_into_minus_pi_to_pi():
    """sine_rows(b)(θ) = Σ b[k−1] sin(kθ), summed here term by term for scalar and array θ;
    wrap_angle(a) is the representative of a mod 2π in [−π, π)."""
    b = np.array([0.3, -0.2, 0.05, 0.01])
    (row,) = series_tables.sine_rows([b])
    th = np.array([-3.0, -0.4, 0.0, 1.1, 2.9])
    want = sum(b[k - 1] * np.sin(k * th) for k in range(1, b.size + 1))
    np.testing.assert_allclose(row(th), want, rtol=0, atol=1e-15)
    assert row(1.1) == pytest.approx(want[3], abs=1e-15)
    (ints,) = series_tables.sine_rows([[1, 2]])               # integer rows: as floats
    assert ints(0.5) == pytest.approx(np.sin(0.5) + 2 * np.sin(1.0), abs=1e-15)
    for a, w in ((math.pi, -math.pi), (-math.pi, -math.pi), (1.5 * math.pi, -0.5 * math.pi),
                 (7.0, 7.0 - 2 * math.pi), (-7.0, -7.0 + 2 * math.pi), (0.25, 0.25),
                 (20.0, 20.0 - 6 * math.pi)):
        assert series_tables.wrap_angle(a) == pytest.approx(w, abs=1e-14)
