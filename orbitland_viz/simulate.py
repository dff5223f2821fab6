"""Closed-loop simulation of Section V: controller at a fixed rate with zero-order hold.

Two paths compute the same trajectory:

- :func:`simulate` runs the compiled loop of :mod:`orbitland_viz.loop` (fast; used by
  the pipeline, the CLI and the dashboard; docs/architecture.md);
- :func:`simulate_reference` is a plain per-step Python loop over the casadi controller
  of :mod:`orbitland_viz.control` and classic RK4 on the casadi plant (28), or on the
  rigid-body attitude dynamics (26c). Tests hold the two together.

Either returns a :class:`Trajectory` that ends at the first failure with a named status:
``ok``, ``diverged``, ``flipped`` or ``ground``, and a plain-language reason.

Both run either landing strategy of ``scenario.control.landing``: ``paper`` (unchanged)
or ``phase-locked`` (:mod:`orbitland_viz.landing`). :class:`KernelRunner` re-uses the
compiled loop's buffers across runs that share a design, for sweeps
(:mod:`orbitland_viz.basin`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import deck_motion, inverse_constraint, landing, plate_motion
from .constraints import functions
from .control import AltitudePlan, ReferenceController
from .lateral import LateralReference
from .loop import build
from .loop.driver import closed_loop
from .loop.exits import RUNAWAY, STATUS_NAMES, Outputs
from .loop.plate_belief import PlateModel
from .model import body_torque, plant_function, rigid_body_rhs
from .scenario import FLIP_LIMIT_DEG, Scenario
from .transverse import N_STATES, N_STATES_LATERAL

GAIN_TABLE_SIZE = 512
#: The scenario-side helpers the reference loop shares with the compiled one.
noise_samples = build.noise_samples
plant_errors = build.plant_errors


@dataclass(frozen=True)
class Trajectory:
    """Samples at the control instants, up to the end of the task or the failure."""

    t: np.ndarray            # (N,)
    state: np.ndarray        # (N, 12) x y z φ θ ψ ẋ ẏ ż φ̇ θ̇ ψ̇
    zeta: np.ndarray         # (N, 9)  I y1..y4 ẏ1..ẏ4, as the controller measured it;
                             # (N, 11) with e_y, ė_y appended when the lateral axis is on
    inputs: np.ndarray       # (N, 4)  u τ̄φ τ̄θ τ̄ψ
    z_ref: np.ndarray        # (N,)
    platform_x: np.ndarray   # (N,)  λ*(t), the true plate (drifting: plate_motion)
    status: str
    reason: str
    #: (N,) δ: the vehicle's orbital phase − the plate's, wrapped to [−π, π), rad
    #: (ERRATA 12); phase-locked measures the vehicle's phase on its ν' orbit.
    phase_error: np.ndarray | None = None
    #: (N,) ε of ν' = ν(1 + ε); zero for ``paper``.
    slope_modulation: np.ndarray | None = None
    #: (N,) bool: the phase is locked, so the plan may go below the hold altitude
    #: (phase-locked only).
    locked: np.ndarray | None = None
    #: (N, 3) Â (m), T̂ (s), φ̂ (rad, wrapped): what the controller believed of the plate,
    #: with ``estimation.enabled`` (docs/estimation.md); None without.
    platform_estimate: np.ndarray | None = None

    @property
    def lock_time(self) -> float | None:
        """When the phase first locked (phase-locked), s; None if it never did (or ``paper``)."""
        return first_lock(self.t, self.locked)


def first_lock(t: np.ndarray, locked: np.ndarray | None) -> float | None:
    """The first sample time with ``locked`` set, s; None if there is none."""
    if locked is None or not np.any(locked):
        return None
    return float(t[int(np.argmax(locked))])


def gain_table_times(period: float, n: int = GAIN_TABLE_SIZE) -> np.ndarray:
    """The gain table's n uniform nodes over one period, s."""
    return np.arange(n) * (period / n)


def gain_table(design, n: int = GAIN_TABLE_SIZE) -> np.ndarray:
    """Rows R[0,:] and R[m+1:2m+1, :] used by (22), and their time derivatives, at n
    uniform nodes over one period: the compiled loop interpolates them as cubic Hermite.
    With the lateral states (11 of them) the row R[2m+2, :] of ė_y follows, since the
    lateral column of V̄ multiplies it (docs/lateral.md).

    The derivatives come from the periodic Riccati equation (21) itself,
    Ṙ = −(AᵀR + RA + Θ − R Vᵀ Γ⁻¹ V R).
    """
    t = gain_table_times(design.orbit.period, n)
    R = design.riccati(t)
    A = design.system.A(t)
    V = design.system.V(t)
    used = [0, 5, 6, 7, 8] + ([10] if R.shape[1] == N_STATES_LATERAL else [])
    # Only the rows the loop reads: (AᵀR)[used] = A[:, used]ᵀ R, (RA)[used] = R[used] A.
    R_used = R[:, used, :]
    RVt = R @ np.transpose(V, (0, 2, 1))
    Rdot = -(np.transpose(A[:, :, used], (0, 2, 1)) @ R + R_used @ A + design.theta[used]
             - RVt[:, used, :] @ (design.gamma_inv[:, None] * np.transpose(RVt, (0, 2, 1))))
    return np.concatenate([R_used.reshape(n, -1), Rdot.reshape(n, -1)], axis=1)


def _reason(status: str, t: float, state: np.ndarray) -> str:
    if status == "ok":
        return "the task ran to the end"
    if status == "diverged":
        return f"the state diverged (non-finite or beyond {RUNAWAY:g}) at t = {t:.2f} s"
    if status == "flipped":
        axis = "rolled" if abs(state[3]) >= abs(state[4]) else "pitched"
        return f"the vehicle {axis} past {FLIP_LIMIT_DEG:g}° at t = {t:.2f} s"
    return f"the vehicle hit the ground before touchdown at t = {t:.2f} s"


def zeta_size(scenario: Scenario) -> int:
    """Entries of ζ: 9, or 11 with the lateral states of ``control.lateral``."""
    return N_STATES_LATERAL if scenario.control.lateral == "stabilized" else N_STATES


def platform_x(scenario: Scenario, design, t: np.ndarray) -> np.ndarray:
    """λ*(t), the plate's true position: the orbit (34) for the paper's sine, the sum of
    harmonics otherwise (the realized orbit may differ from it, docs/harmonics.md)."""
    p = scenario.platform
    if deck_motion.sea_on(scenario):             # the periodic deck plus the sea's surge
        return deck_motion.true_x(scenario, t).position
    if not plate_motion.drifts(p):
        if not p.harmonics:
            return design.orbit.position(t)
        return plate_motion.displacement(t, p.amplitude, p.period, p.phase, p.harmonics)
    return deck_motion.x_axis(p, t).position     # drifting, with or without harmonics


def platform_y(scenario: Scenario, t: np.ndarray) -> np.ndarray:
    """λ_y*(t) = A_y sin(2πt/T + ϑ_y) (+ ``harmonics_y``), the plate's true lateral
    position (zeros for A_y = 0)."""
    p = scenario.platform
    if deck_motion.sea_on(scenario):             # the periodic deck plus the sea's sway
        return deck_motion.true_y(scenario, t).position
    if plate_motion.drifts(p) or p.harmonics_y:
        return deck_motion.y_axis(p, t).position
    return p.amplitude_y * np.sin(p.omega * np.asarray(t, dtype=float) + p.phase_y)


class KernelRunner:
    """The compiled closed loop with its output buffers, for many runs of one length.

    ``design`` needs only ``orbit`` and ``gain_table`` (a :class:`~orbitland_viz.pipeline.Design`
    or anything with those two), so a sweep can ship the gain table to other processes
    without the casadi design. :meth:`run` returns views into the buffers, valid until the
    next call.
    """

    def __init__(self, n_steps: int, n_zeta: int = N_STATES) -> None:
        n = n_steps
        self.n_steps = n
        self.n_zeta = n_zeta
        self.t = np.empty(n + 1)
        self.state = np.empty((n + 1, 12))
        self.zeta = np.empty((n + 1, n_zeta))
        self.inputs = np.empty((n + 1, 4))
        self.z_ref = np.empty(n + 1)
        self.landing = np.empty((n + 1, 4))
        self.out = Outputs(self.t, self.state, self.zeta, self.inputs, self.z_ref, self.landing)

    def run(self, scenario: Scenario, design, *, stop_at_touchdown: bool = False,
            plate: PlateModel | None = None) -> tuple[str, int]:
        """Simulate; return (status, number of samples k): the outputs are ``self.*[:k]``.

        ``stop_at_touchdown`` ends the run once it has touched down and z* has reached the
        plate: the touchdown :func:`orbitland_viz.metrics.touchdown` reports is in it.
        """
        n = scenario.n_steps
        if n != self.n_steps:
            raise ValueError(f"this runner holds {self.n_steps} steps, the scenario needs {n}")
        nz = zeta_size(scenario)
        if nz != self.n_zeta:
            raise ValueError(f"this runner holds {self.n_zeta} transverse states, the scenario "
                             f"needs {nz} (control.lateral = {scenario.control.lateral!r})")
        if design.gain_table.shape[1] != 2 * nz * (6 if nz == N_STATES_LATERAL else 5):
            raise ValueError(f"the design's gain table has {design.gain_table.shape[1]} "
                             f"columns, not those of a {nz}-state design: it belongs to "
                             f"another control.lateral")
        if plate is not None and plate.enabled and plate.estimate_out.shape[0] != n + 1:
            raise ValueError(f"the plate model's estimate buffer holds "
                             f"{plate.estimate_out.shape[0]} steps, the run needs {n + 1}")
        rec = build.records(scenario, design, plate, stop_at_touchdown=stop_at_touchdown)
        self.plate = build.PAPER_PLATE if plate is None else plate
        code, last = closed_loop(np.array(scenario.initial_state.as_tuple()), rec,
                                 build.workspace(rec, nz), self.out)
        return STATUS_NAMES[code], last + 1


def simulate(scenario: Scenario, design, plate: PlateModel | None = None
             ) -> Trajectory:
    """The closed loop of (14), (22) and (28), compiled. See :mod:`orbitland_viz.loop.driver`.

    ``plate`` (from :func:`orbitland_viz.loop.build.plate_model`) flies the estimated plate
    instead of the exact start values: required with ``estimation.enabled``.
    """
    if scenario.estimation.enabled and (plate is None or not plate.enabled):
        raise ValueError("estimation.enabled needs the plate model of "
                         "orbitland_viz.loop.build.plate_model (pipeline.run builds it)")
    runner = KernelRunner(scenario.n_steps, zeta_size(scenario))
    status, k = runner.run(scenario, design, plate=plate)
    t = runner.t[:k]
    lk = runner.landing[:k]
    return Trajectory(t, runner.state[:k], runner.zeta[:k], runner.inputs[:k],
                      runner.z_ref[:k], platform_x(scenario, design, t), status,
                      _reason(status, float(t[-1]), runner.state[k - 1]),
                      lk[:, 0].copy(), lk[:, 1].copy(), lk[:, 2] > 0.5,
                      runner.plate.estimate_out[:k].copy() if runner.plate.enabled else None)


def simulate_reference(scenario: Scenario, design, *, plant: str | None = None,
                       torque_hold: bool = True) -> Trajectory:
    """The same closed loop as a readable per-step Python loop (slow; for tests).

    ``plant`` (default: ``scenario.sim.plant``): ``"model28"`` integrates (28) with classic
    RK4; ``"rigid_body"`` integrates
    the rigid-body attitude dynamics (26c) with J_b, the body torques τ_b^b being computed
    from τ̄ as in Section III. With ``torque_hold`` they are computed once per control step
    from the measured state, as a flight controller would; without it they are recomputed
    inside every RK4 stage, which makes the feedback linearization exact.
    """
    if scenario.estimation.enabled:
        raise ValueError("simulate_reference has no plate estimator: estimation.enabled runs "
                         "in the compiled loop only (simulate with loop.build.plate_model)")
    if scenario.control.disturbance_observer:
        raise ValueError("simulate_reference has no disturbance observer: "
                         "control.disturbance_observer runs in the compiled loop only")
    if scenario.control.lateral == "stabilized" and scenario.platform.harmonics_y:
        raise ValueError("simulate_reference's lateral feed-forward is the sine "
                         "A_y sin(ωt + ϑ_y) (lateral.LateralReference): "
                         "platform.harmonics_y runs in the compiled loop only")
    n = scenario.n_steps
    dt = 1.0 / scenario.sim.control_rate
    plant = scenario.sim.plant if plant is None else plant
    real = inverse_constraint.for_platform(scenario.platform)
    fns = functions(scenario.control.family) if real is None else design.fns
    plan = AltitudePlan.from_task(scenario.task)
    lock = None
    if scenario.control.landing == "phase-locked":
        task = scenario.task
        lock = landing.PhaseLock(landing.PhaseLockParams.from_scenario(scenario), dt,
                                 (task.start_altitude, task.landing_altitude,
                                  task.ramp_start, task.ramp_end), design.orbit.period)
    lateral = (LateralReference.from_scenario(scenario, fns.family)
               if scenario.control.lateral == "stabilized" else None)
    ctrl = ReferenceController(
        fns, scenario.vehicle.mass, scenario.platform.nu, np.array(scenario.gains.gamma),
        design.riccati, design.orbit, plan, schedule=scenario.control.schedule,
        altitude_feedforward=scenario.control.altitude_feedforward, lock=lock,
        lateral=lateral, realization=real)
    plant28 = plant_function()
    err = plant_errors(scenario)
    m = scenario.vehicle.mass * err.mass_scale        # the plant's (docs/robustness.md)
    inertia = np.array(scenario.vehicle.inertia)      # the controller's J_b
    inertia_plant = inertia * err.inertia_scale
    noise = noise_samples(scenario, n + 1)
    history = []                                      # true states, for the delay
    s = np.array(scenario.initial_state.as_tuple(), dtype=float)
    omega = 2 * math.pi / design.orbit.period
    ts, ss, zs, us, zr, lks = [], [], [], [], [], []
    flip = math.radians(FLIP_LIMIT_DEG)
    status, touched = "ok", False
    for k in range(n + 1):
        t = k * dt
        history.append(s)
        seen = history[max(0, k - err.delay_steps)]
        meas = seen + noise[k] if noise.shape[0] else seen
        tau, zeta = ctrl(t, meas)
        ts.append(t)
        ss.append(s.copy())
        zs.append(zeta)
        us.append(tau)
        zr.append(ctrl.last_z_ref)
        st = ctrl.last_lock
        lks.append((st.delta, st.eps, st.locked) if st is not None else (
            float(landing.phase_error(t, meas[0], meas[6], omega, design.orbit.phase)), 0.0,
            False))
        if not np.all(np.isfinite(s)):
            status = "diverged"
        elif abs(s[3]) > flip or abs(s[4]) > flip:
            status = "flipped"
        elif np.max(np.abs(s)) > RUNAWAY:
            status = "diverged"
        else:
            touched |= abs(-s[2] - scenario.task.landing_altitude) <= 0.01
            if -s[2] < 0 and not touched:
                status = "ground"
        if status != "ok" or k == n:
            break
        u_plant = tau[0] * err.thrust_scale
        air = err.wind[k] if err.wind.shape[0] else np.zeros(3)

        def drag(x, air=air):
            out = np.zeros(12)
            if err.wind.shape[0]:
                out[6:9] = -err.drag / m * (x[6:9] - air)
            return out

        if plant == "rigid_body":
            held = body_torque(meas[3:6], meas[9:12], tau[1:], inertia)

            def f(x, tau=tau, held=held, u_plant=u_plant):
                torque = held if torque_hold else body_torque(x[3:6], x[9:12], tau[1:],
                                                               inertia)
                return rigid_body_rhs(x, u_plant, torque, m, inertia_plant) + drag(x)
        else:
            def f(x, tau=tau, u_plant=u_plant):
                return np.asarray(plant28(x, np.r_[u_plant, tau[1:]], m)).ravel() + drag(x)
        k1 = f(s)
        k2 = f(s + 0.5 * dt * k1)
        k3 = f(s + 0.5 * dt * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = np.array(ts)
    state = np.array(ss)
    lk = np.array(lks, dtype=float).reshape(-1, 3)
    z_ref = plan.z_ref(t) if lock is None else np.array(zr)
    return Trajectory(t, state, np.array(zs), np.array(us), z_ref,
                      platform_x(scenario, design, t), status, _reason(status, ts[-1], ss[-1]),
                      lk[:, 0], lk[:, 1], lk[:, 2] > 0.5)
