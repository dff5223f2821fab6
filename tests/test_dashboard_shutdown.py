"""Ctrl-C stops ``orbitland dashboard`` within 2 s whatever it is doing (issue 33).

The process tests run the real command with both cores kept busy by spinning processes
(the machine of the failure had another job beside the tests), SIGINT it while the
opening result is still compiling the closed loop into an empty numba cache, and time
its exit. Before :mod:`orbitland_viz.dashboard.shutdown`, the interpreter's teardown
alone took 2 to 6 s there.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator

import pytest

from orbitland_viz.dashboard import shutdown

BOUND_S = shutdown.STOP_BOUND_S


@pytest.fixture
def busy_cpu() -> Iterator[Callable[[], None]]:
    """A call that sets every core spinning in a process of its own, until the test ends
    (started once the dashboard has imported, so that the test does not wait for a start
    slowed down twice)."""
    spinners: list[subprocess.Popen] = []

    def start() -> None:
        spinners.extend(subprocess.Popen([sys.executable, "-c", "while True: pass"])
                        for _ in range(os.cpu_count() or 2))
    try:
        yield start
    finally:
        for p in spinners:
            p.kill()
            p.wait()


def _start(tmp_path, *args: str) -> tuple[subprocess.Popen, list[str]]:
    env = {**os.environ, "PYTHONUNBUFFERED": "1",
           "NUMBA_CACHE_DIR": str(tmp_path / "cold-numba-cache")}
    proc = subprocess.Popen([sys.executable, "-m", "orbitland_viz", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    assert proc.stdout is not None
    stdout = proc.stdout
    threading.Thread(target=lambda: lines.extend(stdout), daemon=True).start()
    return proc, lines


def _interrupt_when(proc: subprocess.Popen, lines: list[str], mark: str,
                    wait_s: float = 120.0, signal_it: bool = True) -> float:
    """SIGINT once ``mark`` is printed; the seconds until the process has ended."""
    deadline = time.monotonic() + wait_s
    while not any(mark in line for line in lines):
        assert proc.poll() is None, "".join(lines)
        assert time.monotonic() < deadline, "".join(lines)
        time.sleep(0.02)
    if not signal_it:
        return 0.0
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    return time.monotonic() - t0


def test_ctrl_c_while_the_first_result_compiles_stops_within_the_bound(tmp_path, busy_cpu):
    proc, lines = _start(tmp_path, "dashboard", "--port", "0")
    _interrupt_when(proc, lines, "server listening", signal_it=False)
    busy_cpu()
    took = _interrupt_when(proc, lines, "(Ctrl-C to stop)")
    time.sleep(0.1)  # the reader thread takes the last lines
    text = "".join(lines)
    assert "first result on screen" not in text  # it was still compiling
    assert took < BOUND_S, f"{took:.2f} s\n{text}"
    assert proc.returncode == 0, text
    assert "stopping" in text and "Traceback" not in text, text


def test_a_failure_while_the_views_are_built_leaves_no_server(monkeypatch):
    """Ctrl-C (or an error) between the server's start and the dashboard's: the server is
    stopped, its port free again."""
    from orbitland_viz.dashboard import app as app_module

    started: list = []

    class Recorded(app_module.viser.ViserServer):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            started.append(self)

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(app_module.viser, "ViserServer", Recorded)
    monkeypatch.setattr(app_module.DashboardApp, "__init__", interrupted)
    with pytest.raises(KeyboardInterrupt):
        app_module.create_app(port=0, wait=False)
    (server,) = started
    port = server.get_port()
    with socket.socket() as probe:
        assert probe.connect_ex(("127.0.0.1", port)) != 0  # nobody listens there


def test_stop_within_gives_up_on_a_stop_that_hangs_and_names_the_threads(caplog):
    release = threading.Event()
    held = threading.Thread(target=release.wait, name="held-by-a-compile", daemon=True)
    held.start()
    t0 = time.monotonic()
    with caplog.at_level(logging.WARNING, logger=shutdown.__name__):
        assert shutdown.stop_within(lambda: release.wait(30), timeout_s=0.3) is False
    took = time.monotonic() - t0
    release.set()
    assert 0.3 <= took < 0.3 + 0.5
    assert "more than 0.3 s" in caplog.text and "held-by-a-compile" in caplog.text


def test_stop_within_returns_once_the_stop_is_done_and_survives_its_failure(caplog):
    calls: list[float] = []
    assert shutdown.stop_within(lambda: calls.append(time.monotonic()), 5.0) is True
    assert len(calls) == 1

    def fails() -> None:
        raise RuntimeError("a view would not stop")

    t0 = time.monotonic()
    with caplog.at_level(logging.ERROR, logger=shutdown.__name__):
        assert shutdown.stop_within(fails, 5.0) is True
    assert time.monotonic() - t0 < 1.0
    assert "a view would not stop" in caplog.text
