"""The status lines at the top of the panel: busy state, result, timings, messages.

Three pieces, each with one job:

- the *result* line says what is on screen (status, verdict) and how long each stage took:
  design (cached or re-solved), simulate, metrics, and push (handing plots and scene to
  viser);
- a striped progress bar is visible while the worker computes;
- the *message* line keeps the last refusal or failure visible, in the Scenario's or the
  design stage's own words, until a later result replaces it.
"""

from __future__ import annotations

import threading
from typing import Any

from ..pipeline import Run

# Words, not emoji: a browser without an emoji font shows a box.
OK_ICON, FLAG_ICON, ERROR_ICON, BUSY_ICON = "Result:", "Flagged:", "Not applied:", "Busy:"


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
    def __init__(self, gui: Any) -> None:
        self._lock = threading.Lock()
        self.result = gui.add_markdown("starting…")
        self.progress = gui.add_progress_bar(100.0, animated=True, visible=False)
        self.message = gui.add_markdown("", visible=False)
        self._result_text = ""

    def preparing(self, text: str) -> None:
        """The page is up but has no result yet: say why, with the progress bar."""
        with self._lock:
            self.progress.visible = True
            self.result.content = f"{BUSY_ICON} {text}"

    def busy(self, flag: bool) -> None:
        with self._lock:
            self.progress.visible = flag
            if flag:
                self.result.content = f"{BUSY_ICON} computing…  \n" + self._result_text
            else:
                self.result.content = self._result_text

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
