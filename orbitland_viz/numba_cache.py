"""Where numba keeps the compiled closed loop, for an install whose folder is read-only.

numba caches compiled functions (``cache=True``) in ``__pycache__`` next to the module,
else in the user's cache folder (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``), or in
``NUMBA_CACHE_DIR`` when that is set. When none is writable (a system-wide install run by
a service user without a home, a read-only container image), numba refuses to even define
the function and ``import orbitland_viz`` would fail. :func:`ensure_writable_cache` runs
before numba is imported and, in that case only, points ``NUMBA_CACHE_DIR`` at a private
folder under the temporary directory, with a warning that says how to choose one.

Set ``NUMBA_CACHE_DIR`` to a writable folder to keep the compiled code across runs (the
first run of a fresh cache compiles for a few seconds, later runs load it).

``orbitland precompile`` compiles the closed loop into the cache now (one
specialization covers every strategy, schedule and noise setting); ``make run`` and
``make test`` do it right after installing, so the first start is a warm one.
"""

from __future__ import annotations

import hashlib
import os
import stat
import sys
import tempfile
import time
import warnings
from pathlib import Path

__all__ = ["ensure_writable_cache", "stamp_loop_together", "warm"]

PACKAGE_DIR = Path(__file__).resolve().parent
LOOP_DIR = PACKAGE_DIR / "loop"


def _writable(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (made if missing), as numba checks it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _user_cache() -> Path:
    """numba's user-wide cache folder on linux (numba.misc.appdirs, without importing it)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return Path(base) / "numba"


def _private_folder() -> Path | None:
    """A folder only this user can write, under the temporary directory; None if not."""
    path = Path(tempfile.gettempdir()) / f"orbitland-numba-{os.getuid()}"
    try:
        path.mkdir(mode=0o700, exist_ok=True)
        info = path.lstat()
    except OSError:
        return None
    # Somebody else's folder (or a link) there could feed us compiled code: refuse it.
    mine = (stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid()
            and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH))
    return path if mine and _writable(path) else None


def ensure_writable_cache(package_dir: Path = PACKAGE_DIR) -> Path | None:
    """Set ``NUMBA_CACHE_DIR`` when numba would find no writable cache; the folder set.

    Returns None (and changes nothing) when ``NUMBA_CACHE_DIR`` is already set or the
    package's ``__pycache__`` or the user's cache folder is writable.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    if _writable(package_dir / "__pycache__") or _writable(_user_cache()):
        return None
    folder = _private_folder()
    if folder is None:
        warnings.warn("orbitland_viz: no writable folder for numba's compile cache; set "
                      "NUMBA_CACHE_DIR to one", RuntimeWarning, stacklevel=2)
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba already imported: have it read the variable again
        config.reload_config()
    warnings.warn(f"orbitland_viz: the package folder and {_user_cache()} are not "
                  f"writable, so numba's compile cache goes to {folder}; set "
                  f"NUMBA_CACHE_DIR to choose the folder", RuntimeWarning, stacklevel=2)
    return folder


def loop_sources(package_dir: Path = PACKAGE_DIR) -> list[Path]:
    """The files whose code the compiled loop inlines: its stages and the plate filter."""
    return [*sorted((package_dir / "loop").glob("*.py")), package_dir / "plate_estimator.py"]


def loop_stamp(sources: list[Path] | None = None) -> tuple[str, str]:
    """One stamp for all of ``sources`` (SHA-256 of their names and contents)."""
    h = hashlib.sha256()
    for path in loop_sources() if sources is None else sources:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return ("orbitland_viz.loop", h.hexdigest())


def stamp_loop_together() -> None:
    """Make numba's cache of every function in ``orbitland_viz/loop`` depend on all the
    loop's sources, not on its own file alone.

    The stages are inlined into the driver at numba's IR level, so the driver's compiled
    code holds theirs; numba keys a cache entry on the source of the function's own file,
    and would otherwise load a stale driver after a change of a stage in another file.
    Runs before the loop's modules are imported (their decorators pick the locator).
    """
    from numba.core import caching

    def stamped(base: type) -> type:
        class LoopStamped(base):
            def get_source_stamp(self):
                if Path(self._py_file).resolve().parent == LOOP_DIR:
                    return loop_stamp()
                return super().get_source_stamp()
        LoopStamped.__name__ = LoopStamped.__qualname__ = f"LoopStamped{base.__name__}"
        return LoopStamped

    bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
             caching.UserWideCacheLocator)
    classes = caching.CacheImpl._locator_classes
    if not any(c.__name__.startswith("LoopStamped") for c in classes):
        caching.CacheImpl._locator_classes = [stamped(c) if c in bases else c
                                              for c in classes]


def warm() -> float:
    """Compile (or load) the closed loop by a 1 s simulation; the seconds it took."""
    from . import presets
    from .pipeline import run

    t0 = time.perf_counter()
    run(presets.get("paper-case1").with_values("task.duration", 1.0))
    return time.perf_counter() - t0

