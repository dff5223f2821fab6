"""Every preset runs, and what its lesson says is true of its run.

Each lesson quotes figures (a touchdown time, an offset, a multiplier) and claims (it
flips, it lands, it misses). The tests below compute each figure from the run, format it
at the rounding the text uses and look for it in the text, so a change that moves a
figure fails here, naming the preset and the figure. The runs are made once per module
(~0.1-1 s each with the design cache warm).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import estimation, presets
from orbitland_viz.scenario import Scenario

TEACHING = ("paper-far-start", "phase-locked-far-start", "printed-kappa2", "lateral-noise",
            "sideways-plate", "drifting-plate-estimated", "wave-shaped-plate",
            "wave-shaped-plate-estimated", "gusty-wind-observer", "rigid-body", "heaving-deck",
            "ship-deck-ss3", "ship-deck-ss4")
TABS = ("Plots", "Phase", "Design", "Touchdown", "Basin", "Robustness", "Share")


@pytest.fixture(scope="module")
def runs():
    """``runs(name, **changes)``: the run of preset ``name`` with ``changes`` (dotted paths
    written with "__"), made once per module."""
    cache: dict = {}

    def get(name: str, **changes) -> ov.Run:
        key = (name, tuple(sorted(changes.items())))
        if key not in cache:
            s = presets.get(name)
            for path, value in changes.items():
                s = s.with_values(path.replace("__", "."), value)
            cache[key] = ov.run(s)
        return cache[key]
    return get


def quotes(name: str, *figures: str) -> None:
    text = presets.describe(name)
    missing = [f for f in figures if f not in text]
    assert not missing, f"{name}: the lesson does not state {missing} (the run gives them)"


def cm(v: float) -> str:
    return f"{100 * abs(v):.1f} cm"


def offset(run: ov.Run) -> float:
    td = run.metrics.touchdown
    return float(np.hypot(td.offset_x, td.offset_y))


def landed(run: ov.Run) -> ov.Run:
    td = run.metrics.touchdown
    assert run.status == "ok" and td is not None and td.landed, run.metrics.verdict
    return run


def test_the_names_are_the_ones_scripts_rely_on():
    assert presets.names()[:2] == ["paper-case1", "paper-case2"]
    assert set(TEACHING) <= set(presets.names())


@pytest.mark.parametrize("name", presets.names())
def test_every_lesson_is_2_to_4_sentences_naming_where_to_look(name):
    text = presets.describe(name)
    sentences = re.split(r"(?<=[.!?])\s+(?=[A-Z(])", text)
    assert 2 <= len(sentences) <= 4, (name, len(sentences), sentences)
    assert any(tab in text for tab in TABS), name
    assert re.search(r"\d", text), f"{name}: the lesson quotes no number"
    assert isinstance(presets.get(name), Scenario) and presets.title(name)


def test_an_unknown_preset_is_refused_with_the_names():
    with pytest.raises(ov.ScenarioError) as err:
        presets.describe("paper-case3")
    assert "paper-case3" in str(err.value) and "rigid-body" in str(err.value)


def test_paper_case1(runs):
    r = landed(runs("paper-case1"))
    m, td = r.metrics, r.metrics.touchdown
    assert m.convergence_time < 2.0                       # "settle in under 2 s"
    assert round(1000 * m.ramp_altitude_error) == 5      # "5 mm above its plan"
    task = r.scenario.task
    ramp = (r.t > task.ramp_start + 5) & (r.t < task.ramp_end)
    assert round(1000 * float(np.mean(r.zeta[ramp, 1]))) == -5   # "y1 ... about -5 mm"
    quotes("paper-case1", "about -5 mm", "5 mm above")
    quotes("paper-case1", f"t = {td.time:.2f} s", cm(offset(r)), f"{td.phase_error_deg:.1f}°")


def test_paper_case2(runs):
    r = landed(runs("paper-case2"))
    td = r.metrics.touchdown
    quotes("paper-case2", f"t = {td.time:.2f} s", cm(offset(r)), cm(td.offset_y))


def test_paper_far_start_flips(runs):
    r = runs("paper-far-start")
    assert r.status == "flipped" and r.metrics.convergence_time is None
    when = re.search(r"at t = ([\d.]+) s", r.reason).group(1)
    quotes("paper-far-start", "rolled past 80°", f"t = {when} s")
    y2 = r.zeta[:, 2]
    early = r.t <= 0.5
    k = int(np.argmax(y2[early]))
    quotes("paper-far-start", f"near t = {r.t[k]:.1f} s to read its first peak, "
           f"{y2[k]:.2f} rad")
    assert np.abs(r.zeta[-1, 1:3]).min() > 1e6            # "y1 and y2 jump past 10⁶"
    assert np.all(np.abs(r.zeta[r.t < r.t[-1] - 0.01, 1:3]) < 1e6)   # "in the last ms"
    alt = -r.state[r.t < r.t[-1] - 0.01, 2]               # before the last samples
    low = int(np.argmin(alt))
    quotes("paper-far-start", f"to {alt[low]:.2f} m, climbs to {alt[low:].max():.1f} m")
    assert alt[low] < r.scenario.task.landing_altitude   # "past the plate"
    s = r.scenario.initial_state
    quotes("paper-far-start", f"x(0) = {s.x:g} m", f"ẋ(0) = {s.xdot:g} m/s")


def test_phase_locked_far_start_lands_from_the_same_start(runs):
    r = landed(runs("phase-locked-far-start"))
    far = runs("paper-far-start").scenario
    assert r.scenario.initial_state == far.initial_state
    assert r.scenario == far.with_values("control.landing", "phase-locked")
    td = r.metrics.touchdown
    assert abs(td.phase_error_deg) < 0.1 and r.metrics.convergence_time is not None
    quotes("phase-locked-far-start", f"t = {td.time:.2f} s", cm(offset(r)))


def test_printed_kappa2(runs):
    r = landed(runs("printed-kappa2"))
    d, base = r.design.diagnostics, runs("paper-case1")
    derived = base.design.diagnostics["max_abs_multiplier"]
    ratio = d["plant_max_abs_multiplier"] / derived
    quotes("printed-kappa2", f"{d['max_abs_multiplier']:.2e}",
           f"{d['plant_max_abs_multiplier']:.2e}", f"{derived:.2e}", f"{ratio:.0f} times",
           cm(offset(r)), f"{r.metrics.touchdown.phase_error_deg:.1f}°",
           f"against {cm(offset(base))}")


def test_lateral_noise(runs):
    r, open_y = landed(runs("lateral-noise")), landed(runs("paper-case2"))
    assert r.scenario == open_y.scenario.with_values("control.lateral", "stabilized")
    y, y_open = r.metrics.touchdown.offset_y, open_y.metrics.touchdown.offset_y
    # as the Touchdown tab shows them (cm, signed) and in mm
    quotes("lateral-noise", f"offset y is {100 * y:+.1f} cm ({1000 * abs(y):.1f} mm)",
           f"against {100 * y_open:+.1f} cm ({1000 * abs(y_open):.1f} mm)")


def test_sideways_plate(runs):
    r = landed(runs("sideways-plate"))
    ignored = landed(runs("sideways-plate", control__lateral="ignored"))
    assert np.max(np.abs(ignored.state[:, 1])) < 1e-6    # "stays on y = 0"
    # ... so its offset is the plate's lateral position then
    td = ignored.metrics.touchdown
    p = ignored.scenario.platform
    assert td.offset_y == pytest.approx(-p.amplitude_y * np.sin(p.omega * td.time + p.phase_y),
                                        abs=1e-6)
    # y follows λ_y* once converged (the chart): within 1 cm over the last 30 s of flight
    late = (r.t > 15) & (r.t < r.metrics.touchdown.time)
    assert np.max(np.abs(r.state[late, 1] - r.platform_y[late])) < 0.01
    quotes("sideways-plate", f"{p.amplitude_y:g} sin(ωt + {p.phase_y:g})", cm(offset(r)),
           f"lands {cm(offset(ignored))}")


def test_drifting_plate_estimated(runs):
    r = landed(runs("drifting-plate-estimated"))
    blind = runs("drifting-plate-estimated", estimation__enabled=False)
    td = blind.metrics.touchdown
    assert td is not None and not td.landed
    err = estimation.errors(r.scenario, r.t,
                            estimation.belief(r.scenario, r.t, r.platform_estimate))[:, 1]
    at2 = int(np.searchsorted(r.t, 2.0))
    p = r.scenario.platform
    quotes("drifting-plate-estimated", f"{p.period_rate:g} s/s",
           f"{1000 * p.amplitude_rate:g} mm/s",
           f"{100 * r.scenario.estimation.initial_period_error:g} %",
           f"{abs(err[0]):.2f} s off at t = 0", f"within {abs(err[at2]):.2f} s",
           cm(offset(r)),
           f"T off by {1000 * r.metrics.estimation.period_at_touchdown:+.2f} ms",
           f"misses by {100 * td.missed_by:.1f} cm")


def test_wave_shaped_plate(runs):
    r = landed(runs("wave-shaped-plate"))
    d = r.design.diagnostics
    assert not d["symmetric"]                              # "not symmetric in time"
    (k, a, ph), = r.scenario.platform.harmonics
    p = r.scenario.platform
    assert p.phase == pytest.approx(np.pi / 4)
    quotes("wave-shaped-plate", f"{p.amplitude:g} sin(ωt + π/4) + {a:g} sin({k}ωt + {ph:g})",
           f"|λ_orbit − λ*| max = {d['residual_x']:.3f} m",
           f"t = {r.metrics.touchdown.time:.2f} s", cm(offset(r)))


def test_wave_shaped_plate_estimated(runs, monkeypatch):
    """The guess of the shape is the lesson's, and flying the guessed shape unchanged (the
    constraint's offsets dropped, loop.build.flown_constraint) lands where it says."""
    from orbitland_viz.loop import build

    r = landed(runs("wave-shaped-plate-estimated"))
    e = r.scenario.estimation
    assert e.enabled and r.scenario.platform.harmonics == presets.get(
        "wave-shaped-plate").platform.harmonics
    orig = build.flown_constraint

    def guessed(scenario, plate):
        form, series = orig(scenario, plate)
        return form._replace(terms=0), series

    monkeypatch.setattr(build, "flown_constraint", guessed)
    fixed = ov.run(r.scenario)
    assert offset(fixed) > 5 * offset(r)
    quotes("wave-shaped-plate-estimated", f"A_k/A = {e.initial_harmonics_error:g}",
           f"t = {r.metrics.touchdown.time:.2f} s", cm(offset(r)),
           f"land {cm(offset(fixed))} off")


def test_gusty_wind_observer(runs):
    r = landed(runs("gusty-wind-observer"))
    u = r.scenario.uncertainty
    quotes("gusty-wind-observer", f"+{100 * u.mass_error:g} % mass",
           f"+{100 * u.inertia_error:g} % inertia", f"+{100 * u.thrust_gain_error:g} % thrust",
           f"{1000 * u.measurement_delay:g} ms delay", f"{u.wind_mean[0]:g} m/s wind",
           f"{u.wind_gust_intensity:g} m/s gusts",
           f"ω_o = {r.scenario.control.disturbance_observer:g} rad/s", cm(offset(r)))
    off = runs("gusty-wind-observer", control__disturbance_observer=0.0)
    assert off.metrics.touchdown is None                   # "no touchdown"
    assert off.metrics.verdict.startswith("no touchdown")


def test_rigid_body(runs):
    r = landed(runs("rigid-body"))
    assert r.scenario.sim.plant == "rigid_body"
    model = landed(runs("rigid-body", sim__plant="model28"))
    assert abs(offset(r) - offset(model)) < 1e-5           # "within 0.01 mm of model (28)"
    assert np.max(np.abs(r.state - model.state)) > 1e-7    # ... but not identical: (26c) acts
    heavier = landed(runs("rigid-body", uncertainty__inertia_error=0.5))
    s = r.scenario.initial_state
    quotes("rigid-body", f"{s.y:g} m to the side", f"{np.degrees(s.psi):.1f}°",
           cm(offset(r)), f"lands {cm(offset(heavier))}")


def test_orbitland_presets_prints_every_name_title_and_lesson(capsys):
    from orbitland_viz.cli import main

    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    flat = " ".join(out.split())
    for name in presets.names():
        assert f"{name}: {presets.title(name)}" in out
        assert " ".join(presets.describe(name).split()) in flat, name


def test_heaving_deck(runs):
    r = landed(runs("heaving-deck"))
    td = r.metrics.touchdown
    p = r.scenario.platform
    assert (p.amplitude_z, round(np.degrees(p.roll_amplitude), 9),
            round(np.degrees(p.pitch_amplitude), 9)) == (0.3, 3.0, 2.0)
    deck_rate = p.amplitude_z * p.omega * np.cos(p.omega * td.time + p.phase_z)
    assert abs(deck_rate) < 0.01                              # "which is still"
    quotes("heaving-deck", "heaves 0.3 m, rolls 3° and pitches 2°",
           f"t = {td.time:.2f} s", cm(offset(r)), f"sinking {td.rel_vertical_speed:.3f} m/s")
    paper = landed(runs("heaving-deck", control__landing="paper"))
    tp = paper.metrics.touchdown
    rise = p.amplitude_z * p.omega * np.cos(p.omega * tp.time + p.phase_z)
    quotes("heaving-deck", f"t = {tp.time:.2f} s", f"rises at {rise:.2f} m/s")


def _ship_deck_lesson(runs, name: str):
    """The on-arrival baseline's touchdown of a ship-deck preset, the lesson's figures of it
    and of the predicted run checked against them."""
    r = landed(runs(name))
    td = r.metrics.touchdown
    s = r.scenario
    assert s.sea.enabled and s.estimation.enabled and s.control.deck_timing == "predicted"
    assert s.task.plate_size == {"patrol-30": 4.0, "osv-60": 8.0}[s.sea.vessel]
    quotes(name, f"Hs {s.sea.significant_height:g} m", f"{s.sea.peak_period:g} s",
           f"t = {td.time:.2f} s", f"a wait of {td.wait_time:.1f} s",
           f"sinking {td.rel_vertical_speed:.3f} m/s", f"tilted {td.deck_tilt_deg:.1f}°",
           f"{s.control.lock_hold_height:g} m above")
    base = runs(name, control__deck_timing="on-arrival")
    tb = base.metrics.touchdown
    assert tb is not None
    quotes(name, f"t = {tb.time:.2f} s", f"tilted {tb.deck_tilt_deg:.1f}°")
    return tb


def test_ship_deck_ss3(runs):
    tb = _ship_deck_lesson(runs, "ship-deck-ss3")
    assert tb.landed                                  # "the baseline does as well"
    assert runs("ship-deck-ss3").scenario.sea.vessel == "osv-60"


def test_ship_deck_ss4(runs):
    tb = _ship_deck_lesson(runs, "ship-deck-ss4")
    assert tb.hard and not tb.landed                  # "a hard landing"
    assert tb.deck_tilt_deg > runs("ship-deck-ss4").scenario.task.deck_tilt_limit
    assert runs("ship-deck-ss4").scenario.sea.vessel == "patrol-30"
