"""Resource bounds (issue 8): the caps hold at their edges, refusals are clear, and the
largest accepted configuration stays within the stated memory budget."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import pipeline
from orbitland_viz.cli import main
from orbitland_viz.scenario import (
    MAX_BASIN_GRID,
    MAX_JSON_BYTES,
    MAX_STEPS,
    Scenario,
    ScenarioError,
)

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks" / "bench_memory.py"


def test_caps_have_their_documented_values():
    assert MAX_STEPS == 600_000
    assert MAX_JSON_BYTES == 64 * 1024
    assert MAX_BASIN_GRID == 101
    doc = (ROOT / "docs" / "limits_and_safety.md").read_text()
    for name in ("MAX_STEPS", "MAX_JSON_BYTES", "MAX_BASIN_GRID", "allow_pickle=False",
                 "127.0.0.1"):
        assert name in doc, name


@pytest.mark.parametrize(("duration", "rate"), [(600.0, 1000.0), (60.0, 10_000.0),
                                                 (300.0, 2000.0)])
def test_exactly_max_steps_is_accepted(duration, rate):
    s = Scenario.from_dict({"task": {"duration": duration}, "sim": {"control_rate": rate}})
    assert s.n_steps == MAX_STEPS


@pytest.mark.parametrize(("duration", "rate"), [(600.0, 1000.01), (60.001, 10_000.0),
                                                 (120.0, 10_000.0), (600.0, 10_000.0)])
def test_one_step_more_is_refused_clearly(duration, rate):
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict({"task": {"duration": duration}, "sim": {"control_rate": rate}})
    msg = str(err.value)
    assert err.value.path == "task.duration"
    assert "sim.control_rate" in msg and f"at most {MAX_STEPS}" in msg and "memory" in msg


def _padded(n_bytes: int, body: str = '{"platform": {"period": 4.0}}') -> str:
    return body + " " * (n_bytes - len(body.encode()))


def test_json_cap_edge_is_exact():
    assert Scenario.from_json(_padded(MAX_JSON_BYTES)).platform.period == 4.0
    assert Scenario.from_json(_padded(MAX_JSON_BYTES).encode()).platform.period == 4.0
    for text in (_padded(MAX_JSON_BYTES + 1), _padded(MAX_JSON_BYTES + 1).encode(),
                 bytearray(_padded(MAX_JSON_BYTES + 1).encode())):
        with pytest.raises(ScenarioError, match=f"at most {MAX_JSON_BYTES} bytes"):
            Scenario.from_json(text)


def test_json_cap_counts_utf8_bytes_not_characters():
    chars = MAX_JSON_BYTES // 2       # 2 bytes each in UTF-8
    text = '{"x": "' + "é" * chars + '"}'
    assert len(text) < MAX_JSON_BYTES < len(text.encode())
    with pytest.raises(ScenarioError, match="at most"):
        Scenario.from_json(text)


def test_every_written_scenario_can_be_read_back():
    # Writing never produces a document the reader refuses for its size.
    for name in ov.presets.names():
        assert len(ov.presets.get(name).to_json().encode()) < MAX_JSON_BYTES // 10


def test_cli_refuses_an_oversized_config_before_reading_it(tmp_path, capsys):
    cfg = tmp_path / "big.json"
    cfg.write_text(_padded(MAX_JSON_BYTES + 1))
    assert main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "r.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"at most {MAX_JSON_BYTES} bytes" in err
    assert not (tmp_path / "r.npz").exists()


def test_design_cache_is_bounded(case1):
    pipeline.clear_cache()
    try:
        for i in range(pipeline.DESIGN_CACHE_SIZE + 3):
            ov.design(case1.with_values("platform.period", 4.0 + 0.01 * i))
            assert len(pipeline._cache) <= pipeline.DESIGN_CACHE_SIZE
    finally:
        pipeline.clear_cache()


def test_a_failing_run_stops_early_and_keeps_only_what_it_computed(run1):
    s = Scenario.from_dict({"task": {"duration": 600.0}, "initial_state": {"xdot": 50.0}})
    r = ov.run(s)
    assert r.status in {"flipped", "diverged", "ground"}
    assert r.t.size < s.n_steps // 100
    assert all(a.shape[0] == r.t.size for a in (r.state, r.zeta, r.inputs, r.z_ref))


def test_csv_export_is_streamed_and_identical_to_the_text(tmp_path, run1):
    s = Scenario.from_dict({"task": {"duration": 3.0, "ramp_start": 1.0, "ramp_end": 2.0}})
    r = ov.run(s)
    path = tmp_path / "r.csv"
    r.save_csv(path)
    assert path.read_text() == r.csv_text()
    body = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    assert len(body) == 1 + r.t.size
    np.testing.assert_allclose([float(v) for v in body[-1].split(",")[:4]],
                               [r.t[-1], *r.state[-1, :3]], rtol=1e-8)


class _CountingSink:
    """A text file that keeps only the number of characters written to it."""

    def __init__(self) -> None:
        self.chars = 0

    def write(self, text: str) -> int:
        self.chars += len(text)
        return len(text)


def _long_run(case1, n: int):
    """A Run of ``n`` samples (random numbers: every value prints with all its digits)."""
    import dataclasses

    rng = np.random.default_rng(0)
    short = ov.run(case1.with_values("task.duration", 0.5))
    per_sample = {f.name: getattr(short, f.name) for f in dataclasses.fields(short)
                  if isinstance(getattr(short, f.name), np.ndarray)
                  and getattr(short, f.name).shape[:1] == short.t.shape}
    long = {k: rng.normal(size=(n, *a.shape[1:])).astype(a.dtype) for k, a in
            per_sample.items()}
    long["t"] = np.arange(n) / 1000.0
    return dataclasses.replace(short, **long)


@pytest.mark.parametrize("export", ["write_csv", "save_csv"])
def test_csv_export_memory_is_bounded_by_one_chunk_not_the_file(tmp_path, case1, monkeypatch,
                                                               export):
    """The CSV export holds one chunk of rows at a time, never the whole text.

    The budget is counted from what one chunk needs, per row of k columns (k = 32 now): the
    numpy block (k × 8 B), its ``tolist`` (a list of k Python floats: 56 + k × (8 + 24) B),
    the formatted line, built twice while ``+ "\\n"`` runs (2 × (49 + L) B, L the line's
    length, measured from the output) and its share of the chunk's joined text (L B);
    twice that, plus 256 kB for the ``#`` metric lines and the csv module. With chunks
    of 100 rows that is ~0.8 MB, against the 6.7 MB of text of these 20 000 rows that any
    export building the whole text must hold at once.
    """
    import tracemalloc

    chunk, n = 100, 20_000
    monkeypatch.setattr(pipeline, "CSV_CHUNK_ROWS", chunk)
    run = _long_run(case1, n)
    sink = _CountingSink()
    run.write_csv(sink)                       # the size of the text, untraced
    line = sink.chars / n
    k = run.csv_text(comments=False).split("\n", 1)[0].count(",") + 1   # header columns
    per_row = k * 8 + (56 + k * (8 + 24)) + 2 * (49 + line) + line
    budget = 2 * chunk * per_row + 256 * 1024
    assert budget < sink.chars / 4            # the test can tell streaming from not
    target = _CountingSink() if export == "write_csv" else tmp_path / "r.csv"
    tracemalloc.start()
    try:
        if export == "write_csv":
            run.write_csv(target)
        else:
            run.save_csv(target)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    written = target.chars if export == "write_csv" else target.stat().st_size
    assert written == sink.chars
    print(f"{export}: peak {peak / 1e6:.2f} MB for {sink.chars / 1e6:.1f} MB of text "
          f"(budget {budget / 1e6:.2f} MB)")
    assert peak < budget, (peak, budget)


def test_npz_export_memory_is_bounded_by_one_slab_not_the_file(tmp_path, case1, monkeypatch):
    """``Run.save_npz`` holds one slab of rows at a time, never a whole array.

    The budget is counted from what one slab needs: the slab itself when an array must be
    copied to C order (at most ``CHUNK_BYTES`` plus one row), its compressed output (deflate
    never grows data by more than 0.1 % + 12 B, so ≤ one slab again), and 1 MiB for zlib's
    state (its window and hash tables, 256-320 kB at the default level) and the zip
    directory. With 64 kB slabs that is ~1.2 MB, against the 4.8 MB of the largest array
    (``state``) of these 50 000 samples that an export copying whole arrays must hold.
    """
    import tracemalloc

    from orbitland_viz import npz

    chunk, n = 64 * 1024, 50_000
    monkeypatch.setattr(npz, "CHUNK_BYTES", chunk)
    run = _long_run(case1, n)
    arrays = run.arrays()
    row = max(a[0].nbytes for a in arrays.values() if a.ndim)
    budget = 2 * (chunk + row) + (1 << 20)
    assert budget < max(a.nbytes for a in arrays.values()) / 3   # tells the two apart
    path = tmp_path / "r.npz"
    tracemalloc.start()
    try:
        run.save_npz(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    with np.load(path, allow_pickle=False) as z:
        for k, a in arrays.items():
            np.testing.assert_array_equal(z[k], a)
    total = sum(a.nbytes for a in arrays.values())
    print(f"save_npz: peak {peak / 1e6:.2f} MB for {total / 1e6:.1f} MB of arrays "
          f"(budget {budget / 1e6:.2f} MB)")
    assert peak < budget, (peak, budget)


def test_peak_memory_of_the_largest_accepted_configuration_is_within_budget():
    """MAX_STEPS steps with noise on, measured as peak RSS of a fresh process."""
    proc = subprocess.run([sys.executable, str(BENCH), "--phases", "run", "--json"],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]
    (res,) = json.loads(proc.stdout)
    print(f"peak RSS {res['peak_mb']:.0f} MB for {res['steps']} steps "
          f"(budget {res['budget_mb']:.0f} MB, import + warm-up {res['base_mb']:.0f} MB)")
    assert res["steps"] == MAX_STEPS and res["samples"] == MAX_STEPS + 1
    assert res["status"] in {"ok", "diverged", "flipped", "ground"}
    assert res["peak_mb"] <= res["budget_mb"], res
    assert res["increment_mb"] <= res["increment_budget_mb"], res


def test_basin_sweeps_refuse_grids_over_the_cap():
    from orbitland_viz.basin import grid_axes

    xs, vs = grid_axes(MAX_BASIN_GRID, (-1.0, 1.0), (-1.0, 1.0))
    assert xs.size == vs.size == MAX_BASIN_GRID
    for grid in (MAX_BASIN_GRID + 1, 10**6, (MAX_BASIN_GRID, MAX_BASIN_GRID + 1)):
        with pytest.raises(ScenarioError, match=f"{MAX_BASIN_GRID}") as err:
            grid_axes(grid, (-1.0, 1.0), (-1.0, 1.0))
        assert err.value.path == "grid"
    for grid in ((5, 5, 5), (5,), [], "21", 2.5, None):
        with pytest.raises(ScenarioError) as err:
            grid_axes(grid, (-1.0, 1.0), (-1.0, 1.0))
        assert err.value.path == "grid"
