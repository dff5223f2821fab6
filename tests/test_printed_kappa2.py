"""The errata's teaching option (ERRATA 6): ``control.kappa2 = "printed"`` designs with the
κ2 printed in (36a)/(37b), half the derived one, and reports what the gains made on that
wrong model do to the true loop. Never the default."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.linalg import expm

import orbitland_viz as ov
from orbitland_viz import pipeline
from orbitland_viz.constraints import functions, params
from orbitland_viz.scenario import Control, ScenarioError
from orbitland_viz.transverse import Orbit, TransverseSystem, closed_loop_multipliers

G = 9.81


@pytest.fixture(scope="module")
def printed(case1):
    return case1.with_values("control.kappa2", "printed")


def test_the_default_is_the_derived_kappa2_and_bad_values_are_refused(case1):
    assert Control().kappa2 == "corrected" and case1.control.kappa2 == "corrected"
    with pytest.raises(ScenarioError) as err:
        Control(kappa2="halved")
    msg = str(err.value)
    assert "control.kappa2" in msg and "'halved'" in msg and "'printed'" in msg


def test_the_printed_A_halves_only_kappa2():
    """Every entry of A(t) as with the derived κ2, except the I-row's y-block, which is
    the printed [0, −g λ̇*(1 + ν²λ*²), 0, 0] (37b); V(t) is the same."""
    period, amp, phase = 5.0, 0.5, np.pi / 4
    nu = (2 * np.pi / period) ** 2 / G
    orb = Orbit(amp, period, phase)
    fns, p = functions("roll"), params(1.25, nu)
    right = TransverseSystem(fns, p, orb)
    typo = TransverseSystem(fns, p, orb, kappa2_scale=0.5)
    t = np.linspace(0.0, period, 29)
    lam = amp * np.sin(2 * np.pi * t / period + phase)
    lamd = amp * 2 * np.pi / period * np.cos(2 * np.pi * t / period + phase)
    A, A_typo = right.A(t), typo.A(t)
    np.testing.assert_allclose(A_typo[:, 0, 2], -G * lamd * (1 + nu**2 * lam**2), atol=1e-12)
    np.testing.assert_allclose(A_typo[:, 0, 1:5], 0.5 * A[:, 0, 1:5], atol=1e-15)
    mask = np.ones((9, 9), bool)
    mask[0, 1:5] = False
    np.testing.assert_array_equal(A_typo[:, mask], A[:, mask])
    np.testing.assert_array_equal(typo.V(t), right.V(t))
    # the coefficients stay the derived ones: only the design's A(t) carries the typo
    np.testing.assert_array_equal(typo.coefficients(t)[1], right.coefficients(t)[1])


def test_closed_loop_multipliers_of_a_scalar_lqr_are_known_exactly():
    """ζ̇ = aζ + bv with the LQR gain of θ, γ: R = γ(a + s)/b², s = √(a² + b²θ/γ), K = (a + s)/b,
    the closed loop ζ̇ = −sζ, so the one multiplier over T is exp(−sT)."""
    a, b, theta, gamma, period = 0.7, 1.3, 2.0, 0.5, 3.0
    s = np.sqrt(a * a + b * b * theta / gamma)
    system = SimpleNamespace(
        n_states=1, period=period,
        A=lambda t: np.full((1, 1, 1), a), B=lambda t: np.full((1, 1, 1), b))
    # K = γ⁻¹ b R = (a + s)/b
    (mu,) = closed_loop_multipliers(system, lambda t: np.array([[(a + s) / b]]))
    assert mu.real == pytest.approx(np.exp(-s * period), rel=1e-8) and mu.imag == 0.0


def test_on_the_designs_own_model_they_are_the_solvers_multipliers(case1):
    """An independent check of the Riccati solver's Floquet multipliers (its own come from
    the Hamiltonian's periodic QZ): the monodromy of A − BK integrated directly."""
    d = pipeline.design(case1)
    mu = closed_loop_multipliers(d.system, d.riccati.gain)
    want = np.sort(np.abs(d.riccati.multipliers))[::-1]
    got = np.sort(np.abs(mu))[::-1]
    assert got[0] == pytest.approx(want[0], rel=1e-4)
    np.testing.assert_allclose(got[:3], want[:3], rtol=1e-3)


def _monodromy_by_expm(system, riccati, gamma_inv, steps=3000):
    """Another integrator: the product of exp(h (A − BK)(t_mid)) over ``steps`` steps."""
    n, h = system.n_states, system.period / steps
    phi = np.eye(n)
    for k in range(steps):
        t = (k + 0.5) * h
        A, B = system.A(t)[0], system.B(t)[0]
        K = gamma_inv[:, None] * (B.T @ riccati(t))
        phi = expm(h * (A - B @ K)) @ phi
    return np.linalg.eigvals(phi)


def test_the_printed_design_solves_its_own_model_and_reports_the_true_loop(case1, printed):
    right, typo = pipeline.design(case1), pipeline.design(printed)
    assert typo.key != right.key                          # never served from the other
    d = typo.diagnostics
    assert d["kappa2"] == "printed" and right.diagnostics["kappa2"] == "corrected"
    assert "plant_max_abs_multiplier" not in right.diagnostics
    assert d["riccati_residual"] < 1e-5                   # (21) holds for the printed A(t)
    assert typo.system.kappa2_scale == 0.5
    # the true loop under these gains, by a second integrator
    plant = TransverseSystem(typo.fns, typo.system.p, typo.orbit)
    ref = np.max(np.abs(_monodromy_by_expm(plant, typo.riccati, typo.gamma_inv)))
    assert d["plant_max_abs_multiplier"] == pytest.approx(ref, rel=1e-2)
    mu = d["plant_floquet_multipliers"]                   # one per state of (17)
    assert mu.shape == (9,) and np.max(np.abs(mu)) == d["plant_max_abs_multiplier"]
    # the wrong model is not the plant: its multipliers are not the true loop's
    assert abs(d["max_abs_multiplier"] - d["plant_max_abs_multiplier"]) \
        > 0.5 * d["plant_max_abs_multiplier"]
    # the gains differ from the derived design's
    assert not np.allclose(typo.gain_table, right.gain_table, rtol=1e-3)


def test_a_run_with_the_printed_kappa2_says_so(printed, case1):
    run = ov.run(printed.with_values("task.duration", 2.0))
    des = run.summary()["design"]
    assert des["kappa2"] == "printed"
    assert des["plant_max_abs_floquet_multiplier"] == pytest.approx(
        run.design.diagnostics["plant_max_abs_multiplier"])
    plain = ov.run(case1.with_values("task.duration", 2.0)).summary()["design"]
    assert plain["kappa2"] == "corrected" and "plant_max_abs_floquet_multiplier" not in plain
    # it round-trips through JSON like every field
    again = ov.Scenario.from_json(printed.to_json())
    assert again.control.kappa2 == "printed" and again == printed


def test_the_default_design_flies_the_derived_kappa2(case1):
    """The design's own A(t): the I-row's y-block entry of the roll family is the derived
    κ2 = −2 g λ̇*(1 + ν²λ*²), twice the printed one (ERRATA 6)."""
    d = pipeline.design(case1)
    plat = case1.platform
    t = np.linspace(0.0, plat.period, 29)
    w = 2 * np.pi / plat.period
    lam = plat.amplitude * np.sin(w * t + plat.phase)
    lamd = plat.amplitude * w * np.cos(w * t + plat.phase)
    np.testing.assert_allclose(d.system.A(t)[:, 0, 2],
                               -2 * G * lamd * (1 + plat.nu**2 * lam**2), atol=1e-12)


def test_the_printed_design_with_the_lateral_axis_reports_all_eleven_multipliers(case1):
    """With control.lateral = "stabilized" the true loop is the 11-state one."""
    both = case1.with_values("control.kappa2", "printed").with_values(
        "control.lateral", "stabilized")
    d = pipeline.design(both).diagnostics
    mu = d["plant_floquet_multipliers"]
    assert mu.shape == (11,) and np.all(np.isfinite(mu))
    assert len(d["floquet_multipliers"]) == 11


def test_when_the_true_loop_cannot_be_computed_the_design_says_so(printed, monkeypatch):
    def broken(*_args):
        raise ArithmeticError("overflow in the monodromy")

    monkeypatch.setattr(pipeline, "closed_loop_multipliers", broken)
    pipeline.clear_cache()
    with pytest.raises(pipeline.DesignError) as err:
        pipeline.design(printed, use_cache=False)
    e = err.value
    assert e.path == "control" and e.value == printed.control
    assert "printed κ2" in e.reason and "overflow in the monodromy" in e.reason
