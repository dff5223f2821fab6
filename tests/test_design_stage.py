"""pipeline.py's stages on small problems with known answers, each in well under a second
(these are the tests mutation testing runs on pipeline.py, docs/mutation_testing.md).

- the design solves (21) for the scenario's own Θ, Γ, period and state count: its residual
  is computed here from the design's A(t), B(t) and Θ, Γ written from the scenario;
- :func:`pipeline.fastest_pole_estimate` on a scalar system, whose LQR pole is
  −√(a² + b²θ/γ);
- the cache: what the key holds and leaves out, least-recently-used eviction;
- the refusals: each failure of the design maps to a DesignError naming its group;
- the run stage on a 1 s run: its arrays against the plate (34) and plan by hand, its
  timings, its CSV in chunks.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import pickle

import casadi as ca
import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import pipeline
from orbitland_viz.constraints import FAMILIES, ConstraintFamily, functions, params
from orbitland_viz.metrics import compute
from orbitland_viz.riccati import RiccatiError
from orbitland_viz.scenario import G, Gains, Platform

SHORT = ov.Scenario().with_values("task.duration", 1.0)


def _with(s: ov.Scenario, *pairs) -> ov.Scenario:
    for path, value in zip(pairs[::2], pairs[1::2], strict=True):
        s = s.with_values(path, value)
    return s


@pytest.mark.parametrize("preset", ["paper-case1", "lateral-noise", "wave-shaped-plate"])
def test_a_design_replays_the_ad_terms_of_17_once(preset, monkeypatch):
    """The Gramian, the pole estimate, the Riccati solve and the gain table each read A(t)
    and B(t) at times known before the first of them: one replay of the AD terms serves
    all (TransverseSystem.prefetch), since a replay costs per call, not per time."""
    from orbitland_viz import vectorize
    calls = []
    replay = vectorize.VectorizedFunction.__call__

    def counted(self, *args):
        calls.append(self.name)
        return replay(self, *args)

    monkeypatch.setattr(vectorize.VectorizedFunction, "__call__", counted)
    d = pipeline.design(ov.presets.get(preset), use_cache=False)
    assert d.riccati.history[-1][0] == 64       # the solve stopped at the prefetched grid
    assert calls.count("transverse") == 1
    # with the lateral axis, one more: the check that (28b) vanishes on the manifold
    assert calls.count("lateral") == (2 if preset == "lateral-noise" else 0)


def _riccati_residual(d, theta, gamma, t, h=1e-4):
    """max over t of ‖Ẋ + AᵀX + XA + Θ − X B Γ⁻¹ Bᵀ X‖ / ‖X‖ (21), Ẋ by central differences."""
    X = d.riccati(t)
    Xd = (d.riccati(t + h) - d.riccati(t - h)) / (2 * h)
    A, B = d.system.A(t), d.system.B(t)
    S = B @ np.linalg.inv(gamma) @ np.transpose(B, (0, 2, 1))
    res = Xd + np.transpose(A, (0, 2, 1)) @ X + X @ A + theta - X @ S @ X
    return float(np.max(np.linalg.norm(res, axis=(1, 2)) / np.linalg.norm(X, axis=(1, 2))))


@pytest.mark.parametrize("lateral", [False, True], ids=["9-state", "11-state"])
def test_the_design_solves_21_for_the_scenarios_weights_and_period(lateral):
    s = _with(SHORT, "platform.period", 4.0, "platform.amplitude", 0.4,
              "gains.gamma", (0.1, 0.2, 0.3, 0.4), "task.start_altitude", 3.0,
              "control.lateral", "stabilized" if lateral else "ignored")
    d = pipeline.design(s, use_cache=False)
    weights = s.gains.theta + (s.gains.theta_lateral if lateral else ())
    theta, gamma = np.diag(weights), np.diag([0.1, 0.2, 0.3, 0.4])
    n = 11 if lateral else 9
    assert d.theta.shape == (n, n)
    np.testing.assert_array_equal(d.theta, theta)
    np.testing.assert_allclose(d.gamma_inv, [10.0, 5.0, 1 / 0.3, 2.5], rtol=1e-15)
    t = np.array([0.0, 0.37, 1.3, 2.1, 3.3, 3.95])
    assert _riccati_residual(d, theta, gamma, t + 1e-3) < 1e-4
    np.testing.assert_allclose(d.riccati(np.array([0.0]))[0], d.riccati(np.array([4.0]))[0],
                               rtol=1e-6)
    # the orbit (34) of this platform, and ν = (2π/T)²/g
    np.testing.assert_allclose(d.orbit(t)[0], 0.4 * np.sin(2 * np.pi * t / 4.0 + s.platform.phase),
                               rtol=1e-12, atol=1e-15)
    assert d.diagnostics["nu"] == pytest.approx((2 * math.pi / 4.0) ** 2 / G, rel=1e-12)
    assert d.system.p[1] == pytest.approx((2 * math.pi / 4.0) ** 2 / G, rel=1e-12)
    assert d.system.p[0] == s.vehicle.mass and d.system.p[2] == -3.0
    # the Gramian (42) and the closed loop's multipliers, as stored
    assert d.gramian_min_eig == d.diagnostics["gramian_min_eig"] > 0
    assert d.gramian_min_eig == pytest.approx(np.linalg.eigvalsh(d.gramian).min(), rel=1e-9)
    mult = np.abs(d.diagnostics["floquet_multipliers"])
    assert d.diagnostics["max_abs_multiplier"] == mult.max() < 1
    assert d.diagnostics["riccati_residual"] < 1e-5
    assert d.diagnostics["riccati_periodicity"] < 1e-5
    assert 0 < d.elapsed == d.diagnostics["elapsed"] < 60
    assert d.key == pipeline.design_key(s)
    # the gain table holds the rows of R(t) on one period: its first row is R(0)'s
    from orbitland_viz.simulate import gain_table
    np.testing.assert_array_equal(d.gain_table, gain_table(d))
    assert np.all(np.isfinite(d.gain_table))


@pytest.mark.parametrize("a, b, theta, gamma", [(0.0, 1.0, 4.0, 1.0), (1.5, 2.0, 3.0, 0.5),
                                                (-2.0, 0.5, 10.0, 0.1)])
def test_fastest_pole_estimate_is_the_scalar_lqr_pole(a, b, theta, gamma):
    """ẋ = a x + b u with weights θ, γ: the LQR closes the loop at −√(a² + b²θ/γ)."""
    class Scalar:
        def A(self, t):
            return np.full((np.size(t), 1, 1), a)

        def B(self, t):
            return np.full((np.size(t), 1, 1), b)

    pole = pipeline.fastest_pole_estimate(Scalar(), np.array([[theta]]), np.array([[gamma]]),
                                          2.0)
    assert pole == pytest.approx(math.sqrt(a**2 + b**2 * theta / gamma), rel=1e-12)


def test_fastest_pole_estimate_averages_over_the_period():
    """A(t) = a(t) with mean ā over [0, T): the estimate is the LQR pole of ā."""
    class Varying:
        def A(self, t):
            # cos: a grid that counts t = 0 and t = T twice would bias the mean
            return (1.0 + np.cos(2 * np.pi * np.asarray(t) / 3.0)).reshape(-1, 1, 1)

        def B(self, t):
            return np.ones((np.size(t), 1, 1))

    pole = pipeline.fastest_pole_estimate(Varying(), np.eye(1) * 8.0, np.eye(1), 3.0)
    assert pole == pytest.approx(3.0, rel=1e-12)        # √(1 + 8)


def test_fastest_pole_estimate_is_nan_when_the_matrices_are_not_finite():
    class Broken:
        def A(self, t):
            return np.full((np.size(t), 1, 1), np.inf)

        def B(self, t):
            return np.ones((np.size(t), 1, 1))

    assert math.isnan(pipeline.fastest_pole_estimate(Broken(), np.eye(1), np.eye(1), 1.0))

    class Huge:                         # H is finite, its eigenvalues ±√(a² + b²θ/γ) not
        def A(self, t):
            return np.full((np.size(t), 1, 1), 1.5e308)

        def B(self, t):
            return np.full((np.size(t), 1, 1), 1e154)

    assert math.isnan(pipeline.fastest_pole_estimate(Huge(), np.eye(1) * 1e308, np.eye(1),
                                                     1.0, nodes=1))


def test_check_realizable_refuses_only_past_two_over_dt():
    s = SHORT.with_values("sim.control_rate", 500.0)
    pipeline.check_realizable(1000.0, s)                       # |λ| dt = 2: allowed
    pipeline.check_realizable(float("nan"), s)                 # no estimate: the solver says
    with pytest.raises(ov.DesignError) as err:
        pipeline.check_realizable(1000.5, s)
    assert err.value.path == "gains" and err.value.value == s.gains
    assert "about 1000 rad/s" in str(err.value) and "2.0 times" in str(err.value)


def test_a_cached_design_is_checked_against_each_scenarios_control_rate(monkeypatch):
    """The key leaves out sim.control_rate: a hit is checked again (:func:`check_realizable`
    with the pole stored in the design), in design() and in design_for()."""
    monkeypatch.setattr(pipeline, "fastest_pole_estimate", lambda *a, **k: 150.0)
    pipeline.clear_cache()
    try:
        fast = SHORT.with_values("sim.control_rate", 100.0)       # 150/100 = 1.5: runs
        d = pipeline.design(fast)
        assert d.diagnostics["fastest_pole"] == 150.0
        slow = fast.with_values("sim.control_rate", 50.0)         # 150/50 = 3: refused
        assert pipeline.design_key(slow) == d.key
        before = pipeline.solve_count
        with pytest.raises(ov.DesignError, match="50 Hz"):
            pipeline.design(slow)
        with pytest.raises(ov.DesignError, match="50 Hz"):
            pipeline.design_for(slow, d)
        assert pipeline.solve_count == before
        assert pipeline.design(fast) is d
    finally:
        pipeline.clear_cache()        # the stub's pole must not reach the other tests


def test_design_errors_name_their_group_and_pickle():
    e = pipeline.DesignError("it cannot", "platform", Platform())
    assert isinstance(e, ov.ScenarioError) and isinstance(e, ValueError)
    assert str(e) == "platform: it cannot"
    assert (e.path, e.reason, e.allowed, e.value) == ("platform", "it cannot", "it cannot",
                                                      Platform())
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is pipeline.DesignError
    assert (back.path, back.reason, back.value, str(back)) == (e.path, e.reason, e.value, str(e))
    assert str(pipeline.DesignError("no")) == "gains: no"


def test_the_design_key_holds_what_the_design_depends_on_and_nothing_else():
    key = pipeline.design_key
    base = SHORT
    same = [base.with_values("initial_state.x", 0.1), base.with_values("task.duration", 2.0),
            base.with_values("noise.enabled", True), base.with_values("control.schedule", "phase"),
            base.with_values("platform.amplitude_y", 0.1),
            base.with_values("platform.phase_y", 0.3),
            base.with_values("platform.period_rate", 0.01),
            base.with_values("platform.amplitude_rate", 0.01),
            base.with_values("gains.theta_lateral", (5.0, 5.0)),       # lateral off
            base.with_values("sim.control_rate", 500.0)]
    for s in same:
        assert key(s) == key(base), s
    differ = [base.with_values("platform.period", 4.5), base.with_values("platform.phase", 0.1),
              base.with_values("vehicle.mass", 1.5), base.with_values("control.family", "pitch"),
              base.with_values("control.lateral", "stabilized"),
              base.with_values("gains.gamma", (0.2, 0.1, 0.1, 0.1))]
    for s in differ:
        assert key(s) != key(base), s
    lat = base.with_values("control.lateral", "stabilized")
    assert key(lat.with_values("gains.theta_lateral", (5.0, 5.0))) != key(lat)
    # the drift rates are left out, the start values kept
    assert key(base)[0].period_rate == 0.0 and key(base)[0].period == base.platform.period
    assert key(base)[1].theta_lateral == Gains().theta_lateral


def test_the_cache_evicts_the_least_recently_used_design(monkeypatch):
    pipeline.clear_cache()
    monkeypatch.setattr(pipeline, "DESIGN_CACHE_SIZE", 2)
    a, b, c = (SHORT.with_values("platform.period", p) for p in (4.1, 4.2, 4.3))
    da = pipeline.design(a)
    pipeline.design(b)
    assert pipeline.design(a) is da                 # a hit, and now the most recent
    pipeline.design(c)                              # evicts b
    before = pipeline.solve_count
    assert pipeline.design(a) is da
    assert pipeline.solve_count == before
    db = pipeline.design(b)                         # solved again ...
    assert pipeline.solve_count == before + 1
    assert pipeline.design(b) is db
    assert pipeline.design(b, use_cache=False) is not db
    assert pipeline.solve_count == before + 2
    assert len(pipeline._cache) == 2
    pipeline.clear_cache()
    assert len(pipeline._cache) == 0


def _fail(exc):
    def raiser(*_a, **_k):
        raise exc
    return raiser


@pytest.mark.parametrize("where, exc, path, words", [
    ("controllability_gramian", np.linalg.LinAlgError("singular"), "platform",
     "Gramian (42) of (17) could not be computed"),
    ("controllability_gramian", FloatingPointError("overflow"), "platform", "could not"),
    ("solve_periodic_riccati", RiccatiError("no stabilizing"), "gains",
     "has no stabilizing periodic solution"),
    ("solve_periodic_riccati", ValueError("nan"), "gains", "could not be solved"),
    ("solve_periodic_riccati", ZeroDivisionError("0"), "gains", "could not be solved"),
])
def test_each_failure_of_the_design_is_a_design_error_of_its_group(monkeypatch, where, exc,
                                                                     path, words):
    monkeypatch.setattr(pipeline, where, _fail(exc))
    with pytest.raises(pipeline.DesignError) as err:
        pipeline.design(SHORT, use_cache=False)
    assert err.value.path == path and words in err.value.reason
    assert f"({type(exc).__name__}: {exc})" in err.value.reason or isinstance(exc, RiccatiError)
    assert err.value.__cause__ is exc
    assert err.value.value == (SHORT.platform if path == "platform" else SHORT.gains)


def test_a_singular_gramian_is_refused_relative_to_its_size(monkeypatch):
    monkeypatch.setattr(pipeline, "controllability_gramian",
                        lambda _s, **_: (np.diag([1e6, 1.0]), 1e-7))
    with pytest.raises(pipeline.DesignError, match="not controllable") as err:
        pipeline.design(SHORT, use_cache=False)
    assert err.value.path == "platform" and "1e-07" in err.value.reason
    assert err.value.value == SHORT.platform
    # the bound is 1e-12 times the Gramian's size, at least 1e-12: just above it passes,
    # exactly on it is refused
    monkeypatch.setattr(pipeline, "controllability_gramian",
                        lambda _s, **_: (np.diag([1.0, 1.0]), 1.5e-12))
    assert pipeline.design(SHORT, use_cache=False).gramian_min_eig == 1.5e-12
    monkeypatch.setattr(pipeline, "controllability_gramian",
                        lambda _s, **_: (np.diag([1.0, 1.0]), 1e-12))
    with pytest.raises(pipeline.DesignError, match="not controllable"):
        pipeline.design(SHORT, use_cache=False)
    monkeypatch.setattr(pipeline, "controllability_gramian",
                        lambda _s, **_: (np.diag([1e-3, 1e-3]), 0.9e-12))
    with pytest.raises(pipeline.DesignError, match="not controllable"):
        pipeline.design(SHORT, use_cache=False)


def test_a_non_finite_gain_table_is_refused(monkeypatch):
    monkeypatch.setattr(pipeline, "gain_table", lambda d: np.full((4, 3), np.nan))
    with pytest.raises(pipeline.DesignError, match="not finite") as err:
        pipeline.design(SHORT, use_cache=False)
    assert err.value.path == "gains" and err.value.value == SHORT.gains


P = params(1.25, 0.161, -2.0)
CURVED = ConstraintFamily(
    "curved", "β ≠ 0", lambda lam, nu, zs: (zs + 0.3 * lam**2, ca.atan(nu * lam), 0 * lam,
                                           0 * lam + np.pi / 2),
    tilt_index=1, rest_angles=(0.0, 0.0, np.pi / 2))
SIDEWAYS = ConstraintFamily(
    "sideways", "ψ = π/4: tilting in roll pushes sideways",
    lambda lam, nu, zs: (zs, ca.atan(nu * lam), 0 * lam, 0 * lam + np.pi / 4),
    tilt_index=1, rest_angles=(0.0, 0.0, np.pi / 4), lateral_index=2, lateral_sign=-1.0)


def test_the_limit_system_check_refuses_what_is_not_33():
    pipeline._check_limit_system(functions("roll"), P, 0.5, 0.161, SHORT)
    with pytest.raises(pipeline.DesignError) as err:
        pipeline._check_limit_system(functions(CURVED), P, 0.5, 0.161, SHORT)
    assert err.value.path == "control.family" and "'curved'" in err.value.reason
    assert err.value.value == SHORT.control.family
    # the same family with the wrong ν: γ/α = gνλ fails
    with pytest.raises(pipeline.DesignError, match="harmonic limit system"):
        pipeline._check_limit_system(functions("roll"), P, 0.5, 0.161 * (1 + 1e-6), SHORT)
    with pytest.raises(pipeline.DesignError) as err:            # α = m = 0
        pipeline._check_limit_system(functions("roll"), params(0.0, 0.161, -2.0), 0.5, 0.161,
                                     SHORT)
    assert err.value.path == "vehicle.mass" and "α(λ)" in err.value.reason
    assert err.value.value == SHORT.vehicle.mass
    # α = m of a light vehicle is regular (the bound is 1e-9)
    pipeline._check_limit_system(functions("roll"), params(0.9, 0.161, -2.0), 0.5, 0.161,
                                 SHORT)
    # γ/α = gνλ to 1e-9·max(1, A): a ν off by 1.9e-9 (error 1.5e-9 at λ = 0.5) is refused,
    # a ν off by 3.2e-10 at A = 2 (error 1.0e-9 < 2e-9) is not
    with pytest.raises(pipeline.DesignError, match="harmonic limit system"):
        pipeline._check_limit_system(functions("roll"), P, 0.5, 0.161 * (1 + 1.9e-9), SHORT)
    pipeline._check_limit_system(functions("roll"), P, 2.0, 0.161 * (1 + 3.2e-10), SHORT)


def test_the_lateral_check_refuses_a_sideways_family_and_a_wrong_lever():
    for name in ("roll", "pitch"):
        pipeline._check_lateral_terms(functions(name), P, 0.5, 0.161, SHORT)
    slightly = dataclasses.replace(
        SIDEWAYS, name="slightly", shape=lambda lam, nu, zs: (
            zs, ca.atan(nu * lam), 0 * lam, 0 * lam + np.pi / 2 - 0.01))
    # |ÿ| on the manifold up to ≈ 0.6 m/s², 2.2 m/s² and 8 mm/s²: all refused
    for fam, amplitude in ((SIDEWAYS, 0.5), (SIDEWAYS, 2.0), (slightly, 0.5)):
        with pytest.raises(pipeline.DesignError) as err:
            pipeline._check_lateral_terms(functions(fam), P, amplitude, 0.161, SHORT)
        assert err.value.path == "control.lateral" and "sideways" in err.value.reason
        assert err.value.value == SHORT.control.lateral
    roll = FAMILIES["roll"]
    for index, sign in [(2, 1.0), (1, -1.0), (0, -1.0), (4, -1.0)]:
        wrong = dataclasses.replace(roll, name=f"roll{index}{sign}", lateral_index=index,
                                    lateral_sign=sign)
        with pytest.raises(pipeline.DesignError, match="lateral lever") as err:
            pipeline._check_lateral_terms(functions(wrong), P, 0.5, 0.161, SHORT)
        assert (err.value.path, err.value.value) == ("control.lateral", SHORT.control.lateral)
        # roll's lever: ÿ = −u(cφ sθ sψ − sφ cψ)/m with u = mg at rest, ψ = π/2: −g θ
        assert "(∂ÿ/∂y = [0.0, 0.0, -9.81, " in err.value.reason
    # a lever on ψ (index 3) is allowed: pitch about a rest pitch θ0 has ∂ÿ/∂ψ = −g tan θ0
    th0 = 0.2
    yaw_lever = ConstraintFamily(
        "yaw-lever", "θ = θ0 + atan(νλ), ψ = 0",
        lambda lam, nu, zs: (zs, 0 * lam, th0 + ca.atan(nu * lam), 0 * lam),
        tilt_index=2, rest_angles=(0.0, th0, 0.0), lateral_index=3,
        lateral_sign=-math.tan(th0))
    pipeline._check_lateral_terms(functions(yaw_lever), P, 0.5, 0.161, SHORT)


def test_the_run_stages_are_the_spans_between_the_clock_readings(monkeypatch):
    """With a clock whose k-th reading steps by k s (100, 101, 103, 106, 110 s), and the
    design given: design 1 s, simulation 2 s, hand-off of the trajectory 3 s, metrics
    4 s, total 10 s. The trajectory's preview carries only the first two stages."""
    import itertools
    from types import SimpleNamespace

    dsg = pipeline.design(SHORT)
    readings = itertools.accumulate(itertools.count(1), initial=100.0)
    monkeypatch.setattr(pipeline, "time", SimpleNamespace(
        perf_counter=lambda: next(readings)))
    previews = []
    r = pipeline.run(SHORT, design_result=dsg, on_trajectory=previews.append)
    assert r.timings == {"design_s": 1.0, "design_cached": True, "simulate_s": 2.0,
                         "handoff_s": 3.0, "metrics_s": 4.0, "total_s": 10.0}
    (preview,) = previews
    assert preview.timings == {"design_s": 1.0, "design_cached": True, "simulate_s": 2.0}
    assert preview.metrics is None and r.metrics is not None


def test_the_run_stage_on_a_one_second_run():
    pipeline.clear_cache()
    r = pipeline.run(SHORT)
    assert r.ok and r.status == "ok" and r.timings["design_cached"] is False
    n = 1001
    assert r.t.shape == (n,) and r.t[-1] == pytest.approx(1.0)
    assert r.state.shape == (n, 12) and r.zeta.shape == (n, 9) and r.inputs.shape == (n, 4)
    plat = SHORT.platform
    np.testing.assert_allclose(
        r.platform_x, plat.amplitude * np.sin(2 * np.pi * r.t / plat.period + plat.phase),
        rtol=1e-12, atol=1e-15)
    assert not r.platform_y.any()
    np.testing.assert_allclose(r.z_ref, -SHORT.task.start_altitude)   # the ramp starts at 5 s
    np.testing.assert_allclose(r.state[0], SHORT.initial_state.as_tuple())
    tm = r.timings
    assert tm["total_s"] == pytest.approx(
        tm["design_s"] + tm["simulate_s"] + tm["handoff_s"] + tm["metrics_s"], abs=1e-9)
    assert min(tm["design_s"], tm["simulate_s"], tm["metrics_s"]) > 0
    assert r.metrics == compute(SHORT, r.t, r.state, r.zeta, r.z_ref, r.status, r.reason)
    assert r.platform_estimate is None and r.family is None and r.lock_time is None
    again = pipeline.run(SHORT.with_values("initial_state.x", 0.1))
    assert again.timings["design_cached"] is True and again.design is r.design
    assert again.state[0, 0] == 0.1
    with pytest.raises(ov.ScenarioError):
        pipeline.run({"platform": {}})


def test_design_for_takes_only_this_scenarios_design():
    d = pipeline.design(SHORT)
    assert pipeline.design_for(SHORT) is d
    assert pipeline.design_for(SHORT.with_values("initial_state.x", 0.2), d) is d
    other = SHORT.with_values("platform.period", 4.4)
    for wrong in (d, "a design"):
        with pytest.raises(ov.ScenarioError, match="design_result"):
            pipeline.design_for(other, wrong)
    with pytest.raises(ov.ScenarioError, match="design_result"):
        pipeline.run(other, design_result=d)


def test_summary_and_csv_of_a_short_run_in_chunks(monkeypatch, tmp_path):
    r = pipeline.run(SHORT.with_values("task.duration", 0.05))
    summary = r.summary()
    d = r.design.diagnostics
    assert summary["status"] == "ok" and summary["reason"] == r.reason
    assert summary["design"] == {
        "nu": d["nu"], "riccati_residual": d["riccati_residual"],
        "riccati_periodicity": d["riccati_periodicity"],
        "max_abs_floquet_multiplier": d["max_abs_multiplier"],
        "gramian_min_eig": d["gramian_min_eig"], "kappa2": "corrected"}
    assert summary["timings"] is r.timings
    assert ov.Scenario.from_dict(summary["scenario"]) == r.scenario
    monkeypatch.setattr(pipeline, "CSV_CHUNK_ROWS", 7)       # 51 rows: 8 chunks
    path = tmp_path / "run.csv"
    r.save_csv(path)
    text = path.read_text()
    assert text == r.csv_text()
    lines = text.splitlines()
    body = [ln for ln in lines if not ln.startswith("#")]
    assert lines[len(lines) - len(body) - 1] == f"# status: ok ({r.reason})"
    header, rows = body[0].split(","), np.array([[float(v) for v in ln.split(",")]
                                                 for ln in body[1:]])
    assert rows.shape == (51, len(header)) == (51, 1 + 12 + 9 + 4 + 3)
    np.testing.assert_allclose(rows[:, 0], r.t, rtol=1e-8)
    np.testing.assert_allclose(rows[:, 1:13], r.state, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(rows[:, 13:22], r.zeta, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(rows[:, -3], r.platform_x, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(rows[:, -1], r.z_ref, rtol=1e-8)
    no_comments = r.csv_text(comments=False)
    assert no_comments.splitlines()[0] == body[0] and "#" not in no_comments


def test_jsonable_turns_numpy_and_complex_into_plain_data():
    out = pipeline._jsonable({"a": np.float32(1.5), "b": (np.int64(2), np.bool_(True)),
                              "c": np.array([[1.0, 2.0]]), "d": 1 + 2j,
                              "e": [np.complex128(3 - 4j)], "f": "text"})
    assert out == {"a": 1.5, "b": [2, True], "c": [[1.0, 2.0]], "d": [1.0, 2.0],
                   "e": [[3.0, -4.0]], "f": "text"}
    assert type(out["a"]) is float and type(out["b"][0]) is int and type(out["b"][1]) is bool


def test_a_design_for_harmonics_flies_the_realized_orbit_of_the_plate():
    """docs/harmonics.md: with a time-symmetric third harmonic the realized orbit is the
    plate's own motion λ*(t) = A sin(ωt + ϑ) + a3 sin(3ωt + ϑ3), the limit system check uses
    the realized constraint, and the design solves (21) on that orbit."""
    A, T, PH = 0.5, 5.0, math.pi / 4
    harm = ((3, 0.05, 3 * PH + math.pi),)
    s = SHORT.with_values("platform.harmonics", harm)
    d = pipeline.design(s, use_cache=False)
    assert (d.orbit.amplitude, d.orbit.period, d.orbit.phase) == (A, T, PH)
    t = np.linspace(0.0, T, 11)
    w = 2 * math.pi / T
    plate = A * np.sin(w * t + PH) + 0.05 * np.sin(3 * w * t + 3 * PH + math.pi)
    np.testing.assert_allclose(d.orbit(t)[0], plate, atol=1e-9)
    dg = d.diagnostics
    assert dg["symmetric"] is True and dg["period_scale"] == pytest.approx(1.0, abs=1e-9)
    assert dg["realized_period"] == pytest.approx(T, rel=1e-9)
    assert dg["realization"].tilt is not None and dg["residual_x"] < 1e-6
    for key in ("residual_v2", "residual_v", "residual_x", "period_scale"):
        assert dg[key] == getattr(dg["realization"], key), key
    assert d.fns.family.name == "roll" and d.fns.family is not FAMILIES["roll"]
    theta, gamma = np.diag(s.gains.theta), np.diag(s.gains.gamma)
    assert _riccati_residual(d, theta, gamma, np.array([0.4, 1.9, 3.3])) < 1e-4


def test_an_estimating_run_carries_its_estimate_and_its_errors():
    """docs/estimation.md: the loop flies a design family; the run keeps the estimate
    (N, 3) and the metrics its errors against the true plate (A, T, ωt + ϑ wrapped) at
    touchdown and as RMS, computed here by hand."""
    from orbitland_viz import estimation

    s = ov.Scenario().with_values("estimation.enabled", True)
    r = pipeline.run(s)
    assert r.ok and r.family is not None
    periods, amps = estimation.family_grid(s)
    assert r.family.tables.shape[:2] == (periods.size, amps.size)
    est = r.platform_estimate
    assert est.shape == (r.t.size, 3) and np.all(np.isfinite(est))
    p = s.platform
    truth = np.column_stack([np.full(r.t.size, p.amplitude), np.full(r.t.size, p.period),
                             2 * np.pi / p.period * r.t + p.phase])
    err = est - truth
    err[:, 2] = (err[:, 2] + np.pi) % (2 * np.pi) - np.pi
    e = r.metrics.estimation
    rms = np.sqrt(np.mean(err**2, axis=0))
    np.testing.assert_allclose([e.amplitude_rms, e.period_rms, e.phase_rms], rms, rtol=1e-9)
    td = r.metrics.touchdown
    assert td is not None and td.landed
    k = int(np.searchsorted(r.t, td.time))
    np.testing.assert_allclose([e.amplitude_at_touchdown, e.period_at_touchdown,
                                e.phase_at_touchdown], err[k], rtol=1e-9, atol=1e-12)
    assert e.amplitude_rms > 0 and e.period_rms > 0          # it did estimate
    np.testing.assert_array_equal(r.arrays()["platform_estimate"], est)
    lines = r.csv_text(comments=False).splitlines()
    assert lines[0].split(",")[-3:] == list(pipeline.ESTIMATE_NAMES)
    np.testing.assert_allclose([float(v) for v in lines[1001].split(",")[-3:]], est[1000],
                               rtol=1e-8)


def test_the_run_keeps_the_trajectory_the_loop_produced():
    """Every array and status of a phase-locked 1 s run with a swaying plate is the
    simulation's, and the plate's y is λ_y* = A_y sin(ωt + ϑ_y) by hand."""
    from orbitland_viz.simulate import simulate

    s = _with(SHORT, "control.landing", "phase-locked", "platform.amplitude_y", 0.1,
              "platform.phase_y", 0.4)
    r = pipeline.run(s)
    traj = simulate(s, r.design)
    for name in ("t", "state", "zeta", "inputs", "platform_x", "z_ref", "phase_error",
                 "slope_modulation", "locked"):
        np.testing.assert_array_equal(getattr(r, name), getattr(traj, name), err_msg=name)
    assert (r.status, r.reason, r.lock_time) == (traj.status, traj.reason, traj.lock_time)
    assert r.reason == "the task ran to the end"
    assert np.ptp(r.slope_modulation) > 0 and np.ptp(r.phase_error) > 0
    w = 2 * np.pi / s.platform.period
    np.testing.assert_allclose(r.platform_y, 0.1 * np.sin(w * r.t + 0.4), rtol=1e-12,
                               atol=1e-15)
    # a Run built without platform_y is the paper's plate: zeros of the run's length
    by_hand = dataclasses.replace(r, platform_y=None)
    assert by_hand.platform_y.shape == r.platform_x.shape and not by_hand.platform_y.any()
    assert dataclasses.replace(r).platform_y is not None and np.ptp(
        dataclasses.replace(r).platform_y) > 0


def test_refusals_of_the_run_stage_name_the_argument():
    for stage in (pipeline.run, pipeline.design):
        with pytest.raises(ov.ScenarioError) as err:
            stage({"platform": {}})
        assert (err.value.path, err.value.value, err.value.allowed) == (
            "scenario", "dict", "must be a Scenario")
    with pytest.raises(ov.ScenarioError) as err:
        pipeline.design_for(SHORT, "a design")
    assert (err.value.path, err.value.value) == ("design_result", "str")
    assert err.value.allowed.startswith("must be the Design of this scenario's platform")
    d = pipeline.design(SHORT)
    with pytest.raises(ov.ScenarioError) as err:
        pipeline.design_for(SHORT.with_values("platform.period", 4.4), d)
    assert err.value.value == "Design"


def test_a_failed_run_says_why_in_its_verdict():
    s = _with(SHORT, "initial_state.phi", math.radians(70), "initial_state.phidot", 30.0)
    r = pipeline.run(s)
    assert r.status == "flipped" and "past 80°" in r.reason
    assert r.metrics.verdict == f"no landing: {r.reason}"


def test_an_estimating_run_without_touchdown_has_errors_but_none_at_touchdown():
    r = pipeline.run(_with(SHORT, "estimation.enabled", True))
    e = r.metrics.estimation
    assert r.metrics.touchdown is None
    assert (e.amplitude_at_touchdown, e.period_at_touchdown, e.phase_at_touchdown) == (
        None, None, None)
    assert e.amplitude_rms > 0 and np.isfinite(e.phase_rms)


def test_the_csv_comments_carry_the_metrics_and_a_lateral_run_its_columns(tmp_path):
    s = _with(SHORT, "task.duration", 0.05, "control.lateral", "stabilized")
    r = pipeline.run(s)
    lines = r.csv_text().splitlines()
    metrics = [ln.removeprefix("# metrics: ") for ln in lines if ln.startswith("# metrics: ")]
    assert json.loads("\n".join(metrics)) == r.summary()["metrics"]
    buf = io.StringIO()
    r.write_csv(buf)                        # comments by default, as csv_text
    assert buf.getvalue() == r.csv_text()
    header = next(ln for ln in lines if not ln.startswith("#")).split(",")
    assert header[22:24] == ["e_y", "e_ydot"] and len(header) == 1 + 12 + 11 + 4 + 3
    path = tmp_path / "plain.csv"
    r.save_csv(path, comments=False)
    assert path.read_text(encoding="utf-8") == r.csv_text(comments=False)
    assert not path.read_text(encoding="utf-8").startswith("#")
