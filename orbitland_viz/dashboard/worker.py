"""The one background thread that turns settings into results.

viser runs plain ``def`` GUI callbacks on a thread pool, so several control changes can
arrive at once. None of them computes anything: each hands its validated
:class:`~orbitland_viz.scenario.Scenario` to :meth:`Worker.submit` and returns. The worker
thread keeps only the newest pending setting (a burst of slider events collapses into one
job; the latest setting always wins) and stamps every submission with a generation number.
A result whose generation is older than the newest submission is dropped instead of shown,
so a slow, stale computation can never overwrite a newer one on screen.

The worker never dies of an exception: design, simulation and the view update (``push``)
are each guarded; a failure is handed to ``on_failure`` with a plain-language message and
the loop goes on with the next setting.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .. import pipeline
from ..pipeline import DesignError, Run
from ..scenario import Scenario

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Job:
    generation: int
    scenario: Scenario
    submitted: float  # time.perf_counter() when the control changed


@dataclass
class Outcome:
    """What one job produced: a run (possibly flagged, status != "ok") or a failure."""

    job: Job
    run: Run | None = None
    error: str | None = None          # plain-language message when there is no run
    error_kind: str | None = None     # "design" (DesignError) or "exception"
    timings: dict[str, float | bool] = field(default_factory=dict)


def run_timings(run: Run) -> dict[str, float | bool]:
    """The pipeline's stage timings of ``run`` in ms, as the status line shows them."""
    return {
        "design_ms": 1e3 * float(run.timings.get("design_s", 0.0)),
        "design_cached": bool(run.timings.get("design_cached", False)),
        "simulate_ms": 1e3 * float(run.timings.get("simulate_s", 0.0)),
        "metrics_ms": 1e3 * float(run.timings.get("metrics_s", 0.0)),
    }


#: The views: ``push(outcome)`` shows a run and returns nothing; ``fail(outcome)`` shows a
#: failure message while the last good result stays on screen; ``busy(flag)`` toggles the
#: busy indicator.
PushFn = Callable[[Outcome], None]
FailFn = Callable[[Outcome], None]
BusyFn = Callable[[bool], None]


class Worker:
    """A single daemon thread: coalesces submissions, computes, and pushes the newest."""

    def __init__(self, push: PushFn, fail: FailFn, busy: BusyFn | None = None,
                 compute: Callable[[Scenario], Run] | None = None) -> None:
        self._push = push
        self._fail = fail
        self._busy = busy or (lambda _flag: None)
        # pipeline.run is looked up at call time, so tests can monkeypatch pipeline.design.
        self._compute = compute or (lambda s: pipeline.run(s))
        self._cond = threading.Condition()
        self._pending: Job | None = None
        self._running: Job | None = None
        self._generation = 0
        self._shown_generation = 0
        self._stopping = False
        self.jobs_done = 0
        self.jobs_dropped = 0
        self.last_latency: float | None = None   # control change → handed to viser, s
        self._thread = threading.Thread(target=self._loop, name="dashboard-worker",
                                        daemon=True)
        self._thread.start()

    # --- called from any thread ---------------------------------------------------------

    def submit(self, scenario: Scenario) -> int:
        """Queue ``scenario`` (replacing any pending one); returns its generation."""
        with self._cond:
            self._generation += 1
            self._pending = Job(self._generation, scenario, time.perf_counter())
            self._cond.notify_all()
            return self._generation

    @property
    def generation(self) -> int:
        """The newest generation submitted."""
        with self._cond:
            return self._generation

    @property
    def shown_generation(self) -> int:
        """The generation of the outcome on screen (a run or a failure message)."""
        with self._cond:
            return self._shown_generation

    def is_idle(self) -> bool:
        with self._cond:
            return self._pending is None and self._running is None

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until nothing is pending or running; False if ``timeout`` s passed first."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._pending is not None or self._running is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def stop(self, timeout: float = 5.0) -> None:
        with self._cond:
            self._stopping = True
            self._pending = None
            self._cond.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    # --- the worker thread --------------------------------------------------------------

    def _is_stale(self, job: Job) -> bool:
        with self._cond:
            return job.generation < self._generation

    def _loop(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._stopping:
                    self._cond.wait()
                if self._stopping:
                    return
                job, self._pending = self._pending, None
                self._running = job
            try:
                self._safe_busy(True)
                self._process(job)
            except Exception:  # the loop must survive anything, even a broken view
                log.exception("dashboard worker: unexpected error in job %d", job.generation)
            finally:
                with self._cond:
                    self._running = None
                    idle = self._pending is None
                    self.jobs_done += 1
                    self._cond.notify_all()
                if idle:
                    self._safe_busy(False)

    def _safe_busy(self, flag: bool) -> None:
        try:
            self._busy(flag)
        except Exception:
            log.exception("dashboard worker: the busy indicator failed")

    def _process(self, job: Job) -> None:
        t0 = time.perf_counter()
        outcome = Outcome(job)
        try:
            run = self._compute(job.scenario)
        except DesignError as exc:
            outcome.error, outcome.error_kind = str(exc), "design"
        except Exception as exc:
            log.exception("dashboard worker: design/run failed for generation %d",
                          job.generation)
            outcome.error = f"the computation failed with {type(exc).__name__}: {exc}"
            outcome.error_kind = "exception"
        else:
            outcome.run = run
            outcome.timings = run_timings(run)
        outcome.timings["compute_ms"] = 1e3 * (time.perf_counter() - t0)

        # Generation check: a newer setting arrived while this one was computing, so this
        # result is already out of date; the worker picks the newer job up next.
        if self._is_stale(job):
            with self._cond:
                self.jobs_dropped += 1
            return
        if outcome.run is None:
            self._deliver(self._fail, outcome)
            return
        try:
            self._push(outcome)  # measures and records its own "push_ms"
        except Exception as exc:
            log.exception("dashboard worker: pushing the result to the views failed")
            outcome.error = f"showing the result failed with {type(exc).__name__}: {exc}"
            outcome.error_kind = "exception"
            outcome.run = None
            self._deliver(self._fail, outcome)
            return
        self.last_latency = time.perf_counter() - job.submitted
        with self._cond:
            self._shown_generation = max(self._shown_generation, job.generation)

    def _deliver(self, fn: FailFn, outcome: Outcome) -> None:
        try:
            fn(outcome)
        except Exception:
            log.exception("dashboard worker: showing a failure message failed")
        with self._cond:
            self._shown_generation = max(self._shown_generation, outcome.job.generation)
