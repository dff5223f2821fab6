"""The deck (docs/deck.md): its kinematics on every axis against closed forms and finite
differences, the heave belief (causal, converging), the loop's heave tracking and timed
touchdown, the touchdown judged against the deck, and the refusals in the user's terms."""

from __future__ import annotations

import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import deck_belief, deck_motion, metrics
from orbitland_viz.scenario import G, Platform, Scenario, ScenarioError, Task

T5 = 5.0
W5 = 2 * math.pi / T5


def _fd(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


# --- kinematics -----------------------------------------------------------------------

def test_a_still_deck_heaves_as_a_sine_in_closed_form():
    p = Platform(amplitude_z=0.3, phase_z=0.4)
    t = np.linspace(0.0, 12.0, 97)
    ax = deck_motion.heave(p, t)
    np.testing.assert_allclose(ax.position, 0.3 * np.sin(W5 * t + 0.4), atol=1e-15)
    np.testing.assert_allclose(ax.velocity, 0.3 * W5 * np.cos(W5 * t + 0.4), atol=1e-14)
    np.testing.assert_allclose(ax.acceleration, -0.3 * W5**2 * np.sin(W5 * t + 0.4),
                               atol=1e-14)


def test_a_drifting_deck_with_harmonics_scales_every_amplitude_and_differentiates():
    # the envelope e(t) = A(t)/A_λ and the phase φ(t) of plate_motion, in closed form
    p = Platform(amplitude=0.5, period_rate=0.01, amplitude_rate=0.002, amplitude_z=0.2,
                 phase_z=1.0, harmonics_z=((3, 0.02, 0.5),), harmonics=((2, 0.01, 0.3),))
    t = np.linspace(0.5, 40.0, 41)
    env = (0.5 + 0.002 * t) / 0.5
    psi = (2 * np.pi / 0.01) * np.log1p(0.01 * t / 5.0)
    want = env * (0.2 * np.sin(psi + 1.0) + 0.02 * np.sin(3 * psi + 0.5))
    ax = deck_motion.heave(p, t)
    np.testing.assert_allclose(ax.position, want, atol=1e-13)
    np.testing.assert_allclose(ax.velocity, _fd(lambda s: deck_motion.heave(p, s).position,
                                                t), atol=1e-7)
    np.testing.assert_allclose(ax.acceleration, _fd(lambda s: deck_motion.heave(p, s).velocity,
                                                    t), atol=1e-6)
    x = deck_motion.x_axis(p, t)      # x composes harmonics and drift the same way
    np.testing.assert_allclose(x.position, env * (0.5 * np.sin(psi + p.phase)
                                                  + 0.01 * np.sin(2 * psi + 0.3)), atol=1e-13)


def test_the_deck_normal_and_tilt_of_a_pure_roll_and_a_pure_pitch():
    a = 0.2
    # roll about x (right side down in the vehicle's frame, y to the right): the normal
    # leans to +y; pitch (nose up) leans it to −x
    np.testing.assert_allclose(deck_motion.normal(a, 0.0), [0.0, math.sin(a), math.cos(a)])
    np.testing.assert_allclose(deck_motion.normal(0.0, a), [-math.sin(a), 0.0, math.cos(a)])
    assert deck_motion.tilt_angle(a, 0.0) == pytest.approx(a)
    assert deck_motion.tilt_angle(0.1, 0.2) == pytest.approx(
        math.acos(math.cos(0.1) * math.cos(0.2)))


def test_a_point_of_the_tilted_deck_lies_in_its_plane_in_the_deck_frame():
    roll, pitch = 0.15, -0.1
    r = deck_motion.rotation(roll, pitch)
    on_deck = r @ np.array([0.3, -0.2, 0.0])        # a point of the deck, z down frame
    local = deck_motion.deck_frame(on_deck, roll, pitch)
    np.testing.assert_allclose(local, [0.3, -0.2, 0.0], atol=1e-15)
    # its altitude is the plane's below (x, y): surface_altitude in the up frame
    alt = deck_motion.surface_altitude(1.0, on_deck[0], on_deck[1], roll, pitch)
    assert alt == pytest.approx(1.0 - on_deck[2], abs=1e-12)


# --- the heave belief -----------------------------------------------------------------

def _heave(**kw) -> Scenario:
    plat = {"amplitude_z": 0.3, **kw.pop("platform", {})}
    return Scenario.from_dict({"platform": plat, **kw})


def test_the_nominal_belief_is_the_design_deck_and_the_crest_time_points_at_the_top():
    s = _heave(platform={"phase_z": 0.7, "period_rate": 0.01}, task={"duration": 20.0})
    tab = deck_belief.table(s)
    t = np.arange(s.n_steps + 1) / s.sim.control_rate
    # believed: the start values (no drift); the truth drifts
    np.testing.assert_allclose(tab[:, deck_belief.HEAVE], 0.3 * np.sin(W5 * t + 0.7),
                               atol=1e-14)
    np.testing.assert_allclose(tab[:, deck_belief.TRUTH],
                               deck_motion.heave(s.platform, t).position)
    # the crest: ωt + ϑ_z = π/2 (mod 2π)
    crest = t + tab[:, deck_belief.TO_CREST]
    np.testing.assert_allclose(np.sin(W5 * crest + 0.7), 1.0, atol=1e-9)
    assert np.all((tab[:, deck_belief.TO_CREST] >= 0) & (tab[:, deck_belief.TO_CREST] < T5))


def test_the_estimated_heave_is_causal_and_converges(monkeypatch):
    s = _heave(estimation={"enabled": True, "initial_amplitude_error": 0.3,
                           "initial_phase_error": 0.5}, task={"duration": 30.0})
    tab = deck_belief.table(s)
    t = np.arange(s.n_steps + 1) / s.sim.control_rate
    late = t > 20.0
    assert np.max(np.abs(tab[late, deck_belief.HEAVE] - tab[late, deck_belief.TRUTH])) < 0.02
    # causal: samples after 10 s changed, the rows up to 10 s are the same
    ys, h = deck_belief.samples(s)
    changed = ys.copy()
    changed[ys.size // 3 + 1:] += 0.5
    monkeypatch.setattr(deck_belief, "samples", lambda _s: (changed, h))
    tab2 = deck_belief.table(s)
    k = int(np.searchsorted(t, (ys.size // 3 + 1) * h)) - 1
    np.testing.assert_array_equal(tab2[:k + 1, :4], tab[:k + 1, :4])
    assert np.max(np.abs(tab2[k + 1:, 0] - tab[k + 1:, 0])) > 0.01


# --- the loop -------------------------------------------------------------------------

def test_the_vehicle_follows_the_heaving_deck_and_lands_with_the_plan_rate():
    s = _heave(task={"duration": 60.0})
    run = ov.run(s)
    assert run.ok and run.metrics.touchdown.landed, run.metrics.verdict
    t = run.t
    deck = s.task.landing_altitude + 0.3 * np.sin(W5 * t)
    # z* = −(the plan's ramp + the believed heave)
    plan = ov.control.AltitudePlan.from_task(s.task)
    np.testing.assert_allclose(run.z_ref, plan.z_ref(t) - 0.3 * np.sin(W5 * t), atol=1e-12)
    after = t > 50.0
    assert np.max(np.abs(-run.state[after, 2] - deck[after])) < 0.01
    td = run.metrics.touchdown
    rate = (s.task.start_altitude - s.task.landing_altitude) / (s.task.ramp_end
                                                               - s.task.ramp_start)
    assert td.rel_vertical_speed == pytest.approx(rate, rel=0.2)


def test_without_the_heave_feed_forward_the_vehicle_lags_the_deck(monkeypatch):
    # the feed-forward of (14) is what makes ζ = 0 follow the deck: zero it and the
    # tracking error grows by an order of magnitude
    from orbitland_viz import deck_belief as db
    s = _heave(task={"duration": 30.0, "ramp_start": 1.0, "ramp_end": 2.0})
    good = ov.run(s)
    table = db.table

    def no_rate(scn):
        tab = table(scn)
        tab[:, db.RATE] = 0.0
        tab[:, db.ACCELERATION] = 0.0
        return tab

    monkeypatch.setattr(db, "table", no_rate)
    ov.pipeline.clear_cache()
    lagging = ov.run(s)
    late = good.t > 10.0

    def err(r):
        return np.max(np.abs(r.state[late, 2] - r.z_ref[late]))

    assert err(good) < 2e-3 and err(lagging) > 5 * err(good)


def test_phase_locked_touches_down_at_a_crest_of_the_heave():
    s = _heave(control={"landing": "phase-locked"}, task={"duration": 90.0})
    run = ov.run(s)
    td = run.metrics.touchdown
    assert run.ok and td is not None and td.landed, run.metrics.verdict
    deck_rate = 0.3 * W5 * math.cos(W5 * td.time)
    # at the top of the heave the deck's vertical speed is near zero: within 10 % of its
    # peak A_z ω, and the deck is within 2 % of A_z of its highest point
    assert abs(deck_rate) < 0.1 * 0.3 * W5
    assert math.sin(W5 * td.time) > 0.98
    assert td.rel_vertical_speed < 0.1
    assert td.wait_time is not None and td.wait_time > 0.0


# --- the touchdown --------------------------------------------------------------------

def _scripted(scn: Scenario, t: np.ndarray, alt: np.ndarray, x=0.0, xd=0.0) -> metrics.Touchdown:
    state = np.zeros((t.size, 12))
    state[:, 0] = x
    state[:, 6] = xd
    state[:, 2] = -alt
    state[:, 8] = -np.gradient(alt, t)
    return metrics.touchdown(scn, t, state)


def test_the_touchdown_is_judged_against_the_deck_where_it_is():
    # a deck heaving 0.3 m, a vehicle sinking at 0.1 m/s from 1.5 m: it meets the deck
    # when 1.5 − 0.1 t = 0.75 + 0.3 sin(ωt) (solved here by bisection)
    scn = _heave(platform={"amplitude": 0.01})
    t = np.arange(0.0, 12.0, 1e-3)
    alt = 1.5 - 0.1 * t
    td = _scripted(scn, t, alt, x=scn.platform.amplitude * math.sin(scn.platform.phase))
    fine = np.arange(0.0, 12.0, 1e-6)       # the first crossing, on a grid 1000x finer
    gap = 1.5 - 0.1 * fine - 0.75 - 0.3 * np.sin(W5 * fine)
    assert td.time == pytest.approx(fine[np.argmax(gap <= 0.01)], abs=1.01e-3)
    # relative vertical speed: the vehicle's 0.1 m/s down plus the deck's rise
    assert td.rel_vertical_speed == pytest.approx(0.1 + 0.3 * W5 * math.cos(W5 * td.time),
                                                  abs=1e-3)
    assert td.deck_tilt_deg == 0.0 and td.landed


def test_a_fast_touchdown_or_a_tilted_deck_is_a_hard_landing():
    t = np.arange(0.0, 10.0, 1e-3)
    still = Scenario(platform=Platform(amplitude=0.01))
    x0 = 0.01 * math.sin(still.platform.phase)
    fast = _scripted(still, t, 1.5 - 0.6 * t, x=x0)
    assert fast.hard and not fast.landed
    assert fast.verdict.startswith("hard landing") and "task.touchdown_speed_limit" in \
        fast.verdict
    soft = _scripted(still, t, 1.5 - 0.2 * t, x=x0)
    assert soft.landed and not soft.hard
    rolled = Scenario(platform=Platform(amplitude=0.01, roll_amplitude=math.radians(8),
                                        roll_phase=math.pi / 2))
    td = _scripted(rolled, t, 1.5 - 0.2 * t, x=x0)
    # roll(t) = 8° cos(ωt); the tilt at the touchdown time
    assert td.deck_tilt_deg == pytest.approx(8.0 * abs(math.cos(W5 * td.time)), abs=1e-6)
    assert td.hard == (td.deck_tilt_deg > 5.0)
    assert "task.deck_tilt_limit" in td.verdict or not td.hard


def test_the_position_on_a_tilted_deck_is_measured_in_its_own_axes():
    # pitched by θ_d: a point 0.2 m ahead of the centre along the deck sits at
    # x = 0.2 cos θ_d in the world: in the deck's axes it is 0.2 m ahead
    q = math.radians(10.0)
    scn = Scenario(platform=Platform(amplitude=0.01, pitch_amplitude=q,
                                     pitch_phase=math.pi / 2, period=60.0),
                   task=Task(plate_size=1.0))
    t = np.arange(0.0, 0.3, 1e-3)
    lam = 0.01 * math.sin(scn.platform.phase)
    # nose up, the deck rises towards +x by tan θ_d per metre: at x = λ + 0.2 cos θ_d its
    # surface is 0.2 sin θ_d above the centre
    x = lam + 0.2 * math.cos(q)
    floor = 0.75 + 0.2 * math.sin(q)
    td = _scripted(scn, t, floor + 0.005 - 0.01 * t, x=x)
    assert td.deck_position[0] == pytest.approx(0.2, abs=1e-3)
    assert td.deck_tilt_deg == pytest.approx(10.0, abs=0.01)


# --- refusals -------------------------------------------------------------------------

def test_a_deck_that_would_go_below_the_ground_is_refused_naming_the_landing_altitude():
    with pytest.raises(ScenarioError) as err:
        _heave(platform={"amplitude_z": 0.8})
    assert err.value.path == "task.landing_altitude"
    assert "below the ground" in str(err.value) and "raise task.landing_altitude above" in \
        str(err.value)


def test_a_start_below_the_decks_crest_is_refused_naming_the_initial_state():
    with pytest.raises(ScenarioError) as err:
        _heave(platform={"amplitude_z": 0.6}, task={"landing_altitude": 1.5},
               initial_state={"z": -2.0})
    assert err.value.path == "initial_state.z" and "highest point" in str(err.value)


def test_a_heave_faster_than_the_thrust_can_follow_is_refused_in_its_terms():
    with pytest.raises(ScenarioError) as err:
        Platform(amplitude_z=0.6, period=2.0)
    assert err.value.path == "platform.amplitude_z"
    assert "lower the heave or lengthen platform.period" in str(err.value)
    assert f"{0.6 * (2 * math.pi / 2.0) ** 2:.3g} m/s²" in str(err.value)
    assert 0.6 * (2 * math.pi / 2.0) ** 2 > 0.5 * G


# --- composition ----------------------------------------------------------------------

def test_heave_estimation_the_lateral_axis_and_drift_compose_and_land():
    s = Scenario.from_dict({
        "platform": {"amplitude_z": 0.25, "phase_z": 1.0, "amplitude_y": 0.15,
                     "period_rate": 0.005, "roll_amplitude": 0.03},
        "control": {"landing": "phase-locked", "lateral": "stabilized"},
        "estimation": {"enabled": True, "initial_period_error": 0.05},
        "task": {"duration": 90.0}})
    run = ov.run(s)
    td = run.metrics.touchdown
    assert run.ok and td is not None and td.landed, run.metrics.verdict
    assert td.rel_vertical_speed < 0.25
    assert run.arrays()["platform_z"].shape == run.t.shape
    assert run.arrays()["deck_attitude"].shape == (run.t.size, 2)


def test_a_fast_subset_of_the_deck_benchmark_lands_softly_at_the_crests():
    """benchmarks/bench_deck.py's targets on a 3×3 grid (the 7×7 is the benchmark)."""
    from orbitland_viz import basin
    s = _heave(task={"duration": 90.0})
    res = basin.sweep(s, strategy="phase-locked", grid=3, workers=1, stop_at_touchdown=True)
    assert res.landed_fraction == 1.0, res.ascii()
    assert np.max(res.touchdown_sink_rate) <= 0.25
    assert np.median(res.touchdown_sink_rate) <= 0.1
    deck_rate = 0.3 * W5 * np.abs(np.cos(W5 * res.touchdown_time))
    assert np.max(deck_rate) < 0.1 * 0.3 * W5


# --- the views ------------------------------------------------------------------------

def test_the_scene_heaves_and_tilts_the_deck_and_draws_it_as_a_pad():
    import viser.transforms as vtf

    from orbitland_viz import scene_model
    q = math.radians(6.0)
    s = _heave(platform={"pitch_amplitude": q, "pitch_phase": math.pi / 2},
               task={"duration": 6.0})
    run = ov.run(s)
    idx = np.array([0, 1000, 2500, 6000])
    f = scene_model.run_frames(run, idx)
    t = run.t[idx]
    # the pad's centre: x = λ*, altitude = landing altitude + the heave
    np.testing.assert_allclose(f.platform_positions[:, 2], 0.75 + 0.3 * np.sin(W5 * t),
                               atol=1e-12)
    for k in range(idx.size):
        pitch = q * math.cos(W5 * t[k])         # sin(ψ + π/2)
        nose = vtf.SO3(np.asarray(f.platform_wxyz[k])).apply(np.array([1.0, 0.0, 0.0]))
        # nose up in the z-up view: the deck's x axis rises by the pitch
        np.testing.assert_allclose(nose, [math.cos(pitch), 0.0, math.sin(pitch)], atol=1e-12)
    nodes = {n.name: n for n in scene_model.run_nodes(run, f, 10)}
    assert nodes["/platform"].asset == "deck_pad"
    assert nodes["/platform"].params == {"plate_size": s.task.plate_size}
    still = ov.run(Scenario(task=Task(duration=1.0)))
    assert {n.name: n for n in scene_model.run_nodes(
        still, scene_model.outline_frames(still), 10)}["/platform"].asset == "platform"


def test_a_moving_deck_writes_its_arrays_to_the_npz_and_the_csv(tmp_path):
    s = _heave(platform={"roll_amplitude": 0.05}, task={"duration": 2.0})
    run = ov.run(s)
    run.save_npz(tmp_path / "r.npz")
    with np.load(tmp_path / "r.npz") as z:
        np.testing.assert_array_equal(z["platform_z"], 0.3 * np.sin(W5 * run.t))
        np.testing.assert_allclose(z["deck_attitude"][:, 0], 0.05 * np.sin(W5 * run.t),
                                   atol=1e-15)
    head = run.csv_text(comments=False).splitlines()[0].split(",")
    assert head[-3:] == ["platform_z", "deck_roll", "deck_pitch"]
    assert "platform_z" not in ov.run(Scenario(task=Task(duration=1.0))).arrays()


def test_every_vessel_of_the_catalogue_is_a_scene_asset():
    from orbitland_viz import meshes, scene_model, vessels
    assert set(meshes.SHIP_NAMES) == set(vessels.names())
    s = Scenario.from_dict({"sea": {"enabled": True, "vessel": "osv-60"}})
    assert scene_model.deck_asset(s) == "ship_osv-60"
    lo, hi = meshes.BUILDERS["ship_osv-60"](plate_size=8.0).bounds
    assert hi[0] - lo[0] == pytest.approx(vessels.get("osv-60").length, rel=0.05)


def test_the_camera_follows_the_deck_keeping_its_offset(monkeypatch):
    """SceneView.follow_deck with a stand-in client on a real viser server: each client's
    camera moves by the deck's displacement between two drawn samples, not once off."""
    import contextlib

    import viser

    from orbitland_viz.dashboard.scene import PoseTrack, SceneView

    class Camera:
        position = np.array([5.0, -3.0, 4.0])
        look_at = np.array([0.0, 0.0, 1.0])

    class Client:
        camera = Camera()

        def atomic(self):
            return contextlib.nullcontext()

    class Handle:
        position = wxyz = None

    client = Client()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    monkeypatch.setattr(server, "get_clients", lambda: {1: client})
    run = ov.run(_heave(task={"duration": 3.0}))
    view = SceneView(server)
    view.handles = {"/quadrotor": Handle(), "/platform": Handle()}
    track = PoseTrack(run)
    cam = client.camera
    view.follow_deck(True)
    view.set_pose(track, 0)
    view.set_pose(track, 1250)          # a quarter period: the deck has risen by A_z
    rise = 0.3 * math.sin(W5 * 1.25)
    dx = run.platform_x[1250] - run.platform_x[0]
    np.testing.assert_allclose(cam.look_at, [dx, 0.0, 1.0 + rise], atol=1e-12)
    np.testing.assert_allclose(cam.position - cam.look_at, [5.0, -3.0, 3.0], atol=1e-12)
    view.follow_deck(False)
    view.set_pose(track, 2500)
    np.testing.assert_allclose(cam.look_at, [dx, 0.0, 1.0 + rise], atol=1e-12)
    server.stop()


@pytest.mark.parametrize("roll_phase", [0.0, 1.5])
def test_the_loop_stops_at_the_touchdown_on_the_tilted_surface_under_the_vehicle(roll_phase):
    """A rolling, heaving deck with the vehicle 1 m to the side of its centre: the loop's
    own touchdown (stop_at_touchdown, which the basin counts) is judged on the tilted
    surface there, as metrics.touchdown judges it, so the stopped run holds the full run's
    touchdown. Judged at the centre's height (before), the loop stopped when the vehicle
    was level with the centre, up to 5 cm above the rolled-down surface under it, and the
    stopped run had no touchdown at all (roll phase 0; at 1.5 the surface rises to the
    vehicle before it is level with the centre, and both rules agree)."""
    from orbitland_viz import pipeline, simulate
    s = Scenario(platform=Platform(roll_amplitude=0.05, roll_phase=roll_phase, amplitude_z=0.3),
                 task=Task(duration=60.0, plate_size=3.0, landing_altitude=1.0),
                 initial_state=ov.InitialState(y=1.0, z=-2.5),
                 control=ov.Control(landing="phase-locked"))
    design = pipeline.design(s)
    runner = simulate.KernelRunner(s.n_steps, simulate.zeta_size(s))
    _, k = runner.run(s, design, stop_at_touchdown=True)
    stopped = metrics.touchdown(s, runner.t[:k], runner.state[:k])
    full = ov.run(s).metrics.touchdown
    assert full.landed and abs(full.offset_y) > 0.99
    assert stopped is not None and stopped.time == full.time
    assert k < s.n_steps + 1                      # it did stop


def test_levelling_the_horizontal_force_removes_the_heaves_coupling_into_x(monkeypatch):
    """Paper case 1, phase-locked, on 0.3 m of heave. Under (14) the horizontal force is
    (g − v1) tan φ, and following the heave (v1 = −λ̂̈_z) scaled it by 1 + λ̈_z/g. With the
    tilt reference tan φ* = g·νλ/(g + λ̂̈_z) (deck_heave.tilt_factor) the orbit is the still
    deck's again: from 20 s to the touchdown max|I| and max|y2| shrink more than
    a hundredfold against the same run with the plain atan(νλ) (the figures of
    docs/deck.md: 0.014 m²/s² and 2.2 mrad), and both land."""
    from orbitland_viz import presets
    from orbitland_viz.loop import build
    s = (presets.get("paper-case1").with_values("platform.amplitude_z", 0.3)
         .with_values("control.landing", "phase-locked"))

    def worst(run):
        td = run.metrics.touchdown
        assert td.landed
        m = (run.t >= 20.0) & (run.t < td.time)
        return np.max(np.abs(run.zeta[m, 0])), np.max(np.abs(run.zeta[m, 2]))

    levelled = worst(ov.run(s))
    plain_heave = build.deck_heave
    monkeypatch.setattr(build, "deck_heave",
                        lambda scn: (lambda d, t: (d._replace(level_force=False), t))(
                            *plain_heave(scn)))
    plain = worst(ov.run(s))
    assert plain[0] > 0.01 and plain[1] > 2e-3
    assert levelled[0] < plain[0] / 100 and levelled[1] < plain[1] / 100
