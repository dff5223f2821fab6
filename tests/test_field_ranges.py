"""The edges of every Scenario field: at each bound, just inside and just outside.

The ranges below are the specification (docs/limits_and_safety.md), written out here
by hand, not read from scenario.py. ``test_every_field_has_a_range_test`` walks the
dataclass fields of every group, so a new field without an entry here fails at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import pytest

from orbitland_viz.scenario import (
    FLIP_LIMIT_DEG,
    MAX_TILT_DEG,
    Scenario,
    ScenarioError,
    nu_from_period,
)


@dataclass(frozen=True)
class Range:
    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    #: other fields set for the edge to be reachable, e.g. the period for the amplitude
    context: dict[str, Any] = field(default_factory=dict)
    #: the path named by a refusal at an open edge, if another field's rule refuses it
    open_edge_path: str | None = None
    integer: bool = False
    #: the edges are stepped by this unit instead (a field that takes only multiples of it)
    unit: float | None = None


ROT = math.radians(FLIP_LIMIT_DEG)
TWO_PI = 2 * math.pi
#: The tilt cap atan(ν A_λ) ≤ 30° bounds A_λ at short periods, the 50 m cap at long ones.
A_MAX_T5 = math.tan(math.radians(MAX_TILT_DEG)) / nu_from_period(5.0)

NUMERIC: dict[str, list[Range]] = {
    "platform.amplitude": [Range(0.0, A_MAX_T5, lo_open=True),
                           Range(0.0, 50.0, lo_open=True, context={"platform.period": 60.0})],
    "platform.period": [Range(0.5, 120.0, context={"platform.amplitude": 0.01})],
    "platform.phase": [Range(-TWO_PI, TWO_PI)],
    # Alone, A_y has A_λ's cap (atan(ν A_y) ≤ 30°, 50 m); with A_λ the combined tilt of
    # the thrust must stay under the cap too (tests/test_lateral.py): at T = 60 s the
    # 50 m cap is reached first.
    "platform.amplitude_y": [Range(0.0, 50.0, context={"platform.period": 60.0})],
    "platform.phase_y": [Range(-TWO_PI, TWO_PI)],
    # The drift rates' own caps; over a short task neither T(t) nor A(t) leaves its range
    # (the whole-task check has its own tests in tests/test_plate_motion.py).
    "platform.period_rate": [Range(-1.0, 1.0, context={"task.duration": 0.1})],
    "platform.amplitude_rate": [Range(-1.0, 1.0, context={"task.duration": 0.1})],
    # the deck (docs/deck.md): 5 m of heave at T = 60 s (its acceleration cap g/2 is far),
    # with a landing altitude and a start that clear it
    "platform.amplitude_z": [Range(0.0, 5.0, context={
        "platform.period": 60.0, "task.landing_altitude": 6.0, "task.start_altitude": 20.0,
        "initial_state.z": -20.0})],
    "platform.phase_z": [Range(-TWO_PI, TWO_PI)],
    "platform.roll_amplitude": [Range(0.0, math.radians(20.0))],
    "platform.roll_phase": [Range(-TWO_PI, TWO_PI)],
    "platform.pitch_amplitude": [Range(0.0, math.radians(20.0))],
    "platform.pitch_phase": [Range(-TWO_PI, TWO_PI)],
    **{f"gains.gamma[{i}]": [Range(0.0, 1e6, lo_open=True)] for i in range(4)},
    **{f"gains.theta[{i}]": [Range(0.0, 1e6, lo_open=True)] for i in range(9)},
    **{f"gains.theta_lateral[{i}]": [Range(0.0, 1e6, lo_open=True)] for i in range(2)},
    "vehicle.mass": [Range(0.0, 100.0, lo_open=True)],
    **{f"vehicle.inertia[{i}]": [Range(0.0, 1e3, lo_open=True)] for i in range(3)},
    "initial_state.x": [Range(-100.0, 100.0)],
    "initial_state.y": [Range(-100.0, 100.0)],
    # z = −altitude: the vehicle starts above the ground, z < 0.
    "initial_state.z": [Range(-100.0, 0.0, hi_open=True)],
    "initial_state.phi": [Range(-ROT, ROT)],
    "initial_state.theta": [Range(-ROT, ROT)],
    "initial_state.psi": [Range(-TWO_PI, TWO_PI)],
    **{f"initial_state.{n}": [Range(-50.0, 50.0)]
       for n in ("xdot", "ydot", "zdot", "phidot", "thetadot", "psidot")},
    "task.duration": [Range(0.0, 600.0, lo_open=True)],
    "task.start_altitude": [Range(0.0, 100.0, lo_open=True)],
    "task.landing_altitude": [Range(0.0, 100.0, lo_open=True)],
    # A ramp ends after it starts, and both lie in [0, 600] s: the start cannot be 600.
    "task.ramp_start": [Range(0.0, 600.0, hi_open=True, context={"task.ramp_end": 600.0},
                              open_edge_path="task.ramp_end")],
    "task.ramp_end": [Range(0.0, 600.0, lo_open=True, context={"task.ramp_start": 0.0})],
    "task.plate_size": [Range(0.0, 10.0, lo_open=True)],
    "task.touchdown_speed_limit": [Range(0.0, 10.0, lo_open=True)],
    "task.deck_tilt_limit": [Range(0.0, 45.0, lo_open=True)],
    "noise.sigma_translational": [Range(0.0, 1.0)],
    "noise.sigma_rotational": [Range(0.0, 1.0)],
    "noise.seed": [Range(0, 2**32 - 1, integer=True)],
    # 10 000 Hz for 60 s is exactly the 600 000-step cap.
    "sim.control_rate": [Range(50.0, 10_000.0)],
    "control.lock_gain": [Range(0.0, 10.0, lo_open=True)],
    "control.lock_max_modulation": [Range(0.0, 0.5, lo_open=True)],
    "control.lock_integral_time": [Range(0.0, 600.0)],
    "control.lock_tolerance_deg": [Range(0.0, 45.0, lo_open=True)],
    "control.lock_dwell": [Range(0.0, 60.0)],
    "control.lock_energy_bound": [Range(0.0, 100.0, lo_open=True)],
    **{f"uncertainty.{n}": [Range(-0.5, 0.5)]
       for n in ("mass_error", "inertia_error", "thrust_gain_error")},
    **{f"uncertainty.wind_mean[{i}]": [Range(-20.0, 20.0)] for i in range(3)},
    "uncertainty.wind_gust_intensity": [Range(0.0, 10.0)],
    "uncertainty.gust_seed": [Range(0, 2**32 - 1, integer=True)],
    "uncertainty.drag_coefficient": [Range(0.0, 10.0)],
    # whole control steps only (1 ms at the default 1 kHz; 10 ms at 100 Hz), up to 0.1 s
    "uncertainty.measurement_delay": [Range(0.0, 0.1, unit=1e-3),
                                      Range(0.0, 0.1, unit=1e-2,
                                            context={"sim.control_rate": 100.0})],
    "control.lock_hold_height": [Range(0.05, 100.0)],
    # 0 is off, then [0.5, 50] rad/s (0 and (0, 0.5): tests/test_disturbance_observer.py)
    "control.disturbance_observer": [Range(0.5, 50.0)],
    "estimation.measurement_noise": [Range(0.0, 1.0)],
    # off, the rate is not tied to sim.control_rate (tests/test_plate_motion.py)
    "estimation.measurement_rate": [Range(1.0, 10_000.0)],
    "estimation.initial_period_error": [Range(-0.5, 0.5)],
    "estimation.initial_amplitude_error": [Range(-0.5, 0.5)],
    "estimation.initial_phase_error": [Range(-math.pi, math.pi)],
    "estimation.initial_harmonics_error": [Range(-0.5, 0.5)],
    # The sea (docs/deck.md): the steepness 2π·Hs/(g·Tp²) ≤ 1/15 caps Hs at short Tp, so
    # each edge is taken where the other field leaves it reachable (the cap: test_sea_state).
    "sea.significant_height": [Range(0.0, 8.0, lo_open=True, context={"sea.peak_period": 10.0})],
    "sea.peak_period": [Range(2.0, 25.0, context={"sea.significant_height": 0.1})],
    "sea.gamma": [Range(1.0, 7.0)],
    "sea.heading": [Range(-360.0, 360.0)],
    "sea.seed": [Range(0, 2**32 - 1, integer=True)],
    "sea.n_components": [Range(1, 1024, integer=True)],
    "sea.attitude_noise": [Range(0.0, 5.0)],
    "control.deck_quiet_rate": [Range(0.0, 5.0, lo_open=True)],
    "control.deck_quiet_tilt": [Range(0.0, 20.0, lo_open=True)],
}
CHOICES: dict[str, tuple[str, ...]] = {
    "control.family": ("roll", "pitch"),
    "control.schedule": ("time", "phase"),
    "control.landing": ("paper", "phase-locked"),
    "control.lateral": ("ignored", "stabilized"),
    "control.kappa2": ("corrected", "printed"),
    "control.deck_timing": ("predicted", "on-arrival"),
    "sim.plant": ("model28", "rigid_body"),
    "sea.spectrum": ("jonswap", "pierson-moskowitz"),
    "sea.vessel": ("patrol-30", "osv-60"),
}
BOOLEANS = ("noise.enabled", "control.altitude_feedforward", "estimation.enabled",
            "sea.enabled")


def _leaf_paths() -> set[str]:
    """Every settable leaf of a Scenario, from the dataclass fields (vectors per entry)."""
    out = set()
    default = Scenario()
    for group in fields(Scenario):
        obj = getattr(default, group.name)
        for f in fields(obj):
            value = getattr(obj, f.name)
            if isinstance(value, tuple):
                out |= {f"{group.name}.{f.name}[{i}]" for i in range(len(value))}
            else:
                out.add(f"{group.name}.{f.name}")
    return out


def test_every_field_has_a_range_test():
    covered = set(NUMERIC) | set(CHOICES) | set(BOOLEANS)
    leaves = _leaf_paths()
    assert leaves - covered == set(), "fields without a range test"
    assert covered - leaves == set(), "range tests of fields that do not exist"


def _document(path: str, value: Any, context: dict[str, Any]) -> dict:
    """A scenario document with ``path`` set to ``value`` on top of ``context``."""
    doc: dict[str, dict[str, Any]] = {}
    defaults = Scenario().to_dict()
    for p, v in [*context.items(), (path, value)]:
        group, key = p.split(".")
        name, _, index = key.partition("[")
        if index:
            vec = list(doc.get(group, {}).get(name, defaults[group][name]))
            vec[int(index.rstrip("]"))] = v
            v = vec
        doc.setdefault(group, {})[name] = v
    return doc


def _read(s: Scenario, path: str) -> Any:
    group, key = path.split(".")
    name, _, index = key.partition("[")
    value = getattr(getattr(s, group), name)
    return value[int(index.rstrip("]"))] if index else value


def _step(edge: float, r: Range) -> float:
    """Just past an edge: one unit for integers, a part in 10⁶ (at least 10⁻⁶) otherwise."""
    if r.unit is not None:
        return r.unit
    return 1 if r.integer else 1e-6 * max(1.0, abs(edge))


def _cases():
    for path, ranges in NUMERIC.items():
        for k, r in enumerate(ranges):
            lo, hi = r.lo, r.hi
            dlo, dhi = _step(lo, r), _step(hi, r)
            yield path, k, "below lo", lo - dlo, False
            yield path, k, "at lo", lo, not r.lo_open
            yield path, k, "inside lo", lo + dlo, True
            yield path, k, "inside hi", hi - dhi, True
            yield path, k, "at hi", hi, not r.hi_open
            yield path, k, "above hi", hi + dhi, False


@pytest.mark.parametrize(("path", "k", "where", "value", "accepted"),
                         [pytest.param(*c, id=f"{c[0]}#{c[1]}-{c[2]}") for c in _cases()])
def test_numeric_edges(path, k, where, value, accepted):
    r = NUMERIC[path][k]
    doc = _document(path, value, r.context)
    if accepted:
        s = Scenario.from_dict(doc)
        assert _read(s, path) == value
        return
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict(doc)
    at_open_edge = where in ("at lo", "at hi")
    expected = r.open_edge_path if (at_open_edge and r.open_edge_path) else path
    assert err.value.path == expected, str(err.value)
    if expected == path and not r.integer:
        # The message gives the allowed range (the tilt cap gives its own reason).
        assert "must be" in str(err.value)


@pytest.mark.parametrize("path", sorted(CHOICES))
def test_choices_take_exactly_their_names(path):
    for name in CHOICES[path]:
        assert _read(Scenario.from_dict(_document(path, name, {})), path) == name
    for bad in ("", CHOICES[path][0].upper(), CHOICES[path][0] + " "):
        with pytest.raises(ScenarioError) as err:
            Scenario.from_dict(_document(path, bad, {}))
        assert err.value.path == path


@pytest.mark.parametrize("path", BOOLEANS)
def test_booleans_take_only_true_and_false(path):
    for flag in (True, False):
        assert _read(Scenario.from_dict(_document(path, flag, {})), path) is flag
    for bad in (0, 1, "true"):
        with pytest.raises(ScenarioError) as err:
            Scenario.from_dict(_document(path, bad, {}))
        assert err.value.path == path


def test_the_amplitude_cap_is_the_tilt_cap_at_the_paper_period():
    """At T = 5 s, ν = 0.161 and atan(ν A_λ) = 30° gives A_λ ≈ 3.59 m, far below 50 m."""
    assert abs(A_MAX_T5 - 3.586) < 1e-3
    assert math.degrees(math.atan(nu_from_period(5.0) * A_MAX_T5)) == pytest.approx(30.0)


def test_duration_times_rate_is_capped_at_max_steps():
    """600 s at 1000 Hz and 60 s at 10 kHz are exactly 600 000 steps; one step more is not."""
    Scenario.from_dict({"task": {"duration": 600.0}, "sim": {"control_rate": 1000.0}})
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict({"task": {"duration": 600.0}, "sim": {"control_rate": 1000.002}})
    assert err.value.path == "task.duration" and "steps" in str(err.value)


def test_phase_locked_modulation_is_capped_by_the_tilt():
    """With phase-locked, atan(ν(1 + ε_max) A_λ) ≤ 30°: at the largest A_λ, no ε fits."""
    nu = nu_from_period(5.0)
    eps = 0.5
    a_edge = math.tan(math.radians(MAX_TILT_DEG)) / (nu * (1 + eps))
    base = {"control": {"landing": "phase-locked", "lock_max_modulation": eps}}
    Scenario.from_dict({**base, "platform": {"amplitude": a_edge * (1 - 1e-9)}})
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict({**base, "platform": {"amplitude": a_edge * (1 + 1e-6)}})
    assert err.value.path == "control.lock_max_modulation"
