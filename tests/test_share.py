"""Shareable configuration codes, links and JSON upload (orbitland_viz.share)."""

from __future__ import annotations

import base64
import json
import math
import zlib

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import orbitland_viz as ov
from orbitland_viz import presets, share
from orbitland_viz.scenario import MAX_JSON_BYTES, ScenarioError


def _code_of(payload: bytes) -> str:
    return share.PREFIX + base64.urlsafe_b64encode(zlib.compress(payload, 9)).decode().rstrip("=")


@pytest.mark.parametrize("name", presets.names())
def test_presets_round_trip(name):
    s = presets.get(name)
    code = share.encode(s)
    assert code.startswith(share.PREFIX)
    assert share.decode(code) == s
    # URL-safe: nothing that would need escaping in a query string.
    assert all(c.isalnum() or c in "-_." for c in code)


def test_default_code_is_short_and_only_differences_are_stored():
    code = share.encode(ov.Scenario())
    assert len(code) < 40
    assert share.differences(ov.Scenario()) == {}
    assert share.differences(presets.get("paper-case2")) == {"noise": {"enabled": True}}
    assert len(share.encode(presets.get("paper-case2"))) < 60


_FIELDS = {
    "platform.amplitude": st.floats(0.01, 1.0),
    "platform.period": st.floats(2.0, 20.0),
    "platform.phase": st.floats(-3.0, 3.0),
    "gains.gamma": st.lists(st.floats(1e-3, 10.0), min_size=4, max_size=4),
    "gains.theta": st.lists(st.floats(1e-3, 5000.0), min_size=9, max_size=9),
    "vehicle.mass": st.floats(0.2, 5.0),
    "vehicle.inertia": st.lists(st.floats(0.01, 10.0), min_size=3, max_size=3),
    "initial_state.x": st.floats(-2.0, 2.0),
    "initial_state.z": st.floats(-5.0, -0.5),
    "initial_state.psi": st.floats(-6.0, 6.0),
    "initial_state.xdot": st.floats(-2.0, 2.0),
    "task.duration": st.floats(1.0, 120.0),
    "task.ramp_start": st.floats(0.0, 10.0),
    "task.plate_size": st.floats(0.1, 2.0),
    "noise.enabled": st.booleans(),
    "noise.sigma_translational": st.floats(0.0, 0.1),
    "noise.seed": st.integers(0, 2**32 - 1),
    "sim.control_rate": st.floats(100.0, 2000.0),
    "control.family": st.sampled_from(["roll", "pitch"]),
    "control.schedule": st.sampled_from(["time", "phase"]),
    "control.altitude_feedforward": st.booleans(),
}


@st.composite
def scenarios(draw):
    s = ov.Scenario()
    for path in draw(st.lists(st.sampled_from(sorted(_FIELDS)), max_size=8, unique=True)):
        try:
            s = s.with_values(path, draw(_FIELDS[path]))
        except ScenarioError:
            assume(False)
    return s


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_random_valid_scenarios_round_trip(s):
    code = share.encode(s)
    back = share.decode(code)
    assert back == s
    assert back.to_dict() == s.to_dict()  # floats survive exactly (JSON repr)
    assert share.decode(share.link("http://127.0.0.1:8080/", s)) == s


@pytest.mark.parametrize(
    "bad",
    [
        "", "ol1.", "ol1", "ol2.eNqrrgUAAXUA-Q", "OL1.eNqrrgUAAXUA-Q", "eNqrrgUAAXUA-Q",
        "ol1.eNqrrgUAAXUA-Q!", "ol1.eNqr rgUAAXUA-Q", "ol1.eNqrrgUAAXUA+Q", "ol1.eNqrrgUAAXUA-Q==",
        "ol1.eNqrrgUAAXUA", "ol1.eNqrrgUAAXUA-R", "ol1.eNqrrgUAAXUA-QAA", "ol1.A",
        "ol1.éé", "ol1.\x00", "http://host/?other=1", "?config=", "ol1.eNqrrgUAAXUA-Q\n#x",
        _code_of(b"not json"), _code_of(b"[1, 2]"), _code_of(b"\xff\xfe"),
        _code_of(b'{"bogus": {}}'), _code_of(b'{"platform": {"period": -1}}'),
        _code_of(b'{"platform": 3}'), _code_of(b"[" * 10000 + b"]" * 10000),
        _code_of(b'{"noise": {"seed": 1e400}}'),
        share.PREFIX + base64.urlsafe_b64encode(b"\x00" * 30).decode(),
    ],
)
def test_bad_codes_raise_scenario_error(bad):
    with pytest.raises(ScenarioError) as info:
        share.decode(bad)
    assert str(info.value)  # a message, on which the GUI can show one line


@pytest.mark.parametrize("bad", [None, 123, 1.5, ["ol1."], {"config": "x"}, b"\xff\xfe"])
def test_non_text_codes_raise_scenario_error(bad):
    with pytest.raises(ScenarioError):
        share.decode(bad)


def test_bytes_code_is_accepted():
    code = share.encode(presets.get("paper-case2"))
    assert share.decode(code.encode()) == presets.get("paper-case2")
    assert share.decode(f"  {code}\n") == presets.get("paper-case2")  # pasted with spaces


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200) | st.text(alphabet="ol1.AZaz09-_=", max_size=80)
       | st.binary(max_size=120).map(lambda b: share.PREFIX + base64.urlsafe_b64encode(b)
                                     .decode().rstrip("=")))
def test_arbitrary_text_decodes_or_raises_scenario_error(text):
    try:
        s = share.decode(text)
    except ScenarioError:
        return
    assert isinstance(s, ov.Scenario)


def test_zip_bomb_is_refused_before_expanding():
    # 1 MB of spaces inside valid JSON compresses to ~1 kB: a code under the length cap
    # that must be refused by the decompression cap, not parsed.
    bomb = b'{"task": {' + b" " * 1_000_000 + b"}}"
    code = _code_of(bomb)
    assert len(code) < share.MAX_CODE_CHARS
    with pytest.raises(ScenarioError, match="expands to more than"):
        share.decode(code)


def test_oversized_codes_are_refused_by_length():
    big = _code_of(b'{"task": {' + b" " * 50_000_000 + b"}}")
    assert len(big) > share.MAX_CODE_CHARS
    with pytest.raises(ScenarioError, match="at most"):
        share.decode(big)
    with pytest.raises(ScenarioError, match="at most"):
        share.decode("ol1." + "A" * (share.MAX_CODE_CHARS + 4))
    with pytest.raises(ScenarioError, match="at most"):
        share.decode("x" * 10**7)


def test_link_sets_the_config_parameter():
    s = presets.get("paper-case2")
    code = share.encode(s)
    assert share.link("http://127.0.0.1:8080/", s) == "http://127.0.0.1:8080/?config=" + code
    keep = share.link("http://h:1/app?dark=1&config=old#top", s)
    assert keep == f"http://h:1/app?dark=1&config={code}#top"
    assert share.code_from_url(keep) == code
    assert share.code_from_url("http://h/") is None
    assert share.code_from_url("?config=" + code) == code
    assert share.decode(keep) == s


def test_scenario_json_and_upload_round_trip(run1):
    s = presets.get("paper-case2").with_values("platform.period", 4.0)
    assert share.load_json(share.scenario_json(s)) == s
    assert share.load_json(share.scenario_json(s).encode()) == s
    assert share.load_json(b"\xef\xbb\xbf" + share.scenario_json(s).encode()) == s
    # A run summary (orbitland simulate --summary) uploads as its scenario.
    summary = json.dumps(run1.summary(), default=str)
    assert share.load_json(summary) == run1.scenario


@pytest.mark.parametrize(
    "bad",
    [b"", b"{", b"[]", b"null", b'{"platform": {"period": "5"}}', b"\xff", "{" * 100000,
     b" " * (MAX_JSON_BYTES + 1), 42, None],
)
def test_bad_uploads_raise_scenario_error(bad):
    with pytest.raises(ScenarioError):
        share.load_json(bad)


def test_oversized_upload_is_refused_before_parsing():
    doc = json.dumps({"task": {"duration": 10.0}}) + " " * MAX_JSON_BYTES
    with pytest.raises(ScenarioError, match=f"at most {MAX_JSON_BYTES} bytes"):
        share.load_json(doc)


def test_upload_size_counts_utf8_bytes_not_characters():
    pad = "é" * (MAX_JSON_BYTES // 2)            # half as many characters as bytes
    doc = json.dumps({"task": {"duration": 10.0}, "note": pad}, ensure_ascii=False)
    assert len(doc) < MAX_JSON_BYTES < len(doc.encode())
    with pytest.raises(ScenarioError, match=f"at most {MAX_JSON_BYTES} bytes"):
        share.load_json(doc)
    with pytest.raises(ScenarioError, match=f"at most {MAX_JSON_BYTES} bytes"):
        share.load_json(doc.encode())
    # Under the cap, non-ASCII text is parsed and validated as usual (the unknown key).
    with pytest.raises(ScenarioError, match="note"):
        share.load_json(json.dumps({"note": "é" * 10}, ensure_ascii=False))


def test_encode_refuses_non_scenarios():
    with pytest.raises(ScenarioError):
        share.encode({"platform": {}})


def test_floats_are_exact_in_codes():
    s = ov.Scenario().with_values("platform.phase", math.pi / 3 + 1e-15)
    assert share.decode(share.encode(s)).platform.phase == s.platform.phase
