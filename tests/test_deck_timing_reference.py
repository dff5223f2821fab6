"""The readable phase lock (landing.PhaseLock with a DeckTiming) against the compiled
supervisor (loop.supervisor) on a heaving deck, step by step on a scripted approach: the
timed touchdown at the crest of a periodic heave, and over a sea the hold at the clearance
until GO (docs/deck.md §2 and §7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import deck_belief, landing
from orbitland_viz.loop import build, plate_belief, supervisor
from orbitland_viz.scenario import G

GO_FROM = 40.0


def _both(predicted: bool):
    s = ov.Scenario(platform=ov.Platform(amplitude_z=0.3),
                    control=ov.Control(landing="phase-locked"), task=ov.Task(duration=60.0),
                    sim=ov.Sim(control_rate=200.0), initial_state=ov.InitialState(z=-2.5))
    deck, table = build.deck_heave(s)
    assert deck.timed and not deck.predicted
    t = np.arange(table.shape[0]) / s.sim.control_rate
    if predicted:                    # a scripted sea: GO from GO_FROM on
        deck = deck._replace(predicted=True)
        table[:, deck_belief.GO] = (t >= GO_FROM).astype(float)
    p, task = s.platform, s.task
    dt = 1.0 / s.sim.control_rate
    ref = landing.PhaseLock(landing.PhaseLockParams.from_scenario(s), dt,
                            (task.start_altitude, task.landing_altitude, task.ramp_start,
                             task.ramp_end), p.period, landing.DeckTiming(table, predicted))
    lock, plan = build.phase_lock(s), build.plan(task)
    shape, series = build.shape(None)
    st, seg = supervisor.start(plan)
    w = p.omega
    out = np.empty((t.size, 6))
    for k, tk in enumerate(t):
        # the vehicle on the plate's orbit, its phase error decaying from 0.5 rad
        arg = w * tk + p.phase + 0.5 * math.exp(-tk / 4.0)
        x, xd = p.amplitude * math.sin(arg), p.amplitude * w * math.cos(arg)
        belief = plate_belief.Belief(w, p.period, p.nu, p.amplitude, w * tk + p.phase)
        st, seg, guide = supervisor.supervise(lock, plan, shape, series, deck, table, st, seg,
                                              belief, x, xd, tk, k, G)
        r = ref.step(tk, x, xd)
        out[k] = (guide.altitude, guide.altitude_rate, float(st.locked), r.altitude,
                  r.altitude_rate, float(r.locked))
    return s, t, table, out


@pytest.mark.parametrize("predicted", [False, True])
def test_the_readable_lock_times_the_touchdown_as_the_loop_does(predicted):
    s, t, table, out = _both(predicted)
    np.testing.assert_array_equal(out[:, 2], out[:, 5])            # the same lock
    np.testing.assert_allclose(out[:, 0], out[:, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], out[:, 4], rtol=0, atol=1e-12)
    task = s.task
    landed = np.flatnonzero(out[:, 3] == task.landing_altitude)
    assert landed.size, "the plan never reached the deck"
    rate = (task.start_altitude - task.landing_altitude) / (task.ramp_end - task.ramp_start)
    # the plan's entry into the touchdown band falls where the rule puts it
    band = np.flatnonzero(out[:, 3] <= task.landing_altitude + landing.TOUCHDOWN_BAND)[0]
    if predicted:       # held at the clearance until GO, then down at the plan's rate
        hold = task.landing_altitude + s.control.lock_hold_height
        held = (t > t[out[:, 5] > 0.5][0] + hold / rate) & (t < GO_FROM)
        np.testing.assert_allclose(out[held, 3], hold, atol=1e-12)
        want = GO_FROM + (s.control.lock_hold_height - landing.TOUCHDOWN_BAND) / rate
        assert abs(t[band] - want) <= 2.0 / s.sim.control_rate
    else:               # at a believed crest of the heave
        assert table[band, deck_belief.TO_CREST] < 0.02 or (
            table[band, deck_belief.TO_CREST] > s.platform.period - 0.02)
