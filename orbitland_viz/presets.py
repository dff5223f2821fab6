"""Named scenarios: the paper's two case studies of Section V and the teaching demos.

Each preset carries a short lesson (:func:`describe`): what to look at in the dashboard
(which tab, which chart) and what the numbers should be. ``orbitland presets`` prints
them and the dashboard shows the selected one under the preset dropdown.
``tests/test_presets.py`` runs every preset and checks each figure its lesson quotes
against the run, so a change of the controller that moves a figure fails there and the
text is corrected with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .scenario import Scenario, ScenarioError

#: The far start of the two far-start presets: 1 m off the plate's centre line, moving
#: back at 1 m/s. The orbit (34) through the paper's start has |x| ≤ 0.5 m and
#: |ẋ| ≤ 0.63 m/s, so this start is well outside it.
FAR_START = {"initial_state.x": 1.0, "initial_state.xdot": -1.0}
#: The sideways plate: A_y = 0.3 m, ϑ_y = 1 rad, the period of the x motion.
SIDEWAYS = {"platform.amplitude_y": 0.3, "platform.phase_y": 1.0}
#: The drift of docs/estimation.md's acceptance grid, and a 15 % wrong first guess of T.
DRIFT = {"platform.period_rate": 0.01, "platform.amplitude_rate": 0.004}
#: A second harmonic that is not symmetric in time (docs/harmonics.md's table row
#: "A_2 = 0.075 at 0.3 rad"), so the inverse constraint is a least-squares fit.
WAVE = {"platform.harmonics": [[2, 0.075, 0.3]]}
#: docs/robustness.md's target spread, at its upper edges: +10 % mass, +20 % inertia,
#: +5 % thrust gain, 1 m/s wind along x with 0.5 m/s Dryden gusts and a 10 ms delay.
GUSTY = {
    "sim.plant": "rigid_body",
    "uncertainty.mass_error": 0.1,
    "uncertainty.inertia_error": 0.2,
    "uncertainty.thrust_gain_error": 0.05,
    "uncertainty.wind_mean": [1.0, 0.0, 0.0],
    "uncertainty.wind_gust_intensity": 0.5,
    "uncertainty.measurement_delay": 0.01,
}
#: A start 0.3 m to the side with the nose 16° off the plate's axis, y stabilized: the
#: vehicle rolls and pitches together, so the rigid body's gyroscopic term ω × Jω of
#: (26c) is not zero (in case 1 it is, and the two plants coincide to rounding).
ROLL_AND_PITCH = {"control.lateral": "stabilized", "initial_state.y": 0.3,
                  "initial_state.psi": 1.3}


@dataclass(frozen=True)
class Preset:
    """A named scenario: a one-line ``title`` and the ``lesson`` (2-4 sentences)."""

    title: str
    lesson: str
    build: Callable[[], Scenario]


def _with(base: Scenario, values: dict) -> Scenario:
    for path, value in values.items():
        base = base.with_values(path, value)
    return base


def paper_case1() -> Scenario:
    """Case 1: ideal measurements (Fig. 2 and Fig. 3)."""
    return Scenario()


def paper_case2() -> Scenario:
    """Case 2: Gaussian white noise, σ = 1e-2 translational and 1e-3 rotational (Figs. 4-5)."""
    return _with(Scenario(), {"noise.enabled": True, "noise.sigma_translational": 1e-2,
                              "noise.sigma_rotational": 1e-3, "noise.seed": 0})


def paper_far_start() -> Scenario:
    return _with(paper_case1(), FAR_START)


def phase_locked_far_start() -> Scenario:
    return _with(paper_far_start(), {"control.landing": "phase-locked"})


def printed_kappa2() -> Scenario:
    return _with(paper_case1(), {"control.kappa2": "printed"})


def lateral_noise() -> Scenario:
    return _with(paper_case2(), {"control.lateral": "stabilized"})


def sideways_plate() -> Scenario:
    return _with(paper_case1(), {**SIDEWAYS, "control.lateral": "stabilized"})


def drifting_plate_estimated() -> Scenario:
    return _with(paper_case1(), {**DRIFT, "control.landing": "phase-locked",
                                 "estimation.enabled": True,
                                 "estimation.initial_period_error": 0.15})


def wave_shaped_plate() -> Scenario:
    return _with(paper_case1(), {**WAVE, "control.landing": "phase-locked"})


def wave_shaped_plate_estimated() -> Scenario:
    return _with(wave_shaped_plate(), {"estimation.enabled": True,
                                       "estimation.initial_harmonics_error": -0.5})


def gusty_wind_observer() -> Scenario:
    return _with(paper_case1(), {**GUSTY, "control.landing": "phase-locked",
                                 "control.lateral": "stabilized",
                                 "control.disturbance_observer": 30.0})


def heaving_deck() -> Scenario:
    return _with(paper_case1(), {"platform.amplitude_z": 0.3,
                                 "platform.roll_amplitude": math.radians(3.0),
                                 "platform.roll_phase": math.pi / 2,
                                 "platform.pitch_amplitude": math.radians(2.0),
                                 "control.landing": "phase-locked", "task.duration": 90.0})


#: A ship deck in a sea the controller knows only through its measurements (docs/deck.md,
#: "Ship-deck presets"): the x-orbit of the paper at the sea's peak period, the descent
#: from 5 m at about 0.25 m/s, held 0.6 m above the deck until a quiet window comes.
SHIP_DECK = {"sea.enabled": True, "sea.spectrum": "jonswap", "sea.seed": 0,
             "platform.amplitude": 1.0, "platform.phase": 0.0,
             "task.start_altitude": 5.0, "initial_state.z": -5.0, "task.ramp_start": 5.0,
             "task.ramp_end": 17.0, "task.duration": 120.0, "task.deck_tilt_limit": 3.0,
             "control.landing": "phase-locked", "control.lock_hold_height": 0.6,
             "control.lock_tolerance_deg": 10.0, "control.deck_timing": "predicted",
             "estimation.enabled": True}


def _all_at_once(base: Scenario, values: dict) -> Scenario:
    """``base`` with ``values`` set together: the deck's clearance is checked on the whole
    (one field at a time would pass through decks that the start altitude does not clear)."""
    d = base.to_dict()
    for path, value in values.items():
        group, name = path.split(".")
        d[group][name] = value
    return Scenario.from_dict(d)


def ship_deck_ss3() -> Scenario:
    """Bales' North Atlantic sea state 3 on the offshore supply vessel's 8 m pad."""
    return _all_at_once(paper_case1(), {
        **SHIP_DECK, "sea.significant_height": 0.88, "sea.peak_period": 7.5,
        "sea.heading": 150.0, "sea.vessel": "osv-60", "platform.period": 7.5,
        "task.plate_size": 8.0, "task.landing_altitude": 1.5})


def ship_deck_ss4() -> Scenario:
    """Bales' North Atlantic sea state 4 on the patrol boat's 4 m pad."""
    return _all_at_once(paper_case1(), {
        **SHIP_DECK, "sea.significant_height": 1.88, "sea.peak_period": 8.8,
        "sea.heading": 165.0, "sea.vessel": "patrol-30", "platform.period": 8.8,
        "task.plate_size": 4.0, "task.landing_altitude": 2.0,
        "control.deck_quiet_rate": 0.5})


def rigid_body() -> Scenario:
    return _with(paper_case1(), {**ROLL_AND_PITCH, "sim.plant": "rigid_body"})


PRESETS: dict[str, Preset] = {
    "paper-case1": Preset(
        "Paper case 1: ideal measurements (Figs. 2-3)",
        "The paper's first case: ideal measurements, start at x(0) = 0.46 m, "
        "ẋ(0) = 0.31 m/s. In Plots, I and y2 settle in under 2 s and y1 = z − z* holds "
        "at about -5 mm during the ramp, the vehicle 5 mm above its plan (ERRATA 8); the "
        "Phase tab shows the blue trajectory joining the red orbit, as Fig. 3. Touchdown: "
        "landed at t = 44.85 s, 2.1 cm from the plate's centre with a phase error of "
        "-2.8°: orbital stabilization locks onto the orbit, not onto the plate's phase "
        "(ERRATA 12).",
        paper_case1),
    "paper-case2": Preset(
        "Paper case 2: Gaussian measurement noise (Figs. 4-5)",
        "Case 1 with white measurement noise (σ = 1 cm and 1 mrad). The Plots tab's y1 "
        "and y2 charts are noisy but stay small; the lateral y chart shows y drifting "
        "(the paper leaves y open, ERRATA 11). Touchdown: landed at t = 44.87 s, 3.8 cm "
        "from the centre, of which 3.2 cm is the lateral drift.",
        paper_case2),
    "paper-far-start": Preset(
        "The paper's law from a far start: it fails",
        "Case 1 started far outside the orbit, at x(0) = 1 m, ẋ(0) = -1 m/s. The "
        "paper's gain comes from the linearization about the orbit (17), so it is only "
        "local: the status line and the Touchdown tab say the vehicle rolled past 80° at "
        "t = 2.31 s. In the 3D view the vehicle drops past the plate to 0.17 m, climbs to "
        "5.9 m and tumbles away; in Plots, y1 and y2 jump past 10⁶ in the last "
        "milliseconds as the state diverges (hover the Roll error y2 chart near t = 0.4 s "
        "to read its first peak, 0.25 rad), and in the Phase tab the blue trajectory never "
        "joins the red orbit.",
        paper_far_start),
    "phase-locked-far-start": Preset(
        "The same far start, phase-locked: it lands",
        "The start of paper-far-start (x(0) = 1 m, ẋ(0) = -1 m/s) with Options → "
        "landing strategy = phase-locked, which schedules the gain on the vehicle's own "
        "orbital phase and bounds the energy error it feeds back (docs/phase_locked.md). "
        "In the Phase tab the trajectory spirals onto the red orbit; Touchdown: landed at "
        "t = 44.85 s, 0.0 cm from the plate's centre with a phase error under 0.1°.",
        phase_locked_far_start),
    "printed-kappa2": Preset(
        "The paper's typo in (37b): κ2 halved",
        "Case 1 designed with the κ2 printed in (37b), half the derived one (Options → "
        "κ2 of (37b) = printed, ERRATA 6). The Design tab shows the largest Floquet "
        "multiplier of the design's own model, 1.23e-03, and of the true loop under its "
        "gains, 1.23e-04, 57 times the derived design's 2.15e-06: stable, but slower. "
        "Touchdown: 7.6 cm from the centre with a phase error of -10.0°, against 2.1 cm "
        "in paper-case1.",
        printed_kappa2),
    "lateral-noise": Preset(
        "Case 2 with the lateral axis stabilized",
        "Paper case 2 (measurement noise) with Options → lateral = stabilized: e_y and "
        "ė_y join the transverse state (docs/lateral.md). The Plots tab's lateral y chart "
        "stays on the plate's line, and the Touchdown tab's offset y is +0.0 cm "
        "(0.4 mm), against +3.2 cm (32.3 mm) in paper-case2, where y is left open and "
        "drifts. Pin this run (Share), "
        "set lateral back to ignored and compare the two trails.",
        lateral_noise),
    "sideways-plate": Preset(
        "A plate that also moves sideways",
        "The plate also moves in y: λ_y*(t) = 0.3 sin(ωt + 1) m (Platform → A_y "
        "sideways), with Options → lateral = stabilized. The Plots tab's lateral y chart "
        "shows y (blue) following λ_y* (red); Touchdown: landed 1.1 cm from the centre. "
        "With lateral = ignored the vehicle stays on y = 0 and lands 21.8 cm from the "
        "centre, the plate's lateral position at that time.",
        sideways_plate),
    "drifting-plate-estimated": Preset(
        "A drifting plate, known only through its samples",
        "The plate's period drifts by 0.01 s/s and its amplitude by 4 mm/s; the "
        "controller estimates A, T and ϑ online from noisy samples, starting with a "
        "period 15 % wrong (Drift & estimation), and lands phase-locked. In Plots, the "
        "plate-period chart shows T̂ (blue) 0.75 s off at t = 0 and within 0.05 s of the "
        "true T(t) (red) by t = 2 s; Touchdown: landed 0.7 cm from the centre, "
        "the estimate's T off by -42.58 ms then. Untick 'estimate the plate online' and it "
        "misses by 69.2 cm.",
        drifting_plate_estimated),
    "wave-shaped-plate": Preset(
        "A wave-shaped plate: a sum of harmonics",
        "The plate moves as 0.5 sin(ωt + π/4) + 0.075 sin(2ωt + 0.3) m (Platform → "
        "Harmonics), not symmetric in time, and the constraint is derived from that motion "
        "(the inverse constraint, docs/harmonics.md). The Design tab reports the "
        "least-squares fit, |λ_orbit − λ*| max = 0.128 m, and the Phase tab draws the "
        "plate's own curve next to the realized orbit. Phase-locked, it lands at "
        "t = 48.28 s, 0.0 cm from the centre, at the orbit's minimum where orbit and plate "
        "agree.",
        wave_shaped_plate),
    "wave-shaped-plate-estimated": Preset(
        "The wave-shaped plate, its shape guessed wrong",
        "The wave-shaped plate known only through its samples, and the controller's first "
        "guess of its second harmonic is half its size (Drift & estimation → first guess "
        "error of A_k/A = -0.5). It designs its constraint and gains for the guessed shape, "
        "estimates the true one online and flies it (docs/estimation.md, \"Flying the "
        "estimated shape\"); in Touchdown: landed at t = 48.16 s, 0.1 cm from the "
        "centre. Flying the guessed shape unchanged it would land 3.2 cm off.",
        wave_shaped_plate_estimated),
    "gusty-wind-observer": Preset(
        "Wind, gusts and model errors, with the disturbance observer",
        "The plant differs from the model (Uncertainty: +10 % mass, +20 % inertia, +5 % "
        "thrust, 10 ms delay) and a 1 m/s wind with 0.5 m/s gusts blows along x. With "
        "Options → disturbance observer ω_o = 30 rad/s and lateral = stabilized it lands "
        "phase-locked, 1.1 cm from the centre. Set ω_o to 0: no touchdown, the vehicle "
        "never reaches the landing altitude; the Robustness tab samples the spread "
        "around this setting.",
        gusty_wind_observer),
    "heaving-deck": Preset(
        "A deck that heaves, rolls and pitches",
        "The plate heaves 0.3 m, rolls 3° and pitches 2° with its period (Deck folder, "
        "docs/deck.md). Phase-locked flies a clearance above the deck with its motion fed "
        "forward and times the touchdown at a crest: it lands at t = 46.25 s, 0.0 cm from "
        "the centre, sinking 0.031 m/s onto the deck, which is still (Plots → deck heave). "
        "Set Options → landing strategy to paper: it touches down as it arrives, at "
        "t = 44.68 s, while the deck rises at 0.35 m/s.",
        heaving_deck),
    "ship-deck-ss3": Preset(
        "A ship deck in sea state 3, known through its measurements",
        "Bales' North Atlantic sea state 3 (Hs 0.88 m, modal period 7.5 s) in bow-quartering "
        "seas moves the 60 m supply vessel's 8 m pad, and the controller knows the deck "
        "only through its measurements (docs/deck.md). Phase-locked holds 0.6 m above the "
        "deck until its forecast predicts a quiet window: Touchdown shows it landed at "
        "t = 18.61 s after a wait of 3.8 s, sinking 0.362 m/s onto a deck tilted 1.1°. In "
        "this sea the baseline does as well: with Options → deck timing = on-arrival it "
        "lands at t = 16.93 s, on a deck tilted 0.3°.",
        ship_deck_ss3),
    "ship-deck-ss4": Preset(
        "A ship deck in sea state 4: wait for a quiet window",
        "Bales' sea state 4 (Hs 1.88 m, modal period 8.8 s) heaves the 30 m patrol boat's "
        "4 m pad by metres and pitches it by degrees, and the controller knows the deck "
        "only through its measurements (docs/deck.md). Phase-locked holds 0.6 m above the "
        "deck until a quiet window is predicted: Touchdown shows it landed at t = 43.70 s "
        "after a wait of 29.2 s, sinking 0.268 m/s onto a deck tilted 0.7°. With Options → "
        "deck timing = on-arrival it goes down as it arrives, a hard landing at "
        "t = 16.90 s on a deck tilted 3.1°.",
        ship_deck_ss4),
    "rigid-body": Preset(
        "The rigid-body attitude dynamics (26c) in the loop",
        "The plant integrates (26c) with the inertia J_b (Options → plant = rigid_body), "
        "started 0.3 m to the side with the nose at 74.5°, so the vehicle rolls and "
        "pitches at once. The feedback transformation (14) cancels J_b exactly: "
        "Touchdown shows 1.9 cm from the centre, within 0.01 mm of model (28). Set "
        "Uncertainty → inertia error to 0.5 (J_b 50 % larger than the model's) and it "
        "lands 13.7 cm from the centre.",
        rigid_body),
}


def names() -> list[str]:
    return list(PRESETS)


def title(name: str) -> str:
    """The one-line title of preset ``name``."""
    return _lookup(name).title


def describe(name: str) -> str:
    """The lesson of preset ``name``: what to look at, where, and the numbers to expect."""
    return _lookup(name).lesson


def get(name: str) -> Scenario:
    """The preset called ``name`` (see :func:`names`)."""
    return _lookup(name).build()


def _lookup(name: str) -> Preset:
    if not isinstance(name, str) or name not in PRESETS:
        raise ScenarioError("preset", name, "must be one of " + ", ".join(PRESETS))
    return PRESETS[name]
