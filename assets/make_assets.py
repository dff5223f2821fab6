"""Regenerate the committed GLB assets from orbitland_viz.meshes.

Run from anywhere: ``.venv/bin/python assets/make_assets.py``. It writes
``quadrotor.glb`` and ``platform.glb`` into ``orbitland_viz/assets/`` (package data, so
the wheel carries them and :func:`orbitland_viz.meshes.load_asset` finds them wherever the
package is installed), with the builders' default sizes (the paper's vehicle and a 0.5 m
plate at 0.75 m). The track is not stored: its length depends on the run, so it is
always built in memory. The script stays in the top-level ``assets/`` of the design
card's layout, next to the checkout, since it is a tool for developers, not part of the
installed package.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE.parent / "orbitland_viz" / "assets"


def _load_meshes():
    """orbitland_viz.meshes, loaded from this checkout's file.

    By path rather than by package import, so the script needs neither an installed
    package nor the controller stack that orbitland_viz/__init__.py pulls in.
    """
    path = HERE.parent / "orbitland_viz" / "meshes.py"
    spec = importlib.util.spec_from_file_location("orbitland_viz_meshes", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


meshes = _load_meshes()

MAX_BYTES = 300_000  # keep the repository small; the viewer loads these on every page


def main() -> None:
    for name in ("quadrotor", "platform"):
        data = meshes.glb_bytes(meshes.BUILDERS[name]())
        if len(data) > MAX_BYTES:
            raise SystemExit(f"{name}.glb is {len(data)} bytes, over {MAX_BYTES}")
        OUT.mkdir(exist_ok=True)
        path = OUT / f"{name}.glb"
        path.write_bytes(data)
        print(f"wrote {path} ({len(data)} bytes)")


if __name__ == "__main__":
    main()
