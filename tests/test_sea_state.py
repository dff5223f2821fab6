"""The sea state: spectra, the vessels' RAOs and the deck motion against closed forms."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest

from orbitland_viz import sea_state, vessels, wave_spectra
from orbitland_viz.physics import G
from orbitland_viz.scenario import Scenario, ScenarioError
from orbitland_viz.sea_state import Sea

# --- spectra -----------------------------------------------------------------------------

CASES = [(0.88, 7.5), (1.88, 8.8), (3.0, 11.0)]


def _log_grid(wp: float) -> np.ndarray:
    return np.geomspace(0.25 * wp, 60.0 * wp, 400_001)


@pytest.mark.parametrize(("hs", "tp"), CASES)
def test_pierson_moskowitz_cumulative_energy_is_its_closed_form(hs, tp):
    """∫_0^ω S_PM = Hs²/16 · exp(−5/4 (ωp/ω)⁴): integrate numerically between two ω."""
    wp = 2 * math.pi / tp
    w = _log_grid(wp)
    s = wave_spectra.pierson_moskowitz(w, hs, tp)
    cum = hs**2 / 16 * np.exp(-1.25 * (wp / w) ** 4)
    for a, b in ((0.5, 1.0), (1.0, 2.0), (0.6, 6.0)):
        sel = (w >= a * wp) & (w <= b * wp)
        num = np.trapezoid(s[sel], w[sel])
        assert num == pytest.approx(cum[sel][-1] - cum[sel][0], rel=1e-6)
    # and the closed form of the density: A ω⁻⁵ exp(−B ω⁻⁴), A = 5/16 Hs² ωp⁴, B = 5/4 ωp⁴
    x = np.array([0.3, 0.7, 1.0, 1.9, 4.0])
    a_, b_ = 5 / 16 * hs**2 * wp**4, 1.25 * wp**4
    np.testing.assert_allclose(wave_spectra.pierson_moskowitz(x, hs, tp),
                               a_ / x**5 * np.exp(-b_ / x**4), rtol=1e-12)


@pytest.mark.parametrize(("name", "gamma"), [("pierson-moskowitz", 3.3), ("jonswap", 1.0),
                                             ("jonswap", 2.0), ("jonswap", 3.3),
                                             ("jonswap", 7.0)])
@pytest.mark.parametrize(("hs", "tp"), CASES)
def test_m0_is_hs_squared_over_16(name, gamma, hs, tp):
    wp = 2 * math.pi / tp
    w = _log_grid(wp)
    m0 = np.trapezoid(wave_spectra.spectrum(name, w, hs, tp, gamma), w)
    # outside the grid PM-like tails hold exp(−5/4·4⁴) below and 1 − exp(−5/4/60⁴) above
    assert m0 == pytest.approx(hs**2 / 16, rel=1e-6)


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 7.0])
def test_the_peak_is_at_two_pi_over_tp(gamma):
    tp = 8.8
    wp = 2 * math.pi / tp
    w = np.linspace(0.5 * wp, 2 * wp, 300_001)
    for name in wave_spectra.SPECTRA:
        s = wave_spectra.spectrum(name, w, 1.88, tp, gamma)
        assert abs(w[np.argmax(s)] - wp) <= w[1] - w[0]
    # at ωp the peak shape is γ: S_J(ωp) / S_PM(ωp) = γ / C(γ)
    ratio = wave_spectra.jonswap(wp, 1.0, tp, gamma) / wave_spectra.pierson_moskowitz(
        wp, 1.0, tp)
    assert ratio == pytest.approx(gamma / wave_spectra.jonswap_normalization(gamma), rel=1e-12)


def test_jonswap_normalization_agrees_with_dnv_and_is_one_for_pm():
    """DNV-RP-C205's 1 − 0.287 ln γ approximates 1/C(γ) to within 2 % for 1 ≤ γ ≤ 7."""
    for gamma in (1.5, 2.0, 3.3, 5.0, 7.0):
        approx = 1 - 0.287 * math.log(gamma)
        assert 1 / wave_spectra.jonswap_normalization(gamma) == pytest.approx(approx, rel=0.02)
    w = np.linspace(0.1, 5.0, 101)
    np.testing.assert_array_equal(wave_spectra.jonswap(w, 1.2, 9.0, 1.0),
                                  wave_spectra.pierson_moskowitz(w, 1.2, 9.0))
    with pytest.raises(ValueError, match="unknown spectrum"):
        wave_spectra.spectrum("bretschneider", w, 1.0, 8.0)


# --- RAOs --------------------------------------------------------------------------------

VESSELS = [vessels.get(n) for n in vessels.names()]
HEADINGS = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0]


@pytest.mark.parametrize("vessel", VESSELS, ids=lambda v: v.name)
@pytest.mark.parametrize("heading", HEADINGS)
def test_long_waves_the_hull_follows_the_water(vessel, heading):
    """ω → 0: heave → 1, roll → k sin μ and pitch → k cos μ (the wave slope), surge and
    sway → the particle motion cos μ, sin μ; and the pad rides the surface at its place:
    deck heave − heave at G → −ik(x_d cos μ + y_d sin μ), the surface's phase at the pad."""
    w = np.array([1e-3, 0.02])
    k = w**2 / G
    mu = math.radians(heading)
    r = vessels.rao(vessel, w, heading)
    assert abs(r.heave[0] - 1) < 1e-3
    assert np.abs(r.roll / k)[1] == pytest.approx(abs(math.sin(mu)), abs=1e-3)
    assert np.abs(r.pitch / k)[1] == pytest.approx(abs(math.cos(mu)), abs=1e-3)
    assert np.abs(r.surge)[1] == pytest.approx(abs(math.cos(mu)), abs=1e-3)
    assert np.abs(r.sway)[1] == pytest.approx(abs(math.sin(mu)), abs=1e-3)
    # the pad moved off the centreline too, so the roll lever's sign is checked as well
    for pad_y in (vessel.pad_y, 3.0):
        at_g = dataclasses.replace(vessel, pad_x=0.0, pad_y=0.0, depth=vessel.kg)
        pad = dataclasses.replace(vessel, pad_y=pad_y)
        lever = vessels.rao(pad, w, heading).heave - vessels.rao(at_g, w, heading).heave
        phase = -1j * k * (vessel.pad_x * math.cos(mu) + pad_y * math.sin(mu))
        # to O(ω): the pitch and roll oscillators' damping adds 2ζ ω/ω_j ≈ 0.4 % here
        assert abs(lever[1] - phase[1]) <= 0.01 * abs(phase[1]) + 1e-15


@pytest.mark.parametrize("vessel", VESSELS, ids=lambda v: v.name)
@pytest.mark.parametrize("heading", HEADINGS)
def test_short_waves_move_nothing(vessel, heading):
    w = np.linspace(10.0, 30.0, 201)  # waves of 0.6 m and shorter
    r = vessels.rao(vessel, w, heading)
    for name, h in zip(sea_state.MOTION_NAMES, r, strict=True):
        assert np.all(np.abs(h) < 2e-3), name


@pytest.mark.parametrize("vessel", VESSELS, ids=lambda v: v.name)
def test_resonance_at_the_natural_periods(vessel):
    """At ω_j the response is in quadrature with its quasi-static excitation: heave lags
    the wave by 90° in beam seas; roll is ±90° from the slope −i k sin μ and pitch from
    i k cos μ (the sign is the excitation's, whose length attenuation changes sign in
    short waves). Roll, lightly damped, peaks within 5 % of ω_4 at over 5× the slope."""
    w3, w4, w5 = vessel.natural_frequencies
    beam = vessels.rao(vessel, np.array([w3, w4]), 90.0)
    head = vessels.rao(vessel, np.array([w5]), 180.0)
    assert np.angle(beam.heave[0]) == pytest.approx(-math.pi / 2, abs=1e-9)
    assert abs(np.angle(beam.roll[1] / -1j)) == pytest.approx(math.pi / 2, abs=1e-9)
    assert abs(np.angle(head.pitch[0] / 1j)) == pytest.approx(math.pi / 2, abs=1e-9)
    # a tenth off resonance the quadrature is gone (the phase is not 90° by construction)
    off = vessels.rao(vessel, np.array([0.9 * w3]), 90.0)
    assert abs(abs(np.angle(off.heave[0])) - math.pi / 2) > 0.05
    w = np.linspace(0.5 * w4, 1.5 * w4, 20_001)
    roll = np.abs(vessels.rao(vessel, w, 90.0).roll)
    assert abs(w[np.argmax(roll)] / w4 - 1) < 0.05
    assert roll.max() > 5 * w4**2 / G
    # well below resonance the response is quasi-static: within 5 % of the slope
    low = vessels.rao(vessel, np.array([0.2 * w4]), 90.0).roll[0]
    assert abs(low) == pytest.approx((0.2 * w4) ** 2 / G, rel=0.06)


@pytest.mark.parametrize("vessel", VESSELS, ids=lambda v: v.name)
def test_beam_seas_roll_and_head_seas_pitch(vessel):
    w = np.linspace(0.3, 3.0, 50)
    beam = vessels.rao(vessel, w, 90.0)
    head = vessels.rao(vessel, w, 180.0)
    assert np.abs(beam.pitch).max() < 1e-12 and np.abs(beam.roll).max() > 0.02
    assert np.abs(head.roll).max() < 1e-12 and np.abs(head.pitch).max() > 0.02
    assert np.abs(head.sway).max() < 1e-12 and np.abs(beam.surge).max() < 1e-12
    # following seas mirror head seas (a fore-aft symmetric box at zero speed)
    follow = vessels.rao(vessel, w, 0.0)
    np.testing.assert_allclose(np.abs(follow.pitch), np.abs(head.pitch), rtol=1e-12)


@pytest.mark.parametrize("heading", [150.0, 120.0])
def test_the_excitation_is_the_pressure_on_the_box_bottom(heading):
    """Heave, roll and pitch at the centre of gravity against the Froude-Krylov force and
    moments of the incident pressure ρ g a e^{−kT} e^{−ik(x cos μ + y sin μ)} on the bottom,
    integrated numerically and divided by the hydrostatic stiffness (ρ g L B, ρ g ∇ GM_T
    taken as ρ g L B³/12 for the effective slope, ρ g B L³/12), times each oscillator."""
    v = dataclasses.replace(vessels.get("patrol-30"), pad_x=0.0, pad_y=0.0, depth=2.7)
    w = np.array([0.8, 1.4, 2.2])
    k = w**2 / G
    mu = math.radians(heading)
    x = np.linspace(-v.length / 2, v.length / 2, 4001)
    y = np.linspace(-v.beam / 2, v.beam / 2, 801)
    r = vessels.rao(v, w, heading)
    for i, (wi, ki) in enumerate(zip(w, k, strict=True)):
        ex = np.exp(-1j * ki * x * math.cos(mu))
        ey = np.exp(-1j * ki * y * math.sin(mu))
        depth = math.exp(-ki * v.draft)
        f3 = depth * np.trapezoid(ex, x) * np.trapezoid(ey, y) / (v.length * v.beam)
        m4 = depth * np.trapezoid(ex, x) * np.trapezoid(y * ey, y) / (
            v.length * v.beam**3 / 12)
        m5 = -depth * np.trapezoid(x * ex, x) * np.trapezoid(ey, y) / (
            v.beam * v.length**3 / 12)
        osc = [1 / (1 - (wi / wn) ** 2 + 2j * z * wi / wn) for wn, z in zip(
            v.natural_frequencies, (v.damping_heave, v.damping_roll, v.damping_pitch),
            strict=True)]
        assert abs(r.heave[i] - f3 * osc[0]) < 1e-5 * abs(r.heave[i])
        assert abs(r.roll[i] - m4 * osc[1]) < 1e-5 * abs(r.roll[i])
        assert abs(r.pitch[i] - m5 * osc[2]) < 1e-5 * abs(r.pitch[i])


def test_the_pad_moves_with_the_rigid_hull():
    """Deck point = centre of gravity + (φ, θ, 0) × (x_d, y_d, z_d): moving the pad changes
    heave by y_d φ − x_d θ, surge by z_d θ and sway by −z_d φ, nothing else."""
    v = vessels.get("osv-60")
    w = np.linspace(0.3, 2.0, 40)
    at_g = dataclasses.replace(v, pad_x=0.0, pad_y=0.0, depth=v.kg)
    moved = dataclasses.replace(v, pad_x=-12.0, pad_y=2.5, depth=v.kg + 4.0)
    a, b = vessels.rao(at_g, w, 135.0), vessels.rao(moved, w, 135.0)
    np.testing.assert_allclose(b.heave - a.heave, 2.5 * a.roll + 12.0 * a.pitch, atol=1e-14)
    np.testing.assert_allclose(b.surge - a.surge, 4.0 * a.pitch, atol=1e-14)
    np.testing.assert_allclose(b.sway - a.sway, -4.0 * a.roll, atol=1e-14)
    np.testing.assert_array_equal(b.roll, a.roll)


def test_the_catalogue_refuses_unknown_names():
    assert set(vessels.names()) == {"patrol-30", "osv-60"}
    with pytest.raises(KeyError, match="patrol-30"):
        vessels.get("frigate")


# --- the group -----------------------------------------------------------------------------

def test_the_group_is_off_by_default_and_round_trips():
    s = Scenario()
    assert s.sea == Sea() and not s.sea.enabled
    d = s.to_dict()["sea"]
    assert d["vessel"] == "patrol-30" and d["spectrum"] == "jonswap"
    t = Scenario.from_dict({"sea": {"enabled": True, "heading": 150.0, "vessel": "osv-60"}})
    assert Scenario.from_dict(t.to_dict()) == t and t.sea.vessel == "osv-60"


def test_steep_seas_are_refused_naming_the_height():
    """2π Hs / (g Tp²) ≤ 1/15: at Tp = 4 s, Hs ≤ 1.66 m."""
    hs_max = G * 16 / (2 * math.pi * 15)
    Sea(significant_height=hs_max * (1 - 1e-9), peak_period=4.0)
    with pytest.raises(ScenarioError) as err:
        Sea(significant_height=hs_max * (1 + 1e-6), peak_period=4.0)
    assert err.value.path == "sea.significant_height" and "1/15" in str(err.value)


# --- the deck motion ---------------------------------------------------------------------

def test_one_component_is_the_closed_form_sine():
    sea = Sea(enabled=True, n_components=1, seed=7, heading=120.0)
    comp = sea_state.wave_components(sea)
    w, a, eps = comp.omega[0], comp.amplitude[0], comp.phase[0]
    assert 0.5 * sea.peak_frequency <= w <= 6 * sea.peak_frequency
    assert a == pytest.approx(math.sqrt(2 * sea.spectral_density(w) * comp.bin_width))
    h = vessels.rao(vessels.get(sea.vessel), np.array([w]), sea.heading)
    t = np.linspace(0.0, 30.0, 3001)
    m = sea_state.deck_motion(sea, t)
    for j, name in enumerate(sea_state.MOTION_NAMES):
        hj = sea_state.TO_DECK_FRAME[j] * h[j][0]
        amp, arg = a * abs(hj), eps + np.angle(hj)
        np.testing.assert_allclose(getattr(m, name), amp * np.cos(w * t + arg),
                                   atol=1e-12 * max(amp, 1e-3))
        np.testing.assert_allclose(getattr(m, f"{name}_rate"), -amp * w * np.sin(w * t + arg),
                                   atol=1e-12 * max(amp, 1e-3))
        np.testing.assert_allclose(getattr(m, f"{name}_acceleration"),
                                   -amp * w**2 * np.cos(w * t + arg),
                                   atol=1e-12 * max(amp, 1e-3))
    np.testing.assert_allclose(sea_state.wave_elevation(sea, t), a * np.cos(w * t + eps),
                               atol=1e-12)


def test_the_deck_motion_is_in_the_decks_frame():
    """SeaMotion's signs are the periodic deck's (docs/deck.md §1; bow along +x, y to
    starboard): in long waves pitch (bow up) is the surface's slope ∂η/∂x, roll (port
    side, −y, up) is −∂η/∂y, sway is the particle motion to starboard, surge forward."""
    sea = Sea(enabled=True, significant_height=0.5, peak_period=25.0, heading=135.0)
    comp = sea_state.wave_components(sea)
    omega, c = sea_state.response_coefficients(sea)
    long = omega < 0.2                      # ω/ω_j < 0.2 for every mode of the patrol boat
    assert long.sum() >= 3
    wave = (comp.amplitude * np.exp(1j * comp.phase))[long]
    k = omega[long] ** 2 / G
    mu = math.radians(135.0)
    # η = Re a e^{i(ωt + ε − k(x cos μ + y_s sin μ))} with y_s the seakeeping (port) axis;
    # the deck's y is starboard, y = −y_s
    slope_x = -1j * k * math.cos(mu) * wave
    slope_y = 1j * k * math.sin(mu) * wave
    surge, sway, _, roll, pitch = (c[j][long] for j in range(5))
    np.testing.assert_allclose(pitch, slope_x, rtol=0.05)
    np.testing.assert_allclose(roll, -slope_y, rtol=0.05)
    np.testing.assert_allclose(surge, -1j * math.cos(mu) * wave, rtol=0.05)
    np.testing.assert_allclose(sway, 1j * math.sin(mu) * wave, rtol=0.05)


def test_the_fast_grid_evaluation_is_the_plain_sum():
    """The block factorization on a uniform grid (with a ragged last block) against the
    sum written out, and against the path for irregular times."""
    sea = Sea(enabled=True, seed=3, heading=150.0, n_components=64)
    t = 2.5 + 0.01 * np.arange(1_000)
    omega, c = sea_state.response_coefficients(sea)
    direct = (c[:, None, :] * np.exp(1j * omega[None, None, :] * t[None, :, None])).sum(-1).real
    fast = sea_state.deck_motion(sea, t)
    for j, name in enumerate(sea_state.MOTION_NAMES):
        np.testing.assert_allclose(getattr(fast, name), direct[j], atol=1e-12)
    irregular = t + 1e-4 * np.sin(np.arange(t.size))
    slow = sea_state.deck_motion(sea, irregular)
    direct = (c[2][None, :] * np.exp(1j * omega[None, :] * irregular[:, None])).sum(-1).real
    np.testing.assert_allclose(slow.heave, direct, atol=1e-12)
    assert sea_state.deck_motion(sea, 4.0).heave.shape == ()


@pytest.mark.parametrize("vessel", vessels.names())
def test_derivatives_match_finite_differences(vessel):
    sea = Sea(enabled=True, significant_height=1.88, peak_period=8.8, heading=135.0,
              vessel=vessel, seed=11)
    h = 1e-3
    t = np.arange(0.0, 40.0 + h / 2, h)
    m = sea_state.deck_motion(sea, t)
    for name in sea_state.MOTION_NAMES:
        x, v, a = getattr(m, name), getattr(m, f"{name}_rate"), getattr(m, f"{name}_acceleration")
        fd_v = (x[2:] - x[:-2]) / (2 * h)
        fd_a = (v[2:] - v[:-2]) / (2 * h)
        # central differences err by h²/6 · x''' ~ 1e-7 of the rate's scale here
        assert np.abs(fd_v - v[1:-1]).max() < 1e-5 * np.abs(v).max(), name
        assert np.abs(fd_a - a[1:-1]).max() < 1e-5 * np.abs(a).max(), name


def test_a_seed_is_one_sea():
    t = np.linspace(0.0, 60.0, 6001)
    a = sea_state.deck_motion(Sea(enabled=True, seed=5, heading=150.0), t)
    b = sea_state.deck_motion(Sea(enabled=True, seed=5, heading=150.0), t)
    c = sea_state.deck_motion(Sea(enabled=True, seed=6, heading=150.0), t)
    for name in a._fields:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert np.abs(a.heave - c.heave).max() > 0.5 * np.std(a.heave)
    # and the record does not repeat: no lag in (20, 600) s brings it back
    long_t = np.arange(0.0, 1200.0, 0.5)
    x = sea_state.deck_motion(Sea(enabled=True, seed=5), long_t).heave
    lags = np.arange(40, 1200)
    rms = np.array([np.sqrt(np.mean((x[lag:] - x[:-lag]) ** 2)) for lag in lags])
    assert rms.min() > 0.5 * np.std(x)


@pytest.mark.parametrize("vessel", vessels.names())
def test_the_variance_is_the_response_spectrum_integral(vessel):
    """Var = ∫ |H|² S dω: over a long record each seed's variance is its discrete sum
    Σ a_i²|H_i|²/2 (within 1 %), a stratified estimate of the integral (within 8 %:
    roll's narrow resonance holds only a few components), and the mean over seeds is the
    integral within 2 %."""
    t = np.arange(0.0, 14_400.0, 0.5)  # 2 Hz: above twice the band's top 6 ωp = 5 rad/s
    ratios = []
    for seed in range(8):
        sea = Sea(enabled=True, seed=seed, heading=150.0, vessel=vessel)
        m = sea_state.deck_motion(sea, t)
        w = np.linspace(0.5 * sea.peak_frequency, 6 * sea.peak_frequency, 100_001)
        r = vessels.rao(vessels.get(vessel), w, sea.heading)
        _, c = sea_state.response_coefficients(sea)
        row = []
        for j, name in enumerate(sea_state.MOTION_NAMES):
            integral = np.trapezoid(np.abs(r[j]) ** 2 * sea.spectral_density(w), w)
            var = np.var(getattr(m, name))
            assert var == pytest.approx(np.sum(np.abs(c[j]) ** 2) / 2, rel=0.01), name
            row.append(var / integral)
        ratios.append(row)
    ratios = np.array(ratios)
    assert np.all(np.abs(ratios - 1) < 0.08), ratios
    assert np.all(np.abs(ratios.mean(axis=0) - 1) < 0.02), ratios.mean(axis=0)


def test_sixty_seconds_at_one_kilohertz_is_fast():
    """60 001 samples of all 15 series with 256 components: ~0.06 s on the 2-core CI
    machine (best of three); the bound leaves room for a loaded machine."""
    sea = Sea(enabled=True)
    t = np.arange(60_001) * 1e-3
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        sea_state.deck_motion(sea, t)
        best = min(best, time.perf_counter() - t0)
    assert best < 0.5, best


def test_the_docs_catalogue_is_the_code():
    """docs/deck.md's table of the vessels gives their natural periods and displacement
    as the code computes them (to the digits shown)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "deck.md").read_text("utf-8")
    for name in vessels.names():
        v = vessels.get(name)
        row = next(line for line in text.splitlines() if line.startswith(f"| `{name}`:"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[4] == f"{v.displacement:.0f}", row
        assert cells[5] == ", ".join(f"{p:.2f}" for p in v.natural_periods), row
