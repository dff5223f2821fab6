"""basin.py held to hand-made maps and independent computations, fast enough for mutmut
(issue 33, docs/mutation_testing.md): the counts, quantiles, summary and text of a map
written cell by cell, its picture pixel by pixel (colours, ring), the PNG decoded by
Pillow, the argument checks by message, and small sweeps and samples against runs of
their own."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import io
import math
import threading
import zlib

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import basin
from orbitland_viz.scenario import ScenarioError

L, M, N, D, X = basin.LANDED, basin.MISSED, basin.NO_TOUCHDOWN, basin.DIVERGED, basin.NOT_RUN


def _map(status, offset=None, complete=True, **extra) -> basin.BasinResult:
    """A 3 × 2 map written by hand: x0 = (−1, 0, 1), ẋ0 = (−0.5, 0.5)."""
    status = np.array(status, dtype=np.int8)
    nan = np.full(status.shape, np.nan)
    offset = nan if offset is None else np.array(offset, float)
    cells = {"offset_x": offset, "touchdown_time": nan, "lock_time": nan,
             "sim_status": np.zeros(status.shape, np.int8),
             "nonfinite": np.zeros(status.shape, bool), **extra}
    return basin.BasinResult(ov.presets.get("paper-case1"), np.array([-1.0, 0.0, 1.0]),
                             np.array([-0.5, 0.5]), status, offset, elapsed=2.5,
                             complete=complete, **cells)


#: landed 3 (offsets 0, 0.125, 0.25 m, at 10, 30, 20 s), missed 1, no touchdown 1, diverged 1
STATUS = [[L, M], [N, L], [D, L]]
OFFSET = [[0.0, 0.3], [np.nan, 0.125], [np.nan, 0.25]]
TIMES = np.array([[10.0, 40.0], [np.nan, 30.0], [np.nan, 20.0]])


def test_a_maps_counts_fractions_and_quantiles_by_hand():
    m = _map(STATUS, OFFSET, touchdown_time=TIMES,
             nonfinite=np.array([[0, 0], [0, 0], [1, 0]], bool))
    assert m.n_starts == 6 and m.strategy == "paper"
    assert m.counts() == {"landed": 3, "missed": 1, "no touchdown": 1, "diverged": 1}
    assert list(m.counts()) == ["landed", "missed", "no touchdown", "diverged"]
    assert m.landed_fraction == 0.5 and m.median_offset == 0.125 and m.nan_runs == 1
    # every start: 10, 20, 30, ∞, ∞, ∞ (the missed one's 40 s is no landing); "higher"
    # quantiles: the 3rd and the 6th of the six sorted; over the landed: 20 s and
    # 20 + 0.95·2·(30 − 20)/2 = 29 s
    assert m.landing_times() == {"median_s": math.inf, "p95_s": math.inf,
                                 "landed_median_s": 20.0, "landed_p95_s": 29.0}
    early = _map([[L, L], [L, L], [N, N]], touchdown_time=np.array(
        [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]))
    assert early.landing_times() == {"median_s": 4.0, "p95_s": math.inf,
                                     "landed_median_s": 2.5,
                                     "landed_p95_s": pytest.approx(3.85, rel=1e-15)}
    none = _map([[N, N], [N, N], [D, M]])
    assert math.isnan(none.median_offset)
    t = none.landing_times()
    assert t["median_s"] == t["p95_s"] == math.inf
    assert math.isnan(t["landed_median_s"]) and math.isnan(t["landed_p95_s"])
    part = _map([[L, X], [X, N], [D, L]], complete=False)
    assert part.counts() == {"landed": 2, "missed": 0, "no touchdown": 1, "diverged": 1,
                             "not run": 2}


def test_a_maps_summary_line_and_text_by_hand():
    m = _map(STATUS, OFFSET, touchdown_time=TIMES)
    assert m.summary() == {
        "strategy": "paper", "starts": 6, "landed": 3, "missed": 1, "no touchdown": 1,
        "diverged": 1, "landed_fraction": 0.5, "median_offset_m": 0.125,
        "time_to_land_median_s": math.inf, "time_to_land_p95_s": math.inf,
        "time_to_land_landed_median_s": 20.0, "time_to_land_landed_p95_s": 29.0,
        "nan_runs": 0, "elapsed_s": 2.5, "duration_s": 60.0, "complete": True}
    assert m.summary_line() == ("paper: 6 starts, landed 3 (50.0%), missed 1, no touchdown 1, "
                                "diverged 1; median offset 125.0 mm; NaN runs 0; 2.5 s")
    part = _map([[N, X], [X, N], [D, D]], complete=False)
    assert part.summary_line() == ("paper: 6 starts, landed 0 (0.0%), missed 0, no touchdown "
                                   "2, diverged 2, NOT RUN 2 (cancelled); median offset n/a; "
                                   "NaN runs 0; 2.5 s")
    assert part.summary()["complete"] is False and part.summary()["not run"] == 2
    # rows ẋ0 from the top (largest), columns x0
    assert m.ascii() == " +0.50 m L L\n -0.50 L n D"
    assert part.ascii() == " +0.50 . n D\n -0.50 n . D"


def test_a_map_survives_its_npz_with_its_axes(tmp_path):
    m = _map(STATUS, OFFSET, touchdown_time=TIMES, axes=("y", "ydot"),
             offset_y=np.array(OFFSET) / 2, max_tilt=np.ones((3, 2)))
    a = m.arrays()
    assert list(a["axes"]) == ["y", "ydot"] and a["complete"] == np.array(True)
    assert list(a["status_names"]) == ["landed", "missed", "diverged", "no touchdown"]
    assert "max_modulation" not in a and "offset_y" in a
    path = tmp_path / "m.npz"
    m.save_npz(path)
    back = basin.BasinResult.load_npz(path)
    assert back.axes == ("y", "ydot") and back.elapsed == 2.5 and back.complete
    for f in ("status", "offset", "touchdown_time", "offset_y", "max_tilt"):
        np.testing.assert_array_equal(getattr(back, f), getattr(m, f))
    assert back.max_modulation is None
    # a file without axes is an (x, ẋ) map
    with np.load(path) as z:
        old = {k: z[k] for k in z.files if k != "axes"}
    np.savez(tmp_path / "old.npz", **old)
    assert basin.BasinResult.load_npz(tmp_path / "old.npz").axes == ("x", "xdot")


def test_the_picture_is_the_cells_colours_with_the_ring_at_the_start():
    m = _map(STATUS, OFFSET)
    cell = 8
    img = m.image(cell)
    assert img.shape == (2 * cell, 3 * cell, 3) and img.dtype == np.uint8
    near, far = basin.LANDED_NEAR, basin.LANDED_FAR
    half = (near * 0.5 + far * 0.5).astype(np.uint8)          # 12.5 cm of a 25 cm half
    # (column x0[i], row from the top for ẋ0[j]): the cell's corner pixel
    want = {(0, 0): near, (0, 1): basin.COLOURS[M], (1, 0): basin.COLOURS[N],
            (1, 1): half, (2, 0): basin.COLOURS[D], (2, 1): far}
    cells = np.zeros((2 * cell, 3 * cell, 3), np.uint8)
    for (i, j), colour in want.items():
        row = (1 - j) * cell
        cells[row:row + cell, i * cell:(i + 1) * cell] = colour
    # the base start (0.46, 0.31): at x = (0.46 + 1)/2 of the two cell widths from the
    # first cell's centre, y = (0.5 − 0.31)/1 of one cell width below the top cell's centre
    px = (0.46 + 1) / 2 * 2 * cell + cell / 2
    py = (0.5 - 0.31) / 1 * 1 * cell + cell / 2
    ring = _ring(img.shape[:2], px, py, cell)
    for mask, colour in zip(ring, ((255, 255, 255), (0, 0, 0), (0, 0, 0)), strict=True):
        assert mask.any()
        assert np.all(img[mask] == colour)
    outside = ~np.any(ring, axis=0)
    np.testing.assert_array_equal(img[outside], cells[outside])
    np.testing.assert_array_equal(m.image(16)[0, 0], basin.COLOURS[M])
    part = _map([[X, L], [L, L], [L, L]], np.zeros((3, 2)), complete=False)
    np.testing.assert_array_equal(part.image(4)[4, 0], basin.COLOURS[X])


def _ring(shape, px, py, cell):
    """The ring's three masks written from draw_ring's docstring numbers: a white ring of
    radius max(3, 0.45·cell) and width 2·max(1, cell/10), a black edge outside it, a
    black dot of radius max(1, cell/10)."""
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    r = np.hypot(xx + 0.5 - px, yy + 0.5 - py)
    radius, w = max(3.0, 0.45 * cell), max(1.0, cell / 10)
    white = np.abs(r - radius) < w
    edge = np.abs(r - radius - w) < max(0.6, cell / 16)
    dot = r < w
    return white & ~edge & ~dot, edge & ~dot, dot


def test_a_small_cells_ring_keeps_its_least_sizes():
    img = np.full((40, 40, 3), 7, np.uint8)
    basin.draw_ring(img, 20.0, 20.0, 2)                   # a small cell: radius 3, width 1
    for mask, colour in zip(_ring((40, 40), 20.0, 20.0, 2), ((255,) * 3, (0,) * 3, (0,) * 3),
                            strict=True):
        assert mask.any() and np.all(img[mask] == colour)
    untouched = ~np.any(_ring((40, 40), 20.0, 20.0, 2), axis=0)
    assert np.all(img[untouched] == 7)


def test_the_picture_refuses_a_cell_size_outside_1_to_64():
    rgb = np.zeros((2, 2, 3), np.uint8)
    xs = np.array([0.0, 1.0])
    for cell in (0, 65, 2.0, True):
        with pytest.raises(ValueError, match=r"^cell must be a whole number of pixels in "
                                             r"\[1, 64\], got " + repr(cell) + "$"):
            basin.picture(rgb, xs, xs, (0.5, 0.5), cell)
    assert basin.picture(rgb, xs, xs, (9.0, 9.0), 1).shape == (2, 2, 3)
    assert basin.picture(rgb, xs, xs, (9.0, 9.0), 64).shape == (128, 128, 3)


def test_the_png_is_what_pillow_decodes():
    from PIL import Image

    rgb = np.random.default_rng(3).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    data = basin.png_bytes(rgb)
    with Image.open(io.BytesIO(data)) as im:
        assert im.mode == "RGB" and im.size == (7, 5)
        np.testing.assert_array_equal(np.asarray(im), rgb)
    one = basin.png_bytes(np.full((1, 1, 3), 9, np.uint8))
    with Image.open(io.BytesIO(one)) as im:
        assert np.asarray(im).tolist() == [[[9, 9, 9]]]
    for bad in (np.zeros((3, 3)), np.zeros((3, 3, 4)), np.zeros((0, 3, 3)),
                np.zeros((3, 0, 3))):
        with pytest.raises(ValueError, match=r"^need an \(h, w, 3\) image, got shape "):
            basin.png_bytes(bad)


def _chunk(kind: bytes, body: bytes, crc: int | None = None) -> bytes:
    crc = zlib.crc32(kind + body) & 0xFFFFFFFF if crc is None else crc
    return len(body).to_bytes(4, "big") + kind + body + crc.to_bytes(4, "big")


def test_read_png_reads_an_rgb_png_and_names_what_it_does_not_read(tmp_path):
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    raw = b"".join(b"\x00" + rgb[r].tobytes() for r in range(2))
    ihdr = (3).to_bytes(4, "big") + (2).to_bytes(4, "big") + bytes([8, 2, 0, 0, 0])
    sig = b"\x89PNG\r\n\x1a\n"
    half = len(zlib.compress(raw)) // 2
    z = zlib.compress(raw)
    good = sig + _chunk(b"IHDR", ihdr) + _chunk(b"tEXt", b"a\x00b") + \
        _chunk(b"IDAT", z[:half]) + _chunk(b"IDAT", z[half:]) + _chunk(b"IEND", b"")
    path = tmp_path / "p.png"
    path.write_bytes(good)
    np.testing.assert_array_equal(basin.read_png(path), rgb)
    cases = [
        (b"GIF89a" + good[6:], "not a PNG file"),
        (sig + _chunk(b"IHDR", ihdr, crc=1), "bad CRC in chunk b'IHDR'"),
        (sig + _chunk(b"IHDR", ihdr[:8] + bytes([16, 2, 0, 0, 0])), "only 8-bit RGB"),
        (sig + _chunk(b"IHDR", ihdr[:8] + bytes([8, 6, 0, 0, 0])), "only 8-bit RGB"),
        (sig + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(
            raw[:5] + b"\x01" + raw[6:])) + _chunk(b"IEND", b""), None),
        (sig + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(
            b"\x01" + raw[1:])) + _chunk(b"IEND", b""), "only filter type 0"),
    ]
    for data, message in cases:
        path.write_bytes(data)
        if message is None:                  # a filter byte inside a row is pixel data
            assert basin.read_png(path).shape == (2, 3, 3)
            continue
        with pytest.raises(ValueError, match=re_escape(message)):
            basin.read_png(path)


def re_escape(s: str) -> str:
    import re

    return "^" + re.escape(s)


def test_save_png_picks_its_backend_and_refuses_an_unknown_one(tmp_path, monkeypatch):
    m = _map(STATUS, OFFSET)
    with pytest.raises(ValueError, match=r"^backend must be 'auto', 'matplotlib' or "
                                         r"'numpy', got 'svg'$"):
        m.save_png(tmp_path / "x.png", backend="svg")
    assert m.save_png(tmp_path / "n.png", backend="numpy", cell=3) == "numpy"
    np.testing.assert_array_equal(basin.read_png(tmp_path / "n.png"), m.image(3))

    def no_matplotlib(res, path):
        raise ImportError("no matplotlib")

    monkeypatch.setattr(basin, "_save_png_matplotlib", no_matplotlib)
    assert m.save_png(tmp_path / "a.png") == "numpy"
    np.testing.assert_array_equal(basin.read_png(tmp_path / "a.png"), m.image(16))
    with pytest.raises(ImportError):
        m.save_png(tmp_path / "b.png", backend="matplotlib")
    assert not (tmp_path / "b.png").exists()


def test_the_matplotlib_figure_names_the_axes_counts_and_outcomes():
    pytest.importorskip("matplotlib", reason="matplotlib is not installed (extra 'figures')")
    m = _map(STATUS, OFFSET, axes=("y", "ydot"))
    fig = basin.matplotlib_figure(m)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "y(0) [m]" and ax.get_ylabel() == "ẏ(0) [m/s]"
    assert ax.get_title() == ("paper: landed 3/6, off the plate 1, never descended 1, "
                              "diverged 1, median offset 125.0 mm")
    # cells of width 1 in x0 and 1 in ẋ0: the image spans half a cell beyond the centres
    assert ax.images[0].get_extent() == [-1.5, 1.5, -1.0, 1.0]
    np.testing.assert_array_equal(ax.images[0].get_array()[0, 2], basin.LANDED_FAR)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["landed on the plate (bright: centre)", "landed on the plate, 25 cm off",
                      "touched down off the plate, or hard", "never descended within the task",
                      "diverged, flipped or hit the ground", "initial state (0, 0)"]
    (line,) = ax.lines
    assert (list(line.get_xdata()), list(line.get_ydata())) == ([0.0], [0.0])
    part = basin.matplotlib_figure(_map([[X, N], [N, N], [N, N]], complete=False))
    labels = [t.get_text() for t in part.axes[0].get_legend().get_texts()]
    assert labels[-2:] == ["not run (cancelled)", "initial state (0.46, 0.31)"]
    assert part.axes[0].get_title().endswith("median offset n/a")


def test_the_grid_and_the_ranges_are_checked_by_name_and_range():
    xs, vs = basin.grid_axes((2, 3), (-1, 1), (0, 2))
    np.testing.assert_array_equal(xs, [-1.0, 1.0])
    np.testing.assert_array_equal(vs, [0.0, 1.0, 2.0])
    assert basin.grid_axes(basin.MAX_GRID, (0, 1), (0, 1))[0].size == 101
    assert basin.grid_axes([2, 2], (0, 1), (0, 1))[1].size == 2
    cases = [
        ((2, 3, 4), (0, 1), (0, 1), "grid", "must be one number of points per axis or two "
                                            "(nx, nv)"),
        ((2, 102), (0, 1), (0, 1), "grid", "must be a whole number of points per axis in "
                                           "[2, 101]"),
        (np.int64(1), (0, 1), (0, 1), "grid", "[2, 101]"),
        (3, (0, 1, 2), (0, 1), "x_range", "must be two numbers (lo, hi)"),
        (3, (0, 1), None, "xdot_range", "must be two numbers (lo, hi)"),
        (3, (1, 1), (0, 1), "x_range", "must be finite with lo < hi"),
        (3, (0, math.inf), (0, 1), "x_range", "must be finite with lo < hi"),
        (3, (0, 1), (-math.inf, 0), "xdot_range", "must be finite with lo < hi"),
    ]
    cases += [(2.5, (0, 1), (0, 1), "grid", "[2, 101]"), (True, (0, 1), (0, 1), "grid",
                                                         "[2, 101]")]
    for grid, xr, vr, path, allowed in cases:
        with pytest.raises(ScenarioError) as err:
            basin.grid_axes(grid, xr, vr)
        assert err.value.path == path and allowed in err.value.allowed, (grid, xr, vr)
        value = grid if path == "grid" else xr if path == "x_range" else vr
        assert err.value.value == value
    assert basin.grid_axes(np.int64(2), (0, 1), (0, 1))[0].size == 2


def test_the_axes_the_workers_and_the_chunks_are_checked_by_name():
    assert basin._axes(" y , ydot") == ("y", "ydot")
    assert basin._axes(["xdot", "x"]) == ("xdot", "x")
    assert basin._axes("x,y,ydot", "fields", None) == ("x", "y", "ydot")
    for axes, n, allowed in (("x,x", 2, "must be 2 distinct of x, y, xdot, ydot"),
                             ("x", 2, "must be 2 distinct of x, y, xdot, ydot"),
                             ("x,z", 2, "must be 2 distinct of x, y, xdot, ydot"),
                             ((), None, "must be distinct of x, y, xdot, ydot"),
                             (5, 2, "must name initial-state fields, e.g. 'x,xdot'")):
        with pytest.raises(ScenarioError) as err:
            basin._axes(axes, "fields", n)
        assert (err.value.path, err.value.allowed) == ("fields", allowed)
        # the value as read: a text split at its commas
        assert err.value.value == (tuple(axes.split(",")) if isinstance(axes, str) else axes)
    s = ov.presets.get("paper-case1")
    for bad, path, allowed in (("x", "scenario", "must be a Scenario"),):
        with pytest.raises(ScenarioError) as err:
            basin._prepare(bad, None, None, None)
        assert (err.value.path, err.value.value, err.value.allowed) == (path, "str", allowed)
    with pytest.raises(ScenarioError) as err:
        basin._prepare(s, "best", None, None)
    assert (err.value.path, err.value.value, err.value.allowed) == (
        "strategy", "best", "must be one of 'paper', 'phase-locked'")
    for workers in (0, True, 1.0):
        with pytest.raises(ScenarioError) as err:
            basin._prepare(s, None, None, workers)
        assert (err.value.path, err.value.allowed) == ("workers", "must be a whole number ≥ 1")
        assert err.value.value is workers
    p = basin._prepare(s, "phase-locked", 7.0, 1)
    assert (p.control.landing, p.task.duration) == ("phase-locked", 7.0)
    assert basin._prepare(s, None, None, None) is s


def test_the_chunk_size_is_about_eight_tasks_a_worker_and_at_most_32():
    # ⌈total / (8 · workers)⌉, clipped to [1, 32]
    assert basin.default_chunk(441, None, 2) == 28
    assert basin.default_chunk(441, None, 1) == 32
    assert basin.default_chunk(5, None, 4) == 1
    assert basin.default_chunk(0, None, 4) == 1
    assert basin.default_chunk(161, None, 4) == 6
    ex = cf.ThreadPoolExecutor(max_workers=3)
    try:
        assert basin.default_chunk(100, ex, None) == 5          # ⌈100/24⌉
    finally:
        ex.shutdown()
    assert basin.default_workers() == max(1, __import__("os").cpu_count() or 1)
    assert basin.default_chunk(10_000, None, None) == min(
        32, math.ceil(10_000 / (8 * basin.default_workers())))


def test_cancel_is_an_event_a_callable_or_nothing():
    assert basin._cancelled(None) is False
    ev = threading.Event()
    assert basin._cancelled(ev) is False
    ev.set()
    assert basin._cancelled(ev) is True
    assert basin._cancelled(lambda: 1) is True and basin._cancelled(lambda: 0) is False


def test_the_local_pool_forks_only_a_process_without_other_threads(monkeypatch):
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert basin._mp_context().get_start_method() == "fork"
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert basin._mp_context().get_start_method() == "forkserver"


def test_a_runner_is_kept_per_thread_and_run_length():
    a = basin._runner(10, 9)
    assert basin._runner(10, 9) is a
    b = basin._runner(11, 9)
    assert b is not a and (b.n_steps, b.n_zeta) == (11, 9)
    c = basin._runner(11, 11)
    assert c is not b and c.n_zeta == 11
    other = []
    t = threading.Thread(target=lambda: other.append(basin._runner(11, 11)))
    t.start()
    t.join()
    assert other[0] is not c


class _Counting(cf.ThreadPoolExecutor):
    """A thread pool that counts the chunks submitted to it."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.submitted = 0

    def submit(self, *args, **kwargs):
        self.submitted += 1
        return super().submit(*args, **kwargs)


def _short(duration=1.0, **control) -> ov.Scenario:
    s = ov.presets.get("paper-case1")
    return s.replace(task=dataclasses.replace(s.task, duration=duration),
                     control=dataclasses.replace(s.control, **control))


def test_a_small_sweep_is_its_starts_runs_cell_by_cell():
    """A 2 × 3 map of 1 s runs started low, each cell against ov.run of its start: the
    rectangular grid catches a swapped axis, the low start (5 mm above the landing
    altitude) gives touchdowns, a far start a divergence."""
    s = _short(1.0).replace(task=dataclasses.replace(_short().task, duration=1.0,
                                                     start_altitude=0.755, ramp_start=0.0,
                                                     ramp_end=0.5))
    s = s.replace(initial_state=dataclasses.replace(s.initial_state, z=-0.755))
    seen = []
    res = basin.sweep(s, grid=(2, 3), x_range=(0.25, 0.5), xdot_range=(-0.25, 0.25), workers=1,
                      chunk_size=4, progress=lambda d, n: seen.append((d, n)))
    assert seen == [(0, 6), (4, 6), (6, 6)]
    assert res.complete and res.axes == ("x", "xdot") and res.status.shape == (2, 3)
    np.testing.assert_array_equal(res.x0, [0.25, 0.5])
    np.testing.assert_array_equal(res.xdot0, [-0.25, 0.0, 0.25])
    assert res.status.dtype == np.int8 and res.sim_status.dtype == np.int8
    assert res.nonfinite.dtype == bool and res.touchdown_locked.dtype == bool
    for i, x0 in enumerate(res.x0):
        for j, v0 in enumerate(res.xdot0):
            start = dataclasses.replace(s.initial_state, x=float(x0), xdot=float(v0))
            r = ov.run(s.replace(initial_state=start))
            td = r.metrics.touchdown
            want = (D if not r.ok else N if td is None else L if td.landed else M)
            assert res.status[i, j] == want
            assert basin.SIM_STATUS[res.sim_status[i, j]] == r.status
            assert res.nonfinite[i, j] == (not np.all(np.isfinite(r.state)))
            assert res.max_tilt[i, j] == pytest.approx(
                np.degrees(np.abs(r.state[:, 3:5]).max()), rel=1e-12)
            assert res.max_modulation[i, j] == 0.0
            assert math.isnan(res.lock_time[i, j])
            if td is None:
                assert math.isnan(res.offset[i, j]) and math.isnan(res.touchdown_sink_rate[i, j])
                assert not res.touchdown_locked[i, j]
                continue
            assert res.offset[i, j] == math.hypot(td.offset_x, td.offset_y)
            assert (res.offset_x[i, j], res.offset_y[i, j]) == (td.offset_x, td.offset_y)
            assert res.touchdown_time[i, j] == td.time
            assert res.touchdown_phase_error[i, j] == td.phase_error_deg
            assert res.touchdown_rel_speed[i, j] == td.rel_speed
            assert res.touchdown_sink_rate[i, j] == td.rel_vertical_speed
            assert not res.touchdown_locked[i, j]
    assert (res.status != N).any()


def test_a_sweep_of_other_axes_and_a_sample_give_the_same_cells():
    s = _short(0.5)
    res = basin.sweep(s, grid=2, x_range=(-0.1, 0.1), xdot_range=(0.0, 0.2),
                      axes="y,ydot", workers=1, stop_at_touchdown=True)
    assert res.axes == ("y", "ydot")
    # started at 2 m, 0.5 s: no touchdown anywhere, so nothing was locked at one
    assert np.all(res.status == N) and not res.touchdown_locked.any()
    starts = np.array([[y, v] for y in res.x0 for v in res.xdot0])
    smp = basin.sample(s, starts, "y,ydot", workers=1, stop_at_touchdown=True)
    assert smp.fields == ("y", "ydot") and smp.complete and smp.status.shape == (4,)
    for f in basin._CELL_FIELDS:
        np.testing.assert_array_equal(getattr(smp, f), getattr(res, f).ravel(), err_msg=f)
    one = ov.run(s.replace(initial_state=dataclasses.replace(s.initial_state, y=0.1,
                                                             ydot=0.2)))
    assert res.max_tilt[1, 1] == pytest.approx(np.degrees(np.abs(one.state[:, 3:5]).max()),
                                               rel=1e-12)
    for starts, allowed in ((np.zeros((0, 2)), "must be (n, 2) with 1 ≤ n ≤ 10201"),
                            (np.zeros((3, 3)), "must be (n, 2) with 1 ≤ n ≤ 10201"),
                            (np.zeros(2), "must be (n, 2) with 1 ≤ n ≤ 10201")):
        with pytest.raises(ScenarioError) as err:
            basin.sample(s, starts, "y,ydot")
        assert (err.value.path, err.value.allowed) == ("starts", allowed)
        assert err.value.value == f"<array {starts.shape}>"
    with pytest.raises(ScenarioError) as err:
        basin.sample(s, np.array([[0.0], [-200.0]]), "x")
    assert err.value.path == "initial_state.x"


def test_a_samples_counts_and_summary_line_by_hand():
    s = ov.presets.get("paper-case1")
    n = 4
    nan = np.full(n, np.nan)
    smp = basin.SampleResult(
        s, ("x", "y"), np.zeros((n, 2)), np.array([L, L, M, X], np.int8),
        np.array([0.001, 0.003, 0.4, np.nan]), nan, nan, nan, nan, np.zeros(n, np.int8),
        np.array([0, 1, 0, 0], bool), nan, nan, np.zeros(n, bool), nan, nan, nan,
        elapsed=1.25, complete=False)
    assert smp.counts() == {"landed": 2, "missed": 1, "no touchdown": 0, "diverged": 0,
                            "not run": 1}
    assert smp.summary_line() == ("paper, lateral ignored: 4 starts over (x, y), landed 2 "
                                  "(50.0%), missed 1, no touchdown 0, diverged 0; median 2-D "
                                  "offset 2.00 mm; NaN runs 1; 1.2 s")
    none = dataclasses.replace(smp, status=np.array([N, N, M, X], np.int8))
    assert "median 2-D offset n/a;" in none.summary_line()


def test_box_starts_are_uniform_in_the_box_and_reproducible():
    box = {"x": (-1.0, 1.0), "ydot": (0.5, 0.75)}
    a = basin.box_starts(2000, box, seed=4)
    assert a.shape == (2000, 2)
    assert a[:, 0].min() >= -1 and a[:, 0].max() < 1 and a[:, 1].min() >= 0.5
    assert a[:, 1].max() < 0.75
    # uniform: mean at the centre, variance (hi − lo)²/12, to ~4 standard errors
    assert abs(a[:, 0].mean()) < 4 * 2 / math.sqrt(12 * 2000)
    assert abs(a[:, 1].mean() - 0.625) < 4 * 0.25 / math.sqrt(12 * 2000)
    np.testing.assert_allclose(a.var(axis=0), [4 / 12, 0.0625 / 12], rtol=0.1)
    np.testing.assert_array_equal(basin.box_starts(2000, box, seed=4), a)
    assert not np.array_equal(basin.box_starts(2000, box, seed=5), a)
    assert basin.box_starts(2000, box)[0, 0] == basin.box_starts(3, box, seed=0)[0, 0]


def test_a_chunk_size_is_checked_and_a_cancelled_sweep_keeps_what_ran():
    s = _short(0.2)
    for bad in (0, True, 2.0):
        with pytest.raises(ScenarioError) as err:
            basin.sweep(s, grid=2, workers=1, chunk_size=bad)
        assert (err.value.path, err.value.allowed) == ("chunk_size", "must be a whole number ≥ 1")
        assert err.value.value is bad
    calls = []

    def progress(done, total):
        calls.append(done)

    res = basin.sweep(s, grid=(2, 3), workers=1, chunk_size=2, progress=progress,
                      cancel=lambda: len(calls) > 2)
    assert calls == [0, 2, 4] and res.complete is False
    assert res.counts()["not run"] == 2
    assert np.all(res.status.ravel()[4:] == X) and np.all(res.sim_status.ravel()[4:] == -1)
    assert np.all(res.status.ravel()[:4] != X) and np.all(res.sim_status.ravel()[:4] >= 0)
    assert not res.nonfinite.ravel()[4:].any() and not res.touchdown_locked.ravel()[4:].any()
    assert np.isnan(res.offset.ravel()[4:]).all() and np.isnan(res.max_tilt.ravel()[4:]).all()
    # on an executor: the same rows, the caller's executor left running
    with cf.ThreadPoolExecutor(max_workers=2) as ex:
        threaded = basin.sweep(s, grid=(2, 3), executor=ex, chunk_size=2)
        assert not ex._shutdown
    serial = basin.sweep(s, grid=(2, 3), workers=1)
    for f in basin._CELL_FIELDS:
        np.testing.assert_array_equal(getattr(threaded, f), getattr(serial, f), err_msg=f)
    assert threaded.complete


def test_plate_fraction_is_the_offset_over_half_the_plate_clipped():
    m = _map(STATUS, [[0.0, 0.3], [np.nan, 0.125], [np.nan, -0.1]])
    np.testing.assert_array_equal(basin.plate_fraction(m),
                                  [[0.0, 1.0], [0.0, 0.5], [0.0, 0.0]])


def test_the_ring_and_the_default_cell_at_the_pictures_edges_and_a_large_cell():
    m = _map(STATUS, OFFSET)
    assert m.image().shape == (2 * 16, 3 * 16, 3)                 # 16-pixel cells by default
    # a 40-pixel cell: radius 18, the white ring 4 px either side, the edge 2.5 px, the dot 4
    rgb = np.full((3, 3, 3), 7, np.uint8)
    xs = np.array([0.0, 1.0, 2.0])
    img = basin.picture(rgb, xs, xs, (1.0, 1.0), 40)
    masks = _ring(img.shape[:2], 60.0, 60.0, 40)
    for mask, colour in zip(masks, ((255,) * 3, (0,) * 3, (0,) * 3), strict=True):
        assert mask.any() and np.all(img[mask] == colour)
    np.testing.assert_array_equal(img[~np.any(masks, axis=0)], 7)
    # the start in the first column, the last column and the bottom row: drawn there too
    for mark, centre in (((0.0, 1.0), (20.0, 60.0)), ((2.0, 1.0), (100.0, 60.0)),
                         ((1.0, 0.0), (60.0, 100.0))):
        img = basin.picture(rgb, xs, xs, mark, 40)
        assert np.all(img[_ring(img.shape[:2], *centre, 40)[0]] == 255), mark


def test_default_workers_is_the_cores_and_at_least_one(monkeypatch):
    import os

    for cores, want in ((1, 1), (None, 1), (6, 6)):
        monkeypatch.setattr(os, "cpu_count", lambda cores=cores: cores)
        assert basin.default_workers() == want


def _low(duration=0.6) -> ov.Scenario:
    """Started 5 mm above the landing altitude, z* there from 0.5 s: runs that touch down
    and go on."""
    s = _short(duration)
    s = s.replace(task=dataclasses.replace(s.task, start_altitude=0.755, ramp_start=0.0,
                                           ramp_end=0.5))
    return s.replace(initial_state=dataclasses.replace(s.initial_state, z=-0.755))


def test_a_sample_hands_every_argument_on_and_keeps_its_starts():
    s = _low()
    starts = [[0, 0], [1, 0]]                          # whole numbers: stored as floats
    seen = []
    t0 = __import__("time").perf_counter()
    smp = basin.sample(s, starts, "x,xdot", strategy="phase-locked", duration=0.4, workers=1,
                       chunk_size=1, progress=lambda d, n: seen.append((d, n)))
    wall = __import__("time").perf_counter() - t0
    assert smp.scenario == s.with_values("control.landing", "phase-locked").with_values(
        "task.duration", 0.4)
    assert smp.starts.dtype == np.float64
    np.testing.assert_array_equal(smp.starts, [[0.0, 0.0], [1.0, 0.0]])
    assert seen == [(0, 2), (1, 2), (2, 2)] and smp.complete
    assert 0 < smp.elapsed <= wall
    # the default runs to the end of the task, as the sweep's does: the largest tilt is
    # over the whole run, not up to the touchdown
    a = basin.sample(s, [[0.46, 0.31]], ("x", "xdot"), workers=1)
    b = basin.sweep(s, grid=2, x_range=(0.46, 1.0), xdot_range=(0.31, 1.0), workers=1)
    stopped = basin.sample(s, [[0.46, 0.31]], ("x", "xdot"), workers=1,
                           stop_at_touchdown=True)
    assert a.max_tilt[0] == b.max_tilt[0, 0] != stopped.max_tilt[0]
    assert stopped.touchdown_time[0] == a.touchdown_time[0]
    # an executor given is used; a cancel is honoured
    with _Counting(max_workers=1) as ex:
        on = basin.sample(s, starts, "x,xdot", executor=ex, chunk_size=1)
    assert ex.submitted == 2
    np.testing.assert_array_equal(on.status, basin.sample(s, starts, "x,xdot", workers=1).status)
    cancelled = basin.sample(s, starts, "x,xdot", workers=1, cancel=lambda: True)
    assert not cancelled.complete and np.all(cancelled.status == X)


def test_a_sample_refuses_by_name_and_takes_one_to_max_grid_squared_starts(monkeypatch):
    s = _short(0.1)
    one = basin.sample(s, [[0.2]], "x", workers=1)
    assert one.status.shape == (1,) and one.fields == ("x",)
    for kwargs, path in (({"workers": 0}, "workers"), ({"strategy": "best"}, "strategy")):
        with pytest.raises(ScenarioError) as err:
            basin.sample(s, [[0.2]], "x", **kwargs)
        assert err.value.path == path
    with pytest.raises(ScenarioError) as err:
        basin.sample(s, [[0.2, 0.1]], "x,x")
    assert err.value.path == "fields"
    n = basin.MAX_GRID * basin.MAX_GRID
    full = basin.sample(s, np.zeros((n, 1)), "x", workers=1, cancel=lambda: True)
    assert full.status.shape == (n,) and not full.complete
    with pytest.raises(ScenarioError) as err:
        basin.sample(s, np.zeros((n + 1, 1)), "x", workers=1)
    assert err.value.value == f"<array ({n + 1}, 1)>"
    # with workers=1 nothing starts a process pool
    monkeypatch.setattr(basin, "_mp_context", _raises_pool)
    assert basin.sample(s, [[0.2]], "x", workers=1).complete


def _raises_pool():
    raise AssertionError("a process pool was started")


def test_an_estimating_sample_ships_the_design_family_to_its_runs():
    s = _short(0.1).replace(estimation=ov.scenario.Estimation(enabled=True))
    smp = basin.sample(s, [[0.46, 0.31]], "x,xdot", workers=1)
    r = ov.run(s)
    assert basin.SIM_STATUS[smp.sim_status[0]] == r.status
    assert smp.max_tilt[0] == pytest.approx(np.degrees(np.abs(r.state[:, 3:5]).max()),
                                            rel=1e-12)


def test_a_samples_median_offset_is_in_millimetres_to_two_decimals():
    s = ov.presets.get("paper-case1")
    nan = np.full(2, np.nan)
    smp = basin.SampleResult(
        s, ("x",), np.zeros((2, 1)), np.array([L, L], np.int8), np.array([0.01, 0.015]),
        nan, nan, nan, nan, np.zeros(2, np.int8), np.zeros(2, bool), nan, nan,
        np.zeros(2, bool), nan, nan, nan, elapsed=0.0, complete=True)
    assert "median 2-D offset 12.50 mm;" in smp.summary_line()


def test_the_png_header_is_8_bit_truecolour_and_any_integer_image_is_written_as_bytes():
    rgb = np.arange(4 * 5 * 3).reshape(4, 5, 3) % 256
    data = basin.png_bytes(rgb)                              # int64 values in [0, 255]
    assert data == basin.png_bytes(rgb.astype(np.uint8))
    # the PNG specification's IHDR: length 13, width, height, bit depth 8, colour type 2
    # (truecolour), compression 0, filter 0, interlace 0
    assert data[8:16] == (13).to_bytes(4, "big") + b"IHDR"
    assert data[16:29] == (5).to_bytes(4, "big") + (4).to_bytes(4, "big") + bytes(
        [8, 2, 0, 0, 0])


def test_a_map_file_never_unpickles_and_keeps_its_lock_time(tmp_path):
    m = _map(STATUS, OFFSET, touchdown_time=TIMES,
             lock_time=np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]))
    a = {k: v for k, v in m.arrays().items()}
    # a newer file that also carries the old name: its own lock time is read
    np.savez(tmp_path / "both.npz", **a, descent_start=np.zeros((3, 2)))
    back = basin.BasinResult.load_npz(tmp_path / "both.npz")
    np.testing.assert_array_equal(back.lock_time, m.lock_time)
    # an object array (a pickle inside the file) is refused, not run
    np.savez(tmp_path / "pickled.npz", **{**a, "status": np.array([object()], dtype=object)})
    with pytest.raises(ValueError, match="allow_pickle"):
        basin.BasinResult.load_npz(tmp_path / "pickled.npz")


def test_the_matplotlib_image_spans_half_a_cell_beyond_each_axis():
    pytest.importorskip("matplotlib", reason="matplotlib is not installed (extra 'figures')")
    nan = np.full((2, 3), np.nan)
    m = basin.BasinResult(ov.presets.get("paper-case1"), np.array([0.0, 2.0]),
                          np.array([-1.0, 0.0, 3.0]), np.full((2, 3), N, np.int8), nan, nan,
                          nan, nan, np.zeros((2, 3), np.int8), np.zeros((2, 3), bool),
                          elapsed=0.0, complete=True)
    ax = basin.matplotlib_figure(m).axes[0]
    # x0 cells 2 wide, ẋ0 cells (3 − (−1))/2 = 2 on average: one cell either way
    assert ax.images[0].get_extent() == [-1.0, 3.0, -2.0, 4.0]


def test_a_sweep_hands_its_arguments_on_and_checks_every_corner_before_any_run(monkeypatch):
    s = _low()
    t0 = __import__("time").perf_counter()
    res = basin.sweep(s, grid=2, x_range=(0.46, 1.0), xdot_range=(0.31, 1.0), workers=1,
                      strategy="phase-locked", duration=0.4)
    wall = __import__("time").perf_counter() - t0
    assert (res.scenario.control.landing, res.scenario.task.duration) == ("phase-locked", 0.4)
    assert 0 < res.elapsed <= wall
    # stop_at_touchdown reaches the runs: the largest tilt up to the touchdown only
    full = basin.sweep(s, grid=2, x_range=(0.46, 1.0), xdot_range=(0.31, 1.0), workers=1)
    stopped = basin.sweep(s, grid=2, x_range=(0.46, 1.0), xdot_range=(0.31, 1.0), workers=1,
                          stop_at_touchdown=True)
    one = basin.sample(s, [[0.46, 0.31]], "x,xdot", workers=1, stop_at_touchdown=True)
    assert stopped.max_tilt[0, 0] == one.max_tilt[0] != full.max_tilt[0, 0]
    # the default grid is 21 × 21 (cancelled before any run)
    assert basin.sweep(s, workers=1, cancel=lambda: True).status.shape == (21, 21)
    with pytest.raises(ScenarioError) as err:
        basin.sweep(s, grid=2, workers=0)
    assert err.value.path == "workers"
    # each corner of the grid is a valid start, checked before the design and the runs
    monkeypatch.setattr(basin, "_run_chunk", _raises_pool)
    for kwargs, path in ((dict(x_range=(-200.0, 0.0)), "initial_state.x"),
                         (dict(x_range=(0.0, 200.0)), "initial_state.x"),
                         (dict(xdot_range=(-100.0, 0.0)), "initial_state.xdot"),
                         (dict(xdot_range=(0.0, 100.0)), "initial_state.xdot")):
        with pytest.raises(ScenarioError) as err:
            basin.sweep(s, grid=3, workers=1, **kwargs)
        assert err.value.path == path, kwargs


def test_a_sweep_on_an_executor_submits_its_chunks_there_and_an_estimating_one_runs():
    s = _short(0.1)
    with _Counting(max_workers=1) as ex:
        basin.sweep(s, grid=2, executor=ex, chunk_size=1)
    assert ex.submitted == 4
    est = s.replace(estimation=ov.scenario.Estimation(enabled=True))
    res = basin.sweep(est, grid=2, x_range=(0.46, 0.5), xdot_range=(0.31, 0.35), workers=1)
    r = ov.run(est)
    assert basin.SIM_STATUS[res.sim_status[0, 0]] == r.status
    assert res.max_tilt[0, 0] == pytest.approx(np.degrees(np.abs(r.state[:, 3:5]).max()),
                                               rel=1e-12)


def test_the_matplotlib_legend_has_the_maps_colours_and_the_start_an_open_ring():
    pytest.importorskip("matplotlib", reason="matplotlib is not installed (extra 'figures')")
    from matplotlib.colors import to_rgb

    ax = basin.matplotlib_figure(_map([[X, N], [N, N], [N, N]], complete=False)).axes[0]
    patches = ax.get_legend().get_patches()
    want = [basin.LANDED_NEAR, basin.LANDED_FAR, basin.COLOURS[M], basin.COLOURS[N],
            basin.COLOURS[D], basin.COLOURS[X]]
    assert len(patches) == 6
    for patch, colour in zip(patches, want, strict=True):
        np.testing.assert_allclose(patch.get_facecolor()[:3], np.array(colour) / 255,
                                   rtol=0, atol=1e-12)
    (line,) = ax.lines
    assert line.get_marker() == "o" and line.get_linestyle() == "None"
    assert line.get_markerfacecolor() == "none"
    assert to_rgb(line.get_markeredgecolor()) == (0.0, 0.0, 0.0)
