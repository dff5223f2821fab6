"""The compiled closed loop: a driver that runs the stages of docs/architecture.md once per
control step, under zero-order hold.

Per step: measure (:mod:`.measurement`), correct the disturbance observer
(:mod:`.observer`), believe the plate (:mod:`.plate_belief`), supervise the phase and the
plan (:mod:`.supervisor`), form ζ (9)-(11a) with (38) (:mod:`.transverse_state`) and the
lateral axis (:mod:`.lateral_axis`), read R at the schedule time and apply the modified
LQR (22)-(23) (:mod:`.modified_lqr`), add the deck's heave (:mod:`.deck_heave`), the
feedback transformation (14) (:mod:`.feedback`), record and judge the step against the
deck (:mod:`.exits`), and advance the plant (:mod:`.plant`).

It computes exactly what :class:`orbitland_viz.control.ReferenceController` and the casadi
plant compute (tests hold them together), and every capability left off computes bit for
bit what the paper's loop computes. The loop releases the GIL (``nogil``): the dashboard's
basin sweep runs it on a thread while the interactive worker and viser's event loop go on
in the same process.
"""

from __future__ import annotations

import math

import numba as nb

from . import (
    deck_heave,
    exits,
    feedback,
    lateral_axis,
    measurement,
    modified_lqr,
    observer,
    plant,
    plate_belief,
    supervisor,
)
from .attitude import trig
from .transverse_state import transverse_state


# Without numba's reference counting (``_nrt=False``): every array comes in from Python,
# so the step counts no reference. With it, the arrays handed to the inlined stages cost an
# atomic increment and decrement each: 2x slower (docs/architecture.md).
@nb.njit(cache=True, nogil=True, _nrt=False)
def closed_loop(x0, rec, work, out):
    """Simulate ``rec.task.n_steps`` control periods from the true state x0, filling the
    :class:`~orbitland_viz.loop.exits.Outputs` ``out``; return (status, last index).

    ``rec`` is a :class:`~orbitland_viz.loop.records.LoopRecords`, ``work`` its
    :class:`~orbitland_viz.loop.records.Workspace` (from
    :func:`orbitland_viz.loop.build.workspace`). ``out.zeta`` has 9 columns, or 11 with
    the lateral axis. With ``rec.task.stop_at_touchdown`` the run ends (ok) once it has
    touched down and the plan has reached the plate.
    """
    task, sensor, design, shape, plate = rec.task, rec.sensor, rec.design, rec.shape, rec.estimator
    lock, plan, ctrl, body, deck = rec.lock, rec.plan, rec.controller, rec.plant, rec.deck
    # the arrays, out of their records once (see LoopRecords)
    noise, table, series, wind, y_rows = (rec.noise, rec.table, rec.series, rec.wind,
                                          rec.lateral_rows)
    samples, periods, amplitudes, plate_rows = (rec.samples, rec.periods, rec.amplitudes,
                                                rec.plate_rows)
    tables, estimate_out, deck_table = rec.tables, rec.estimate_out, rec.deck_table
    shape_gains = rec.shape_gains
    deck_surface, y_belief = rec.deck_surface, rec.lateral_belief
    t_out, state_out, zeta_out, input_out, zref_out, landing_out = out
    dt, g, estimated = task.dt, task.g, plate.enabled
    observed = ctrl.observer.l2 > 0.0
    s, meas, zeta, v, rows, tmp_rows = (work.state, work.meas, work.zeta, work.v, work.rows,
                                        work.tmp_rows)
    ring, v_hat, d_hat, u_ring = work.ring, work.v_hat, work.d_hat, work.thrusts
    est, offsets = work.filter, work.shape_offsets
    rk = (work.rk, work.rk_state)
    for j in range(12):
        s[j] = x0[j]
    measurement.start(ring, x0)
    observer.start(x0, v_hat, d_hat, u_ring)
    sampling = plate_belief.start(plate, est, plate_rows)
    st, seg = supervisor.start(plan)
    omega0 = 2.0 * math.pi / design.period
    # The true attitude's trigonometry at the start of the step; a controller that
    # measures exactly this attitude re-uses it.
    tr = trig(s[3], s[4], s[5])
    touched = False
    status, k_last = exits.OK, task.n_steps
    for k in range(task.n_steps + 1):
        t = k * dt
        measurement.measure(sensor, noise, ring, s, k, meas)
        observer.correct(ctrl.observer, v_hat, d_hat, meas, dt)
        x, xd = meas[0], meas[6]
        belief, sampling = plate_belief.believe(design, plate, est, sampling, samples,
                                                plate_rows, estimate_out, offsets, omega0, t,
                                                dt, k, g)
        flown, belief = plate_belief.flown_shape(shape, series, belief, offsets)
        st, seg, guide = supervisor.supervise(lock, plan, flown, series, deck, deck_table, st,
                                              seg, belief, x, xd, t, k, g)
        force = deck_heave.heave_force(deck, deck_table, k, g, guide.heave_acc)
        c, f2, w_time = transverse_state(ctrl, design, lock, flown, series, estimated, belief,
                                         guide, meas, d_hat, g, zeta, deck, force)
        ts, frac = modified_lqr.schedule_time(design, lock, flown, estimated,
                                              ctrl.phase_schedule, belief, guide, x, xd, t)
        ff = lateral_axis.feed_forward(ctrl.lateral, y_rows, y_belief, k, belief.omega, ts,
                                       meas, observed, d_hat[1], zeta, force)
        if estimated:
            modified_lqr.family_rows(periods, amplitudes, tables, shape_gains, offsets,
                                     design.period, frac, belief.period, belief.amplitude,
                                     rows, tmp_rows)
        else:
            modified_lqr.gain_rows(table, ts, belief.period, rows)
        trg = tr if sensor.exact else trig(meas[3], meas[4], meas[5])
        modified_lqr.lqr_input(ctrl, rows, zeta, trg, xd, v)
        if ctrl.lateral.enabled:
            v[ctrl.lateral.index] += ff
        deck_heave.feed_forward(guide, v)
        u, t1, t2, t3 = feedback.thrust_and_torques(ctrl, flown, deck, guide.nu_p, c, f2,
                                                    w_time, x, xd, v, d_hat[2], trg, g)
        observer.predict(ctrl.observer, v_hat, d_hat, u_ring, u, v[0], ctrl.mass, trg, k, dt,
                         g)
        exits.record(t_out, state_out, zeta_out, input_out, zref_out, landing_out, k, t, s,
                     zeta, (u, t1, t2, t3), guide, st)
        floor = deck_heave.floor(deck, deck_table, deck_surface, k, task.landing_altitude,
                                 s[0], s[1])
        code, stop, touched = exits.check(task, s, u, touched, guide.altitude, floor)
        if stop:
            status, k_last = code, k
            break
        if k == task.n_steps:
            break
        tr = plant.step(body, wind, s, u, t1, t2, t3, meas, tr, k, dt, g, rk)
    return status, k_last
