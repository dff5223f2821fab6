"""platform.harmonics: validation with field paths, JSON round trip, the default unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz import plate_motion
from orbitland_viz.scenario import MAX_HARMONICS, Platform, Scenario, ScenarioError

A, T, PH = 0.5, 5.0, math.pi / 4


def test_default_is_the_paper_sine():
    assert Platform().harmonics == ()
    lam, _, lamdd = plate_motion.motion(np.linspace(0, 5, 7), A, T, PH)
    w = 2 * math.pi / T
    t = np.linspace(0, 5, 7)
    assert np.array_equal(lam, A * np.sin(w * t + PH))
    assert np.array_equal(lamdd, -A * w**2 * np.sin(w * t + PH))


def test_motion_derivatives_match_finite_differences():
    h = ((3, 0.05, 3 * PH), (2, 0.075, 0.3))
    t = np.linspace(0, T, 50)
    e = 1e-5
    lam_p, lamd_p, _ = plate_motion.motion(t + e, A, T, PH, h)
    lam_m, lamd_m, _ = plate_motion.motion(t - e, A, T, PH, h)
    _, lamd, lamdd = plate_motion.motion(t, A, T, PH, h)
    assert np.max(np.abs((lam_p - lam_m) / (2 * e) - lamd)) < 1e-8
    assert np.max(np.abs((lamd_p - lamd_m) / (2 * e) - lamdd)) < 1e-7


def test_json_round_trip():
    # (3, 0.05, 3ϑ_λ) flattens the turning points past what lands (issue 29): its peaked twin
    peaked = 3 * PH + math.pi
    s = Scenario(platform=Platform(harmonics=((3, 0.05, peaked), (2, 0.02, 0.3))))
    back = Scenario.from_json(s.to_json())
    assert back == s
    assert s.to_dict()["platform"]["harmonics"] == [[3, 0.05, peaked], [2, 0.02, 0.3]]
    assert Scenario().with_values("platform.harmonics", [[3, 0.05, 0.0]]).platform.harmonics \
        == ((3, 0.05, 0.0),)


@pytest.mark.parametrize("rows, path, text", [
    ([[1, 0.05, 0.0]], r"platform\.harmonics\[0\]\.k", r"\[2, 8\]"),
    ([[9, 0.05, 0.0]], r"platform\.harmonics\[0\]\.k", r"\[2, 8\]"),
    ([[2.5, 0.05, 0.0]], r"platform\.harmonics\[0\]\.k", "whole"),
    ([[3, 0.01, 0.0], [3, 0.02, 0.0]], r"platform\.harmonics\[1\]\.k", "twice"),
    ([[3, -0.01, 0.0]], r"platform\.harmonics\[0\]\.amplitude", r"\[0, 50\]"),
    ([[3, 0.01, 9.0]], r"platform\.harmonics\[0\]\.phase", "rad"),
    ([[3, 0.01]], r"platform\.harmonics\[0\]", "3 entries"),
    ("3,0.1,0", r"platform\.harmonics", "list of rows"),
    ([[k, 0.001, 0.0] for k in range(2, 9)] + [[2, 0.0, 0.0]], r"platform\.harmonics",
     f"at most {MAX_HARMONICS}"),
])
def test_bad_rows_name_the_field(rows, path, text):
    with pytest.raises(ScenarioError, match=path) as exc:
        Scenario.from_dict({"platform": {"harmonics": rows}})
    assert exc.match(text)


def test_tilt_cap_holds_along_the_whole_motion():
    # T = 2.2 s: atan(ν·A_λ) = 22.6° and, phase-locked, atan(1.2·ν·A_λ) = 26.5°: both pass.
    # A third harmonic in phase with the peak adds 9·A_3·ν to the slope at the turning
    # points (one max and one min remain).
    ok = {"period": 2.2}
    Scenario.from_dict({"platform": ok, "control": {"landing": "phase-locked"}})
    big = [[3, 0.03, 3 * PH + math.pi]]           # 32.6°
    with pytest.raises(ScenarioError, match=r"platform\.harmonics\[0\]\.amplitude") as exc:
        Scenario.from_dict({"platform": {**ok, "harmonics": big}})
    assert exc.match("tilt") and exc.match("30")
    assert plate_motion.velocity_sign_changes(0.5, 2.2, PH, ((3, 0.03, 3 * PH + math.pi),)) == 2
    # 27.8° plain, 32.4° with the phase lock's ε_max = 0.2 on top
    small = [[3, 0.015, 3 * PH + math.pi]]
    Scenario.from_dict({"platform": {**ok, "harmonics": small}})
    with pytest.raises(ScenarioError, match=r"control\.lock_max_modulation"):
        Scenario.from_dict({"platform": {**ok, "harmonics": small},
                            "control": {"landing": "phase-locked"}})


def test_more_than_one_max_per_period_is_refused_with_the_reason():
    # a long period keeps the tilt small, so the turning-point check is the one that fires
    rows = [[3, 0.3, 0.0]]
    with pytest.raises(ScenarioError, match=r"platform\.harmonics\[0\]\.amplitude") as exc:
        Scenario.from_dict({"platform": {"period": 60.0, "harmonics": rows}})
    assert exc.match("3 maxima") and exc.match("conservative")
    # the same shape, smaller, has one max and one min: accepted
    ok = Scenario.from_dict({"platform": {"period": 60.0, "harmonics": [[3, 0.05, 0.0]]}})
    assert plate_motion.velocity_sign_changes(0.5, 60.0, PH, ok.platform.harmonics) == 2


def test_tilt_bound_is_nu_amplitude_for_a_sine():
    p = Platform()
    assert plate_motion.max_tilt_slope(A, T, PH, ()) == pytest.approx(p.nu * A, rel=1e-6)
