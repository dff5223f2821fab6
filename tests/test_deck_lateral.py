"""The lateral axis on a heaving deck: a vehicle that follows the heave (v1 = −λ̂̈_z)
steers y with the lever a·(g + λ̂̈_z)/g, so the sideways feed-forward and the observer's
steering angle take the heave's factor r_h = g/(g + λ̂̈_z), as x's tilt does (docs/deck.md).
Known answer: with it, the sideways plate is tracked on 0.3 m of heave as on a still deck."""

from __future__ import annotations

import dataclasses

import numpy as np

import orbitland_viz as ov
from orbitland_viz.scenario import Uncertainty
from orbitland_viz.simulate import simulate


def _tracking(heave: float, wind: float) -> np.ndarray:
    s = (ov.presets.get("paper-case1").with_values("control.landing", "phase-locked")
         .with_values("control.lateral", "stabilized").with_values("platform.amplitude_y", 0.3)
         .with_values("platform.phase_y", 1.0).with_values("platform.amplitude_z", heave))
    s = s.replace(control=dataclasses.replace(s.control,
                                              disturbance_observer=30.0 if wind else 0.0),
                  uncertainty=Uncertainty(wind_mean=(0.0, wind, 0.0)),
                  task=dataclasses.replace(s.task, duration=40.0))
    tr = simulate(s, ov.design(s))
    assert tr.status == "ok"
    return tr.zeta[tr.t > 15.0, 9]                    # e_y = y − λ_y*(t_s)


def test_the_sideways_plate_is_tracked_on_a_heaving_deck_as_on_a_still_one():
    # measured: rms e_y 0.52 mm still, 0.50 mm on the heave; 4.6 mm with the still lever
    still, heaving = (np.sqrt(np.mean(_tracking(h, 0.0) ** 2)) for h in (0.0, 0.3))
    assert heaving < 1.5 * still, (still, heaving)


def test_the_observer_cancels_a_crosswind_on_a_heaving_deck_as_on_a_still_one():
    # measured: max |e_y| 21.6 mm still, 24 mm on the heave; 37 mm with the still lever
    still, heaving = (np.abs(_tracking(h, 1.0)).max() for h in (0.0, 0.3))
    assert heaving < 1.25 * still, (still, heaving)
