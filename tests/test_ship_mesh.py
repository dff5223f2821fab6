"""The ship-deck mesh: sized from the vessel's dimensions, the pad at the origin, closed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from orbitland_viz import meshes, ship_mesh, vessels

NAMES = vessels.names()
HULL = ("hull_bottom", "hull_topsides", "deck")


def _bounds(scene: trimesh.Scene, names) -> np.ndarray:
    b = np.array([scene.geometry[n].bounds for n in names])
    return np.array([b[:, 0].min(axis=0), b[:, 1].max(axis=0)])


@pytest.mark.parametrize("name", NAMES)
def test_the_hull_is_the_vessels_size_around_the_pad(name):
    v = vessels.get(name)
    s = ship_mesh.ship(name)
    lo, hi = _bounds(s, HULL)
    deck = -(ship_mesh.PAD_THICKNESS + 0.005)
    np.testing.assert_allclose(lo, [-v.length / 2 - v.pad_x, -v.beam / 2 - v.pad_y,
                                    deck - v.depth], atol=1e-9)
    np.testing.assert_allclose(hi, [v.length / 2 - v.pad_x, v.beam / 2 - v.pad_y, deck],
                               atol=1e-9)
    # the waterline: the red bottom ends there, a draft above the keel, a freeboard below
    # the deck; below it the hull displaces C_b L B T
    bottom = s.geometry["hull_bottom"]
    assert bottom.bounds[1][2] == pytest.approx(ship_mesh.waterline(v))
    assert ship_mesh.waterline(v) - lo[2] == pytest.approx(v.draft)
    assert bottom.volume == pytest.approx(v.displacement, rel=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_the_pad_is_at_the_origin_on_the_deck(name):
    v = vessels.get(name)
    s = ship_mesh.ship(name)
    pad = [n for n in s.geometry if n.startswith("pad_")]
    lo, hi = _bounds(s, pad)
    np.testing.assert_allclose(lo[:2], [-v.pad_size / 2] * 2, atol=1e-9)
    np.testing.assert_allclose(hi[:2], [v.pad_size / 2] * 2, atol=1e-9)
    assert hi[2] == pytest.approx(0.0, abs=1e-12)                   # the painted top
    assert lo[2] == pytest.approx(_bounds(s, HULL)[1][2], abs=1e-12)  # stands on the deck
    # nothing stands on the pad: every other part is outside its footprint or below it
    for n, g in s.geometry.items():
        if n in pad or n in HULL:
            continue
        glo, ghi = g.bounds
        apart = np.any(glo[:2] > v.pad_size / 2) or np.any(ghi[:2] < -v.pad_size / 2)
        assert apart or ghi[2] <= lo[2], n
    # a larger pad is drawn as asked
    big = ship_mesh.ship(name, pad_size=v.pad_size + 1.0)
    assert big.geometry["pad_plate"].extents[0] == pytest.approx(v.pad_size + 1.0)


@pytest.mark.parametrize("name", NAMES)
def test_every_part_is_closed_and_outward(name):
    s = ship_mesh.ship(name)
    for n, g in s.geometry.items():
        assert g.is_watertight and g.is_winding_consistent, n
        assert g.volume > 0, n   # outward normals: a positive signed volume
        assert len(np.unique(g.visual.face_colors, axis=0)) == 1, n


def test_the_deck_outline_is_convex_and_counter_clockwise():
    for name in NAMES:
        v = vessels.get(name)
        for level in (0.0, 0.5, 1.0):
            p = ship_mesh.deck_outline(v, level)
            e = np.roll(p, -1, axis=0) - p
            turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
            assert np.all(turn >= -1e-12), (name, level)


def test_a_pad_that_does_not_fit_is_refused():
    v = vessels.get("patrol-30")
    with pytest.raises(ValueError, match="does not fit"):
        ship_mesh.ship("patrol-30", pad_size=v.beam + 0.01)
    ship_mesh.ship("patrol-30", pad_size=v.beam)   # edge to edge still fits
    near = dataclasses.replace(v, pad_x=-3.0)   # the deckhouse starts 1.5 m aft of midships
    ship_mesh.ship(near, pad_size=2.0)
    with pytest.raises(ValueError, match="deckhouse"):
        ship_mesh.ship(near, pad_size=2.1)
    with pytest.raises(ValueError, match="positive"):
        ship_mesh.ship("patrol-30", pad_size=0.0)
    with pytest.raises(KeyError, match="osv-60"):
        ship_mesh.ship("tanker")


def test_the_glb_round_trip_keeps_every_part():
    s = ship_mesh.ship("osv-60")
    back = meshes.load_scene(ship_mesh.glb("osv-60"))
    assert set(back.geometry) == set(s.geometry)
    np.testing.assert_allclose(back.bounds, s.bounds, atol=1e-5)
