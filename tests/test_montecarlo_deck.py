"""Monte-Carlo on a tilting deck stops each run at its touchdown, as on the paper's plate:
the loop judges the touchdown where metrics does (on the tilted surface under the vehicle),
so the sweep's answers are those of the runs carried to the end."""

from __future__ import annotations

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import montecarlo


@pytest.mark.parametrize("preset, spread", [("ship-deck-ss4", "none"),
                                            ("heaving-deck", "mass_error=0.05")])
def test_stopping_at_touchdown_on_a_tilting_deck_changes_no_answer(preset, spread):
    s = ov.presets.get(preset)
    full, stopped = (montecarlo.run(s, spread, n=3, seed=3, workers=1, duration=60.0,
                                    stop_at_touchdown=stop) for stop in (False, True))
    assert stopped.counts()["landed"] >= 1
    for name in ("status", "offset", "rel_speed", "touchdown_time", "sim_status"):
        np.testing.assert_array_equal(getattr(stopped, name), getattr(full, name), name)


def _sea_sweep_base() -> ov.Scenario:
    """Case 1 started 1.5 m up and brought down within 0.3 s of a 0.6 s task, over a sea of
    Hs 2 m: in some of its sea states the deck dips below the ground during the task,
    which the Scenario refuses (sea.seed decides)."""
    import dataclasses

    from orbitland_viz.sea_state import Sea

    case1 = ov.presets.get("paper-case1")
    low = case1.replace(
        task=dataclasses.replace(case1.task, duration=0.6, start_altitude=1.5, ramp_start=0.0,
                                 ramp_end=0.3),
        initial_state=dataclasses.replace(case1.initial_state, z=-1.5))
    return low.replace(sea=Sea(enabled=True, significant_height=2.0, n_components=16))


def test_a_sea_state_the_scenario_refuses_is_a_refused_run_not_the_end_of_the_sweep(tmp_path):
    """Each run's sea is checked as the Scenario checks any sea; one it refuses (the deck
    would reach the ground) is recorded as refused, counts as a run that did not land, has
    no scenario to replay (left out of the worst runs and of the sensitivity), and the
    other runs go on. Which seeds are refused is decided here by the Scenario alone."""
    import dataclasses

    from orbitland_viz.dashboard.robustness_panel import summary_text
    from orbitland_viz.scenario import ScenarioError

    base = _sea_sweep_base()
    res = montecarlo.run(base, {}, 4, seed=6, workers=1)

    def refused(sea_seed: int) -> bool:
        try:
            base.replace(sea=dataclasses.replace(base.sea, seed=sea_seed))
        except ScenarioError:
            return True
        return False

    want = np.array([refused(int(k)) for k in res.sea_seeds])
    assert 0 < want.sum() < want.size             # the sweep has both kinds
    np.testing.assert_array_equal(res.status == ov.basin.REFUSED, want)
    assert res.complete and not np.any(res.status == ov.basin.NOT_RUN)
    assert np.all(np.isnan(res.offset[want])) and np.all(np.isnan(res.touchdown_time[want]))
    assert res.counts()["refused"] == want.sum()
    p, _, _ = res.landing_probability()
    assert p == np.sum(res.status == ov.basin.LANDED) / res.n
    # the others, failures first, then by offset, largest first (worst's docstring)
    rank = {ov.basin.DIVERGED: 0, ov.basin.NO_TOUCHDOWN: 1, ov.basin.MISSED: 2,
            ov.basin.LANDED: 3}
    order = sorted((i for i in range(res.n) if not want[i]),
                   key=lambda i: (rank[int(res.status[i])], -np.nan_to_num(res.offset[i],
                                                                           nan=np.inf)))
    assert [w["run"] for w in res.worst(10)] == order
    assert f"refused {want.sum()}" in res.summary_line()
    assert f"refused {want.sum()}" in summary_text(res)
    res.save_npz(tmp_path / "mc.npz")
    back = montecarlo.MonteCarloResult.load_npz(tmp_path / "mc.npz")
    np.testing.assert_array_equal(back.status, res.status)
