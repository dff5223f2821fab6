"""The Touchdown panel's account of the phase-locked landing (issue 18), headless: when the
lock was reached, whether the plan waited at its hold altitude, how long the landing took."""

from __future__ import annotations

import dataclasses

import pytest

import orbitland_viz as ov
from orbitland_viz.dashboard.touchdown import strategy_text, touchdown_text


def _late(case1, duration: float) -> ov.Scenario:
    """Half a period out of phase, the hold 1 m above the plate (1.75 m, reached at 13 s):
    the lock comes at ~28 s, after the plan has reached the hold."""
    s = case1.replace(control=ov.Control(landing="phase-locked", lock_hold_height=1.0),
                      initial_state=dataclasses.replace(case1.initial_state, x=-0.35,
                                                        xdot=-0.44))
    return s.with_values("task.duration", duration)


def test_late_lock_says_when_it_locked_how_long_it_waited_and_how_long_it_took(case1,
                                                                               design1):
    run = ov.run(_late(case1, 90.0), design_result=design1)
    td = run.metrics.touchdown
    assert run.lock_time is not None and td is not None and td.landed
    text = touchdown_text(run)
    assert f"locked at t = {run.lock_time:.2f} s" in text
    # the plan reached 1.75 m at 5 + 0.25 / (1.25 / 40) = 13 s and waited until the lock
    assert ("waited at the hold altitude (1.00 m above the plate) from t = 13.00 s to "
            f"{run.lock_time:.2f} s") in text
    assert f"The landing took {td.time:.2f} s" in text
    assert f"{td.time - run.lock_time:.2f} s after the lock" in text
    assert td.time == pytest.approx(run.lock_time + 0.99 / (1.25 / 40), abs=0.5)


def test_never_locked_says_it_waited_and_did_not_touch_down(case1, design1):
    run = ov.run(_late(case1, 20.0), design_result=design1)    # too short to lock
    assert run.lock_time is None and run.metrics.touchdown is None
    text = strategy_text(run)
    assert "never locked within the run" in text
    assert "waited at the hold altitude, 1.00 m above the plate, and did not touch down" in text


def test_paper_strategy_text_is_unchanged(case1, design1):
    run = ov.run(case1, design_result=design1)
    assert strategy_text(run) == ("**Strategy: paper**: the descent follows the time plan, "
                                  "from t = 5 s to 45 s.")


# --- the numbers the panel shows, against the run's metrics (issue 33) ---------------------

def _row(name: str, value: str) -> str:
    return f"| {name} | {value} |"


def test_the_landing_table_is_the_runs_touchdown_in_the_units_shown(run1):
    """Each row of the table, written here from run.metrics.touchdown in cm, m/s and
    degrees; the convergence, the ramp's altitude error and max |I| below it."""
    td, m = run1.metrics.touchdown, run1.metrics
    text = touchdown_text(run1)
    assert text.startswith(f"### {m.verdict}\n")
    vx, vy, vz = td.rel_velocity
    for name, value in (("time", f"{td.time:.2f} s"),
                        ("offset x (vehicle − plate)", f"{100 * td.offset_x:+.1f} cm"),
                        ("offset y", f"{100 * td.offset_y:+.1f} cm"),
                        ("relative velocity (ẋ − λ̇*, ẏ, climb)",
                         f"({vx:+.3f}, {vy:+.3f}, {vz:+.3f}) m/s"),
                        ("relative speed", f"{td.rel_speed:.3f} m/s"),
                        ("phase error (vehicle − plate)", f"{td.phase_error_deg:+.1f}°"),
                        ("on the plate", "yes")):
        assert _row(name, value) in text, name
    assert (f"convergence to the orbit: {m.convergence_time:.2f} s · mean altitude error on "
            f"the ramp: {100 * m.ramp_altitude_error:+.2f} cm · max |I|: "
            f"{m.max_abs_I:.3g} m²/s²") in text
    assert "Status:" not in text and "Plate estimate" not in text
    assert abs(td.offset_x) > 1e-4       # the offsets are not zero: a wrong scale shows


def test_a_miss_says_by_how_much_and_an_estimate_is_compared_with_the_truth():
    """A drifting plate flown without estimation misses it (by ~67 cm); the same with
    estimation reports the estimate's errors at touchdown and their RMS over the run."""
    import math

    drift = ov.Platform(period_rate=0.01, amplitude_rate=0.004)
    blind = ov.run(ov.Scenario(platform=drift))
    td = blind.metrics.touchdown
    assert not td.landed
    assert _row("on the plate", f"no, missed by {100 * td.missed_by:.1f} cm") in \
        touchdown_text(blind)
    est_run = ov.run(ov.Scenario(platform=drift, estimation=ov.Estimation(enabled=True)))
    est = est_run.metrics.estimation
    assert (f"**Plate estimate − truth** at touchdown: A "
            f"{100 * est.amplitude_at_touchdown:+.2f} cm, T "
            f"{1000 * est.period_at_touchdown:+.2f} ms, phase "
            f"{math.degrees(est.phase_at_touchdown):+.2f} °; RMS over the run: A "
            f"{100 * est.amplitude_rms:.2f} cm, T {1000 * est.period_rms:.1f} ms, phase "
            f"{math.degrees(est.phase_rms):.2f}°") in touchdown_text(est_run)


def test_a_failed_run_is_flagged_and_a_run_without_touchdown_says_so(case1, design1):
    short = ov.run(case1.with_values("task.duration", 10.0), design_result=design1)
    text = touchdown_text(short)
    assert short.metrics.touchdown is None
    assert "No touchdown in this run: the vehicle never came within 1 cm of the landing " \
           "altitude." in text
    assert "convergence to the orbit:" in text and "| time |" not in text
    failed = ov.run(case1.with_values("initial_state.xdot", 3.0), design_result=design1)
    assert failed.status == "flipped"
    text = touchdown_text(failed)
    assert text.startswith(f"**Status: {failed.status}** — {failed.reason}\n\n")


def test_the_two_strategies_side_by_side_name_each_and_diff_every_metric(case1, design1,
                                                                        run1):
    from orbitland_viz.compare import markdown_table, metric_diff
    from orbitland_viz.dashboard.touchdown import comparison_text

    locked = ov.run(case1.with_values("control.landing", "phase-locked"),
                    design_result=design1)
    text = comparison_text(locked, run1)
    assert text.startswith("#### The two strategies, same setting\n*paper (its last run):* "
                           f"{run1.metrics.verdict}\n\n")
    assert text.endswith(markdown_table(metric_diff(run1, locked),
                                        labels=("paper (its last run)",
                                                "phase-locked (now)")))
    assert text in touchdown_text(locked, run1)
