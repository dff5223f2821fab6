"""The piecewise Chebyshev tables of orbitland_viz/loop/series_tables.py called directly
(issue 33, the fifth pass of tests/loop_mutants.py, docs/mutation_testing.md), against
closed forms and numpy's own Chebyshev series: the panels' edges, the local transform
(exact for a polynomial of degree ≤ DEGREE on each panel), the evaluation on the panel of x
(on an edge, before the first and past the last), the doubling of the panels and the error
it reports, the cap, the floors.

Tables that the loop builds through ``build.shape`` are cached (``build._general_shape``,
an lru_cache), so a test that reads them there sees the tables of the first call: the last
test here builds a shape afresh through the cache's ``__wrapped__``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import chebyshev as C

from orbitland_viz import inverse_constraint
from orbitland_viz.loop import build, series_tables
from orbitland_viz.loop import constraint_shape as cs

#: the documented table (docs/harmonics.md): 13 local coefficients, within 1e-13, panels
#: doubled from 16 up to 4096
N_COEF, TOL, FIRST, LAST = 13, 1e-13, 16, 4096


def _t(n: int) -> np.ndarray:
    """The Chebyshev row of T_n alone."""
    c = np.zeros(n + 1)
    c[n] = 1.0
    return c


def test_the_chebyshev_edges_are_equal_in_arccos_u_and_ascending():
    for n in (1, 4, 16):
        e = series_tables.chebyshev_edges(n)
        want = np.cos(np.pi * (n - np.arange(n + 1)) / n)
        assert e.shape == (n + 1,)
        np.testing.assert_allclose(e, want, rtol=0, atol=1e-15)
        assert e[0] == -1.0 and e[-1] == 1.0 and np.all(np.diff(e) > 0)
        np.testing.assert_allclose(np.diff(np.arccos(e)), -np.pi / n, rtol=0, atol=1e-12)


def test_the_uniform_edges_cut_the_interval_into_equal_panels():
    e = series_tables.uniform_edges(-math.pi, math.pi)(8)
    np.testing.assert_allclose(e, -math.pi + 2 * math.pi * np.arange(9) / 8, rtol=0,
                               atol=1e-15)
    e = series_tables.uniform_edges(0.5, 2.0)(3)
    np.testing.assert_allclose(e, [0.5, 1.0, 1.5, 2.0], rtol=0, atol=1e-15)


def _piecewise(edges: np.ndarray, coef: np.ndarray):
    """The function that is Σ coef[j, k] T_k(v) on panel j, v = (2x − e_j − e_{j+1})/width,
    evaluated here with numpy's chebval."""
    def f(x):
        x = np.asarray(x, dtype=float)
        j = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
        v = (2 * x - edges[j] - edges[j + 1]) / (edges[j + 1] - edges[j])
        return np.array([C.chebval(vi, coef[ji]) for vi, ji in zip(v.ravel(), j.ravel(),
                                                                   strict=True)]
                        ).reshape(x.shape)
    return f


def test_the_local_transform_is_exact_for_each_panels_polynomial():
    """On each panel a polynomial of degree 12 is its own 13-term local series: _local gives
    back its coefficients (a different polynomial on every panel)."""
    rng = np.random.default_rng(5)
    edges = np.array([-1.0, -0.3, 0.2, 1.5])
    coef = rng.normal(size=(3, N_COEF))
    got = series_tables._local(_piecewise(edges, coef), edges)
    assert got.shape == (3, N_COEF)
    np.testing.assert_allclose(got, coef, rtol=0, atol=1e-13)


def test_evaluate_reads_the_panel_of_x_on_its_edges_and_beyond_the_table():
    """Panel j holds [e_j, e_{j+1}): an interior edge is read on the panel it starts (v =
    −1); before the first edge and past the last the end panels are extrapolated. The
    result has x's shape, in double precision whatever x's type."""
    rng = np.random.default_rng(6)
    edges = np.array([-2.0, -0.5, 0.25, 1.0, 3.0])
    coef = rng.normal(size=(4, N_COEF))

    def direct(x, j):
        v = (2 * x - edges[j] - edges[j + 1]) / (edges[j + 1] - edges[j])
        return C.chebval(v, coef[j])

    cases = [(-0.5, 1), (0.25, 2), (1.0, 3), (-1.1, 0), (0.6, 2), (2.9, 3),
             (-2.0, 0), (3.0, 3), (-2.3, 0), (3.4, 3)]
    x = np.array([c[0] for c in cases])
    want = np.array([direct(xi, j) for xi, j in cases])
    got = series_tables.evaluate(coef, edges, x)
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)
    # the panel before the edge would give another value there (the pieces differ)
    assert abs(direct(-0.5, 0) - want[0]) > 1e-3
    grid = x.reshape(2, 5)
    assert series_tables.evaluate(coef, edges, grid).shape == (2, 5)
    np.testing.assert_allclose(series_tables.evaluate(coef, edges, grid), want.reshape(2, 5),
                               rtol=1e-13, atol=1e-13)
    one = series_tables.evaluate(coef, edges, 0.6)
    assert np.shape(one) == () and float(one) == pytest.approx(want[4], abs=1e-13)
    # a float32 x is read as the double it is
    x32 = np.float32(0.7)
    got32 = series_tables.evaluate(coef, edges, np.array([x32]))
    assert got32.dtype == np.float64
    assert abs(got32[0] - direct(float(x32), 2)) < 1e-13


def test_the_panels_double_from_16_to_the_first_count_within_the_tolerance():
    """T_23 is 1.3 tolerances off at 32 panels at the check points and within at 64: the
    table stops at 64 and reports its error (≤ 1, over what is allowed). A smooth row stops
    at 16 with an error well below 1 (but an error, not 0); the same call gives the same
    check points, so the same error."""
    rows = series_tables.chebyshev_rows([_t(23)])
    tab, edges, err = series_tables.tabulate(rows, series_tables.chebyshev_edges)
    assert tab.shape == (1, 64, N_COEF) and edges.shape == (65,)
    assert 0.0 < err <= 1.0
    u = np.cos(np.linspace(0.0, np.pi, 4001))
    assert np.max(np.abs(series_tables.evaluate(tab[0], edges, u) - C.chebval(u, _t(23)))
                  ) <= 1.5 * TOL
    smooth, _, err_s = series_tables.tabulate([np.cos], series_tables.chebyshev_edges)
    assert smooth.shape[1] == FIRST and 0.0 < err_s < 0.5
    assert series_tables.tabulate([np.cos], series_tables.chebyshev_edges)[2] == err_s


def test_the_tolerance_is_relative_to_the_rows_largest_value():
    """A row times 1000 or times 1e-3 needs the panels of the row itself; a sine row
    without floors is held to 1e-13 of its largest value at every point."""
    for scale in (1e3, 1e-3):
        tab, _, err = series_tables.tabulate(series_tables.chebyshev_rows([scale * _t(23)]),
                                             series_tables.chebyshev_edges)
        assert tab.shape[1] == 64 and err <= 1.0
    b = np.zeros(44)
    b[-1] = 2.0                                       # 2 sin(44θ)
    tab, edges, err = series_tables.tabulate(series_tables.sine_rows([b]),
                                             series_tables.uniform_edges(-math.pi, math.pi))
    assert tab.shape[1] == 256 and err <= 1.0
    th = np.linspace(-math.pi, math.pi, 6001)
    assert np.max(np.abs(series_tables.evaluate(tab[0], edges, th) - 2 * np.sin(44 * th))
                  ) <= 2.0 * 1.5 * TOL


def test_a_row_of_zeros_is_a_table_of_zeros():
    tab, _, err = series_tables.tabulate(series_tables.chebyshev_rows([np.zeros(5)]),
                                         series_tables.chebyshev_edges)
    assert tab.shape == (1, FIRST, N_COEF) and not np.any(tab) and err == 0.0


def test_a_row_that_cannot_be_tabulated_is_tried_up_to_4096_panels_and_no_further():
    asked = []

    def edges_for(n):
        asked.append(n)
        assert len(asked) <= 12, asked
        return np.linspace(-1.0, 1.0, n + 1)

    with pytest.raises(ValueError, match=r"cannot be tabulated to 1e-13 with 4096 panels"):
        series_tables.tabulate([lambda x: np.abs(x - 0.1234567)], edges_for)
    assert asked == [FIRST * 2 ** i for i in range(9)] and asked[-1] == LAST


def test_the_floors_are_clenshaws_round_off():
    """n²·ε·Σ|c_k| per row (docs/harmonics.md)."""
    rows = [np.array([1.0, -2.0, 3.0]), np.array([0.5] * 10)]
    eps = np.finfo(float).eps
    assert series_tables.chebyshev_floors(rows) == pytest.approx(
        [eps * 9 * 6.0, eps * 100 * 5.0], rel=1e-15, abs=0.0)
    (row,) = series_tables.chebyshev_rows([[1, 2, 3]])          # integer rows: as floats
    assert row(0.5) == pytest.approx(1 + 2 * 0.5 + 3 * (2 * 0.25 - 1), abs=1e-15)


def test_a_shape_built_afresh_reads_its_series_from_its_tables():
    """build.shape through the lru_cache's ``__wrapped__`` (a fresh table, not the cached
    one): at(), angle_sum() and plate_phase() against the global series, summed here."""
    real = inverse_constraint.realize_cached(0.5, 5.0, math.pi / 4, ((2, 0.075, 0.3),))
    shape, series = build._general_shape.__wrapped__(real)
    # the fewest panels the tolerance allows, each row held to its own round-off where
    # that is larger (docs/harmonics.md): 32, where 1e-13 alone would need 64
    x_rows = [series[r, :shape.lengths[r]] for r in range(cs.X_ROWS)]
    want_x, _, _ = series_tables.tabulate(series_tables.chebyshev_rows(x_rows),
                                          series_tables.chebyshev_edges,
                                          series_tables.chebyshev_floors(x_rows))
    want_a, _, _ = series_tables.tabulate(
        series_tables.sine_rows([series[r, :shape.lengths[r]] for r in (cs.TAU, cs.THETA)]),
        series_tables.uniform_edges(-math.pi, math.pi))
    assert (shape.x_panels, shape.angle_panels) == (want_x.shape[1], want_a.shape[1])
    assert shape.x_row0 == 7 and shape.angle_row0 == 7 + shape.x_panels
    t = real.tilt
    assert shape[:3] == (True, t.centre, t.radius) and (shape.alpha, shape.beta) == (1, 1)
    assert shape[4:8] == (real.tau_rate, real.t_min, t.nu0, t.blend)
    assert shape.lengths == (len(t.s_coeffs), len(t.s_coeffs) - 1, len(t.s_coeffs) - 2,
                             len(t.h_coeffs), len(real.q_coeffs), len(real.tau_coeffs),
                             len(inverse_constraint.trim_coefficients(
                                 np.array(real.theta_coeffs[1]))))
    assert series.shape[0] == 7 + shape.x_panels + shape.angle_panels
    rng = np.random.default_rng(8)
    lam = np.r_[shape.centre + shape.radius * rng.uniform(-1.0, 1.0, 60),
                shape.centre - shape.radius, shape.centre + shape.radius]
    got = np.array([tuple(cs.at(shape, series, float(x)))[1:] for x in lam])
    u = (lam - shape.centre) / shape.radius
    for r in range(cs.X_ROWS):
        coeffs = series[r, :shape.lengths[r]]
        scale = np.max(np.abs(C.chebval(np.linspace(-1, 1, 2001), coeffs)))
        allowed = max(1e-12 * scale, series_tables.chebyshev_floors([coeffs])[0])
        assert np.max(np.abs(got[:, r] - C.chebval(u, coeffs))) <= allowed, r
    ang = np.r_[rng.uniform(-math.pi, math.pi, 40), -math.pi, math.pi]
    for row, col in ((cs.TAU, 0), (cs.THETA, series_tables.DEGREE + 1)):
        b = series[row, :shape.lengths[row]]
        want = np.sin(np.multiply.outer(ang, np.arange(1, b.size + 1))) @ b
        got_a = np.array([cs.angle_sum(shape, series, col, float(a)) for a in ang])
        assert np.max(np.abs(got_a - want)) <= 1e-12 * max(np.max(np.abs(b)), 1e-300) * 10


def test_the_reported_error_is_the_largest_at_the_seeded_check_points():
    """The error tabulate reports is max |table − row| / allowed at its check points:
    CHECKS = 24 per panel at uniform random places in each panel, drawn from
    default_rng(seed) (29 unless asked), recomputed here for a row accepted at the first
    count (16 panels) and for another seed."""
    f = np.cos
    for seed in (29, 4):
        kw = {} if seed == 29 else {"seed": seed}
        tab, edges, err = series_tables.tabulate([f], series_tables.chebyshev_edges, **kw)
        assert tab.shape[1] == FIRST
        rng = np.random.default_rng(seed)
        x = (edges[:-1, None] + np.diff(edges)[:, None] * rng.uniform(0.0, 1.0, (FIRST, 24))
             ).ravel()
        want = np.max(np.abs(series_tables.evaluate(tab[0], edges, x) - f(x))) / (
            TOL * np.max(np.abs(f(x))))
        assert err == pytest.approx(want, rel=1e-12)
