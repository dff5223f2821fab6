"""Landing from anywhere in the plane: basin maps over the lateral axes, 4-D samples,
the executors (serial, process pool, local Dask cluster), and the case-2 noise figure."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import basin
from orbitland_viz.cli import main
from orbitland_viz.scenario import ScenarioError


@pytest.fixture(scope="module")
def locked(case1):
    """Paper case 1, phase-locked, lateral stabilized, 90 s (the descent always finishes)."""
    return (case1.with_values("control.landing", "phase-locked")
            .with_values("control.lateral", "stabilized").with_values("task.duration", 90.0))


def test_lateral_map_against_individual_runs(locked):
    """--axes y,ydot: each cell is what ov.run says; stabilized lands from every start,
    ignored only from the one with no lateral error."""
    stab = basin.sweep(locked, grid=3, axes=("y", "ydot"), workers=1)
    ign = basin.sweep(locked.with_values("control.lateral", "ignored"), grid=3,
                      axes="y,ydot", workers=1)
    assert stab.axes == ign.axes == ("y", "ydot")
    assert np.all(stab.status == basin.LANDED)
    assert np.abs(stab.offset_y).max() < 2e-3
    assert ign.status[1, 1] == basin.LANDED and np.sum(ign.status == basin.LANDED) == 1
    for i, j in ((0, 2), (2, 1)):
        y0, yd0 = float(stab.x0[i]), float(stab.xdot0[j])
        for res in (stab, ign):
            s = res.scenario.replace(initial_state=dataclasses.replace(
                res.scenario.initial_state, y=y0, ydot=yd0))
            td = ov.run(s).metrics.touchdown
            assert res.status[i, j] == (basin.LANDED if td.landed else basin.MISSED)
            assert res.offset[i, j] == math.hypot(td.offset_x, td.offset_y)
            assert res.offset_y[i, j] == td.offset_y


def test_x_y_map_and_its_npz(locked, tmp_path):
    res = basin.sweep(locked, grid=3, axes=("x", "y"), workers=1, stop_at_touchdown=True)
    assert np.all(res.status == basin.LANDED)
    path = tmp_path / "xy.npz"
    res.save_npz(path)
    back = basin.BasinResult.load_npz(path)
    assert back.axes == ("x", "y")
    np.testing.assert_array_equal(back.offset_y, res.offset_y)
    # the marker sits at the scenario's own (x0, y0) = (0.46, 0)
    assert res.image(8).shape == (24, 24, 3)


@pytest.mark.parametrize("axes", ["x,x", "x,z", ("x",), "psi,x"])
def test_bad_axes_are_refused_by_name(locked, axes):
    with pytest.raises(ScenarioError, match="axes"):
        basin.sweep(locked, grid=2, axes=axes, workers=1)


def test_sample_gives_the_cells_of_the_sweep(locked):
    grid = basin.sweep(locked, grid=2, axes=("y", "xdot"), workers=1, stop_at_touchdown=True)
    starts = np.array([(y, v) for y in grid.x0 for v in grid.xdot0])
    res = basin.sample(locked, starts, ("y", "xdot"), workers=1, stop_at_touchdown=True)
    np.testing.assert_array_equal(res.status, grid.status.ravel())
    np.testing.assert_array_equal(res.offset, grid.offset.ravel())
    with pytest.raises(ScenarioError, match="starts"):
        basin.sample(locked, starts[:, :1], ("y", "xdot"), workers=1)


def test_4d_sample_on_a_process_pool_and_a_local_dask_cluster(locked):
    """The 4-D box (x0, y0, ẋ0, ẏ0 ∈ [−1, 1]) on the executors basin takes: the same
    outcomes, start for start. The full 625-start figure is benchmarks/bench_lateral.py."""
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed is not installed (optional extra 'dask')")
    box = {"x": (-1, 1), "y": (-1, 1), "xdot": (-1, 1), "ydot": (-1, 1)}
    starts = basin.box_starts(8, box, seed=3)
    serial = basin.sample(locked, starts, tuple(box), workers=1, stop_at_touchdown=True)
    pooled = basin.sample(locked, starts, tuple(box), workers=2, stop_at_touchdown=True)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dasked = basin.sample(locked, starts, tuple(box), executor=client.get_executor(),
                              chunk_size=2, stop_at_touchdown=True)
    for res in (pooled, dasked):
        np.testing.assert_array_equal(res.status, serial.status)
        np.testing.assert_array_equal(res.offset, serial.offset)
    assert serial.landed_fraction == 1.0 and serial.median_offset < 0.01


def test_cli_basin_lateral_axes(tmp_path, capsys):
    out = tmp_path / "b.npz"
    assert main(["basin", "--preset", "paper-case1", "--strategy", "phase-locked",
                 "--lateral", "stabilized", "--axes", "y,ydot", "--grid", "2",
                 "--duration", "90", "--workers", "1", "--stop-at-touchdown",
                 "--out", str(out)]) == 0
    assert "landed 4 (100.0%)" in capsys.readouterr().out
    back = basin.BasinResult.load_npz(out)
    assert back.axes == ("y", "ydot") and back.scenario.control.lateral == "stabilized"
    assert main(["basin", "--preset", "paper-case1", "--axes", "y,theta", "--out",
                 str(tmp_path / "c.npz")]) == 2


@pytest.mark.parametrize("strategy", ["paper", "phase-locked"])
def test_case2_noise_offsets_seeds_0_to_19(case2, strategy):
    """Issue 12 §4: stabilized, seeds 0-19: median |offset_y| ≤ 5 mm, max ≤ 2 cm, and x no
    worse than the paper's ignored lateral axis on the same seeds."""
    base = case2.with_values("control.landing", strategy)
    off = {"ignored": [], "stabilized": []}
    for seed in range(20):
        for lateral in off:
            td = ov.run(base.with_values("noise.seed", seed)
                        .with_values("control.lateral", lateral)).metrics.touchdown
            off[lateral].append((abs(td.offset_x), abs(td.offset_y)))
    ign, stab = np.array(off["ignored"]), np.array(off["stabilized"])
    print(f"\n{strategy}: |offset_y| median/max ignored {1e3 * np.median(ign[:, 1]):.2f}/"
          f"{1e3 * ign[:, 1].max():.2f} mm, stabilized {1e3 * np.median(stab[:, 1]):.2f}/"
          f"{1e3 * stab[:, 1].max():.2f} mm; |offset_x| median/max ignored "
          f"{1e3 * np.median(ign[:, 0]):.2f}/{1e3 * ign[:, 0].max():.2f} mm, stabilized "
          f"{1e3 * np.median(stab[:, 0]):.2f}/{1e3 * stab[:, 0].max():.2f} mm")
    assert np.median(stab[:, 1]) <= 5e-3 and stab[:, 1].max() <= 2e-2
    assert np.median(ign[:, 1]) > 2e-2          # the noise does drift the ignored y
    # x no worse: the medians and maxima within 10 % (or 0.5 mm) of the ignored ones
    for f in (np.median, np.max):
        assert f(stab[:, 0]) <= max(1.1 * f(ign[:, 0]), f(ign[:, 0]) + 5e-4)
