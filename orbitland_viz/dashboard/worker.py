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
the loop goes on with the next setting. When a push fails part-way (some views already
show the new run, others not), the last good result is pushed again, so the views agree
with each other and with ``current_run``.

Deadline. Each job computes on a thread of its own and the worker waits for it at most
``deadline_s`` seconds (default :data:`DEFAULT_DEADLINE_S`; ``None`` waits for ever).
Past it the job is *abandoned*: the worker says "the computation took longer than 5 s
and was abandoned", the last good result stays, and the worker goes on with the next
job. Python cannot interrupt a thread, and the compiled (numba) simulation loop does not
even return to the interpreter until it ends, so the abandoned computation finishes in
the background; its result, when it arrives, is discarded. (The closed-loop kernel holds
the GIL while it runs, so a pathologically slow simulation also slows the server for
that time; the deadline bounds how long the *dashboard* waits, not the CPU it uses.)

Abandoned work cannot pile up: at most one abandoned computation runs in the
background. While it does, the next computation starts as usual but cannot itself be
abandoned: if it passes the deadline too, the worker says so and keeps waiting for it
until the earlier one has finished; then it gets ``deadline_s`` more (or is abandoned at
once if a newer setting is already waiting). So there are never more than two
computation threads, and at most one of them is abandoned.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from .. import pipeline
from ..pipeline import DesignError, Run
from ..scenario import Scenario

log = logging.getLogger(__name__)

#: How long the worker waits for one computation before abandoning it, s. The paper's
#: cases take ~0.1 s (design cached) to ~1 s (Riccati re-solved) on a laptop.
DEFAULT_DEADLINE_S = 5.0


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
    error_kind: str | None = None     # "design" (DesignError), "exception" or "timeout"
    timings: dict[str, float | bool] = field(default_factory=dict)


def run_timings(run: Run) -> dict[str, float | bool]:
    """The pipeline's stage timings of ``run`` in ms, as the status line shows them."""
    return {
        "design_ms": 1e3 * float(run.timings.get("design_s", 0.0)),
        "design_cached": bool(run.timings.get("design_cached", False)),
        "simulate_ms": 1e3 * float(run.timings.get("simulate_s", 0.0)),
        "metrics_ms": 1e3 * float(run.timings.get("metrics_s", 0.0)),
    }


class StageClock:
    """Wall time of the named stages of one push, in ms (a repeated stage adds up).

    The push records them in ``Outcome.timings`` as ``"push:<stage>"`` (see
    benchmarks/profile_change.py); the status line shows only their total, ``push_ms``.
    """

    def __init__(self) -> None:
        self.ms: dict[str, float] = {}

    @contextlib.contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.ms[name] = self.ms.get(name, 0.0) + 1e3 * (time.perf_counter() - t0)

    def record(self, timings: dict[str, float | bool]) -> None:
        timings.update({f"push:{k}": v for k, v in self.ms.items()})


def _seconds(s: float) -> str:
    return f"{s:g} s"


def timeout_message(deadline_s: float) -> str:
    return (f"the computation took longer than {_seconds(deadline_s)} and was abandoned "
            "(the compiled simulation cannot be interrupted: it finishes in the "
            "background and its result is discarded).")


def still_waiting_message(deadline_s: float) -> str:
    return (f"the computation is taking longer than {_seconds(deadline_s)}; an earlier "
            "abandoned computation is still finishing in the background, so this one is "
            f"waited for until that one ends, then for up to {_seconds(deadline_s)} more "
            "(at most one computation is abandoned at a time).")


#: The views: ``push(outcome)`` shows a run and returns nothing; ``fail(outcome)`` shows a
#: failure message while the last good result stays on screen; ``busy(flag)`` toggles the
#: busy indicator.
PushFn = Callable[[Outcome], None]
FailFn = Callable[[Outcome], None]
BusyFn = Callable[[bool], None]


class Superseded(Exception):
    """Raised in a computation whose job a newer setting replaced before its preview:
    its result would be dropped, so the rest of it (the metrics) is not computed."""


class _Computation:
    """One job's design + simulation on its own thread."""

    def __init__(self, job: Job) -> None:
        self.job = job
        self.run: Run | None = None
        self.exc: BaseException | None = None
        self.done = False          # guarded by the worker's condition
        self.abandoned = False     # guarded by the worker's condition
        self.started = time.perf_counter()
        self.thread: threading.Thread | None = None
        self.preview_ms = 0.0      # the trajectory's hand-off to ``preview``
        self.previewed = False     # guarded by the worker's condition


class Worker:
    """A single daemon thread: coalesces submissions, computes, and pushes the newest."""

    def __init__(self, push: PushFn, fail: FailFn, busy: BusyFn | None = None,
                 compute: Callable[[Scenario], Run] | None = None, *,
                 deadline_s: float | None = DEFAULT_DEADLINE_S,
                 preview: PushFn | None = None) -> None:
        """``preview(outcome)``: the newest job's trajectory before its metrics (see
        :func:`pipeline.run`'s ``on_trajectory``), called on the computation's thread
        while the job is still the newest; ``push`` follows with the whole run. Only with
        the default ``compute``."""
        self._push = push
        self._fail = fail
        self._busy = busy or (lambda _flag: None)
        self._preview = preview if compute is None else None
        # pipeline.run is looked up at call time, so tests can monkeypatch pipeline.design.
        self._compute = compute or (lambda s: pipeline.run(s))
        #: Seconds to wait for one computation (read when each job starts); None: no limit.
        self.deadline_s = deadline_s
        #: The outcome the views show (set by the owner for the opening result); pushed
        #: again when a later push fails part-way.
        self.last_good: Outcome | None = None
        self._cond = threading.Condition()
        self._pending: Job | None = None
        self._running: Job | None = None
        self._straggler: _Computation | None = None   # the abandoned one, still running
        self._generation = 0
        self._shown_generation = 0
        self._stopping = False
        self.jobs_done = 0
        self.jobs_dropped = 0
        self.jobs_abandoned = 0
        self.late_results_discarded = 0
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

    @property
    def abandoned_running(self) -> bool:
        """True while an abandoned computation is still finishing in the background."""
        with self._cond:
            return self._straggler is not None and not self._straggler.done

    def is_alive(self) -> bool:
        return self._thread.is_alive()

    def is_idle(self) -> bool:
        with self._cond:
            return self._pending is None and self._running is None

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until nothing is pending or running; False if ``timeout`` s passed first.

        An abandoned computation still finishing in the background does not count: its
        job is over (it failed with the deadline message).
        """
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

    def _compute_main(self, comp: _Computation) -> None:
        """Body of a computation thread: never raises, always marks ``comp`` done."""
        try:
            if self._preview is None:
                comp.run = self._compute(comp.job.scenario)
            else:
                comp.run = pipeline.run(comp.job.scenario,
                                        on_trajectory=lambda r: self._preview_of(comp, r))
        except BaseException as exc:  # handed to the worker (or logged, if abandoned)
            comp.exc = exc
        finally:
            with self._cond:
                comp.done = True
                late = comp.abandoned
                if late:
                    self.late_results_discarded += 1
                self._cond.notify_all()
            if late:
                log.warning("dashboard worker: the abandoned computation of generation %d "
                            "ended after %.1f s (%s); its result is discarded",
                            comp.job.generation, time.perf_counter() - comp.started,
                            "failed" if comp.exc is not None else "finished")

    def _preview_of(self, comp: _Computation, run: Run) -> None:
        """Hand ``run``'s trajectory to the preview, if its job is still the newest; a
        superseded job stops here (:class:`Superseded`): its metrics would be wasted."""
        with self._cond:
            if comp.abandoned or self._stopping:
                return
            if comp.job.generation < self._generation:
                raise Superseded(comp.job.generation)
            comp.previewed = True
        assert self._preview is not None
        t0 = time.perf_counter()
        try:
            self._preview(Outcome(comp.job, run=run))
        except Exception:  # the whole push follows and shows (or reports) the run
            log.exception("dashboard worker: the trajectory's preview failed")
        comp.preview_ms = 1e3 * (time.perf_counter() - t0)

    def _process(self, job: Job) -> None:
        t0 = time.perf_counter()
        outcome = Outcome(job)
        comp = _Computation(job)
        comp.thread = threading.Thread(target=self._compute_main, args=(comp,),
                                       name=f"dashboard-compute-{job.generation}",
                                       daemon=True)
        comp.thread.start()
        if not self._wait_for(comp, outcome):
            return
        if isinstance(comp.exc, Superseded):   # a newer setting is next
            with self._cond:
                self.jobs_dropped += 1
            return
        if comp.exc is not None:
            exc = comp.exc
            if isinstance(exc, DesignError):
                outcome.error, outcome.error_kind = str(exc), "design"
            else:
                log.error("dashboard worker: design/run failed for generation %d",
                          job.generation, exc_info=exc)
                outcome.error = f"the computation failed with {type(exc).__name__}: {exc}"
                outcome.error_kind = "exception"
        else:
            assert comp.run is not None
            outcome.run = comp.run
            outcome.timings = run_timings(comp.run)
            if comp.preview_ms:
                outcome.timings["preview_ms"] = comp.preview_ms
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
            outcome.error = (f"showing the result failed with {type(exc).__name__}: {exc}"
                             + self._restore())
            outcome.error_kind = "exception"
            outcome.run = None
            self._deliver(self._fail, outcome)
            return
        self.last_good = outcome
        self.last_latency = time.perf_counter() - job.submitted
        with self._cond:
            self._shown_generation = max(self._shown_generation, job.generation)

    def _wait_for(self, comp: _Computation, outcome: Outcome) -> bool:
        """Wait for ``comp`` under the deadline rules; False when the job is over.

        Past the deadline ``comp`` is abandoned, unless another abandoned computation
        is still running: then the worker says so and waits until either ends. If the
        other one ends first, ``comp`` is abandoned at once when a newer setting is
        waiting (its result would be dropped anyway), else it gets ``deadline_s`` more.
        """
        job = comp.job
        limit = self.deadline_s
        end = None if limit is None else time.monotonic() + float(limit)
        told = False
        with self._cond:
            while True:
                while not comp.done and not self._stopping:
                    now = time.monotonic()
                    if end is not None and now >= end:
                        break
                    self._cond.wait(None if end is None else end - now)
                if comp.done:
                    return True
                if self._stopping:
                    return False
                assert limit is not None
                straggler = self._straggler
                if straggler is None or straggler.done:
                    break  # past the deadline, and nothing else abandoned: abandon
                if not told:
                    told = True
                    self._cond.release()
                    try:
                        log.warning("dashboard worker: generation %d passed the deadline "
                                    "while an abandoned computation still runs; waiting",
                                    job.generation)
                        self._deliver(self._fail, Outcome(
                            job, error=still_waiting_message(float(limit)),
                            error_kind="timeout"))
                    finally:
                        self._cond.acquire()
                while not comp.done and not straggler.done and not self._stopping:
                    self._cond.wait()
                if not comp.done and job.generation >= self._generation:
                    end = time.monotonic() + float(limit)  # the newest: a fresh deadline
            comp.abandoned = True
            self._straggler = comp
            self.jobs_abandoned += 1
            stale = job.generation < self._generation
            if stale:
                self.jobs_dropped += 1
            previewed = comp.previewed
        log.warning("dashboard worker: generation %d took longer than %s; abandoned",
                    job.generation, _seconds(limit))
        if previewed:   # its charts went out before the metrics: put the last good back
            self._restore()
        if not stale:  # a newer setting is next anyway; its outcome will be shown
            outcome.error, outcome.error_kind = timeout_message(float(limit)), "timeout"
            outcome.timings["compute_ms"] = 1e3 * (time.perf_counter() - comp.started)
            self._deliver(self._fail, outcome)
        return False

    def _restore(self) -> str:
        """Push the last good result again after a failed push; '' or a note to append."""
        good = self.last_good
        if good is None or good.run is None:
            return ""
        try:
            self._push(good)
        except Exception as exc:
            log.exception("dashboard worker: putting the last good result back failed")
            return (f"; putting the last good result back failed too ({type(exc).__name__}:"
                    f" {exc}), so some views may show parts of the new one")
        return ""

    def _deliver(self, fn: FailFn, outcome: Outcome) -> None:
        try:
            fn(outcome)
        except Exception:
            log.exception("dashboard worker: showing a failure message failed")
        with self._cond:
            self._shown_generation = max(self._shown_generation, outcome.job.generation)
