"""The lateral axis in a real page (issue 12 §5): typing A_y moves the plate sideways in
the 3D scene and draws λ_y*(t) in the lateral chart; its title says the axis is not
controlled (the paper's default)."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytestmark = pytest.mark.browser

LATERAL_CHART = r"^Lateral"
A_Y = r"A_y sideways"


def _platform_path(dash, seconds: float = 6.0) -> np.ndarray:
    """World positions of /platform sampled while playing (> one 5 s period)."""
    out = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        out.append(dash.world_position("/platform"))
        time.sleep(0.1)
    return np.array(out)


def test_typing_A_y_moves_the_plate_sideways_and_draws_the_lateral_plate(dash):
    chart0 = dash.uplot(LATERAL_CHART)
    assert "not controlled" in chart0["title"] and len(chart0["sums"]) == 3
    assert chart0["sums"][2] == 0.0                      # λ_y* ≡ 0 on the paper's plate
    # The paper's plate moves on one horizontal line of the page's world: find the
    # horizontal world axis that stays put (whatever viser's axis convention is) and the
    # vertical one (the plate's constant altitude).
    before = _platform_path(dash)
    still = np.flatnonzero(np.ptp(before, axis=0) < 1e-9)
    assert len(still) == 2, np.ptp(before, axis=0)      # the altitude and the cross axis
    height = int(np.argmin(np.abs(before[0] - 0.75)))
    cross = int(next(a for a in still if a != height))
    assert abs(before[0, cross]) < 1e-9

    dash.expand_folder("Platform")
    dash.type_into(A_Y, "0.4")
    chart1 = dash.wait_change(lambda: dash.uplot(LATERAL_CHART), chart0)
    assert chart1["sums"][2] != 0.0
    dash.wait_idle()
    after = _platform_path(dash)
    # now the plate also moves across, ±0.4 m, at the same altitude
    assert 0.4 < np.ptp(after[:, cross]) <= 0.8 + 1e-6, after[:, cross]
    assert np.abs(after[:, cross]).max() <= 0.4 + 1e-6
    assert np.ptp(after[:, height]) < 1e-9
