"""Issue 29's sweep (benchmarks/bench_harmonics_sweep.py), a fast subset: on the paper's
plate, the sweep's own 8 amplitudes of the harmonic the issue found failing, k = 3 at
3ϑ_λ, where it flattens the turning points (a phase on the sweep's grid of 8). Each motion
is refused for a reason the sweep names, or it lands from every start of the 3×3 map
(the benchmark runs the 7×7 one). On the code before issue 29 (e8e5771) this test fails:
the Scenario accepted A_3 = 0.031 m at 3ϑ_λ (6 % of A_λ), which landed from 6 of the 9
starts. (k = 5 at 5ϑ_λ + π takes 20 s
more: the benchmark's.)"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_harmonics_sweep.py"
_SPEC = importlib.util.spec_from_file_location("bench_harmonics_sweep", _PATH)
sweep = importlib.util.module_from_spec(_SPEC)
sys.modules.setdefault(_SPEC.name, sweep)     # its dataclasses look their module up
_SPEC.loader.exec_module(sweep)

T = 5.0
FLATTENING = 3 * sweep.PH


def test_every_flattening_motion_of_the_sweep_lands_or_is_refused_in_words():
    motions = [h for h in sweep.single_motions([3], 8, 8, T)
               if math.isclose(h[0][2], FLATTENING, abs_tol=1e-12)]
    assert len(motions) == 8                      # the phase is on the sweep's grid
    outcomes = [sweep.judge(h, T, grid=3) for h in motions]
    for o in outcomes:
        if o.verdict == sweep.REFUSED:
            assert sweep.refusal_kind(o) != "other", o.reason
        else:
            assert o.verdict == sweep.LANDS, (o.harmonics, o.landed, o.median_offset)
            assert o.landed == 1.0 and o.median_offset <= sweep.OFFSET_GOAL
    verdicts = [o.verdict for o in outcomes]
    # the small ones land (A_3 = 6 % of A_λ among them), the large ones are refused
    assert verdicts[:4] == [sweep.LANDS] * 4 and verdicts[-1] == sweep.REFUSED, verdicts
    assert math.isclose(motions[3][0][1], 0.031, abs_tol=5e-4)
