"""Views off the visible tab, brought up to date once the changes pause.

viser 1.1.1 does not tell the server which tab a browser shows: a tab switch is local to
the page (client/src/dock/TabGroupFrame.tsx keeps every visited pane mounted and only
flips ``display``; no message goes back). So the server cannot update a tab "when it is
opened". What it can do is keep such views off the path from a change to its result:
the views of the other tabs (the phase portraits, the Design and Touchdown tabs, the
Basin map's marker) and the Share folder's code field are *deferred*. Each change hands
them its newest update; they run once no new update has come for ``settle_s`` seconds (a
slider drag updates them once, at the end), one after another, each under the caller's
lock so that they never interleave with a push. Newest wins per view: a view whose update
was superseded before it ran is updated once, with the newest data.

:meth:`Deferred.flush` runs what is pending at once (``DashboardApp.wait_idle`` does, so a
script or a test that waited sees every view up to date); ``calls`` counts the updates
that ran per view (the tests check that a burst of changes updates a deferred view once).
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)

#: Quiet time after the last update before the deferred views run (s). Longer than the
#: gap between two results of a slider drag (~0.1-0.2 s), shorter than a move of the hand
#: from a slider to a tab.
SETTLE_S = 0.25

Update = Callable[[], None]


class Deferred:
    """Pending view updates by name, newest wins, run when the updates pause."""

    def __init__(self, lock: Any, settle_s: float = SETTLE_S,
                 on_error: Callable[[str, Exception], None] | None = None) -> None:
        """``lock``: held while an update runs; ``on_error(name, exc)``: an update raised
        (the view keeps what it showed; the others still run)."""
        self.settle_s = settle_s
        self._on_error = on_error
        self._view_lock = lock
        self._cond = threading.Condition()
        self._pending: dict[str, tuple[int, Update]] = {}
        self._seq = 0
        self._ran: dict[str, int] = {}   # the newest submission that ran, by name
        self._last = 0.0
        self._running = 0
        self._stopping = False
        #: updates that ran, by name
        self.calls: collections.Counter[str] = collections.Counter()
        self._thread = threading.Thread(target=self._loop, name="dashboard-deferred",
                                        daemon=True)
        self._thread.start()

    def submit(self, name: str, update: Update) -> None:
        """Run ``update`` once the updates pause, unless a newer one for ``name`` comes."""
        with self._cond:
            self._seq += 1
            self._pending[name] = (self._seq, update)
            self._last = time.monotonic()
            self._cond.notify_all()

    def pending(self) -> set[str]:
        with self._cond:
            return set(self._pending)

    def flush(self) -> None:
        """Run every pending update now, in the calling thread."""
        with self._cond:
            batch, self._pending = self._pending, {}
            self._running += 1
        try:
            self._run(batch)
        finally:
            with self._cond:
                self._running -= 1
                self._cond.notify_all()

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Run what is pending and wait for a run in progress; False on timeout."""
        self.flush()
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._running and not self._stopping:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def stop(self) -> None:
        with self._cond:
            self._stopping = True
            self._cond.notify_all()

    def _run(self, batch: dict[str, tuple[int, Update]]) -> None:
        for name, (seq, update) in batch.items():
            with self._view_lock:
                # A flush and the thread may each hold a batch: never let an older
                # update run after a newer one of the same view.
                if seq <= self._ran.get(name, 0):
                    continue
                self._ran[name] = seq
                try:
                    update()
                    self.calls[name] += 1
                except Exception as exc:  # one view failing must not keep others stale
                    log.exception("dashboard: the deferred update of %s failed", name)
                    if self._on_error is not None:
                        try:
                            self._on_error(name, exc)
                        except Exception:
                            log.exception("dashboard: reporting a failed update failed")

    def _loop(self) -> None:
        with self._cond:
            while not self._stopping:
                if not self._pending:
                    self._cond.wait()
                    continue
                quiet = time.monotonic() - self._last
                if quiet < self.settle_s:
                    self._cond.wait(self.settle_s - quiet)
                    continue
                batch, self._pending = self._pending, {}
                self._running += 1
                self._cond.release()
                try:
                    self._run(batch)
                finally:
                    self._cond.acquire()
                    self._running -= 1
                    self._cond.notify_all()
