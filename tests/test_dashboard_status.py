"""The status panel's busy state (``dashboard/status.py``): shown only for a computation
that outlasts ``busy_delay_s``, and nothing is sent for a shorter one."""

from __future__ import annotations

import time

import pytest

from orbitland_viz.dashboard.status import BUSY_DELAY_S, StatusPanel

DELAY = 0.15
WAIT = 5.0


class Handle:
    """A GUI handle that records every assignment, as viser would send it."""

    def __init__(self, log: list, name: str, **props) -> None:
        object.__setattr__(self, "_log", log)
        object.__setattr__(self, "_name", name)
        for k, v in props.items():
            object.__setattr__(self, k, v)

    def __setattr__(self, key: str, value) -> None:
        self._log.append((self._name, key, value))
        object.__setattr__(self, key, value)


class Gui:
    def __init__(self) -> None:
        self.log: list = []
        self._markdowns = iter(("result", "message"))   # StatusPanel's order

    def add_markdown(self, content: str, visible: bool = True) -> Handle:
        name = next(self._markdowns)
        self.log.append((name, "content", content))
        return Handle(self.log, name, content=content, visible=visible)

    def add_progress_bar(self, value: float, animated: bool, visible: bool) -> Handle:
        return Handle(self.log, "progress", value=value, animated=animated, visible=visible)


def panel(delay: float = DELAY) -> tuple[StatusPanel, list]:
    gui = Gui()
    p = StatusPanel(gui, busy_delay_s=delay)
    p._result_text = "Result: **landed**"
    gui.log.clear()
    return p, gui.log


def busy_sent(log: list) -> bool:
    return any((n, k, v) == ("progress", "visible", True) or
               (n == "result" and k == "content" and "computing" in v) for n, k, v in log)


def wait_for(cond, timeout: float = WAIT) -> float:
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.005)
    return time.monotonic() - t0


def test_the_default_delay_is_shorter_than_a_hand_can_notice():
    assert 0.0 < BUSY_DELAY_S <= 0.25


def test_a_short_computation_sends_nothing():
    p, log = panel()
    p.busy(True)
    p.busy(False)
    time.sleep(DELAY + 0.15)              # the cancelled delay must not fire late
    assert log == []


def test_a_chain_of_short_jobs_sends_nothing():
    p, log = panel()
    for _ in range(5):                    # the worker calls busy(True) per job
        p.busy(True)
        time.sleep(DELAY / 3)
    p.busy(False)
    time.sleep(DELAY + 0.15)
    assert log == []


def test_a_long_computation_shows_the_busy_state_after_the_delay_and_clears_it():
    p, log = panel()
    t0 = time.monotonic()
    p.busy(True)
    waited = wait_for(lambda: busy_sent(log))
    assert waited >= DELAY - 0.01 and time.monotonic() - t0 >= DELAY - 0.01
    assert p.progress.visible is True
    assert p.result.content.startswith("Busy: computing…") and "landed" in p.result.content
    p.busy(False)
    assert p.progress.visible is False and p.result.content == "Result: **landed**"


def test_the_next_job_of_a_busy_worker_shows_the_line_again_at_once():
    p, log = panel()
    p.busy(True)
    wait_for(lambda: busy_sent(log))
    p.result.content = "Result: **newer**"   # show_result of the first job
    p._result_text = "Result: **newer**"
    log.clear()
    p.busy(True)                          # the second job: the bar is still on screen
    assert busy_sent(log) and "newer" in p.result.content


def test_preparing_is_shown_at_once_and_cleared_by_busy_false():
    p, _ = panel()
    p.preparing("solving the design…")
    assert p.progress.visible is True and "solving" in p.result.content
    p.busy(False)
    assert p.progress.visible is False and p.result.content == "Result: **landed**"


@pytest.mark.parametrize("delay", [0.0, -1.0])
def test_no_delay_shows_at_once(delay):
    p, log = panel(delay)
    p.busy(True)
    assert busy_sent(log)


def test_a_delay_that_fires_after_the_job_ended_sends_nothing():
    """The timer may already be running (waiting for the lock) when busy(False) comes:
    cancelling is then too late, and the count of busy() calls must stop it."""
    p, log = panel()
    p.busy(True)
    timer, call = p._timer, p._busy_calls
    p.busy(False)
    assert timer.finished.is_set()       # cancelled: it will not wake at all
    p._busy_after(call)                  # as if it had fired just before the cancel
    assert log == []
