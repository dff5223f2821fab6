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


# --- the drifting plate over the whole task (_check_drift) ---------------------------------
# The documented limits (docs/limits_and_safety.md, Platform's docstring), by hand: T(t) in
# [0.5, 120] s, A(t) in (0, 50] m, atan(ν(t)·A(t)) below 30°, ν = (2π/T)²/g (32c), times
# 1 + ε_max with phase-locked; T(t) = T + Ṫ·t, A(t) = A_λ + Ȧ·t over 0 ≤ t ≤ task.duration.

TAN_CAP = math.tan(math.radians(30.0))


def _nu(period):
    return (2 * math.pi / period) ** 2 / 9.81


def _drifting(duration, control=None, **platform):
    from orbitland_viz.scenario import Control
    return Scenario(platform=Platform(**platform),
                    task=Task(duration=duration, ramp_start=0.0, ramp_end=duration),
                    control=control or Control())


def _refusal(duration, control=None, **platform):
    with pytest.raises(ScenarioError) as err:
        _drifting(duration, control, **platform)
    return err.value


@pytest.mark.parametrize("period, rate, t_edge, edge", [(1.0, -0.1, 5.0, 0.5),
                                                        (100.0, 1.0, 20.0, 120.0)])
def test_the_period_may_reach_each_end_of_its_range_and_not_pass_it(period, rate, t_edge,
                                                                    edge):
    # the amplitude drifts too (a little): the period is checked whichever rate is set
    _drifting(t_edge, period=period, period_rate=rate, amplitude=0.001)
    _drifting(t_edge, period=period, period_rate=rate, amplitude=0.001, amplitude_rate=1e-6)
    err = _refusal(t_edge + 0.5, period=period, period_rate=rate, amplitude=0.001)
    assert (err.path, err.value) == ("platform.period_rate", rate)
    end = period + rate * (t_edge + 0.5)
    msg = str(err)
    assert f"to {end:.4g} s" in msg and f"at t = {t_edge:g} s" in msg     # where it leaves
    assert f"task.duration = {t_edge + 0.5:g} s" in msg and "[0.5, 120] s" in msg


def test_the_amplitude_must_stay_positive_and_may_reach_50_m():
    # 0.5 − 0.1·5 = 0 exactly: the open lower end is refused, just before it is not
    _drifting(4.99, amplitude=0.5, amplitude_rate=-0.1)
    err = _refusal(5.0, amplitude=0.5, amplitude_rate=-0.1)
    assert (err.path, err.value) == ("platform.amplitude_rate", -0.1)
    assert "to 0 m" in str(err) and "at t = 5 s" in str(err) and "(0, 50] m" in str(err)
    # 40 + 1·10 = 50 m at T = 120 s (the tilt is far below its cap there)
    _drifting(10.0, period=120.0, amplitude=40.0, amplitude_rate=1.0)
    err = _refusal(10.5, period=120.0, amplitude=40.0, amplitude_rate=1.0)
    assert (err.path, err.value) == ("platform.amplitude_rate", 1.0)
    msg = str(err)
    assert "to 50.5 m" in msg and "at t = 10 s" in msg and "task.duration = 10.5 s" in msg


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_a_growing_amplitude_meets_the_tilt_cap_at_the_end_of_the_task(margin):
    # T = 5 s, A grows from 3 m to A_max·margin at t = 10 s (phase 1 rad: no sample of a
    # sine over one period reaches its peak exactly, which the one-axis check does not need)
    a_end = TAN_CAP / _nu(5.0) * margin
    kw = dict(amplitude=3.0, amplitude_rate=(a_end - 3.0) / 10.0, phase=1.0)
    if margin < 1:
        _drifting(10.0, **kw)
        return
    err = _refusal(10.0, **kw)
    assert (err.path, err.value) == ("platform.amplitude_rate", kw["amplitude_rate"])
    msg = str(err)
    assert f"A = {a_end:.4g} m with T = 5 s at t = 10 s" in msg and "30.0°" in msg
    assert "ε_max" not in msg


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_a_shrinking_period_meets_the_tilt_cap_at_the_end_of_the_task(margin):
    # A = 3 m fixed; ν(T_end)·3 = tan 30°·margin
    t_end_period = 2 * math.pi / math.sqrt(TAN_CAP * margin / 3.0 * 9.81)
    rate = (t_end_period - 5.0) / 10.0
    if margin < 1:
        _drifting(10.0, amplitude=3.0, period_rate=rate)
        return
    err = _refusal(10.0, amplitude=3.0, period_rate=rate)
    assert (err.path, err.value) == ("platform.period_rate", rate)
    assert f"A = 3 m with T = {t_end_period:.4g} s at t = 10 s" in str(err)


def test_both_rates_the_refusal_names_the_growing_amplitude_and_the_state_it_reaches():
    # A: 2 → 2 + 0.1·10 = 3 m, T: 5 → 5 − 0.05·10 = 4.5 s; ν(4.5)·3 ≈ 0.596 > tan 30°
    err = _refusal(10.0, amplitude=2.0, amplitude_rate=0.1, period_rate=-0.05)
    assert (err.path, err.value) == ("platform.amplitude_rate", 0.1)
    tilt = math.degrees(math.atan(_nu(4.5) * 3.0))
    assert "A = 3 m with T = 4.5 s at t = 10 s" in str(err) and f"{tilt:.1f}°" in str(err)


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_phase_locked_the_drift_cap_includes_eps_max(margin):
    from orbitland_viz.scenario import Control
    # ε_max = 0.2: atan(1.2·ν·A_end) at the cap, A_end well below the cap without ε
    a_end = TAN_CAP / (1.2 * _nu(5.0)) * margin
    kw = dict(amplitude=2.0, amplitude_rate=(a_end - 2.0) / 10.0)
    locked = Control(landing="phase-locked", lock_max_modulation=0.2)
    _drifting(10.0, **kw)                           # the paper's landing: no ε
    if margin < 1:
        _drifting(10.0, locked, **kw)
        return
    err = _refusal(10.0, locked, **kw)
    assert (err.path, err.value) == ("platform.amplitude_rate", kw["amplitude_rate"])
    assert "with ε_max" in str(err)


def test_phase_locked_a_start_over_the_cap_names_eps_max_not_a_rate():
    from orbitland_viz.scenario import Control
    # the start itself breaks atan(1.2·ν·A) ≤ 30° (A shrinks after): ε_max is to blame,
    # not the drift; without drift the same plate names control.lock_max_modulation too
    a0 = TAN_CAP / _nu(5.0) / 1.1
    locked = Control(landing="phase-locked", lock_max_modulation=0.2)
    for rate in (0.0, -0.01):
        err = _refusal(10.0, locked, amplitude=a0, amplitude_rate=rate)
        assert (err.path, err.value) == ("control.lock_max_modulation", 0.2)


def _combined_tan2(tx, ty):
    """tan² of the thrust's tilt with the two in phase: both peak at once (docs/lateral.md)."""
    return tx * tx + ty * ty + tx * tx * ty * ty


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
@pytest.mark.parametrize("eps", [0.0, 0.2])
def test_with_a_lateral_plate_the_drift_cap_is_the_combined_tilt(margin, eps):
    from orbitland_viz.scenario import Control
    # A_y = 0.5 m in phase with λ*: tan² = tx² + ty² + tx²ty², tx = (1 + ε)ν·A, ty = ν·A_y;
    # A_end where that is tan² 30°·margin², with T = 5 s
    nu, ty = _nu(5.0), _nu(5.0) * 0.5
    tx = math.sqrt((TAN_CAP ** 2 * margin ** 2 - ty * ty) / (1 + ty * ty))
    assert _combined_tan2(tx, ty) == pytest.approx((TAN_CAP * margin) ** 2, rel=1e-12)
    a_end = tx / ((1 + eps) * nu)
    assert math.atan(tx) < math.radians(30.0) * (1 - 1e-3)   # the x tilt alone is well in
    kw = dict(amplitude=0.8 * a_end, amplitude_rate=0.2 * a_end / 10.0, amplitude_y=0.5,
              phase=0.0, phase_y=0.0)
    control = Control(landing="phase-locked", lock_max_modulation=eps) if eps else None
    if margin < 1:
        _drifting(10.0, control, **kw)
        return
    err = _refusal(10.0, control, **kw)
    assert (err.path, err.value) == ("platform.amplitude_rate", kw["amplitude_rate"])


# --- the cross-field checks of Scenario itself --------------------------------------------

@pytest.mark.parametrize("group", ["platform", "control", "estimation"])
def test_a_group_of_the_wrong_type_is_named_with_its_value(group):
    with pytest.raises(ScenarioError) as err:
        Scenario(**{group: 5})
    assert (err.value.path, err.value.value) == (group, 5)
    assert f"must be a {group.capitalize()}" in str(err.value)


def _locked(eps=0.2):
    from orbitland_viz.scenario import Control
    return Control(landing="phase-locked", lock_max_modulation=eps)


def _past_the_cap(build, margin, path, value):
    """``build()`` is accepted just inside the cap (None) and refused just outside it by
    ``path`` holding ``value`` (the refusal, for its message)."""
    if margin < 1:
        build()
        return None
    with pytest.raises(ScenarioError) as err:
        build()
    assert (err.value.path, err.value.value) == (path, value)
    return err.value


def _locked_past_the_cap(plat, margin):
    """Phase-locked on ``plat``: refused just outside the cap by ε's field."""
    return _past_the_cap(lambda: Scenario(platform=plat, control=_locked()), margin,
                         "control.lock_max_modulation", 0.2)


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_phase_locked_start_cap_is_atan_of_1_plus_eps_nu_a(margin):
    # phase 1 rad: a sampled sine would miss its peak by ~6e-6, more than the margin
    a = TAN_CAP / (1.2 * _nu(5.0)) * margin
    plat = Platform(amplitude=a, phase=1.0)
    Scenario(platform=plat)                           # without ε the plate is far from it
    err = _locked_past_the_cap(plat, margin)
    if err is None:
        return
    assert "30.0°" in str(err) and "amplitude_y" not in str(err)


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_phase_locked_start_cap_with_a_lateral_plate_is_the_combined_tilt(margin):
    # A_y = 0.5 m in phase: tan² = tx² + ty² + tx²ty², tx = 1.2·ν·A, ty = ν·A_y
    nu, ty = _nu(5.0), _nu(5.0) * 0.5
    tx = math.sqrt((TAN_CAP ** 2 * margin ** 2 - ty * ty) / (1 + ty * ty))
    plat = Platform(amplitude=tx / (1.2 * nu), phase=0.0, amplitude_y=0.5, phase_y=0.0)
    err = _locked_past_the_cap(plat, margin)
    if err is None:
        return
    assert "combined with the lateral feed-forward for platform.amplitude_y" in str(err)


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_phase_locked_start_cap_with_harmonics_uses_the_largest_acceleration(margin):
    # λ* = A sin(ωt + π/2) + A2 sin(2ωt + π/2): both accelerations peak at t = 0, so
    # max|λ̈*|/g = ν(A + 4·A2) (ν = ω²/g); the cap is (1 + ε)·ν(A + 4·A2) = tan 30°
    a2 = (TAN_CAP * margin / (1.2 * _nu(5.0)) - 2.5) / 4      # ≈ 0.12 m: one max, one min
    plat = Platform(amplitude=2.5, phase=math.pi / 2, harmonics=((2, a2, math.pi / 2),))
    _locked_past_the_cap(plat, margin)


@pytest.mark.parametrize("name", ["harmonics", "harmonics_y", "harmonics_z"])
def test_harmonics_on_any_axis_compose_with_estimation(name):
    """Issue 28: the estimator estimates the harmonics on every axis (docs/deck.md), so
    harmonics with estimation.enabled are no longer refused."""
    from orbitland_viz.scenario import Estimation
    rows = ((2, 0.01, 0.0),)
    plat = Platform(amplitude_y=0.1 if name == "harmonics_y" else 0.0,
                    amplitude_z=0.1 if name == "harmonics_z" else 0.0, **{name: rows})
    s = Scenario(platform=plat, estimation=Estimation(enabled=True))
    assert getattr(s.platform, name) == rows and s.estimation.enabled


@pytest.mark.parametrize("drift", [dict(period_rate=0.01), dict(amplitude_rate=0.001)])
def test_harmonics_compose_with_drift(drift):
    Scenario(platform=Platform(harmonics=((2, 0.01, 0.0),), **drift))


def test_the_estimator_may_sample_once_per_control_step_and_not_faster():
    from orbitland_viz.scenario import Estimation, Sim
    Scenario(estimation=Estimation(enabled=True, measurement_rate=500.0),
             sim=Sim(control_rate=500.0))
    with pytest.raises(ScenarioError) as err:
        Scenario(estimation=Estimation(enabled=True, measurement_rate=500.5),
                 sim=Sim(control_rate=500.0))
    assert (err.value.path, err.value.value) == ("estimation.measurement_rate", 500.5)
    assert "sim.control_rate = 500 Hz" in str(err.value)


def test_the_step_cap_names_the_duration_and_its_value():
    from orbitland_viz.scenario import Sim
    # 600 000 steps at most: 300 s at 2 kHz is the cap, 300.5 s is over it
    Scenario(task=Task(duration=300.0), sim=Sim(control_rate=2000.0))
    with pytest.raises(ScenarioError) as err:
        Scenario(task=Task(duration=300.5), sim=Sim(control_rate=2000.0))
    assert (err.value.path, err.value.value) == ("task.duration", 300.5)
    assert "601000 steps" in str(err.value) and "600000" in str(err.value)


# --- platform.harmonics rows, and the one-max-one-min rule (_harmonics, _check_motion) ------

class _BadLen:
    """Claims a length and then fails to give it."""

    def __len__(self):
        raise TypeError("no length")


def _harmonics_refusal(value):
    with pytest.raises(ScenarioError) as err:
        Platform(harmonics=value)
    return err.value


def test_harmonics_that_are_not_a_list_of_rows_are_named_with_their_value():
    bad = _BadLen()
    for value in (5, bad):
        err = _harmonics_refusal(value)
        assert (err.path, err.value) == ("platform.harmonics", value)
    for row in (5, bad):
        err = _harmonics_refusal([row])
        assert (err.path, err.value) == ("platform.harmonics[0]", row)
    assert "must be a row [k, amplitude, phase]" in str(_harmonics_refusal([5]))
    err = _harmonics_refusal([[2, 0.1]])
    assert (err.path, err.value) == ("platform.harmonics[0]", [2, 0.1])
    assert "exactly 3 entries" in str(err)


def test_at_most_seven_rows_one_per_k_from_2_to_8():
    rows = tuple((k, 1e-5, 0.0) for k in range(2, 9))
    assert Platform(harmonics=rows).harmonics == rows              # 7 rows: the most
    eight = [*rows, (2, 1e-5, 0.0)]
    err = _harmonics_refusal(eight)
    assert (err.path, err.value) == ("platform.harmonics", eight)
    assert "has 8 rows" in str(err) and "at most 7" in str(err) and "k in 2..8" in str(err)


def test_a_repeated_k_names_the_second_row_and_the_first():
    err = _harmonics_refusal([[3, 0.01, 0.0], [2, 0.02, 0.0], [3.0, 0.03, 0.0]])
    assert (err.path, err.value) == ("platform.harmonics[2].k", 3.0)
    assert "also in row 0" in str(err)


def test_a_harmonic_amplitude_is_in_0_to_50_m_and_its_phase_within_two_pi():
    err = _harmonics_refusal([[2, 50.5, 0.0]])
    assert (err.path, err.value) == ("platform.harmonics[0].amplitude", 50.5)
    assert "[0, 50] m" in str(err)
    err = _harmonics_refusal([[2, 0.01, -7.0]])
    assert (err.path, err.value) == ("platform.harmonics[0].phase", -7.0)
    assert f"[{-2 * math.pi:g}, {2 * math.pi:g}] rad" in str(err)


def test_more_than_one_max_per_period_names_the_harmonic_with_the_largest_k_times_a():
    import numpy as np
    # k·A_k = 0.8, 0.6, 0.007: row 0 is the one that bends λ* most (not the largest A_k,
    # nor the largest k/A_k, nor the last row)
    rows = ((8, 0.1, 0.0), (2, 0.3, 0.0), (7, 0.001, 1.0))
    err = _harmonics_refusal(rows)
    assert (err.path, err.value) == ("platform.harmonics[0].amplitude", 0.1)
    # the sign changes of λ̇* over one period, counted on a fine grid of its closed form
    t = np.linspace(0.0, 5.0, 200_001)[:-1]
    w = 2 * math.pi / 5.0
    lamd = 0.5 * w * np.cos(w * t + math.pi / 4) + sum(
        a * k * w * np.cos(k * w * t + ph) for k, a, ph in rows)
    s = np.sign(lamd)
    n = int(np.count_nonzero(s != np.roll(s, 1)))
    assert n > 2 and n % 2 == 0
    assert f"has {n // 2} maxima and {n // 2} minima per period" in str(err)


# --- the measurement delay in whole control steps (delay_steps) -----------------------------

def _delay(delay, rate=1000.0):
    from orbitland_viz.scenario import Sim, Uncertainty
    return Scenario(uncertainty=Uncertainty(measurement_delay=delay), sim=Sim(control_rate=rate))


def test_the_delay_is_a_whole_number_of_steps_to_1e_9_of_a_step():
    # 1 step off by 1.5e-9 of a step is refused; 50 steps off by 5e-11 of a step are not
    with pytest.raises(ScenarioError):
        _delay(0.001 * (1 + 1.5e-9))
    _delay(0.001 * (1 + 0.5e-9))
    _delay(0.05 * (1 + 1e-12))


@pytest.mark.parametrize("rate, delay, dt_text", [(1000.0, 0.0015, "0, 0.001, 0.002, …"),
                                                  (100.0, 0.015, "0, 0.01, 0.02, …")])
def test_half_a_step_is_refused_with_the_steps_spelled_out(rate, delay, dt_text):
    with pytest.raises(ScenarioError) as err:
        _delay(delay, rate)
    assert (err.value.path, err.value.value) == ("uncertainty.measurement_delay", delay)
    msg = str(err.value)
    assert dt_text in msg and f"1/sim.control_rate = {1 / rate:g} s" in msg
    assert "up to 0.1 s" in msg


# --- the units and meanings in the range refusals of Control, Estimation, Uncertainty --------

@pytest.mark.parametrize("group, name, bad, text", [
    ("control", "lock_gain", 0.0, "(0, 10] per rad of phase error"),
    ("control", "lock_max_modulation", 0.6, "(0, 0.5] (ν' = ν(1 + ε)"),
    ("control", "lock_integral_time", -1.0, "[0, 600] s (0 turns the integral action off)"),
    ("control", "lock_dwell", 61.0, "[0, 60] s"),
    ("control", "lock_energy_bound", 0.0, "(0, 100] (in units of the orbit's energy"),
    ("control", "lock_hold_height", 0.01, "[0.05, 100] m above the landing altitude"),
    ("estimation", "measurement_noise", 2.0, "[0, 1] m"),
    ("estimation", "measurement_rate", 0.5, "[1, 10000] Hz"),
    ("estimation", "initial_period_error", 0.6, "(relative error of the first guess of T)"),
    ("estimation", "initial_amplitude_error", 0.6,
     "(relative error of the first guess of A_λ)"),
    ("estimation", "initial_phase_error", 4.0, "] rad"),
    ("uncertainty", "mass_error", 0.6, "[-0.5, 0.5] (relative: the plant's value"),
    ("uncertainty", "wind_gust_intensity", 11.0, "[0, 10] m/s"),
    ("uncertainty", "drag_coefficient", 11.0, "[0, 10] N·s/m"),
    ("uncertainty", "measurement_delay", 0.2, "[0, 0.1] s"),
])
def test_range_refusals_give_the_unit_or_meaning(group, name, bad, text):
    from orbitland_viz import scenario
    cls = {"control": scenario.Control, "estimation": scenario.Estimation,
           "uncertainty": scenario.Uncertainty}[group]
    with pytest.raises(ScenarioError) as err:
        cls(**{name: bad})
    assert (err.value.path, err.value.value) == (f"{group}.{name}", bad)
    assert text in str(err.value)


def test_a_cap_reached_within_the_first_second_is_named_too():
    # the drift check refuses at any t > 0 (t = 0 is the start values' check): here 0.5 s
    a_end = TAN_CAP / _nu(5.0) * (1 + 1e-6)
    err = _refusal(0.5, amplitude=3.3, amplitude_rate=(a_end - 3.3) / 0.5)
    assert err.path == "platform.amplitude_rate" and "at t = 0.5 s" in str(err)


# --- every refusal of the helpers and constructors carries the value it refuses -------------

def _value_cases():
    from orbitland_viz.scenario import Control, InitialState, Noise, Vehicle
    bad = _BadLen()
    return [
        (lambda: Vehicle(inertia=5), "vehicle.inertia", 5, "a list of 3 numbers"),
        (lambda: Vehicle(inertia=bad), "vehicle.inertia", bad, "a list of 3 numbers"),
        (lambda: Vehicle(inertia=(1.0, 1.0)), "vehicle.inertia", (1.0, 1.0), "exactly 3"),
        (lambda: Noise(seed=1.5), "noise.seed", 1.5, "whole number in [0, 4294967295]"),
        (lambda: Noise(seed=2**32), "noise.seed", 2**32, "whole number in [0, 4294967295]"),
        (lambda: Noise(enabled=1), "noise.enabled", 1, "true or false"),
        (lambda: Control(family="yaw"), "control.family", "yaw", "'roll', 'pitch'"),
        (lambda: InitialState(z=0.0), "initial_state.z", 0.0, "must be < 0"),
        (lambda: Task(ramp_start=20.0, ramp_end=10.0), "task.ramp_end", 10.0,
         "after task.ramp_start = 20 s"),
        (lambda: Task(ramp_end=-1.0), "task.ramp_end", -1.0, "[0, 600]"),
        (lambda: Scenario().with_values(5, 1.0), "5", 1.0, "must be a string"),
        (lambda: Scenario().with_values("platform.nope", 1.0), "platform.nope", 1.0,
         "unknown field"),
        (lambda: Scenario().replace(nope=1), "nope", 1, "unknown group; allowed: platform"),
        (lambda: Control(disturbance_observer=0.25), "control.disturbance_observer", 0.25,
         "must be 0 (off) or a number in [0.5, 50] rad/s"),
        (lambda: Platform(period_rate=2.0), "platform.period_rate", 2.0, "in [-1, 1] s per s"),
        (lambda: Platform(amplitude_rate=-2.0), "platform.amplitude_rate", -2.0,
         "in [-1, 1] m per s"),
        # a number's three other refusals keep the value and print the whole range
        (lambda: Control(lock_gain="x"), "control.lock_gain", "x", "must be a number in (0, 10]"),
        (lambda: Control(lock_gain=10**400), "control.lock_gain", 10**400,
         "is too large: must be a number in (0, 10]"),
        (lambda: Control(lock_gain=math.inf), "control.lock_gain", math.inf,
         "must be finite in (0, 10]"),
        (lambda: Scenario.from_dict([1]), "scenario", [1], "JSON object of groups"),
        (lambda: Scenario.from_dict({"nope": {}}), "nope", {}, "unknown group"),
        (lambda: Scenario.from_dict({"platform": 3}), "platform", 3, "JSON object with keys"),
        (lambda: Scenario.from_dict({"platform": {"nope": 2}}), "platform.nope", 2,
         "unknown key"),
        (lambda: Scenario.from_json(5), "scenario", "int", "JSON must be given as text"),
        (lambda: Scenario.from_json("{"), "scenario", "<document>", "is not valid JSON"),
        (lambda: Noise(seed="x"), "noise.seed", "x", "whole number"),
        (lambda: InitialState(z=5.0), "initial_state.z", 5.0,
         "[-100, 0] (z = −altitude: the vehicle must start above the ground)"),
        # MAX_JSON_BYTES characters, one of them two bytes in UTF-8: one byte over the cap
        (lambda: Scenario.from_json("é" + " " * (MAX_JSON_BYTES - 1)), "scenario",
         f"<{MAX_JSON_BYTES + 1} bytes>", f"at most {MAX_JSON_BYTES} bytes"),
    ]


def test_each_refusal_names_its_path_and_value():
    for make, path, value, text in _value_cases():
        with pytest.raises(ScenarioError) as err:
            make()
        assert (err.value.path, err.value.value) == (path, value), path
        assert text in str(err.value), (path, str(err.value))


def test_whole_floats_are_whole_numbers_and_to_json_is_indented_plain_data():
    from orbitland_viz.scenario import Noise
    assert Noise(seed=3.0).seed == 3
    s = Scenario(platform=Platform(harmonics=((2, 0.01, 0.0),)))
    assert s.to_dict()["platform"]["harmonics"] == [[2, 0.01, 0.0]]
    assert s.to_json().startswith('{\n  "platform": {\n    "')          # indent 2 by default


# --- how a refused value and key are shown (_show, _key, _range_text) -----------------------

def _hostile_repr(self):
    raise RuntimeError("no repr")


# reprlib guards a plain class's repr itself, but hands a type named like a builtin to
# builtins.repr unguarded: _show's own fallback is then the type's name
_Hostile = type("int", (), {"__repr__": _hostile_repr})


def _enabled_message(value):
    from orbitland_viz.scenario import Noise
    with pytest.raises(ScenarioError) as err:
        Noise(enabled=value)
    return str(err.value)


def test_a_value_is_shown_whole_up_to_80_characters_then_cut_to_80():
    assert "noise.enabled = <int>: " in _enabled_message(_Hostile())
    v80 = ["a" * 36, "b" * 36]                       # repr: 2 + 36 + 4 + 36 + 2 = 80
    assert len(repr(v80)) == 80
    assert f"noise.enabled = {v80!r}: " in _enabled_message(v80)
    v81 = ["a" * 37, "b" * 36]
    assert f"noise.enabled = {repr(v81)[:77]}...: " in _enabled_message(v81)


def _key_path(key):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict({"platform": {key: 1}})
    return err.value.path


def test_a_key_is_kept_up_to_60_printable_characters_else_shown_and_cut_to_60():
    assert _key_path("k" * 60) == "platform." + "k" * 60
    long = _key_path("k" * 61)
    assert long.startswith("platform.'") and len(long) <= len("platform.") + 60
    key = (10.25,) * 12                              # repr: 84 characters
    assert _key_path(key) == "platform." + repr(key)[:60]


def test_half_open_ranges_print_their_infinite_end():
    from orbitland_viz.scenario import _number
    for args, text in [((0.0, None), "must be in [0, inf]"), ((None, 1.0), "must be in [-inf, 1]")]:
        with pytest.raises(ScenarioError) as err:
            _number("p", -1.0 if args[0] == 0.0 else 5.0, *args)
        assert str(err.value).endswith(text)
    with pytest.raises(ScenarioError) as err:
        _number("p", "x")
    assert str(err.value).endswith("must be a number")


# --- replace and as_tuple --------------------------------------------------------------------

def test_replace_swaps_the_groups_given_and_keeps_the_others():
    from orbitland_viz.scenario import Noise
    base = Scenario(noise=Noise(enabled=True, seed=7))
    s = base.replace(platform=Platform(period=4.0), task=Task(landing_altitude=1.0))
    assert (s.platform.period, s.task.landing_altitude) == (4.0, 1.0)
    assert s.noise == base.noise and s.gains == base.gains and s.vehicle == base.vehicle
    assert (base.platform.period, base.task.landing_altitude) == (5.0, 0.75)   # a copy
    assert s.platform.nu == pytest.approx((2 * math.pi / 4.0) ** 2 / 9.81)      # checked again


def test_replace_checks_the_new_groups_together():
    from orbitland_viz.scenario import Estimation, Sim
    slow = Scenario(sim=Sim(control_rate=100.0))                    # valid alone
    fast = Estimation(enabled=True, measurement_rate=500.0)
    Scenario(estimation=fast)                                       # valid alone
    with pytest.raises(ScenarioError) as err:
        slow.replace(estimation=fast)                               # not together
    assert (err.value.path, err.value.value) == ("estimation.measurement_rate", 500.0)


def test_initial_state_as_tuple_is_the_state_of_28_in_order():
    from orbitland_viz.scenario import InitialState
    names = ("x", "y", "z", "phi", "theta", "psi",
             "xdot", "ydot", "zdot", "phidot", "thetadot", "psidot")
    values = dict(zip(names, (0.5, -0.25, -3.0, 0.1, -0.2, 1.0, 0.3, -0.4, 0.6, 0.7, -0.8, 0.9),
                      strict=True))
    state = InitialState(**values).as_tuple()
    assert state == tuple(values[n] for n in names)
    assert all(type(v) is float for v in state)


# --- the start's tilt cap with a lateral plate and with harmonics (Platform) -----------------

@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_a_lateral_plate_in_phase_is_refused_by_its_combined_tilt_at_the_start(margin):
    # in phase: both tilts peak at once, tan² = tx² + ty² + tx²ty², tx = ν·A, ty = ν·A_y
    nu, ty = _nu(5.0), _nu(5.0) * 0.5
    tx = math.sqrt((TAN_CAP ** 2 * margin ** 2 - ty * ty) / (1 + ty * ty))
    kw = dict(amplitude=tx / nu, amplitude_y=0.5, phase=0.0, phase_y=0.0)
    assert math.atan(tx) < math.radians(30.0) * (1 - 1e-3)   # the x tilt alone is well in
    err = _past_the_cap(lambda: Platform(**kw), margin, "platform.amplitude_y", 0.5)
    if err is None:
        return
    assert f"with platform.amplitude = {kw['amplitude']:g} m the combined tilt" in str(err)
    assert "reaches 30.0°; it must stay below 30°" in str(err)


# k, A_k with the largest k²·A_k in the middle row; the largest k·A_k, A_k, k²/A_k, k³·A_k
# and k²·ϑ_k are in other rows
_ROWS = ((4, 0.015), (3, 0.03), (2, 0.05))


@pytest.mark.parametrize("margin", [1 - 1e-6, 1 + 1e-6])
def test_harmonics_over_the_tilt_cap_name_the_row_with_the_largest_k2_a(margin):
    # all phases π/2: every acceleration peaks at t = 0, max|λ̈*|/g = ν(A + Σ k²·A_k)
    rows = tuple((k, a, math.pi / 2) for k, a in _ROWS)
    amplitude = TAN_CAP * margin / _nu(5.0) - sum(k * k * a for k, a in _ROWS)
    kw = dict(amplitude=amplitude, phase=math.pi / 2, harmonics=rows)
    err = _past_the_cap(lambda: Platform(**kw), margin, "platform.harmonics[1].amplitude",
                        0.03)
    if err is None:
        return
    assert "reaches 30.0°" in str(err) and "k²·A_k·ω²/g" in str(err)


def _tan2_in_quadrature(tx, ty):
    """max over s of tx² sin² + ty² cos² + tx²ty² sin² cos² (u = sin² s, a parabola)."""
    u = (tx * tx - ty * ty + tx * tx * ty * ty) / (2 * tx * tx * ty * ty)
    u = min(1.0, max(0.0, u))
    return tx * tx * u + ty * ty * (1 - u) + tx * tx * ty * ty * u * (1 - u)


@pytest.mark.parametrize("shift", [0.0, math.pi / 2])
def test_the_combined_tilt_follows_the_two_phases(shift):
    from orbitland_viz.scenario import combined_tilt_deg
    nu = _nu(5.0)
    tx, ty = nu * 2.0, nu * 1.5
    tilt = combined_tilt_deg(nu, 2.0, 0.7, 1.5, 0.7 + shift)
    tan2 = _combined_tan2(tx, ty) if shift == 0.0 else _tan2_in_quadrature(tx, ty)
    assert tilt == pytest.approx(math.degrees(math.atan(math.sqrt(tan2))), rel=1e-4)


def test_the_combined_tilt_with_harmonics_adds_the_largest_lateral_tilt():
    from orbitland_viz.scenario import combined_tilt_deg
    nu = _nu(5.0)
    rows = ((2, 0.1, math.pi / 2),)                 # peaks with the sine at t = 0
    tx, ty = 1.2 * nu * (1.0 + 4 * 0.1), nu * 1.5   # ν' = 1.2 ν along x
    tilt = combined_tilt_deg(nu, 1.0, math.pi / 2, 1.5, 0.3, nu_x=1.2 * nu, harmonics=rows,
                             period=5.0)
    assert tilt == pytest.approx(math.degrees(math.atan(math.sqrt(_combined_tan2(tx, ty)))),
                                 rel=1e-12)
