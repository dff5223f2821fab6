"""First start: the page is served before the first result, which says it is preparing.

The opening computation is held on an event here, so the order of things is checked
without timing anything (the seconds are in benchmarks/bench_first_start.py). The numba
cache location for read-only installs (orbitland_viz/numba_cache.py) is tested in a fresh
process, as a user without write access to the package folder.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import urllib.request
from pathlib import Path

import dashboard_helpers as h
import pytest

import orbitland_viz as ov
from orbitland_viz import numba_cache, pipeline
from orbitland_viz.dashboard import app as app_module
from orbitland_viz.dashboard.app import PREPARING, create_app

REPO = Path(__file__).resolve().parents[1]


class HeldRun:
    """pipeline.run that blocks the opening computation until released."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.entered = threading.Event()
        self._real = pipeline.run

    def __call__(self, scenario, *args, **kwargs):
        if threading.current_thread().name == "dashboard-opening":
            self.entered.set()
            assert self.release.wait(60), "the test never released the opening"
        return self._real(scenario, *args, **kwargs)


@pytest.fixture
def held(monkeypatch):
    hold = HeldRun()
    monkeypatch.setattr(pipeline, "run", hold)
    yield hold
    hold.release.set()


def _page(url: str) -> str:
    with urllib.request.urlopen(url, timeout=10) as resp:
        assert resp.status == 200
        return resp.read().decode("utf-8", "replace")


def test_page_is_served_while_the_first_result_is_computed(held):
    app = create_app(host="127.0.0.1", port=0, wait=False)
    try:
        assert held.entered.wait(30)
        assert "<html" in _page(app.url).lower()          # served, no result yet
        assert app.current_run is None and not app.wait_opened(0.05)
        status = h.markdown(app.server, app.status.result)
        assert "preparing the first result" in status and PREPARING in status
        assert h.gui_prop(app.server, app.status.progress, "visible") is True
        held.release.set()
        assert app.wait_opened(60)
        run = app.current_run
        assert run is not None and run.scenario == ov.presets.get("paper-case1")
        status = h.markdown(app.server, app.status.result)
        assert "preparing" not in status and run.metrics.verdict in status
        assert h.gui_prop(app.server, app.status.progress, "visible") is False
        assert app.worker.last_good is not None and app.worker.last_good.run is run
    finally:
        held.release.set()
        app.stop()


def test_a_change_made_while_preparing_wins_over_the_opening_result(held):
    app = create_app(host="127.0.0.1", port=0, wait=False)
    try:
        assert held.entered.wait(30)
        assert app.set_value("initial_state.x", 0.3)      # before any result is shown
        assert app.wait_idle(60)
        changed = app.current_run
        assert changed is not None and changed.scenario.initial_state.x == pytest.approx(0.3)
        held.release.set()
        assert app.wait_opened(60)
        # The opening result (x = 0 of the preset) arrived last and was dropped.
        assert app.current_run is changed
    finally:
        held.release.set()
        app.stop()


def test_create_app_waits_for_the_opening_by_default(monkeypatch):
    calls = []
    monkeypatch.setattr(app_module, "_first_result",
                        lambda s: (calls.append(s), (None, "injected failure", "design"))[1])
    app = create_app(host="127.0.0.1", port=0)
    try:
        assert calls and app.wait_opened(0)                 # already done on return
        assert "injected failure" in (app.last_error or "")
    finally:
        app.stop()


# --- read-only install ----------------------------------------------------------------

SHORT_RUN = """
import os, sys
import orbitland_viz as ov
s = ov.presets.get("paper-case1").with_values("task.duration", 3.0)
r = ov.run(s)
print("FILE", ov.__file__)
print("STATUS", r.status, "CACHE", os.environ.get("NUMBA_CACHE_DIR", ""))
"""


#: Mount the folder $1 read-only in a mount namespace of its own, then run the rest.
_RO_MOUNT = 'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" && shift && exec "$@"'


@functools.cache
def _can_mount_readonly() -> bool:
    folder = tempfile.mkdtemp(prefix="orbitland-ro-probe-")
    try:
        out = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c",
                              _RO_MOUNT, "sh", folder, "sh", "-c", f"! touch {folder}/f"],
                             capture_output=True, timeout=30)
        return out.returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _without_write_access(site: Path) -> tuple[list[str], str]:
    """(command prefix, HOME) under which ``site`` and HOME cannot be written.

    Root writes through any mode bits, so as root ``site`` is mounted read-only in a
    mount namespace of its own, and HOME is a folder under /proc that cannot be made.
    As another user the read-only modes of the fixture are enough."""
    if os.geteuid() != 0:
        return [], "/nonexistent"
    if not _can_mount_readonly():
        pytest.skip("running as root without a mount namespace: cannot make the package "
                    "folder read-only for root")
    return (["unshare", "-m", "--propagation", "private", "sh", "-c", _RO_MOUNT, "sh",
             str(site)], "/proc/orbitland-no-home")


@pytest.fixture
def readonly_install():
    """A copy of the package in a folder the test process (as run) cannot write."""
    root = Path(tempfile.mkdtemp(prefix="orbitland-ro-"))
    os.chmod(root, 0o755)  # nobody must be able to enter it
    shutil.copytree(REPO / "orbitland_viz", root / "site" / "orbitland_viz",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for path in [root / "site", *(root / "site").rglob("*")]:
        path.chmod(0o555 if path.is_dir() else 0o444)
    try:
        yield root
    finally:
        for path in [root / "site", *(root / "site").rglob("*")]:
            path.chmod(0o755 if path.is_dir() else 0o644)
        shutil.rmtree(root, ignore_errors=True)


def _run_readonly(root: Path, env_extra: dict[str, str]) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("NUMBA_", "XDG_", "PYTHON"))}
    tmp = root / "tmp"  # the fallback cache lands here, not in the machine's /tmp
    tmp.mkdir(exist_ok=True)
    tmp.chmod(0o777)
    prefix, home = _without_write_access(root / "site")
    env.update(PYTHONPATH=str(root / "site"), HOME=home, TMPDIR=str(tmp), **env_extra)
    # -S keeps the checkout's editable install (a .pth hook) out: the copy is imported.
    site_dir = next(p for p in sys.path if p.endswith("site-packages"))
    code = f"import sys; sys.path.append({site_dir!r}); exec({SHORT_RUN!r})"
    out = subprocess.run([*prefix, sys.executable, "-S", "-c", code], cwd=root,
                         env=env, capture_output=True, text=True, timeout=300)
    if out.returncode == 0:  # the read-only copy ran, not the checkout
        assert f"FILE {root / 'site' / 'orbitland_viz' / '__init__.py'}" in out.stdout
    return out


def test_readonly_install_with_numba_cache_dir(readonly_install):
    cache = readonly_install / "cache"
    cache.mkdir()
    os.chmod(cache, 0o777)
    out = _run_readonly(readonly_install, {"NUMBA_CACHE_DIR": str(cache)})
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"STATUS ok CACHE {cache}" in out.stdout
    assert any(cache.rglob("*.nbi")), "numba wrote no cache index into NUMBA_CACHE_DIR"
    assert not list((readonly_install / "site").rglob("__pycache__"))
    assert "not writable" not in out.stderr  # NUMBA_CACHE_DIR given: no fallback warning


def test_readonly_install_without_any_writable_cache_falls_back(readonly_install):
    out = _run_readonly(readonly_install, {})
    assert out.returncode == 0, out.stderr[-3000:]
    assert "STATUS ok CACHE " in out.stdout
    used = Path(out.stdout.split("CACHE", 1)[1].strip())
    assert used.parent == readonly_install / "tmp" and used.name.startswith("orbitland-numba-")
    assert any(used.rglob("*.nbi")), "numba wrote no cache index into the fallback folder"
    assert "set NUMBA_CACHE_DIR" in out.stderr


def test_no_fallback_when_the_package_folder_is_writable(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert numba_cache.ensure_writable_cache(tmp_path) is None
    assert "NUMBA_CACHE_DIR" not in os.environ
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert numba_cache.ensure_writable_cache(Path("/proc/no-such-folder")) is None
