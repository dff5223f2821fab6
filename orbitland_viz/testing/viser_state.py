"""What the dashboard's server would send a browser, read back from viser 1.1.1.

The one place where orbitland_viz reads viser's internals to *observe* the server: its
persistent broadcast buffer (``server._websock_server._broadcast_buffer``) holds the newest
message for every scene node and GUI property, replayed to each client that connects.
These functions rebuild the server-side state from it (scene node names, poses, visibility,
colours, GUI property values), so a test asserts on what is actually sent, not on the
dashboard's own bookkeeping. If viser changes its internals, only this module follows
(``tests/test_viser_internals.py`` lists what it relies on).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from viser import _messages

__all__ = [
    "SceneNode",
    "broadcast_messages",
    "gui_prop",
    "scene_node_message",
    "scene_node_names",
    "scene_pose",
    "scene_state",
]

IDENTITY_WXYZ = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SceneNode:
    """One scene node as a connecting browser would build it.

    ``position`` (3,) and ``wxyz`` (4,, w first) are in the viewer's z-up frame (the paper's
    NED pose p, R shown as F p, F R F with F = diag(1, -1, -1), ERRATA 10), relative to the
    node's parent (every orbitland node hangs from the root but ``/ghost/*``, whose parent
    ``/ghost`` sits at the origin). ``color`` is the node's uniform 0-255 RGB colour (lines,
    grid sections, lights), or None for a mesh (its colours are in the GLB) or a line whose
    segments differ in colour.
    """

    name: str
    kind: str
    position: np.ndarray
    wxyz: np.ndarray
    visible: bool
    color: tuple[int, int, int] | None


def broadcast_messages(server: Any) -> list[Any]:
    """The buffered messages, oldest first (a snapshot taken under the buffer's lock)."""
    buffer = server._websock_server._broadcast_buffer
    with buffer.buffer_lock:
        return [buffer.message_from_id[k] for k in sorted(buffer.message_from_id)]


def _is_creation(m: Any) -> bool:
    return getattr(m, "entity_type", None) == "scene" and m.lifecycle_phase == "create"


def scene_node_names(server: Any) -> set[str]:
    """Names of the scene nodes that a connecting client would create."""
    return {m.name for m in broadcast_messages(server) if _is_creation(m)}


def _with_updates(found: Any, updates: list[dict[str, Any]]) -> Any:
    if not updates:
        return found
    out = copy.copy(found)
    out.props = copy.copy(found.props)
    for u in updates:
        for key, value in u.items():
            setattr(out.props, key, value)
    return out


def scene_node_message(server: Any, name: str) -> Any:
    """The creation message of the scene node ``name``, its props as a connecting browser
    ends up with them: the creation's, with every later ``SceneNodeUpdateMessage`` of the
    node applied in order (the dashboard replaces a trail's points that way)."""
    found = None
    updates: list[dict[str, Any]] = []
    for m in broadcast_messages(server):
        if _is_creation(m) and m.name == name:
            found, updates = m, []
        elif (found is not None and isinstance(m, _messages.SceneNodeUpdateMessage)
              and m.name == name):
            updates.append(m.updates)
    if found is None:
        raise KeyError(f"no scene node {name!r} in the broadcast buffer")
    return _with_updates(found, updates)


def scene_pose(server: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The newest (position (3,), wxyz (4,)) sent for scene node ``name``.

    viser skips a pose equal to a fresh node's default, so "never sent" means the
    default: the origin, or the identity rotation.
    """
    node = scene_state(server).get(name)
    if node is None:
        raise KeyError(f"no scene node {name!r} in the broadcast buffer")
    return node.position, node.wxyz


def _uniform_color(props: Any) -> tuple[int, int, int] | None:
    for attr in ("color", "section_color", "sky_color"):
        value = getattr(props, attr, None)
        if value is not None and np.size(value) == 3:
            return tuple(int(v) for v in np.asarray(value).reshape(3))  # type: ignore[return-value]
    colors = getattr(props, "colors", None)
    if colors is not None:
        c = np.asarray(colors).reshape(-1, 3)
        if len(c) and (c == c[0]).all():
            return tuple(int(v) for v in c[0])  # type: ignore[return-value]
    return None


def scene_state(server: Any) -> dict[str, SceneNode]:
    """Every scene node a connecting browser would create, by name, with its pose,
    visibility and colour (one pass over the buffer, so one consistent snapshot). A removed
    node is not there: viser drops a node's messages from the buffer when it is removed."""
    created: dict[str, Any] = {}
    updates: dict[str, list[dict[str, Any]]] = {}
    position: dict[str, np.ndarray] = {}
    wxyz: dict[str, np.ndarray] = {}
    visible: dict[str, bool] = {}
    for m in broadcast_messages(server):
        name = getattr(m, "name", None)
        if _is_creation(m):
            created[name] = m
            updates[name] = []
            # a node created again starts from the creation's own pose
            position.pop(name, None)
            wxyz.pop(name, None)
            visible.pop(name, None)
        elif isinstance(m, _messages.SceneNodeUpdateMessage):
            updates.setdefault(name, []).append(m.updates)
        elif isinstance(m, _messages.SetPositionMessage):
            position[name] = np.asarray(m.position, dtype=float)
        elif isinstance(m, _messages.SetOrientationMessage):
            wxyz[name] = np.asarray(m.wxyz, dtype=float)
        elif isinstance(m, _messages.SetSceneNodeVisibilityMessage):
            visible[name] = bool(m.visible)
    out = {}
    for name, m in created.items():
        msg = _with_updates(m, updates.get(name, []))
        out[name] = SceneNode(
            name=name, kind=type(m).__name__.removesuffix("Message"),
            position=position.get(name, np.zeros(3)),
            wxyz=wxyz.get(name, np.array(IDENTITY_WXYZ)),
            visible=visible.get(name, True), color=_uniform_color(msg.props))
    return out


def gui_prop(server: Any, handle: Any, prop: str) -> Any:
    """The newest value of GUI property ``prop`` of ``handle`` as sent to clients."""
    uuid = handle._impl.uuid
    value: Any = None
    found = False
    for m in broadcast_messages(server):
        if isinstance(m, _messages.GuiUpdateMessage) and m.uuid == uuid and prop in m.updates:
            value, found = m.updates[prop], True
        elif (getattr(m, "entity_type", None) == "gui" and m.lifecycle_phase == "create"
              and getattr(m, "uuid", None) == uuid):
            if prop == "value" and hasattr(m, "value"):
                value, found = m.value, True
            elif hasattr(m.props, prop):
                value, found = getattr(m.props, prop), True
    if not found:
        raise KeyError(f"property {prop!r} of GUI element {uuid} was never sent")
    return value
