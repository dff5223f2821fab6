"""Ctrl-C stops the dashboard within :data:`STOP_BOUND_S`, whatever it is doing.

Three things held a stopping dashboard for seconds, and on a loaded machine with a cold
numba cache for more than 20 s (issue 33):

- the interpreter's own teardown after ``main`` returned: with numba, LLVM, casadi and
  plotly loaded, its final garbage collection took 1.5 to 4 s on a busy 2-core machine
  (seen with ``faulthandler``: the main thread "Garbage-collecting", no Python frame);
- ``concurrent.futures``' exit hook, which joins every pool thread still running a task
  (a basin, map or robustness sweep's current run, perhaps compiling);
- :meth:`DashboardApp.stop` itself, whose worker join waits up to 5 s.

So the command line stops the app on a thread of its own for at most the bound's first
part (:func:`stop_within`), then ends the process at once (:func:`end_process`, after
flushing what was printed and logged), without the teardown: nothing of the dashboard
needs it (numba writes its cache with an atomic rename when a compilation ends, the
share panel writes its files before it answers). A C-level watchdog
(:func:`arm_backstop`, :func:`faulthandler.dump_traceback_later`, which needs no GIL)
ends the process at the bound in any case, and prints every thread's stack so that what
held it can be found.
"""

from __future__ import annotations

import contextlib
import faulthandler
import logging
import os
import sys
import threading
from collections.abc import Callable

log = logging.getLogger(__name__)

#: How long Ctrl-C may take to stop the dashboard (s), from the moment Python delivers it.
STOP_BOUND_S = 2.0
#: The part of the bound the orderly stop may use; the rest is for flushing and leaving.
ORDERLY_STOP_S = 1.2


def arm_backstop(bound_s: float = STOP_BOUND_S) -> None:
    """End the process with status 1 after ``bound_s`` seconds, printing every thread's
    stack to stderr, unless it has ended before (a C thread: it runs with the GIL held)."""
    faulthandler.dump_traceback_later(bound_s, exit=True)


def stop_within(stop: Callable[[], None], timeout_s: float = ORDERLY_STOP_S) -> bool:
    """Run ``stop`` on a daemon thread and wait for it at most ``timeout_s`` seconds.

    True if it finished in time; otherwise logs what is still running and returns False
    (the process is about to end anyway). A second Ctrl-C during the wait ends it too.
    """
    def guarded() -> None:
        try:
            stop()
        except Exception:  # a view failing to stop must not keep the process alive
            log.exception("dashboard: stopping failed")

    thread = threading.Thread(target=guarded, name="dashboard-stop", daemon=True)
    thread.start()
    with contextlib.suppress(KeyboardInterrupt):
        thread.join(timeout_s)
    if thread.is_alive():
        busy = sorted(t.name for t in threading.enumerate()
                      if t.is_alive() and t is not threading.current_thread())
        log.warning("dashboard: stopping took more than %.1f s; leaving anyway "
                    "(threads still running: %s)", timeout_s, ", ".join(busy))
        return False
    return True


def end_process(code: int) -> None:
    """Flush stdout, stderr and the logs, then end the process with ``code`` at once
    (``os._exit``: no interpreter teardown, no exit hooks, no joins)."""
    try:
        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
    finally:
        os._exit(code)
