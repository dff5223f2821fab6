"""Many clients at once, and churn: the server keeps serving, keeps its memory, logs no
traceback, and one client's bad input does not disturb the others.

Clients are real tabs where what a client *shows* matters (the scene, the error text, the
last good result) and protocol-level websocket clients (:class:`browser_helpers.WsClient`,
viser's subprotocol, everything a tab receives) where only the server's side matters. With
Chromium's software GL a tab costs about a CPU-second to open and keeps drawing; ten tabs
plus a hundred more opened and closed would take minutes on a 2-core machine, while the
server sees the same connections, replays and disconnections either way.

- held: ``HELD_TABS`` tabs + ``HELD_WS`` websocket clients (10 clients) stay connected
  while playback runs, through the whole module;
- churn: ``CHURN`` open/close cycles after ``WARMUP`` warm-up cycles; every
  ``TAB_EVERY``-th cycle is a tab, the others websocket clients that close at different
  stages (right after the handshake, after the first frame, after the whole replay).
"""

from __future__ import annotations

import math
import re
import time

import browser_helpers as bh
import pytest

pytestmark = pytest.mark.browser

HELD_TABS = 2
HELD_WS = 8
WARMUP = 5
CHURN = 100
TAB_EVERY = 20
RSS_LIMIT_MB = 30.0
SMALL = {"width": 800, "height": 600}
PERIOD = r"\bperiod\b"
X_CHART = r"^x and the platform"


@pytest.fixture(scope="module")
def held(browser, server):
    """The 10 clients that stay connected: (tabs, websocket clients)."""
    contexts, tabs, clients = [], [], []
    try:
        for _ in range(HELD_TABS):
            context, tab = bh.new_dash(browser, server.url, viewport=SMALL)
            contexts.append(context)
            tab.page.goto(server.url, wait_until="commit")
            tabs.append(tab)
        for tab in tabs:
            tab.wait_ready()
        for _ in range(HELD_WS):
            clients.append(bh.WsClient(server.url))
        for c in clients:
            assert c.wait_first_frame(30), "a websocket client got nothing"
        yield tabs, clients
    finally:
        for c in clients:
            c.close()
        for context in contexts:
            context.close()


def _frames(clients: list[bh.WsClient]) -> list[int]:
    return [c.snapshot()[0] for c in clients]


def _assert_all_receive(clients: list[bh.WsClient], seconds: float = 1.0) -> None:
    before = _frames(clients)
    time.sleep(seconds)
    after = _frames(clients)
    stalled = [i for i, (a, b) in enumerate(zip(before, after, strict=True)) if b <= a]
    assert not stalled, f"websocket clients {stalled} received nothing in {seconds} s"


def _assert_moves(tab: bh.DashPage, timeout: float = 10.0) -> None:
    """The tab's quadrotor moves (poses arrive and are drawn); tolerant of slow frames."""
    p0 = tab.world_position()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        time.sleep(0.25)
        if math.dist(p0, tab.world_position()) > 1e-4:
            return
    raise AssertionError(f"the quadrotor did not move in {timeout} s")


def _ensure_playing(tab: bh.DashPage) -> None:
    if tab.timeline_paused():
        tab.play_button().click()


def test_ten_clients_receive_playback(held):
    tabs, clients = held
    assert len(tabs) + len(clients) == 10
    _ensure_playing(tabs[0])
    _assert_all_receive(clients)
    for tab in tabs:
        _assert_moves(tab)
        assert not tab.page_errors, tab.page_errors
        assert not tab.console_errors, tab.console_errors


def test_invalid_input_in_one_tab_leaves_the_others_working(held):
    tabs, clients = held
    bad, other = tabs[0], tabs[1]
    plot0, trail0 = other.uplot(X_CHART), other.trail()
    try:
        bad.type_into(PERIOD, "-3")
        bad.wait_text(r"platform\.period = -3(\.0)?: must be")
        time.sleep(0.5)
        # The other tab keeps the last good result, its controls and the motion.
        assert other.slider_value(PERIOD) == "5"
        assert other.uplot(X_CHART) == plot0
        assert other.trail() == trail0
        assert bh.RESULT_RE.search(other.status_text())
        _assert_moves(other)
        _assert_all_receive(clients)
    finally:
        bad.type_into(PERIOD, "5")


def _churn_cycle(browser, url: str, k: int) -> None:
    if k % TAB_EVERY == TAB_EVERY - 1:
        context, tab = bh.new_dash(browser, url, viewport=SMALL)
        try:
            with tab.page.expect_websocket(timeout=bh.PAGE_TIMEOUT * 1e3) as ws_info:
                tab.page.goto(url, wait_until="commit")
            ws_info.value.wait_for_event("framereceived", timeout=bh.PAGE_TIMEOUT * 1e3)
            assert not tab.page_errors, tab.page_errors
            assert not tab.console_errors, tab.console_errors
        finally:
            context.close()
        return
    client = bh.WsClient(url)
    try:
        stage = k % 3
        if stage >= 1:
            assert client.wait_first_frame(30), f"churn client {k} got nothing"
        if stage == 2:
            client.wait_quiet(quiet=0.1, timeout=30)
    finally:
        client.close()


def test_churn_keeps_serving_memory_and_a_clean_log(browser, server, held):
    tabs, clients = held
    for k in range(WARMUP):
        _churn_cycle(browser, server.url, k)
    time.sleep(1.0)
    rss0 = server.rss_kb()
    t0 = time.monotonic()
    for k in range(CHURN):
        _churn_cycle(browser, server.url, k)
        assert server.alive(), f"the server died during churn cycle {k}"
    churn_s = time.monotonic() - t0
    time.sleep(2.0)
    rss1 = server.rss_kb()
    growth_mb = (rss1 - rss0) / 1024
    print(f"\nchurn: {CHURN} cycles in {churn_s:.1f} s; server RSS {rss0 / 1024:.1f} MB "
          f"-> {rss1 / 1024:.1f} MB ({growth_mb:+.1f} MB)")

    # Still serving: a new tab loads and shows the scene and a result; the held clients
    # still receive playback.
    context, final = bh.new_dash(browser, server.url, viewport=SMALL)
    try:
        final.open()
        assert final.node_info("/quadrotor")["meshes"] > 0
        assert not final.page_errors, final.page_errors
        assert not final.console_errors, final.console_errors
    finally:
        context.close()
    _assert_all_receive(clients)
    _assert_moves(tabs[1])

    assert growth_mb <= RSS_LIMIT_MB, (f"server RSS grew by {growth_mb:.1f} MB over {CHURN} "
                                       f"connections ({rss0} kB -> {rss1} kB)")
    log = server.stderr_text()
    assert "Traceback" not in log, "the server logged a traceback:\n" + log[-4000:]
    assert not re.search(r"^(ERROR|CRITICAL)\b", log, re.M), log[-4000:]
