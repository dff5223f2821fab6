"""Hostile input (issue 8): every bad configuration raises ScenarioError naming the field.

Nothing else may escape for bad input: no TypeError, KeyError, AttributeError, IndexError,
ZeroDivisionError, OverflowError or RecursionError. A *valid* configuration whose design
fails raises DesignError, which is a ScenarioError whose path names the group responsible.
The property-based part checks "either ScenarioError with a field path, or a run that ends
with a named status in bounded time, with finite arrays when the status is ok".
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import re
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import orbitland_viz as ov
from orbitland_viz import pipeline
from orbitland_viz.cli import main
from orbitland_viz.scenario import MAX_JSON_BYTES, Scenario, ScenarioError

STATUSES = {"ok", "diverged", "flipped", "ground"}
GROUPS = set(Scenario().to_dict())
DEFAULTS = Scenario().to_dict()
#: The time bound of issue 8 for a run at the default control rate and duration. It is
#: checked on the CPU time of this process, so other jobs on a shared CI machine cannot
#: make it flaky; the wall time has a looser bound.
RUN_BOUND_S = 2.0
WALL_BOUND_S = 6.0
#: On top, per interval of the Riccati grid the design needed: gains with a fast closed-loop
#: pole (Θ/Γ near the ends of their ranges, ~316 rad/s) need 4096 Magnus steps per period
#: instead of the paper's 64, at 0.15-0.7 ms each on the 2-core machine (18 × 18
#: Hamiltonian products; the first solve of that size in a process is the slowest).
DESIGN_S_PER_INTERVAL = 1e-3
SRC = Path(ov.__file__).parent
#: ORBITLAND_FUZZ_EXAMPLES=2000 turns the property tests into a (random) campaign; the
#: default is a small, derandomized run that keeps CI fast and reproducible.
EXAMPLES = int(os.environ.get("ORBITLAND_FUZZ_EXAMPLES", "0")) or None


def _fields():
    for group, values in DEFAULTS.items():
        for key, default in values.items():
            yield f"{group}.{key}", default


def _hostile_for(default):
    """Values that must be refused for a field whose valid default is ``default``."""
    common = [None, {}, {"a": 1}, "", "x" * 10_000, [[[[[]]]]], object()]
    if isinstance(default, bool):
        return [*common, 1, 0, 1.0, "true", "yes", [True]]
    if isinstance(default, str):
        return [*common, 1, True, 1.5, [default], default.upper() + "!", "\ud800"]
    if isinstance(default, list) and not default:      # platform.harmonics: rows [k, A, ϑ]
        return [*common[:4], 0.1, True, "2,0.1,0", [0.1], [[0.1]], [[2, 0.1]],
                [[2, 0.01, 0.0, 1.0]], [[1, 0.01, 0.0]], [[9, 0.01, 0.0]], [[2.5, 0.01, 0.0]],
                [[True, 0.01, 0.0]], [[2, math.nan, 0.0]], [[2, math.inf, 0.0]],
                [[2, -0.01, 0.0]], [[2, 0.01, 1e300]], [[2, "0.01", 0.0]], [[10**400, 0.01, 0]],
                [[2, 0.01, 0.0]] * 2, [[2, 0.01, 0.0]] * 100_000, [None], np.array(0.1),
                {"0": [2, 0.01, 0.0]}, [{"k": 2}], [[2, 3.0, 0.0]]]
    if isinstance(default, list):
        n = len(default)
        return [*common[:4], 0.1, True, "0.1" * n, [], [0.1] * (n - 1), [0.1] * (n + 1),
                [0.1] * 100_000, [[0.1]] * n, [None] * n, ["0.1"] * n, [True] * n,
                [math.nan] * n, [math.inf] * n, [-1.0] * n, [0.0] * n, [1e300] * n,
                np.array(0.1), {str(i): 0.1 for i in range(n)}]
    if isinstance(default, int):     # noise.seed
        return [*common, True, 1.5, -1, 2**32, 10**400, "3", math.nan, math.inf, [3]]
    return [*common, "5", "nan", True, False, [1.0], math.nan, math.inf, -math.inf,
            10**400, -(10**400), 1e308 * 10, 1e12, -1e12, np.array([1.0, 2.0])]


def _assert_names_path(err: ScenarioError, path: str) -> None:
    msg = str(err)
    assert err.path == path, (err.path, msg)
    assert msg.startswith(path + " = "), msg
    assert len(msg) < 600, msg        # bounded however large the value
    assert err.allowed and err.allowed in msg


#: Vectors whose entries may be negative or zero (a wind blows either way): [-1.0]*n and
#: [0.0]*n are valid there.
SIGNED_VECTORS = {"uncertainty.wind_mean"}


@pytest.mark.parametrize(("path", "default"), list(_fields()))
def test_every_field_refuses_hostile_values_by_name(path, default):
    group, key = path.split(".")
    for value in _hostile_for(default):
        if path in SIGNED_VECTORS and isinstance(value, list) and len(value) == len(default) \
                and all(not isinstance(v, bool) and v in (-1.0, 0.0) for v in value):
            Scenario.from_dict({group: {key: value}})       # valid here
            continue
        with pytest.raises(ScenarioError) as err:
            Scenario.from_dict({group: {key: value}})
        _assert_names_path(err.value, path if not isinstance(default, list)
                           else err.value.path)
        assert err.value.path == path or err.value.path.startswith(path + "["), err.value
        # The constructors refuse the same values with the same path.
        with pytest.raises(ScenarioError) as err2:
            type(getattr(Scenario(), group))(**{key: value})
        assert err2.value.path == err.value.path


@pytest.mark.parametrize("path", [p for p, d in _fields() if isinstance(d, float)])
def test_numpy_numbers_are_numbers(path):
    group, key = path.split(".")
    default = DEFAULTS[group][key]
    s = Scenario.from_dict({group: {key: np.float64(default)}})
    assert getattr(getattr(s, group), key) == default
    if float(default).is_integer():
        s = Scenario.from_dict({group: {key: np.int64(int(default))}})
        assert getattr(getattr(s, group), key) == default


@pytest.mark.parametrize(
    ("doc", "path", "hint"),
    [
        ([], "scenario", "JSON object"),
        ("platform", "scenario", "JSON object"),
        (None, "scenario", "JSON object"),
        (3, "scenario", "JSON object"),
        (True, "scenario", "JSON object"),
        ({"platform": None}, "platform", "JSON object"),
        ({"gains": [0.1] * 4}, "gains", "JSON object"),
        ({"task": "fast"}, "task", "JSON object"),
        ({"weather": {}}, "weather", "unknown group"),
        ({"Platform": {}}, "Platform", "unknown group"),
        ({"": {}}, "''", "unknown group"),
        ({1: {}}, "1", "unknown group"),
        ({"platform": {"period": 5, "Period": 5}}, "platform.Period", "unknown key"),
        ({"gains": {"gamma": [0.1] * 4, "theta_extra": 1}}, "gains.theta_extra", "unknown key"),
        ({"platform": {("a",): 1}}, "platform.('a',)", "unknown key"),
        ({"x" * 5000: {}}, "'xxxxxxxxxx", "unknown group"),
    ],
)
def test_wrong_shapes_missing_and_extra_keys(doc, path, hint):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict(doc)
    assert err.value.path.startswith(path), err.value
    assert hint in str(err.value) and len(str(err.value)) < 600


def test_missing_groups_and_keys_take_defaults():
    assert Scenario.from_dict({}) == Scenario()
    assert Scenario.from_dict({g: {} for g in GROUPS}) == Scenario()
    s = Scenario.from_dict({"task": {"duration": 10.0, "ramp_end": 8.0}})
    assert s.task.ramp_start == 5.0 and s.platform == ov.Platform()


@pytest.mark.parametrize(
    ("doc", "path", "hint"),
    [
        # a ramp that ends before (or when) it starts
        ({"task": {"ramp_start": 30, "ramp_end": 20}}, "task.ramp_end", "before it starts"),
        ({"task": {"ramp_start": 10, "ramp_end": 10}}, "task.ramp_end", "before it starts"),
        ({"task": {"ramp_start": 50}}, "task.ramp_end", "ramp_start = 50"),
        # a landing altitude at or below the ground
        ({"task": {"landing_altitude": 0}}, "task.landing_altitude", "ground"),
        ({"task": {"landing_altitude": -1e-9}}, "task.landing_altitude", "ground"),
        # a vehicle that starts at or below the ground
        ({"initial_state": {"z": 0.0}}, "initial_state.z", "above the ground"),
        ({"initial_state": {"z": 1e-12}}, "initial_state.z", "above the ground"),
        # a tilt out of range: an amplitude that is fine at T = 5 s is too much at T = 1 s
        ({"platform": {"amplitude": 3.0, "period": 1.0}}, "platform.amplitude", "30°"),
        ({"initial_state": {"theta": -1.5}}, "initial_state.theta", "flip"),
        # each valid, together over the memory cap
        ({"task": {"duration": 600}, "sim": {"control_rate": 1001}}, "task.duration", "steps"),
        ({"task": {"duration": 120}, "sim": {"control_rate": 10_000}}, "task.duration",
         "at most 600000"),
    ],
)
def test_combinations_that_are_impossible_together(doc, path, hint):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict(doc)
    _assert_names_path(err.value, path)
    assert hint in str(err.value), err.value


def test_constructors_and_helpers_refuse_with_a_path():
    cases = [
        (lambda: ov.Platform(period="5"), "platform.period"),
        (lambda: ov.Gains(gamma=np.array(0.1)), "gains.gamma"),
        (lambda: ov.Gains(theta=None), "gains.theta"),
        (lambda: ov.Gains(theta=iter([1.0] * 9)), "gains.theta"),
        (lambda: ov.Vehicle(inertia=(1.0, 1.0)), "vehicle.inertia"),
        (lambda: ov.Noise(seed=2.5), "noise.seed"),
        (lambda: ov.Scenario(platform=None), "platform"),
        (lambda: ov.Scenario(gains={"gamma": [1] * 4}), "gains"),
        (lambda: ov.Scenario().replace(weather=1), "weather"),
        (lambda: ov.Scenario().with_values("platform.wobble", 1), "platform.wobble"),
        (lambda: ov.Scenario().with_values("nope", 1), "nope"),
        (lambda: ov.Scenario().with_values(3, 1), "3"),
        (lambda: ov.Scenario().with_values(None, 1), "None"),
        (lambda: ov.presets.get(None), "preset"),
    ]
    for make, path in cases:
        with pytest.raises(ScenarioError) as err:
            make()
        assert err.value.path == path, (path, err.value)


def test_hostile_reprs_never_break_the_message():
    class Evil:
        def __repr__(self):
            raise RuntimeError("no")

    deep: list = []
    cur = deep
    for _ in range(10_000):          # deeper than the interpreter's recursion limit
        cur.append([])
        cur = cur[0]
    for value in (Evil(), deep, "é" * 10**6, list(range(10**6))):
        with pytest.raises(ScenarioError) as err:
            Scenario.from_dict({"platform": {"period": value}})
        assert err.value.path == "platform.period" and len(str(err.value)) < 300


@pytest.mark.parametrize(
    ("text", "hint"),
    [
        ("", "not valid JSON"),
        ("   ", "not valid JSON"),
        ("{platform: 1}", "not valid JSON"),
        ('{"platform": {"period": 5}', "not valid JSON"),
        (b"\xff\xfe\x00garbage", "not valid JSON"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "not valid JSON"),
        ("[" * 5000 + "]" * 5000, "not valid JSON"),
        ('{"a":' * 3000 + "1" + "}" * 3000, "not valid JSON"),
        ('{"platform": {"period": ' + "9" * 5000 + "}}", "not valid JSON"),
        ("null", "JSON object"),
        ("[1, 2]", "JSON object"),
        ('"scenario"', "JSON object"),
        (" " * (MAX_JSON_BYTES + 1), "at most"),
        (b"{" + b" " * MAX_JSON_BYTES + b"}", "at most"),
        ('{"x": "' + "é" * (MAX_JSON_BYTES // 2) + '"}', "at most"),   # bytes, not chars
    ],
)
def test_hostile_json_documents(text, hint):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_json(text)
    assert err.value.path == "scenario", err.value
    assert hint in str(err.value) and len(str(err.value)) < 600


@pytest.mark.parametrize(
    ("text", "path"),
    [
        ('{"platform": {"period": NaN}}', "platform.period"),
        ('{"platform": {"period": Infinity}}', "platform.period"),
        ('{"platform": {"period": -Infinity}}', "platform.period"),
        ('{"platform": {"period": 1e999}}', "platform.period"),
        ('{"platform": {"period": ' + "9" * 400 + "}}", "platform.period"),
        ('{"platform": {"period": ' + "[" * 500 + "]" * 500 + "}}", "platform.period"),
        ('{"gains": {"gamma": [' + ",".join(["0.1"] * 5000) + "]}}", "gains.gamma"),
        ('{"\\ud800": {}}', "'\\ud800'"),
        ('{"noise": {"seed": 1e300}}', "noise.seed"),
    ],
)
def test_hostile_json_values_name_their_field(text, path):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_json(text)
    assert err.value.path == path, err.value


@pytest.mark.parametrize("thing", [None, 3, {"platform": {}}, ["{}"], Path("x.json")])
def test_from_json_refuses_non_text(thing):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_json(thing)
    assert err.value.path == "scenario"


def test_errors_pickle_with_their_fields():
    try:
        Scenario.from_dict({"platform": {"period": -1}})
    except ScenarioError as exc:
        back = pickle.loads(pickle.dumps(exc))
        assert (back.path, back.value, back.allowed, str(back)) == (
            exc.path, exc.value, exc.allowed, str(exc))
    e = ov.DesignError("no stabilizing solution", "gains", (0.1,) * 4)
    back = pickle.loads(pickle.dumps(e))
    assert (str(back), back.path, back.reason) == (str(e), "gains", "no stabilizing solution")


# --- valid configurations whose design fails -------------------------------------------

def test_design_error_is_a_scenario_error():
    assert issubclass(ov.DesignError, ScenarioError) and issubclass(ov.DesignError, ValueError)
    assert pipeline.DesignError is ov.DesignError
    e = ov.DesignError("the plain reason")
    assert str(e) == "gains: the plain reason" and e.path == "gains"


@pytest.mark.parametrize(
    ("doc", "path", "words"),
    [
        ({"platform": {"amplitude": 1e-12}}, "platform", "not controllable"),
        ({"gains": {"gamma": [5e-324] * 4}}, "gains", "Riccati"),      # Γ⁻¹ overflows
        ({"vehicle": {"mass": 1e-12}}, "vehicle.mass", "not regular"),
    ],
)
def test_failing_designs_raise_design_error_naming_the_group(doc, path, words):
    s = Scenario.from_dict(doc)        # each is valid on its own
    with pytest.raises(ScenarioError) as err:
        ov.run(s)
    assert isinstance(err.value, ov.DesignError)
    assert err.value.path == path and str(err.value).startswith(path + ": ")
    assert words in err.value.reason


@pytest.mark.parametrize("doc", [
    {"gains": {"gamma": [1e-12] * 4}}, {"gains": {"gamma": [1e6] * 4}},
    {"gains": {"theta": [1e-300] * 9}}, {"gains": {"theta": [1e6] * 9}},
    {"gains": {"gamma": [1e-6, 1e6, 1e-6, 1e6], "theta": [1e6, 1e-6] * 4 + [1.0]}},
    {"platform": {"period": 120.0}}, {"platform": {"period": 0.5, "amplitude": 1e-3}},
    {"platform": {"amplitude": 1e-6}}, {"vehicle": {"mass": 100.0}},
])
def test_extreme_but_valid_values_are_refused_by_group_or_run(run1, doc):
    """Whether the solver copes with these may change; the contract may not."""
    check_case(doc)


def test_run_and_design_refuse_non_scenarios_and_foreign_designs(design1):
    for thing in (None, {}, "paper-case1", Scenario().to_dict()):
        with pytest.raises(ScenarioError, match="must be a Scenario"):
            ov.run(thing)
        with pytest.raises(ScenarioError, match="must be a Scenario"):
            ov.design(thing)
    other = Scenario().with_values("platform.period", 4.0)
    for bad in (3, "design", other):       # `other` is a Scenario, not a Design
        with pytest.raises(ScenarioError) as err:
            ov.run(Scenario(), design_result=bad)
        assert err.value.path == "design_result"
    with pytest.raises(ScenarioError, match="design_result"):
        ov.run(other, design_result=design1)
    # The basin sweep flies a handed-in design as run() does, so it refuses the same ones
    # before starting a single simulation.
    from orbitland_viz import basin
    for bad in (3, other):
        with pytest.raises(ScenarioError) as err:
            basin.sweep(Scenario(), grid=2, workers=1, design_result=bad)
        assert err.value.path == "design_result"
    with pytest.raises(ScenarioError, match="design_result"):
        basin.sweep(other, grid=2, workers=1, design_result=design1)


# --- property-based: generated scenarios around the presets ----------------------------

_HOSTILE = st.one_of(
    st.none(), st.booleans(), st.text(max_size=8),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e308, -1e308, 5e-324,
                     10**30, [], {}, [1.0], [[0.1] * 4]]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**20), max_value=10**20),
)


def _near(default):
    """A plausible value near a field's default: scaled, offset or resampled."""
    if isinstance(default, bool):
        return st.booleans()
    if isinstance(default, str):
        return st.sampled_from(["roll", "pitch", "time", "phase", "paper", "phase-locked"])
    if isinstance(default, list):
        return st.lists(st.floats(min_value=1e-3, max_value=1e4), min_size=len(default),
                        max_size=len(default))
    if isinstance(default, int):
        return st.integers(min_value=0, max_value=2**32 - 1)
    return st.one_of(
        st.floats(min_value=0.5, max_value=2.0).map(lambda f, d=default: d * f),
        st.floats(min_value=-2.0, max_value=3.0).map(lambda f, d=default: d * f),
        st.floats(min_value=-5.0, max_value=5.0).map(lambda f, d=default: d + f),
    )


_FIELDS = list(_fields())


@st.composite
def scenario_docs(draw):
    """A preset's dictionary with a few fields changed, some to hostile values."""
    doc = json.loads(json.dumps(draw(st.sampled_from([
        ov.presets.get(n).to_dict() for n in ov.presets.names()]))))
    # Keep most runs at the default duration and rate (the 2 s bound), vary a few fields.
    for path, default in draw(st.lists(st.sampled_from(_FIELDS), min_size=1, max_size=3,
                                       unique_by=lambda f: f[0])):
        group, key = path.split(".")
        value = draw(st.one_of(_near(default), _near(default), _near(default), _HOSTILE)
                     if path not in ("task.duration", "sim.control_rate")
                     else st.one_of(_near(default), _HOSTILE))
        doc[group][key] = value
    if draw(st.integers(0, 9)) == 0:     # now and then a structural fault
        kind = draw(st.sampled_from(["drop_group", "extra_key", "extra_group"]))
        if kind == "drop_group":
            doc.pop(draw(st.sampled_from(sorted(doc))))
        elif kind == "extra_key":
            doc[draw(st.sampled_from(sorted(doc)))][draw(st.text(min_size=1, max_size=6))] = 1
        else:
            doc[draw(st.text(min_size=1, max_size=6))] = {}
    return doc


def check_case(doc) -> tuple[str, float]:
    """The contract of issue 8 for one document: ("rejected"|status, seconds)."""
    try:
        scenario = Scenario.from_dict(doc)
    except ScenarioError as exc:
        msg = str(exc)
        assert exc.path and msg.startswith(exc.path + " = "), msg
        root = re.split(r"[.\[]", exc.path)[0]
        assert root in GROUPS or root == "scenario" or "unknown group" in msg, msg
        return "rejected", 0.0
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        result = ov.run(scenario)
    except ov.DesignError as exc:
        assert exc.path.split(".")[0] in GROUPS and str(exc).startswith(exc.path + ": ")
        return "rejected", time.perf_counter() - w0
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    assert result.status in STATUSES, result.status
    assert result.reason
    if result.status == "ok":
        for name, arr in result.arrays().items():
            assert np.all(np.isfinite(arr)), name
    scale = max(1.0, scenario.n_steps / Scenario().n_steps)
    design = DESIGN_S_PER_INTERVAL * result.design.riccati.n_intervals
    assert cpu < RUN_BOUND_S * scale + design, (cpu, scenario.to_dict())
    assert wall < WALL_BOUND_S * scale + 2 * design, (wall, scenario.to_dict())
    return result.status, wall


@settings(max_examples=EXAMPLES or 60, deadline=None, derandomize=EXAMPLES is None,
          database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(scenario_docs())
def test_generated_scenarios_are_refused_by_name_or_run_to_a_named_status(run1, doc):
    outcome, _ = check_case(doc)      # run1: the kernel is compiled before anything is timed
    event(outcome)


@settings(max_examples=EXAMPLES or 40, deadline=None, derandomize=EXAMPLES is None,
          database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(), st.integers(), st.text(max_size=10)),
    lambda inner: st.one_of(st.lists(inner, max_size=5),
                            st.dictionaries(st.text(max_size=12), inner, max_size=5)),
    max_leaves=30,
))
def test_arbitrary_json_values_never_escape(value):
    """Any JSON value at all: a Scenario or a ScenarioError, nothing else."""
    for doc in (value, {"platform": value}, {"gains": {"theta": value}}):
        try:
            Scenario.from_dict(doc)
        except ScenarioError as exc:
            assert str(exc).startswith(exc.path)
        try:
            Scenario.from_json(json.dumps(doc))
        except ScenarioError as exc:
            assert str(exc).startswith(exc.path)


# --- the CLI with hostile input: exit 2 and one line, never a traceback ----------------

def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"", "not valid JSON"),
        (b"\x00\x01\x02\xff" * 100, "not valid JSON"),
        (b"[" * 50_000, "not valid JSON"),
        (b'{"platform": {"period": NaN}}', "platform.period"),
        (b'{"task": {"duration": 600}, "sim": {"control_rate": 10000}}', "task.duration"),
        (b" " * (MAX_JSON_BYTES + 1), "at most"),
        (b'{"platform": {"period": "' + b"9" * 1000 + b'"}}', "platform.period"),
    ],
)
def test_cli_hostile_config_files(tmp_path, capsys, content, needle):
    cfg = tmp_path / "bad.json"
    cfg.write_bytes(content)
    out = tmp_path / "r.npz"
    assert main(["simulate", "--config", str(cfg), "--out", str(out)]) == 2
    line = _one_line(capsys)
    assert needle in line and len(line) < 700
    assert not out.exists()


def test_cli_config_that_is_a_folder_or_device(tmp_path, capsys):
    for cfg in (tmp_path, Path("/dev/zero")):
        assert main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "r.npz")]) == 2
        assert "not a regular file" in _one_line(capsys)


def test_cli_design_failure_is_one_line_exit_1(tmp_path, capsys):
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"platform": {"amplitude": 1e-12}}))
    out = tmp_path / "r.npz"
    assert main(["simulate", "--config", str(cfg), "--out", str(out)]) == 1
    line = _one_line(capsys)
    assert "design failed: platform: " in line
    assert not out.exists()


# --- security defaults -----------------------------------------------------------------

def _sources():
    files = [*sorted(SRC.rglob("*.py")), SRC.parent / "app.py"]
    return [(p, p.read_text()) for p in files if p.exists()]


def test_npz_files_are_only_loaded_without_pickle():
    for path, text in _sources():
        for m in re.finditer(r"np\.load\((.*)", text):
            assert "allow_pickle=False" in m.group(1), f"{path}: {m.group(0)}"


def test_no_pickle_eval_or_unsafe_yaml_on_inputs():
    bad = re.compile(r"^\s*(import pickle|from pickle|import marshal|import shelve)|"
                     r"\b(eval|exec)\(|pickle\.loads?\(|yaml\.load\(|torch\.load\(",
                     re.MULTILINE)
    for path, text in _sources():
        hit = bad.search(text)
        assert hit is None, f"{path}: {hit.group(0)}"


def test_save_npz_writes_exactly_the_given_path_and_loads_without_pickle(tmp_path, run1):
    path = tmp_path / "RUN.NPZ"          # numpy alone would write RUN.NPZ.npz
    run1.save_npz(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["RUN.NPZ"]
    with np.load(path, allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)


def test_cli_writes_only_where_asked(tmp_path, capsys, monkeypatch):
    cfg = tmp_path / "in" / "c.json"
    cfg.parent.mkdir()
    cfg.write_text(Scenario().with_values("task.duration", 0.5).to_json())
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    out, summ = tmp_path / "o" / "run.NPZ", tmp_path / "s" / "summary"
    out.parent.mkdir()
    summ.parent.mkdir()
    assert main(["simulate", "--config", str(cfg), "--out", str(out),
                 "--summary", str(summ)]) == 0
    capsys.readouterr()
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    assert written == ["in/c.json", "o/run.NPZ", "s/summary"]
    json.loads(summ.read_text())


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--summary", "{tmp}/missing/s.json"], "--summary"),
        (["--summary", "{tmp}"], "is a folder"),
        (["--summary", "{tmp}/run.npz"], "same file"),
    ],
)
def test_cli_refuses_bad_summary_paths_before_running(tmp_path, capsys, monkeypatch, extra,
                                                     needle):
    out = tmp_path / "run.npz"
    args = ["simulate", "--preset", "paper-case1", "--out", str(out)]
    args += [a.replace("{tmp}", str(tmp_path)) for a in extra]
    calls = []                                 # refused before any design or simulation
    monkeypatch.setattr(pipeline, "run", lambda *a, **k: calls.append("run"))
    monkeypatch.setattr(pipeline, "design", lambda *a, **k: calls.append("design"))
    assert main(args) == 2
    assert calls == []
    line = _one_line(capsys)
    assert needle in line
    assert list(tmp_path.iterdir()) == []


def test_cli_refuses_an_out_folder(tmp_path, capsys):
    (tmp_path / "x.npz").mkdir()
    assert main(["simulate", "--preset", "paper-case1", "--out", str(tmp_path / "x.npz")]) == 2
    assert "is a folder" in _one_line(capsys)


#: The Scenario's groups, counted from the dataclass (one more is a bad positional call).
N_GROUPS = len(dataclasses.fields(ov.Scenario))


def test_constructor_signature_errors_are_scenario_errors():
    cases = [
        (lambda: ov.Platform(wobble=1), "platform.wobble", "unknown key"),
        (lambda: ov.Gains(gama=(0.1,) * 4), "gains.gama", "unknown key"),
        (lambda: ov.Platform(0.5, 5.0, 0.1, 0.0, 0.0, (), 0.0, 0.0, 0.0, 0.0, (), (), 0.0,
                             0.0, 0.0, 0.0, 7), "platform", "at most 16"),
        (lambda: ov.Task(60.0, duration=60.0), "task.duration", "twice"),
        (lambda: ov.Scenario(weather={}), "weather", "unknown group"),
        (lambda: ov.Scenario(*[None] * (N_GROUPS + 1)), "scenario", f"at most {N_GROUPS}"),
    ]
    for make, path, hint in cases:
        with pytest.raises(ScenarioError) as err:
            make()
        assert err.value.path == path and hint in str(err.value), err.value
    assert ov.Platform(0.4, 4.0).period == 4.0           # positional arguments still work
