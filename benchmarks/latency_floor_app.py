"""The floor under the dashboard's keypress-to-plot latency: viser alone, nothing computed.

``python benchmarks/latency_floor_app.py --port N`` serves a bare viser page shaped like the
dashboard where it matters for the browser: a "period" number box; eight uPlot charts of
2000 samples each (the first titled "x and the platform (floor)"), re-sent on every change
as the dashboard does, in a batch of their own; a status line with the dashboard's timing
format after them; a quadrotor-sized box and a plate as ``/quadrotor`` and ``/platform``
under the dashboard's lights and a grid; and a Pause/Play button that streams poses at the
dashboard's 30 Hz. A change costs the server well under a millisecond, so what
``bench_browser_latency.py`` measures here is viser's client and this browser.
"""

from __future__ import annotations

import argparse
import math
import threading
import time

import numpy as np
import viser

from orbitland_viz.dashboard.app import send_alone
from orbitland_viz.dashboard.playback import RATE_HZ
from orbitland_viz.dashboard.plots import MAX_POINTS
from orbitland_viz.dashboard.scene import configure_lighting

CHARTS = 8


def chart_data(period: float, k: int) -> tuple[np.ndarray, ...]:
    t = np.linspace(0.0, 60.0, MAX_POINTS)
    return t, np.sin(2 * np.pi * t / period + k), 0.5 * np.cos(2 * np.pi * t / period)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8090)
    args = p.parse_args()
    server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
    configure_lighting(server.scene)
    server.scene.add_grid("/ground", width=6.0, height=6.0, cell_size=0.25, plane="xy")
    quad = server.scene.add_box("/quadrotor", color=(200, 60, 40), dimensions=(0.5, 0.5, 0.1),
                                position=(0.0, 0.0, 1.5))
    server.scene.add_box("/platform", color=(90, 90, 100), dimensions=(0.5, 0.5, 0.05),
                         position=(0.0, 0.0, 0.75))
    gui = server.gui
    status = gui.add_markdown("")
    play = gui.add_button("Pause")
    period = gui.add_number("period", 5.0, min=1.0, max=20.0, step=0.1)
    charts = [gui.add_uplot(data=chart_data(5.0, k),
                            series=({"label": "t"}, {"label": "a", "stroke": "blue"},
                                    {"label": "b", "stroke": "red"}),
                            title="x and the platform (floor)" if k == 0 else f"chart {k}",
                            scales={"x": {"time": False}}, aspect=2.0)
              for k in range(CHARTS)]
    playing = threading.Event()
    playing.set()
    lock = threading.Lock()

    def show(value: float) -> None:
        t0 = time.perf_counter()
        def send() -> None:
            for k, chart in enumerate(charts):
                chart.data = chart_data(value, k)

        with lock:  # as Playback.held(): no pose joins the charts' batch
            send_alone(server, send)
        push = 1e3 * (time.perf_counter() - t0)
        status.content = (f"design 0.0 ms (cached) · simulate 0.0 ms · metrics 0.0 ms · "
                          f"push {push:.1f} ms · T = {value:g} s")

    period.on_update(lambda e: show(float(e.target.value)))

    def toggle(_e: object) -> None:
        if playing.is_set():
            playing.clear()
            play.label = "Play"
        else:
            playing.set()
            play.label = "Pause"

    play.on_click(toggle)
    show(5.0)

    def tick() -> None:
        t = 0.0
        while True:
            time.sleep(1.0 / RATE_HZ)
            if not playing.is_set():
                continue
            t += 1.0 / RATE_HZ
            with lock:
                quad.position = (0.5 * math.sin(t), 0.0, 1.5 - 0.2 * math.sin(0.3 * t))

    threading.Thread(target=tick, daemon=True).start()
    print(f"orbitland latency floor: http://{args.host}:{server.get_port()}", flush=True)
    while True:
        time.sleep(3600)


if __name__ == "__main__":
    main()
