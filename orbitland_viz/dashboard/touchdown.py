"""The touchdown panel: verdict and numbers of the landing, from :mod:`metrics`.

It also says how the landing strategy went (for phase-locked: when the phase locked, whether
the plan waited at its hold altitude, how long the landing took) and,
right after the strategy is switched in Options, puts the two strategies side by side:
the dashboard keeps the last run of each strategy and hands the other one in when it
differs from the current run in nothing but the strategy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..compare import markdown_table, metric_diff
from ..landing import hold_altitude
from ..pipeline import Run

#: Orbital stabilization fixes the orbit, not the phase along it (ERRATA 12).
PHASE_HINT = (
    "The controller makes the vehicle lock onto the platform's orbit (λ*, λ̇*), not onto "
    "the plate's phase at the same instant (ERRATA 12). With the time schedule the phase "
    "error shrinks near the platform's; with the phase schedule it stays. The offset is "
    "measured against where the plate actually is at touchdown."
)


def strategy_text(run: Run) -> str:
    """The strategy, and for phase-locked when the lock was reached and how long the
    landing took."""
    c = run.scenario.control
    task = run.scenario.task
    if c.landing == "paper":
        return (f"**Strategy: paper**: the descent follows the time plan, from "
                f"t = {task.ramp_start:g} s to {task.ramp_end:g} s.")
    hold = hold_altitude(run.scenario)
    above = abs(hold - task.landing_altitude)
    if run.lock_time is None:
        return ("**Strategy: phase-locked**: the phase never locked within the run "
                f"(tolerance {c.lock_tolerance_deg:g}° for {c.lock_dwell:g} s), so the "
                f"vehicle waited at the hold altitude, {above:.2f} m above the plate, and "
                "did not touch down.")
    text = (f"**Strategy: phase-locked**: the descent started on the plan's ramp at "
            f"t = {task.ramp_start:g} s while the phase locked; **locked at "
            f"t = {run.lock_time:.2f} s**")
    waited = _hold_interval(run, hold)
    if waited is not None:
        text += (f"; it waited at the hold altitude ({above:.2f} m above the plate) from "
                 f"t = {waited[0]:.2f} s to {waited[1]:.2f} s")
    else:
        text += " (before the ramp reached the hold altitude: the paper's plan)"
    lost = int(np.sum(np.diff(run.locked.astype(np.int8)) < 0)) if run.locked is not None else 0
    if lost:
        text += f"; the lock was lost {lost}× and the plan climbed back to the hold altitude"
    td = run.metrics.touchdown
    if td is None:
        return text + ". No touchdown within the run."
    return (text + f". **The landing took {td.time:.2f} s** (touchdown "
            f"{td.time - task.ramp_start:.2f} s after the descent began, "
            f"{td.time - run.lock_time:.2f} s after the lock).")


def _hold_interval(run: Run, hold: float) -> tuple[float, float] | None:
    """When the plan sat at the hold altitude below the start (first and last instant)."""
    task = run.scenario.task
    if hold == task.start_altitude:
        waiting = np.flatnonzero((run.t >= task.ramp_start) & (-run.z_ref == hold))
    else:
        waiting = np.flatnonzero(-run.z_ref == hold)
    if waiting.size < 2:
        return None
    return float(run.t[waiting[0]]), float(run.t[waiting[-1]])


def comparison_text(run: Run, other: Run) -> str:
    """The current run against the same setting with the other strategy: the pin table
    of :mod:`orbitland_viz.compare`, the other strategy's last run as A, this one as B."""
    now, then = run.scenario.control.landing, other.scenario.control.landing
    return (f"#### The two strategies, same setting\n*{then} (its last run):* "
            f"{other.metrics.verdict}\n\n"
            + markdown_table(metric_diff(other, run),
                             labels=(f"{then} (its last run)", f"{now} (now)")))


def touchdown_text(run: Run, other: Run | None = None) -> str:
    """The panel's markdown; ``other``: the same setting with the other strategy."""
    m = run.metrics
    td = m.touchdown
    flag = "" if run.ok else f"**Status: {run.status}** — {run.reason}\n\n"
    head = f"{flag}### {m.verdict}\n"
    if td is not None and not run.ok:
        head += ("The vehicle crossed the landing altitude before the run failed; this is "
                 "not a landing, the numbers only say where it crossed.\n\n")
    if td is None:
        body = "No touchdown in this run: the vehicle never came within 1 cm of the landing "
        body += "altitude."
    else:
        vx, vy, vz = td.rel_velocity
        on_plate = ("yes" if td.landed else "no, a hard landing" if td.hard
                    else f"no, missed by {100 * td.missed_by:.1f} cm")
        ex, ey = td.deck_position
        wait = "—" if td.wait_time is None else f"{td.wait_time:.2f} s"
        task = run.scenario.task
        body = (
            f"| | |\n|---|---|\n"
            f"| time | {td.time:.2f} s |\n"
            f"| offset x (vehicle − plate) | {100 * td.offset_x:+.1f} cm |\n"
            f"| offset y | {100 * td.offset_y:+.1f} cm |\n"
            f"| relative velocity (ẋ − λ̇*, ẏ, climb) | ({vx:+.3f}, {vy:+.3f}, {vz:+.3f}) m/s |\n"
            f"| relative speed | {td.rel_speed:.3f} m/s |\n"
            f"| on the deck (its own axes) | ({100 * ex:+.1f}, {100 * ey:+.1f}) cm |\n"
            f"| sink rate onto the deck | {td.rel_vertical_speed:.3f} m/s (limit "
            f"{task.touchdown_speed_limit:g}) |\n"
            f"| horizontal speed over the deck | {td.rel_horizontal_speed:.3f} m/s |\n"
            f"| deck tilt | {td.deck_tilt_deg:.1f}° (limit {task.deck_tilt_limit:g}°) |\n"
            f"| wait above the deck | {wait} |\n"
            f"| phase error (vehicle − plate) | {td.phase_error_deg:+.1f}° |\n"
            f"| on the plate | {on_plate} |"
        )
    conv = "—" if m.convergence_time is None else f"{m.convergence_time:.2f} s"
    ramp = "—" if m.ramp_altitude_error is None else f"{100 * m.ramp_altitude_error:+.2f} cm"
    extra = (f"\n\nconvergence to the orbit: {conv} · mean altitude error on the ramp: {ramp}"
             f" · max |I|: {m.max_abs_I:.3g} m²/s²")
    est = m.estimation
    if est is not None:
        def fmt(v, scale, unit):
            return "—" if v is None else f"{scale * v:+.2f} {unit}"
        extra += (f"\n\n**Plate estimate − truth** at touchdown: A "
                  f"{fmt(est.amplitude_at_touchdown, 100, 'cm')}, T "
                  f"{fmt(est.period_at_touchdown, 1000, 'ms')}, phase "
                  f"{fmt(est.phase_at_touchdown, math.degrees(1.0), '°')}; RMS over "
                  f"the run: A {100 * est.amplitude_rms:.2f} cm, T "
                  f"{1000 * est.period_rms:.1f} ms, phase "
                  f"{math.degrees(est.phase_rms):.2f}°")
    compare = "" if other is None else "\n\n" + comparison_text(run, other)
    return (head + strategy_text(run) + "\n\n" + body + extra + compare
            + f"\n\n*Phase:* {PHASE_HINT}")


class TouchdownPanel:
    def __init__(self, gui: Any, run: Run | None) -> None:
        self.text = gui.add_markdown(touchdown_text(run) if run is not None else "*no run yet*")

    def show(self, run: Run, other: Run | None = None) -> None:
        self.text.content = touchdown_text(run, other)
