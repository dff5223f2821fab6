"""The 3D ship deck: a catalogue vessel's hull with its landing pad (issue 28 §4).

:func:`ship` builds a :class:`trimesh.Scene` in the style of :mod:`orbitland_viz.meshes`
(named parts, one face colour each, placements baked into the vertices), sized from the
vessel's main dimensions (:mod:`orbitland_viz.vessels`): length L, beam B, moulded depth
D (keel to deck), draft T.

Frame: the origin is the pad's centre on its painted top surface (like
:func:`meshes.platform`), x forward, y to port, z up: the display's z-up frame, the
paper's (x, −y, −z). A scene that puts this origin at the
deck point's pose (position and roll, pitch) therefore draws the whole rigid hull in its
right place; the waterline is at z = −(D − T) − the pad's thickness, :func:`waterline`.

The hull is convex: a deck outline (a transom aft, full beam to 0.1 L forward of
midships, an elliptic bow) and a narrower, shorter keel outline, joined by their convex
hull, with the keel's beam chosen so that the volume below the waterline is the
vessel's displacement C_b L B T; it is cut at the waterline into a red bottom and dark
topsides (each watertight), with a grey deck on top. A white deckhouse forward of
midships carries a mast.
"""

from __future__ import annotations

import functools

import numpy as np
import trimesh
from numpy.typing import NDArray

from . import vessels
from .meshes import _box, _cylinder, _painted, _scene, glb_bytes, landing_pad

__all__ = ["DECK_THICKNESS", "PAD_THICKNESS", "deck_outline", "glb", "keel_beam_fraction",
           "ship", "waterline"]

#: The pad plate on the deck and the deck plating on the topsides (m).
PAD_THICKNESS = 0.05
DECK_THICKNESS = 0.05
_PAINT = 0.005

_BOTTOM = (150, 40, 35)
_TOPSIDES = (35, 50, 75)
_DECK = (125, 128, 132)
_HOUSE = (235, 235, 230)
_WINDOWS = (30, 35, 45)
_MASTC = (180, 180, 185)

_BOW_POINTS = 9


def deck_outline(vessel: vessels.Vessel, level: float = 1.0) -> NDArray[np.float64]:
    """The hull's outline (k, 2) in ship coordinates (x from midships, y to port), counter-
    clockwise, at ``level`` 0 (keel) .. 1 (deck); every level has the same vertices.

    The keel's beam is the one that makes the volume below the waterline the vessel's
    displacement C_b L B T (:func:`keel_beam_fraction`)."""
    return _outline_at(vessel, keel_beam_fraction(vessel), level)


def _outline_at(vessel: vessels.Vessel, keel_beam: float, level: float) -> NDArray:
    length, beam = vessel.length, vessel.beam
    deck = _outline(-length / 2, 0.1 * length, length / 2, beam / 2)
    keel = _outline(-0.47 * length, 0.05 * length, 0.40 * length, keel_beam * beam / 2)
    return keel + level * (deck - keel)


def _underwater_volume(vessel: vessels.Vessel, keel_beam: float) -> float:
    f = vessel.draft / vessel.depth
    return _prism(_outline_at(vessel, keel_beam, 0.0), 0.0,
                  _outline_at(vessel, keel_beam, f), vessel.draft, _BOTTOM).volume


@functools.cache
def keel_beam_fraction(vessel: vessels.Vessel) -> float:
    """The keel's beam over B that gives the mesh the displacement C_b L B T below its
    waterline (bisection: the volume grows with it), within [0.02, 1]."""
    lo, hi = 0.02, 1.0
    for _ in range(30):  # 2⁻³⁰ of the beam
        mid = (lo + hi) / 2
        if _underwater_volume(vessel, mid) < vessel.displacement:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def _outline(stern: float, shoulder: float, bow: float, half_beam: float) -> NDArray:
    """Counter-clockwise seen from above: the starboard stern corner, the starboard side
    round the elliptic bow to the stem, back along port to the port stern corner."""
    theta = np.linspace(0.0, np.pi / 2, _BOW_POINTS)
    x = shoulder + (bow - shoulder) * np.sin(theta)
    y = half_beam * np.cos(theta)
    starboard = np.column_stack([x, -y])                # shoulder → stem
    port = np.column_stack([x, y])[-2::-1]              # after the stem → shoulder
    return np.vstack([[stern, -half_beam], starboard, port, [stern, half_beam]])


def waterline(vessel: vessels.Vessel) -> float:
    """The waterline's height in the mesh's frame (m): below the pad by the freeboard."""
    return -(PAD_THICKNESS + _PAINT) - vessel.freeboard


def _prism(lower: NDArray, z_lower: float, upper: NDArray, z_upper: float,
           color) -> trimesh.Trimesh:
    pts = np.vstack([np.column_stack([lower, np.full(len(lower), z_lower)]),
                     np.column_stack([upper, np.full(len(upper), z_upper)])])
    return _painted(trimesh.convex.convex_hull(pts), color)


def ship(vessel: str | vessels.Vessel, pad_size: float | None = None) -> trimesh.Scene:
    """The hull of ``vessel`` (a catalogue name or a :class:`~orbitland_viz.vessels.Vessel`)
    with a square pad of side ``pad_size`` (default: the vessel's own) at its pad point;
    see the module docstring for the frame.

    ValueError if the pad does not fit on the deck where the vessel has it, or would
    overlap the deckhouse."""
    v = vessels.get(vessel) if isinstance(vessel, str) else vessel
    name = v.name
    size = v.pad_size if pad_size is None else pad_size
    if not size > 0:
        raise ValueError(f"pad_size must be positive, got {size}")
    offset = np.array([v.pad_x, v.pad_y])
    outline = deck_outline(v)
    half = size / 2
    corners = offset + half * np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]])
    if not _inside(outline, corners):
        raise ValueError(f"a {size:g} m pad does not fit on the deck of {name} at "
                         f"x = {v.pad_x:g} m, y = {v.pad_y:g} m from midships")
    house_aft, house_fwd = -0.05 * v.length, 0.25 * v.length
    if house_aft < v.pad_x + half + 0.5 and v.pad_x - half - 0.5 < house_fwd:
        raise ValueError(f"a {size:g} m pad on {name} would overlap the deckhouse")

    deck_top = -(PAD_THICKNESS + _PAINT)            # the deck plating's top, pad frame
    keel = deck_top - v.depth
    water = keel + v.draft
    f_water = v.draft / v.depth
    f_plating = (v.depth - DECK_THICKNESS) / v.depth

    keel_beam = keel_beam_fraction(v)

    def at(level: float) -> NDArray:
        return _outline_at(v, keel_beam, level) - offset

    parts: dict[str, trimesh.Trimesh] = {
        "hull_bottom": _prism(at(0.0), keel, at(f_water), water, _BOTTOM),
        "hull_topsides": _prism(at(f_water), water, at(f_plating), deck_top - DECK_THICKNESS,
                                _TOPSIDES),
        "deck": _prism(at(f_plating), deck_top - DECK_THICKNESS, at(1.0), deck_top, _DECK),
    }
    # The pad: the shared markings on a plate that stands on the deck.
    for part, mesh in landing_pad(size, PAD_THICKNESS, _PAINT).items():
        parts[f"pad_{part}"] = mesh
    house_h = 0.45 * v.depth
    house_len, house_w = house_fwd - house_aft, 0.65 * v.beam
    house_x = (house_aft + house_fwd) / 2 - v.pad_x
    parts["deckhouse"] = _box((house_len, house_w, house_h),
                              (house_x, -v.pad_y, deck_top + house_h / 2), _HOUSE)
    # a band of bridge windows on the forward face, standing just proud of it
    parts["bridge_windows"] = _box(
        (0.02 * house_len, 0.8 * house_w, 0.25 * house_h),
        (house_x + house_len / 2 + 0.01 * house_len, -v.pad_y, deck_top + 0.7 * house_h),
        _WINDOWS)
    mast_h = 0.6 * v.depth
    parts["mast"] = _cylinder(0.01 * v.beam + 0.05, mast_h,
                              (house_x, -v.pad_y, deck_top + house_h + mast_h / 2), _MASTC)
    return _scene(parts)


def _inside(polygon: NDArray, points: NDArray) -> bool:
    """All ``points`` inside the convex counter-clockwise ``polygon``."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    rel = points[:, None, :] - polygon[None, :, :]
    cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
    return bool(np.all(cross >= 0.0))


@functools.lru_cache(maxsize=8)
def glb(name: str, pad_size: float | None = None) -> bytes:
    """GLB bytes of :func:`ship` for catalogue vessel ``name`` (cached: a viewer sends the
    mesh once; building it takes tens of ms)."""
    return glb_bytes(ship(name, pad_size))
