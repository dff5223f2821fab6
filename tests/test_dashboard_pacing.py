"""Results no faster than each page applies them (issue 17 §4, :mod:`.pacing`).

A protocol-level client plays the browser: it answers the dashboard's localStorage reads
(as viser's page does once it has applied everything before them) only while it is told
to, i.e. while it is not "busy". Counted on the wire: a page that is busy while several
settings follow each other receives one result, the newest, once it is free; a client
that never answers is sent every result as before.
"""

from __future__ import annotations

import time

import dashboard_helpers as h
import pytest

WAIT = 60.0
X0 = (0.30, 0.32, 0.34, 0.36, 0.38)   # initial x: no re-solve, ~50 ms a result
#: Longer than one result takes: without pacing each of them would be sent.
SPACING_S = 0.4


@pytest.fixture
def dash(app):
    app = h.back_to_case1(app, WAIT)
    max_wait = app.pacer.max_wait_s
    yield app
    app.pacer.max_wait_s = max_wait
    assert app.wait_idle(WAIT)


def _chart_batches(dash, page: h.ByteCounter, start: int) -> int:
    x_uuid = dash.plots.handles["x"]._impl.uuid
    return sum(1 for b in page.batches_since(start) if any(u == x_uuid for _, u in b))


def _until(cond, timeout: float = WAIT) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


def test_a_busy_page_is_sent_only_the_newest_result(dash):
    dash.pacer.max_wait_s = WAIT   # the page decides here, not the cap
    page = h.ByteCounter(dash.port, decode=True, answer_reads=True)
    try:
        page.announce_camera()
        assert page.wait_quiet(timeout=WAIT)
        assert dash.set_value("initial_state.x", 0.28) and dash.wait_idle(WAIT)
        assert _until(lambda: page.answered >= 1), "the page was never asked"
        page.answering.clear()                       # the page is busy from now on
        assert dash.set_value("initial_state.x", 0.29) and dash.wait_idle(WAIT)
        assert _until(lambda: dash.pacer.busy_clients()), "no answer is awaited"
        start, dropped = page.batch_count(), dash.worker.jobs_dropped
        for x in X0:
            assert dash.set_value("initial_state.x", x)
            time.sleep(SPACING_S)
        assert _chart_batches(dash, page, start) == 0
        assert not dash.worker.is_idle()             # the newest waits for the page
        page.answering.set()                         # the page has applied the last one
        assert dash.wait_idle(WAIT)
        time.sleep(0.3)                              # the push's batches are on their way
        assert _chart_batches(dash, page, start) == 1
        run = dash.current_run
        assert run.scenario.initial_state.x == X0[-1]
        h.assert_charts_show(dash.server, dash.plots.handles, run)
        # Each setting but the last was computed, waited for the page and stopped when
        # the next one came; the last one went out once the page had answered.
        assert dash.worker.jobs_dropped - dropped == len(X0) - 1
    finally:
        page.answering.set()
        page.close()


def test_a_client_that_never_answers_is_sent_every_result(dash):
    page = h.ByteCounter(dash.port, decode=True)     # never answers a read
    try:
        page.announce_camera()
        assert page.wait_quiet(timeout=WAIT)
        assert dash.set_value("initial_state.x", 0.28) and dash.wait_idle(WAIT)
        time.sleep(0.3)
        start, waits = page.batch_count(), dash.pacer.waits
        for x in X0[:3]:
            assert dash.set_value("initial_state.x", x) and dash.wait_idle(WAIT)
            time.sleep(0.3)
        assert _chart_batches(dash, page, start) == 3
        assert page.reads >= 1 and dash.pacer.waits == waits
        assert not dash.pacer.busy_clients()
    finally:
        page.close()


def test_a_page_busy_past_the_cap_is_sent_the_result_anyway(dash):
    dash.pacer.max_wait_s = 0.5
    page = h.ByteCounter(dash.port, decode=True, answer_reads=True)
    try:
        page.announce_camera()
        assert page.wait_quiet(timeout=WAIT)
        assert dash.set_value("initial_state.x", 0.28) and dash.wait_idle(WAIT)
        assert _until(lambda: page.answered >= 1), "the page was never asked"
        page.answering.clear()                       # busy, and it stays busy
        assert dash.set_value("initial_state.x", 0.29) and dash.wait_idle(WAIT)
        assert _until(lambda: dash.pacer.busy_clients()), "no answer is awaited"
        start, waits = page.batch_count(), dash.pacer.waits
        t0 = time.monotonic()
        assert dash.set_value("initial_state.x", X0[0]) and dash.wait_idle(WAIT)
        time.sleep(0.3)
        assert _chart_batches(dash, page, start) == 1
        assert dash.pacer.waits == waits + 1
        assert time.monotonic() - t0 >= dash.pacer.max_wait_s   # it did wait, that long
        assert dash.current_run.scenario.initial_state.x == X0[0]
    finally:
        page.answering.set()
        page.close()
