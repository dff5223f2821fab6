"""Figures of merit of a closed-loop run and the touchdown verdict.

Orbital stabilization fixes the orbit, not the phase along it (ERRATA 12): the vehicle
can lock onto (λ*, λ̇*) while lagging the plate. The touchdown offset is therefore
reported as measured, against the plate's position at the same instant.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from . import deck_motion, plate_motion
from .scenario import Scenario

TOUCHDOWN_TOLERANCE = 0.01   # m: "reaches the landing altitude within 1 cm"
SMOOTHING_WINDOW = 0.2       # s: box filter so measurement noise does not defeat thresholds
CONVERGED_I = 0.02           # m²/s²: |I| below this counts as on the orbit's energy level
CONVERGED_Y = 2e-3           # rad: |y_tilt| below this counts as on the constraint


@dataclass(frozen=True)
class Touchdown:
    time: float
    offset_x: float          # vehicle x − plate x, m
    offset_y: float          # vehicle y − plate y (λ_y*, 0 unless platform.amplitude_y), m
    rel_velocity: tuple[float, float, float]   # (ẋ − λ̇*, ẏ − λ̇_y*, altitude rate), m/s
    rel_speed: float
    phase_error_deg: float   # vehicle's orbital phase − plate's, wrapped to [−180, 180)
    landed: bool
    missed_by: float         # m outside the plate's edge; 0 when landed
    verdict: str
    #: the touchdown point in the deck's own axes (x, y along the deck, 0 across), m
    deck_position: tuple[float, float] = (0.0, 0.0)
    #: the vehicle's speed relative to the deck's point under it: down (positive when
    #: closing), and along the horizontal, m/s
    rel_vertical_speed: float = 0.0
    rel_horizontal_speed: float = 0.0
    #: the deck's tilt from the horizontal at touchdown, deg
    deck_tilt_deg: float = 0.0
    #: from first reaching the hold height above the deck (control.lock_hold_height) to
    #: the touchdown, s (None if the vehicle never held above it first)
    wait_time: float | None = None
    #: faster than task.touchdown_speed_limit or on a deck tilted past
    #: task.deck_tilt_limit: a hard landing, not a landing
    hard: bool = False


@dataclass(frozen=True)
class EstimationErrors:
    """Estimate − truth of the plate's amplitude (m), period (s) and phase (rad), at the
    touchdown (None without one) and as RMS over the run (docs/estimation.md)."""

    amplitude_at_touchdown: float | None
    period_at_touchdown: float | None
    phase_at_touchdown: float | None
    amplitude_rms: float
    period_rms: float
    phase_rms: float


def estimation_errors(err: np.ndarray, t: np.ndarray,
                      touchdown_time: float | None) -> EstimationErrors:
    """From the (N, 3) errors of :func:`orbitland_viz.estimation.errors`."""
    rms = np.sqrt(np.mean(err * err, axis=0))
    if touchdown_time is None:
        at = (None, None, None)
    else:
        k = int(np.searchsorted(t, touchdown_time))
        at = tuple(float(v) for v in err[min(k, t.size - 1)])
    return EstimationErrors(*at, float(rms[0]), float(rms[1]), float(rms[2]))


@dataclass(frozen=True)
class Metrics:
    convergence_time: float | None      # I and y_tilt settled for good, s
    ramp_altitude_error: float | None   # mean altitude − reference during the ramp (its
                                        #   last uninterrupted segment), m
    hold_altitude_error: float | None   # mean |altitude − reference| in the last second
                                        #   before that segment, m
    final_altitude_error: float | None  # mean |altitude − reference| in the last second, m
    roll_error_rms: float               # RMS of the tilt error y after convergence, rad
    roll_error_max: float               # max |tilt error| over the run, rad
    max_abs_I: float
    touchdown: Touchdown | None
    verdict: str
    #: with ``estimation.enabled``: how far the controller's belief was from the true plate
    estimation: EstimationErrors | None = None

    def to_dict(self) -> dict:
        """Plain data; ``estimation`` only when there is one (the paper's keys otherwise)."""
        d = asdict(self)
        if d["estimation"] is None:
            del d["estimation"]
        return d


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average of |x| over n samples (cumulative sums: O(N), not O(N·n))."""
    a = np.abs(x)
    if n <= 1 or a.size < n:
        return a
    c = np.empty(a.size + 1)
    c[0] = 0.0
    np.cumsum(a, out=c[1:])
    # the window [lo, hi) of sample i is [i − n//2, i − n//2 + n) clipped to [0, N]: the
    # same differences c[hi] − c[lo] by slices, not by two index arrays (a run's 60 001
    # samples, twice per run)
    N, head = a.size, n // 2
    out = np.empty(N)
    out[:head] = c[n] - c[0]                       # lo = 0, hi = n
    mid = N - n + head + 1                         # samples whose hi = lo + n ≤ N
    out[head:mid] = c[n:N + 1] - c[:N + 1 - n]
    out[mid:] = c[N] - c[mid - head:N - head]      # hi = N
    return out / n


def _settle_time(t: np.ndarray, ok: np.ndarray) -> float | None:
    """First time after which ``ok`` holds to the end of the run."""
    if ok.size == 0 or not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return float(t[0] if bad.size == 0 else t[min(bad[-1] + 1, t.size - 1)])


def _window(t: np.ndarray, lo: float, hi: float) -> slice:
    """The samples with lo ≤ t ≤ hi, as a slice: the run's times are sorted, so this is the
    boolean mask's selection without three passes over its 60 001 samples."""
    return slice(int(np.searchsorted(t, lo, "left")), int(np.searchsorted(t, hi, "right")))


def _mean_in(t: np.ndarray, x: np.ndarray, lo: float, hi: float,
             magnitude: bool = False) -> float | None:
    """The mean of x (of |x| with ``magnitude``) over lo ≤ t ≤ hi; None if no sample is."""
    part = x[_window(t, lo, hi)]
    if part.size == 0:
        return None
    return float(np.mean(np.abs(part) if magnitude else part))


def compute(scenario: Scenario, t: np.ndarray, state: np.ndarray, zeta: np.ndarray,
            z_ref: np.ndarray, status: str, reason: str) -> Metrics:
    """All figures for one run; ``status``/``reason`` come from the simulation."""
    from .constraints import functions

    task = scenario.task
    tilt = functions(scenario.control.family).family.tilt_index
    dt = 1.0 / scenario.sim.control_rate
    win = max(1, round(SMOOTHING_WINDOW / dt))
    y_tilt = zeta[:, 1 + tilt]
    ok = (_smooth(zeta[:, 0], win) < CONVERGED_I) & (_smooth(y_tilt, win) < CONVERGED_Y)
    t_conv = _settle_time(t, ok) if status == "ok" else None
    alt_err = -(state[:, 2] - z_ref)          # altitude − reference (altitude = −z)
    # The ramp as it happened, read off z*(t) itself: its last uninterrupted segment (the
    # phase-locked plan may wait at its hold altitude until the lock, then go on).
    moving = np.flatnonzero(np.diff(z_ref) != 0.0)
    if moving.size:
        breaks = np.flatnonzero(np.diff(moving) > 1)
        first = moving[breaks[-1] + 1] if breaks.size else moving[0]
        r0, r1 = float(t[first]), float(t[moving[-1] + 1])
    else:
        r0, r1 = task.ramp_start, task.ramp_end
    ramp = _mean_in(t, alt_err, r0 + 0.25 * (r1 - r0), r1) if moving.size else None
    hold = _mean_in(t, alt_err, r0 - 1.0, r0, magnitude=True)
    final = (_mean_in(t, alt_err, t[-1] - 1.0, t[-1], magnitude=True) if t[-1] > r1
             else None)
    after = y_tilt[_window(t, t_conv if t_conv is not None else t[-1] / 2, np.inf)]
    rms = float(np.sqrt(np.mean(after ** 2))) if after.size else float("nan")
    td = touchdown(scenario, t, state)
    if status != "ok":
        verdict = f"no landing: {reason}"
    elif td is None:
        verdict = "no touchdown: the vehicle did not reach the landing altitude"
    else:
        verdict = td.verdict
    return Metrics(t_conv, ramp, hold, final, rms, float(np.max(np.abs(y_tilt))),
                   float(np.max(np.abs(zeta[:, 0]))), td, verdict)


def touchdown(scenario: Scenario, t: np.ndarray, state: np.ndarray) -> Touchdown | None:
    """The first time the vehicle comes within 1 cm of the deck's surface straight below it,
    judged against the deck where it is at that moment (docs/deck.md): the offsets against
    the true plate in both axes, (λ*(t), λ_y*(t)), the speeds relative to the deck's point
    under the vehicle, the deck's tilt, the wait above the deck and the hard-landing limits
    of the task."""
    p = scenario.platform
    task = scenario.task
    altitude = -state[:, 2]
    floor = _deck_surface(scenario, t, state)
    hit = np.flatnonzero(np.abs(altitude - floor) <= TOUCHDOWN_TOLERANCE)
    if hit.size == 0:
        return None
    k = int(hit[0])
    tk = float(t[k])
    if plate_motion.drifts(p):      # the true, drifting plate (issue 13)
        plate_phase = float(plate_motion.phase_at(p, tk))
        w = 2 * math.pi / float(plate_motion.period_at(p, tk))
    else:
        w = p.omega
        plate_phase = w * tk + p.phase
    lam, lam_y, centre_alt = deck_motion.true_centre(scenario, tk)[0][0]
    x, y = state[k, 0], state[k, 1]
    dx, dy = float(x - lam), float(y - lam_y)
    point_vel = _deck_point_velocity(scenario, tk, (dx, dy, float(altitude[k] - floor[k])))
    rel = (float(state[k, 6] - point_vel[0]), float(state[k, 7] - point_vel[1]),
           float(-state[k, 8] - point_vel[2]))
    vehicle_phase = math.atan2(x, state[k, 6] / w)
    err = math.degrees((vehicle_phase - plate_phase + math.pi) % (2 * math.pi) - math.pi)
    roll, pitch = (float(a) for a in deck_motion.true_attitude(scenario, tk)[0])
    on_deck = deck_motion.deck_frame((dx, dy, centre_alt - altitude[k]), roll, pitch)
    ex, ey = float(on_deck[0]), float(on_deck[1])
    half = task.plate_size / 2
    out_x = max(abs(ex) - half, 0.0)
    out_y = max(abs(ey) - half, 0.0)
    missed = math.hypot(out_x, out_y)
    tilt = math.degrees(float(deck_motion.tilt_angle(roll, pitch)))
    sink = -rel[2]
    hard = sink > task.touchdown_speed_limit or tilt > task.deck_tilt_limit
    landed = missed == 0.0 and not hard
    offset = math.hypot(ex, ey)
    if missed > 0.0:
        verdict = f"missed the plate by {100 * missed:.1f} cm at t = {tk:.2f} s"
    elif hard:
        why = (f"{sink:.2f} m/s down onto the deck, past task.touchdown_speed_limit = "
               f"{task.touchdown_speed_limit:g} m/s" if sink > task.touchdown_speed_limit
               else f"the deck tilted {tilt:.1f}°, past task.deck_tilt_limit = "
                    f"{task.deck_tilt_limit:g}°")
        verdict = f"hard landing at t = {tk:.2f} s: {why}"
    else:
        verdict = (f"landed on the plate at t = {tk:.2f} s, {100 * offset:.1f} cm from its "
                   f"centre")
    return Touchdown(tk, dx, dy, rel, float(np.linalg.norm(rel)), err, landed, missed, verdict,
                     (ex, ey), sink, math.hypot(rel[0], rel[1]), tilt,
                     _wait_time(scenario, t, altitude - floor, k), hard)


def _deck_surface(scenario: Scenario, t: np.ndarray, state: np.ndarray) -> np.ndarray:
    """(N,) the altitude of the deck's surface straight below the vehicle, m: the landing
    altitude for the paper's plate."""
    if not deck_motion.moves(scenario):
        return np.full(t.shape, scenario.task.landing_altitude)
    pos, _ = deck_motion.true_centre(scenario, t)
    att = deck_motion.true_attitude(scenario, t)
    n = deck_motion.normal(att[:, 0], att[:, 1])
    dx, dy = state[:, 0] - pos[:, 0], state[:, 1] - pos[:, 1]
    return pos[:, 2] - (n[:, 0] * dx + n[:, 1] * dy) / n[:, 2]


def _deck_point_velocity(scenario: Scenario, tk: float, offset: tuple[float, float, float],
                         h: float = 1e-4) -> np.ndarray:
    """The velocity (x, y, up) of the deck's material point at ``offset`` (x, y, up) from
    the pad's centre at tk: the centre's velocity plus the turn of the deck, by a central
    difference of c(t) + R(t) R(tk)ᵀ r."""
    _, vel = deck_motion.true_centre(scenario, tk)
    if not deck_motion.tilting(scenario):
        return vel[0]
    flip = np.diag([1.0, 1.0, -1.0])        # (x, y, up) ↔ the rotation's (x, y, z down)
    roll, pitch = deck_motion.true_attitude(scenario, tk)[0]
    body = deck_motion.rotation(roll, pitch).T @ (flip @ np.asarray(offset))

    def point(ti: float) -> np.ndarray:
        r, q = deck_motion.true_attitude(scenario, ti)[0]
        return flip @ (deck_motion.rotation(r, q) @ body)

    return vel[0] + (point(tk + h) - point(tk - h)) / (2 * h)


def _wait_time(scenario: Scenario, t: np.ndarray, clearance: np.ndarray, k: int
               ) -> float | None:
    """From the first time the vehicle is within control.lock_hold_height (+1 cm) above the
    deck to the touchdown at index k, s."""
    near = np.flatnonzero(clearance[:k + 1] <= scenario.control.lock_hold_height
                          + TOUCHDOWN_TOLERANCE)
    return float(t[k] - t[near[0]]) if near.size else None
