"""Landing-basin sweeps (issue 7): counts against single runs, executors, files, the CLI."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import threading

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import basin
from orbitland_viz.cli import main
from orbitland_viz.scenario import ScenarioError

FIELDS = ("status", "offset", "offset_x", "touchdown_time", "lock_time", "sim_status",
          "nonfinite", "touchdown_phase_error", "touchdown_rel_speed", "touchdown_locked",
          "max_tilt", "max_modulation")


def _same_map(a: basin.BasinResult, b: basin.BasinResult) -> None:
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    np.testing.assert_array_equal(a.x0, b.x0)
    np.testing.assert_array_equal(a.xdot0, b.xdot0)


@pytest.fixture(scope="module")
def small(case1, design1):
    """A 4×4 phase-locked map, serial: the reference for the executor paths."""
    return basin.sweep(case1, strategy="phase-locked", grid=4, duration=60.0, workers=1,
                       design_result=design1)


@pytest.mark.parametrize("strategy", ["paper", "phase-locked"])
def test_counts_match_individual_runs(case1, design1, strategy):
    res = basin.sweep(case1, strategy=strategy, grid=3, duration=60.0, workers=1)
    assert res.complete and res.n_starts == 9 and res.strategy == strategy
    for i, x0 in enumerate(res.x0):
        for j, v0 in enumerate(res.xdot0):
            s = res.scenario.replace(initial_state=dataclasses.replace(
                res.scenario.initial_state, x=float(x0), xdot=float(v0)))
            r = ov.run(s, design_result=design1)
            td = r.metrics.touchdown
            want = (basin.DIVERGED if not r.ok else basin.NO_TOUCHDOWN if td is None
                    else basin.LANDED if td.landed else basin.MISSED)
            assert res.status[i, j] == want, (x0, v0, r.status, td)
            if r.ok and td is not None:
                assert res.offset[i, j] == math.hypot(td.offset_x, td.offset_y)
                assert res.touchdown_time[i, j] == td.time
                assert res.touchdown_phase_error[i, j] == td.phase_error_deg
                assert res.touchdown_rel_speed[i, j] == td.rel_speed
                k = int(np.searchsorted(r.t, td.time))
                assert res.touchdown_locked[i, j] == (r.locked is not None and r.locked[k])
            else:
                assert math.isnan(res.offset[i, j]) and not res.touchdown_locked[i, j]
            assert basin.SIM_STATUS[res.sim_status[i, j]] == r.status
            lock = math.nan if r.lock_time is None else r.lock_time
            np.testing.assert_equal(res.lock_time[i, j], lock)
            assert res.max_tilt[i, j] == pytest.approx(np.degrees(np.abs(r.state[:, 3:5]).max()))
            assert res.max_modulation[i, j] == np.abs(r.slope_modulation).max()
    c = res.counts()
    assert sum(c.values()) == 9
    assert c["landed"] == int(np.sum(res.status == basin.LANDED))


def test_paper_diverges_where_phase_locked_lands_on_a_7x7_grid(case1, design1):
    """The issue's motivation, measured on its 7×7 grid (90 s, so the descent finishes)."""
    paper = basin.sweep(case1, strategy="paper", grid=7, duration=90.0, workers=1,
                        design_result=design1)
    locked = basin.sweep(case1, strategy="phase-locked", grid=7, duration=90.0, workers=1,
                         design_result=design1)
    assert paper.landed_fraction < 0.4 and paper.counts()["diverged"] >= 15
    assert locked.landed_fraction >= 0.95 and locked.counts()["diverged"] == 0
    assert locked.median_offset < 0.01 and locked.nan_runs == 0
    assert np.all(~np.isnan(locked.lock_time))              # every start locked


def test_process_pool_gives_the_serial_map(case1, design1, small):
    pooled = basin.sweep(case1, strategy="phase-locked", grid=4, duration=60.0, workers=2,
                         design_result=design1)
    _same_map(pooled, small)


def test_any_executor_gives_the_serial_map(case1, design1, small):
    with cf.ThreadPoolExecutor(max_workers=3) as ex:       # threads share the module
        threaded = basin.sweep(case1, strategy="phase-locked", grid=4, duration=60.0,
                               executor=ex, chunk_size=3, design_result=design1)
        assert not ex._shutdown                              # the caller's to close
    _same_map(threaded, small)


def test_dask_executor_gives_the_serial_map(case1, design1, small):
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed is not installed (optional extra 'dask')")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = basin.sweep(case1, strategy="phase-locked", grid=4, duration=60.0,
                          executor=client.get_executor(), chunk_size=4,
                          design_result=design1)
    _same_map(res, small)


@pytest.mark.parametrize("workers", [1, 2])
def test_progress_and_cancel(case1, design1, workers):
    seen: list[tuple[int, int]] = []
    stop = threading.Event()

    def progress(done, total):
        seen.append((done, total))
        if done > 0:
            stop.set()                           # cancel after the first chunk

    res = basin.sweep(case1, strategy="paper", grid=6, duration=10.0, workers=workers,
                      chunk_size=2, progress=progress, cancel=stop, design_result=design1)
    assert seen[0] == (0, 36)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert not res.complete
    c = res.counts()
    assert 0 < c["not run"] < 36 and sum(c.values()) == 36
    assert "cancelled" in res.summary_line()
    done = res.status != basin.NOT_RUN
    assert np.all(res.sim_status[done] >= 0) and np.all(res.sim_status[~done] == -1)
    # a callable works as well as an Event; full progress when nothing cancels
    seen.clear()
    full = basin.sweep(case1, strategy="paper", grid=3, duration=10.0, workers=1,
                       progress=progress, cancel=lambda: False, design_result=design1)
    assert full.complete and seen[-1] == (9, 9)


def test_stop_at_touchdown_keeps_the_phase_locked_map(case1, design1, small):
    fast = basin.sweep(case1, strategy="phase-locked", grid=4, duration=60.0, workers=1,
                       stop_at_touchdown=True, design_result=design1)
    np.testing.assert_array_equal(fast.status, small.status)
    np.testing.assert_array_equal(fast.offset, small.offset)


def test_npz_round_trip(small, tmp_path):
    path = tmp_path / "b.npz"
    small.save_npz(path)
    back = basin.BasinResult.load_npz(path)
    _same_map(back, small)
    assert back.scenario == small.scenario and back.complete
    with np.load(path) as z:
        names = list(z["status_names"])
        assert names == ["landed", "missed", "diverged", "no touchdown"]
        assert [names.index(basin.STATUS_NAMES[c]) for c in basin.OUTCOMES] == \
            list(basin.OUTCOMES)                            # index = status code


def test_npz_written_before_issue_18_still_loads(small, tmp_path):
    """An older map: ``descent_start`` for the lock time, no touchdown columns."""
    old = {k: v for k, v in small.arrays().items() if k not in (
        "lock_time", "touchdown_phase_error", "touchdown_rel_speed", "touchdown_locked",
        "max_tilt", "max_modulation")}
    old["descent_start"] = small.lock_time
    np.savez(tmp_path / "old.npz", **old)
    back = basin.BasinResult.load_npz(tmp_path / "old.npz")
    np.testing.assert_array_equal(back.lock_time, small.lock_time)
    np.testing.assert_array_equal(back.status, small.status)
    assert back.max_tilt is None


def test_png_heat_map_with_the_marker(small, tmp_path):
    path = tmp_path / "b.png"
    assert small.save_png(path, backend="numpy", cell=10) == "numpy"
    img = basin.read_png(path)
    np.testing.assert_array_equal(img, small.image(10))
    assert img.shape == (4 * 10, 4 * 10, 3)
    # cell (x0[i], ẋ0[j]) is at column i, row (nv − 1 − j); its centre has its colour
    i, j = 0, 0
    centre = img[(3 - j) * 10 + 5, i * 10 + 5]
    if small.status[i, j] == basin.MISSED:
        assert tuple(centre) == basin.COLOURS[basin.MISSED]
    # the marker (black centre) sits at the base scenario's (0.46, 0.31)
    s0 = small.scenario.initial_state
    px = (s0.x + 1) / 2 * 3 * 10 + 5
    py = (1 - s0.xdot) / 2 * 3 * 10 + 5
    assert tuple(img[int(py), int(px)]) == (0, 0, 0)


def test_png_writer_is_a_valid_png(tmp_path):
    rgb = np.random.default_rng(1).integers(0, 256, (7, 5, 3), dtype=np.uint8)
    basin.write_png(tmp_path / "r.png", rgb)
    np.testing.assert_array_equal(basin.read_png(tmp_path / "r.png"), rgb)
    with pytest.raises(ValueError):
        basin.write_png(tmp_path / "bad.png", np.zeros((3, 3)))


def test_matplotlib_heat_map_if_installed(small, tmp_path):
    pytest.importorskip("matplotlib", reason="matplotlib is not installed (extra 'figures')")
    path = tmp_path / "m.png"
    assert small.save_png(path, backend="matplotlib") == "matplotlib"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("kwargs", "path"), [
    ({"grid": 1}, "grid"), ({"grid": 102}, "grid"), ({"grid": 2.5}, "grid"),
    ({"grid": True}, "grid"), ({"grid": (3, 0)}, "grid"),
    ({"x_range": (1, -1)}, "x_range"), ({"xdot_range": (0, math.nan)}, "xdot_range"),
    ({"x_range": "ab"}, "x_range"), ({"x_range": (-200, 0)}, "initial_state.x"),
    ({"strategy": "Paper"}, "strategy"), ({"workers": 0}, "workers"),
    ({"chunk_size": 0}, "chunk_size"), ({"duration": -1.0}, "task.duration"),
])
def test_bad_arguments_are_refused_by_name(case1, kwargs, path):
    with pytest.raises(ScenarioError) as err:
        basin.sweep(case1, **kwargs)
    assert err.value.path == path


def test_cli_basin(tmp_path, capsys):
    out, png = tmp_path / "b.npz", tmp_path / "b.png"
    rc = main(["basin", "--preset", "paper-case1", "--strategy", "phase-locked", "--grid",
               "3", "--duration", "60", "--workers", "1", "--out", str(out), "--png",
               str(png)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "phase-locked: 9 starts" in text and "heat map (" in text
    assert "note:" not in text                            # 60 s is enough for phase-locked
    res = basin.BasinResult.load_npz(out)
    assert res.n_starts == 9 and res.strategy == "phase-locked"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv", [
    ["--grid", "1"], ["--grid", "x"], ["--strategy", "best"], ["--duration", "-1"],
    ["--x-range", "1", "0"], ["--workers", "0"], ["--out", "b.csv"],
    ["--png", "b.jpg"], ["--png", "{out}"], ["--out", "/no/such/folder/b.npz"],
])
def test_cli_basin_bad_input_exits_2_with_one_line(tmp_path, capsys, argv):
    out = str(tmp_path / "b.npz")
    argv = [a.replace("{out}", out) for a in argv]
    base = ["basin", "--preset", "paper-case1"]
    if "--out" not in argv:
        base += ["--out", out]
    rc = main(base + argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("orbitland: ") and err.count("\n") == 1, err
