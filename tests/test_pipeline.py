"""The two stages and their caches; the Run interface (NPZ keys of DESIGN.md)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import pipeline


def test_design_carries_orbit_system_riccati_gramian(design1):
    d = design1
    assert d.gramian_min_eig > 0
    assert d.diagnostics["max_abs_multiplier"] < 1
    assert d.diagnostics["riccati_residual"] < 1e-5
    t = np.linspace(0, 5, 7)
    assert d.A(t).shape == (7, 9, 9) and d.V(t).shape == (7, 4, 9)
    R = d.riccati(t)
    np.testing.assert_allclose(R, np.transpose(R, (0, 2, 1)), atol=1e-9 * np.abs(R).max())
    assert np.all(np.linalg.eigvalsh(R) > 0)


def test_changing_only_the_run_inputs_reuses_the_design(case1):
    # Nothing cached from earlier in this process (a test runner may run a test twice in
    # one process, as mutmut's clean run does): the new orbit below must be new.
    pipeline.clear_cache()
    ov.design(case1)
    before = pipeline.solve_count
    changes = [
        case1.replace(initial_state=ov.InitialState(x=0.1, xdot=0.2)),
        case1.replace(task=dataclasses.replace(case1.task, duration=20.0, plate_size=1.0)),
        case1.replace(noise=ov.Noise(enabled=True, seed=3)),
        case1.replace(control=ov.Control(schedule="phase", altitude_feedforward=True)),
    ]
    for s in changes:
        r = ov.run(s)
        assert r.timings["design_cached"] is True
    assert pipeline.solve_count == before
    ov.run(case1.replace(platform=ov.Platform(period=4.0123)))  # a new orbit: one solve
    assert pipeline.solve_count == before + 1


def test_design_without_cache_solves_again(case1):
    before = pipeline.solve_count
    ov.design(case1, use_cache=False)
    assert pipeline.solve_count == before + 1


def test_run_arrays_and_npz_keys(run1, tmp_path):
    arr = run1.arrays()
    n = run1.t.size
    assert n == 60001
    shapes = {"t": (n,), "state": (n, 12), "zeta": (n, 9), "inputs": (n, 4),
              "platform_x": (n,), "platform_y": (n,), "z_ref": (n,)}
    for k, shp in shapes.items():
        assert arr[k].shape == shp
    K = arr["prde_t"].size
    assert arr["prde_R"].shape == (K, 9, 9)
    assert arr["prde_t"][0] == 0 and arr["prde_t"][-1] == pytest.approx(5.0)
    path = tmp_path / "run.npz"
    run1.save_npz(path)
    with np.load(path, allow_pickle=False) as z:
        assert set(z.files) == set(shapes) | {"prde_t", "prde_R"}
        np.testing.assert_array_equal(z["state"], run1.state)
    np.testing.assert_allclose(arr["platform_x"], run1.design.orbit(run1.t)[0])
    assert not arr["platform_y"].any()            # the paper's plate moves along x only


def test_summary_is_json(run1):
    s = json.loads(json.dumps(run1.summary()))
    assert s["status"] == "ok"
    assert s["metrics"]["touchdown"]["landed"] is True
    assert set(s["timings"]) >= {"design_s", "simulate_s", "total_s"}


def test_csv_has_comments_header_and_columns(run1):
    text = run1.csv_text()
    lines = text.splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    assert comments and all(lines[i].startswith("#") for i in range(len(comments)))
    header = lines[len(comments)].split(",")
    assert header[:4] == ["t", "x", "y", "z"] and len(header) == 1 + 12 + 9 + 4 + 3
    assert header[-3:] == ["platform_x", "platform_y", "z_ref"]
    row = [float(v) for v in lines[len(comments) + 1001].split(",")]
    assert row[0] == pytest.approx(run1.t[1000])
    assert row[1] == pytest.approx(run1.state[1000, 0], rel=1e-8)


def test_unstabilizable_design_raises_design_error(case1):
    # A vanishing amplitude makes (17) uncontrollable: the Gramian (42) is singular.
    s = case1.replace(platform=ov.Platform(amplitude=1e-12))
    with pytest.raises(ov.DesignError, match=r"not controllable|stabilizing"):
        ov.design(s)


def test_design_rejects_non_scenarios():
    with pytest.raises(ov.ScenarioError):
        ov.design({"platform": {}})


def test_phase_locked_run_carries_its_phase_arrays_and_measures_its_own_ramp(case1):
    """Held 1 m above the plate (1.75 m) until the lock, the ramp pauses; its error is
    measured on the plan as it happened."""
    s = case1.replace(control=ov.Control(landing="phase-locked", lock_hold_height=1.0),
                      initial_state=dataclasses.replace(case1.initial_state, x=-0.35,
                                                        xdot=-0.44),
                      task=dataclasses.replace(case1.task, duration=90.0))
    r = ov.run(s)
    assert r.phase_error is not None and r.phase_error.shape == r.t.shape
    assert r.locked is not None and r.lock_time is not None
    assert r.lock_time > 13.5                      # after the plan reached the hold
    # z*(t) starts moving at the plan's ramp start, and stops when the descent is over
    moving = np.flatnonzero(np.diff(r.z_ref) != 0)
    assert r.t[moving[0]] == pytest.approx(case1.task.ramp_start, abs=2e-3)
    assert r.t[moving[-1] + 1] == pytest.approx(r.lock_time + 1.0 / (1.25 / 40), abs=2e-3)
    # the ramp error is that of the last segment, from the lock to the plate
    window = (r.t >= r.lock_time + 8) & (r.t <= r.lock_time + 32)
    err = -(r.state[window, 2] - r.z_ref[window])
    assert r.metrics.ramp_altitude_error == pytest.approx(err.mean(), abs=5e-4)
    assert 0 < r.metrics.ramp_altitude_error < 0.01       # it lags above (ERRATA 8)
    assert r.metrics.touchdown is not None and abs(r.metrics.touchdown.offset_x) < 0.01


# --- realizability: a loop faster than the control rate can close ----------------------

def _weights(s: ov.Scenario, theta: float) -> ov.Scenario:
    return s.with_values("gains.theta", [theta] * 9)


def _periodic_fastest_pole(d) -> float:
    """|λ|max of A(t) − B(t) K(t) over one period, from the periodic solution itself."""
    T = d.orbit.period
    ts = np.linspace(0.0, T, 48, endpoint=False)
    A, B, K = d.system.A(ts), d.system.B(ts), d.riccati.gain(ts)
    return max(float(np.max(np.abs(np.linalg.eigvals(A[i] - B[i] @ K[i]))))
               for i in range(ts.size))


@pytest.mark.parametrize("theta", [None, 1e2, 1e4])
def test_fastest_pole_estimate_matches_the_periodic_closed_loop(case1, theta):
    s = case1 if theta is None else _weights(case1, theta)
    d = ov.design(s)
    est = d.diagnostics["fastest_pole"]
    assert est == pytest.approx(_periodic_fastest_pole(d), rel=0.02)


def test_a_loop_too_fast_for_the_control_rate_is_refused_before_the_riccati_solve(case1):
    s = _weights(case1, 1e6)                  # ~3160 rad/s against 1000 Hz
    before = pipeline.solve_count
    with pytest.raises(ov.DesignError) as err:
        ov.design(s, use_cache=False)
    assert pipeline.solve_count == before     # refused from the ~1 ms estimate
    assert err.value.path == "gains"
    msg = str(err.value)
    assert msg.startswith("gains: ") and "sim.control_rate = 1000 Hz" in msg
    assert "3162 rad/s" in msg and "3.2 times" in msg
    with pytest.raises(ov.DesignError):
        ov.run(s)


def test_the_refusal_is_justified_the_loop_really_cannot_run(case1):
    """Below the limit the same weights fly; just past it the compiled loop diverges."""
    from orbitland_viz.simulate import simulate

    s = _weights(case1, 1e5).with_values("task.duration", 5.0)      # ~1000 rad/s
    fast = s.with_values("sim.control_rate", 4000.0)                  # |λ| dt = 0.25
    d = ov.design(fast)
    pole = d.diagnostics["fastest_pole"]
    assert ov.run(fast).status == "ok"
    slow = s.with_values("sim.control_rate", 0.9 * pole / pipeline.ZOH_LIMIT)  # dt·|λ| ≈ 2.2
    # simulate() is below run()'s check: the loop itself fails (how depends on the mode).
    assert simulate(slow, d).status in {"diverged", "flipped", "ground"}
    with pytest.raises(ov.DesignError, match=r"sim\.control_rate"):
        ov.run(slow)


def test_a_cached_design_is_checked_against_the_new_control_rate(case1):
    s = _weights(case1, 1e5).with_values("task.duration", 5.0)
    fast = s.with_values("sim.control_rate", 4000.0)
    d = ov.design(fast)                        # cached; the key leaves out the rate
    slow = fast.with_values("sim.control_rate", 400.0)
    assert pipeline.design_key(slow) == d.key
    with pytest.raises(ov.DesignError, match="400 Hz"):
        ov.design(slow)
    with pytest.raises(ov.DesignError, match="400 Hz"):
        ov.run(slow, design_result=d)
    from orbitland_viz import basin
    with pytest.raises(ov.DesignError, match="400 Hz"):
        basin.sweep(slow, grid=2, workers=1, design_result=d)


def test_run_hands_the_trajectory_over_before_the_metrics(case1, monkeypatch):
    """``on_trajectory`` sees the run's own arrays before ``metrics.compute`` runs, with
    metrics still None; the returned run is the same trajectory with its metrics."""
    order = []
    real = pipeline.compute

    def compute(*args, **kwargs):
        order.append("metrics")
        return real(*args, **kwargs)

    monkeypatch.setattr(pipeline, "compute", compute)
    previews = []

    def hand(preview):
        order.append("trajectory")
        previews.append(preview)

    run = pipeline.run(case1, on_trajectory=hand)
    assert order == ["trajectory", "metrics"]
    (preview,) = previews
    assert preview.metrics is None and "metrics_s" not in preview.timings
    for name in ("t", "state", "zeta", "inputs", "platform_x", "platform_y", "z_ref"):
        assert getattr(preview, name) is getattr(run, name), name
    assert run.metrics is not None and run.metrics == pipeline.run(case1).metrics
    assert preview.scenario == run.scenario and preview.design is run.design
