"""The wheel works outside the checkout; the metadata says what the code imports.

The wheel is built from this checkout (no build isolation: setuptools comes from the
locked set, nothing is downloaded) and installed with ``--no-deps`` into a fresh venv that
sees the dependencies of this one through a ``.pth`` path line. A path line does not run
the ``.pth`` hooks of that folder, so the checkout's editable install stays invisible and
the package is imported from the wheel (asserted on ``orbitland_viz.__file__``). Every
command runs from a folder outside the checkout.
"""

from __future__ import annotations

import ast
import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import sysconfig
import time
import tomllib
import urllib.request
import zipfile
from pathlib import Path

import numpy as np
import pytest

import orbitland_viz
from orbitland_viz import cli
from orbitland_viz.testing.browser import browser_unavailable

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
TIMEOUT_S = 300


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "--no-build-isolation", "-w", str(out), str(REPO)],
                   check=True, capture_output=True, timeout=TIMEOUT_S)
    (path,) = out.glob("orbitland_viz-*.whl")
    return path


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("venv")
    env_dir = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True,
                   timeout=TIMEOUT_S)
    site = Path(sysconfig.get_path("purelib", vars={"base": str(env_dir),
                                                     "platbase": str(env_dir)}))
    # The locked dependencies of this venv, as plain paths (no .pth hook runs from there).
    deps = [p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()]
    (site / "locked_dependencies.pth").write_text("\n".join(deps) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(env_dir / "bin" / "python"),
                    "install", "-q", "--no-deps", "--no-index", str(wheel)],
                   check=True, capture_output=True, timeout=TIMEOUT_S)
    return env_dir


@pytest.fixture(scope="module")
def wheel_numba_cache(tmp_path_factory) -> Path:
    """One numba cache for the module's runs of the installed wheel: it compiles the
    closed loop once (the first test that runs it), not once per test (10-70 s each)."""
    return tmp_path_factory.mktemp("numba-cache")


@pytest.fixture
def outside(tmp_path, wheel_numba_cache) -> Path:
    """A working folder outside the checkout; its numba-cache is the module's."""
    assert REPO not in tmp_path.parents
    (tmp_path / "numba-cache").symlink_to(wheel_numba_cache, target_is_directory=True)
    return tmp_path


def _env(outside: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "NUMBA_"))}
    env["NUMBA_CACHE_DIR"] = str(outside / "numba-cache")
    return env


def test_wheel_contents(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert {"orbitland_viz/assets/quadrotor.glb", "orbitland_viz/assets/platform.glb",
            "orbitland_viz/__main__.py", "orbitland_viz/dashboard/app.py"} <= set(names)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    meta = zipfile.ZipFile(wheel).read(
        next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert f"Version: {orbitland_viz.__version__}\n" in meta   # the one version, __init__
    assert "License-Expression: MIT" in meta
    assert 'Requires-Dist: viser<1.2,>=1.1.1; extra == "dashboard"' in meta


def test_installed_wheel_is_what_runs(venv, outside):
    code = ("import orbitland_viz, orbitland_viz.meshes as m; print(orbitland_viz.__file__); "
            "print(m.ASSET_DIR); print(m.load_asset('quadrotor') == "
            "(m.ASSET_DIR / 'quadrotor.glb').read_bytes())")
    out = subprocess.run([str(venv / "bin" / "python"), "-c", code], cwd=outside,
                         env=_env(outside), capture_output=True, text=True, check=True,
                         timeout=TIMEOUT_S)
    init, assets, same = out.stdout.split()
    assert Path(init).is_relative_to(venv) and not Path(init).is_relative_to(REPO)
    assert Path(assets).is_relative_to(venv) and (Path(assets) / "platform.glb").is_file()
    assert same == "True"  # the shipped GLB is read, not rebuilt


def test_simulate_with_summary_outside_the_checkout(venv, outside):
    pre = subprocess.run([str(venv / "bin" / "orbitland"), "precompile"], cwd=outside,
                         env=_env(outside), capture_output=True, text=True, timeout=TIMEOUT_S)
    assert pre.returncode == 0 and "compiled and cached" in pre.stdout, pre.stderr
    assert any((outside / "numba-cache").rglob("*.nbi")), "precompile cached nothing"
    out = subprocess.run([str(venv / "bin" / "orbitland"), "simulate", "--preset",
                          "paper-case1", "--out", "run.npz", "--summary", "summary.json"],
                         cwd=outside, env=_env(outside), capture_output=True, text=True,
                         timeout=TIMEOUT_S)
    assert out.returncode == 0, out.stderr
    summary = json.loads((outside / "summary.json").read_text())
    assert summary["status"] == "ok"
    with np.load(outside / "run.npz") as npz:
        assert npz["state"].shape == (npz["t"].size, 12) and npz["prde_R"].shape[1:] == (9, 9)
    # python -m orbitland_viz is the same command
    presets = subprocess.run([str(venv / "bin" / "python"), "-m", "orbitland_viz", "presets"],
                             cwd=outside, env=_env(outside), capture_output=True, text=True,
                             check=True, timeout=TIMEOUT_S)
    assert presets.stdout.startswith("paper-case1: ")


def test_dashboard_serves_its_page_outside_the_checkout(venv, outside):
    port = _free_port()
    proc = subprocess.Popen([str(venv / "bin" / "orbitland"), "dashboard", "--host",
                             "127.0.0.1", "--port", str(port)], cwd=outside,
                            env={**_env(outside), "PYTHONUNBUFFERED": "1"},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + TIMEOUT_S
        for line in proc.stdout:
            lines.append(line)
            if "first result on screen" in line or time.monotonic() > deadline:
                break
        text = "".join(lines)
        url = re.search(r"orbitland dashboard: (http://\S+)", text)
        assert url and url.group(1) == f"http://127.0.0.1:{port}", text
        with urllib.request.urlopen(url.group(1), timeout=10) as resp:
            assert resp.status == 200 and b"<html" in resp.read().lower()
        assert "first result on screen" in text, text
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            rest, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            rest, _ = proc.communicate()
    assert proc.returncode == 0, "".join(lines) + rest


def test_every_import_is_declared():
    """Each third-party module imported by the package or the tests is a declared
    requirement (the runtime's or an extra's), under its distribution's name."""
    requirements = [*PYPROJECT["project"]["dependencies"],
                    *(r for extra in PYPROJECT["project"]["optional-dependencies"].values()
                      for r in extra)]
    declared = {re.split(r"[<>=!~;\[ ]", r, maxsplit=1)[0].lower().replace("_", "-")
                for r in requirements}
    dist_of = {"IPython": "ipython", "PIL": "pillow", "umsgpack": "u-msgpack-python",
               "yaml": "pyyaml"}
    local = {"orbitland_viz", "closed_forms", "dashboard_helpers", "browser_helpers",
             "bench_browser_latency", "latency_floor_app", "profile_change", "ab_variants",
             "conftest", "loop_fingerprints", "bench_loop_stages", "test_mutation_kills_simulate"}
    found: dict[str, str] = {}
    for folder in ("orbitland_viz", "tests", "benchmarks", "scripts", "assets"):
        for path in (REPO / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    found.setdefault(name.split(".")[0], str(path.relative_to(REPO)))
    third_party = {n: p for n, p in found.items()
                   if n not in sys.stdlib_module_names and n not in local}
    missing = {n: p for n, p in third_party.items()
               if dist_of.get(n, n).lower().replace("_", "-") not in declared}
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"


def test_missing_extra_is_named(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "viser", None)  # as if the extra were not installed
    for mod in [m for m in sys.modules if m.startswith("orbitland_viz.dashboard")]:
        monkeypatch.delitem(sys.modules, mod)
    assert cli.main(["dashboard", "--port", "0"]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "dashboard needs the 'dashboard' extra" in err
    assert "pip install 'orbitland_viz[dashboard]'" in err


def test_build_floor_matches_the_license_metadata():
    # license = "MIT" (an SPDX expression) needs setuptools >= 77.
    assert PYPROJECT["project"]["license"] == "MIT"
    floor = next(r for r in PYPROJECT["build-system"]["requires"] if r.startswith("setuptools"))
    assert tuple(int(x) for x in floor.split(">=")[1].split(".")) >= (77,)
    assert (REPO / "LICENSE").read_text().startswith("MIT License")


def docs_examples(page: Path) -> tuple[dict[str, str], list[list[str]]]:
    """The files (``# file: <path>`` on their first line) and the ``orbitland snapshot``
    commands of a docs page's code blocks."""
    text = page.read_text(encoding="utf-8")
    files = {m.group(1): m.group(2) for m in re.finditer(
        r"```python\n# file: (\S+)\n(.*?)```", text, flags=re.S)}
    commands = [shlex.split(line) for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S)
                for line in block.splitlines() if line.startswith("orbitland snapshot ")]
    return files, commands


def test_the_testing_examples_pass_from_the_wheel(venv, outside):
    """docs/testing.md's examples as a user's project: the wheel in a fresh venv, the
    plugin found through its entry point, the golden image made with the docs' own
    ``orbitland snapshot`` command, pytest run in a folder outside the checkout."""
    files, commands = docs_examples(REPO / "docs" / "testing.md")
    assert len(files) >= 3 and len(commands) == 1, (files.keys(), commands)
    project = outside / "my_project"
    for rel, code in files.items():
        (project / rel).parent.mkdir(parents=True, exist_ok=True)
        (project / rel).write_text(code, encoding="utf-8")
    n_tests = sum(len(re.findall(r"^def test_", code, flags=re.M)) for code in files.values())
    env = _env(outside)
    (project / "tests" / "golden").mkdir(exist_ok=True)
    (cmd,) = commands
    snap = subprocess.run([str(venv / "bin" / cmd[0]), *cmd[1:]], cwd=project, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    browser = browser_unavailable() is None
    if browser:
        assert snap.returncode == 0, snap.stdout + snap.stderr
        assert (project / cmd[cmd.index("--out") + 1]).read_bytes()[:4] == b"\x89PNG"
    else:  # says why, exit 2
        assert snap.returncode == 2 and "needs headless Chromium" in snap.stderr, snap.stderr
    out = subprocess.run([str(venv / "bin" / "python"), "-m", "pytest", "-q", "-rs",
                          "-p", "no:cacheprovider", "--trace-config"], cwd=project, env=env,
                         capture_output=True, text=True, timeout=TIMEOUT_S)
    log = out.stdout + out.stderr
    assert out.returncode == 0, log
    plugin = re.search(r"PLUGIN registered: <module 'orbitland_viz\.testing\.plugin' "
                       r"from '([^']+)'>", log)
    assert plugin and Path(plugin.group(1)).is_relative_to(venv), log[-3000:]
    passed = int(re.search(r"(\d+) passed", log).group(1))
    skipped = int(m.group(1)) if (m := re.search(r"(\d+) skipped", log)) else 0
    assert passed + skipped == n_tests, log[-3000:]
    assert skipped == (0 if browser else 1), log[-3000:]
