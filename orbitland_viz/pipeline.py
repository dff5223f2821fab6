"""The two stages, with their caches: ``design(scenario)`` then ``run(scenario)``.

Data flows one way: Scenario → Design (constraints → transverse linearization → periodic
Riccati) → Run (controller + plant → trajectory → metrics) → views.

The design depends only on the orbit, the gains, the vehicle, the constraint family and
``control.lateral``; changing the initial state, the task, the noise, the schedule, the
plate size or the plate's lateral motion re-uses it.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import deck_motion, estimation, inverse_constraint, npz
from .constraints import ConstraintFunctions, family, functions, heave_functions, params
from .loop import build
from .metrics import Metrics, compute, estimation_errors
from .riccati import RiccatiError, solve_periodic_riccati
from .riccati import evaluation_times as riccati_evaluation_times
from .scenario import G, Gains, Scenario, ScenarioError, replace_unvalidated
from .simulate import Trajectory, gain_table, gain_table_times, platform_y, simulate
from .transverse import (
    Orbit,
    TransverseSystem,
    closed_loop_multipliers,
    controllability_gramian,
    gramian_times,
    vectorized_lateral,
    vectorized_limit,
)

DESIGN_CACHE_SIZE = 64   # the estimation's design family takes ~20 entries
#: The CSV columns of Run.platform_estimate.
ESTIMATE_NAMES = ("amplitude_est", "period_est", "phase_est")
#: The CSV columns of a deck that heaves or tilts (docs/deck.md), m and rad
DECK_NAMES = ("platform_z", "deck_roll", "deck_pitch")
#: κ2 in A(t) with ``control.kappa2 = "printed"``: the stray 1/2 of (36a)/(37b), ERRATA 6.
PRINTED_KAPPA2_SCALE = 0.5
RICCATI_RTOL = 1e-6   # the solver's estimate is ~5x cautious: the true error is ~6e-8
#: the Riccati solver's first grid; its times and its refinement's are evaluated ahead
RICCATI_N_START = 32
#: Magnus steps of the Gramian (42): it decides controllability (against 1e-12 of its
#: size) and is shown to 4 digits, and 32 steps give it to ~8e-7 relative on the paper's
#: case (its smallest eigenvalue to ~1e-5) in a third of the time of transverse's default
#: 128 (tests/test_transverse.py checks it against the ODE).
GRAMIAN_STEPS = 32
#: Rows formatted at a time by Run.write_csv: the export of MAX_STEPS samples never holds
#: the whole text (≈ 200 MB) in memory.
CSV_CHUNK_ROWS = 20_000


class DesignError(ScenarioError):
    """A configuration that passed validation but whose design stage cannot produce a
    controller; ``reason`` says why in plain words.

    It is a :class:`ScenarioError` (hence a ``ValueError``), so every configuration either
    raises ``ScenarioError`` with a field path or runs to completion with a named status.
    ``path`` names the group responsible: ``"platform"`` (the orbit makes (17)
    uncontrollable), ``"gains"`` (the Riccati equation (21) has no stabilizing solution, or
    its numerics fail), ``"vehicle.mass"`` or ``"control.family"`` (the constraints do not
    give the harmonic limit system). ``value`` holds that group's settings and
    ``str(exc)`` is ``"<path>: <reason>"``.
    """

    def __init__(self, reason: str, path: str = "gains", value: Any = None) -> None:
        ValueError.__init__(self, f"{path}: {reason}")
        self.path = path
        self.value = value
        self.allowed = reason
        self.reason = reason

    def __reduce__(self):
        return type(self), (self.reason, self.path, self.value)


@dataclass(frozen=True)
class Design:
    """Everything the controller needs, computed once per (orbit, gains, vehicle, family)."""

    key: tuple
    orbit: Orbit
    system: TransverseSystem
    fns: ConstraintFunctions
    riccati: Any               # the solver's PeriodicRiccatiSolution
    gain_table: np.ndarray     # rows of R used by (22), one period, see simulate.gain_table
    gramian: np.ndarray        # Z of (42)
    gramian_min_eig: float
    elapsed: float             # s spent designing (not counting cache hits)
    theta: np.ndarray          # Θ of (21), (9, 9), or (11, 11) with the lateral states
    gamma_inv: np.ndarray      # diagonal of Γ⁻¹, (4,)
    diagnostics: dict = field(default_factory=dict)

    def A(self, t) -> np.ndarray:
        return self.system.A(t)

    def V(self, t) -> np.ndarray:
        return self.system.V(t)


def design_key(scenario: Scenario) -> tuple:
    """What the design depends on, and nothing else.

    ``control.lateral`` selects the 9- or 11-state problem; ``gains.theta_lateral`` counts
    only with "stabilized". The plate's lateral motion does not enter the design (it is a
    feed-forward on the schedule, docs/lateral.md), so it is left out of the key. A
    platform's heave enters the design unless the deck sits in a sea (:func:`design_heave`).
    """
    lateral = scenario.control.lateral == "stabilized"
    # the drift rates are the plate's truth, not the design's (it is for the start values)
    platform = replace_unvalidated(scenario.platform, amplitude_y=0.0, phase_y=0.0,
                            period_rate=0.0, amplitude_rate=0.0)
    gains = scenario.gains if lateral else replace_unvalidated(
        scenario.gains, theta_lateral=_DEFAULT_THETA_LATERAL)
    heave = heave_enters_design(scenario)
    return (platform, gains, scenario.vehicle, scenario.control.family,
            scenario.control.lateral, scenario.control.kappa2, heave)


_DEFAULT_THETA_LATERAL = Gains().theta_lateral


_cache: OrderedDict[tuple, Design] = OrderedDict()
_cache_lock = threading.Lock()
#: How many Riccati solves this process has run; tests use it to prove cache hits.
solve_count = 0


def clear_cache() -> None:
    with _cache_lock:
        _cache.clear()


def design(scenario: Scenario, *, use_cache: bool = True) -> Design:
    """The design stage of Section II for the scenario's orbit, gains and vehicle.

    Raises :class:`DesignError` (a :class:`ScenarioError` whose path names the group
    responsible) when the constraint family does not give the harmonic limit system (33),
    when (17) is not controllable (Gramian (42) singular), when the weights would close
    the loop faster than ``sim.control_rate`` can realize (:func:`check_realizable`,
    checked before the Riccati solve and on every cache hit), or when the periodic Riccati
    equation (21) has no stabilizing periodic solution (or its numerics fail).
    """
    if not isinstance(scenario, Scenario):
        raise ScenarioError("scenario", type(scenario).__name__, "must be a Scenario")
    key = design_key(scenario)
    if use_cache:
        with _cache_lock:
            hit = _cache.get(key)
            if hit is not None:
                _cache.move_to_end(key)
        if hit is not None:
            # The cache key leaves out the control rate; the realizability check needs it.
            check_realizable(hit.diagnostics["fastest_pole"], scenario)
            return hit
    result = _design(scenario, key)
    if use_cache:
        with _cache_lock:
            _cache[key] = result
            while len(_cache) > DESIGN_CACHE_SIZE:
                _cache.popitem(last=False)
    return result


def _design(scenario: Scenario, key: tuple) -> Design:
    global solve_count
    t0 = time.perf_counter()
    plat = scenario.platform
    # platform.harmonics: the constraint from the motion itself (docs/harmonics.md)
    real = inverse_constraint.for_platform(plat)
    fam = family(scenario.control.family)
    if real is not None:
        fam = inverse_constraint.constraint_family(fam, real.tilt)
    fns = functions(fam)
    p = params(scenario.vehicle.mass, plat.nu, -scenario.task.start_altitude)
    _check_limit_system(fns, p, plat.amplitude, plat.nu, scenario, real)
    orb = (Orbit(plat.amplitude, plat.period, plat.phase) if real is None else
           inverse_constraint.RealizedOrbit(plat.amplitude, plat.period, plat.phase, real))
    lateral = scenario.control.lateral == "stabilized"
    if lateral:
        _check_lateral_terms(fns, p, plat.amplitude, plat.nu, scenario)
    printed = scenario.control.kappa2 == "printed"       # ERRATA 6, for teaching only
    heave = design_heave(scenario)
    system = TransverseSystem(fns if heave is None else heave_functions(fam), p, orb,
                              lateral=lateral, heave=heave,
                              kappa2_scale=PRINTED_KAPPA2_SCALE if printed else 1.0)
    # Every stage below evaluates (17) at times known now: one replay for all of them.
    T = system.period
    system.prefetch(gramian_times(T, GRAMIAN_STEPS), pole_nodes(plat.period),
                    *riccati_evaluation_times(plat.period, RICCATI_N_START),
                    gain_table_times(T))
    try:
        Z, zmin = controllability_gramian(system, n_steps=GRAMIAN_STEPS)
    except (ValueError, ArithmeticError) as exc:  # incl. LinAlgError, non-finite matrices
        raise DesignError(f"the controllability Gramian (42) of (17) could not be computed "
                          f"for this orbit ({type(exc).__name__}: {exc})", "platform",
                          plat) from exc
    if not zmin > 1e-12 * max(1.0, float(np.max(np.abs(Z)))):
        raise DesignError(f"the transverse linearization (17) is not controllable over one "
                          f"period: the Gramian (42) has smallest eigenvalue {zmin:.3g}",
                          "platform", plat)
    Theta = np.diag(scenario.gains.theta + (scenario.gains.theta_lateral if lateral else ()))
    Gamma = np.diag(scenario.gains.gamma)
    pole = fastest_pole_estimate(system, Theta, Gamma, plat.period)
    check_realizable(pole, scenario)
    try:
        solve_count += 1
        with np.errstate(all="ignore"):
            sol = solve_periodic_riccati(system.A, system.B, Theta, Gamma, plat.period,
                                         rtol=RICCATI_RTOL, n_start=RICCATI_N_START)
    except RiccatiError as exc:
        raise DesignError(f"the periodic Riccati equation (21) has no stabilizing periodic "
                          f"solution for these gains and this orbit: {exc}", "gains",
                          scenario.gains) from exc
    except (ValueError, ArithmeticError) as exc:  # numerics broke down (e.g. Γ⁻¹ overflow)
        raise DesignError(f"the periodic Riccati equation (21) could not be solved for these "
                          f"gains and this orbit ({type(exc).__name__}: {exc})", "gains",
                          scenario.gains) from exc
    multipliers = np.asarray(sol.multipliers)
    diag = {
        "riccati_residual": float(sol.residual),
        "riccati_periodicity": float(sol.periodicity),
        "floquet_multipliers": multipliers,
        "max_abs_multiplier": float(np.max(np.abs(multipliers))),
        "gramian_min_eig": zmin,
        "fastest_pole": pole,
        "nu": plat.nu,
        "kappa2": scenario.control.kappa2,
    }
    if printed:
        # The design solved (21) for a wrong A(t); the plant's linearization is the
        # derived one. Its loop under these gains is what the vehicle flies.
        plant = TransverseSystem(system.fns, p, orb, lateral=lateral, heave=heave)
        try:
            mu = closed_loop_multipliers(plant, sol.gain)
        except (ValueError, ArithmeticError) as exc:
            raise DesignError(f"the true loop's Floquet multipliers under the design with "
                              f"the printed κ2 could not be computed ({exc})", "control",
                              scenario.control) from exc
        diag.update(plant_floquet_multipliers=mu,
                    plant_max_abs_multiplier=float(np.max(np.abs(mu))))
    if real is not None:
        diag.update(realization=real, symmetric=real.symmetric,
                    residual_v2=real.residual_v2, residual_v=real.residual_v,
                    residual_x=real.residual_x, period_scale=real.period_scale,
                    realized_period=inverse_constraint.period_of(real.tilt))
    gamma_inv = 1.0 / np.asarray(scenario.gains.gamma)
    proto = Design(key, orb, system, fns, sol, np.empty((0, 0)), Z, zmin, 0.0, Theta,
                   gamma_inv, diag)
    with np.errstate(all="ignore"):
        table = gain_table(proto)
    if not np.all(np.isfinite(table)):
        raise DesignError("the Riccati solution R(t) of (21) is not finite for these gains "
                          "and this orbit", "gains", scenario.gains)
    elapsed = time.perf_counter() - t0
    diag["elapsed"] = elapsed
    return dataclasses.replace(proto, gain_table=table, elapsed=elapsed)


def design_heave(scenario: Scenario) -> Callable[[np.ndarray], np.ndarray] | None:
    """a(t) = λ̈_z*(t) of a deck that heaves periodically, or None: the design then solves
    (21) in the heaving deck's frame, where the vehicle that follows the heave flies the
    levelled tilt (docs/deck.md). A sea deck's heave is not periodic, so its design is the
    still deck's."""
    if not heave_enters_design(scenario):
        return None
    plat = scenario.platform
    return lambda t: deck_motion.nominal_heave(plat, t).acceleration


def heave_enters_design(scenario: Scenario) -> bool:
    """The platform heaves and the deck is not in a sea (:func:`design_heave`)."""
    return deck_motion.heaves(scenario.platform) and not deck_motion.sea_on(scenario)


#: A loop closed through a zero-order hold every dt is unstable once its fastest pole |λ|
#: exceeds 2/dt: for a single integrator x_{k+1} = (1 − λ dt) x_k. The chains of integrators
#: of (20) become unstable earlier, so this refuses only designs that cannot run.
ZOH_LIMIT = 2.0
#: nodes of the period average in :func:`fastest_pole_estimate`
POLE_NODES = 64


def pole_nodes(period: float, nodes: int = POLE_NODES) -> np.ndarray:
    """Where :func:`fastest_pole_estimate` averages A(t) and B(t): uniform over a period."""
    return np.linspace(0.0, period, nodes, endpoint=False)


def fastest_pole_estimate(system: TransverseSystem, theta: np.ndarray, gamma: np.ndarray,
                          period: float, nodes: int = POLE_NODES) -> float:
    """|λ|max of A − B K for the LQR of the period-averaged transverse system (17), rad/s.

    A(t) and B(t) of (17) vary little along the orbit, so the constant-coefficient LQR at
    their average gives the closed loop's fastest pole of the periodic design (21)-(22)
    closely (checked in the tests). Its closed-loop poles are the stable eigenvalues of the
    Hamiltonian [[A, −B Γ⁻¹ Bᵀ], [−Θ, −Aᵀ]], whose spectrum is symmetric about the
    imaginary axis, so the largest |eigenvalue| is the answer: ~0.1 ms, no CARE to solve.
    NaN when the eigenvalues are not finite (the periodic solver then says why).
    """
    ts = pole_nodes(period, nodes)
    A, B = np.mean(system.A(ts), axis=0), np.mean(system.B(ts), axis=0)
    try:
        with np.errstate(all="ignore"):
            H = np.block([[A, -B @ np.linalg.solve(gamma, B.T)], [-theta, -A.T]])
            pole = float(np.max(np.abs(np.linalg.eigvals(H))))
    except (ValueError, ArithmeticError):      # incl. LinAlgError
        return float("nan")
    return pole if np.isfinite(pole) else float("nan")


def check_realizable(pole: float, scenario: Scenario) -> None:
    """Refuse a design whose loop is too fast for ``sim.control_rate`` (:data:`ZOH_LIMIT`)."""
    rate = scenario.sim.control_rate
    if np.isfinite(pole) and pole / rate > ZOH_LIMIT:
        raise DesignError(
            f"these weights close the transverse loop at about {pole:.0f} rad/s (the fastest "
            f"pole of the LQR (22) on (17)), {pole / rate:.1f} times sim.control_rate = "
            f"{rate:g} Hz; past {ZOH_LIMIT:g} a zero-order-hold controller is unstable even "
            f"on a single integrator, so the run would diverge at once. Lower Θ, raise Γ or "
            f"raise sim.control_rate", "gains", scenario.gains)


def _check_limit_system(fns: ConstraintFunctions, p: np.ndarray, amplitude: float,
                        nu: float, scenario: Scenario,
                        real: inverse_constraint.Realization | None = None) -> None:
    """The orbit (34) assumes the limit system (3) is λ̈ + gνλ = 0 (33); check that it is.

    With harmonics (``real``) the orbit is the realized one, so the limit system must be
    λ̈ = −g tan f(λ) = −g s(λ) with the series s (docs/harmonics.md).
    """
    if real is not None:
        lam = np.linspace(real.tilt.lo, real.tilt.hi, 9)
    else:
        lam = np.linspace(-amplitude, amplitude, 9)
    out = vectorized_limit(fns)(lam.reshape(1, -1), p.reshape(-1, 1))
    alpha, beta, gamma = (o.ravel() for o in out)
    if np.any(np.abs(alpha) < 1e-9):
        raise DesignError("the constraints are not regular: α(λ) of (5a) vanishes on the "
                          "orbit", "vehicle.mass", scenario.vehicle.mass)
    ok_beta = np.max(np.abs(beta / alpha)) < 1e-9
    expected = G * nu * lam if real is None else G * real.tilt.slope(lam)[0]
    ok_gamma = np.max(np.abs(gamma / alpha - expected)) < 1e-9 * max(1.0, amplitude)
    if not (ok_beta and ok_gamma):
        raise DesignError(f"the constraint family {fns.family.name!r} does not give the "
                          f"harmonic limit system (33), so the orbit (34) does not apply",
                          "control.family", scenario.control.family)


def _check_lateral_terms(fns: ConstraintFunctions, p: np.ndarray, amplitude: float,
                         nu: float, scenario: Scenario) -> None:
    """The 11-state extension assumes the lateral acceleration (28b) under (14) vanishes on
    the constraint manifold (so ë_y does not depend on I); check it along the orbit."""
    lam = np.linspace(-amplitude, amplitude, 9)
    lamd = np.sqrt(np.maximum(G * nu * (amplitude**2 - lam**2), 0.0))
    out = vectorized_lateral(fns)(lam.reshape(1, -1), lamd.reshape(1, -1), p.reshape(-1, 1))
    f, df_dlam, df_dlamd = (o.ravel() for o in out[3:])
    if max(np.abs(f).max(), np.abs(df_dlam).max(), np.abs(df_dlamd).max()) > 1e-9:
        raise DesignError(f"the constraint family {fns.family.name!r} accelerates the vehicle "
                          f"sideways on its constraint manifold, so the lateral extension of "
                          f"(17) does not apply", "control.lateral", scenario.control.lateral)
    # The compiled loop's feed-forward reads the lever a = ∂ÿ/∂y_j at λ = 0 from the
    # family's data: it must be the AD term.
    fam = fns.family
    a_y = np.asarray(fns.lateral(0.0, 0.0, p)[0]).ravel()
    j = fam.lateral_index
    if not (1 <= j <= 3 and abs(a_y[j] - fam.lateral_sign * G) < 1e-9 * G):
        raise DesignError(f"the constraint family {fam.name!r} does not declare its lateral "
                          f"lever (lateral_index, lateral_sign) as the AD terms give it "
                          f"(∂ÿ/∂y = {np.round(a_y, 6).tolist()} at λ = 0)", "control.lateral",
                          scenario.control.lateral)


# --- the run stage -------------------------------------------------------------------------

@dataclass(frozen=True)
class Run:
    """One closed-loop simulation with its design, status, metrics and stage timings."""

    scenario: Scenario
    design: Design
    t: np.ndarray
    state: np.ndarray
    zeta: np.ndarray
    inputs: np.ndarray
    platform_x: np.ndarray
    z_ref: np.ndarray
    status: str
    reason: str
    metrics: Metrics
    timings: dict
    #: (N,) the vehicle's orbital phase − the plate's, rad (ERRATA 12); see Trajectory.
    phase_error: np.ndarray | None = None
    #: (N,) ε of the phase-locked slope ν' = ν(1 + ε); zero for ``paper``.
    slope_modulation: np.ndarray | None = None
    #: (N,) bool, phase-locked only: locked (the plan may go below the hold altitude).
    locked: np.ndarray | None = None
    #: when the phase first locked, s (None for ``paper`` or never).
    lock_time: float | None = None
    #: (N,) λ_y*(t), the plate's true lateral position (zeros when platform.amplitude_y = 0).
    platform_y: np.ndarray | None = None
    #: (N, 3) Â (m), T̂ (s), φ̂ (rad): the plate as the controller estimated it, with
    #: ``estimation.enabled`` (docs/estimation.md); None without (it then flew the exact
    #: start values).
    platform_estimate: np.ndarray | None = None
    #: the design family the loop read its gains from, with ``estimation.enabled``
    family: Any = None
    #: (N,) λ_z*(t), the deck's true heave above task.landing_altitude, m, and (N, 2) its
    #: roll and pitch, rad (docs/deck.md); zeros for the paper's plate
    platform_z: np.ndarray | None = None
    deck_attitude: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.platform_y is None:     # a Run built by hand, the paper's plate
            object.__setattr__(self, "platform_y", np.zeros_like(self.platform_x))
        if self.platform_z is None:
            object.__setattr__(self, "platform_z", np.zeros_like(self.platform_x))
        if self.deck_attitude is None:
            object.__setattr__(self, "deck_attitude", np.zeros((self.platform_x.size, 2)))

    @property
    def deck_moves(self) -> bool:
        """The deck heaves or tilts (or rides a sea): its arrays are in the NPZ and the
        CSV."""
        return deck_motion.moves(self.scenario)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def plate_truth(self) -> np.ndarray:
        """(N, 3) the true plate's A(t), T(t), φ(t) (wrapped)."""
        return estimation.truth(self.scenario, self.t)

    @property
    def plate_belief(self) -> np.ndarray:
        """(N, 3) the plate the controller flew: its estimate, or the exact start values."""
        return estimation.belief(self.scenario, self.t, self.platform_estimate)

    @property
    def plate_phase_error(self) -> np.ndarray:
        """(N,) the controller's phase of the plate − the true one, wrapped, rad."""
        return estimation.errors(self.scenario, self.t, self.plate_belief)[:, 2]

    def summary(self) -> dict:
        """Metrics, status and timings as plain JSON-able data."""
        d = self.design.diagnostics
        return {
            "status": self.status,
            "reason": self.reason,
            "metrics": _jsonable(self.metrics.to_dict()),
            "timings": self.timings,
            "design": {
                "nu": d["nu"],
                "riccati_residual": d["riccati_residual"],
                "riccati_periodicity": d["riccati_periodicity"],
                "max_abs_floquet_multiplier": d["max_abs_multiplier"],
                "gramian_min_eig": d["gramian_min_eig"],
                "kappa2": d["kappa2"],
                **({"plant_max_abs_floquet_multiplier": d["plant_max_abs_multiplier"]}
                   if "plant_max_abs_multiplier" in d else {}),
            },
            "scenario": self.scenario.to_dict(),
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """The NPZ interface of DESIGN.md."""
        sol = self.design.riccati
        return {
            "t": self.t, "state": self.state, "zeta": self.zeta, "inputs": self.inputs,
            "platform_x": self.platform_x, "platform_y": self.platform_y, "z_ref": self.z_ref,
            "prde_t": np.asarray(sol.t_grid), "prde_R": np.asarray(sol.X_grid),
            **({"platform_estimate": self.platform_estimate}
               if self.platform_estimate is not None else {}),
            **({"platform_z": self.platform_z, "deck_attitude": self.deck_attitude}
               if self.deck_moves else {}),
        }

    def save_npz(self, path: str | Path) -> None:
        """Write exactly ``path`` (numpy alone would append ``.npz`` to e.g. ``RUN.NPZ``),
        streamed one slab of ~1 MiB at a time (:mod:`.npz`).

        Only numeric arrays are stored, so the file loads with ``allow_pickle=False``.
        """
        npz.save(path, self.arrays())

    def csv_text(self, comments: bool = True) -> str:
        """One column per signal with a header; summary metrics as ``#`` lines on top."""
        buf = io.StringIO()
        self.write_csv(buf, comments)
        return buf.getvalue()

    def save_csv(self, path: str | Path, comments: bool = True) -> None:
        """Write :meth:`csv_text` to exactly ``path``, streamed (memory stays bounded)."""
        with open(path, "w", encoding="utf-8", newline="\n") as f:
            self.write_csv(f, comments)

    def write_csv(self, file: Any, comments: bool = True) -> None:
        """Write :meth:`csv_text` to an open text file, CSV_CHUNK_ROWS rows at a time."""
        from .scenario import LATERAL_NAMES, STATE_NAMES, THETA_NAMES

        if comments:
            for line in json.dumps(self.summary()["metrics"], default=str).splitlines():
                file.write(f"# metrics: {line}\n")
            file.write(f"# status: {self.status} ({self.reason})\n")
        lateral = LATERAL_NAMES if self.zeta.shape[1] > len(THETA_NAMES) else ()
        est = self.platform_estimate is not None
        deck = self.deck_moves
        cols = ["t", *STATE_NAMES, "I", *THETA_NAMES[1:], *lateral, "u", "tau_phi",
                "tau_theta", "tau_psi", "platform_x", "platform_y", "z_ref",
                *(ESTIMATE_NAMES if est else ()), *(DECK_NAMES if deck else ())]
        csv.writer(file, lineterminator="\n").writerow(cols)
        parts = [self.t[:, None], self.state, self.zeta, self.inputs, self.platform_x[:, None],
                 self.platform_y[:, None], self.z_ref[:, None],
                 *([self.platform_estimate] if est else []),
                 *([self.platform_z[:, None], self.deck_attitude] if deck else [])]
        fmt = ",".join(["%.9g"] * len(cols))     # the same text as f"{v:.9g}" per value
        for i in range(0, self.t.size, CSV_CHUNK_ROWS):
            block = np.column_stack([a[i:i + CSV_CHUNK_ROWS] for a in parts]).tolist()
            file.write("".join([fmt % tuple(row) + "\n" for row in block]))


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, complex):
        return [x.real, x.imag]
    if isinstance(x, np.floating | np.integer | np.bool_):
        return x.item()
    return x


def design_for(scenario: Scenario, design_result: Design | None = None) -> Design:
    """``design_result`` checked against this scenario, or the (cached) :func:`design` of
    ``scenario``: what the run stage and the sweeps fly with.

    A given design must be this scenario's (same :func:`design_key`: platform, gains,
    vehicle, constraint family) and realizable at its control rate; otherwise
    :class:`ScenarioError` or :class:`DesignError`.
    """
    if design_result is None:
        return design(scenario)
    if not isinstance(design_result, Design) or design_result.key != design_key(scenario):
        raise ScenarioError("design_result", type(design_result).__name__,
                            "must be the Design of this scenario's platform, gains, vehicle "
                            "and constraint family (see design(scenario))")
    check_realizable(design_result.diagnostics["fastest_pole"], scenario)
    return design_result


def run(scenario: Scenario, *, design_result: Design | None = None,
        on_trajectory: Callable[[Run], None] | None = None) -> Run:
    """Design (cached) and simulate the closed loop of Section V; compute the metrics.

    ``on_trajectory(preview)`` is called once the trajectory exists and before the
    metrics are computed, so that views which draw only the trajectory (the dashboard's
    charts) can show it meanwhile: ``preview`` holds the returned run's arrays (the same
    objects), with ``metrics`` None and no ``metrics_s`` timing yet.
    """
    if not isinstance(scenario, Scenario):
        raise ScenarioError("scenario", type(scenario).__name__, "must be a Scenario")
    t0 = time.perf_counter()
    before = solve_count
    dsg = design_for(scenario, design_result)
    family = plate = None
    if scenario.estimation.enabled:
        family = estimation.design_family(scenario, design)
        plate = build.plate_model(scenario, family, scenario.n_steps)
    t1 = time.perf_counter()
    traj: Trajectory = simulate(scenario, dsg, plate)
    t2 = time.perf_counter()
    lateral = platform_y(scenario, traj.t)
    heave = deck_motion.true_heave(scenario, traj.t).position
    attitude = deck_motion.true_attitude(scenario, traj.t)

    def made(met: Metrics | None, timings: dict) -> Run:
        return Run(scenario, dsg, traj.t, traj.state, traj.zeta, traj.inputs,
                   traj.platform_x, traj.z_ref, traj.status, traj.reason,
                   met, timings, traj.phase_error,  # type: ignore[arg-type]
                   traj.slope_modulation, traj.locked, traj.lock_time, lateral,
                   traj.platform_estimate, family, heave, attitude)

    timings = {"design_s": t1 - t0, "design_cached": solve_count == before,
               "simulate_s": t2 - t1}
    if on_trajectory is not None:
        on_trajectory(made(None, dict(timings)))
    # The stages add up to total_s: the lateral plate and the hand-off are a stage of
    # their own, so that metrics_s is the metrics' own time.
    t_h = time.perf_counter()
    timings["handoff_s"] = t_h - t2
    t2 = t_h
    met = compute(scenario, traj.t, traj.state, traj.zeta, traj.z_ref, traj.status,
                  traj.reason)
    if traj.platform_estimate is not None:
        err = estimation.errors(scenario, traj.t, traj.platform_estimate)
        td = met.touchdown.time if met.touchdown is not None else None
        met = dataclasses.replace(met, estimation=estimation_errors(err, traj.t, td))
    t3 = time.perf_counter()
    timings.update(metrics_s=t3 - t2, total_s=t3 - t0)
    return made(met, timings)
