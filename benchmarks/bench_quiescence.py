"""The quiet-window predictor on the catalogue's vessels in Bales' sea states 3 and 4:
``python benchmarks/bench_quiescence.py [--seeds N]``.

Part 1 sweeps the predictor's model rate, order and window on the patrol boat in sea
state 4 (bow-quartering seas, 1 cm and 0.06° of sensor noise at 100 Hz) and prints the
heave forecast's RMS error over the heave's RMS, 1 s and 3 s ahead, median over the
seeds. Part 2 takes the defaults and, for each vessel and sea state, prints how often
a window is predicted quiet and the true heave rate's p95 over the windows predicted
quiet against its p95 over all windows (the baseline: land whenever you arrive), with
the limits set to the median |heave rate| and the 90th percentile of the tilt of that
sea. docs/deck.md, "Quiet windows", quotes a run of it.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from orbitland_viz import sea_state
from orbitland_viz.quiescence import QuietLimits, predict_quiet
from orbitland_viz.sea_state import Sea

SEA_STATES = {"ss3": (0.88, 7.5), "ss4": (1.88, 8.8)}
DT, LEAD_IN, DURATION = 0.01, 240.0, 600.0


def measured(sea: Sea, seed: int):
    t = np.arange(-LEAD_IN, DURATION + 10.0, DT)
    m = sea_state.deck_motion(sea, t)
    noise = np.random.default_rng(seed).standard_normal((t.size, 3)) * [0.01, 1e-3, 1e-3]
    return t, m, np.column_stack([m.heave, m.roll, m.pitch]) + noise


def forecast_error(sea: Sea, seed: int, **model) -> tuple[float, float]:
    _, m, x = measured(sea, seed)
    times = np.arange(0.0, DURATION, 1.0)
    p = predict_quiet(x, DT, times, 3.0, start_time=-LEAD_IN, **model)
    truth = sea_state.deck_motion(sea, p.anchor[:, None] + p.offsets[None, :]).heave
    step = p.offsets[1]
    err = np.sqrt(np.mean((p.heave - truth) ** 2, axis=0)) / np.std(m.heave)
    return float(err[round(1.0 / step)]), float(err[round(3.0 / step)])


def quiet_stats(sea: Sea, seed: int, horizon: float = 4.0) -> tuple[float, float, float]:
    t, m, x = measured(sea, seed)
    tilt = np.arccos(np.cos(m.roll) * np.cos(m.pitch))
    limits = QuietLimits(float(np.median(np.abs(m.heave_rate))),
                         float(np.percentile(tilt, 90)))
    times = np.arange(0.0, DURATION, 0.5)
    p = predict_quiet(x, DT, times, horizon, limits, start_time=-LEAD_IN)
    first = np.searchsorted(t, times - 1e-9)
    span = round(horizon / DT) + 1
    true_rate = np.array([np.abs(m.heave_rate[i:i + span]).max() for i in first])
    return (float(p.quiet.mean()), float(np.percentile(true_rate[p.quiet], 95)),
            float(np.percentile(true_rate, 95)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    seeds = range(ap.parse_args().seeds)
    hs, tp = SEA_STATES["ss4"]
    print("part 1: heave forecast RMS error / heave RMS, patrol-30, ss4, median of seeds")
    print(f"{'rate Hz':>8} {'order':>6} {'window s':>9} {'1 s':>7} {'3 s':>7}")
    for rate, order, window in ((2.0, 12, 120.0), (2.0, 20, 240.0), (4.0, 24, 120.0),
                                (4.0, 40, 240.0), (4.0, 40, 120.0), (8.0, 64, 240.0)):
        errs = [forecast_error(Sea(enabled=True, significant_height=hs, peak_period=tp,
                                   heading=150.0, seed=s), s, model_rate=rate,
                               order=order, window=window) for s in seeds]
        one = statistics.median(e[0] for e in errs)
        three = statistics.median(e[1] for e in errs)
        print(f"{rate:8.0f} {order:6d} {window:9.0f} {one:7.3f} {three:7.3f}")
    print("\npart 2: defaults, 4 s horizon, medians over seeds")
    print(f"{'vessel':>10} {'sea':>4} {'quiet %':>8} {'p95 quiet':>10} {'p95 all':>8} "
          f"{'ratio':>6}")
    for vessel in ("patrol-30", "osv-60"):
        for name, (hs, tp) in SEA_STATES.items():
            rows = [quiet_stats(Sea(enabled=True, significant_height=hs, peak_period=tp,
                                    heading=150.0, vessel=vessel, seed=s), s) for s in seeds]
            q, pq, pa = (statistics.median(r[i] for r in rows) for i in range(3))
            print(f"{vessel:>10} {name:>4} {100 * q:8.1f} {pq:10.3f} {pa:8.3f} "
                  f"{pq / pa:6.2f}")


if __name__ == "__main__":
    main()
