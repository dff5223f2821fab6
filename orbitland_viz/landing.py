"""The ``phase-locked`` landing strategy: parameters, derivation helpers, readable supervisor.

The paper's controller stabilizes the orbit (34) in (x, ẋ), not the phase along it
(ERRATA 12). Its gain R(t) is scheduled on time, which assumes the vehicle is near λ*(t):
half a period out of phase the I-loop's sign flips and the run diverges. ``phase-locked``
(``Scenario.control.landing``) changes four things; the derivation is in
docs/phase_locked.md:

(a) **Schedule on phase.** R is evaluated at the time of the nominal orbit whose phase is
    the vehicle's own, θ_v = atan2(x, ẋ/ω'), projected onto the orbit (ERRATA 9).
(b) **Pull the phase in.** The constraint slope is modulated, ν' = ν(1 + ε), with
    ε = ε_max·tanh(−k(δ + σ)/ε_max) low-pass filtered (time constant ``EPS_FILTER_TIME``),
    δ = wrap(θ_v − (ωt + ϑ_λ)) the phase error and σ = ∫δ dt/T_i its integral. The
    vehicle's oscillation then runs at ω' = ω√(1 + ε) until it is in phase with the plate.
    ν' enters the tilt reference atan(ν'λ), c(λ) = ν'/(1 + ν'²λ²), w and the integral of
    motion, recomputed for ν' at the plate's amplitude A: I' = ẋ² + gν'(x² − A²). The
    Riccati design stays at the nominal ν (ε is small, bounded and slow).
(c) **Descend while locking, land only when locked.** The ramp of z*(t) starts at
    ``task.ramp_start`` with the paper's rate, while the phase loop works, but it stops at
    the hold altitude ``control.lock_hold_height`` above the plate until the phase is
    locked: the filtered |δ| < tolerance and |I'| < ``ENERGY_TOLERANCE``·gνA² for the
    dwell time. Locked, it goes on to the plate at the same rate. The lock is lost again
    (hysteresis) when the filtered |δ| or |I'| exceeds ``UNLOCK_FACTOR`` times its
    tolerance; the plan then climbs back to the hold altitude, so it never goes below it
    unlocked. Locked before the ramp reaches the hold altitude, z*(t) is the paper's plan.
(d) **Bound the energy correction.** The LQR sees I_max·tanh(I'/I_max) instead of I', so
    high-energy starts get a bounded correction instead of a diverging one.

``paper`` is untouched: none of this runs, and the compiled loop computes bit for bit what
it computed before this strategy existed.

:class:`PhaseLock` is the readable, per-step reference of the supervisor that
:mod:`orbitland_viz.loop.supervisor` compiles; tests hold the two together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .scenario import G, Scenario, Task

#: τ_ε, s: the low-pass on ε. It smooths ε where δ wraps at ±π and under measurement
#: noise, and is ~6x faster than the phase loop (2/(ωk) ≈ 3.2 s for the paper).
EPS_FILTER_TIME = 0.5
#: s: the low-pass on δ and I used only by the lock test (noise would defeat it).
LOCK_FILTER_TIME = 0.5
#: |I'| (filtered) below this fraction of the orbit's energy gνA² counts as on the orbit:
#: 5 % of the energy is ~2.5 % of the amplitude, 1.2 cm for the paper.
ENERGY_TOLERANCE = 0.05
#: The integral of δ runs only while the filtered |δ| is below this (anti-windup during
#: the pull-in, where ε is saturated anyway), deg.
INTEGRAL_BAND_DEG = 10.0
#: |σ| ≤ this, rad: the integral can trim at most this much phase error.
INTEGRAL_LIMIT = 0.2
#: The lock is lost when the filtered |δ| or |I'| exceeds this many times its lock
#: tolerance (hysteresis: noise near the tolerance does not make the plan chatter).
UNLOCK_FACTOR = 2.0



@dataclass(frozen=True)
class PhaseLockParams:
    """The strategy's parameters in SI units, from ``scenario.control`` and the platform."""

    gain: float              # k, 1/rad
    eps_max: float           # bound of |ε|
    integral_time: float     # T_i, s (0: no integral action)
    tolerance: float         # lock tolerance on |δ|, rad
    dwell: float             # s
    energy_bound: float      # I_max, m²/s²
    energy_tolerance: float  # lock tolerance on |I'|, m²/s²
    amplitude: float         # A_λ, m
    nu: float
    omega: float             # ω = 2π/T, rad/s
    phase: float             # ϑ_λ, rad
    hold_altitude: float     # m: the plan waits here for the lock (between start and plate)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> PhaseLockParams:
        c, p = scenario.control, scenario.platform
        e_orbit = orbit_energy(p.nu, p.amplitude)
        return cls(c.lock_gain, c.lock_max_modulation, c.lock_integral_time,
                   math.radians(c.lock_tolerance_deg), c.lock_dwell,
                   c.lock_energy_bound * e_orbit, ENERGY_TOLERANCE * e_orbit, p.amplitude,
                   p.nu, p.omega, p.phase, hold_altitude(scenario))

    def dwell_steps(self, dt: float) -> int:
        return round(self.dwell / dt)

    def eps_keep(self, dt: float) -> float:
        """The exact discretisation of the ε low-pass: ε ← ε_cmd + (ε − ε_cmd)·e^(−dt/τ)."""
        return math.exp(-dt / EPS_FILTER_TIME)

    def lock_keep(self, dt: float) -> float:
        return math.exp(-dt / LOCK_FILTER_TIME)

    def ki_dt(self, dt: float) -> float:
        return dt / self.integral_time if self.integral_time > 0 else 0.0


# --- the derivation, as functions (docs/phase_locked.md) ---------------------------------

def orbit_energy(nu: float, amplitude: float) -> float:
    """gνA²: λ̇² + gνλ² on the orbit of λ̈ + gνλ = 0 with amplitude A."""
    return G * nu * amplitude**2


def integral_of_motion(x, xdot, nu_p: float, amplitude: float):
    """I' = ẋ² + gν'x² − gν'A²: zero exactly on the orbit of λ̈ + gν'λ = 0 of amplitude A.

    For ν' = ν and A = A_λ it equals the paper's (38), because λ̇*(0)² + gνλ*(0)² = gνA².
    """
    x = np.asarray(x, dtype=float)
    xdot = np.asarray(xdot, dtype=float)
    return xdot * xdot + G * nu_p * (x * x - amplitude * amplitude)


def wrap(angle):
    """An angle wrapped to [−π, π)."""
    return (np.asarray(angle, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def orbital_phase(x, xdot, omega_p: float):
    """θ_v = atan2(x, ẋ/ω'): the phase of (x, ẋ) on an orbit x = A sin θ, ẋ = Aω' cos θ."""
    return np.arctan2(x, np.asarray(xdot, dtype=float) / omega_p)


def phase_error(t, x, xdot, omega: float, phase: float, omega_p: float | None = None):
    """δ = wrap(θ_v − (ωt + ϑ_λ)): > 0 when the vehicle leads the plate."""
    om = omega if omega_p is None else omega_p
    return wrap(orbital_phase(x, xdot, om) - (omega * np.asarray(t, dtype=float) + phase))


def modulation(delta: float, sigma: float, gain: float, eps_max: float) -> float:
    """ε_cmd = ε_max·tanh(−k(δ + σ)/ε_max): a smooth saturation of −k(δ + σ)."""
    return eps_max * math.tanh(-gain * (delta + sigma) / eps_max)


def pull_in_time(params: PhaseLockParams, delta0: float = math.pi) -> float:
    """Time to pull a phase error δ0 in at the saturated rate, s (the slow side).

    δ̇ = ω(√(1 + ε) − 1); saturated at ε = +ε_max the vehicle catches up at
    ω(√(1 + ε_max) − 1) rad/s, which is slower than it falls behind at ε = −ε_max.
    """
    rate = params.omega * (math.sqrt(1.0 + params.eps_max) - 1.0)
    return abs(delta0) / rate


def hold_altitude(scenario: Scenario) -> float:
    """Where the phase-locked plan waits for the lock: ``control.lock_hold_height`` short of
    the landing altitude along the plan, never beyond the start altitude, m."""
    task = scenario.task
    a0, a1 = task.start_altitude, task.landing_altitude
    h = scenario.control.lock_hold_height
    return min(a1 + h, a0) if a0 >= a1 else max(a1 - h, a0)


def descent_rate(task: Task) -> float:
    """|ż*| of the paper's ramp, m/s: the only rate the phase-locked plan moves at."""
    return abs(task.landing_altitude - task.start_altitude) / (task.ramp_end - task.ramp_start)


def lock_time_bound(params: PhaseLockParams) -> float:
    """When the slowest start (half a period out of phase) is locked, s from the start:
    the saturated pull-in, 3 time constants 2/(ωk) of the phase loop to settle, the dwell.
    About 38 s for the paper's case."""
    settle = 3.0 * 2.0 / (params.omega * params.gain)
    return pull_in_time(params) + settle + params.dwell


def landing_time_bound(scenario: Scenario) -> float:
    """When phase-locked has landed from the slowest phase, s: the plan reaches the hold
    altitude at ramp start + (start − hold)/rate, waits there for the lock
    (:func:`lock_time_bound`) and then covers the last (hold − plate)/rate. Locked before
    it reaches the hold altitude, it lands at ``task.ramp_end``, as the paper does."""
    task = scenario.task
    p = PhaseLockParams.from_scenario(scenario)
    rate = descent_rate(task)
    at_hold = task.ramp_start + abs(task.start_altitude - p.hold_altitude) / rate
    return (max(at_hold, lock_time_bound(p))
            + abs(p.hold_altitude - task.landing_altitude) / rate)


def recommended_duration(scenario: Scenario) -> float:
    """A task duration that lets ``phase-locked`` land from any phase, s:
    :func:`landing_time_bound` rounded up to 10 s. For the paper's case:
    max(37, 37.7) + 8 → 50 s (the paper's task is 60 s)."""
    return 10.0 * math.ceil(landing_time_bound(scenario) / 10.0)


# --- the readable supervisor -----------------------------------------------------------

class DescentPlan:
    """z*(t) of phase-locked, as altitude: the paper's ramp rate toward a target altitude.

    The target is the start altitude before ``ramp_start``, then the plate when locked and
    the hold altitude when not. Each change of target starts a new straight segment from
    where the plan is, so the plan is continuous and moves at the ramp's rate or not at
    all; locked before it reaches the hold altitude, it is the paper's ramp.
    """

    def __init__(self, start_altitude: float, landing_altitude: float, ramp_start: float,
                 ramp_end: float, hold: float) -> None:
        self.a0, self.a1, self.r0, self.hold = start_altitude, landing_altitude, ramp_start, hold
        self.rate = abs(landing_altitude - start_altitude) / (ramp_end - ramp_start)
        self.seg_alt, self.seg_t, self.seg_target = start_altitude, 0.0, start_altitude

    def _at(self, t: float) -> tuple[float, float]:
        d = self.seg_target - self.seg_alt
        travel = self.rate * (t - self.seg_t)
        if travel >= abs(d):
            return self.seg_target, 0.0
        return ((self.seg_alt + travel, self.rate) if d > 0.0
                else (self.seg_alt - travel, -self.rate))

    def step(self, t: float, locked: bool, freeze: float | None = None
             ) -> tuple[float, float]:
        """(altitude*, its rate) at t; call in time order. ``freeze``: a timed touchdown's
        pause, locked, holds the plan at that altitude (:class:`DeckTiming`)."""
        target = self.a0 if t < self.r0 else (self.a1 if locked else self.hold)
        if freeze is not None and locked and t >= self.r0:
            target = freeze
        if target != self.seg_target:
            self.seg_alt = self._at(t)[0]
            self.seg_t, self.seg_target = t, target
        return self._at(t)


@dataclass(frozen=True)
class DeckTiming:
    """The touchdown timing of ``phase-locked`` on a heaving deck (docs/deck.md §2 and §7),
    the readable twin of :func:`orbitland_viz.loop.supervisor.lock_step`'s: ``table`` is
    :func:`orbitland_viz.deck_belief.table` (row k per control step). On a periodic heave
    (``predicted`` false) the plan pauses, once locked, at its altitude and then goes down
    to enter the touchdown band at the next believed crest; over a sea (``predicted``) it
    goes to the hold clearance and holds it until the table's GO."""

    table: np.ndarray
    predicted: bool

    def wait_for_crest(self, k: int, t: float, t_arrive: float, period: float) -> float:
        """The pause that puts an arrival at ``t_arrive`` on the next believed crest."""
        from .deck_belief import TO_CREST
        return (self.table[k, TO_CREST] - (t_arrive - t)) % period

    def go(self, k: int) -> bool:
        from .deck_belief import GO
        return bool(self.table[k, GO] > 0.5)


#: the band above the deck whose entry is the touchdown, m (exits.TOUCHDOWN_BAND)
TOUCHDOWN_BAND = 0.01


@dataclass
class LockStep:
    """What the supervisor gives the controller at one step."""

    schedule_time: float     # where R is read, s in [0, T)
    nu_p: float              # ν' = ν(1 + ε)
    zeta0: float             # the bounded I fed to the LQR
    altitude: float          # the plan's altitude* (z* = −altitude*)
    altitude_rate: float     # its rate, m/s
    delta: float             # the raw phase error, rad
    eps: float
    locked: bool


class PhaseLock:
    """(a)-(d) per control step, as plain Python; :mod:`orbitland_viz.loop.supervisor` compiles it.

    Call :meth:`step` once per control step, in order, with the measured x, ẋ. ``plan`` is
    the task's (start altitude, landing altitude, ramp start, ramp end).
    """

    def __init__(self, params: PhaseLockParams, dt: float,
                 plan: tuple[float, float, float, float], period: float,
                 deck: DeckTiming | None = None) -> None:
        self.p = params
        self.deck = deck
        self.t_go = -math.inf
        self.freeze = 0.0
        self.dt = dt
        self.period = period
        self.plan = DescentPlan(*plan, params.hold_altitude)
        self.eps_keep = params.eps_keep(dt)
        self.lock_keep = params.lock_keep(dt)
        self.ki_dt = params.ki_dt(dt)
        self.n_dwell = params.dwell_steps(dt)
        self.band = math.radians(INTEGRAL_BAND_DEG)
        self.eps = 0.0
        self.sigma = 0.0
        self.d_f = 0.0
        self.i_f = 0.0
        self.dwell = 0
        self.locked = False
        self.k = 0

    def step(self, t: float, x: float, xdot: float) -> LockStep:
        p = self.p
        two_pi = 2.0 * math.pi
        om_v = p.omega * math.sqrt(1.0 + self.eps)
        ang_v = math.atan2(x, xdot / om_v)                                     # (a)
        delta = (ang_v - (p.omega * t + p.phase) + math.pi) % two_pi - math.pi
        eps_cmd = modulation(delta, self.sigma, p.gain, p.eps_max)             # (b)
        self.eps = eps_cmd + (self.eps - eps_cmd) * self.eps_keep
        nu_p = p.nu * (1.0 + self.eps)
        i_raw = xdot * xdot + G * nu_p * (x * x - p.amplitude * p.amplitude)
        if self.k == 0:                                                        # (c)
            self.d_f, self.i_f = delta, i_raw
        else:
            self.d_f += (1.0 - self.lock_keep) * ((delta - self.d_f + math.pi) % two_pi
                                                  - math.pi)
            self.d_f = (self.d_f + math.pi) % two_pi - math.pi
            self.i_f = i_raw + (self.i_f - i_raw) * self.lock_keep
        if abs(self.d_f) < self.band:
            self.sigma = min(max(self.sigma + self.ki_dt * delta, -INTEGRAL_LIMIT),
                             INTEGRAL_LIMIT)
        if abs(self.d_f) < p.tolerance and abs(self.i_f) < p.energy_tolerance:
            self.dwell += 1
        else:
            self.dwell = 0
        if not self.locked and self.dwell > 0 and self.dwell >= self.n_dwell:
            self.locked = True
            if self.deck is not None:
                self._time_the_touchdown(t)
        elif self.locked and (abs(self.d_f) > UNLOCK_FACTOR * p.tolerance
                              or abs(self.i_f) > UNLOCK_FACTOR * p.energy_tolerance):
            self.locked = False
        elif (self.locked and self.deck is not None and self.deck.predicted
              and self.t_go == math.inf and self.plan._at(t)[0] == self.freeze
              and self.deck.go(self.k)):
            self.t_go = t                # held at the clearance, GO: go down now
        pause = (self.deck is not None and self.plan.r0 <= t < self.t_go)
        altitude, rate = self.plan.step(t, self.locked, self.freeze if pause else None)
        self.k += 1
        zeta0 = (p.energy_bound * math.tanh(i_raw / p.energy_bound)              # (d)
                 if p.energy_bound > 0.0 else i_raw)
        ts = ((ang_v - p.phase) / p.omega) % self.period
        return LockStep(ts, nu_p, zeta0, altitude, rate, delta, self.eps, self.locked)

    def _time_the_touchdown(self, t: float) -> None:
        """On locking over a heaving deck: the pause's altitude and its end t_go."""
        plan = self.plan
        self.freeze = plan._at(t)[0]
        t_start = max(t, plan.r0)
        t_arrive = t_start + (self.freeze - plan.a1) / plan.rate
        if self.deck.predicted:          # a sea: hold the clearance until GO
            self.freeze, self.t_go = plan.hold, math.inf
        else:                            # a periodic heave: arrive at the next crest
            self.t_go = t_start + self.deck.wait_for_crest(
                self.k, t, t_arrive - TOUCHDOWN_BAND / plan.rate, self.period)
