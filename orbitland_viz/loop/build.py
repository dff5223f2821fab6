"""The one place that turns a Scenario and a Design into the loop's records
(:class:`~orbitland_viz.loop.records.LoopRecords`): nothing else in the package knows both
sides of the loop.

Every function here is plain Python, run once per simulation (sweep workers call them
with a design that carries only ``orbit`` and ``gain_table``). Values are converted to
the types the compiled loop was specialized for (floats stay floats, flags bools), so one
compiled specialization serves every strategy, schedule, plant and noise setting.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from .. import (
    deck_belief,
    deck_motion,
    dryden,
    inverse_constraint,
    landing,
    lateral_belief,
    plate_estimator,
    turning_points,
)
from ..constraints import family
from ..estimation import DesignFamily, first_guess, measurements, shape_rows
from ..plate_estimator import EstimatorParams
from ..scenario import FLIP_LIMIT_DEG, G, Scenario, Task, delay_steps, guessed_platform
from . import constraint_shape as cs
from . import series_tables, shape_sensitivity
from .constraint_shape import ConstraintShape
from .deck_heave import DeckHeave
from .exits import TOUCHDOWN_BAND, LoopTask
from .lateral_axis import LateralAxis
from .measurement import Measurement
from .observer import NO_OBSERVER, DisturbanceObserver
from .plant import Plant
from .plate_belief import DesignPlate, PlateEstimator, PlateModel
from .records import Controller, LoopRecords, Workspace
from .supervisor import PhaseLock, Plan

#: |d̂| ≤ this, m/s², in the disturbance observer: g/2, far above the drag of any wind the
#: scenario allows on a vehicle whose constraint tilts at most 30°.
OBSERVER_LIMIT = 0.5 * G


def records(scenario: Scenario, design, plate: PlateModel | None = None, *,
            stop_at_touchdown: bool = False) -> LoopRecords:
    """All the records of one run of ``scenario`` on ``design`` (which needs ``orbit`` and
    ``gain_table`` only). ``plate`` (from :func:`plate_model`) flies the estimated plate;
    None flies the design's."""
    plate = PAPER_PLATE if plate is None else plate
    noise = noise_samples(scenario, scenario.n_steps + 1)
    form, series = flown_constraint(scenario, plate)
    body, wind = plant(scenario)
    deck, deck_table = deck_heave(scenario)
    deck_surface_table = deck_surface(scenario)
    return LoopRecords(task(scenario, stop_at_touchdown), measurement(scenario, noise),
                       design_plate(scenario, design), estimator(plate, form, scenario),
                       form, phase_lock(scenario), plan(scenario.task), controller(scenario),
                       body, deck, noise, design.gain_table, series, plate.samples,
                       plate.rows, plate.periods, plate.amplitudes, plate.tables,
                       plate.shape_gains, plate.estimate_out, wind, deck_table, deck_surface_table,
                       lateral_rows(scenario), lateral_belief.table(scenario))


def flown_constraint(scenario: Scenario, plate: PlateModel) -> tuple[ConstraintShape,
                                                                   np.ndarray]:
    """The constraint the loop flies and its series: on a plate it estimates with harmonics
    along x, the guessed shape's with its sensitivities (:func:`estimated_shape`); else
    the plate's own (:func:`shape`)."""
    if plate.enabled and scenario.platform.harmonics:
        return estimated_shape(guessed_platform(scenario))
    return shape(inverse_constraint.for_platform(scenario.platform))


def workspace(rec: LoopRecords, n_zeta: int) -> Workspace:
    """The loop's working arrays for the run of ``rec`` with ``n_zeta`` transverse states:
    sized from the records (the delay ring, the gain table's rows)."""
    n_ring = rec.sensor.delay_steps + 1
    n_rows = rec.table.shape[1] // 2
    return Workspace(np.empty(12), np.empty(12), np.empty(n_zeta), np.empty(4),
                     np.empty(n_rows), np.empty(n_rows), np.empty((n_ring, 12)), np.empty(3),
                     np.empty(3), np.empty((n_ring, 2)), np.empty((4, 12)), np.empty(12),
                     np.empty(filter_size(rec.plate_rows.shape[0])), np.zeros(cs.MAX_TERMS))


def filter_size(n_harmonics: int) -> int:
    """The plate filter's array: the sine's, or with harmonics along x the larger one."""
    return (plate_estimator.harmonic_size(n_harmonics) if n_harmonics
            else plate_estimator.STATE_SIZE)


def task(scenario: Scenario, stop_at_touchdown: bool = False) -> LoopTask:
    return LoopTask(int(scenario.n_steps), 1.0 / scenario.sim.control_rate, float(G),
                    math.radians(FLIP_LIMIT_DEG), float(scenario.task.landing_altitude),
                    bool(stop_at_touchdown))


def noise_samples(scenario: Scenario, n: int) -> np.ndarray:
    """Fresh Gaussian noise for each control step, reproducible from the seed."""
    nz = scenario.noise
    if not nz.enabled:
        return np.zeros((0, 12))
    sig = np.array([nz.sigma_translational] * 3 + [nz.sigma_rotational] * 3
                   + [nz.sigma_translational] * 3 + [nz.sigma_rotational] * 3)
    out = np.random.default_rng(nz.seed).standard_normal((n, 12))
    out *= sig            # in place: at the step cap this table alone is ~58 MB
    return out


def measurement(scenario: Scenario, noise: np.ndarray) -> Measurement:
    n_delay = delay_steps(scenario.uncertainty.measurement_delay, scenario.sim.control_rate)
    return Measurement(int(n_delay), noise.shape[0] == 0 and n_delay == 0)


def design_plate(scenario: Scenario, design) -> DesignPlate:
    orb = design.orbit
    lam0, lamd0, _ = orb(0.0)
    return DesignPlate(float(orb.period), float(orb.phase), float(scenario.platform.nu),
                       float(scenario.platform.amplitude), float(lam0), float(lamd0))


def plate_model(scenario: Scenario, fam: DesignFamily, n_steps: int) -> PlateModel:
    """The plate the controller estimates (``estimation.enabled``, docs/estimation.md): the
    sensor's samples, the filter's first guess and tuning, and the design family."""
    samples, h = measurements(scenario)
    a0, t0, ph0 = first_guess(scenario)
    prm = EstimatorParams.from_noise(scenario.estimation.measurement_noise, t0)
    p = scenario.platform
    rows = shape_rows(p.harmonics, p.amplitude, p.phase, scenario)
    return PlateModel(True, samples, h, prm.r, prm.q_ab, prm.q_w, a0, 2 * math.pi / t0, ph0,
                      fam.periods, fam.amplitudes, fam.tables,
                      np.full((n_steps + 1, 3), np.nan), rows,
                      np.ascontiguousarray(fam.shape_tables, dtype=float))


def disabled_plate_model() -> PlateModel:
    """The paper's controller: no samples, no family (typed empty arrays for numba)."""
    return PlateModel(False, np.zeros(0), 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, np.ones(1),
                      np.ones(1), np.zeros((1, 1, 1, 1)), np.zeros((0, 3)))


PAPER_PLATE = disabled_plate_model()   # read-only, shared


def estimator(plate: PlateModel, form: ConstraintShape | None = None,
              scenario: Scenario | None = None) -> PlateEstimator:
    """The numbers of ``plate`` as the loop reads them; with harmonics along x, the
    fundamental's phase at the minimum of ``form`` (the constraint of ``scenario``)."""
    m = int(plate.rows.shape[0]) if plate.enabled else 0
    phase_min = shape_gain = 0.0
    if m and form is not None and form.general:
        phase_min = float(scenario.platform.phase + scenario.platform.omega * form.t_min)
        shape_gain = 1.0 / (scenario.sim.control_rate * plate_estimator.SHAPE_SMOOTHING
                            * scenario.platform.period)
    return PlateEstimator(bool(plate.enabled), float(plate.sample_period), float(plate.r),
                          float(plate.q_ab), float(plate.q_w), float(plate.amplitude0),
                          float(plate.omega0), float(plate.phase0), m, phase_min,
                          float(plate.periods[0]),
                          float(plate.periods[-1]), float(plate.amplitudes[0]),
                          float(plate.amplitudes[-1]), min(shape_gain, 1.0))


def shape(real: inverse_constraint.Realization | None
          ) -> tuple[ConstraintShape, np.ndarray]:
    """The constraint of a general plate motion and its series (rows
    :data:`~orbitland_viz.loop.constraint_shape.S` …, then their tables); ``general =
    False`` for None: the paper's closed forms. Cached per realization (the tables take
    0.1-0.2 s): the loop only reads the array."""
    if real is None:
        return _PAPER_SHAPE, np.zeros((7, 1))
    return _general_shape(real)


@functools.lru_cache(maxsize=32)
def _general_shape(real: inverse_constraint.Realization
                   ) -> tuple[ConstraintShape, np.ndarray]:
    t = real.tilt
    rows = shape_sensitivity.constraint_rows(real)
    # the loop reads the rows through piecewise tables (series_tables), O(1) per step
    xt, edges, _ = series_tables.tabulate(series_tables.chebyshev_rows(rows[:cs.X_ROWS]),
                                          series_tables.chebyshev_edges,
                                          series_tables.chebyshev_floors(rows[:cs.X_ROWS]))
    at_, _, _ = series_tables.tabulate(series_tables.sine_rows(rows[cs.TAU:]),
                                       series_tables.uniform_edges(-math.pi, math.pi))
    nx, na, width = xt.shape[1], at_.shape[1], series_tables.DEGREE + 1
    series = np.zeros((7 + nx + na, max(max(r.size for r in rows), cs.X_ROWS * width + 2)))
    for i, r in enumerate(rows):
        series[i, :r.size] = r
    xrows = series[7:7 + nx]
    _lay_out(xt, at_, xrows, series[7 + nx:])
    xrows[:, cs.X_ROWS * width] = (0.5 * (edges[:-1] + edges[1:]))[::-1]
    xrows[:, cs.X_ROWS * width + 1] = (2.0 / np.diff(edges))[::-1]
    return (ConstraintShape(True, float(t.centre), float(t.radius),
                            tuple(int(r.size) for r in rows), float(real.tau_rate),
                            float(real.t_min), float(t.nu0), float(t.blend),
                            x_row0=7, x_panels=int(nx), angle_row0=7 + int(nx),
                            angle_panels=int(na)), series)


def _lay_out(xt: np.ndarray, at_: np.ndarray, xrows: np.ndarray, arows: np.ndarray) -> None:
    """The tables into the series array's rows: the x table (rows, panels, DEGREE + 1) at
    column X_ROWS·m + row (panel j of the table is the j-th from u = 1 down: at() finds it
    from arccos u; the panel's centre and 2/width follow, written by the caller), the angle
    table with TAU's m-th coefficient, then THETA's."""
    nx, width = xt.shape[1], series_tables.DEGREE + 1
    xrows[:, :cs.X_ROWS * width] = xt.transpose(1, 2, 0).reshape(nx, -1)[::-1]
    arows[:, :2 * width] = at_.transpose(1, 0, 2).reshape(at_.shape[1], -1)


def estimated_shape(platform) -> tuple[ConstraintShape, np.ndarray]:
    """The constraint of ``platform`` (the guessed plate, scenario.guessed_platform) with
    the sensitivities to its shape after its tables, so that the loop flies the shape its
    filter estimates (:mod:`~orbitland_viz.loop.shape_sensitivity`): block j of
    ``x_panels + angle_panels + 1`` rows from ``sens_row0`` holds ∂/∂c_j of the x table (no
    panel columns: the base's panels), of the angle table, and of the scalars."""
    return _estimated_shape(float(platform.amplitude), float(platform.period),
                            float(platform.phase), tuple(platform.harmonics))


@functools.lru_cache(maxsize=8)
def _estimated_shape(amplitude: float, period: float, phase: float, harmonics: tuple
                     ) -> tuple[ConstraintShape, np.ndarray]:
    form, base = _general_shape(inverse_constraint.realize_cached(amplitude, period, phase,
                                                                  harmonics))
    nx, na = form.x_panels, form.angle_panels
    sens = shape_sensitivity.sensitivities(
        amplitude, period, phase, harmonics, series_tables.chebyshev_edges(nx),
        series_tables.uniform_edges(-math.pi, math.pi)(na))
    block = nx + na + 1
    series = np.zeros((base.shape[0] + block * len(sens), base.shape[1]))
    series[:base.shape[0]] = base
    for j, d in enumerate(sens):
        r0 = base.shape[0] + j * block
        _lay_out(d.x, d.angle, series[r0:r0 + nx], series[r0 + nx:r0 + nx + na])
        series[r0 + nx + na, :cs.SCALARS] = d.scalars
    return form._replace(terms=len(sens), sens_row0=int(base.shape[0])), series


_PAPER_SHAPE = ConstraintShape(False, 0.0, 1.0, (1, 1, 1, 1, 1, 1, 1), 0.0, 0.0, 0.0, 1.0)


#: With flattened turning points (sharpness κ < 1, :func:`turning_points.sharpness`) the
#: phase lock's ε is low-passed over up to this fraction of the plate's period (at the
#: flattest accepted κ) instead of ``landing.EPS_FILTER_TIME`` (docs/harmonics.md §6).
ORBIT_EPS_FILTER = 0.5
#: On such a plate the pull-in follows δ continuously and wraps it only past ±(π + this),
#: rad (:func:`~orbitland_viz.loop.supervisor.pull_error`): twice the ±20° swing of δ
#: within the period half a period out of phase, where the wrap stalled the pull-in.
ORBIT_WRAP_BAND = math.pi / 4


def shaped_orbit_lock(scenario: Scenario) -> bool:
    """``phase-locked`` on a plate that is not a pure sine (some A_k > 0). Its realized
    orbit is not isochronous, so what a sine's lock shrugs off moves the phase
    (docs/harmonics.md §6). The loop then feeds ż* forward (ẏ1 = ż − ż*, as
    ``control.altitude_feedforward``): ERRATA 8's ẏ1 = ż during the descent, through the
    periodic gain, slowed the vehicle by 5 % of the period on A_8 = 1 % of A_λ, and the
    lock never held while it descended. Following the plan without lag, the touchdown (the
    vehicle TOUCHDOWN_BAND above the plate) is then timed at the plate's minimum. A
    zero-amplitude row keeps the sine's loop."""
    return scenario.control.landing == "phase-locked" and any(
        a > 0.0 for _, a, _ in scenario.platform.harmonics)


def phase_lock(scenario: Scenario) -> PhaseLock:
    """The phase lock of ``control.landing = "phase-locked"`` (docs/phase_locked.md);
    disabled for the paper's strategy."""
    if scenario.control.landing != "phase-locked":
        return PhaseLock(False, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dt = 1.0 / scenario.sim.control_rate
    p = landing.PhaseLockParams.from_scenario(scenario)
    eps_keep = p.eps_keep(dt)
    pl = scenario.platform
    if shaped_orbit_lock(scenario):
        # flat turning points: the measured phase swings within the period with the energy
        # error there (∝ 1/|λ̈*|); passed on to ε at 0.5 s it fed energy errors back
        # into the phase (A_8 = 1 % of A_λ: ε stuck near 0.1 and the lock never held).
        # The filter goes from the sine's at κ = 1 to ORBIT_EPS_FILTER·T at the flattest
        # accepted κ; slower than needed, it damps the phase loop less (a nearly sinusoidal
        # A_2 = 1 % of A_λ at T = 8 s, κ = 0.96, at T/2: the lock overshot, one start of 9
        # did not land in 90 s)
        kappa = turning_points.sharpness(pl.amplitude, pl.period, pl.phase, pl.harmonics)
        flat = min(max((1.0 - kappa) / (1.0 - turning_points.MIN_SHARPNESS), 0.0), 1.0)
        tau = landing.EPS_FILTER_TIME + flat * max(
            ORBIT_EPS_FILTER * pl.period - landing.EPS_FILTER_TIME, 0.0)
        eps_keep = math.exp(-dt / tau)
    return PhaseLock(True, float(p.gain), float(p.eps_max), eps_keep,
                     float(p.tolerance), int(p.dwell_steps(dt)), float(p.energy_tolerance),
                     float(p.energy_bound), p.lock_keep(dt), float(p.ki_dt(dt)),
                     math.radians(landing.INTEGRAL_BAND_DEG), float(landing.INTEGRAL_LIMIT),
                     float(p.hold_altitude), float(landing.UNLOCK_FACTOR),
                     TOUCHDOWN_BAND if shaped_orbit_lock(scenario) else 0.0,
                     ORBIT_WRAP_BAND if shaped_orbit_lock(scenario) else 0.0)


def deck_heave(scenario: Scenario) -> tuple[DeckHeave, np.ndarray]:
    """The heaving deck's record and its belief table (:mod:`orbitland_viz.deck_belief`),
    or a still deck and an empty table. A deck that rolls or pitches is ``tilted``: its
    touchdown is judged on the surface table of :func:`deck_surface`."""
    table = deck_belief.table(scenario)
    heaving = table.shape[0] > 0
    c = scenario.control
    timed = heaving and c.landing == "phase-locked" and c.deck_timing == "predicted"
    sea = bool(scenario.sea.enabled)
    return (DeckHeave(heaving, timed, timed and sea, bool(deck_motion.tilting(scenario)),
                      heaving and not sea), table)


def deck_surface(scenario: Scenario) -> np.ndarray:
    """The tilted deck's plane at every step (:func:`orbitland_viz.deck_belief.surface`),
    or (0, 5)."""
    return deck_belief.surface(scenario)


def plan(t: Task) -> Plan:
    a0, a1, r0, r1 = (float(t.start_altitude), float(t.landing_altitude),
                      float(t.ramp_start), float(t.ramp_end))
    return Plan(a0, a1, r0, r1, (a1 - a0) / (r1 - r0), abs(a1 - a0) / (r1 - r0))


def lateral_axis(scenario: Scenario) -> LateralAxis:
    fam = family(scenario.control.family)
    p = scenario.platform
    return LateralAxis(scenario.control.lateral == "stabilized", int(fam.lateral_index),
                       float(fam.lateral_sign * G), float(p.amplitude_y), float(p.phase_y),
                       bool(p.harmonics_y), lateral_belief.estimated(scenario))


def lateral_rows(scenario: Scenario) -> np.ndarray:
    """(n, 3) float rows (k, A_k, ϑ_k) of ``platform.harmonics_y``."""
    return np.array(scenario.platform.harmonics_y, dtype=float).reshape(-1, 3)


def disturbance_observer(scenario: Scenario) -> DisturbanceObserver:
    """``control.disturbance_observer`` = ω_o (0: off): l1 = 2ω_o, l2 = ω_o², a double
    pole at −ω_o of the estimation error (docs/robustness.md)."""
    w = scenario.control.disturbance_observer
    if not w:
        return NO_OBSERVER
    return DisturbanceObserver(l1=2.0 * w, l2=w * w, limit=OBSERVER_LIMIT)


def controller(scenario: Scenario) -> Controller:
    fam = family(scenario.control.family)
    gamma_inv = 1.0 / np.array(scenario.gains.gamma)
    return Controller(float(scenario.vehicle.mass), tuple(float(g) for g in gamma_inv),
                      int(fam.tilt_index), tuple(float(a) for a in fam.rest_angles),
                      bool(scenario.control.altitude_feedforward)
                      or shaped_orbit_lock(scenario),
                      scenario.control.schedule == "phase", lateral_axis(scenario),
                      disturbance_observer(scenario))


class PlantErrors(NamedTuple):
    """What the plant does that the controller does not know (``scenario.uncertainty``,
    docs/robustness.md); scales 1, no wind and no delay are the paper's plant."""

    #: the plant's m, J_b and thrust over the controller's: 1 + the relative errors
    mass_scale: float
    inertia_scale: float
    thrust_scale: float
    #: c_d of the drag F = −c_d (v − w), N·s/m; 0 without wind (then ``wind`` is empty)
    drag: float
    #: (n_steps + 1, 3) the air's velocity w (mean + gusts) at each control instant, m/s
    wind: np.ndarray
    #: the controller measures the state of this many control steps ago
    delay_steps: int


def plant_errors(scenario: Scenario) -> PlantErrors:
    """The scales, the air's velocity (mean + Dryden gusts, made here, before the loop) at
    each control instant, and the delay in steps (docs/robustness.md)."""
    un = scenario.uncertainty
    n = scenario.n_steps + 1
    if un.windy:
        wind = dryden.gusts(n, 1.0 / scenario.sim.control_rate, un.wind_gust_intensity,
                            un.wind_mean, scenario.task.start_altitude, un.gust_seed)
        wind += np.asarray(un.wind_mean, dtype=float)
        drag = float(un.drag_coefficient)
    else:
        wind, drag = np.zeros((0, 3)), 0.0
    return PlantErrors(
        mass_scale=1.0 + un.mass_error, inertia_scale=1.0 + un.inertia_error,
        thrust_scale=1.0 + un.thrust_gain_error, drag=drag, wind=wind,
        delay_steps=delay_steps(un.measurement_delay, scenario.sim.control_rate))


def plant(scenario: Scenario) -> tuple[Plant, np.ndarray]:
    """The plant's record and the air's velocity at each control instant ((0, 3): none)."""
    err = plant_errors(scenario)
    m_plant = scenario.vehicle.mass * err.mass_scale
    jx, jy, jz = (float(j) for j in scenario.vehicle.inertia)
    js = err.inertia_scale
    return Plant(scenario.sim.plant == "rigid_body", float(m_plant),
                 float(err.thrust_scale), jx, jy, jz, jx * js, jy * js, jz * js,
                 float(err.drag / m_plant), err.wind.shape[0] > 0), err.wind
