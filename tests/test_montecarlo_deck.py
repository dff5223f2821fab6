"""Monte-Carlo on a tilting deck stops each run at its touchdown, as on the paper's plate:
the loop judges the touchdown where metrics does (on the tilted surface under the vehicle),
so the sweep's answers are those of the runs carried to the end."""

from __future__ import annotations

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import montecarlo


@pytest.mark.parametrize("preset, spread", [("ship-deck-ss4", "none"),
                                            ("heaving-deck", "mass_error=0.05")])
def test_stopping_at_touchdown_on_a_tilting_deck_changes_no_answer(preset, spread):
    s = ov.presets.get(preset)
    full, stopped = (montecarlo.run(s, spread, n=3, seed=3, workers=1, duration=60.0,
                                    stop_at_touchdown=stop) for stop in (False, True))
    assert stopped.counts()["landed"] >= 1
    for name in ("status", "offset", "rel_speed", "touchdown_time", "sim_status"):
        np.testing.assert_array_equal(getattr(stopped, name), getattr(full, name), name)
