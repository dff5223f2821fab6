"""The controller of Section II applied to (28): feedback transformation (14) and modified LQR (22).

This is the readable reference, built directly on the AD terms of
:mod:`orbitland_viz.constraints`. The compiled closed loop in :mod:`orbitland_viz.loop`
computes the same law; tests hold the two to 1e-12.

Per control step, from the measured state:

1. ς, ς̇ from (9)-(11a); with the time-varying altitude plan z*(t) treated as a geometric
   constraint, y1 = z − z*(t) and ẏ1 = ż (ERRATA 8) unless ż* is fed forward;
2. ζ = [I, y, ẏ] with I from (38) at the measured (x, ẋ) and λ0, λ̇0 = λ*(0), λ̇*(0);
3. v = −Γ⁻¹ V̄ R(t) ζ (22), V̄ = [ρ̄, O, I] with ρ̄ of (23) at the measured state
   (ERRATA 7), R scheduled on time (ERRATA 9) or on orbital phase;
4. τ = K⁻¹(v − w) (14).

With ``landing="phase-locked"`` a :class:`orbitland_viz.landing.PhaseLock` supervisor runs
first at each step: it gives the schedule time (the vehicle's orbital phase), the modulated
slope ν' used in every term of steps 1-4 in place of ν, the bounded I, and z*(t) itself:
the ramp held at the hold altitude until the phase is locked (docs/phase_locked.md).

With ``lateral`` (a :class:`orbitland_viz.lateral.LateralReference`, docs/lateral.md), step 2
appends e_y, ė_y to ζ and refers the steering angle to the lateral feed-forward at the
schedule time, step 3 adds the column c̄_y (∂ÿ/∂v at the measured state, AD) to V̄ and
the feed-forward's acceleration to v on the steering row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import inverse_constraint
from .constraints import ConstraintFunctions, integral_of_motion_harmonic, params
from .landing import LockStep, PhaseLock
from .lateral import LateralReference
from .scenario import Task


@dataclass(frozen=True)
class AltitudePlan:
    """z*(t) of Section V in the NED frame: hold, linear ramp, hold (z = −altitude)."""

    start_altitude: float
    landing_altitude: float
    ramp_start: float
    ramp_end: float

    @classmethod
    def from_task(cls, task: Task) -> AltitudePlan:
        return cls(task.start_altitude, task.landing_altitude, task.ramp_start, task.ramp_end)

    def z_ref(self, t) -> np.ndarray:
        """z*(t) = −altitude*(t)."""
        t = np.asarray(t, dtype=float)
        frac = np.clip((t - self.ramp_start) / (self.ramp_end - self.ramp_start), 0.0, 1.0)
        return -(self.start_altitude + frac * (self.landing_altitude - self.start_altitude))

    def z_ref_dot(self, t) -> np.ndarray:
        """ż*(t): the ramp's slope inside [ramp_start, ramp_end), zero outside."""
        t = np.asarray(t, dtype=float)
        slope = -(self.landing_altitude - self.start_altitude) / (self.ramp_end - self.ramp_start)
        return np.where((t >= self.ramp_start) & (t < self.ramp_end), slope, 0.0)


def orbital_phase_time(x: float, xdot: float, omega: float, phase: float,
                       period: float) -> float:
    """The time on the orbit (34) whose (λ*, λ̇*) has the angle of (x, ẋ/ω) (ERRATA 9)."""
    angle = np.arctan2(x, xdot / omega)
    return float(np.mod((angle - phase) / omega, period))


class ReferenceController:
    """(14) and (22)-(23), evaluated with the casadi Functions of one constraint family."""

    def __init__(self, fns: ConstraintFunctions, mass: float, nu: float, gamma: np.ndarray,
                 riccati, orbit, plan: AltitudePlan, *, schedule: str = "time",
                 altitude_feedforward: bool = False, lock: PhaseLock | None = None,
                 lateral: LateralReference | None = None, realization=None) -> None:
        """``lock``: the phase-locked supervisor (stateful: call once per step, in order);
        ``lateral``: stabilize y (the design must then be the 11-state one);
        ``realization``: the :class:`~orbitland_viz.inverse_constraint.Realization` of
        ``platform.harmonics`` (``fns`` then holds its constraint): I = λ̇² − h(λ), the
        generalized (38), and the phase schedule on the realized orbit's time."""
        if realization is not None and lock is not None:
            raise ValueError("the readable phase-locked supervisor follows the sine orbit "
                             "only; with platform.harmonics use the compiled loop")
        self.fns = fns
        self.mass = mass
        self.nu = nu
        self.gamma_inv = 1.0 / np.asarray(gamma, dtype=float)
        self.riccati = riccati
        self.orbit = orbit
        self.plan = plan
        self.schedule = schedule
        self.altitude_feedforward = altitude_feedforward
        self.lock = lock
        self.lateral = lateral
        self.last_lock: LockStep | None = None
        self.last_z_ref = float("nan")
        self.realization = realization
        lam0, lamd0, _ = orbit(0.0)
        self.lam0, self.lamd0 = float(lam0), float(lamd0)

    def zeta(self, t: float, state: np.ndarray, step: LockStep | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """ζ = [I, y, ẏ] and ς, ς̇, p at the (measured) state.

        ``step`` (phase-locked only) supplies ν', the bounded I and the plan z*, ż*.
        """
        if step is None:
            z_star, z_star_dot = float(self.plan.z_ref(t)), float(self.plan.z_ref_dot(t))
        else:
            z_star, z_star_dot = -step.altitude, -step.altitude_rate
        self.last_z_ref = z_star
        nu = self.nu if step is None else step.nu_p
        p = params(self.mass, nu, z_star)
        q = state[[0, 2, 3, 4, 5]]
        qd = state[[6, 8, 9, 10, 11]]
        sig, sigd = (np.asarray(o).ravel() for o in self.fns.inverse(q, qd, p))
        if self.altitude_feedforward:
            sigd = sigd.copy()
            sigd[0] -= z_star_dot
        if step is None and self.realization is not None:
            I = float(inverse_constraint.integral_of_motion(sig[4], sigd[4], self.realization))
        elif step is None:
            I = float(integral_of_motion_harmonic(sig[4], sigd[4], self.lam0, self.lamd0,
                                                  self.nu))
        else:
            I = step.zeta0
        return np.concatenate([[I], sig[:4], sigd[:4]]), sig, sigd, p

    def schedule_time(self, t: float, state: np.ndarray) -> float:
        orb = self.orbit
        if self.schedule == "phase" and self.realization is not None:
            return inverse_constraint.orbit_time(self.realization, float(state[0]),
                                                 float(state[6]))
        if self.schedule == "phase":
            return orbital_phase_time(state[0], state[6], 2 * np.pi / orb.period, orb.phase,
                                      orb.period)
        return float(np.mod(t, orb.period))

    def __call__(self, t: float, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inputs τ = [u, τ̄φ, τ̄θ, τ̄ψ] and the ζ used, from the measured state at time t."""
        step = self.lock.step(t, float(state[0]), float(state[6])) if self.lock else None
        self.last_lock = step
        zeta, sig, sigd, p = self.zeta(t, state, step)
        ts = self.schedule_time(t, state) if step is None else step.schedule_time
        ff_acc = 0.0
        if self.lateral is not None:
            zeta, ff_acc = self.lateral.extend(ts, zeta, float(state[1]), float(state[7]))
        R = self.riccati(np.array([ts]))[0]
        rho_bar = np.asarray(self.fns.rho_bar(sig, sigd, p)).ravel()
        m = rho_bar.size
        V_bar = np.zeros((m, zeta.size))
        V_bar[:, 0] = rho_bar
        V_bar[:, 1 + m:2 * m + 1] = np.eye(m)
        if self.lateral is not None:
            V_bar[:, 2 * m + 2] = np.asarray(self.fns.lateral_bar(sig, sigd, p)).ravel()
        v = -self.gamma_inv * (V_bar @ R @ zeta)                  # (22)
        if self.lateral is not None:
            v[self.lateral.index] += ff_acc
        _, _, K, w = (np.asarray(o) for o in self.fns.feedback(sig, sigd, p))
        tau = np.linalg.solve(K, v - w.ravel())                  # (14)
        return tau, zeta
