"""The design on a periodically heaving deck solves (21) in the heaving deck's frame
(docs/deck.md, "The gains on a heaving deck").

A vehicle that follows the heave (v1 = −λ̈_z) flies the levelled tilt tan φ* = r s(λ),
r = g/(g + a), a = λ̈_z. Its transverse linearization (17) is the still deck's with gravity
g + a and that constraint: the AD terms of ``constraints.heave_functions``. Checked three
ways: against the closed form (κ2's tilt entry times (g + a)/g·(1 + r²s²)/(1 + s²), ρ times
r, κ1 and κ3 unchanged), at a = 0 against the still deck's terms, and against the compiled
loop's own energy dynamics along a run.
"""

from __future__ import annotations

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import estimation, pipeline
from orbitland_viz.constraints import functions, heave_functions, params
from orbitland_viz.scenario import G
from orbitland_viz.transverse import TransverseSystem, closed_loop_multipliers

NU = (2 * np.pi / 5.0) ** 2 / G


def _terms(fns, lam, lamd, p):
    return [np.asarray(x).ravel() for x in fns.transverse(lam, lamd, p)]


@pytest.mark.parametrize("family", ["roll", "pitch"])
def test_the_heave_frames_terms_are_the_closed_form(family):
    fs, fh = functions(family), heave_functions(family)
    tilt = fs.family.tilt_index
    p = params(1.25, NU, -2.0)
    for lam, lamd in ((0.3, 0.2), (-0.4, 0.5), (0.1, -0.6)):
        k1, k2, k3, rho = _terms(fs, lam, lamd, p)
        s = NU * lam
        for a in (0.0, 0.5, -0.8, 2.0):
            h1, h2, h3, hrho = _terms(fh, lam, lamd, np.r_[p, a])
            r = G / (G + a)
            scale = (G + a) / G * (1 + (r * s) ** 2) / (1 + s**2)
            np.testing.assert_allclose(h1, k1, atol=1e-14)
            np.testing.assert_allclose(h3, k3, atol=1e-14)
            np.testing.assert_allclose(h2[tilt], k2[tilt] * scale, rtol=1e-13)
            others = [j for j in range(4) if j != tilt]
            np.testing.assert_allclose(h2[others], k2[others], atol=1e-12)
            np.testing.assert_allclose(hrho, r * rho, rtol=1e-13, atol=1e-16)
            # the levelled constraint keeps the still deck's limit system (33)
            al, be, ga = (float(np.asarray(x).item()) for x in fh.limit(lam, np.r_[p, a]))
            assert be == pytest.approx(0.0, abs=1e-12)
            assert ga / al == pytest.approx(G * s, rel=1e-12)
            if a == 0.0:                     # the still deck's terms, to round-off
                np.testing.assert_allclose(h2, k2, rtol=1e-15, atol=1e-15)
                np.testing.assert_allclose(hrho, rho, rtol=1e-15)


def _heaving(amplitude_z=0.5, **extra):
    """Paper case 1 over a heaving deck, started on the orbit (3 cm out in x) with the
    deck's vertical speed and the levelled tilt, so that ζ stays small."""
    x0 = 0.5 * np.sin(np.pi / 4) + 0.03
    s = ov.presets.get("paper-case1")
    for path, v in (("platform.amplitude_z", amplitude_z), ("task.duration", 5.0),
                    ("initial_state.x", x0),
                    ("initial_state.xdot", 0.5 * 2 * np.pi / 5 * np.cos(np.pi / 4)),
                    ("initial_state.zdot", -amplitude_z * 2 * np.pi / 5),
                    ("initial_state.phi", float(np.arctan(NU * x0))), *extra.items()):
        s = s.with_values(path, v)
    return s


def test_the_loops_energy_dynamics_on_a_heaving_deck_are_the_heave_frames():
    """İ of the compiled loop's run against κ2ᵀy + κ3ᵀẏ + ρ ṽ1 of (17), the terms evaluated
    at the run's own (λ, λ̇) (so that only y and ṽ1 = z̈ + a are small): the heave frame's
    terms leave a second-order residual, the still deck's a first-order one (a/g of κ2)."""
    s = _heaving()
    run = ov.run(s)
    assert run.status == "ok"
    d = ov.design(s)
    t = run.t
    sel = (t > 0.2) & (t < 4.0)
    tt, zz, st = t[sel], run.zeta[sel], run.state[sel]
    i_dot = np.gradient(run.zeta[:, 0], t)[sel]
    a = d.system.heave(tt)
    v1 = np.gradient(run.state[:, 8], t)[sel] + a      # ṽ1: z̈ (z down) beyond the −a
    p = d.system.p

    def residual(fns, heave):
        out = []
        for i in range(tt.size):
            pp = np.r_[p, a[i]] if heave else p
            _, k2, k3, rho = _terms(fns, st[i, 0], st[i, 6], pp)
            out.append(k2 @ zz[i, 1:5] + k3 @ zz[i, 5:9] + rho[0] * v1[i])
        return float(np.max(np.abs(i_dot - np.array(out))))

    fam = s.control.family
    heave_res, still_res = residual(heave_functions(fam), True), residual(functions(fam), False)
    assert float(np.max(np.abs(i_dot))) > 0.02              # the test has something to fit
    assert heave_res < 1e-4
    assert heave_res < 0.02 * still_res


def test_the_design_on_a_heaving_deck_is_the_heave_frames_lqr():
    """The design solves (21) for A(t), B(t) in the heave frame: its closed loop's Floquet
    multipliers, integrated independently on that system, are the solver's; the still
    deck's gains on the same system give others."""
    s = _heaving()
    d = pipeline.design(s, use_cache=False)
    assert d.system.heave is not None
    t = np.linspace(0.0, 5.0, 13)
    a = d.system.heave(t)
    np.testing.assert_allclose(a, -0.5 * (2 * np.pi / 5) ** 2 * np.sin(2 * np.pi * t / 5),
                               atol=1e-12)
    still = pipeline.design(s.with_values("platform.amplitude_z", 0.0), use_cache=False)
    r = G / (G + a)
    np.testing.assert_allclose(d.system.V(t)[:, 0, 0], r * still.system.V(t)[:, 0, 0],
                               rtol=1e-12, atol=1e-16)
    mu = closed_loop_multipliers(d.system, d.riccati.gain)
    np.testing.assert_allclose(np.sort(np.abs(mu)), np.sort(np.abs(d.riccati.multipliers)),
                               rtol=1e-5, atol=1e-9)
    mu_still = closed_loop_multipliers(d.system, still.riccati.gain)
    # the loop contracts by ~2e-6 a period either way; the still deck's gains by 5 % less
    worst, worst_still = np.max(np.abs(mu)), np.max(np.abs(mu_still))
    assert worst < 1e-5 and worst_still < 1e-5
    assert abs(worst_still - worst) > 0.02 * worst


def test_a_sea_deck_and_a_still_deck_keep_the_still_design():
    assert pipeline.design_heave(ov.presets.get("paper-case1")) is None
    assert pipeline.design_heave(ov.presets.get("ship-deck-ss3")) is None
    sea = ov.presets.get("ship-deck-ss3").with_values("platform.amplitude_z", 0.05)
    calm = sea.with_values("sea.enabled", False)
    assert pipeline.design_heave(sea) is None and pipeline.design_heave(calm) is not None
    assert pipeline.design_key(sea) != pipeline.design_key(calm)
    assert pipeline.design(sea).system.heave is None


def test_the_design_familys_nodes_scale_the_heave_with_the_amplitude():
    """The drift scales every amplitude together, so a node (T, A) of the design family
    on an estimated plate carries the heave scaled by A/A_λ."""
    p = ov.presets.get("heaving-deck").platform
    p = p.__class__(**{**p.__dict__, "harmonics_z": ((2, 0.05, 0.3),)})
    node = estimation.scaled_platform(p, 4.0, 0.4)
    assert (node.period, node.amplitude) == (4.0, 0.4)
    assert node.amplitude_z == pytest.approx(0.3 * 0.4 / 0.5, rel=1e-15)
    assert node.harmonics_z == ((2, pytest.approx(0.05 * 0.8), 0.3),)
    assert node.period_rate == 0.0 and node.amplitude_rate == 0.0


def test_a_heaving_system_without_the_heave_functions_is_refused():
    """The heave frame's p has a fourth entry per time, which the still deck's terms would
    ignore: a silent still design. The system refuses the mismatch either way."""
    s = _heaving()
    d = pipeline.design(s)
    fam = s.control.family
    with pytest.raises(ValueError, match="heave_functions"):
        TransverseSystem(functions(fam), d.system.p, d.orbit, heave=d.system.heave)
    with pytest.raises(ValueError, match=r"a still one constraints\.functions"):
        TransverseSystem(heave_functions(fam), d.system.p, d.orbit)


def test_a_family_node_is_a_design_not_a_run_so_its_scaled_heave_is_not_refused():
    """0.7 m of heave over a 0.75 m landing altitude is a valid deck; the design family's
    largest node scales that heave by ~1.2, which the task's clearance would refuse in a
    scenario. The node is only designed, so the estimated run goes on, and its gains are
    those of the scaled heave."""
    s = (ov.presets.get("heaving-deck").with_values("estimation.enabled", True)
         .with_values("platform.amplitude_z", 0.7).with_values("task.duration", 10.0))
    assert ov.run(s).status == "ok"
    _, amps = estimation.family_grid(s)
    top = estimation._node(s, estimation.scaled_platform(s.platform, s.platform.period,
                                                          float(amps[-1])))
    assert top.platform.amplitude_z == pytest.approx(0.7 * amps[-1] / 0.5)
    with pytest.raises(ov.ScenarioError, match="landing_altitude"):
        s.replace(platform=top.platform)
    d = pipeline.design(top)
    t = np.linspace(0.0, 5.0, 7)
    np.testing.assert_allclose(d.system.heave(t), -top.platform.amplitude_z * (
        2 * np.pi / 5) ** 2 * np.sin(2 * np.pi * t / 5), atol=1e-12)
