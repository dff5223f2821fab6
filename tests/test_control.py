"""The readable controller (control.py) against closed forms written by hand, one control
step at a time (no simulation, no Riccati solve: R is a known matrix), so that each test
takes milliseconds (these are the tests mutation testing runs, docs/mutation_testing.md).

Each step is checked against what it must be: ς, ς̇ from (9) by hand, I from (38), the
schedule time from the orbit (34) itself, and the input τ through the plant (28): the
accelerations it produces must be ÿ = v with v = −Γ⁻¹ V̄ R ζ (22), V̄ = [ρ̄, O, I] and
ρ̄ = 2λ̇ s(q) e1 (ERRATA 7).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from closed_forms import G, lateral_accel_from_plant, s_and_gradient, ydd_from_plant

from orbitland_viz import inverse_constraint as ic
from orbitland_viz.constraints import FAMILIES, family, functions
from orbitland_viz.control import AltitudePlan, ReferenceController, orbital_phase_time
from orbitland_viz.landing import LockStep
from orbitland_viz.lateral import LateralReference
from orbitland_viz.scenario import Task
from orbitland_viz.transverse import Orbit

M = 1.3
A, T, PH = 0.45, 4.0, 0.6
OMEGA = 2 * math.pi / T
NU = OMEGA**2 / G
GAMMA = np.array([0.1, 0.2, 0.5, 0.7])
PLAN = AltitudePlan(3.0, 1.0, 2.0, 6.0)      # hold 3 m, ramp to 1 m over [2, 6] s, hold


class RecordingR:
    """A known symmetric R (the Riccati solution's role) that records where it is read."""

    def __init__(self, n: int, seed: int = 5) -> None:
        a = np.random.default_rng(seed).normal(size=(n, n))
        self.R = a @ a.T + n * np.eye(n)
        self.times: list[float] = []

    def __call__(self, ts):
        ts = np.asarray(ts, dtype=float)
        self.times.extend(ts.tolist())
        return np.repeat(self.R[None], ts.size, axis=0)


def _controller(fam="roll", **kw):
    R = RecordingR(11 if kw.get("lateral") is not None else 9)
    ctrl = ReferenceController(functions(fam), M, kw.pop("nu", NU), GAMMA, R,
                               Orbit(A, T, PH), PLAN, **kw)
    return ctrl, R


def _state(rng, x=None, xdot=None):
    s = np.empty(12)
    s[:3] = rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.2), rng.uniform(-2.5, -1.5)
    s[3:6] = rng.uniform(-0.3, 0.3, 3)
    s[5] += math.pi / 2 * rng.integers(0, 2)
    s[6:] = rng.normal(scale=0.5, size=6)
    if x is not None:
        s[0], s[6] = x, xdot
    return s


def _zeta_by_hand(fam: str, state, t: float, nu: float = NU, feedforward=False,
                  z_star=None, z_star_dot=None):
    """ζ = [I, y, ẏ] of (9)-(11a) and (38) written out for z = z*, angle = rest + atan(νx)."""
    x, z, xd, zd = state[0], state[2], state[6], state[8]
    fam_ = FAMILIES[fam]
    z_star = float(PLAN.z_ref(t)) if z_star is None else z_star
    z_star_dot = float(PLAN.z_ref_dot(t)) if z_star_dot is None else z_star_dot
    y = np.array([z - z_star, *(state[3:6] - np.array(fam_.rest_angles))])
    yd = np.array([zd - (z_star_dot if feedforward else 0.0), *state[9:12]])
    y[fam_.tilt_index] -= math.atan(nu * x)
    yd[fam_.tilt_index] -= nu / (1 + nu**2 * x**2) * xd
    lam0, lamd0 = A * math.sin(PH), A * OMEGA * math.cos(PH)
    I = xd**2 - lamd0**2 + G * NU * (x**2 - lam0**2)           # (38)
    return np.concatenate([[I], y, yd])


def _v_by_hand(state, R, zeta):
    """v of (22) with V̄ = [ρ̄, O, I], ρ̄ = 2 λ̇ s(q) e1 at the measured state (ERRATA 7)."""
    q = state[[0, 2, 3, 4, 5]]
    s, _ = s_and_gradient(q)
    V_bar = np.zeros((4, zeta.size))
    V_bar[0, 0] = 2 * state[6] * s
    V_bar[:, 5:9] = np.eye(4)
    return -(V_bar @ R @ zeta) / GAMMA, V_bar


def test_altitude_plan_holds_ramps_and_holds():
    """z*(t) = −altitude*(t): 3 m until 2 s, linear to 1 m at 6 s, then 1 m; ż* = 0.5 m/s
    on [2, 6) only (z points down, so a descent is a positive ż*)."""
    t = [0.0, 2.0, 3.0, 4.0, 6.0, 9.0]
    np.testing.assert_allclose(PLAN.z_ref(t), [-3.0, -3.0, -2.5, -2.0, -1.0, -1.0],
                               rtol=1e-15)
    np.testing.assert_allclose(PLAN.z_ref_dot([1.999, 2.0, 4.0, 5.999, 6.0, 7.0]),
                               [0.0, 0.5, 0.5, 0.5, 0.0, 0.0], rtol=1e-15)
    task = Task(start_altitude=2.5, landing_altitude=0.5, ramp_start=1.0, ramp_end=3.0)
    assert AltitudePlan.from_task(task) == AltitudePlan(2.5, 0.5, 1.0, 3.0)


@pytest.mark.parametrize("t0", [0.0, 0.3, 1.7, 2.9, 3.99])
def test_orbital_phase_time_is_the_time_of_the_orbit_point(t0):
    """(34): the point (λ*(t0), λ̇*(t0)) is at schedule time t0; so is any point on the
    same ray of (λ, λ̇/ω) (the phase only, ERRATA 9)."""
    x, xd = A * math.sin(OMEGA * t0 + PH), A * OMEGA * math.cos(OMEGA * t0 + PH)
    for scale in (1.0, 0.4, 2.5):
        ts = orbital_phase_time(scale * x, scale * xd, OMEGA, PH, T)
        assert 0.0 <= ts < T
        assert math.isclose(ts, t0, abs_tol=1e-12) or math.isclose(ts, t0 + T, abs_tol=1e-12)


@pytest.mark.parametrize("fam", ["roll", "pitch"])
@pytest.mark.parametrize("feedforward", [False, True], ids=["paper", "feedforward"])
def test_zeta_is_9_to_11a_and_38_at_the_measured_state(fam, feedforward):
    ctrl, _ = _controller(fam, altitude_feedforward=feedforward)
    rng = np.random.default_rng(11)
    for t in (0.5, 3.0, 5.5, 7.0):                # hold, ramp, ramp, hold
        s = _state(rng)
        zeta, sig, sigd, p = ctrl.zeta(t, s)
        np.testing.assert_allclose(zeta, _zeta_by_hand(fam, s, t, feedforward=feedforward),
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(sig[4], s[0], rtol=1e-15)
        np.testing.assert_allclose(sigd[4], s[6], rtol=1e-15)
        np.testing.assert_allclose(p, [M, NU, PLAN.z_ref(t)], rtol=1e-15)
        assert ctrl.last_z_ref == float(PLAN.z_ref(t))


@pytest.mark.parametrize("fam", ["roll", "pitch"])
@pytest.mark.parametrize("feedforward", [False, True], ids=["paper", "feedforward"])
def test_the_input_makes_the_plant_follow_22(fam, feedforward):
    """τ of (14) applied to the plant (28) gives ÿ = v of (22) (ÿ1 = z̈ while ż* is
    constant), and R is read at t mod T."""
    ctrl, R = _controller(fam, altitude_feedforward=feedforward)
    assert ctrl.last_lock is None and math.isnan(ctrl.last_z_ref)     # before any step
    rng = np.random.default_rng(12)
    for t in (0.25, 3.5, 9.1, 17.3):
        s = _state(rng)
        tau, zeta = ctrl(t, s)
        expect_zeta = _zeta_by_hand(fam, s, t, feedforward=feedforward)
        np.testing.assert_allclose(zeta, expect_zeta, rtol=1e-12, atol=1e-12)
        v, _ = _v_by_hand(s, R.R, expect_zeta)
        ydd = ydd_from_plant(FAMILIES[fam].tilt_index, s[[0, 2, 3, 4, 5]],
                             s[[6, 8, 9, 10, 11]], tau, M, NU)
        np.testing.assert_allclose(ydd, v, rtol=1e-10, atol=1e-10)
        assert R.times[-1] == pytest.approx(t % T, abs=1e-12)
        assert ctrl.last_lock is None


def test_the_phase_schedule_reads_R_at_the_orbit_time_of_the_state():
    """On the orbit at t0, the phase schedule reads R at t0 whatever the clock says."""
    ctrl, R = _controller("roll", schedule="phase")
    rng = np.random.default_rng(13)
    for t0, clock in [(0.4, 13.0), (2.2, 0.1), (3.7, 5.0)]:
        x, xd = A * math.sin(OMEGA * t0 + PH), A * OMEGA * math.cos(OMEGA * t0 + PH)
        s = _state(rng, x, xd)
        assert ctrl.schedule_time(clock, s) == pytest.approx(t0, abs=1e-12)
        ctrl(clock, s)
        assert R.times[-1] == pytest.approx(t0, abs=1e-12)
        # on the orbit, I of (38) vanishes
        assert ctrl.zeta(clock, s)[0][0] == pytest.approx(0.0, abs=1e-12)


class FixedLock:
    """A phase-locked supervisor that answers one known LockStep, recording its calls."""

    def __init__(self, step: LockStep) -> None:
        self.answer = step
        self.calls: list[tuple[float, float, float]] = []

    def step(self, t, x, xdot):
        self.calls.append((t, x, xdot))
        return self.answer


@pytest.mark.parametrize("feedforward", [False, True], ids=["paper", "feedforward"])
def test_a_lock_step_supplies_nu_prime_I_the_plan_and_the_schedule(feedforward):
    """With the supervisor, ν' replaces ν in (9)-(14), its bounded I replaces (38), its
    altitude* and rate replace the plan's, and R is read at its schedule time."""
    nu_p = NU * 1.07
    step = LockStep(schedule_time=1.234, nu_p=nu_p, zeta0=-0.0321, altitude=1.6,
                    altitude_rate=-0.2, delta=0.3, eps=0.07, locked=False)
    lock = FixedLock(step)
    ctrl, R = _controller("roll", lock=lock, altitude_feedforward=feedforward)
    s = _state(np.random.default_rng(14))
    tau, zeta = ctrl(4.5, s)
    assert lock.calls == [(4.5, s[0], s[6])]
    assert ctrl.last_lock is step
    assert R.times == [1.234]
    assert ctrl.last_z_ref == -1.6
    expect = _zeta_by_hand("roll", s, 4.5, nu=nu_p, feedforward=feedforward, z_star=-1.6,
                           z_star_dot=0.2)
    expect[0] = -0.0321
    np.testing.assert_allclose(zeta, expect, rtol=1e-12, atol=1e-12)
    v, _ = _v_by_hand(s, R.R, expect)
    ydd = ydd_from_plant(1, s[[0, 2, 3, 4, 5]], s[[6, 8, 9, 10, 11]], tau, M, nu_p)
    np.testing.assert_allclose(ydd, v, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("fam", ["roll", "pitch"])
def test_the_lateral_extension_adds_c_bar_y_and_the_feedforward(fam):
    """docs/lateral.md: ζ gets e_y, ė_y; V̄ gets the column c̄_y = ∂ÿ/∂v in the ė_y slot,
    with ÿ of (28b) and u from ÿ1 = v1 by hand: c̄_y = [(cφ sθ sψ − sφ cψ)/(cφ cθ), 0, 0, 0];
    v_j gets the feed-forward's acceleration. The plant then gives ÿ = v and ÿ_lat of (28b)
    = c̄_y·v + its value at v = 0."""
    fam_ = FAMILIES[fam]
    lat = LateralReference(0.2, T, 0.9, fam_.lateral_index, fam_.lateral_sign * G)
    ctrl, R = _controller(fam, lateral=lat)
    rng = np.random.default_rng(15)
    for t in (0.7, 3.3):
        s = _state(rng)
        tau, zeta = ctrl(t, s)
        ts = t % T
        zeta9 = _zeta_by_hand(fam, s, t)
        expect_zeta, ff_acc = lat.extend(ts, zeta9, s[1], s[7])
        np.testing.assert_allclose(zeta, expect_zeta, rtol=1e-12, atol=1e-12)
        v, V_bar = _v_by_hand(s, R.R, zeta)
        _, _, ph, th, ps = s[[0, 2, 3, 4, 5]]
        lever = (np.cos(ph) * np.sin(th) * np.sin(ps) - np.sin(ph) * np.cos(ps)) / (
            np.cos(ph) * np.cos(th))
        V_bar[0, 10] = lever
        v = -(V_bar @ R.R @ zeta) / GAMMA
        v[lat.index] += ff_acc
        q, qd = s[[0, 2, 3, 4, 5]], s[[6, 8, 9, 10, 11]]
        np.testing.assert_allclose(ydd_from_plant(fam_.tilt_index, q, qd, tau, M, NU), v,
                                   rtol=1e-10, atol=1e-10)
        y_acc = lateral_accel_from_plant(q, tau[0], M)
        assert y_acc == pytest.approx(-(G - v[0]) * lever, rel=1e-10, abs=1e-12)


def test_with_a_realized_orbit_I_vanishes_on_it_and_the_phase_schedule_finds_it():
    """platform.harmonics (docs/harmonics.md): on the realized orbit I = λ̇² − h(λ) is 0
    and the phase schedule returns the orbit's own time; off it by a factor k on λ̇,
    I = (k² − 1) λ̇*² exactly."""
    real = ic.realize(A, T, PH, ((2, 0.05, 0.3),))
    fns = functions(ic.constraint_family(family("roll"), real.tilt))
    R = RecordingR(9)
    ctrl = ReferenceController(fns, M, NU, GAMMA, R, ic.RealizedOrbit(A, T, PH, real), PLAN,
                               schedule="phase", realization=real)
    rng = np.random.default_rng(16)
    for t0 in (0.3, 1.9, 3.4):
        lam, lamd, _ = (float(np.ravel(o)[0]) for o in real.orbit(np.array([t0])))
        s = _state(rng, lam, lamd)
        assert ctrl.zeta(8.0, s)[0][0] == pytest.approx(0.0, abs=1e-8)
        assert ctrl.schedule_time(8.0, s) == pytest.approx(t0 % real.period, abs=1e-6)
        s_off = _state(rng, lam, 1.2 * lamd)
        assert ctrl.zeta(8.0, s_off)[0][0] == pytest.approx(0.44 * lamd**2, abs=1e-8)
        ctrl(8.0, s)
        assert R.times[-1] == pytest.approx(t0 % real.period, abs=1e-6)
    with pytest.raises(ValueError, match="phase-locked"):
        ReferenceController(fns, M, NU, GAMMA, R, ic.RealizedOrbit(A, T, PH, real), PLAN,
                            lock=FixedLock(None), realization=real)
