"""Headless dashboard tests of the plate's harmonics (issue 14 §4): the editor in Platform
(rows added, edited, refused with the field path, removed), the realizability residual in
the Design tab, the constraint f_φ(λ) chart, and the phase portrait with both the plate's
true (λ*, λ̇*) and the realized orbit. The numbers are checked against the core
(plate_motion, the design's Realization) and, for the paper's sine, against (32c)."""

from __future__ import annotations

import json
import math

import dashboard_helpers as h
import numpy as np
import pytest

from orbitland_viz import plate_motion
from orbitland_viz.scenario import MAX_HARMONICS

WAIT = 90.0


@pytest.fixture
def dash(app):
    return h.back_to_case1(app, WAIT)


def _visible_rows(app):
    return [bool(h.gui_prop(app.server, row, "visible")) for row in app.controls.harmonic_rows]


def _portrait(app):
    return json.loads(h.plotly_json(app.server, app.phase.handle))["data"]


def test_no_harmonics_is_the_paper(dash):
    assert len(dash.controls.harmonic_rows) == MAX_HARMONICS
    assert _visible_rows(dash) == [False] * MAX_HARMONICS
    assert [tr["name"] for tr in _portrait(dash)] == ["trajectory (x, ẋ)", "orbit (λ*, λ̇*)",
                                                      "start"]
    assert "harmonics" not in h.markdown(dash.server, dash.design_panel.text).lower()
    # f_φ is (32c): atan(νλ) over [−A_λ, A_λ]
    p = dash.scenario.platform
    lam, f, paper = h.uplot_data(dash.server, dash.design_panel.constraint)
    assert lam[0] == pytest.approx(-p.amplitude) and lam[-1] == pytest.approx(p.amplitude)
    np.testing.assert_allclose(f, np.degrees(np.arctan(p.nu * lam)), atol=1e-12)
    np.testing.assert_array_equal(f, paper)


def test_zero_harmonic_row_shows_the_paper_constraint(dash):
    assert dash.controls.add_harmonic()
    assert dash.wait_idle(WAIT)
    s = dash.scenario
    assert s.platform.harmonics == ((2, 0.0, 0.0),)
    assert _visible_rows(dash) == [True] + [False] * (MAX_HARMONICS - 1)
    # the series route of the inverse design, on the paper's sine, returns (32c)
    lam, f, _paper = h.uplot_data(dash.server, dash.design_panel.constraint)
    p = s.platform
    assert lam[0] == pytest.approx(-p.amplitude, abs=1e-9)
    np.testing.assert_allclose(f, np.degrees(np.arctan(p.nu * lam)), atol=1e-7)
    assert dash.controls.remove_harmonic(0)
    assert dash.wait_idle(WAIT)
    assert dash.scenario.platform.harmonics == ()
    assert _visible_rows(dash) == [False] * MAX_HARMONICS


def test_editor_edits_refusals_and_the_views(dash):
    c = dash.controls
    assert c.add_harmonic()
    # the asymmetric second harmonic of the acceptance tests: A_2 = 0.15·A_λ at ϑ_2 = 0.3
    assert dash.set_value("platform.harmonics[0].amplitude", 0.075)
    assert dash.set_value("platform.harmonics[0].phase", math.degrees(0.3))  # ° in the GUI
    assert dash.wait_idle(WAIT)
    s = dash.scenario
    assert s.platform.harmonics[0][0] == 2 and s.platform.harmonics[0][1] == 0.075
    assert s.platform.harmonics[0][2] == pytest.approx(0.3)
    # refused values: put back, the status names the field path, the value and the range
    for key, value, frag in (
            ("platform.harmonics[0].amplitude", -1.0, "[0, 50]"),
            ("platform.harmonics[0].amplitude", 5.0, "one maximum and one minimum"),
            ("platform.harmonics[0].k", 9, "8")):
        assert dash.set_value(key, value) is False, key
        assert dash.scenario == s
        assert key in dash.last_error and frag in dash.last_error, dash.last_error
        assert str(value) in dash.last_error or f"{value:g}" in dash.last_error
    assert c.handles["platform.harmonics[0].amplitude"].value == pytest.approx(0.075)
    assert c.handles["platform.harmonics[0].k"].value == 2
    # a second row takes the lowest free k; a duplicate k is refused by path
    assert c.add_harmonic()
    assert dash.scenario.platform.harmonics[1] == (3, 0.0, 0.0)
    assert dash.set_value("platform.harmonics[1].k", 2) is False
    assert "platform.harmonics[1].k" in dash.last_error
    assert c.handles["platform.harmonics[1].k"].value == 3
    assert c.remove_harmonic(1)
    # the tilt line of Platform is the bound along the whole motion, not atan(ν A_λ)
    slope = plate_motion.max_tilt_slope(s.platform.amplitude, s.platform.period,
                                        s.platform.phase, s.platform.harmonics)
    nu_text = h.markdown(dash.server, c.nu_text)
    assert f"= {math.degrees(math.atan(slope)):.1f}°" in nu_text and "λ̈*" in nu_text
    # a row that is not in use cannot be edited
    assert dash.set_value("platform.harmonics[3].amplitude", 0.01) is False
    assert dash.wait_idle(WAIT)
    run = dash.current_run
    assert run.scenario == s
    d = run.design.diagnostics
    assert not d["symmetric"] and d["residual_v2"] > 1e-3
    # the residual is shown
    text = h.markdown(dash.server, dash.design_panel.text)
    assert f"{d['residual_v2']:.3e}" in text and f"{d['residual_x']:.3e}" in text
    assert "not symmetric" in text
    # the phase portrait: the realized orbit and the plate's own curve, which differ
    data = _portrait(dash)
    assert [tr["name"] for tr in data][1:] == ["realized orbit (limit system)", "start",
                                               "plate (λ*, λ̇*), true"]
    t = np.linspace(0.0, s.platform.period, 241)
    p = s.platform
    lam_p, lamd_p, _ = plate_motion.motion(t, p.amplitude, p.period, p.phase, p.harmonics)
    np.testing.assert_allclose(h.plotly_array(data[3]["x"]), lam_p, atol=6e-6)
    np.testing.assert_allclose(h.plotly_array(data[3]["y"]), lamd_p, atol=6e-6)
    lam_o, lamd_o, _ = run.design.orbit(t)
    np.testing.assert_allclose(h.plotly_array(data[1]["x"]), lam_o, atol=6e-6)
    np.testing.assert_allclose(h.plotly_array(data[1]["y"]), lamd_o, atol=6e-6)
    gap = np.abs(lam_o - lam_p).max()
    assert 0.5 * d["residual_x"] < gap <= d["residual_x"] + 1e-9
    # both curves span the same turning points (where the orbit and the plate agree)
    assert lam_o.min() == pytest.approx(lam_p.min(), abs=1e-3)
    assert lam_o.max() == pytest.approx(lam_p.max(), abs=1e-3)
    # f_φ(λ) over the plate's range, from the realized series; it is not (32c)
    real = d["realization"]
    lam, f, paper = h.uplot_data(dash.server, dash.design_panel.constraint)
    assert lam[0] == pytest.approx(real.tilt.lo) and lam[-1] == pytest.approx(real.tilt.hi)
    np.testing.assert_allclose(np.tan(np.radians(f)), real.tilt.slope(lam)[0], atol=1e-12)
    np.testing.assert_allclose(paper, np.degrees(np.arctan(p.nu * lam)))
    assert np.abs(f - paper).max() > 0.1
    # remove the last row: everything is the paper's again
    assert c.remove_harmonic(0)
    assert dash.wait_idle(WAIT)
    assert dash.scenario.platform.harmonics == ()
    assert len(_portrait(dash)) == 3
    assert "harmonics" not in h.markdown(dash.server, dash.design_panel.text).lower()


def _orbit_x(app):
    pts = np.asarray(h.scene_node_message(app.server, "/orbit").props.points, dtype=float)
    return pts[..., 0].min(), pts[..., 0].max()


def test_3d_orbit_spans_the_plates_turning_points(dash):
    p = dash.scenario.platform
    assert _orbit_x(dash) == pytest.approx((-p.amplitude, p.amplitude), abs=1e-6)
    # a second harmonic moves the plate's turning points off ±A_λ
    assert dash.controls.set_harmonics([(2, 0.075, 0.3)], "test")
    assert dash.wait_idle(WAIT)
    t = np.linspace(0.0, p.period, 200001)
    lam, _, _ = plate_motion.motion(t, p.amplitude, p.period, p.phase, ((2, 0.075, 0.3),))
    lo, hi = _orbit_x(dash)
    assert lo == pytest.approx(lam.min(), abs=1e-6) and hi == pytest.approx(lam.max(), abs=1e-6)
    assert abs(lo + p.amplitude) > 1e-2 or abs(hi - p.amplitude) > 1e-2
    # the realized orbit reaches the same turning points
    lam_o, _, _ = dash.current_run.design.orbit(t[::100])
    assert lam_o.min() == pytest.approx(lo, abs=1e-5) and lam_o.max() == pytest.approx(hi, abs=1e-5)
    assert dash.controls.set_harmonics([], "test")
    assert dash.wait_idle(WAIT)
    assert _orbit_x(dash) == pytest.approx((-p.amplitude, p.amplitude), abs=1e-6)


def test_a_whole_scenario_with_harmonics_fills_the_rows(dash):
    import orbitland_viz as ov

    rows = [[3, 0.05, 3 * math.pi / 4 + math.pi], [5, 0.01, 5 * math.pi / 4]]
    s = ov.Scenario.from_dict({"platform": {"harmonics": rows}})
    dash.set_scenario(s)
    assert dash.wait_idle(WAIT)
    assert dash.scenario == s
    assert _visible_rows(dash) == [True, True] + [False] * (MAX_HARMONICS - 2)
    for i, (k, a, ph) in enumerate(rows):
        handles = dash.controls.handles
        assert handles[f"platform.harmonics[{i}].k"].value == k
        assert handles[f"platform.harmonics[{i}].amplitude"].value == pytest.approx(a)
        assert handles[f"platform.harmonics[{i}].phase"].value == pytest.approx(
            math.degrees(ph))
    # symmetric in time: realized exactly, and the Design tab says so
    assert dash.current_run.design.diagnostics["symmetric"]
    assert "realized exactly" in h.markdown(dash.server, dash.design_panel.text)
    dash.reset()
    assert dash.wait_idle(WAIT)
    assert dash.scenario.platform.harmonics == ()
    assert _visible_rows(dash) == [False] * MAX_HARMONICS


def test_the_heave_harmonics_editor_edits_the_deck_and_its_chart(dash):
    """The Deck folder's editor writes platform.harmonics_z; the run's heave and the deck
    chart show it (against the closed form of the rows); a refusal names the row."""
    c = dash.controls
    assert dash.set_value("platform.amplitude_z", 0.2)
    assert c.add_harmonic("platform.harmonics_z")
    assert dash.set_value("platform.harmonics_z[0].amplitude", 0.03)
    assert dash.wait_idle(WAIT)
    s = dash.scenario
    assert s.platform.harmonics_z == ((2, 0.03, 0.0),)
    rows, _, _ = c.row_editors["platform.harmonics_z"]
    assert [bool(h.gui_prop(dash.server, r, "visible")) for r in rows] == \
        [True] + [False] * (MAX_HARMONICS - 1)
    run = dash.current_run
    w = s.platform.omega
    np.testing.assert_allclose(run.platform_z, 0.2 * np.sin(w * run.t)
                               + 0.03 * np.sin(2 * w * run.t), atol=1e-12)
    t, truth, *_ = h.uplot_data(dash.server, dash.plots.handles["deck_z"])
    np.testing.assert_allclose(truth, 0.2 * np.sin(w * t) + 0.03 * np.sin(2 * w * t),
                               atol=1e-9)
    # a heave past g/2 of acceleration (and below the ground) is refused, the rows kept
    assert not dash.set_value("platform.harmonics_z[0].amplitude", 1.0)
    assert dash.scenario.platform.harmonics_z == ((2, 0.03, 0.0),)
    assert c.remove_harmonic(0, "platform.harmonics_z")
    assert dash.wait_idle(WAIT)
    assert dash.scenario.platform.harmonics_z == ()
