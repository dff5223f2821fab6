"""Each stage of the compiled loop on its own (docs/architecture.md), against closed forms
or an independent computation: the plant against exact solutions, the plate belief on a
known sine, the supervisor's lock hysteresis on a scripted phase error, the transverse
state against the casadi reference controller. And the loop's shape rules: no function in
the package takes more than 16 parameters, and no compiled function is longer than 120
lines."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from closed_forms import exact_drag_step

import orbitland_viz as ov
from orbitland_viz import plate_estimator
from orbitland_viz.constraints import functions
from orbitland_viz.control import AltitudePlan, ReferenceController
from orbitland_viz.loop import build, deck_heave, plant, plate_belief, supervisor
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.loop.attitude import trig
from orbitland_viz.loop.transverse_state import transverse_state
from orbitland_viz.scenario import G, Uncertainty

#: a still deck: its record and its empty belief table (deck_heave)
STILL = build.deck_heave(ov.Scenario())

PACKAGE = Path(ov.__file__).resolve().parent

#: the shape offsets' buffer (Workspace.shape_offsets) where no shape is estimated
NO_OFFSETS = np.zeros(cs.MAX_TERMS)


@pytest.fixture(scope="module")
def case1():
    return ov.presets.get("paper-case1")


@pytest.fixture(scope="module")
def design1(case1):
    return ov.design(case1)


# --- the plant -----------------------------------------------------------------------------

def _step(body, s, u, torques, h, wind=None):
    wind = np.zeros((0, 3)) if wind is None else wind
    rk = (np.empty((4, 12)), np.empty(12))
    s = s.copy()
    plant.step(body, wind, s, u, *torques, s.copy(), trig(s[3], s[4], s[5]), 0, h, G, rk)
    return s


def test_the_attitude_is_a_double_integrator_integrated_exactly(case1):
    """(28d)-(28f) under a held τ̄: η(h) = η0 + η̇0 h + τ̄h²/2, η̇(h) = η̇0 + τ̄h."""
    body, _ = build.plant(case1)
    s0 = np.array([0.1, -0.2, -1.0, 0.05, -0.03, 1.5, 0.3, 0.1, -0.2, 0.4, -0.7, 0.2])
    tau = (1.3, -2.1, 0.7)
    h = 0.02
    s = _step(body, s0, 12.0, tau, h)
    for i in range(3):
        assert s[3 + i] == pytest.approx(s0[3 + i] + s0[9 + i] * h + 0.5 * tau[i] * h * h,
                                         abs=1e-15)
        assert s[9 + i] == pytest.approx(s0[9 + i] + tau[i] * h, abs=1e-15)


def test_the_translation_under_a_fixed_tilt_is_the_exact_parabola(case1):
    """A held attitude (η̇ = 0, τ̄ = 0) makes the acceleration constant,
    a = g e_z − u e3/m, so p(h) = p0 + v0 h + a h²/2 exactly (Simpson is exact on it)."""
    body, _ = build.plant(case1)
    s0 = np.zeros(12)
    s0[3], s0[4], s0[5] = 0.2, -0.1, math.pi / 2
    s0[6:9] = (0.5, -0.3, 0.1)
    u, m, h = 11.0, case1.vehicle.mass, 0.05
    cf, sf, ct, st, cp, sp = trig(s0[3], s0[4], s0[5])
    e3 = np.array([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct])
    a = np.array([0.0, 0.0, G]) - u * e3 / m
    s = _step(body, s0, u, (0.0, 0.0, 0.0), h)
    np.testing.assert_allclose(s[0:3], s0[0:3] + s0[6:9] * h + 0.5 * a * h * h, atol=1e-14)
    np.testing.assert_allclose(s[6:9], s0[6:9] + a * h, atol=1e-14)


def test_simpson_on_the_exact_attitude_is_fourth_order(case1):
    """Turning while thrusting: the translation's one-step error against an accurate
    integration of p̈ = g e_z − u e3(η(t))/m, η(t) the exact quadratic, falls like h⁵."""
    from scipy.integrate import solve_ivp

    body, _ = build.plant(case1)
    s0 = np.zeros(12)
    s0[3:6] = (0.1, -0.05, math.pi / 2)
    s0[6:12] = (0.3, -0.2, 0.1, 0.8, -0.6, 0.4)
    tau = (3.0, -2.0, 1.0)
    u, m = 12.0, body.mass

    def rhs(t, y):
        eta = s0[3:6] + s0[9:12] * t + 0.5 * np.array(tau) * t * t
        cf, sf, ct, st, cp, sp = trig(*eta)
        e3 = np.array([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct])
        return np.r_[y[3:6], np.array([0.0, 0.0, G]) - u * e3 / m]

    errs = []
    for h in (0.2, 0.1):
        exact = solve_ivp(rhs, (0, h), np.r_[s0[0:3], s0[6:9]], rtol=1e-13, atol=1e-15).y[:, -1]
        s = _step(body, s0, u, tau, h)
        errs.append(np.max(np.abs(np.r_[s[0:3], s[6:9]] - exact)))
    assert errs[0] / errs[1] > 24, errs          # 2⁵ = 32 for a fifth-order local error


def test_the_drag_step_follows_the_exact_solution_of_the_drag_ode(case1):
    """With wind, v̇ = a − k(v − w) under a held attitude: v(h) = c + (v0 − c)e^{−kh},
    c = w + a/k, and p(h) = p0 + ch + (v0 − c)(1 − e^{−kh})/k; RK4's error is O(h⁵)."""
    s_w = case1.replace(uncertainty=Uncertainty(wind_mean=(2.0, -1.0, 0.5)))
    body, _ = build.plant(s_w)
    assert body.windy and body.drag_rate > 0
    k = body.drag_rate
    w = np.array([2.0, -1.0, 0.5])
    wind = np.tile(w, (3, 1))
    s0 = np.zeros(12)
    s0[3] = 0.1
    s0[6:9] = (0.4, 0.2, -0.3)
    u, h = 12.0, 0.01
    p_exact, v_exact = exact_drag_step(s0, u, body.mass, k, w, h)
    s = _step(body, s0, u, (0.0, 0.0, 0.0), h, wind)
    np.testing.assert_allclose(s[6:9], v_exact, atol=1e-12)
    np.testing.assert_allclose(s[0:3], p_exact, atol=1e-12)
    # RK4's local error falls like h⁵ (k h up to 1: the order shows above the rounding)
    errs = []
    for h in (1.0 / k, 0.5 / k):
        _, c_v = exact_drag_step(s0, u, body.mass, k, w, h)
        s = _step(body, s0, u, (0.0, 0.0, 0.0), h, wind)
        errs.append(np.max(np.abs(s[6:9] - c_v)))
    assert errs[0] / errs[1] > 24, errs


# --- the plate belief ----------------------------------------------------------------------

def test_the_belief_converges_to_a_known_sine_and_never_reads_ahead():
    """Noise-free samples of A sin(ωt + ϑ) at 50 Hz, a first guess 10 % off in T and A:
    after 30 s the belief is the sine (A, T and the phase ωt + ϑ now), and the estimate at
    a step uses no sample taken after it."""
    A, T, ph = 0.4, 4.0, 0.7
    w = 2 * math.pi / T
    hs, dt = 0.02, 0.01
    n = 3001
    samples = A * np.sin(w * np.arange(int(n * dt / hs) + 1) * hs + ph)
    prm = plate_estimator.EstimatorParams.from_noise(0.001, T)
    model = plate_belief.PlateModel(
        True, samples, hs, prm.r, prm.q_ab, prm.q_w, 1.1 * A, w / 1.1, ph, np.array([2.0, 6.0]),
        np.array([0.1, 1.0]), np.zeros((2, 2, 1, 1)), np.full((n, 3), np.nan))
    est_rec = build.estimator(model)
    design = plate_belief.DesignPlate(T, ph, w * w / G, A, 0.0, 0.0)
    est = np.empty(plate_estimator.STATE_SIZE)
    sampling = plate_belief.start(est_rec, est, model.rows)
    for k in range(n):
        t = k * dt
        belief, sampling = plate_belief.believe(design, est_rec, est, sampling, samples,
                                                model.rows, model.estimate_out, NO_OFFSETS, w, t,
                                                dt, k, G)
        assert sampling.last_time <= t + 1e-12          # causal
    assert belief.amplitude == pytest.approx(A, rel=2e-3)
    assert belief.period == pytest.approx(T, rel=2e-3)
    wrapped = (belief.phase - (w * t + ph) + math.pi) % (2 * math.pi) - math.pi
    assert abs(wrapped) < 5e-3
    assert model.estimate_out[n - 1, 0] == belief.amplitude


def test_without_estimation_the_belief_is_the_designed_plate():
    design = plate_belief.DesignPlate(5.0, 0.3, 0.16, 0.5, 0.1, 0.2)
    plate = build.estimator(build.PAPER_PLATE)
    w = 2 * math.pi / 5.0
    b, _ = plate_belief.believe(design, plate, np.empty(12), plate_belief.Sampling(0, 0.0),
                                np.zeros(0), np.zeros((0, 5)), np.zeros((0, 3)), NO_OFFSETS, w, 2.5,
                                0.001, 2500, G)
    assert (b.omega, b.period, b.nu, b.amplitude) == (w, 5.0, 0.16, 0.5)
    assert b.phase == w * 2.5 + 0.3


# --- the supervisor --------------------------------------------------------------------------

def _lock(dwell_steps=5, tolerance=0.1):
    """A phase lock without filters (lock_keep = 0: the filtered δ is δ) and no ε."""
    return supervisor.PhaseLock(True, 1e-9, 1e-6, 0.0, tolerance, dwell_steps, 1.0, 0.0, 0.0,
                                0.0, 0.0, 0.0, 1.0, 2.0)


def test_the_lock_needs_the_dwell_and_lets_go_only_past_the_unlock_factor(case1):
    """A scripted phase error: inside the tolerance the lock comes after exactly dwell_steps
    steps; between 1 and 2 tolerances (the unlock factor) it holds; past 2 it lets go, and
    comes back only after a whole dwell inside the tolerance again."""
    lock = _lock()
    plan = build.plan(case1.task)
    shape, _ = build.shape(None)
    belief = plate_belief.Belief(1.0, 2 * math.pi, 0.1, 0.5, 0.0)
    st, seg = supervisor.start(plan)
    script = [0.05] * 7 + [0.15] * 3 + [0.25] * 2 + [0.05] * 6
    locked = []
    for k, delta in enumerate(script):
        # x = A, ẋ = 0: I' = gν'(x² − A²) = 0, inside its tolerance
        st, _, _ = supervisor.lock_step(lock, plan, shape, cs.NO_SHAPE_AT, *STILL, st, seg,
                                        belief, delta, 0.5, 0.0, 0.01 * k, k, G)
        locked.append(st.locked)
    assert locked[:4] == [False] * 4 and locked[4] is True           # the 5th step inside
    assert all(locked[4:10])                                         # 1.5 tol: held
    assert locked[10] is False and locked[11] is False               # 2.5 tol: let go
    assert locked[12:16] == [False] * 4 and locked[16] is True       # a new dwell


def test_the_plan_holds_until_locked_then_descends_at_the_ramps_rate(case1):
    """Phase-locked: z* goes toward the hold altitude at the ramp's rate and waits there;
    locked, on toward the plate at the same rate."""
    lock = _lock()._replace(hold_altitude=1.5)
    plan = build.plan(case1.task)
    shape, _ = build.shape(None)
    st, seg = supervisor.start(plan)
    # called every step, as the loop does: the segment toward the hold starts at ramp_start
    seg, alt, _ = supervisor.plan_step(lock, plan, shape, STILL[0], st, seg, plan.ramp_start)
    assert alt == plan.start
    t_hold = plan.ramp_start + (plan.start - 1.5) / plan.rate
    seg, alt, rate = supervisor.plan_step(lock, plan, shape, STILL[0], st, seg,
                                          plan.ramp_start + 1.0)
    assert alt == pytest.approx(plan.start - plan.rate) and rate == -plan.rate
    seg, alt, rate = supervisor.plan_step(lock, plan, shape, STILL[0], st, seg, t_hold + 5.0)
    assert alt == 1.5 and rate == 0.0
    st = st._replace(locked=True)
    seg, alt, _ = supervisor.plan_step(lock, plan, shape, STILL[0], st, seg, t_hold + 5.0)
    assert alt == 1.5
    seg, alt, rate = supervisor.plan_step(lock, plan, shape, STILL[0], st, seg, t_hold + 6.0)
    assert alt == pytest.approx(1.5 - plan.rate * 1.0) and rate == -plan.rate


# --- the controller's ζ ----------------------------------------------------------------------

def test_the_transverse_state_is_the_reference_controllers(case1, design1):
    """ζ (9)-(11a) with (38) from the stage and from the casadi controller (automatic
    differentiation of the general construction) at scattered measured states and times."""
    ref = ReferenceController(functions(case1.control.family), case1.vehicle.mass,
                              case1.platform.nu, np.array(case1.gains.gamma),
                              design1.riccati, design1.orbit, AltitudePlan.from_task(case1.task),
                              altitude_feedforward=case1.control.altitude_feedforward)
    rec = build.records(case1, design1)
    rng = np.random.default_rng(4)
    zeta = np.empty(9)
    w = 2 * math.pi / rec.design.period
    for t in (0.0, 3.3, 21.7, 40.2, 55.0):
        meas = np.array(case1.initial_state.as_tuple()) + rng.normal(0, 0.05, 12)
        belief, _ = plate_belief.believe(rec.design, rec.estimator, np.empty(12),
                                         plate_belief.Sampling(0, 0.0), rec.samples,
                                         rec.plate_rows, rec.estimate_out, NO_OFFSETS, w, t,
                                         0.001, 0, G)
        st, seg = supervisor.start(rec.plan)
        _, _, guide = supervisor.supervise(rec.lock, rec.plan, rec.shape, rec.series, rec.deck,
                                           rec.deck_table, st, seg,
                                           belief, meas[0], meas[6], t, 0, G)
        transverse_state(rec.controller, rec.design, rec.lock, rec.shape, rec.series, False,
                         belief, guide, meas, np.zeros(3), G, zeta, rec.deck,
                         deck_heave.HeaveForce(False, 1.0, 0.0, 0.0, 1.0))
        np.testing.assert_allclose(zeta, ref.zeta(t, meas)[0], rtol=1e-9, atol=1e-12)


# --- the rules of the loop's shape -------------------------------------------------------------

def _functions():
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                yield path.relative_to(PACKAGE), node


def test_no_function_takes_more_than_16_parameters():
    wide = []
    for path, fn in _functions():
        a = fn.args
        n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + bool(a.vararg) + bool(a.kwarg)
        if a.args and a.args[0].arg in ("self", "cls"):
            n -= 1
        if n > 16:
            wide.append(f"{path}:{fn.lineno} {fn.name} ({n})")
    assert not wide, wide


def test_no_compiled_function_is_longer_than_120_lines():
    def compiled(fn):
        return any("njit" in ast.unparse(d) or ast.unparse(d) in ("stage", "helper")
                   for d in fn.decorator_list)
    long = [f"{p}:{fn.lineno} {fn.name} ({fn.end_lineno - fn.lineno + 1})"
            for p, fn in _functions() if compiled(fn) and fn.end_lineno - fn.lineno + 1 > 120]
    n_compiled = sum(1 for _, fn in _functions() if compiled(fn))
    assert n_compiled > 30 and not long, long


# --- the compile cache of inlined stages --------------------------------------------------------

def test_the_drivers_cache_depends_on_every_stages_source(tmp_path):
    """The stages are inlined into the driver, so its cache entry must go stale when any
    stage changes, not only when driver.py does (numba_cache.stamp_loop_together)."""
    from orbitland_viz import numba_cache
    from orbitland_viz.loop.driver import closed_loop

    locator = closed_loop._cache._impl.locator
    assert type(locator).__name__.startswith("LoopStamped")
    assert locator.get_source_stamp() == numba_cache.loop_stamp()
    sources = numba_cache.loop_sources()
    assert {p.name for p in sources} >= {"driver.py", "plant.py", "supervisor.py",
                                         "plate_estimator.py"}
    copies = []
    for p in sources:
        c = tmp_path / p.name
        c.write_bytes(p.read_bytes())
        copies.append(c)
    before = numba_cache.loop_stamp(copies)
    assert before == numba_cache.loop_stamp()
    plant_copy = next(c for c in copies if c.name == "plant.py")
    plant_copy.write_text(plant_copy.read_text().replace("0.5 * h", "0.25 * h", 1))
    assert numba_cache.loop_stamp(copies) != before
