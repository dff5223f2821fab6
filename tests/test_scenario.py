"""Scenario validation and the JSON round trip (Section V settings, ERRATA 1)."""

from __future__ import annotations

import json
import math

import pytest

from orbitland_viz import presets
from orbitland_viz.scenario import (
    MAX_JSON_BYTES,
    Gains,
    Platform,
    Scenario,
    ScenarioError,
    Task,
)


def test_paper_case1_settings_match_section_v():
    s = presets.get("paper-case1")
    assert s.platform.amplitude == 0.5 and s.platform.period == 5.0
    assert s.platform.phase == pytest.approx(math.pi / 4)
    assert s.platform.nu == pytest.approx(0.161, abs=5e-4)        # "ν that is equal to 0.161"
    assert s.vehicle.mass == 1.25 and s.vehicle.inertia == (1.25, 1.25, 2.5)
    assert s.gains.gamma == (0.1,) * 4
    # ERRATA 1: the paper's 8 printed values, with 10 appended for ẏ4.
    assert s.gains.theta == (10, 600, 100, 100, 2000, 1, 1, 10, 10)
    st = s.initial_state
    assert (st.x, st.z, st.psi, st.xdot) == (0.46, -2.0, pytest.approx(math.pi / 2), 0.31)
    assert (s.task.duration, s.task.ramp_start, s.task.ramp_end) == (60, 5, 45)
    assert s.task.landing_altitude == 0.75 and not s.noise.enabled


def test_paper_case2_adds_noise():
    s = presets.get("paper-case2")
    assert s.noise.enabled
    assert (s.noise.sigma_translational, s.noise.sigma_rotational) == (1e-2, 1e-3)


@pytest.mark.parametrize("name", ["paper-case1", "paper-case2"])
def test_json_round_trip(name):
    s = presets.get(name)
    text = json.dumps(s.to_dict())
    assert Scenario.from_dict(json.loads(text)) == s
    assert Scenario.from_json(s.to_json()) == s


def test_partial_documents_take_defaults():
    s = Scenario.from_dict({"platform": {"period": 4.0}})
    assert s.platform.period == 4.0 and s.platform.amplitude == 0.5
    assert s.gains == Gains()


@pytest.mark.parametrize(
    ("doc", "path", "hint"),
    [
        ({"platform": {"period": 0}}, "platform.period", "[0.5, 120]"),
        ({"platform": {"period": -3}}, "platform.period", "[0.5, 120]"),
        ({"platform": {"amplitude": 0}}, "platform.amplitude", "(0,"),
        ({"platform": {"amplitude": 10.0}}, "platform.amplitude", "atan"),
        ({"platform": {"period": float("nan")}}, "platform.period", "finite"),
        ({"platform": {"phase": float("inf")}}, "platform.phase", "finite"),
        ({"platform": {"period": "5"}}, "platform.period", "number"),
        ({"platform": {"period": None}}, "platform.period", "number"),
        ({"platform": {"period": True}}, "platform.period", "number"),
        ({"gains": {"gamma": [0.1, 0.1, 0.0, 0.1]}}, "gains.gamma[2]", "(0,"),
        ({"gains": {"theta": [1] * 8}}, "gains.theta", "exactly 9"),
        ({"gains": {"theta": [1, 1, 1, 1, -5, 1, 1, 1, 1]}}, "gains.theta[4]", "(0,"),
        ({"gains": {"gamma": "0.1"}}, "gains.gamma", "list of 4"),
        ({"vehicle": {"mass": 0}}, "vehicle.mass", "(0,"),
        ({"initial_state": {"z": 1.0}}, "initial_state.z", "above the ground"),
        ({"initial_state": {"phi": 2.0}}, "initial_state.phi", "flip"),
        ({"task": {"ramp_start": 30, "ramp_end": 20}}, "task.ramp_end", "before it starts"),
        ({"task": {"landing_altitude": -0.5}}, "task.landing_altitude", "ground"),
        ({"task": {"duration": 600}, "sim": {"control_rate": 5000}}, "task.duration", "steps"),
        ({"noise": {"seed": -1}}, "noise.seed", "whole number"),
        ({"noise": {"enabled": "yes"}}, "noise.enabled", "true or false"),
        ({"control": {"family": "yaw"}}, "control.family", "'roll'"),
        ({"platform": {"wobble": 1}}, "platform.wobble", "unknown key"),
        ({"weather": {}}, "weather", "unknown group"),
        ({"platform": [1, 2]}, "platform", "JSON object"),
    ],
)
def test_bad_fields_name_path_value_and_range(doc, path, hint):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict(doc)
    msg = str(err.value)
    assert msg.startswith(path + " = "), msg
    assert hint in msg, msg
    assert err.value.path == path


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


def test_constructors_validate_too():
    with pytest.raises(ScenarioError, match=r"platform\.period"):
        Platform(period=0.1)
    with pytest.raises(ScenarioError, match=r"task\.ramp_end"):
        Task(ramp_start=10, ramp_end=10)


def test_tilt_cap_depends_on_period():
    # atan(ν A) ≤ 30°: at T = 5 s, ν = 0.161, so A ≤ tan(30°)/ν ≈ 3.59 m.
    nu = (2 * math.pi / 5) ** 2 / 9.81
    Platform(amplitude=0.99 * math.tan(math.radians(30)) / nu)
    with pytest.raises(ScenarioError, match="30"):
        Platform(amplitude=1.01 * math.tan(math.radians(30)) / nu)


def test_json_size_and_syntax_are_checked():
    with pytest.raises(ScenarioError, match="at most"):
        Scenario.from_json(" " * (MAX_JSON_BYTES + 1))
    with pytest.raises(ScenarioError, match="not valid JSON"):
        Scenario.from_json("{platform: 1")
    deep = "[" * 100000 + "]" * 100000
    with pytest.raises(ScenarioError):
        Scenario.from_json(deep[:MAX_JSON_BYTES])


def test_with_values_changes_one_field():
    s = presets.get("paper-case1").with_values("platform.period", 4.0)
    assert s.platform.period == 4.0
    with pytest.raises(ScenarioError, match="unknown field"):
        s.with_values("platform.nope", 1)
