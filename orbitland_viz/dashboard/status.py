"""The status lines at the top of the panel: busy state, result, timings, messages.

Three pieces, each with one job:

- the *result* line says what is on screen (status, verdict) and how long each stage took:
  design (cached or re-solved), simulate, metrics, and push (handing plots and scene to
  viser);
- a striped progress bar is visible while the worker computes, once a computation has
  taken ``BUSY_DELAY_S``: most changes are done sooner, and for them the bar and the
  "computing…" line would only flash, while drawing them (the line moves the panel below
  it) cost ~15 ms of every change on a fast page (docs/browser_tests.md, sixth pass);
- the *message* line keeps the last refusal or failure visible, in the Scenario's or the
  design stage's own words, until a later result replaces it.
"""

from __future__ import annotations

import threading
from typing import Any

from ..pipeline import Run

# Words, not emoji: a browser without an emoji font shows a box.
OK_ICON, FLAG_ICON, ERROR_ICON, BUSY_ICON = "Result:", "Flagged:", "Not applied:", "Busy:"

#: A computation shows the busy state once it has run this long (s); a typical change of
#: the paper's case is shown within ~0.1 s.
BUSY_DELAY_S = 0.2


def timings_text(timings: dict[str, Any]) -> str:
    design = f"design {timings.get('design_ms', 0.0):.1f} ms"
    design += " (cached)" if timings.get("design_cached") else " (re-solved)"
    parts = [design, f"simulate {timings.get('simulate_ms', 0.0):.1f} ms",
             f"metrics {timings.get('metrics_ms', 0.0):.1f} ms"]
    if "push_ms" in timings:
        parts.append(f"push {timings['push_ms']:.1f} ms")
    return " · ".join(parts)


def result_text(run: Run, timings: dict[str, Any]) -> str:
    if run.ok:
        head = f"{OK_ICON} **{run.metrics.verdict}**"
    else:
        head = (f"{FLAG_ICON} **status: {run.status}** — {run.reason}. Shown up to the "
                f"failure (t = {run.t[-1]:.2f} s).")
    return f"{head}  \n<small>{timings_text(timings)}</small>"


class StatusPanel:
    def __init__(self, gui: Any, busy_delay_s: float = BUSY_DELAY_S) -> None:
        self._lock = threading.Lock()
        self.result = gui.add_markdown("starting…")
        self.progress = gui.add_progress_bar(100.0, animated=True, visible=False)
        self.message = gui.add_markdown("", visible=False)
        self._result_text = ""
        self.busy_delay_s = busy_delay_s
        self._busy_shown = False
        self._busy_calls = 0   # a delayed busy state shows only if no busy() came since
        self._timer: threading.Timer | None = None

    def preparing(self, text: str) -> None:
        """The page is up but has no result yet: say why, with the progress bar."""
        with self._lock:
            self._busy_shown = True
            self.result.content = f"{BUSY_ICON} {text}"
            self.progress.visible = True

    def busy(self, flag: bool) -> None:
        """The worker started (True) or finished (False): the busy state shows once a
        computation has run ``busy_delay_s``, and nothing is sent for a shorter one."""
        with self._lock:
            self._busy_calls += 1
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            if not flag:
                if self._busy_shown:
                    self._busy_shown = False
                    self.progress.visible = False
                    self.result.content = self._result_text
            elif self._busy_shown or self.busy_delay_s <= 0.0:
                self._show_busy()         # already on screen: the next job goes on
            else:
                self._timer = threading.Timer(self.busy_delay_s, self._busy_after,
                                              (self._busy_calls,))
                self._timer.daemon = True
                self._timer.start()

    def _busy_after(self, call: int) -> None:
        with self._lock:
            if call == self._busy_calls:  # no busy() since: the computation still runs
                self._timer = None
                self._show_busy()

    def _show_busy(self) -> None:
        # the text before the bar: a client (or a test) that sees the bar sees why
        self._busy_shown = True
        self.result.content = f"{BUSY_ICON} computing…  \n" + self._result_text
        self.progress.visible = True

    def show_result(self, run: Run, timings: dict[str, Any]) -> None:
        with self._lock:
            self._result_text = result_text(run, timings)
            self.result.content = self._result_text
            self.message.visible = False
            self.message.content = ""

    def show_message(self, text: str, *, title: str = ERROR_ICON) -> None:
        with self._lock:
            self.message.content = f"**{title}** {text}"
            self.message.visible = True
