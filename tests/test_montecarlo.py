"""Monte-Carlo sweeps: sampling, statistics against known answers, the executors, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import binomtest

import orbitland_viz as ov
from orbitland_viz import basin, montecarlo
from orbitland_viz.cli import main
from orbitland_viz.scenario import ScenarioError


@pytest.fixture(scope="module")
def paper(case1):
    """The paper's case 1 (lands at 44.85 s), stopped at touchdown: ~45 s per run."""
    return case1


# --- input ---------------------------------------------------------------------------------

@pytest.mark.parametrize(("text", "path", "needle"), [
    ("mass=0.1", "spread.mass", "unknown factor"),
    ("mass_error=-0.1", "spread.mass_error", "≥ 0"),
    ("mass_error=abc", "spread.mass_error", "number"),
    ("mass_error=nan", "spread.mass_error", "finite"),
    ("mass_error=0.1,mass_error=0.2", "spread.mass_error", "twice"),
    ("mass_error", "spread", "name=value"),
    ("", "spread", "name=value"),
])
def test_bad_spread_text_is_refused(text, path, needle):
    with pytest.raises(ScenarioError) as err:
        montecarlo.parse_spread(text)
    assert err.value.path == path and needle in str(err.value)


def test_a_spread_beyond_the_field_range_is_refused(paper):
    with pytest.raises(ScenarioError) as err:
        montecarlo.validate(paper, {"mass_error": 0.6}, 10, 0)
    assert err.value.path == "spread.mass_error" and "-0.6" in str(err.value)
    with pytest.raises(ScenarioError) as err:
        montecarlo.validate(paper, {"measurement_delay": 0.2}, 10, 0)
    assert err.value.path == "spread.measurement_delay"
    for n in (0, 2.5, True, montecarlo.MAX_RUNS + 1):
        with pytest.raises(ScenarioError) as err:
            montecarlo.validate(paper, {"mass_error": 0.1}, n, 0)
        assert err.value.path == "n"


def test_sampling_is_seeded_uniform_and_whole_steps(paper):
    spread = {"mass_error": 0.1, "measurement_delay": 0.02, "wind_x": 1.0}
    names, v, seeds = montecarlo.draw(paper, spread, 4000, seed=3)
    names2, v2, seeds2 = montecarlo.draw(paper, spread, 4000, seed=3)
    assert names == names2 and np.array_equal(v, v2) and np.array_equal(seeds, seeds2)
    assert not np.array_equal(v, montecarlo.draw(paper, spread, 4000, seed=4)[1])
    m, d, w = v.T
    assert m.min() >= -0.1 and m.max() <= 0.1 and abs(m.mean()) < 0.005
    assert np.var(m) == pytest.approx(0.2**2 / 12, rel=0.06)     # uniform on ±0.1
    steps = d * 1000
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert set(np.round(steps).astype(int)) == set(range(21))     # 0..20 steps
    assert w.min() >= -1 and w.max() <= 1
    assert len(set(seeds[:, 0])) == 4000


# --- statistics against known answers -------------------------------------------------------

def test_wilson_interval_against_the_closed_form_and_scipy():
    z = 1.959963984540054
    for n in (10, 100, 1000):
        lo, hi = montecarlo.wilson_interval(n, n)       # all landed: lower = n / (n + z²)
        assert lo == pytest.approx(n / (n + z * z), rel=1e-12) and hi == pytest.approx(1.0)
        lo, hi = montecarlo.wilson_interval(0, n)
        assert lo == pytest.approx(0.0, abs=1e-15)
        assert hi == pytest.approx(z * z / (n + z * z), rel=1e-12)
    for k, n in ((3, 10), (50, 100), (951, 1000), (999, 1000)):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        lo, hi = montecarlo.wilson_interval(k, n)
        assert lo == pytest.approx(ci.low, rel=1e-10) and hi == pytest.approx(ci.high,
                                                                               rel=1e-10)


def test_spearman_against_known_values():
    x = np.arange(10.0)
    assert montecarlo.spearman(x, x**3) == pytest.approx(1.0)
    assert montecarlo.spearman(x, -np.exp(x)) == pytest.approx(-1.0)
    assert math.isnan(montecarlo.spearman(x, np.ones(10)))
    from scipy.stats import spearmanr
    rng = np.random.default_rng(0)
    a, b = rng.random(50), (rng.random(50) > 0.5).astype(float)
    assert montecarlo.spearman(a, b) == pytest.approx(spearmanr(a, b).statistic, rel=1e-12)


def _constructed(n: int = 400) -> montecarlo.MonteCarloResult:
    """Failure exactly when factor 'mass_error' > 0.05; 'wind_x' has no part in it."""
    rng = np.random.default_rng(1)
    v = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-1, 1, n)])
    landed = v[:, 0] <= 0.05
    status = np.where(landed, basin.LANDED, basin.DIVERGED).astype(np.int8)
    offset = np.where(landed, 0.01 + 0.0 * v[:, 1], np.nan)
    return montecarlo.MonteCarloResult(
        ov.Scenario(), ("mass_error", "wind_x"), v, np.zeros((n, 2), np.int64), status,
        offset, np.where(landed, 0.1, np.nan), np.where(landed, 40.0, np.nan),
        np.where(landed, 0, 1).astype(np.int8), np.zeros(n, bool), 0.0, True)


def test_sensitivity_picks_the_factor_that_decides():
    res = _constructed()
    sens = res.sensitivity()
    assert res.most_sensitive() == "mass_error"
    assert sens["mass_error"]["failure"] > 0.7
    assert abs(sens["wind_x"]["failure"]) < 0.15
    p, lo, hi = res.landing_probability()
    k = int(np.sum(res.status == basin.LANDED))
    assert p == k / res.n and (lo, hi) == montecarlo.wilson_interval(k, res.n)
    worst = res.worst(3)
    assert [w["outcome"] for w in worst] == ["diverged"] * 3
    assert all(w["factors"]["mass_error"] > 0.05 for w in worst)


def test_a_factor_without_effect_gives_identical_outcomes(paper):
    """inertia_error does not enter (28): every run is the nominal run, bit for bit."""
    res = montecarlo.run(paper, {"inertia_error": 0.3}, 4, workers=1, seed=2)
    assert res.complete and res.counts()["landed"] == 4
    assert np.ptp(res.values[:, 0]) > 0.05
    assert np.ptp(res.offset) == 0.0 and np.ptp(res.rel_speed) == 0.0
    assert np.ptp(res.touchdown_time) == 0.0
    nominal = ov.run(paper).metrics.touchdown
    assert res.offset[0] == pytest.approx(math.hypot(nominal.offset_x, nominal.offset_y),
                                          abs=1e-12)
    assert math.isnan(res.sensitivity()["inertia_error"]["offset"])
    assert res.landing_probability()[1] == pytest.approx(4 / (4 + 1.959963984540054**2))


def test_sensitivity_finds_the_thrust_gain_in_a_real_sweep(paper):
    """Too much thrust gain holds the paper's integral-free altitude loop above the plate
    (it never comes within 1 cm: no touchdown); inertia does not enter (28). The failures
    are exactly the runs with the largest thrust gain, and the rank correlation says so."""
    res = montecarlo.run(paper, {"thrust_gain_error": 0.3, "inertia_error": 0.3}, 40,
                         workers=1, seed=5)
    sens = res.sensitivity()
    failed = res.status != basin.LANDED
    assert 0 < failed.sum() < 40
    gain = res.values[:, 0]
    assert gain[failed].min() > gain[~failed].max() > 0
    assert sens["thrust_gain_error"]["failure"] > 0.7
    assert abs(sens["inertia_error"]["failure"]) < 0.4
    assert res.most_sensitive() == "thrust_gain_error"
    # the worst case replays: its scenario gives the same touchdown through ov.run
    worst = res.worst(40)
    assert [w["outcome"] for w in worst[:failed.sum()]] == ["no touchdown"] * failed.sum()
    assert ov.run(ov.Scenario.from_dict(worst[0]["scenario"])).metrics.touchdown is None
    w = next(w for w in worst if w["outcome"] == "landed")    # the largest landed offset
    assert w["offset_m"] == np.nanmax(res.offset)
    replay = ov.run(ov.Scenario.from_dict(w["scenario"])).metrics.touchdown
    assert math.hypot(replay.offset_x, replay.offset_y) == pytest.approx(w["offset_m"],
                                                                         abs=1e-12)


def test_local_pool_and_dask_cluster_give_the_serial_answer(paper, tmp_path):
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed is not installed (optional extra 'dask')")
    spread = {"mass_error": 0.1, "wind_gust_intensity": 0.5, "measurement_delay": 0.01}
    serial = montecarlo.run(paper, spread, 6, workers=1, seed=9)
    pooled = montecarlo.run(paper, spread, 6, workers=2, seed=9, chunk_size=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dasked = montecarlo.run(paper, spread, 6, seed=9, executor=client.get_executor(),
                                chunk_size=2)
    for other in (pooled, dasked):
        assert np.array_equal(other.status, serial.status)
        np.testing.assert_array_equal(other.offset, serial.offset)
        np.testing.assert_array_equal(other.rel_speed, serial.rel_speed)
    path = tmp_path / "mc.npz"
    serial.save_npz(path)
    back = montecarlo.MonteCarloResult.load_npz(path)
    assert back.factors == serial.factors and np.array_equal(back.offset, serial.offset,
                                                             equal_nan=True)
    assert back.scenario == serial.scenario


def test_progress_and_cancel(paper):
    import threading

    cancel = threading.Event()
    seen = []

    def progress(done, total):
        seen.append((done, total))
        if done >= 2:
            cancel.set()

    res = montecarlo.run(paper, {"mass_error": 0.1}, 8, workers=1, chunk_size=1,
                         progress=progress, cancel=cancel)
    assert not res.complete and seen[0] == (0, 8)
    assert res.counts()["not run"] == 6


# --- command line ---------------------------------------------------------------------------

def test_cli_refuses_a_bad_spread_before_any_computation(tmp_path, capsys, monkeypatch):
    calls = []
    monkeypatch.setattr(montecarlo, "run", lambda *a, **k: calls.append(1))
    for spread, needle in (("mass_error=2", "spread.mass_error"),
                           ("mass=0.1", "unknown factor"),
                           ("measurement_delay=x", "spread.measurement_delay")):
        argv = ["montecarlo", "--preset", "paper-case1", "--n", "10", "--spread", spread,
                "--out", str(tmp_path / "mc.npz")]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
    assert main(["montecarlo", "--preset", "paper-case1", "--spread", "mass_error=0.1",
                 "--out", str(tmp_path / "mc.csv")]) == 2
    assert calls == [] and list(tmp_path.iterdir()) == []


def test_cli_writes_npz_png_and_worst(tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="matplotlib is not installed (extra 'figures')")
    argv = ["montecarlo", "--preset", "paper-case1", "--strategy", "paper", "--n", "3",
            "--workers", "1", "--spread", "mass_error=0.05,measurement_delay=0.005",
            "--out", str(tmp_path / "mc.npz"), "--png", str(tmp_path / "mc.png"),
            "--worst", str(tmp_path / "worst.json")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "Wilson" in out and "3 runs" in out
    res = montecarlo.MonteCarloResult.load_npz(tmp_path / "mc.npz")
    assert res.n == 3 and res.factors == ("mass_error", "measurement_delay")
    assert (tmp_path / "mc.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    worst = json.loads((tmp_path / "worst.json").read_text())
    assert len(worst) == 3 and ov.Scenario.from_dict(worst[0]["scenario"])


def test_cli_runs_on_a_dask_scheduler(tmp_path, capsys, paper):
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed is not installed (optional extra 'dask')")
    argv = ["--preset", "paper-case1", "--strategy", "paper", "--n", "4", "--seed", "3",
            "--spread", "mass_error=0.05"]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        assert main(["montecarlo", *argv, "--scheduler", cluster.scheduler_address,
                     "--out", str(tmp_path / "dask.npz")]) == 0
    assert main(["montecarlo", *argv, "--workers", "1", "--out",
                 str(tmp_path / "local.npz")]) == 0
    a = montecarlo.MonteCarloResult.load_npz(tmp_path / "dask.npz")
    b = montecarlo.MonteCarloResult.load_npz(tmp_path / "local.npz")
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.offset, b.offset)
    assert np.array_equal(a.values, b.values)
