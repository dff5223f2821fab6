"""Meshes of the scene: quadrotor, landing platform on a rover, and its track.

Everything is built from trimesh primitives so no binary asset has to be hand-edited.
Each builder returns a :class:`trimesh.Scene` whose geometries are the named parts, each
with a uniform face colour and its placement baked into the vertices (every scene-graph
transform is the identity). A backend that cannot read GLB (meshcat) can therefore walk
``scene.geometry`` and draw each part with its colour; one that can (viser) takes
:func:`glb_bytes` or :func:`load_asset`.

Frames. Every mesh is z-up in its own frame. The quadrotor is drawn in a
forward-left-up body frame (nose along +x, origin at the centre of mass); the scene
mapping R -> F R F of ERRATA item 10 turns the paper's NED body pose into that frame,
see :mod:`orbitland_viz.scene_model`.
"""

from __future__ import annotations

import io
import json
import struct
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ASSET_DIR",
    "BUILDERS",
    "RAIL_GAUGE",
    "RAIL_HEIGHT",
    "SKID_DEPTH",
    "glb_bytes",
    "landing_pad",
    "load_asset",
    "platform",
    "quadrotor",
    "srgb_to_linear",
    "tinted",
    "track",
]

#: Where the committed GLB files live: package data (``orbitland_viz/assets``), so a wheel
#: installed anywhere has them; ``assets/make_assets.py`` at the top of the checkout writes
#: them.
ASSET_DIR: Path = Path(__file__).resolve().parent / "assets"

#: Distance from the quadrotor's centre of mass down to the bottom of its skids (m).
#: The paper lands the c.o.m. on z = -0.75, so a scene that wants the skids to rest on
#: the plate has to lower the plate by this much.
SKID_DEPTH: float = 0.09

#: Rail height above the ground and distance between the two rails (m); the rover's
#: wheels sit on the rails, so platform() and track() share them.
RAIL_HEIGHT: float = 0.02
RAIL_GAUGE: float = 0.30

RGB = tuple[int, int, int]

# Colours (0-255). Front parts are warm so the heading reads at a glance.
_BODY: RGB = (55, 58, 66)
_BATTERY: RGB = (40, 95, 200)
_NOSE: RGB = (225, 30, 30)
_ARM_FRONT: RGB = (200, 45, 40)
_ARM_REAR: RGB = (45, 45, 48)
_MOTOR: RGB = (150, 150, 158)
_ROTOR_FRONT: RGB = (245, 120, 40)
_ROTOR_REAR: RGB = (175, 180, 190)
_SKID: RGB = (30, 30, 32)
_PLATE: RGB = (60, 64, 70)
_BORDER: RGB = (245, 200, 40)
_MARKING: RGB = (242, 242, 242)
_CHASSIS: RGB = (230, 120, 30)
_MAST: RGB = (150, 150, 155)
_WHEEL: RGB = (28, 28, 28)
_RAIL: RGB = (165, 168, 175)
_SLEEPER: RGB = (110, 80, 55)


def _painted(mesh: trimesh.Trimesh, color: RGB) -> trimesh.Trimesh:
    mesh.visual.face_colors = (*color, 255)
    return mesh


def _box(extents: Sequence[float], center: Sequence[float], color: RGB) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation(center)
    return _painted(mesh, color)


def _cylinder(
    radius: float,
    height: float,
    center: Sequence[float],
    color: RGB,
    axis: str = "z",
    sections: int = 32,
) -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(radius=radius, height=height, sections=sections)
    if axis == "y":  # trimesh cylinders are built along z
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    elif axis == "x":
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    mesh.apply_translation(center)
    return _painted(mesh, color)


def _scene(parts: dict[str, trimesh.Trimesh]) -> trimesh.Scene:
    scene = trimesh.Scene()
    for name, mesh in parts.items():
        scene.add_geometry(mesh, geom_name=name, node_name=name)
    return scene


def quadrotor(arm_length: float = 0.25) -> trimesh.Scene:
    """A quadrotor in X configuration, nose along +x, z up, origin at the c.o.m.

    ``arm_length`` is the distance from the centre to each rotor hub (0.25 m gives a
    0.5 m motor-to-motor diagonal, a typical airframe for the paper's 1.25 kg vehicle);
    the rotor discs are 0.24 m across (9.5 inch propellers). Heading markers: a red nose
    cone on +x, red front arms and orange front rotor discs (rear ones are grey).
    """
    if arm_length <= 0:
        raise ValueError(f"arm_length must be positive, got {arm_length}")
    body = (0.15, 0.11, 0.045)
    rotor_radius = 0.12
    parts: dict[str, trimesh.Trimesh] = {
        "body": _box(body, (0.0, 0.0, 0.0), _BODY),
        # The battery sits on top, strapped along x; it also makes the top side obvious.
        "battery": _box((0.11, 0.045, 0.028), (0.0, 0.0, body[2] / 2 + 0.014), _BATTERY),
    }
    nose = trimesh.creation.cone(radius=0.025, height=0.07, sections=24)
    nose.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    nose.apply_translation((body[0] / 2, 0.0, 0.0))
    parts["nose"] = _painted(nose, _NOSE)

    # Hub azimuths: front-left, rear-left, rear-right, front-right.
    for i, azimuth in enumerate(np.deg2rad([45.0, 135.0, 225.0, 315.0])):
        front = np.cos(azimuth) > 0
        direction = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
        hub = arm_length * direction
        arm = trimesh.creation.box(extents=(arm_length, 0.018, 0.018))
        arm.apply_transform(trimesh.transformations.rotation_matrix(azimuth, [0, 0, 1]))
        arm.apply_translation(hub / 2)
        parts[f"arm_{i}"] = _painted(arm, _ARM_FRONT if front else _ARM_REAR)
        parts[f"motor_{i}"] = _cylinder(
            0.017, 0.03, hub + np.array([0, 0, 0.024]), _MOTOR, sections=16
        )
        parts[f"rotor_{i}"] = _cylinder(
            rotor_radius,
            0.004,
            hub + np.array([0, 0, 0.041]),
            _ROTOR_FRONT if front else _ROTOR_REAR,
        )

    # Landing gear: four struts and two skids along x, bottom at -SKID_DEPTH.
    skid = 0.012
    skid_z = -SKID_DEPTH + skid / 2
    strut_top = -body[2] / 2
    strut_len = strut_top - skid_z
    for side, y in (("left", 0.085), ("right", -0.085)):
        parts[f"skid_{side}"] = _box((0.22, skid, skid), (0.0, y, skid_z), _SKID)
        for end, x in (("front", 0.05), ("rear", -0.05)):
            parts[f"strut_{side}_{end}"] = _box(
                (0.01, 0.01, strut_len), (x, y, skid_z + strut_len / 2), _SKID
            )
    return _scene(parts)


def landing_pad(size: float, thickness: float = 0.02,
                paint: float = 0.0015) -> dict[str, trimesh.Trimesh]:
    """A square pad of side ``size``: a plate with a yellow border and a white "H", the
    paint's top at z = 0 and the plate's bottom at −(``paint`` + ``thickness``), centred
    on the origin. The parts by name, for :func:`platform` and the ship deck's pad."""
    s = size
    border = 0.06 * s
    plate_bottom = -paint - thickness
    parts: dict[str, trimesh.Trimesh] = {
        "plate": _box((s, s, thickness), (0, 0, plate_bottom + thickness / 2), _PLATE),
    }
    # A contrasting border so the pad reads as a pad from far away.
    z_paint = -paint / 2
    for name, ext, ctr in (
        ("border_px", (border, s, paint), (s / 2 - border / 2, 0, z_paint)),
        ("border_nx", (border, s, paint), (-s / 2 + border / 2, 0, z_paint)),
        ("border_py", (s - 2 * border, border, paint), (0, s / 2 - border / 2, z_paint)),
        ("border_ny", (s - 2 * border, border, paint), (0, -s / 2 + border / 2, z_paint)),
    ):
        parts[name] = _box(ext, ctr, _BORDER)
    # The "H": two bars along y and a crossbar, not overlapping (no coplanar overlap).
    bar_w, bar_l, bar_x = 0.09 * s, 0.52 * s, 0.18 * s
    parts["h_left"] = _box((bar_w, bar_l, paint), (-bar_x, 0, z_paint), _MARKING)
    parts["h_right"] = _box((bar_w, bar_l, paint), (bar_x, 0, z_paint), _MARKING)
    parts["h_cross"] = _box((2 * bar_x - bar_w, bar_w, paint), (0, 0, z_paint), _MARKING)
    return parts


def platform(plate_size: float = 0.5, height: float = 0.75) -> trimesh.Scene:
    """A square landing pad on a mast on top of a four-wheeled rover.

    The plate's top surface (its painted border and "H") is at local z = 0 and the plate
    is centred on the local origin, so the scene places the origin at the landing point.
    ``height`` is the plate's altitude above the ground: the wheels rest on the rails of
    :func:`track` (top at ``RAIL_HEIGHT``) when the origin sits at that altitude.
    """
    if plate_size <= 0:
        raise ValueError(f"plate_size must be positive, got {plate_size}")
    wheel_radius = 0.05
    chassis_height = 0.08
    paint = 0.0015  # the markings are thin slabs whose top is exactly z = 0
    plate_thick = 0.02
    ground = -(height - RAIL_HEIGHT)  # wheel bottoms, in the plate's frame
    chassis_bottom = ground + wheel_radius - 0.01
    chassis_top = chassis_bottom + chassis_height
    plate_bottom = -paint - plate_thick
    if chassis_top + 0.03 > plate_bottom:
        raise ValueError(f"height {height} m is too low to fit the rover under the plate")

    s = plate_size
    parts = landing_pad(s, plate_thick, paint)
    mast_len = plate_bottom - chassis_top
    parts["mast"] = _cylinder(0.035, mast_len, (0, 0, chassis_top + mast_len / 2), _MAST)
    parts["mount"] = _box((0.4 * s, 0.4 * s, 0.015), (0, 0, plate_bottom - 0.0075), _MAST)
    chassis_y = RAIL_GAUGE - 0.04  # the wheels stick out over the rails
    parts["chassis"] = _box(
        (0.44, chassis_y, chassis_height),
        (0, 0, chassis_bottom + chassis_height / 2),
        _CHASSIS,
    )
    for i, (x, y) in enumerate(
        [
            (0.15, RAIL_GAUGE / 2),
            (-0.15, RAIL_GAUGE / 2),
            (-0.15, -RAIL_GAUGE / 2),
            (0.15, -RAIL_GAUGE / 2),
        ]
    ):
        parts[f"wheel_{i}"] = _cylinder(
            wheel_radius, 0.03, (x, y, ground + wheel_radius), _WHEEL, axis="y", sections=24
        )
    return _scene(parts)


def track(length: float = 3.0) -> trimesh.Scene:
    """Two rails along x with sleepers, lying on the ground (z = 0), centred on x = 0."""
    if length <= 0:
        raise ValueError(f"length must be positive, got {length}")
    parts: dict[str, trimesh.Trimesh] = {}
    for side, y in (("left", RAIL_GAUGE / 2), ("right", -RAIL_GAUGE / 2)):
        parts[f"rail_{side}"] = _box((length, 0.02, RAIL_HEIGHT), (0, y, RAIL_HEIGHT / 2), _RAIL)
    n = max(2, int(np.floor(length / 0.25)) + 1)
    for i, x in enumerate(np.linspace(-length / 2 + 0.03, length / 2 - 0.03, n)):
        parts[f"sleeper_{i}"] = _box((0.05, RAIL_GAUGE + 0.12, 0.008), (x, 0, 0.004), _SLEEPER)
    # End stops, so the ends of the travel are visible.
    for end, x in (("pos", length / 2 - 0.02), ("neg", -length / 2 + 0.02)):
        parts[f"stop_{end}"] = _box((0.04, RAIL_GAUGE + 0.06, 0.06), (x, 0, 0.03), _CHASSIS)
    return _scene(parts)


#: Asset name -> builder; load_asset() falls back on these when no file is there.
def deck_pad(plate_size: float = 0.5) -> trimesh.Scene:
    """The landing pad alone, its painted top at z = 0: the deck of a plate that heaves or
    tilts (docs/deck.md), drawn as the moving top of a motion platform rather than a
    rover lifted off its rails."""
    if plate_size <= 0:
        raise ValueError(f"plate_size must be positive, got {plate_size}")
    return _scene(landing_pad(plate_size))


#: The vessels of orbitland_viz.vessels' catalogue (named here, not imported: the asset
#: script loads this module alone; tests/test_deck.py holds the two lists together).
SHIP_NAMES = ("patrol-30", "osv-60")


def _ship(name: str) -> Callable[..., trimesh.Scene]:
    def build(plate_size: float | None = None) -> trimesh.Scene:
        from .ship_mesh import ship  # it builds on this module's parts

        return ship(name, plate_size)
    return build


BUILDERS: dict[str, Callable[..., trimesh.Scene]] = {
    "quadrotor": quadrotor,
    "platform": platform,
    "track": track,
    "deck_pad": deck_pad,
    #: a catalogue vessel's hull with its pad at the origin (orbitland_viz.ship_mesh)
    **{f"ship_{name}": _ship(name) for name in SHIP_NAMES},
}

# glTF's default material is fully metallic, which three.js (viser) renders nearly black
# when there is no environment map. One shared matte white material lets COLOR_0 (the
# part colours) show as they are. The number is referenced from every primitive.
_MATTE = {
    "name": "matte",
    "pbrMetallicRoughness": {
        "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
        "metallicFactor": 0.0,
        "roughnessFactor": 0.75,
    },
}


def _with_matte_material(glb: bytes, opacity: float = 1.0) -> bytes:
    magic, version, _ = struct.unpack_from("<III", glb, 0)
    json_len, json_type = struct.unpack_from("<II", glb, 12)
    if magic != 0x46546C67 or json_type != 0x4E4F534A:  # "glTF", "JSON"
        raise ValueError("not a GLB file with a leading JSON chunk")
    tree = json.loads(glb[20 : 20 + json_len])
    rest = glb[20 + json_len :]  # the BIN chunk, untouched
    materials = tree.setdefault("materials", [])
    index = len(materials)
    if opacity < 1.0:
        # A see-through copy (the dashboard's ghost of a pinned run): alpha blending,
        # double-sided so the far side of each part shows through faintly.
        pbr = {**_MATTE["pbrMetallicRoughness"], "baseColorFactor": [1.0, 1.0, 1.0, opacity]}
        materials.append({"name": "ghost", "pbrMetallicRoughness": pbr,
                          "alphaMode": "BLEND", "doubleSided": True})
    else:
        materials.append(_MATTE)
    for mesh in tree.get("meshes", []):
        for prim in mesh["primitives"]:
            prim.setdefault("material", index)
    text = json.dumps(tree, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)  # chunks are 4-byte aligned, JSON pads with spaces
    body = struct.pack("<II", len(text), json_type) + text + rest
    return struct.pack("<III", magic, version, 12 + len(body)) + body


def glb_bytes(mesh_or_scene: trimesh.Trimesh | trimesh.Scene, *,
              opacity: float = 1.0) -> bytes:
    """Binary glTF of a mesh or scene, with vertex colours and a matte material.

    ``opacity`` < 1 makes the material alpha-blended (a translucent "ghost" copy).
    """
    if not 0.0 < opacity <= 1.0:
        raise ValueError(f"opacity must be in (0, 1], got {opacity}")
    scene = (
        mesh_or_scene.copy()
        if isinstance(mesh_or_scene, trimesh.Scene)
        else trimesh.Scene(mesh_or_scene.copy())
    )
    # glTF vertex colours are linear while the parts are painted in sRGB; without this the
    # viewer shows every colour washed out.
    for geom in scene.geometry.values():
        if isinstance(geom, trimesh.Trimesh) and geom.visual.kind is not None:
            rgba = np.asarray(geom.visual.face_colors)
            geom.visual.face_colors = np.column_stack([srgb_to_linear(rgba[:, :3]), rgba[:, 3]])
    # No normals: three.js then shades flat, which suits these boxy parts and halves size.
    raw = scene.export(file_type="glb", include_normals=False)
    return _with_matte_material(raw, opacity)


def tinted(scene: trimesh.Scene, color: RGB, amount: float) -> trimesh.Scene:
    """A copy of ``scene`` with every part's colour mixed towards ``color`` (sRGB).

    ``amount`` 0 keeps the colours, 1 paints everything ``color``.
    """
    if not 0.0 <= amount <= 1.0:
        raise ValueError(f"amount must be in [0, 1], got {amount}")
    out = scene.copy()
    target = np.asarray(color, dtype=float)
    for geom in out.geometry.values():
        if isinstance(geom, trimesh.Trimesh) and geom.visual.kind is not None:
            rgba = np.asarray(geom.visual.face_colors, dtype=float)
            rgb = np.round((1 - amount) * rgba[:, :3] + amount * target)
            geom.visual.face_colors = np.column_stack([rgb, rgba[:, 3]]).astype(np.uint8)
    return out


def srgb_to_linear(rgb: ArrayLike) -> NDArray[np.uint8]:
    """8-bit sRGB -> 8-bit linear-light values (the IEC 61966-2-1 transfer curve)."""
    c = np.asarray(rgb, dtype=float) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return np.round(lin * 255.0).astype(np.uint8)


def load_asset(name: str, **params: float) -> bytes:
    """GLB bytes of asset ``name`` ("quadrotor", "platform" or "track").

    Without ``params`` it reads ``ASSET_DIR/<name>.glb`` when the file exists (the
    committed files, shipped in the wheel, regenerated by ``assets/make_assets.py``).
    Otherwise (the track, whose length depends on the run, other sizes, or a copy of the
    package without its data) it builds the mesh in memory with
    ``BUILDERS[name](**params)``.
    """
    if name not in BUILDERS:
        raise KeyError(f"unknown asset {name!r}; known: {sorted(BUILDERS)}")
    path = ASSET_DIR / f"{name}.glb"
    if not params and path.is_file():
        return path.read_bytes()
    return glb_bytes(BUILDERS[name](**params))


def load_scene(glb: bytes) -> trimesh.Scene:
    """Parse GLB bytes back into a trimesh scene (for tests and the meshcat backend)."""
    return trimesh.load(io.BytesIO(glb), file_type="glb", force="scene")
