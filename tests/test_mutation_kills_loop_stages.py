"""The compiled loop's stages on their own, against closed forms and independent
computations (issue 33: the fourth pass of tests/loop_mutants.py, docs/mutation_testing.md).

- ``modified_lqr``: the schedule time of each schedule (ERRATA 9) against
  :func:`orbitland_viz.control.orbital_phase_time` and the modulo written here; the gain
  rows as the cubic Hermite interpolant of a table (exact on a cubic, fourth order on a
  periodic function, continuous at the period's end); the design family's bilinear rows on
  tables whose nodes are known functions; v of (22)-(23) against −Γ⁻¹ V̄ R ζ as a matrix
  product with ρ̄ = [2λ̇ s(q), 0, 0, 0] and the lateral column; and the whole step (schedule,
  rows, (22), (14)) against the casadi :class:`~orbitland_viz.control.ReferenceController`.
- ``feedback``: (14) makes the plant (28) follow ÿ = v: the second derivative of each
  output along (28), the tilt reference's derivatives by finite differences, is v.
- ``transverse_state``: ζ (9)-(11a) with ż* fed forward against the casadi controller for
  both families; by hand: I of (38) on the design's orbit, on the estimated plate's and
  bounded when phase locking, a general motion's f = atan(κ s) and I = ẋ² − κh, the
  observer's tilt, the heaving deck, and the levelled reference atan(r(t) s(λ)) by finite
  differences.
- ``measurement``: the state d steps ago plus this step's noise; ``observer``: the
  discrete error dynamics e_{k+1} = M e_k to a constant disturbance, the bound, the
  delayed thrust.
- ``deck_heave``, ``lateral_axis``, ``plate_belief``: the deck's rows, the crest timing,
  the floor, GO and r = g/(g + a(t)) by finite differences; e_y, ė_y and the steering
  angle against :class:`orbitland_viz.lateral.LateralReference` and by finite differences
  (harmonics, estimated rows, observer, levelled heave); the belief as plate_estimator's
  filter run here on the samples due, clamped to the design family.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz.constraints import functions
from orbitland_viz.control import AltitudePlan, ReferenceController, orbital_phase_time
from orbitland_viz.loop import (
    build,
    deck_heave,
    feedback,
    lateral_axis,
    measurement,
    modified_lqr,
    observer,
    plate_belief,
    supervisor,
)
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.loop import transverse_state as transverse
from orbitland_viz.loop.attitude import trig
from orbitland_viz.loop.deck_heave import DeckHeave, HeaveForce
from orbitland_viz.loop.measurement import Measurement
from orbitland_viz.loop.observer import DisturbanceObserver
from orbitland_viz.loop.plate_belief import NO_SHAPE_GAINS
from orbitland_viz.loop.supervisor import Guidance
from orbitland_viz.scenario import G

SINE, _ = build.shape(None)
GENERAL = SINE._replace(general=True, t_min=0.37)
STILL_DECK = DeckHeave(False, False, False)
NO_FORCE = HeaveForce(False, 1.0, 0.0, 0.0, 1.0)
OFF = supervisor.PhaseLock(False, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                           0.0)
ON = OFF._replace(enabled=True)

#: the shape offsets' buffer (Workspace.shape_offsets) where no shape is estimated
NO_OFFSETS = np.zeros(cs.MAX_TERMS)



def _guide(**kw):
    g = Guidance(0.0, 0.0, 0.0, 0.16, 0.0, 2.0, 0.0, False, 0.0, 0.0, 0.0, cs.NO_SHAPE_AT)
    return g._replace(**kw)


@pytest.fixture(scope="module")
def design1(case1):
    import orbitland_viz as ov

    return ov.design(case1)


# --- modified_lqr.schedule_time ------------------------------------------------------------

def _wrap(a, p):
    return a - p * math.floor(a / p)


@pytest.mark.parametrize("estimated", [False, True])
def test_each_schedule_reads_its_own_clock(estimated):
    """ERRATA 9: on time t mod T; phase-locked on the vehicle's phase (θ_v − ϑ)/ω mod T;
    the phase schedule on the angle of (x, ẋ/ω) (control.orbital_phase_time); a general
    plate motion, locking or on phase, on the realized orbit's (t_min + τ) mod T. On the
    estimated plate each is the same phase fraction of the design's orbit times the
    believed period T̂ (a fraction of the design's period for the realized orbit)."""
    design = plate_belief.DesignPlate(5.0, 0.3, 0.16, 0.5, 0.0, 0.0)
    t_hat = 4.6 if estimated else 5.0            # the belief's period (the design's if not)
    belief = plate_belief.Belief(2 * math.pi / t_hat, t_hat, 0.16, 0.5, 1.9 + 2 * math.pi * 3)
    w = belief.omega
    x, xd, t = -0.21, 0.33, 23.7
    guide = _guide(phase=2.2 + 6 * math.pi, orbit_time=1.4)   # an odd number of turns

    def ts(lock, shape, phase_schedule):
        return modified_lqr.schedule_time(design, lock, shape, estimated, phase_schedule,
                                          belief, guide, x, xd, t)

    if estimated:
        def want(frac):
            return pytest.approx((frac * t_hat, frac), abs=1e-12)
        assert ts(OFF, SINE, False) == want(_wrap(belief.phase - 0.3, 2 * math.pi)
                                            / (2 * math.pi))
        assert ts(ON, SINE, False) == want(_wrap(guide.phase - 0.3, 2 * math.pi)
                                           / (2 * math.pi))
        ang = math.atan2(x, xd / w)
        assert ts(OFF, SINE, True) == want(_wrap(ang - 0.3, 2 * math.pi) / (2 * math.pi))
        assert ts(ON, GENERAL, False) == want(_wrap((0.37 + 1.4) / 5.0, 1.0))
        assert ts(OFF, GENERAL, True) == want(_wrap((0.37 + 1.4) / 5.0, 1.0))
        g2 = guide._replace(orbit_time=4.9)      # past the design's period: wrapped
        assert modified_lqr.schedule_time(design, ON, GENERAL, True, False, belief, g2, x,
                                          xd, t) == want((0.37 + 4.9) / 5.0 - 1.0)
        # a general motion on the time schedule keeps the sine's plate phase
        assert ts(OFF, GENERAL, False) == ts(OFF, SINE, False)
    else:
        # (the fraction is read on the estimated plate only)
        assert ts(OFF, SINE, False)[0] == pytest.approx(_wrap(t, 5.0), abs=1e-12)
        assert ts(ON, SINE, False)[0] == pytest.approx(_wrap((guide.phase - 0.3) / w, 5.0),
                                                       abs=1e-12)
        assert ts(OFF, SINE, True)[0] == pytest.approx(
            orbital_phase_time(x, xd, w, 0.3, 5.0), abs=1e-12)
        assert ts(ON, GENERAL, False)[0] == pytest.approx(0.37 + 1.4, abs=1e-12)
        assert ts(OFF, GENERAL, True)[0] == pytest.approx(0.37 + 1.4, abs=1e-12)
        g2 = guide._replace(orbit_time=4.9)      # past the period: wrapped
        assert modified_lqr.schedule_time(design, ON, GENERAL, False, False, belief, g2, x,
                                          xd, t)[0] == pytest.approx(0.37 + 4.9 - 5.0)
        assert ts(OFF, GENERAL, False)[0] == pytest.approx(_wrap(t, 5.0), abs=1e-12)


def test_the_phase_schedule_is_the_orbits_time_in_every_quadrant():
    """(x, ẋ) on the design's orbit x = A sin(ωt + ϑ): the phase schedule returns t mod T
    wherever on the orbit the vehicle is."""
    design = plate_belief.DesignPlate(5.0, 0.3, 0.16, 0.5, 0.0, 0.0)
    w = 2 * math.pi / 5.0
    belief = plate_belief.Belief(w, 5.0, 0.16, 0.5, 0.0)
    for t in np.linspace(0.05, 4.95, 23):
        x, xd = 0.5 * math.sin(w * t + 0.3), 0.5 * w * math.cos(w * t + 0.3)
        ts, _ = modified_lqr.schedule_time(design, OFF, SINE, False, True, belief, _guide(),
                                           x, xd, t + 10.0)
        assert ts == pytest.approx(t, abs=1e-12)


# --- modified_lqr.gain_rows ----------------------------------------------------------------

def _table(f, df, period, n):
    t = np.arange(n) * (period / n)
    return np.concatenate([f(t), df(t)], axis=1)


def test_the_gain_rows_are_exact_on_a_cubic_between_interior_nodes():
    """A cubic per column with its derivative: the Hermite interpolant reproduces it."""
    coef = np.array([[0.3, -1.2, 0.7, 0.05], [-2.0, 0.4, -0.3, 0.11], [1.0, 0.0, 0.2, -0.02]])

    def f(t):
        return np.stack([c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3 for c in coef], axis=1)

    def df(t):
        return np.stack([c[1] + 2 * c[2] * t + 3 * c[3] * t**2 for c in coef], axis=1)

    period, n = 6.0, 8
    tab = _table(f, df, period, n)
    out = np.empty(3)
    for ts in np.linspace(0.0, period * (n - 1) / n, 41)[:-1] + 0.013:
        modified_lqr.gain_rows(tab, ts, period, out)
        np.testing.assert_allclose(out, f(np.array([ts]))[0], rtol=0, atol=1e-12)


def test_the_gain_rows_are_fourth_order_on_a_periodic_table_and_wrap_at_its_end():
    """Periodic rows: the error at points between the nodes (the last interval, which
    interpolates toward node 0, included) is within the Hermite bound and falls like h⁴;
    at the nodes the rows are the table's; just below the period they are node 0's."""
    period = 3.0

    def f(t):
        a = 2 * np.pi * t / period
        return np.stack([np.sin(a + 0.4), np.cos(2 * a) + 0.3 * np.sin(a)], axis=1)

    def df(t):
        a = 2 * np.pi * t / period
        k = 2 * np.pi / period
        return np.stack([k * np.cos(a + 0.4), -2 * k * np.sin(2 * a) + 0.3 * k * np.cos(a)],
                        axis=1)

    out = np.empty(2)
    errs = []
    for n in (16, 32):
        tab = _table(f, df, period, n)
        pts = (np.arange(n) + 0.37) * (period / n)
        err = 0.0
        for ts in pts:
            modified_lqr.gain_rows(tab, ts, period, out)
            err = max(err, np.max(np.abs(out - f(np.array([ts]))[0])))
        errs.append(err)
        for i in (0, 5, n - 1):
            modified_lqr.gain_rows(tab, i * period / n, period, out)
            np.testing.assert_allclose(out, tab[i, :2], rtol=0, atol=1e-14)
        modified_lqr.gain_rows(tab, period - 1e-12, period, out)
        np.testing.assert_allclose(out, tab[0, :2], rtol=0, atol=1e-9)
    # the Hermite bound h⁴/384·max|f⁗| (f⁗ ≤ k⁴ + 16k⁴ for the second column), and h⁴
    k = 2 * np.pi / period
    assert errs[0] < (period / 16) ** 4 / 384 * 17 * k**4, errs
    assert 12 < errs[0] / errs[1] < 20, errs


def test_the_gain_rows_at_a_time_that_rounds_to_the_period_are_node_zeros():
    """t_s one ulp below T can round to t_s/h = n: the index wraps to node 0 (the rows are
    continuous there) instead of reading past the table."""
    n = 50                      # h = T/n is rounded (for a power of two it is not)
    for period in np.linspace(1.0, 9.0, 400):
        ts = np.nextafter(period, 0.0)
        if ts / (period / n) >= n:
            break
    else:
        pytest.fail("no period found whose last float rounds to n")
    tab = np.zeros((n, 2))
    tab[:, 0] = np.arange(n) + 1.0                 # distinct rows, zero rates
    out = np.empty(1)
    modified_lqr.gain_rows(tab, ts, period, out)
    assert out[0] == 1.0


# --- modified_lqr.grid_weight, family_rows ---------------------------------------------------

def test_the_grid_weight_is_the_cell_and_fraction_clamped_to_the_ends():
    grid = np.array([2.0, 3.0, 5.0, 9.0])
    assert modified_lqr.grid_weight(grid, 1.0) == (0, 0.0)
    assert modified_lqr.grid_weight(grid, 2.0) == (0, 0.0)
    assert modified_lqr.grid_weight(grid, 12.0) == (2, 1.0)
    assert modified_lqr.grid_weight(grid, 9.0) == (2, 1.0)
    i, f = modified_lqr.grid_weight(grid, 2.25)
    assert (i, f) == (0, pytest.approx(0.25))
    i, f = modified_lqr.grid_weight(grid, 4.5)
    assert (i, f) == (1, pytest.approx(0.75))
    i, f = modified_lqr.grid_weight(grid, 8.0)
    assert (i, f) == (2, pytest.approx(0.75))
    assert modified_lqr.grid_weight(np.array([4.0]), 7.0) == (0, 0.0)
    assert modified_lqr.grid_weight(np.array([4.0]), 1.0) == (0, 0.0)


def _family(periods, amplitudes, n=32):
    """Node (T_i, A_j)'s table: rows c_ij·(sin(2π s/T_i + col)) with c_ij bilinear in
    (T, A), so the family's bilinear interpolation is exact in (T, A)."""
    def c(T, A):
        return 0.7 + 0.3 * T - 1.1 * A + 0.25 * T * A

    tables = np.empty((len(periods), len(amplitudes), n, 6))
    for i, T in enumerate(periods):
        for j, A in enumerate(amplitudes):
            def f(t, T=T, A=A):
                return np.stack([c(T, A) * np.sin(2 * np.pi * t / T + col)
                                 for col in range(3)], axis=1)

            def df(t, T=T, A=A):
                return np.stack([c(T, A) * 2 * np.pi / T * np.cos(2 * np.pi * t / T + col)
                                 for col in range(3)], axis=1)
            tables[i, j] = _table(f, df, T, n)
    return tables, c


def test_the_family_rows_are_bilinear_in_period_and_amplitude_at_the_phase_fraction():
    """Between the family's nodes, at their edges and beyond (clamped), the rows are
    c(T, A)·sin(2π·frac + col) with c bilinear; frac on a table node so that each node's
    rows are exact."""
    periods, amplitudes = np.array([2.0, 3.0, 5.0]), np.array([0.1, 0.4, 1.0])
    tables, c = _family(periods, amplitudes)
    out, tmp = np.empty(3), np.empty(3)
    frac = 5 / 32
    for T, A in [(2.6, 0.25), (4.1, 0.9), (3.0, 0.4), (2.0, 0.1), (5.0, 1.0), (1.2, 0.7),
                 (7.0, 0.05), (4.0, 3.0), (2.5, 0.1)]:
        Tc, Ac = min(max(T, 2.0), 5.0), min(max(A, 0.1), 1.0)
        modified_lqr.family_rows(periods, amplitudes, tables, NO_SHAPE_GAINS, NO_OFFSETS,
                                 1.0, frac, T, A, out, tmp)
        want = c(Tc, Ac) * np.sin(2 * np.pi * frac + np.arange(3))
        np.testing.assert_allclose(out, want, rtol=0, atol=1e-12, err_msg=f"{T}, {A}")


def test_the_family_rows_of_a_single_node_family_are_its_table():
    tables, c = _family(np.array([4.0]), np.array([0.5]))
    out, tmp = np.full(3, np.nan), np.empty(3)
    modified_lqr.family_rows(np.array([4.0]), np.array([0.5]), tables, NO_SHAPE_GAINS,
                             NO_OFFSETS, 1.0, 0.75, 6.0, 0.2, out, tmp)
    np.testing.assert_allclose(out, c(4.0, 0.5) * np.sin(1.5 * np.pi + np.arange(3)),
                               atol=1e-12)


# --- modified_lqr.lqr_input ------------------------------------------------------------------

@pytest.mark.parametrize("lateral", [False, True])
def test_the_input_is_minus_gamma_inverse_v_bar_r_zeta(case1, lateral):
    """(22) as a matrix product: V̄ = [ρ̄, O, I] (4 × 9; with the lateral axis the column
    c̄_y = [s_y, 0, 0, 0] at ė_y's place 10 of 11) with ρ̄ = [2λ̇ s(q), 0, 0, 0],
    s(q) = cψ tanθ + sψ tanφ/cθ (23) and s_y = e3_y/(cφcθ); R a symmetric matrix."""
    rng = np.random.default_rng(7)
    nz = 11 if lateral else 9
    a = rng.normal(size=(nz, nz))
    R = a + a.T
    zeta = rng.normal(size=nz)
    used = [0, 5, 6, 7, 8] + ([10] if lateral else [])
    rows = R[used].ravel()
    phi, theta, psi, xd = 0.21, -0.33, 1.2, 0.74
    gamma_inv = (1.7, 0.6, 2.3, 0.9)
    ctrl = build.controller(case1)._replace(gamma_inv=gamma_inv)
    ctrl = ctrl._replace(lateral=ctrl.lateral._replace(enabled=lateral))
    v = np.empty(4)
    modified_lqr.lqr_input(ctrl, rows, zeta, trig(phi, theta, psi), xd, v)
    s_q = math.cos(psi) * math.tan(theta) + math.sin(psi) * math.tan(phi) / math.cos(theta)
    e3_y = (math.cos(phi) * math.sin(theta) * math.sin(psi)
            - math.sin(phi) * math.cos(psi))
    v_bar = np.zeros((4, nz))
    v_bar[0, 0] = 2 * xd * s_q
    v_bar[:, 5:9] = np.eye(4)
    if lateral:
        v_bar[0, 10] = e3_y / (math.cos(phi) * math.cos(theta))
    np.testing.assert_allclose(v, -np.array(gamma_inv) * (v_bar @ R @ zeta), rtol=1e-13,
                               atol=1e-13)


# --- the whole step against the reference controller -----------------------------------------

def _plan_guide(plan, t, belief):
    """The guidance of the paper's strategy at t: ν' = ν, the altitude plan z*(t) of the
    reference (control.AltitudePlan) and its rate."""
    return _guide(nu_p=belief.nu, altitude=-float(plan.z_ref(t)),
                  altitude_rate=-float(plan.z_ref_dot(t)))


@pytest.mark.parametrize("schedule", ["time", "phase"])
def test_the_step_from_zeta_to_the_inputs_is_the_reference_controllers(case1, design1,
                                                                       schedule):
    """Schedule, rows, (22) and (14) from the stages, against the casadi controller's
    τ = K⁻¹(v − w) at scattered measured states; the time schedule at the gain table's
    nodes (the rows exact there), the phase schedule between them."""
    sc = case1.with_values("control.schedule", schedule)
    ref = ReferenceController(functions(sc.control.family), sc.vehicle.mass, sc.platform.nu,
                              np.array(sc.gains.gamma), design1.riccati, design1.orbit,
                              AltitudePlan.from_task(sc.task), schedule=schedule)
    rec = build.records(sc, design1)
    rng = np.random.default_rng(11)
    zeta, rows, v = np.empty(9), np.empty(rec.table.shape[1] // 2), np.empty(4)
    n = rec.table.shape[0]
    h = rec.design.period / n
    w = 2 * math.pi / rec.design.period
    for k in (0, 3, 17, 40, 101):
        t = k * h + 2 * rec.design.period
        meas = np.array(sc.initial_state.as_tuple()) + rng.normal(0, 0.05, 12)
        belief, _ = plate_belief.believe(rec.design, rec.estimator, np.empty(12),
                                         plate_belief.Sampling(0, 0.0), rec.samples,
                                         rec.plate_rows, rec.estimate_out, NO_OFFSETS, w, t,
                                         0.001, 0, G)
        guide = _plan_guide(AltitudePlan.from_task(sc.task), t, belief)
        c, f2, w_time = transverse.transverse_state(
            rec.controller, rec.design, rec.lock, rec.shape, rec.series, False, belief, guide,
            meas, np.zeros(3), G, zeta, rec.deck, NO_FORCE)
        ts, _ = modified_lqr.schedule_time(rec.design, rec.lock, rec.shape, False,
                                           rec.controller.phase_schedule, belief, guide,
                                           meas[0], meas[6], t)
        modified_lqr.gain_rows(rec.table, ts, belief.period, rows)
        tr = trig(meas[3], meas[4], meas[5])
        modified_lqr.lqr_input(rec.controller, rows, zeta, tr, meas[6], v)
        got = feedback.thrust_and_torques(rec.controller, rec.shape, rec.deck, guide.nu_p, c,
                                          f2, w_time, meas[0], meas[6], v, 0.0, tr, G)
        want, _ = ref(t, meas)
        assert ts == pytest.approx(ref.schedule_time(t, meas), abs=1e-12)
        tol = 1e-9 if schedule == "time" else 1e-6
        np.testing.assert_allclose(got, want, rtol=tol, atol=tol * np.abs(want).max())


# --- feedback (14): ÿ = v along the plant (28) -------------------------------------------------

def _second_derivative(f, x, h=1e-4):
    return (f(x + h) - 2 * f(x) + f(x - h)) / (h * h)


def _derivative(f, x, h=1e-5):
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.mark.parametrize("tilt", [1, 2, 3])
@pytest.mark.parametrize("kind", ["sine", "general", "level", "observer"])
def test_the_feedback_makes_each_output_a_double_integrator(case1, tilt, kind):
    """Apply (u, τ̄) of (14) to (28) (p̈ = g e_z − u e3/m + d, η̈ = τ̄) at a measured state:
    z̈ = v1, the tilt row's ÿ = η̈ − d²f(x(t), t)/dt² = v_tilt (f = atan(ν'x) of the sine,
    any f(x) of a general motion, plus time terms w_time with the deck's levelled force),
    and the other rows η̈ = v. With the observer the thrust adds d̂_z, cancelling d_z."""
    nu_p = 0.21
    if kind == "sine":
        def f(x):
            return math.atan(nu_p * x)
    else:
        def f(x):
            return math.atan(0.18 * x + 0.05 * x**3) + 0.02 * x * x
    ctrl = build.controller(case1)._replace(tilt=tilt)
    d_z, d_true = 0.37, 0.0           # d̂_z is read only with the observer on
    if kind == "observer":
        ctrl = ctrl._replace(observer=DisturbanceObserver(2.0, 1.0, 5.0))
        d_true = d_z
    shape = SINE if kind == "sine" else GENERAL
    deck = STILL_DECK._replace(level_force=kind == "level")
    w_time = 0.43 if kind == "level" else 0.0
    x, xd = 0.31, -0.52
    eta = (0.12, -0.09, 1.4)
    v = np.array([0.8, -1.3, 0.6, 2.1])
    c, f2 = _derivative(f, x), _second_derivative(f, x)
    m = ctrl.mass
    tr = trig(*eta)
    u, t1, t2, t3 = feedback.thrust_and_torques(ctrl, shape, deck, nu_p, c, f2, w_time, x, xd,
                                                v, d_z, tr, G)
    cf, sf, ct, st, cp, sp = tr
    e3 = np.array([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct])
    acc = np.array([0.0, 0.0, G]) - u * e3 / m + np.array([0.0, 0.0, d_true])
    tau = np.array([t1, t2, t3])
    assert acc[2] == pytest.approx(v[0], abs=1e-12)
    # d²f(x(t))/dt² = f′ẍ + f″ẋ², and the levelled force's time terms
    y_dd = tau.copy()
    y_dd[tilt - 1] -= c * acc[0] + f2 * xd * xd + w_time
    np.testing.assert_allclose(y_dd, v[1:], rtol=0, atol=1e-6 if kind != "sine" else 1e-7)
    others = [i for i in range(3) if i != tilt - 1]
    np.testing.assert_array_equal(tau[others], v[1:][others])


# --- transverse_state: ζ (9)-(11a) and I (38) ------------------------------------------------

@pytest.mark.parametrize("family", ["roll", "pitch"])
def test_zeta_with_the_altitude_fed_forward_on_the_ramp_is_the_reference_controllers(
        case1, design1, family):
    """ẏ1 = ż − ż* (ERRATA 8's alternative, ``control.altitude_feedforward``) on the ramp,
    for the roll family (tilt on φ, ψ = π/2) and the pitch family (tilt on θ), against the
    casadi controller's ζ."""
    sc = case1.with_values("control.altitude_feedforward", True).with_values(
        "control.family", family)
    plan = AltitudePlan.from_task(sc.task)
    ref = ReferenceController(functions(family), sc.vehicle.mass, sc.platform.nu,
                              np.array(sc.gains.gamma), design1.riccati, design1.orbit, plan,
                              altitude_feedforward=True)
    rec = build.records(sc, design1)
    assert rec.controller.feedforward and rec.controller.tilt == (1 if family == "roll" else 2)
    rng = np.random.default_rng(5)
    zeta = np.empty(9)
    w = 2 * math.pi / rec.design.period
    for t in np.linspace(sc.task.ramp_start + 0.5, sc.task.ramp_end - 0.5, 4):
        assert plan.z_ref_dot(t) != 0.0
        meas = np.array(sc.initial_state.as_tuple()) + rng.normal(0, 0.05, 12)
        if family == "pitch":
            meas[5] -= math.pi / 2           # near the pitch family's ψ = 0
        belief, _ = plate_belief.believe(rec.design, rec.estimator, np.empty(12),
                                         plate_belief.Sampling(0, 0.0), rec.samples,
                                         rec.plate_rows, rec.estimate_out, NO_OFFSETS, w, t,
                                         0.001, 0, G)
        guide = _plan_guide(plan, t, belief)
        transverse.transverse_state(rec.controller, rec.design, rec.lock, rec.shape,
                                    rec.series, False, belief, guide, meas, np.zeros(3), G,
                                    zeta, rec.deck, NO_FORCE)
        np.testing.assert_allclose(zeta, ref.zeta(t, meas)[0], rtol=1e-9, atol=1e-12)


def _ctrl(case1, tilt=1, observer=False, feedforward=False):
    ctrl = build.controller(case1)._replace(tilt=tilt, ref_angles=(0.05, -0.04, 0.3),
                                            feedforward=feedforward)
    if observer:
        ctrl = ctrl._replace(observer=DisturbanceObserver(2.0, 1.0, 5.0))
    return ctrl


MEAS = np.array([0.27, 0.1, -1.6, 0.11, -0.07, 0.35, -0.44, 0.2, 0.13, 0.3, -0.25, 0.15])


def _zeta_by_hand(ctrl, f, c, energy, z_star, zd_star, meas=MEAS):
    """ζ of (9)-(11a) from the tilt reference f, its slope c = ∂f/∂λ, I and z*, ż*."""
    tilt = ctrl.tilt
    ref = np.array(ctrl.ref_angles)
    ref[tilt - 1] += f
    rate = np.zeros(3)
    rate[tilt - 1] = c * meas[6]
    return np.r_[energy, meas[2] - z_star, meas[3:6] - ref, meas[8] - zd_star,
                 meas[9:12] - rate]


def _fill(ctrl, design, lock, shape, estimated, belief, guide, d_hat=(0.0, 0.0, 0.0),
          deck=STILL_DECK, force=NO_FORCE, meas=MEAS):
    zeta = np.full(9, np.nan)
    out = transverse.transverse_state(ctrl, design, lock, shape, np.zeros((7, 1)), estimated,
                                      belief, guide, meas, np.array(d_hat), G, zeta, deck,
                                      force)
    return zeta, out


DESIGN = plate_belief.DesignPlate(5.0, 0.3, 0.16, 0.5, 0.12, -0.31)
BELIEF = plate_belief.Belief(2 * math.pi / 5.0, 5.0, 0.16, 0.5, 0.0)


@pytest.mark.parametrize("tilt", [1, 2, 3])
@pytest.mark.parametrize("feedforward", [False, True])
def test_zeta_of_the_sine_by_hand_with_the_paper_integral(case1, tilt, feedforward):
    """The sine's f = atan(ν'x), c = ν'/(1 + ν'²x²) on the tilt row (ν' = 0.19 from the
    guide, not the belief's ν), I = ẋ² − λ̇0² + gν(x² − λ0²) (38) with ν the belief's,
    z* = −altitude and ż* = −rate fed forward or not."""
    ctrl = _ctrl(case1, tilt, feedforward=feedforward)
    guide = _guide(nu_p=0.19, altitude=1.7, altitude_rate=-0.4)
    zeta, (c, f2, w_time) = _fill(ctrl, DESIGN, OFF, SINE, False, BELIEF, guide)
    x, xd = MEAS[0], MEAS[6]
    energy = xd**2 - 0.31**2 + G * 0.16 * (x * x - 0.12**2)
    want_c = 0.19 / (1 + 0.19**2 * x * x)
    assert (c, f2, w_time) == (pytest.approx(want_c, rel=1e-14), 0.0, 0.0)
    want = _zeta_by_hand(ctrl, math.atan(0.19 * x), want_c, energy, -1.7,
                         0.4 if feedforward else 0.0)
    np.testing.assert_allclose(zeta, want, rtol=1e-13, atol=1e-14)


def test_the_integral_on_the_estimated_plate_is_its_orbits_energy(case1):
    """On the estimated plate I = ẋ² + gν̂(x² − Â²): zero on the orbit of amplitude Â,
    x = Â sin, ẋ = Â ω̂ cos with gν̂ = ω̂² (the belief's own ν̂ and Â, not the design's)."""
    w = 2 * math.pi / 4.4
    belief = plate_belief.Belief(w, 4.4, w * w / G, 0.61, 0.0, True)
    ctrl = _ctrl(case1)
    for a in (0.3, 1.9, 4.0):
        meas = MEAS.copy()
        meas[0], meas[6] = 0.61 * math.sin(a), 0.61 * w * math.cos(a)
        zeta, _ = _fill(ctrl, DESIGN, OFF, SINE, True, belief, _guide(), meas=meas)
        assert zeta[0] == pytest.approx(0.0, abs=1e-13)
    zeta, _ = _fill(ctrl, DESIGN, OFF, SINE, True, belief, _guide())
    assert zeta[0] == pytest.approx(MEAS[6] ** 2 + w * w * (MEAS[0] ** 2 - 0.61**2),
                                    rel=1e-13)


def test_the_phase_locked_integral_is_the_bounded_raw_one(case1):
    """Phase-locked, I = I_max tanh(I'/I_max) (docs/phase_locked.md (d)); I_max = 0: I'."""
    ctrl = _ctrl(case1)
    for raw in (-3.0, -0.2, 0.05, 0.9, 7.0):
        zeta, _ = _fill(ctrl, DESIGN, ON._replace(energy_bound=0.8), SINE, False, BELIEF,
                        _guide(i_raw=raw))
        assert zeta[0] == pytest.approx(0.8 * math.tanh(raw / 0.8), rel=1e-14)
        zeta, _ = _fill(ctrl, DESIGN, ON, SINE, True, BELIEF, _guide(i_raw=raw))
        assert zeta[0] == raw


def _local_s(here, x):
    """s(λ) near x from the series' values there (s, s′, s″): what fixes f, f′, f″ at x."""
    def s(lam):
        d = lam - x
        return here.s + here.ds * d + 0.5 * here.dds * d * d
    return s


@pytest.mark.parametrize("tilt", [1, 3])
def test_zeta_of_a_general_motion_by_hand(case1, tilt):
    """A general plate motion: f = atan(κ s(λ)) with κ = ν'/ν, c = f′, f″ by finite
    differences of f, and I = ẋ² − κ h(λ) (the generalized (38)), from the series' values
    at x (inside the orbit: no continuation)."""
    here = cs.ShapeAt(0.0, 0.23, 0.41, -0.35, 0.52, 0.0)
    ctrl = _ctrl(case1, tilt)
    kappa = 1.1
    guide = _guide(nu_p=1.1 * BELIEF.nu, altitude=1.2, here=here)
    zeta, (c, f2, w_time) = _fill(ctrl, DESIGN, OFF, GENERAL, False, BELIEF, guide)
    x, xd = MEAS[0], MEAS[6]
    s = _local_s(here, x)

    def f(lam):
        return math.atan(kappa * s(lam))
    assert c == pytest.approx(_derivative(f, x), rel=1e-8)
    assert f2 == pytest.approx(_second_derivative(f, x), rel=1e-5)
    assert w_time == 0.0
    want = _zeta_by_hand(ctrl, f(x), c, xd * xd - kappa * 0.52, -1.2, 0.0)
    np.testing.assert_allclose(zeta, want, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("general", [False, True])
def test_the_observer_tilts_the_reference_by_d_hat_x_over_g_times_the_heave_ratio(case1,
                                                                                  general):
    """With the observer on, the tilt reference adds d̂_x·ratio/g (the tilt whose
    horizontal force (g + λ̂̈_z) tan φ cancels d̂_x, ratio = g/(g + λ̂̈_z)); the rate
    reference is unchanged. Off, d̂ is not read."""
    here = cs.ShapeAt(0.0, 0.23, 0.41, -0.35, 0.52, 0.0)
    shape = GENERAL if general else SINE
    guide = _guide(here=here, nu_p=BELIEF.nu)
    force = NO_FORCE._replace(ratio=0.93)
    d_hat = (0.6, -0.2, 0.4)
    base, _ = _fill(_ctrl(case1), DESIGN, OFF, shape, False, BELIEF, guide)
    on, _ = _fill(_ctrl(case1, observer=True), DESIGN, OFF, shape, False, BELIEF, guide,
                  d_hat, force=force)
    off, _ = _fill(_ctrl(case1), DESIGN, OFF, shape, False, BELIEF, guide, d_hat,
                   force=force)
    delta = np.zeros(9)
    delta[2] = -0.6 / G * 0.93
    np.testing.assert_allclose(on - base, delta, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(off, base)


def test_zeta_on_a_heaving_deck_follows_the_heave(case1):
    """The deck's believed heave: z* = −(altitude + heave), ẏ1 = ż + rate + heave's rate
    (the whole ż*, fed forward or not)."""
    guide = _guide(altitude=1.4, altitude_rate=-0.3, heaving=True, heave=0.07,
                   heave_rate=-0.12, nu_p=BELIEF.nu)
    for ff in (False, True):
        ctrl = _ctrl(case1, feedforward=ff)
        zeta, _ = _fill(ctrl, DESIGN, OFF, SINE, False, BELIEF, guide)
        x = MEAS[0]
        want = _zeta_by_hand(ctrl, math.atan(0.16 * x), 0.16 / (1 + (0.16 * x) ** 2),
                             MEAS[6] ** 2 - 0.31**2 + G * 0.16 * (x * x - 0.12**2),
                             -(1.4 + 0.07), -(-0.3 - 0.12))
        np.testing.assert_allclose(zeta, want, rtol=1e-13, atol=1e-14)


def _levelled(s, r_poly, x, t0=0.0):
    """φ*(λ, t) = atan(r(t)·s(λ)) with r(t) the quadratic of r, ṙ, r̈."""
    r, rd, rdd = r_poly

    def phi(lam, t):
        return math.atan((r + rd * (t - t0) + 0.5 * rdd * (t - t0) ** 2) * s(lam))
    return phi


def _partials(phi, x, e=1e-4):
    """φ, ∂φ/∂λ, ∂²φ/∂λ², ∂φ/∂t, ∂²φ/∂λ∂t, ∂²φ/∂t² at (x, 0) by central differences."""
    p = phi
    return (p(x, 0), (p(x + e, 0) - p(x - e, 0)) / (2 * e),
            (p(x + e, 0) - 2 * p(x, 0) + p(x - e, 0)) / e**2,
            (p(x, e) - p(x, -e)) / (2 * e),
            (p(x + e, e) - p(x + e, -e) - p(x - e, e) + p(x - e, -e)) / (4 * e * e),
            (p(x, e) - 2 * p(x, 0) + p(x, -e)) / e**2)


R_POLY = (0.94, 0.31, -0.8)


@pytest.mark.parametrize("general", [False, True])
def test_the_levelled_tilt_reference_is_atan_of_r_times_s(general):
    """level_force against finite differences of φ*(λ, t) = atan(r(t) s(λ)): the sine's
    s = ν'λ, or s = tan f(λ) of a general motion given by f, f′, f″ at x."""
    x, xd, nu_p = 0.37, -0.6, 0.21
    if general:
        def fa(lam):
            return math.atan(0.18 * lam + 0.05 * lam**3) + 0.02 * lam * lam
        f, c, f2 = fa(x), _derivative(fa, x), _second_derivative(fa, x)

        def s(lam):
            return math.tan(fa(lam))
    else:
        f, c, f2 = math.atan(nu_p * x), nu_p / (1 + (nu_p * x) ** 2), 0.0

        def s(lam):
            return nu_p * lam
    force = HeaveForce(True, *R_POLY, 1.0)
    got = transverse.level_force(GENERAL if general else SINE, f, c, f2, nu_p, x, xd, force)
    p, p_l, p_ll, p_t, p_lt, p_tt = _partials(_levelled(s, R_POLY, x), x)
    np.testing.assert_allclose(got, (p, p_l, p_ll, p_t, 2 * p_lt * xd + p_tt), rtol=2e-6,
                               atol=1e-7)


@pytest.mark.parametrize("tilt", [1, 2])
@pytest.mark.parametrize("general", [False, True])
def test_zeta_with_the_levelled_force_refers_to_the_moving_reference(case1, tilt, general):
    """deck.level_force: the tilt row's ζ is η − φ*(x, t) and its rate η̇ − ∂φ*/∂λ·ẋ −
    ∂φ*/∂t; the stage returns ∂φ*/∂λ, ∂²φ*/∂λ² and the feedback's time terms
    2∂²φ*/∂λ∂t·ẋ + ∂²φ*/∂t², all by finite differences of φ* = atan(r(t)·s(λ)): the
    sine's s = ν'λ, or a general motion's κ·s(λ) from the series at x."""
    ctrl = _ctrl(case1, tilt)
    x, xd = MEAS[0], MEAS[6]
    here = cs.ShapeAt(0.0, 0.23, 0.41, -0.35, 0.52, 0.0)
    nu_p = 0.19 if not general else 1.1 * BELIEF.nu
    guide = _guide(nu_p=nu_p, altitude=1.5, here=here)
    deck = STILL_DECK._replace(level_force=True)
    force = HeaveForce(True, *R_POLY, 1.0)
    zeta, (c, f2, w_time) = _fill(ctrl, DESIGN, OFF, GENERAL if general else SINE, False,
                                  BELIEF, guide, deck=deck, force=force)
    if general:
        local = _local_s(here, x)

        def s(lam):
            return 1.1 * local(lam)
        energy = xd * xd - 1.1 * 0.52
    else:
        def s(lam):
            return nu_p * lam
        energy = xd**2 - 0.31**2 + G * 0.16 * (x * x - 0.12**2)
    p, p_l, p_ll, p_t, p_lt, p_tt = _partials(_levelled(s, R_POLY, x), x)
    assert (c, f2, w_time) == (pytest.approx(p_l, rel=1e-7), pytest.approx(p_ll, rel=1e-5),
                               pytest.approx(2 * p_lt * xd + p_tt, rel=1e-5))
    want = _zeta_by_hand(ctrl, p, p_l, energy, -1.5, 0.0)
    want[5 + tilt] -= p_t
    np.testing.assert_allclose(zeta, want, rtol=1e-7, atol=1e-9)


def test_past_the_orbits_edge_zeta_takes_the_continued_series_of_the_flown_shape(case1):
    """x past a turning point (dl ≠ 0): f, f′ and h are the continuation of the flown shape
    (its blend width and edge slope, constraint_shape.tilt_terms, with g): the stage hands
    the shape and g on, and I = ẋ² − h."""
    here = cs.ShapeAt(0.04, 0.23, 0.41, -0.35, 0.52, 0.0)
    shape = GENERAL._replace(blend=0.05, nu0=0.3, alpha=0.9, beta=1.2)
    guide = _guide(nu_p=BELIEF.nu, here=here)
    ctrl = _ctrl(case1)
    zeta, (c, f2, _) = _fill(ctrl, DESIGN, OFF, shape, False, BELIEF, guide)
    f, want_c, want_f2, h = cs.tilt_terms(shape, here, 1.0, G)
    assert (c, f2) == (want_c, want_f2)
    np.testing.assert_allclose(zeta, _zeta_by_hand(ctrl, f, want_c, MEAS[6] ** 2 - h, -2.0,
                                                   0.0), rtol=1e-13, atol=1e-14)
    # and the continuation differs from the series' own values there
    assert abs(h - 0.52) > 1e-3 and abs(f - math.atan(0.23)) > 1e-3


# --- measurement: the delay ring and the noise ------------------------------------------------

@pytest.mark.parametrize("delay", [0, 1, 3])
@pytest.mark.parametrize("noisy", [False, True])
def test_the_measurement_is_the_state_delay_steps_ago_plus_this_steps_noise(delay, noisy):
    """Step k measures s_{k−d} (the initial state x0 while k < d) plus row k of the noise
    table; the true states are distinct at every step and entry."""
    n = 9
    states = 1.0 + np.arange(n)[:, None] + 0.01 * np.arange(12)[None, :]
    x0 = -np.arange(12) - 0.5                  # distinct from every s_k
    noise = (np.random.default_rng(3).normal(size=(n, 12)) if noisy
             else np.zeros((0, 12)))
    sensor = Measurement(delay, not noisy and delay == 0)
    ring = np.full((delay + 1, 12), np.nan)
    measurement.start(ring, x0)
    out = np.empty(12)
    for k in range(n):
        measurement.measure(sensor, noise, ring, states[k], k, out)
        want = (states[k - delay] if k >= delay else x0) + (noise[k] if noisy else 0.0)
        np.testing.assert_array_equal(out, want, err_msg=f"step {k}")


def test_a_noise_table_of_one_row_is_used_at_the_only_step():
    """A run of one control step has a noise table of one row: it is added."""
    noise = np.random.default_rng(8).normal(size=(1, 12))
    for delay in (0, 2):
        ring = np.empty((delay + 1, 12))
        s = np.arange(12.0)
        measurement.start(ring, s)
        out = np.empty(12)
        measurement.measure(Measurement(delay, False), noise, ring, s, 0, out)
        np.testing.assert_array_equal(out, s + noise[0])


# --- observer: the disturbance observer's discrete error dynamics ------------------------------

TRIG = trig(0.12, -0.08, 0.4)


def test_the_observer_starts_at_the_measured_velocity_with_no_disturbance():
    v_hat, d_hat, ring = np.full(3, np.nan), np.full(3, np.nan), np.full((3, 2), np.nan)
    x0 = np.arange(12) * 0.1 + 0.05
    observer.start(x0, v_hat, d_hat, ring)
    np.testing.assert_array_equal(v_hat, x0[6:9])
    np.testing.assert_array_equal(d_hat, 0.0)
    np.testing.assert_array_equal(ring, 0.0)


def _true_acc(u, v0, mass, tr):
    """The observer's model of (28a)-(28c): a = g e_z − u e3/m, with the horizontal rows on
    the thrust without d̂_z, m(g − v0)/(cφcθ)."""
    cf, sf, ct, st, cp, sp = tr
    e = np.array([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct])
    u_h = mass * (G - v0) / (cf * ct)
    return np.array([-u_h * e[0] / mass, -u_h * e[1] / mass, G - u * e[2] / mass])


@pytest.mark.parametrize("omega_o", [0.5, 4.0])
def test_the_observers_error_follows_its_discrete_dynamics_to_the_disturbance(omega_o):
    """A constant d on (28a)-(28c), exact velocities under zero-order hold,
    v_{k+1} = v_k + dt(a_k + d): per axis the error e = (v − v̂, d − d̂) after correct and
    predict obeys e_{k+1} = M e_k, M = [[1 − dt l1 − dt² l2, dt], [−dt l2, 1]] with
    l1 = 2ω_o, l2 = ω_o² (ω_o = 0.5 rad/s, the slowest allowed, has l2 < 1); d̂ → d."""
    mass, dt, l1, l2 = 1.3, 0.01, 2 * omega_o, omega_o**2
    dob = DisturbanceObserver(l1, l2, 50.0)
    d = np.array([0.7, -0.4, 1.1])
    rng = np.random.default_rng(2)
    x0 = np.zeros(12)
    x0[6:9] = (0.3, -0.1, 0.2)
    v = x0[6:9].copy()
    v_hat, d_hat, ring = np.empty(3), np.empty(3), np.empty((1, 2))
    observer.start(x0, v_hat, d_hat, ring)
    M = np.array([[1 - dt * l1 - dt * dt * l2, dt], [-dt * l2, 1.0]])
    err = np.stack([v - v_hat, d - d_hat])           # (2, 3): one column per axis
    meas = x0.copy()
    for k in range(600):
        meas[6:9] = v
        observer.correct(dob, v_hat, d_hat, meas, dt)
        u, v0 = 12.0 + rng.normal(), rng.normal()
        observer.predict(dob, v_hat, d_hat, ring, u, v0, mass, TRIG, k, dt, G)
        v = v + dt * (_true_acc(u, v0, mass, TRIG) + d)
        err = M @ err
        np.testing.assert_allclose(np.stack([v - v_hat, d - d_hat]), err, rtol=0,
                                   atol=1e-11, err_msg=f"step {k}")
    if omega_o > 1.0:                  # 6 s: 24 time constants
        np.testing.assert_allclose(d_hat, d, atol=1e-6)


def test_the_observer_bounds_its_estimate_and_is_inert_when_off():
    """|d̂_j| ≤ limit at every step of a disturbance beyond it; with l2 = 0 neither correct
    nor predict touches v̂, d̂ or the ring."""
    mass, dt = 1.3, 0.01
    dob = DisturbanceObserver(8.0, 16.0, 2.0)
    d = np.array([9.0, -9.0, 3.0])
    x0 = np.zeros(12)
    v, v_hat, d_hat, ring = np.zeros(3), np.empty(3), np.empty(3), np.empty((1, 2))
    observer.start(x0, v_hat, d_hat, ring)
    meas = x0.copy()
    seen = []
    for k in range(400):
        meas[6:9] = v
        observer.correct(dob, v_hat, d_hat, meas, dt)
        seen.append(d_hat.copy())
        observer.predict(dob, v_hat, d_hat, ring, 12.0, 0.0, mass, TRIG, k, dt, G)
        v = v + dt * (_true_acc(12.0, 0.0, mass, TRIG) + d)
    seen = np.array(seen)
    assert np.abs(seen).max() <= 2.0
    np.testing.assert_array_equal(seen[-1], [2.0, -2.0, 2.0])
    v_hat[:], d_hat[:], ring[:] = (0.1, 0.2, 0.3), (0.4, 0.5, 0.6), 0.7
    meas[6:9] = (5.0, 5.0, 5.0)
    off = observer.NO_OBSERVER              # what build.disturbance_observer gives when off
    observer.correct(off, v_hat, d_hat, meas, dt)
    observer.predict(off, v_hat, d_hat, ring, 12.0, 0.3, mass, TRIG, 0, dt, G)
    np.testing.assert_array_equal(v_hat, (0.1, 0.2, 0.3))
    np.testing.assert_array_equal(d_hat, (0.4, 0.5, 0.6))
    np.testing.assert_array_equal(ring, 0.7)


@pytest.mark.parametrize("delay", [0, 2])
def test_the_prediction_uses_the_thrust_of_the_delayed_measurement(delay):
    """With the measurement d steps late, step k's prediction integrates the thrust
    commanded at step k − d (none, 0, before the run): Δv̂ = dt(d̂ + a(u_{k−d}, v0_{k−d}))."""
    mass, dt = 1.3, 0.01
    dob = DisturbanceObserver(8.0, 16.0, 50.0)
    v_hat, d_hat, ring = np.zeros(3), np.array([0.2, -0.3, 0.1]), np.empty((delay + 1, 2))
    observer.start(np.zeros(12), v_hat, d_hat, ring)
    d_hat[:] = (0.2, -0.3, 0.1)
    us, v0s = 11.0 + np.arange(8), 0.1 * np.arange(8) - 0.3
    for k in range(8):
        before = v_hat.copy()
        observer.predict(dob, v_hat, d_hat, ring, us[k], v0s[k], mass, TRIG, k, dt, G)
        if k >= delay:
            acc = _true_acc(us[k - delay], v0s[k - delay], mass, TRIG)
        else:
            acc = np.array([0.0, 0.0, G])
        np.testing.assert_allclose(v_hat - before, dt * (d_hat + acc), rtol=1e-13,
                                   atol=1e-15, err_msg=f"step {k}")


# --- deck_heave: the deck's belief, the crest timing, the floor, GO, the levelled force -------

def _deck_table(n=6, seed=4):
    return np.random.default_rng(seed).normal(size=(n, 8))


def test_the_deck_belief_and_feed_forward_are_the_tables_row_and_nothing_when_still():
    """A heaving deck's belief at step k is row k's (λ̂_z, λ̂̇_z, λ̂̈_z) and v1 gets z̈* =
    −λ̂̈_z; a still deck believes zeros and leaves v alone."""
    table = _deck_table()
    heaving = deck_heave.DeckHeave(True, False, False)
    for k in range(table.shape[0]):
        assert deck_heave.belief(heaving, table, k) == tuple(table[k, :3])
        assert deck_heave.belief(STILL_DECK, table, k) == (0.0, 0.0, 0.0)
    v = np.array([0.5, 0.1, 0.2, 0.3])
    deck_heave.feed_forward(_guide(heaving=True, heave_acc=0.8), v)
    np.testing.assert_array_equal(v, [0.5 - 0.8, 0.1, 0.2, 0.3])
    deck_heave.feed_forward(_guide(heaving=False, heave_acc=0.8), v)
    np.testing.assert_array_equal(v, [0.5 - 0.8, 0.1, 0.2, 0.3])


def test_the_pause_makes_the_descent_arrive_at_the_next_crest():
    """Crests at t + to_crest + nT: a descent due at t_arrive, paused by the wait, arrives at
    the first crest at or after t_arrive (0 ≤ wait < T)."""
    table = np.zeros((3, 8))
    table[2, deck_heave.TO_CREST] = 1.3
    t, period = 10.3, 2.5                 # (2t is no whole number of periods)
    for t_arrive in (10.4, 11.3, 11.9, 14.0, 17.75, 23.0):
        wait = deck_heave.wait_for_crest(table, 2, t, t_arrive, period)
        assert 0.0 <= wait < period
        n = (t_arrive + wait - t - 1.3) / period
        assert n == pytest.approx(round(n), abs=1e-12) and round(n) >= 0


def test_the_floor_is_the_decks_surface_under_the_vehicle():
    """Tilted: the plane centre + slope·(x, y) offset at row k; heaving: the landing
    altitude plus the true heave; still: the landing altitude."""
    table = _deck_table()
    surface = np.random.default_rng(5).normal(size=(6, 5))
    k, x, y = 3, 0.7, -0.4
    cx, cy, ca, sx, sy = surface[k]
    tilted = deck_heave.DeckHeave(True, False, False, True)
    assert deck_heave.floor(tilted, table, surface, k, 0.05, x, y) == pytest.approx(
        ca + sx * (x - cx) + sy * (y - cy), abs=1e-15)
    heaving = deck_heave.DeckHeave(True, False, False)
    assert deck_heave.floor(heaving, table, surface, k, 0.05, x, y) == 0.05 + table[
        k, deck_heave.TRUTH]
    still = deck_heave.DeckHeave(False, False, False)      # (not tilted by default)
    assert deck_heave.floor(still, table, surface, k, 0.05, x, y) == 0.05


def test_go_is_taken_only_at_the_hold_clearance_with_the_flag_set():
    table = np.zeros((4, 8))
    table[1, deck_heave.GO] = 1.0
    table[2, deck_heave.GO] = 0.5
    assert deck_heave.go_time(table, 1, 7.5, 1.2, 1.2) == 7.5
    assert deck_heave.go_time(table, 1, 7.5, 1.3, 1.2) == math.inf     # not yet holding
    assert deck_heave.go_time(table, 2, 7.5, 1.2, 1.2) == math.inf     # 0.5 is not set
    assert deck_heave.go_time(table, 0, 7.5, 1.2, 1.2) == math.inf


def test_the_levelling_factor_is_g_over_g_plus_the_heaves_acceleration_and_its_rates():
    """r(t) = g/(g + a(t)), a(t) = a + j t + ȷ̇ t²/2 from row k: r, ṙ, r̈ against finite
    differences of r(t); ``ratio`` is g/(g + the believed acceleration handed in); off,
    (1, 0, 0)."""
    table = np.zeros((3, 8))
    a, j, sn = 0.9, -1.7, 3.1
    table[1, deck_heave.ACCELERATION], table[1, deck_heave.JERK] = a, j
    table[1, deck_heave.SNAP] = sn

    def r(t):
        return G / (G + a + j * t + 0.5 * sn * t * t)
    e = 1e-4
    levelled = deck_heave.DeckHeave(True, False, False, level_force=True)
    force = deck_heave.heave_force(levelled, table, 1, G, 0.6)
    assert force.levelled
    np.testing.assert_allclose((force.r, force.r_dot, force.r_ddot),
                               (r(0), (r(e) - r(-e)) / (2 * e),
                                (r(e) - 2 * r(0) + r(-e)) / e**2), rtol=1e-6)
    assert force.ratio == pytest.approx(G / (G + 0.6), rel=1e-15)
    off = deck_heave.heave_force(deck_heave.DeckHeave(True, False, False), table, 1, G, 0.6)
    assert (off.levelled, off.r, off.r_dot, off.r_ddot) == (False, 1.0, 0.0, 0.0)
    assert off.ratio == pytest.approx(G / (G + 0.6), rel=1e-15)


# --- lateral_axis: e_y, ė_y and the steering angle's feed-forward -------------------------------

def _lateral(case1, **kw):
    lat = build.lateral_axis(case1)._replace(enabled=True, amplitude=0.3, phase=0.4)
    return lat._replace(**kw)


def _lateral_zeta(lat, rows, belief, k, omega, ts, observed=False, d_y=0.0, force=NO_FORCE):
    zeta = np.arange(11, dtype=float) * 0.1 - 0.3
    before = zeta.copy()
    acc = lateral_axis.feed_forward(lat, rows, belief, k, omega, ts, MEAS, observed, d_y,
                                    zeta, force)
    return zeta, before, acc


def _check_lateral(lat, zeta, before, acc, y, ydd, t0, observed_angle=0.0, e=1e-4):
    """ζ's lateral entries and the acceleration against λ_y(t) and the angle
    atan(λ̈_y(t)/a), the rates by finite differences at t0."""
    def angle(t):
        return math.atan(ydd(t) / lat.lever)
    j = lat.index
    want = before.copy()
    want[j + 1] -= angle(t0) - observed_angle
    want[j + 5] -= (angle(t0 + e) - angle(t0 - e)) / (2 * e)
    want[9] = MEAS[1] - y(t0)
    want[10] = MEAS[7] - (y(t0 + e) - y(t0 - e)) / (2 * e)
    np.testing.assert_allclose(zeta, want, rtol=0, atol=2e-5)
    assert acc == pytest.approx((angle(t0 + e) - 2 * angle(t0) + angle(t0 - e)) / e**2,
                                rel=2e-3, abs=1e-5)


def test_the_lateral_entries_are_the_readable_references(case1):
    """The sine's entries against :class:`orbitland_viz.lateral.LateralReference.extend`
    (ζ of 9 extended to 11, the acceleration to add to v_j), for both families' levers."""
    from orbitland_viz.lateral import LateralReference

    T, ts = 5.0, 1.7
    for index, lever in ((2, -G), (1, G)):
        lat = _lateral(case1, index=index, lever=lever)
        ref = LateralReference(0.3, T, 0.4, index, lever)
        zeta9 = np.arange(9, dtype=float) * 0.1 - 0.3
        want, want_acc = ref.extend(ts, zeta9, MEAS[1], MEAS[7])
        zeta = np.r_[zeta9, np.nan, np.nan]
        acc = lateral_axis.feed_forward(lat, np.zeros((0, 3)), np.zeros((0, 2)), 0,
                                        2 * math.pi / T, ts, MEAS, False, 0.0, zeta, NO_FORCE)
        np.testing.assert_allclose(zeta, want, rtol=1e-14, atol=1e-15)
        assert acc == pytest.approx(want_acc, rel=1e-13)


def test_the_lateral_axis_off_touches_nothing(case1):
    lat = _lateral(case1, enabled=False)
    zeta, before, acc = _lateral_zeta(lat, np.zeros((0, 3)), np.zeros((0, 2)), 0, 1.2, 0.7,
                                      True, 0.5)
    assert acc == 0.0
    np.testing.assert_array_equal(zeta, before)


@pytest.mark.parametrize("estimated", [False, True])
def test_the_lateral_harmonics_and_their_estimate_by_finite_differences(case1, estimated):
    """λ_y = A sin(ωt + ϑ) + Σ A_k sin(kωt + ϑ_k), from the record's rows or, estimated,
    from row k of the lateral belief's table (other numbers than the record's)."""
    w, ts, k = 2 * math.pi / 4.0, 0.9, 2
    rows = np.array([[2.0, 0.05, 0.3], [3.0, 0.02, -1.1]])
    belief = np.zeros((4, 6))
    belief[k] = (0.27, 0.5, 0.04, 0.2, 0.03, -0.9)
    lat = _lateral(case1, harmonic=True, estimated=estimated)
    amp, ph, terms = ((0.27, 0.5, [(2.0, 0.04, 0.2), (3.0, 0.03, -0.9)]) if estimated
                      else (0.3, 0.4, [tuple(r) for r in rows]))

    def y(t, m=0):      # the m-th derivative
        return sum(a * (n * w) ** m * math.sin(n * w * t + p + m * math.pi / 2)
                   for n, a, p in [(1.0, amp, ph), *terms])
    zeta, before, acc = _lateral_zeta(lat, rows, belief, k, w, ts)
    _check_lateral(lat, zeta, before, acc, y, lambda t: y(t, 2), ts)
    # the derivatives the series hands on, to the fourth: against the closed form
    got = lateral_axis.harmonic_motion(lat, rows, w, ts, belief, k)
    d = [sum(a * (n * w) ** m * math.sin(n * w * ts + p + m * math.pi / 2)
             for n, a, p in [(1.0, amp, ph), *terms]) for m in range(5)]
    np.testing.assert_allclose(got, (d[0], d[1], d[2] / lat.lever, d[3] / lat.lever,
                                     d[4] / lat.lever), rtol=1e-13, atol=1e-15)


def test_the_estimated_lateral_sine_reads_the_belief_row(case1):
    w, ts, k = 2 * math.pi / 4.0, 2.3, 1
    belief = np.zeros((3, 2))
    belief[k] = (0.21, -0.6)
    lat = _lateral(case1, estimated=True)
    zeta, before, acc = _lateral_zeta(lat, np.zeros((0, 3)), belief, k, w, ts)
    _check_lateral(lat, zeta, before, acc, lambda t: 0.21 * math.sin(w * t - 0.6),
                   lambda t: -w * w * 0.21 * math.sin(w * t - 0.6), ts)


def test_the_lateral_angle_cancels_d_hat_y_and_follows_the_levelled_heave(case1):
    """The observer's angle d̂_y·ratio/a on the steering entry; on a levelled heave the
    angle's tan is r_h(t)·λ̈_y/a, its rate and acceleration by the product rule."""
    w, ts = 2 * math.pi / 4.0, 1.1
    lat = _lateral(case1)

    def y(t):
        return 0.3 * math.sin(w * t + 0.4)

    def ydd(t):
        return -w * w * y(t)
    force = NO_FORCE._replace(ratio=0.9)
    zeta, before, acc = _lateral_zeta(lat, np.zeros((0, 3)), np.zeros((0, 2)), 0, w, ts,
                                      True, 0.45, force)
    _check_lateral(lat, zeta, before, acc, y, ydd, ts, observed_angle=0.45 / lat.lever * 0.9)
    zeta, before, acc = _lateral_zeta(lat, np.zeros((0, 3)), np.zeros((0, 2)), 0, w, ts,
                                      False, 0.45, force)
    _check_lateral(lat, zeta, before, acc, y, ydd, ts)
    # levelled: tan(angle) = r_h(t) λ̈_y/a with r_h(t) = r + ṙ t + r̈ t²/2 around ts
    lev = HeaveForce(True, *R_POLY, 1.0)
    zeta, before, acc = _lateral_zeta(lat, np.zeros((0, 3)), np.zeros((0, 2)), 0, w, ts,
                                      force=lev)
    r, rd, rdd = R_POLY

    def tan_angle(t):
        d = t - ts
        return (r + rd * d + 0.5 * rdd * d * d) * (-w * w * y(t)) / lat.lever
    e = 1e-4
    j = lat.index
    want = before.copy()
    want[j + 1] -= math.atan(tan_angle(ts))
    want[j + 5] -= (math.atan(tan_angle(ts + e)) - math.atan(tan_angle(ts - e))) / (2 * e)
    want[9], want[10] = MEAS[1] - y(ts), MEAS[7] - 0.3 * w * math.cos(w * ts + 0.4)
    np.testing.assert_allclose(zeta, want, rtol=0, atol=1e-8)
    assert acc == pytest.approx((math.atan(tan_angle(ts + e)) - 2 * math.atan(tan_angle(ts))
                                 + math.atan(tan_angle(ts - e))) / e**2, rel=1e-5)


# --- plate_belief: the estimated plate, step by step --------------------------------------------

def _estimator(harmonic_rows=None, periods=(3.0, 3.8), amplitudes=(0.2, 0.35)):
    """A PlateEstimator with a first guess 10 % off, the family's range given."""
    from orbitland_viz import plate_estimator as pe

    prm = pe.EstimatorParams.from_noise(0.001, 4.0)
    m = 0 if harmonic_rows is None else harmonic_rows.shape[0]
    return plate_belief.PlateEstimator(True, 0.25, prm.r, prm.q_ab, prm.q_w, 0.33,
                                       2 * math.pi / 4.4, 0.5, m, 0.8, periods[0],
                                       periods[-1], amplitudes[0], amplitudes[-1],
                                       0.05 if m else 0.0)


@pytest.mark.parametrize("harmonic", [False, True])
@pytest.mark.parametrize("clamped", ["inside", "above", "below"])
def test_the_estimated_belief_is_the_filter_on_the_samples_due_clamped_to_the_family(
        harmonic, clamped):
    """Samples every 0.25 s, steps every 0.125 s (both exact in binary: a sample's time
    equals a step's): at each step the filter of plate_estimator has taken exactly the
    samples j·h ≤ t, the first with h = 0; the belief is its (Â, ω̂) clamped to the
    family's range [T_min, T_max] × [A_min, A_max] (the true T = 4 s, A = 0.4 m lie inside
    it, above or below it), ν = ω²/g, the phase φ̂ + ω(t − t_j) carried from the last sample,
    α = Â/A_design, β = (T_design/T̂)², the orbit's angle φ − phase_min; estimate_out gets
    (Â, T̂, φ wrapped to [−π, π)); with harmonics the offsets are the filter's shape
    offsets, low-passed by the estimator's shape gain (plate_estimator.shape_offsets)."""
    from orbitland_viz import plate_estimator as pe

    rows = np.array([[2.0, 0.03, 0.4, 0.08, 0.03]]) if harmonic else np.zeros((0, 5))
    fam = {"inside": ((3.0, 4.5), (0.2, 0.6)), "above": ((3.0, 3.8), (0.2, 0.35)),
           "below": ((4.3, 5.0), (0.5, 0.7))}[clamped]
    plate = _estimator(rows if harmonic else None, *fam)
    design = plate_belief.DesignPlate(4.2, 0.3, 0.2, 0.45, 0.0, 0.0)
    A, T, ph, hs, dt = 0.4, 4.0, 0.7, 0.25, 0.125
    tt = np.arange(41) * hs              # the last at 10 s; the steps go on to 12 s
    samples = A * np.sin(2 * math.pi / T * tt + ph)
    if harmonic:
        samples += 0.03 * np.sin(4 * math.pi / T * tt + 0.4)
    n_est = pe.harmonic_size(1) if harmonic else pe.STATE_SIZE
    est, ref = np.zeros(n_est), np.zeros(n_est)     # (the scratch part is not set)
    sampling = plate_belief.start(plate, est, rows)
    if harmonic:
        pe.init_harmonic(ref, 0.33, 2 * math.pi / 4.4, 0.5, rows)
    else:
        pe.init(ref, 0.33, 2 * math.pi / 4.4, 0.5)
    np.testing.assert_array_equal(est, ref)
    assert sampling == (0, 0.0)
    out = np.full((97, 3), np.nan)
    offsets, ref_offsets = np.zeros(cs.MAX_TERMS), np.zeros(2)
    taken = 0
    for k in range(97):
        t = k * dt
        belief, sampling = plate_belief.believe(design, plate, est, sampling, samples, rows,
                                                out, offsets, 1.0, t, dt, k, G)
        while taken < len(samples) and taken * hs <= t:
            h = hs if taken else 0.0
            if harmonic:
                pe.step_harmonic(ref, rows, samples[taken], h, plate.r, plate.q_ab,
                                 plate.q_w)
            else:
                pe.step(ref, samples[taken], h, plate.r, plate.q_ab, plate.q_w)
            taken += 1
        a, w, p = pe.outputs(ref)
        if harmonic:
            pe.shape_offsets(ref, rows, 0.05, ref_offsets)
            np.testing.assert_array_equal(offsets[:2], ref_offsets)
        np.testing.assert_array_equal(offsets[2 if harmonic else 0:], 0.0)
        w = min(max(w, 2 * math.pi / fam[0][1]), 2 * math.pi / fam[0][0])
        a = min(max(a, fam[1][0]), fam[1][1])
        t_last = (taken - 1) * hs
        phase = p + w * (t - t_last)
        assert sampling == (taken, t_last)
        assert belief == pytest.approx(
            (w, 2 * math.pi / w, w * w / G, a, phase, True, a / 0.45,
             (4.2 * w / (2 * math.pi)) ** 2, phase - 0.8), rel=1e-12, abs=1e-12)
        wrapped = (phase + math.pi) % (2 * math.pi) - math.pi
        np.testing.assert_allclose(out[k], (a, 2 * math.pi / w, wrapped), rtol=1e-12)
        assert -math.pi <= out[k, 2] < math.pi
    if harmonic:    # the filter has moved the shape off its guess
        assert np.all(np.abs(offsets[:2]) > 1e-4)
    if clamped == "above":
        assert (belief.period, belief.amplitude) == (pytest.approx(3.8), 0.35)
    elif clamped == "below":
        assert (belief.period, belief.amplitude) == (pytest.approx(4.3), 0.5)
    else:
        assert belief.period == pytest.approx(T, rel=0.02)


def test_the_flown_shape_is_the_design_scaled_to_the_estimate_only_with_harmonics():
    """Scaled to (α, β) on the estimated plate with harmonics; with the shape's
    sensitivities (terms > 0) also offset by the estimated shape (constraint_shape.flown),
    the plate's angle then counted from the flown minimum: arg − (t_min' − t_min)/tau_rate."""
    est = plate_belief.Belief(1.0, 6.0, 0.1, 0.4, 0.0, True, 0.8, 1.3, 0.25)
    no = np.zeros(cs.MAX_TERMS)
    flown, b = plate_belief.flown_shape(GENERAL, np.zeros((7, 1)), est, no)
    assert flown == GENERAL._replace(alpha=0.8, beta=1.3) and b == est
    assert plate_belief.flown_shape(SINE, np.zeros((7, 1)), est, no) == (SINE, est)
    off = est._replace(estimated=False)
    assert plate_belief.flown_shape(GENERAL, np.zeros((7, 1)), off, no) == (GENERAL, off)
    # one coordinate, one x panel and one angle panel: rows 7, 8 the tables, 9 … 11 its block
    shaped = GENERAL._replace(terms=1, sens_row0=9, tau_rate=0.5, x_panels=1,
                              angle_panels=1)
    series = np.zeros((12, 4))
    series[11] = [0.1, -0.2, 0.3, 0.05]         # ∂centre, ∂radius, ∂t_min, ∂blend
    offsets = no.copy()
    offsets[0] = 0.5
    flown, b = plate_belief.flown_shape(shaped, series, est, offsets)
    assert flown == shaped._replace(
        alpha=0.8, beta=1.3, centre=shaped.centre + 0.05, radius=shaped.radius - 0.1,
        t_min=shaped.t_min + 0.15, blend=shaped.blend + 0.025, offsets=tuple(offsets))
    assert b._replace(orbit_arg=0.0) == est._replace(orbit_arg=0.0)
    assert b.orbit_arg == pytest.approx(0.25 - 0.15 / 0.5, abs=1e-15)


def test_without_estimation_the_belief_is_the_designs_and_start_touches_nothing():
    """Estimation off: the design's ω0, T, ν, A and phase ω0 t + ϑ, flagged not estimated
    (the supervisor then takes a general motion's plate phase from t), the sampling
    handed back as it came; start() leaves the filter's array alone, whatever the
    record's harmonic count."""
    design = plate_belief.DesignPlate(5.0, 0.3, 0.16, 0.5, 0.1, 0.2)
    off = build.estimator(build.PAPER_PLATE)
    for harmonics in (0, 1):
        plate = off._replace(harmonics=harmonics)
        est = np.full(80, np.nan)
        assert plate_belief.start(plate, est, np.ones((1, 5))) == (0, 0.0)
        assert np.isnan(est).all()
    w = 2 * math.pi / 5.0
    sampling = plate_belief.Sampling(3, 1.25)
    b, back = plate_belief.believe(design, off, np.empty(12), sampling, np.zeros(0),
                                   np.zeros((0, 5)), np.zeros((0, 3)), NO_OFFSETS, w, 7.5,
                                   0.001, 7500, G)
    assert back == sampling
    assert b[:6] == (w, 5.0, 0.16, 0.5, pytest.approx(w * 7.5 + 0.3, rel=1e-15), False)


def test_no_sample_is_taken_before_its_time_even_by_a_microsecond():
    """Causal (docs/estimation.md): with samples every 1.0005 ms and steps every 1 ms, each
    sample lies 0.5 µs, 1 µs, … after a step; none is taken at a step before its time."""
    plate = _estimator()._replace(sample_period=1.0005e-3)
    design = plate_belief.DesignPlate(4.2, 0.3, 0.2, 0.45, 0.0, 0.0)
    samples = 0.4 * np.sin(np.arange(12) * 1.0005e-3)
    est = np.empty(12)
    sampling = plate_belief.start(plate, est, np.zeros((0, 5)))
    out = np.empty((12, 3))
    for k in range(12):
        t = k * 1e-3
        _, sampling = plate_belief.believe(design, plate, est, sampling, samples,
                                           np.zeros((0, 5)), out, NO_OFFSETS, 1.0, t, 1e-3, k, G)
        # samples 0 … k − 1 are due (k·1.0005 ms lies after t = k ms), sample 0 at t = 0
        assert sampling.last_time <= t and sampling.next == max(k, 1)
