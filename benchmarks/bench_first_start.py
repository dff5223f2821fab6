"""First start of the dashboard and of the library, each in a fresh process.

Run: ``.venv/bin/python benchmarks/bench_first_start.py [--repeats N]``.

*Cold* runs get an empty ``NUMBA_CACHE_DIR`` each (as on a fresh install: every numba
function compiles); *warm* runs reuse the cache the first cold run left. Printed, as
medians over the repeats (seconds from starting the process):

- ``page``: ``python app.py`` answers an HTTP GET of the page (target: < 5 s);
- ``first result``: the dashboard logs that the first result is on screen, i.e. handed to
  viser (targets: < 10 s cold, < 3 s warm);
- ``ov.run``: ``import orbitland_viz; orbitland_viz.run(paper-case1)`` in a fresh process;
- the baseline, measured in the same run: a bare ``viser.ViserServer`` serving its page
  (the floor for ``page``), and the ratio to it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

from orbitland_viz.dashboard.app import FIRST_RESULT_MARK

REPO = Path(__file__).resolve().parents[1]
TIMEOUT_S = 180.0

VISER_ALONE = """
import sys, time, viser
server = viser.ViserServer(host="127.0.0.1", port=int(sys.argv[1]), verbose=False)
time.sleep(3600)
"""

LIBRARY_RUN = """
import time
t0 = time.perf_counter()
import orbitland_viz as ov
run = ov.run(ov.presets.get("paper-case1"))
print(f"{time.perf_counter() - t0:.3f} {run.status}")
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _page_served(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=1.0) as resp:
            return resp.status == 200 and b"<html" in resp.read(4096).lower()
    except OSError:
        return False


def time_server(cmd: list[str], port: int, env: dict[str, str],
                wait_mark: bool) -> tuple[float, float | None]:
    """(seconds to the page served, seconds to FIRST_RESULT_MARK or None)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    marked = threading.Event()
    mark_at: list[float] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            if FIRST_RESULT_MARK in line and not mark_at:
                mark_at.append(time.perf_counter() - t0)
                marked.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    url = f"http://127.0.0.1:{port}/"
    try:
        page = None
        while time.perf_counter() - t0 < TIMEOUT_S:
            if proc.poll() is not None:
                raise RuntimeError(f"{cmd} exited with {proc.returncode}")
            if _page_served(url):
                page = time.perf_counter() - t0
                break
            time.sleep(0.05)
        if page is None:
            raise RuntimeError(f"no page on {url} after {TIMEOUT_S:g} s")
        if wait_mark and not marked.wait(max(TIMEOUT_S - page, 1.0)):
            raise RuntimeError(f"no '{FIRST_RESULT_MARK}' line after {TIMEOUT_S:g} s")
        return page, (mark_at[0] if mark_at else None)
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def time_library(env: dict[str, str]) -> float:
    out = subprocess.run([sys.executable, "-c", LIBRARY_RUN], cwd=REPO, env=env,
                         capture_output=True, text=True, check=True, timeout=TIMEOUT_S)
    return float(out.stdout.split()[0])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    root = Path(tempfile.mkdtemp(prefix="orbitland-first-start-"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    app = [sys.executable, "app.py", "--host", "127.0.0.1"]
    rows: dict[str, list[float]] = {}

    def add(name: str, value: float | None) -> None:
        if value is not None:
            rows.setdefault(name, []).append(value)

    try:
        warm_dir = root / "warm"
        for i in range(args.repeats):
            cold_dir = warm_dir if i == 0 else root / f"cold{i}"
            cold_env = {**env, "NUMBA_CACHE_DIR": str(cold_dir)}
            port = free_port()
            page, first = time_server([*app, "--port", str(port)], port, cold_env, True)
            add("cold: page served", page)
            add("cold: first result on screen", first)
            add("cold: ov.run in a fresh process",
                time_library({**env, "NUMBA_CACHE_DIR": str(root / f"lib{i}")}))
        warm_env = {**env, "NUMBA_CACHE_DIR": str(warm_dir)}
        for _ in range(args.repeats):
            port = free_port()
            page, first = time_server([*app, "--port", str(port)], port, warm_env, True)
            add("warm: page served", page)
            add("warm: first result on screen", first)
            add("warm: ov.run in a fresh process", time_library(warm_env))
            port = free_port()
            add("baseline: viser alone, page served",
                time_server([sys.executable, "-c", VISER_ALONE, str(port)], port, env,
                            False)[0])
    finally:
        shutil.rmtree(root, ignore_errors=True)

    floor = statistics.median(rows["baseline: viser alone, page served"])
    print(f"first start, {args.repeats} fresh processes each (median / min / max, s)")
    for name, values in rows.items():
        med = statistics.median(values)
        ratio = f"  {med / floor:5.1f}x viser alone" if "page served" in name else ""
        print(f"  {name:38s} {med:7.2f} {min(values):7.2f} {max(values):7.2f}{ratio}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
