"""The lateral axis (control.lateral = "stabilized"): AD terms, extended (17), design, loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import orbitland_viz as ov
from orbitland_viz import pipeline
from orbitland_viz.constraints import FAMILIES, functions, params
from orbitland_viz.lateral import LateralReference
from orbitland_viz.model import plant_function
from orbitland_viz.scenario import Platform, ScenarioError
from orbitland_viz.simulate import simulate, simulate_reference
from orbitland_viz.transverse import Orbit, TransverseSystem, controllability_gramian

G = 9.81
M = 1.25
NU = 0.161


def _arr(x):
    return np.asarray(x, dtype=float)


def _random_states(rng, k=20):
    for _ in range(k):
        sig = rng.uniform(-0.5, 0.5, 5)
        sig[4] = rng.uniform(-1.5, 1.5)
        yield sig, rng.normal(size=5)


def _stabilized(s: ov.Scenario) -> ov.Scenario:
    return s.with_values("control.lateral", "stabilized")


def _short(s: ov.Scenario, duration=2.0, **task) -> ov.Scenario:
    return s.replace(task=dataclasses.replace(s.task, duration=duration, **task))


# --- the AD terms --------------------------------------------------------------------------

@pytest.mark.parametrize("fam", ["roll", "pitch"])
def test_lateral_acceleration_is_28b_under_the_feedback_transformation(fam):
    """ÿ of ConstraintFunctions.lateral_accel is the casadi plant's (28b) with τ of (14)."""
    f = functions(fam)
    plant = plant_function()
    rng = np.random.default_rng(11)
    p = params(M, NU, -2.0)
    for sig, sigd in _random_states(rng):
        v = rng.normal(size=4)
        _, _, K, w = (_arr(o) for o in f.feedback(sig, sigd, p))
        tau = np.linalg.solve(K, v - w.ravel())
        q, qd = (_arr(o).ravel() for o in f.coords(sig, sigd, p))
        state = np.array([q[0], 0.0, *q[1:], qd[0], 0.0, *qd[1:]])
        ydd = _arr(plant(state, tau, M)).ravel()[7]
        assert _arr(f.lateral_accel(sig, sigd, v, p)).item() == pytest.approx(ydd, abs=1e-12)


@pytest.mark.parametrize("fam", ["roll", "pitch"])
def test_lateral_first_order_terms_match_finite_differences(fam):
    """a_y, b_y, c_y on the orbit and c̄_y at a measured state, by central differences."""
    f = functions(fam)
    p = params(M, NU, -2.0)
    h = 1e-6
    rng = np.random.default_rng(12)
    for lam, lamd in rng.uniform(-0.8, 0.8, (8, 2)):
        a, b, c, fy, dfl, dfd = (_arr(o).ravel() for o in f.lateral(lam, lamd, p))
        sig0, sigd0 = np.array([0, 0, 0, 0, lam]), np.array([0, 0, 0, 0, lamd])

        def acc(dsig=None, dsigd=None, v=None, sig0=sig0, sigd0=sigd0):
            dsig = np.zeros(5) if dsig is None else dsig
            dsigd = np.zeros(5) if dsigd is None else dsigd
            v = np.zeros(4) if v is None else v
            return _arr(f.lateral_accel(sig0 + dsig, sigd0 + dsigd, v, p)).item()

        e = np.eye(5)
        fd_a = [(acc(h * e[i]) - acc(-h * e[i])) / (2 * h) for i in range(4)]
        fd_b = [(acc(dsigd=h * e[i]) - acc(dsigd=-h * e[i])) / (2 * h) for i in range(4)]
        fd_c = [(acc(v=h * e[i, :4]) - acc(v=-h * e[i, :4])) / (2 * h) for i in range(4)]
        np.testing.assert_allclose(a, fd_a, atol=1e-7)
        np.testing.assert_allclose(b, fd_b, atol=1e-7)
        np.testing.assert_allclose(c, fd_c, atol=1e-7)
        # On the constraint manifold nothing accelerates the vehicle sideways.
        assert abs(fy[0]) < 1e-14 and abs(dfl[0]) < 1e-14 and abs(dfd[0]) < 1e-14
    for sig, sigd in _random_states(rng, 8):
        cbar = _arr(f.lateral_bar(sig, sigd, p)).ravel()
        fd = [(_arr(f.lateral_accel(sig, sigd, h * np.eye(4)[i], p)).item()
               - _arr(f.lateral_accel(sig, sigd, -h * np.eye(4)[i], p)).item()) / (2 * h)
              for i in range(4)]
        np.testing.assert_allclose(cbar, fd, atol=1e-7)


def test_lateral_terms_match_the_closed_forms():
    """Roll (32), ψ = π/2: ÿ = −(g − v1)·tanθ·… gives ë_y ≈ −g·y3 − gνλ*·y4; pitch:
    ë_y ≈ g·√(1 + ν²λ*²)·y2 − gνλ*·y4. At λ = 0 the small-angle forms −g·y3 and +g·y2."""
    p = params(M, NU, -2.0)
    for lam in np.linspace(-1.0, 1.0, 9):
        a_roll, b_roll, c_roll = (_arr(o).ravel() for o in functions("roll").lateral(
            lam, 0.3, p)[:3])
        np.testing.assert_allclose(a_roll, [0, 0, -G, -G * NU * lam], atol=1e-12)
        a_pitch, b_pitch, c_pitch = (_arr(o).ravel() for o in functions("pitch").lateral(
            lam, 0.3, p)[:3])
        np.testing.assert_allclose(a_pitch, [0, G * math.sqrt(1 + NU**2 * lam**2), 0,
                                             -G * NU * lam], atol=1e-12)
        for z in (b_roll, c_roll, b_pitch, c_pitch):
            np.testing.assert_allclose(z, 0.0, atol=1e-14)


def test_the_families_declare_their_lateral_lever_as_AD_gives_it():
    p = params(M, NU, -2.0)
    for fam in FAMILIES.values():
        a = _arr(functions(fam).lateral(0.0, 0.0, p)[0]).ravel()
        j = int(np.argmax(np.abs(a)))
        assert j == fam.lateral_index
        assert a[j] == pytest.approx(fam.lateral_sign * G, abs=1e-12)


def test_feedforward_is_atan_nu_lambda_y_and_its_derivatives_are_consistent():
    ref = LateralReference(0.4, 5.0, 0.3, 2, -G)        # the roll family's lever
    nu = (2 * math.pi / 5.0) ** 2 / G
    h = 1e-4
    for ts in np.linspace(0.0, 5.0, 11):
        ang, rate, acc = ref.feedforward(ts)
        ly, lyd, lydd = ref.plate(ts)
        assert ang == pytest.approx(math.atan(nu * ly), abs=1e-14)
        assert -G * math.tan(ang) == pytest.approx(lydd, abs=1e-12)   # ÿ = −g tanθ = λ̈_y*
        assert rate == pytest.approx((ref.feedforward(ts + h)[0] - ref.feedforward(ts - h)[0])
                                     / (2 * h), abs=1e-8)
        assert acc == pytest.approx((ref.feedforward(ts + h)[1] - ref.feedforward(ts - h)[1])
                                    / (2 * h), abs=1e-7)
        assert lyd == pytest.approx((ref.plate(ts + h)[0] - ref.plate(ts - h)[0]) / (2 * h),
                                    abs=1e-8)


# --- the extended transverse linearization and the design ---------------------------------

def _system(family="roll", lateral=True):
    orb = Orbit(0.5, 5.0, math.pi / 4)
    nu = (2 * math.pi / 5.0) ** 2 / G
    return TransverseSystem(functions(family), params(M, nu), orb, lateral=lateral), nu


def test_extended_A_and_V_are_the_paper_ones_plus_the_lateral_rows():
    ext, nu = _system()
    base, _ = _system(lateral=False)
    t = np.linspace(0, 5, 23)
    A, V, A9, V9 = ext.A(t), ext.V(t), base.A(t), base.V(t)
    assert A.shape == (23, 11, 11) and V.shape == (23, 4, 11)
    np.testing.assert_array_equal(A[:, :9, :9], A9)
    np.testing.assert_array_equal(V[:, :, :9], V9)
    lam = 0.5 * np.sin(2 * np.pi * t / 5 + np.pi / 4)
    np.testing.assert_allclose(A[:, 9, 10], 1.0)
    np.testing.assert_allclose(A[:, 10, 3], -G, atol=1e-12)            # θ → ë_y
    np.testing.assert_allclose(A[:, 10, 4], -G * nu * lam, atol=1e-12)  # ψ → ë_y
    np.testing.assert_allclose(A[:, 10, [0, 1, 2, 9, 10]], 0.0, atol=1e-14)
    assert not A[:, 10, 5:9].any()                                      # b_y = 0
    assert not A[:, :9, 9:].any() and not A[:, 9, :9].any()   # the cascade y → e_y
    np.testing.assert_allclose(V[:, :, 9:], 0.0, atol=1e-14)      # c_y vanishes on the orbit


def _gramian_by_ode(sysm):
    n = sysm.n_states

    def rhs(t, w):
        X = w[:n * n].reshape(n, n)
        A = sysm.A(np.array([t]))[0]
        V = sysm.V(np.array([t]))[0]
        Xi = np.linalg.inv(X)
        return np.concatenate([(A @ X).ravel(), (Xi @ V.T @ V @ Xi.T).ravel()])

    w0 = np.concatenate([np.eye(n).ravel(), np.zeros(n * n)])
    sol = solve_ivp(rhs, [0, sysm.period], w0, method="DOP853", rtol=1e-11, atol=1e-12)
    return sol.y[n * n:, -1].reshape(n, n)


@pytest.mark.parametrize("family", ["roll", "pitch"])
def test_extended_gramian_matches_ode_and_is_positive_definite(family):
    ext, _ = _system(family)
    Z, zmin = controllability_gramian(ext)
    Z_ref = _gramian_by_ode(ext)
    np.testing.assert_allclose(Z, Z_ref, rtol=1e-7, atol=1e-9 * np.abs(Z_ref).max())
    # the smallest eigenvalue (the lateral direction) is ~5 decades below the largest: the
    # 128-step quadrature gives it to ~1e-6 relative
    assert zmin == pytest.approx(np.linalg.eigvalsh(Z_ref)[0], rel=1e-5)
    assert zmin > 1e-3


def test_without_the_tilt_lever_the_lateral_states_are_not_controllable(monkeypatch):
    """The only path to e_y is y_j → ë_y: cut it and the Gramian (42) turns singular."""
    ext, _ = _system()
    real = ext.lateral_coefficients

    def cut(t):
        a, b, c, f = real(t)
        return np.zeros_like(a), b, c, f

    monkeypatch.setattr(ext, "lateral_coefficients", cut)
    _, zmin = controllability_gramian(ext)
    assert zmin < 1e-12


def test_extended_design_solves_21_and_its_multipliers_are_the_monodromys(case1):
    s = _stabilized(case1)
    d = ov.design(s)
    assert d.theta.shape == (11, 11)
    np.testing.assert_array_equal(np.diag(d.theta), s.gains.theta + s.gains.theta_lateral)
    assert d.diagnostics["riccati_residual"] < 1e-5
    mu = d.diagnostics["floquet_multipliers"]
    assert mu.size == 11 and np.abs(mu).max() < 1e-2       # ≥ 100× per period
    # The closed loop ζ̇ = (A − B Γ⁻¹ Bᵀ R(t)) ζ over one period, integrated independently.
    T, n = d.orbit.period, 11

    def rhs(t, w):
        A, B = d.A(np.array([t]))[0], d.system.B(np.array([t]))[0]
        R = d.riccati(np.array([t]))[0]
        Acl = A - B @ (d.gamma_inv[:, None] * (B.T @ R))
        return (Acl @ w.reshape(n, n)).ravel()

    sol = solve_ivp(rhs, [0, T], np.eye(n).ravel(), method="DOP853", rtol=1e-12,
                    atol=1e-16)
    mono = np.sort(np.abs(np.linalg.eigvals(sol.y[:, -1].reshape(n, n))))[::-1]
    np.testing.assert_allclose(mono[:4], np.abs(mu)[:4], rtol=1e-3)
    # The 9-state design's slowest multiplier is not the extended one's: e_y is the slowest.
    assert np.abs(mu).max() > 2 * np.abs(ov.design(case1).diagnostics[
        "floquet_multipliers"]).max()


def test_design_key_and_cache(case1):
    s = _stabilized(case1)
    assert pipeline.design_key(s) != pipeline.design_key(case1)
    # the lateral weights count only when the axis is stabilized ...
    other = s.with_values("gains.theta_lateral", [5.0, 2.0])
    assert pipeline.design_key(other) != pipeline.design_key(s)
    ign = case1.with_values("gains.theta_lateral", [5.0, 2.0])
    assert pipeline.design_key(ign) == pipeline.design_key(case1)
    # ... and the plate's lateral motion is a feed-forward, not part of the design.
    moving = s.with_values("platform.amplitude_y", 0.3).with_values("platform.phase_y", 1.0)
    assert pipeline.design_key(moving) == pipeline.design_key(s)
    with pytest.raises(ScenarioError, match="design_result"):
        ov.run(_short(s), design_result=ov.design(case1))


# --- the closed loop -----------------------------------------------------------------------

LOOPS = {
    "roll-moving-plate": dict(start=dict(y=0.3, ydot=0.1), plate=(0.3, 0.7)),
    "pitch-phase": dict(control=dict(family="pitch", schedule="phase"),
                        start=dict(y=-0.2, ydot=0.05), plate=(0.2, -1.0)),
    "phase-locked": dict(control=dict(landing="phase-locked"), start=dict(y=0.5),
                         plate=(0.25, 2.0)),
}


@pytest.mark.parametrize("case", list(LOOPS), ids=list(LOOPS))
def test_compiled_loop_equals_reference(case1, case):
    cfg = LOOPS[case]
    s = _stabilized(_short(case1, 2.0, ramp_start=0.5, ramp_end=10.0))
    s = s.replace(control=dataclasses.replace(s.control, **cfg.get("control", {})),
                  initial_state=dataclasses.replace(s.initial_state, **cfg["start"]),
                  platform=dataclasses.replace(s.platform, amplitude_y=cfg["plate"][0],
                                               phase_y=cfg["plate"][1]))
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    assert fast.status == ref.status == "ok"
    assert fast.zeta.shape == ref.zeta.shape == (2001, 11)
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-5)
    np.testing.assert_allclose(fast.inputs, ref.inputs, atol=1e-3 * np.abs(ref.inputs).max())
    # not vacuous: the lateral loop acted
    assert np.abs(fast.inputs[:, FAMILIES[s.control.family].lateral_index + 0]).max() > 0.1


def test_compiled_loop_equals_reference_with_noise(case2):
    s = _stabilized(_short(case2, 1.0)).with_values("platform.amplitude_y", 0.2)
    d = ov.design(s)
    fast, ref = simulate(s, d), simulate_reference(s, d)
    np.testing.assert_allclose(fast.state, ref.state, atol=1e-6)
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-5)


def test_ignored_runs_do_not_read_the_lateral_fields(case1):
    """The paper's runs stay what they are: bit for bit, whatever the lateral settings."""
    s = _short(case1, 3.0)
    a = ov.run(s)
    b = ov.run(s.with_values("gains.theta_lateral", [3.0, 7.0])
               .with_values("platform.amplitude_y", 0.3))
    for name in ("state", "zeta", "inputs", "z_ref", "platform_x"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.zeta.shape[1] == 9


def test_stabilized_lands_where_ignored_misses(case1):
    """The issue's cases: phase-locked, ẏ(0) = 0.05 m/s (ignored misses by ~2 m) and
    y(0) = 0.3 m (ignored misses by ~5 cm)."""
    locked = case1.with_values("control.landing", "phase-locked")
    for field, value, miss in (("initial_state.ydot", 0.05, 1.0), ("initial_state.y", 0.3,
                                                                    0.03)):
        s = locked.with_values(field, value)
        ign = ov.run(s).metrics.touchdown
        stab = ov.run(_stabilized(s)).metrics.touchdown
        assert not ign.landed and ign.missed_by > miss
        assert stab.landed and abs(stab.offset_y) < 1e-3 and abs(stab.offset_x) < 5e-3


def test_a_plate_moving_sideways(case1):
    """Stabilized follows (λ*, λ_y*) and lands on the plate; ignored stays at y ≈ 0 and the
    verdict measures the miss against the true plate."""
    s = case1.with_values("platform.amplitude_y", 0.4).with_values("platform.phase_y", 0.5)
    ign, stab = ov.run(s), ov.run(_stabilized(s))
    p = s.platform
    for r in (ign, stab):
        np.testing.assert_allclose(r.platform_y, p.amplitude_y * np.sin(p.omega * r.t
                                                                          + p.phase_y))
    t_ign = ign.metrics.touchdown
    plate_y = p.amplitude_y * math.sin(p.omega * t_ign.time + p.phase_y)
    assert t_ign.offset_y == pytest.approx(-plate_y, abs=2e-3)
    assert abs(plate_y) > 0.1          # the verdict is not vacuous: the plate was off-axis
    td = stab.metrics.touchdown
    assert td.landed and abs(td.offset_y) < 2e-3 and abs(td.rel_velocity[1]) < 0.02
    late = stab.t > 10
    assert np.abs(stab.state[late, 1] - stab.platform_y[late]).max() < 5e-3


def test_combined_tilt_is_validated_with_the_field_named():
    nu = Platform().nu
    Platform(amplitude=0.5, amplitude_y=0.5)          # the paper's plate, both axes: fine
    a_max = math.tan(math.radians(30.0)) / nu
    with pytest.raises(ScenarioError, match=r"platform\.amplitude_y = 3\.3.*combined tilt"):
        Platform(amplitude=3.3, amplitude_y=3.3, phase_y=math.pi / 4 - 1e-9)
    # out of phase by π/2 the two tilts peak at different times: a smaller combined tilt
    Platform(amplitude=0.9 * a_max, amplitude_y=0.5 * a_max, phase=0.0, phase_y=math.pi / 2)
    with pytest.raises(ScenarioError, match=r"platform\.amplitude_y"):
        Platform(amplitude=0.9 * a_max, amplitude_y=0.5 * a_max, phase=0.0, phase_y=0.0)
    with pytest.raises(ScenarioError, match=r"control\.lateral"):
        ov.Scenario().with_values("control.lateral", "yes")
    with pytest.raises(ScenarioError, match=r"gains\.theta_lateral\[1\]"):
        ov.Scenario().with_values("gains.theta_lateral", [1.0, -1.0])


def test_platform_y_in_the_npz_the_csv_and_the_html_replay(case1, tmp_path):
    from orbitland_viz import replay

    s = _stabilized(case1.with_values("task.duration", 6.0)
                    .with_values("platform.amplitude_y", 0.3).with_values("platform.phase_y",
                                                                           1.2))
    r = ov.run(s)
    expect = 0.3 * np.sin(s.platform.omega * r.t + 1.2)
    path = tmp_path / "run.npz"
    r.save_npz(path)
    with np.load(path, allow_pickle=False) as z:
        np.testing.assert_allclose(z["platform_y"], expect)
        assert z["zeta"].shape == (r.t.size, 11) and z["prde_R"].shape[1:] == (11, 11)
    text = r.csv_text(comments=False).splitlines()
    header = text[0].split(",")
    assert header[22:24] == ["e_y", "e_ydot"] and "platform_y" in header
    row = [float(v) for v in text[1 + 3000].split(",")]
    assert row[header.index("platform_y")] == pytest.approx(expect[3000], rel=1e-8)
    assert row[header.index("e_y")] == pytest.approx(r.zeta[3000, 9], rel=1e-8, abs=1e-12)
    # The replay moves the plate sideways as well: z-up y is −λ_y* (ERRATA 10).
    fps = 5.0
    html = replay.export_html(r, tmp_path / "r.html", fps=fps)
    _, idx = replay.playback_indices(r.t, fps)
    msgs = replay.recorded_messages(html)["messages"]
    plat = np.array([m["position"] for _, m in msgs if m["type"] == "SetPositionMessage"
                     and m["name"] == "/platform"])
    assert plat.shape == (len(idx), 3)
    np.testing.assert_allclose(plat[:, 1], -expect[idx], atol=1e-6)
    np.testing.assert_allclose(plat[:, 0], r.platform_x[idx], atol=1e-6)


def test_the_compiled_feed_forward_tracks_the_lateral_plate_to_microns(case1):
    """The lateral feed-forward in the compiled loop (issue 33): once the start has died
    out, y follows λ_y*(t) = A_y sin(ωt + ϑ_y) to microns (measured 4 µm; the loose
    5 mm of the test above would hide a missing feed-forward term), and the tilt is the
    force balance of (28b), ÿ = −g tan θ = λ̈_y* = −ω² λ_y*, so θ = −atan(λ̈_y*/g)."""
    s = _stabilized(case1.with_values("platform.amplitude_y", 0.3)
                    .with_values("platform.phase_y", 0.5).with_values("task.duration", 40.0))
    r = ov.run(s)
    p = s.platform
    tail = r.t > 20.0
    ly = p.amplitude_y * np.sin(p.omega * r.t[tail] + p.phase_y)
    assert np.abs(r.state[tail, 1] - ly).max() < 2e-5
    np.testing.assert_allclose(r.state[tail, 4], -np.arctan(-p.omega**2 * ly / G), rtol=0,
                               atol=1e-5)
