"""Results no faster than each browser applies them (issue 17 §4, the slider drag).

Latest-wins in the worker bounds the server's backlog, not the page's: while a slider is
dragged, a page that paints a few frames per second (software GL) receives a new result
every ~50 ms, each ~500 kB of chart data to apply, and shows the last one only once it
has applied all those before it. So after each result the dashboard asks every browser
a question that it answers only once it has applied what came before: a read of its
``localStorage`` (``client.local_storage.get_item``, public viser API). viser's client
answers that request while it drains its message queue, in the order the messages came,
at its next rendered frame, so the answer means "the previous result is applied". The
next result's charts wait for the answers (at most :data:`MAX_WAIT_S`). A setting that
is superseded while it waits stops waiting at once and is dropped, so the newest setting
is computed while the page is still busy and goes out as soon as it answers: the page
receives the newest result it can take, as in the worker's latest-wins.

Only a client that has answered before is waited for: a protocol-level client (the tests'
byte counters) never answers, and a page that stops answering (closed, frozen past
:data:`PING_TIMEOUT_S`) is no longer waited for until it answers again.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)

#: The longest the next result waits for the pages to apply the previous one, s: a page
#: slower than this is sent the result anyway.
MAX_WAIT_S = 1.0
#: After this long without an answer a client is not waited for any more, s.
PING_TIMEOUT_S = 10.0
#: The localStorage key read (nothing is written; the value is ignored).
PING_KEY = "orbitland-paced"
#: How often a waiting result checks whether it has been superseded, s.
POLL_S = 0.01


class PagePacer:
    """Which browsers have yet to apply the last result they were sent."""

    def __init__(self, server: Any, max_wait_s: float = MAX_WAIT_S,
                 ping_timeout_s: float = PING_TIMEOUT_S) -> None:
        self._server = server
        self.max_wait_s = max_wait_s
        self.ping_timeout_s = ping_timeout_s
        self._cond = threading.Condition()
        self._unanswered: set[int] = set()   # clients with a request not yet answered
        self._answering: set[int] = set()    # clients that answer requests
        self.waits = 0                       # results that waited for a page
        self.waited_s = 0.0

    def sent(self) -> None:
        """A result's messages are queued: ask every client (one request at a time each)
        to say when it has applied them."""
        for client_id, client in self._server.get_clients().items():
            with self._cond:
                if client_id in self._unanswered:
                    continue   # its earlier request, still pending, comes after less
                self._unanswered.add(client_id)
            threading.Thread(target=self._ask, args=(client_id, client), daemon=True,
                             name=f"dashboard-pace-{client_id}").start()

    def _ask(self, client_id: int, client: Any) -> None:
        try:
            client.local_storage.get_item(PING_KEY, timeout=self.ping_timeout_s)
            answered = True
        except (RuntimeError, TimeoutError):   # gone, or not a browser, or stuck
            answered = False
        except Exception:
            log.exception("dashboard pacing: asking client %d failed", client_id)
            answered = False
        with self._cond:
            self._unanswered.discard(client_id)
            if answered:
                self._answering.add(client_id)
            else:
                self._answering.discard(client_id)
            self._cond.notify_all()

    def busy_clients(self) -> set[int]:
        """The answering clients that have not yet applied the last result."""
        with self._cond:
            return self._unanswered & self._answering

    def wait(self, superseded: Callable[[], bool] = lambda: False) -> float:
        """Block until every answering client has applied the last result, at most
        ``max_wait_s``, or until ``superseded()``; the seconds waited."""
        t0 = time.perf_counter()
        end = t0 + self.max_wait_s
        with self._cond:
            if not self._unanswered & self._answering:
                return 0.0
            self.waits += 1
            while self._unanswered & self._answering and not superseded():
                left = end - time.perf_counter()
                if left <= 0:
                    break
                self._cond.wait(min(left, POLL_S))
            waited = time.perf_counter() - t0
            self.waited_s += waited
            return waited
