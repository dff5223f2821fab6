"""Design maps over any two Scenario fields (issue 30): cells against direct design() and
run() calls, the design cache, refusals kept, the executors, the files and the CLI."""

from __future__ import annotations

import concurrent.futures as cf
import math
import threading

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import basin, maps, pipeline
from orbitland_viz.cli import main
from orbitland_viz.scenario import ScenarioError

#: T = 2 s with A_λ = 0.7 m tilts the constraint past 30°: that cell is refused.
X_AXIS = "platform.period=2:5:3"
Y_AXIS = "platform.amplitude=0.3:0.7:2"
FLOATS = ("offset", "rel_speed", "convergence_time", "time_to_land", "max_multiplier",
          "riccati_residual", "max_tilt", "max_thrust")


def _same(a: maps.MapResult, b: maps.MapResult) -> None:
    for f in ("status", "landed", "sim_status", "message", *FLOATS):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


@pytest.fixture(scope="module")
def small(case1):
    """The 3 × 2 map over (T, A_λ), serial: the reference of the other executors."""
    return maps.sweep(case1, x=X_AXIS, y=Y_AXIS, duration=50.0, workers=1)


def test_cells_match_direct_design_and_run(small):
    assert small.shape == (3, 2) and small.complete
    for i, T in enumerate(small.x.values):
        for j, A in enumerate(small.y.values):
            try:
                s = small.scenario.with_values("platform.period", float(T)).with_values(
                    "platform.amplitude", float(A))
            except ScenarioError as exc:
                assert small.status[i, j] == maps.REFUSED
                assert small.message[i, j] == str(exc) and "platform.amplitude" in str(exc)
                assert not small.landed[i, j] and math.isnan(small.max_multiplier[i, j])
                continue
            d = ov.design(s, use_cache=False)
            r = ov.run(s, design_result=d)
            td = r.metrics.touchdown
            want = (basin.DIVERGED if not r.ok else basin.NO_TOUCHDOWN if td is None
                    else basin.LANDED if td.landed else basin.MISSED)
            assert small.status[i, j] == want and small.message[i, j] == ""
            assert small.landed[i, j] == (want == basin.LANDED)
            assert small.max_multiplier[i, j] == d.diagnostics["max_abs_multiplier"]
            assert small.riccati_residual[i, j] == d.diagnostics["riccati_residual"]
            assert small.max_tilt[i, j] == math.degrees(np.abs(r.state[:, 3:5]).max())
            assert small.max_thrust[i, j] == r.inputs[:, 0].max()
            assert small.convergence_time[i, j] == r.metrics.convergence_time
            assert td is not None, "every valid cell of this map touches down"
            assert small.offset[i, j] == math.hypot(td.offset_x, td.offset_y)
            assert small.rel_speed[i, j] == td.rel_speed
            assert small.time_to_land[i, j] == td.time
    assert small.counts()["refused"] == 1 and small.counts()["landed"] >= 4
    # the three periods are three designs: A_λ enters the design too, so five in all
    assert small.designs <= 5


def test_a_field_outside_the_design_costs_no_solve_and_one_that_changes_nothing(case1):
    pipeline.clear_cache()
    # The period changes the design, the start x(0) only the run: 3 solves, not 9.
    res = maps.sweep(case1, x="platform.period=4:6:3", y="initial_state.x=-0.5:0.5:3",
                     duration=20.0, workers=1)
    assert res.designs == 3 and int(res.designed.sum(axis=1).max()) == 1
    assert len(np.unique(res.max_thrust[1])) == 3          # x(0) changes the run
    # Θ_lateral is not read by the paper's 9-state design, the seed not without noise:
    # one design, and every cell the same numbers.
    pipeline.clear_cache()
    flat = maps.sweep(case1, x="gains.theta_lateral[0]=1:100:3", y="noise.seed=0:2:3",
                      duration=20.0, workers=1)
    assert flat.designs == 1 and flat.complete
    for f in ("status", *FLOATS):
        a = flat.metric(f)
        assert np.array_equal(a, np.full_like(a, a[0, 0]), equal_nan=True), f


def test_refused_and_undesignable_cells_keep_their_messages(case1, tmp_path):
    # Θ's weight on ẏ1 at 1e6 closes the loop past what 1 kHz can realize: no design.
    res = maps.sweep(case1, x="gains.theta[5]=1:1e6:2", y="platform.amplitude=0.5:4:2",
                     duration=5.0, workers=1)
    st = res.status
    assert st[1, 0] == maps.NO_DESIGN and "gains" in res.message[1, 0]
    assert "sim.control_rate" in res.message[1, 0]
    assert np.all(st[:, 1] == maps.REFUSED)
    assert all(m.startswith("platform.amplitude = 4") for m in res.message[:, 1])
    assert st[0, 0] >= 0 and res.message[0, 0] == ""
    assert res.counts() == {"landed": 0, "missed": 0, "no touchdown": 1, "diverged": 0,
                            "no design": 1, "refused": 2}
    path = tmp_path / "MAP.NPZ"
    res.save_npz(path)
    back = maps.MapResult.load_npz(path)
    _same(back, res)
    assert back.x == res.x and back.y.text() == "platform.amplitude=0.5:4:2"
    assert back.scenario == res.scenario
    with np.load(path, allow_pickle=False) as z:       # plain arrays, no pickle
        assert z["message"].dtype.kind == "U"


def test_fields_and_axes_are_validated():
    fields = maps.numeric_fields()
    assert {"platform.period", "gains.theta[2]", "vehicle.inertia[0]",
            "initial_state.xdot"} <= set(fields)
    assert not any(f.startswith(("control.landing", "noise.enabled", "platform.harmonics"))
                   for f in fields)
    ax = maps.Axis.parse("gains.theta[2]=50:400:15")
    assert (ax.field, ax.lo, ax.hi, ax.points) == ("gains.theta[2]", 50.0, 400.0, 15)
    assert ax.values[0] == 50.0 and ax.values[-1] == 400.0 and ax.values.size == 15
    for text, match in (("platform.period", "FIELD=LO:HI:N"),
                        ("platform.period=2:x:5", "must be numbers"),
                        ("platform.period=5:2:5", "LO < HI"),
                        ("platform.period=2:5:1", r"\[2, 101\]"),
                        ("platform.period=2:5:500", r"\[2, 101\]"),
                        ("gains.theta=1:2:3", r"pick an entry, gains.theta\[0\]"),
                        ("gains.theta[9]=1:2:3", r"gains.theta\[0\] … gains.theta\[8\]"),
                        ("platform.period[0]=1:2:3", "drop the"),
                        ("control.landing=1:2:3", "not a numeric field"),
                        ("platform.nope=1:2:3", "not a numeric field")):
        with pytest.raises(ScenarioError, match=match):
            maps.Axis.parse(text)
    with pytest.raises(ScenarioError, match="another field"):
        maps.sweep(ov.Scenario(), x="platform.period=2:5:2", y="platform.period=3:4:2")
    with pytest.raises(ScenarioError, match="metric"):
        maps.MapResult.metric(None, "nope")          # type: ignore[arg-type]
    s = maps.with_fields(ov.Scenario(), {"gains.theta[2]": 123.0, "platform.period": 4.0})
    assert s.gains.theta[2] == 123.0 and s.platform.period == 4.0
    assert maps.field_value(s, "gains.theta[2]") == 123.0


def test_local_pool_threads_and_dask_give_the_serial_map(case1, small):
    pooled = maps.sweep(case1, x=X_AXIS, y=Y_AXIS, duration=50.0, workers=2, chunk_size=2)
    _same(pooled, small)
    with cf.ThreadPoolExecutor(2) as ex:
        _same(maps.sweep(case1, x=X_AXIS, y=Y_AXIS, duration=50.0, executor=ex), small)
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed is not installed (optional extra 'dask')")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dasked = maps.sweep(case1, x=X_AXIS, y=Y_AXIS, duration=50.0,
                            executor=client.get_executor(), chunk_size=1)
    _same(dasked, small)


def test_progress_and_cancel(case1):
    seen: list[tuple[int, int]] = []
    stop = threading.Event()

    def progress(done, total):
        seen.append((done, total))
        if done > 0:
            stop.set()

    res = maps.sweep(case1, x="initial_state.x=-0.5:0.5:4", y="initial_state.xdot=0:0.5:2",
                     duration=5.0, workers=1, chunk_size=2, progress=progress, cancel=stop)
    assert seen[:2] == [(0, 8), (2, 8)] and not res.complete
    assert res.counts()["not run"] == 6 and int(np.sum(res.status >= 0)) == 2


def test_picture_colours_and_marks_the_current_setting(small, tmp_path):
    assert small.save_png(tmp_path / "m.png", backend="numpy", cell=10) == "numpy"
    img = basin.read_png(tmp_path / "m.png")
    assert img.shape == (20, 30, 3)
    # the refused cell (T = 2, A = 0.7): top left, light grey
    assert tuple(img[2, 2]) == (215, 215, 215)
    # the current setting (T = 5, A = 0.5) lies on the right edge, between the two rows
    ring = np.all(img == 255, axis=2)
    ys, xs = np.nonzero(ring)
    assert abs(xs.mean() - 25) < 1.0 and abs(ys.mean() - 10) < 1.0
    by_time = small.image("time_to_land", cell=8)
    u = small.metric("time_to_land")
    for pick, colour in ((np.nanargmin, (68, 1, 84)), (np.nanargmax, (253, 231, 37))):
        i, j = np.unravel_index(pick(u), u.shape)       # the ramp's good and bad ends
        row = 0 if j == 1 else 15                       # the corner away from the ring
        assert tuple(by_time[row, 8 * i]) == colour
    assert small.save_png(tmp_path / "mpl.png", metric="offset") in ("matplotlib", "numpy")
    assert (tmp_path / "mpl.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_map(tmp_path, capsys):
    out, png = tmp_path / "map.npz", tmp_path / "map.png"
    code = main(["map", "--preset", "paper-case1", "--strategy", "phase-locked",
                 "--x", "platform.period=4:6:2", "--y", "gains.theta[2]=50:200:2",
                 "--duration", "50", "--workers", "1", "--out", str(out), "--png", str(png),
                 "--metric", "landed"])
    assert code == 0, capsys.readouterr().err
    res = maps.MapResult.load_npz(out)
    assert res.scenario.control.landing == "phase-locked" and res.shape == (2, 2)
    assert res.y.field == "gains.theta[2]" and list(res.y.values) == [50.0, 200.0]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "4 cells over platform.period × gains.theta[2]" in capsys.readouterr().out
    for argv, text in ((["--x", "gains.theta[12]=1:2:3"], "gains.theta[8]"),
                       (["--x", "platform.period"], "FIELD=LO:HI:N"),
                       (["--out", str(tmp_path / "m.txt")], "must end in .npz")):
        args = {"--x": "platform.period=4:6:2", "--out": str(out)}
        args.update(dict(zip(argv[::2], argv[1::2], strict=True)))
        code = main(["map", "--preset", "paper-case1", "--y", "platform.amplitude=0.1:1:2",
                     *[v for kv in args.items() for v in kv]])
        assert code == 2 and text in capsys.readouterr().err
