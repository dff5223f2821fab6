"""Dashboard speed and traffic: ``python benchmarks/bench_dashboard.py [--repeats 20]``.

Measures, on the paper's case 1, with the server in-process on a free loopback port:

- latency from a control change to the new plots and scene handed to viser (the worker's
  ``last_latency``: from the moment the control's callback submitted the setting until
  every view has been given its new data), median over ``--repeats`` changes, for
  * a change of the period T to a value never seen before (re-solves the Riccati eq.),
  * T back and forth between two values (the design cache hits),
  * an initial-state-only change (re-simulates, never re-solves);
- the stage timings behind them (design, simulate, metrics, push);
- the bytes a connected client receives per update, and per second during playback,
  counted by a protocol-level websocket client (no browser).

Target: at most 100 ms median from change to hand-over; playback under ~200 kB/s. Exit code
1 when a target is missed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from dashboard_helpers import ByteCounter  # noqa: E402

from orbitland_viz import pipeline  # noqa: E402
from orbitland_viz.dashboard import create_app  # noqa: E402
from orbitland_viz.dashboard.playback import READOUT_HZ  # noqa: E402


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def _changes(app, key: str, values: list[float], counter: ByteCounter) -> dict[str, float]:
    lat, bytes_, design, sim, met, push = [], [], [], [], [], []
    solves = pipeline.solve_count
    for v in values:
        counter.wait_quiet(quiet=0.15, timeout=10)
        b0, _ = counter.snapshot()
        assert app.set_value(key, v), app.last_error
        assert app.wait_idle(60), "worker did not finish"
        if app.last_error:
            raise RuntimeError(app.last_error)
        lat.append(1e3 * app.worker.last_latency)
        tm = app.last_outcome.timings
        design.append(tm["design_ms"])
        sim.append(tm["simulate_ms"])
        met.append(tm["metrics_ms"])
        push.append(tm["push_ms"])
        counter.wait_quiet(quiet=0.15, timeout=10)
        b1, _ = counter.snapshot()
        bytes_.append(b1 - b0)
    return {
        "latency_ms": _median(lat), "latency_max_ms": max(lat),
        "design_ms": _median(design), "simulate_ms": _median(sim), "metrics_ms": _median(met),
        "push_ms": _median(push), "bytes_per_update": _median(bytes_),
        "riccati_solves": pipeline.solve_count - solves, "n": len(values),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=20)
    args = p.parse_args(argv)
    n = args.repeats

    t0 = time.perf_counter()
    app = create_app(host="127.0.0.1", port=0)
    print(f"server up in {time.perf_counter() - t0:.1f} s at {app.url} (first result and "
          f"numba compile included)")
    counter = ByteCounter(app.port)
    try:
        counter.wait_quiet(quiet=0.5, timeout=60)
        replay, _ = counter.snapshot()
        print(f"initial page replay to a new client: {replay / 1e6:.2f} MB "
              f"(viser GUI, meshes, plots, plotly.js once)")
        app.playback.pause()

        cases = {
            "re-design (new period each time)":
                ("platform.period", [4.0 + 0.013 * (k + 1) for k in range(n)]),
            "period back and forth (design cached)":
                ("platform.period", [4.5 if k % 2 == 0 else 5.0 for k in range(n)]),
            "initial state only (x)":
                ("initial_state.x", [0.40 + 0.002 * (k % 10) + 0.0001 * k for k in range(n)]),
        }
        results = {}
        for label, (key, values) in cases.items():
            app.load_preset("paper-case1")
            app.wait_idle(60)
            results[label] = _changes(app, key, values, counter)

        print(f"\nchange → plots and scene handed to viser, median over {n} changes")
        print(f"{'case':40s} {'latency':>9s} {'max':>7s} {'design':>8s} {'simulate':>9s} "
              f"{'metrics':>8s} {'push':>6s} {'kB/update':>10s} {'solves':>7s}")
        for label, r in results.items():
            print(f"{label:40s} {r['latency_ms']:7.1f}ms {r['latency_max_ms']:5.0f}ms "
                  f"{r['design_ms']:6.1f}ms {r['simulate_ms']:7.1f}ms {r['metrics_ms']:6.1f}ms "
                  f"{r['push_ms']:4.1f}ms {r['bytes_per_update'] / 1e3:10.1f} "
                  f"{r['riccati_solves']:7d}")

        app.load_preset("paper-case1")
        app.wait_idle(60)
        app.playback.play()
        counter.wait_quiet(quiet=0.3, timeout=10)
        rate, fps = counter.rate(3.0)
        print(f"\nplayback: {rate / 1e3:.1f} kB/s per client, {fps:.0f} websocket frames/s "
              f"(poses at {app.playback.rate_hz:g} Hz, readout at {READOUT_HZ:g} Hz, slider "
              f"at {app.playback.slider_hz:g} Hz)")
        app.playback.pause()
        time.sleep(0.3)
        idle, _ = counter.rate(2.0)
        print(f"paused: {idle / 1e3:.2f} kB/s per client")
        worst = max(r["latency_ms"] for r in results.values())
        print(f"\ntarget ≤ 100 ms median: {'met' if worst <= 100 else 'NOT met'} "
              f"(worst case median {worst:.1f} ms); playback ≤ 200 kB/s: "
              f"{'met' if rate <= 200e3 else 'NOT met'}")
    finally:
        counter.close()
        app.stop()
    return 0 if (worst <= 100 and rate <= 200e3) else 1   # a missed target is an error


if __name__ == "__main__":
    sys.exit(main())
