"""The dashboard's background worker on its own: stub computations and views, no server.

Each computation here is a stub released by the test (an Event per setting), so the
order of events is fixed by the test, not by timing. The deadline tests block a stub for
good and use a short deadline: only "the deadline passed" is assumed, never a rate.
"""

from __future__ import annotations

import threading
from types import SimpleNamespace

import pytest

from orbitland_viz.dashboard import worker as worker_mod
from orbitland_viz.dashboard.worker import Worker
from orbitland_viz.pipeline import DesignError

WAIT = 10.0


class Views:
    """Records what the worker hands to the views."""

    def __init__(self) -> None:
        self.pushed: list[int] = []
        self.failed: list[tuple[int, str, str]] = []
        self.busy: list[bool] = []
        self.push_error: Exception | None = None

    def push(self, outcome) -> None:
        if self.push_error is not None:
            raise self.push_error
        self.pushed.append(outcome.job.generation)

    def fail(self, outcome) -> None:
        self.failed.append((outcome.job.generation, outcome.error_kind, outcome.error))


class Gated:
    """compute(scenario): waits for ``release(scenario)``; returns a stub run or raises."""

    def __init__(self) -> None:
        self.gates: dict[object, threading.Event] = {}
        self.entered: list[object] = []
        self.raises: dict[object, BaseException] = {}
        self._lock = threading.Lock()

    def gate(self, key) -> threading.Event:
        with self._lock:
            return self.gates.setdefault(key, threading.Event())

    def __call__(self, scenario):
        with self._lock:
            self.entered.append(scenario)
        self.gate(scenario).wait(WAIT)
        if scenario in self.raises:
            raise self.raises[scenario]
        return SimpleNamespace(scenario=scenario, timings={
            "design_s": 0.001, "design_cached": True, "simulate_s": 0.002,
            "metrics_s": 0.0005})


def _release_and_stop(w: Worker, compute: Gated) -> None:
    for g in list(compute.gates.values()):
        g.set()
    w.stop()


@pytest.fixture
def setup():
    views, compute = Views(), Gated()
    w = Worker(views.push, views.fail, views.busy.append, compute=compute, deadline_s=None)
    yield w, views, compute
    _release_and_stop(w, compute)


@pytest.fixture
def deadlined():
    """``make(deadline_s, **worker_kwargs) -> (worker, views, compute)``: workers with a
    deadline and no busy indicator, each released (every gate opened) and stopped after
    the test, whatever it asserted."""
    made: list[tuple[Worker, Gated]] = []

    def make(deadline_s, push=None, fail=None):
        views, compute = Views(), Gated()
        w = Worker(push or views.push, fail or views.fail, compute=compute,
                   deadline_s=deadline_s)
        made.append((w, compute))
        return w, views, compute
    yield make
    for w, compute in made:
        _release_and_stop(w, compute)


def _wait(cond) -> None:
    done = threading.Event()
    for _ in range(int(WAIT / 0.01)):
        if cond():
            return
        done.wait(0.01)
    raise AssertionError("timed out")


def test_a_result_is_pushed_with_its_timings(setup):
    w, views, compute = setup
    gen = w.submit("a")
    compute.gate("a").set()
    assert w.wait_idle(WAIT)
    assert views.pushed == [gen] and views.failed == []
    assert w.shown_generation == gen == w.generation
    assert w.last_good.run.scenario == "a"
    assert w.last_good.timings["design_ms"] == pytest.approx(1.0)
    assert w.last_good.timings["simulate_ms"] == pytest.approx(2.0)
    assert w.last_good.timings["design_cached"] is True
    assert w.last_good.timings["compute_ms"] >= 0.0
    assert w.jobs_done == 1 and w.jobs_dropped == 0
    assert views.busy == [True, False]
    assert w.last_latency is not None and w.last_latency >= 0


def test_a_stale_result_is_dropped_and_the_newest_pushed(setup):
    w, views, compute = setup
    w.submit("old")
    _wait(lambda: compute.entered == ["old"])
    assert not w.is_idle()
    new = w.submit("new")
    compute.gate("old").set()                  # finishes out of date
    compute.gate("new").set()
    assert w.wait_idle(WAIT)
    assert views.pushed == [new]
    assert w.jobs_dropped == 1 and w.jobs_done == 2
    assert w.shown_generation == new


def test_a_burst_is_coalesced_into_the_last_setting(setup):
    w, views, compute = setup
    w.submit("first")
    _wait(lambda: compute.entered == ["first"])
    for k in range(10):
        w.submit(f"s{k}")                      # each replaces the pending one
    compute.gate("first").set()
    compute.gate("s9").set()
    assert w.wait_idle(WAIT)
    assert compute.entered == ["first", "s9"]
    assert views.pushed == [w.generation] and w.generation == 11


def test_design_errors_and_exceptions_are_failures_not_crashes(setup):
    w, views, compute = setup
    compute.raises["bad"] = DesignError("no stabilizing solution", "gains")
    compute.raises["boom"] = ZeroDivisionError("division by zero")
    for key in ("bad", "boom", "good"):
        compute.gate(key).set()
        w.submit(key)
        assert w.wait_idle(WAIT)
    assert [(kind, msg) for _, kind, msg in views.failed] == [
        ("design", "gains: no stabilizing solution"),
        ("exception", "the computation failed with ZeroDivisionError: division by zero")]
    assert views.pushed == [3] and w.is_alive()
    assert w.shown_generation == 3


def test_a_failed_push_puts_the_last_good_result_back(setup):
    w, views, compute = setup
    compute.gate("good").set()
    compute.gate("next").set()
    w.submit("good")
    assert w.wait_idle(WAIT)
    views.push_error = RuntimeError("a view broke")
    pushed_again = []
    real_push = views.push

    def push_then_heal(outcome):
        if outcome.job.generation == 1:        # the restore of the last good result
            views.push_error = None
            pushed_again.append(1)
        return real_push(outcome)

    w._push = push_then_heal
    failed_outcomes = []
    w._fail = lambda outcome: failed_outcomes.append(outcome) or views.fail(outcome)
    w.submit("next")
    assert w.wait_idle(WAIT)
    assert pushed_again == [1] and views.pushed == [1, 1]
    assert failed_outcomes[0].run is None          # the failure carries no run
    (gen, kind, msg), = views.failed
    assert gen == 2 and kind == "exception"
    assert msg == "showing the result failed with RuntimeError: a view broke"
    assert w.last_good.job.generation == 1


def test_a_failed_restore_says_so(setup):
    w, views, compute = setup
    compute.gate("good").set()
    compute.gate("next").set()
    w.submit("good")
    assert w.wait_idle(WAIT)
    views.push_error = RuntimeError("broken for good")
    w.submit("next")
    assert w.wait_idle(WAIT)
    (_, _, msg), = views.failed
    assert msg.startswith("showing the result failed with RuntimeError: broken for good; "
                          "putting the last good result back failed too (RuntimeError: "
                          "broken for good)")


def test_a_broken_failure_view_or_busy_indicator_does_not_stop_the_worker():
    compute = Gated()
    compute.raises["bad"] = ValueError("x")
    pushed = []

    def bad_fail(_outcome):
        raise RuntimeError("the message view broke")

    def bad_busy(_flag):
        raise RuntimeError("the busy indicator broke")

    w = Worker(lambda o: pushed.append(o.job.generation), bad_fail, bad_busy,
               compute=compute, deadline_s=None)
    try:
        for key in ("bad", "good"):
            compute.gate(key).set()
            w.submit(key)
            assert w.wait_idle(WAIT)
        assert pushed == [2] and w.is_alive()
        assert w.shown_generation == 2
    finally:
        w.stop()


def test_past_the_deadline_a_computation_is_abandoned_and_its_late_result_discarded(deadlined):
    w, views, compute = deadlined(0.2)
    w.submit("slow")
    assert w.wait_idle(WAIT)               # abandoned: the job is over
    (gen, kind, msg), = views.failed
    assert (gen, kind) == (1, "timeout")
    assert msg == worker_mod.timeout_message(0.2)
    assert w.jobs_abandoned == 1 and w.abandoned_running
    compute.gate("slow").set()             # it finishes in the background ...
    _wait(lambda: not w.abandoned_running)
    assert w.late_results_discarded == 1
    assert views.pushed == []              # ... and is never shown
    compute.gate("fast").set()
    w.submit("fast")
    assert w.wait_idle(WAIT)
    assert views.pushed == [2]


def test_at_most_one_computation_is_abandoned_at_a_time(deadlined):
    """While an abandoned one still runs, the next one past the deadline is waited for
    (with a message), not abandoned too."""
    w, views, compute = deadlined(0.2)
    w.submit("stuck")
    assert w.wait_idle(WAIT)
    w.submit("second")
    _wait(lambda: len(views.failed) == 2)
    assert views.failed[1][1] == "timeout"
    assert views.failed[1][2] == worker_mod.still_waiting_message(0.2)
    assert w.jobs_abandoned == 1           # not abandoned: waited for
    compute.gate("second").set()
    assert w.wait_idle(WAIT)
    assert views.pushed == [2]


def test_wait_idle_times_out_while_a_job_runs_and_stop_ends_the_thread(setup):
    w, _, compute = setup
    w.submit("held")
    _wait(lambda: compute.entered == ["held"])
    assert w.wait_idle(0.05) is False
    compute.gate("held").set()
    assert w.wait_idle(WAIT) is True
    w.stop()
    assert not w.is_alive()


def test_messages_name_the_deadline():
    assert worker_mod.timeout_message(5.0).startswith(
        "the computation took longer than 5 s and was abandoned")
    assert "longer than 2.5 s" in worker_mod.still_waiting_message(2.5)
    assert "up to 2.5 s more" in worker_mod.still_waiting_message(2.5)


def test_run_timings_are_in_ms_and_missing_stages_count_as_zero():
    run = SimpleNamespace(timings={"design_s": 0.25, "design_cached": True,
                                   "simulate_s": 0.5, "metrics_s": 0.125})
    assert worker_mod.run_timings(run) == {"design_ms": 250.0, "design_cached": True,
                                           "simulate_ms": 500.0, "metrics_ms": 125.0}
    assert worker_mod.run_timings(SimpleNamespace(timings={})) == {
        "design_ms": 0.0, "design_cached": False, "simulate_ms": 0.0, "metrics_ms": 0.0}


def test_the_default_computation_is_the_pipeline_run(monkeypatch):
    """Without ``compute`` the worker runs pipeline.run, looked up when each job starts."""
    from orbitland_viz import pipeline

    seen = []
    monkeypatch.setattr(pipeline, "run", lambda s: seen.append(s) or SimpleNamespace(
        scenario=s, timings={}))
    views = Views()
    w = Worker(views.push, views.fail)            # no busy indicator either
    try:
        assert w.deadline_s == worker_mod.DEFAULT_DEADLINE_S
        w.submit("paper")
        assert w.wait_idle(WAIT)
        assert seen == ["paper"] and views.pushed == [1]
    finally:
        w.stop()


def test_the_worker_thread_never_holds_the_interpreter_open():
    w = Worker(lambda o: None, lambda o: None, compute=lambda s: None)
    try:
        assert w._thread.daemon and w._thread.name == "dashboard-worker"
        assert w.is_idle() and w.generation == 0 and w.shown_generation == 0
        assert (w.jobs_done, w.jobs_dropped, w.jobs_abandoned) == (0, 0, 0)
        assert w.last_good is None and w.last_latency is None
    finally:
        w.stop()
    assert not w.is_alive()


def test_a_failed_first_push_has_nothing_to_put_back(setup):
    """No last good result yet: the failure message has no note about putting it back."""
    w, views, compute = setup
    views.push_error = RuntimeError("first push broke")
    compute.gate("a").set()
    w.submit("a")
    assert w.wait_idle(WAIT)
    assert views.failed == [(1, "exception",
                             "showing the result failed with RuntimeError: first push broke")]
    assert w.last_good is None


def test_is_idle_only_with_nothing_pending_or_running(setup):
    w, _, compute = setup
    assert w.is_idle()
    w.submit("held")
    _wait(lambda: compute.entered == ["held"])
    assert not w.is_idle()                        # running
    w.submit("next")
    assert not w.is_idle()                        # running and pending
    compute.gate("held").set()
    compute.gate("next").set()
    assert w.wait_idle(WAIT) and w.is_idle()


def test_timings_and_latency_are_durations_of_this_job(setup):
    """compute_ms and last_latency lie between 0 and the time the test took around them."""
    import time

    w, _, compute = setup
    t0 = time.perf_counter()
    w.submit("a")
    _wait(lambda: compute.entered == ["a"])
    compute.gate("a").set()
    assert w.wait_idle(WAIT)
    elapsed = time.perf_counter() - t0
    assert 0.0 <= w.last_good.timings["compute_ms"] <= 1e3 * elapsed
    assert 0.0 <= w.last_latency <= elapsed


def test_every_dropped_job_is_counted(setup):
    w, views, compute = setup
    for key in ("one", "two"):
        w.submit(key)
        _wait(lambda key=key: compute.entered[-1:] == [key])
        w.submit(f"after-{key}")               # makes the running one out of date
        compute.gate(key).set()
        _wait(lambda key=key: compute.entered[-1:] == [f"after-{key}"])
        compute.gate(f"after-{key}").set()
        assert w.wait_idle(WAIT)
    assert w.jobs_dropped == 2 and w.jobs_done == 4
    assert views.pushed == [2, 4]


def test_computation_threads_are_daemons_and_named_by_generation(setup):
    w, _, compute = setup
    w.submit("held")
    _wait(lambda: compute.entered == ["held"])
    (thread,) = [t for t in threading.enumerate() if t.name == "dashboard-compute-1"]
    assert thread.daemon
    compute.gate("held").set()
    assert w.wait_idle(WAIT)


def test_each_abandoned_computation_is_counted_and_each_late_result_discarded(deadlined):
    w, views, compute = deadlined(0.2)
    for key in ("slow1", "slow2"):
        w.submit(key)
        assert w.wait_idle(WAIT)           # abandoned
        compute.gate(key).set()
        _wait(lambda: not w.abandoned_running)
    assert w.jobs_abandoned == 2 and w.late_results_discarded == 2
    assert [kind for _, kind, _ in views.failed] == ["timeout", "timeout"]
    assert views.pushed == []


def test_a_normal_job_is_neither_abandoned_nor_late_nor_dropped(setup):
    w, _, compute = setup
    compute.gate("a").set()
    w.submit("a")
    assert w.wait_idle(WAIT)
    assert (w.jobs_abandoned, w.late_results_discarded, w.jobs_dropped) == (0, 0, 0)


def test_a_computation_within_its_deadline_is_shown(deadlined):
    """deadline_s = 5: a stub released at once is pushed, never abandoned."""
    w, views, compute = deadlined(5.0)
    compute.gate("quick").set()
    w.submit("quick")
    assert w.wait_idle(WAIT)
    assert views.pushed == [1] and views.failed == [] and w.jobs_abandoned == 0


def _stuck_then_second(deadlined, deadline):
    """An abandoned 'stuck' straggler, and 'second' past its deadline waiting for it."""
    w, views, compute = deadlined(deadline)
    w.submit("stuck")
    assert w.wait_idle(WAIT)                   # abandoned
    w.submit("second")
    _wait(lambda: len(views.failed) == 2)      # "still waiting" for the straggler
    assert views.failed[1] == (2, "timeout", worker_mod.still_waiting_message(deadline))
    return w, views, compute


def test_when_the_straggler_ends_the_newest_job_gets_a_fresh_deadline_then_is_abandoned(deadlined):
    w, views, compute = _stuck_then_second(deadlined, 0.2)
    compute.gate("stuck").set()            # the straggler ends; 'second' never does
    assert w.wait_idle(WAIT)               # abandoned after its fresh deadline
    assert views.failed[2] == (2, "timeout", worker_mod.timeout_message(0.2))
    assert len(views.failed) == 3 and w.jobs_abandoned == 2
    assert views.pushed == [] and w.jobs_dropped == 0


def test_when_the_straggler_ends_the_newest_job_may_still_finish_and_is_shown(deadlined):
    w, views, compute = _stuck_then_second(deadlined, 0.5)
    compute.gate("stuck").set()
    _wait(lambda: not w.abandoned_running)  # the straggler has ended ...
    compute.gate("second").set()            # ... and 'second' ends in its new deadline
    assert w.wait_idle(WAIT)
    assert views.pushed == [2] and w.jobs_abandoned == 1 and len(views.failed) == 2


def test_with_a_newer_setting_waiting_the_job_is_dropped_when_the_straggler_ends(deadlined):
    """No fresh deadline for a job already out of date: abandoned and counted as dropped
    (after one ordinary drop), with no timeout message; the newer setting is shown."""
    w, views, compute = deadlined(0.2)
    w.submit("old")
    _wait(lambda: compute.entered == ["old"])
    w.submit("stuck")                      # 'old' is out of date: dropped
    compute.gate("old").set()
    assert w.wait_idle(WAIT)               # 'stuck' abandoned
    assert w.jobs_dropped == 1
    w.submit("second")
    _wait(lambda: len(views.failed) == 2)
    w.submit("third")                      # pending while 'second' waits
    compute.gate("third").set()
    compute.gate("stuck").set()
    assert w.wait_idle(WAIT)
    assert views.pushed == [4]
    assert [(g, kind) for g, kind, _ in views.failed] == [(2, "timeout"), (3, "timeout")]
    assert w.jobs_dropped == 2 and w.jobs_abandoned == 2


def test_stopping_while_a_computation_runs_shows_nothing_and_logs_no_error(setup, caplog):
    w, views, compute = setup
    w.submit("held")
    _wait(lambda: compute.entered == ["held"])
    with caplog.at_level("ERROR", logger=worker_mod.__name__):
        w.stop()
        assert not w.is_alive() and w.is_idle()     # nothing left pending either
    # (earlier tests' abandoned computations may still log their late warnings here)
    assert [r for r in caplog.records if r.levelname == "ERROR"] == []
    assert views.pushed == [] and views.failed == []


def test_compute_ms_is_the_jobs_perf_counter_span_in_ms(monkeypatch, setup):
    """With a clock that ticks 2 s per reading, the worker thread reads it at the start of
    the job, when the computation starts and at its end: compute_ms = 4 s in ms exactly."""
    import itertools
    import time

    w, _, compute = setup
    ticks = itertools.count(100.0, 2.0)
    monkeypatch.setattr(worker_mod, "time", SimpleNamespace(
        perf_counter=lambda: next(ticks), monotonic=time.monotonic))
    compute.gate("a").set()
    w.submit("a")
    assert w.wait_idle(WAIT)
    assert w.last_good.timings["compute_ms"] == 4000.0


def test_an_abandoned_jobs_compute_ms_is_its_computations_span(monkeypatch, caplog,
                                                             deadlined):
    """The same clock (2 s per reading): the computation starts, then the worker gives up
    on it: compute_ms = 2 s in ms; and nothing of the abandoned job goes on (no error)."""
    import itertools
    import time

    ticks = itertools.count(100.0, 2.0)
    monkeypatch.setattr(worker_mod, "time", SimpleNamespace(
        perf_counter=lambda: next(ticks), monotonic=time.monotonic))
    seen = []
    w, _, _ = deadlined(0.2, push=lambda o: None, fail=seen.append)
    with caplog.at_level("ERROR", logger=worker_mod.__name__):
        w.submit("slow")
        assert w.wait_idle(WAIT)
    (outcome,) = seen
    assert outcome.error_kind == "timeout" and outcome.timings["compute_ms"] == 2000.0
    assert [r for r in caplog.records if r.levelname == "ERROR"] == []


# --- the trajectory's preview (the default computation, pipeline.run's on_trajectory) ----

class PreviewRun:
    """Stands in for pipeline.run(scenario, on_trajectory=...): waits for ``before(s)``,
    hands the trajectory to ``on_trajectory``, then waits for ``after(s)`` (the metrics)
    and returns the run. ``finished`` lists the scenarios whose metrics were computed."""

    def __init__(self) -> None:
        self.entered: list[object] = []
        self.finished: list[object] = []
        self._gates: dict[object, threading.Event] = {}
        self._lock = threading.Lock()

    def gate(self, key) -> threading.Event:
        with self._lock:
            return self._gates.setdefault(key, threading.Event())

    def before(self, s) -> threading.Event:
        return self.gate((s, "trajectory"))

    def after(self, s) -> threading.Event:
        return self.gate((s, "metrics"))

    def release(self, s) -> None:
        self.before(s).set()
        self.after(s).set()

    def __call__(self, s, on_trajectory=None):
        with self._lock:
            self.entered.append(s)
        run = SimpleNamespace(scenario=s, timings={})
        self.before(s).wait(WAIT)
        on_trajectory(run)
        self.after(s).wait(WAIT)
        with self._lock:
            self.finished.append(s)
        return run

    def release_all(self) -> None:
        with self._lock:
            gates = list(self._gates.values())
        for g in gates:
            g.set()


@pytest.fixture
def previewing(monkeypatch):
    """``make(deadline_s=None, preview=...) -> (worker, events, fake_run)``: a worker with
    the default computation (pipeline.run, here ``fake_run``) and a preview; ``events``
    lists ("preview" | "push" | "fail", generation, run's scenario or error kind) in order."""
    from orbitland_viz import pipeline

    fake = PreviewRun()
    monkeypatch.setattr(pipeline, "run", fake)
    made: list[Worker] = []

    def make(deadline_s=None, preview=None):
        events: list[tuple] = []

        def default_preview(o):
            events.append(("preview", o.job.generation, o.run.scenario))

        w = Worker(lambda o: events.append(("push", o.job.generation, o.run.scenario)),
                   lambda o: events.append(("fail", o.job.generation, o.error_kind)),
                   deadline_s=deadline_s, preview=preview or default_preview)
        made.append(w)
        return w, events, fake
    yield make
    fake.release_all()
    for w in made:
        w.stop()


def test_the_preview_gets_the_trajectory_before_the_push_and_its_time_is_reported(
        previewing, monkeypatch):
    """The same run object goes to the preview, then to the push; with a clock that
    ticks 2 s per reading, the preview's hand-off (two readings) takes 2000 ms exactly."""
    import itertools
    import time

    w, events, fake = previewing()
    ticks = itertools.count(100.0, 2.0)
    monkeypatch.setattr(worker_mod, "time", SimpleNamespace(
        perf_counter=lambda: next(ticks), monotonic=time.monotonic))
    fake.release("a")
    gen = w.submit("a")
    assert w.wait_idle(WAIT)
    assert events == [("preview", gen, "a"), ("push", gen, "a")]
    assert w.last_good.timings["preview_ms"] == 2000.0
    assert w.jobs_dropped == 0 and w.jobs_abandoned == 0


def test_without_a_preview_there_is_no_preview_time(setup):
    """A worker with its own ``compute`` ignores ``preview``; its timings have none."""
    _, views, compute = setup
    seen = []
    w2 = Worker(views.push, views.fail, compute=compute, deadline_s=None,
                preview=seen.append)
    try:
        compute.gate("a").set()
        w2.submit("a")
        assert w2.wait_idle(WAIT)
        assert seen == [] and views.pushed == [1]
        assert "preview_ms" not in w2.last_good.timings
    finally:
        w2.stop()


def test_a_job_superseded_before_its_preview_stops_there(previewing, caplog):
    """A newer setting arrives while 'a' simulates: at its trajectory 'a' stops (no
    preview, no metrics, no message, no error logged), is counted as dropped, and the
    newer one is previewed and shown."""
    w, events, fake = previewing()
    w.submit("a")
    _wait(lambda: fake.entered == ["a"])
    w.submit("b")
    fake.release("b")
    with caplog.at_level("ERROR", logger=worker_mod.__name__):
        fake.release("a")
        assert w.wait_idle(WAIT)
    assert events == [("preview", 2, "b"), ("push", 2, "b")]
    assert fake.finished == ["b"]
    assert w.jobs_dropped == 1 and w.jobs_abandoned == 0
    assert [r for r in caplog.records if r.levelname == "ERROR"] == []


def test_a_failing_preview_is_logged_and_the_run_still_shown(previewing, caplog):
    def broken(_outcome):
        raise RuntimeError("preview broke")

    w, events, fake = previewing(preview=broken)
    fake.release("a")
    with caplog.at_level("ERROR", logger=worker_mod.__name__):
        w.submit("a")
        assert w.wait_idle(WAIT)
    assert events == [("push", 1, "a")]
    assert [r.exc_info[1].args for r in caplog.records if r.exc_info] == [("preview broke",)]


def test_an_abandoned_job_is_not_previewed_later(previewing):
    """Past its deadline 'a' is abandoned (a timeout message); its trajectory, arriving
    later, is not previewed and nothing is put back (nothing of it went out)."""
    w, events, fake = previewing(deadline_s=0.2)
    w.last_good = worker_mod.Outcome(worker_mod.Job(0, "good", 0.0),
                                     run=SimpleNamespace(scenario="good", timings={}))
    w.submit("a")
    assert w.wait_idle(WAIT)
    assert events == [("fail", 1, "timeout")]
    fake.release("a")
    _wait(lambda: fake.finished == ["a"])
    assert events == [("fail", 1, "timeout")]
    assert w.late_results_discarded == 1


def test_a_job_abandoned_after_its_preview_puts_the_last_good_result_back(previewing,
                                                                         monkeypatch):
    """'a' is previewed, then its metrics pass the deadline: the last good result (the
    owner's opening one) is pushed again over the preview, then the timeout shown. The
    worker's clock jumps past the deadline only once the preview is out, so the order
    does not depend on how fast the threads run."""
    import time

    previewed, deadline_set = threading.Event(), threading.Event()

    def monotonic():
        if threading.current_thread().name == "dashboard-worker":
            deadline_set.set()           # its first reading: the job's deadline
        return time.monotonic() + (1e3 if previewed.is_set() else 0.0)

    monkeypatch.setattr(worker_mod, "time", SimpleNamespace(
        perf_counter=time.perf_counter, monotonic=monotonic))
    w, events, fake = previewing(deadline_s=WAIT / 2)

    def preview(o):
        events.append(("preview", o.job.generation, o.run.scenario))
        previewed.set()
        with w._cond:                    # wake the worker to read its clock again
            w._cond.notify_all()

    w._preview = preview
    w.last_good = worker_mod.Outcome(worker_mod.Job(0, "good", 0.0),
                                     run=SimpleNamespace(scenario="good", timings={}))
    w.submit("a")
    _wait(deadline_set.is_set)
    fake.before("a").set()               # the trajectory is handed on; the metrics hang
    _wait(lambda: len(events) == 3)      # (wait_idle reads the jumping clock too)
    assert w.wait_idle(WAIT)
    assert events == [("preview", 1, "a"), ("push", 0, "good"), ("fail", 1, "timeout")]


def test_a_stopping_worker_previews_nothing(previewing):
    w, events, fake = previewing()
    w.submit("a")
    _wait(lambda: fake.entered == ["a"])
    w.stop()
    fake.release("a")
    _wait(lambda: fake.finished == ["a"])
    assert events == []


def test_the_stage_clock_adds_up_repeated_stages_in_ms(monkeypatch):
    """A clock that ticks 1 s per reading: each stage spans one tick; 'draw' twice adds up
    to 2000 ms; ``record`` adds them to the timings as "push:<stage>", keeping the rest."""
    import itertools
    import time

    ticks = itertools.count(100.0, 1.0)
    monkeypatch.setattr(worker_mod, "time", SimpleNamespace(
        perf_counter=lambda: next(ticks), monotonic=time.monotonic))
    clock = worker_mod.StageClock()
    assert clock.ms == {}
    for name in ("draw", "charts", "draw"):
        with clock(name):
            pass
    timings = {"compute_ms": 5.0}
    clock.record(timings)
    assert timings == {"compute_ms": 5.0, "push:draw": 2000.0, "push:charts": 1000.0}
