"""The floor under the dashboard's keypress-to-plot latency: viser showing the dashboard's
content, nothing computed per change.

``python benchmarks/latency_floor_app.py --port N`` serves a viser page with what a change
of the dashboard shows, built by the dashboard's own views and controls: the eleven uPlot
charts of the Plots tab in a right-hand panel (:class:`TimeSeries`), the 3D scene with the
quadrotor, the plate, the outline and the trail (:class:`SceneView`), the shared timeline
(:class:`Playback`, poses at 30 Hz while playing) and the "T period (s)" slider. Two runs
of the paper's case 1 (T = 4 s and 5 s) are computed once at start-up; the slider then
swaps them, the charts in a batch of their own and then the scene, the timeline and the
Reset View pose, as the dashboard's push does, and writes the dashboard's timing line.
Nothing is designed, simulated or measured per change, and no other tab is updated, so
what ``bench_browser_latency.py`` measures here is viser's client and this browser drawing the
dashboard's content; the dashboard's figure over this one is its own cost per change.

``--bare`` serves the earlier, smaller floor instead: eight synthetic 2000-sample charts
of two series each, a box and a plate, poses of the box at 30 Hz and no scene change per
change. It is what viser costs for a page of that shape, not for the dashboard's content.
"""

from __future__ import annotations

import argparse
import math
import threading
import time

import numpy as np
import viser

from orbitland_viz import pipeline, presets
from orbitland_viz.dashboard.app import (
    dock_panels,
    reset_view_to,
    send_alone,
)
from orbitland_viz.dashboard.camera_framing import ClientFraming
from orbitland_viz.dashboard.playback import RATE_HZ, Playback
from orbitland_viz.dashboard.plots import MAX_POINTS, TimeSeries
from orbitland_viz.dashboard.scene import SceneView, configure_lighting
from orbitland_viz.dashboard.status import timings_text

CHARTS = 8
PERIODS = (4.0, 5.0)


def status_line(push_ms: float, value: float) -> str:
    """The dashboard's timing line with nothing computed, and the period shown."""
    nothing = {"design_ms": 0.0, "design_cached": True, "simulate_ms": 0.0,
               "metrics_ms": 0.0, "push_ms": push_ms}
    return f"{timings_text(nothing)} · T = {value:g} s"


def content_floor(server: viser.ViserServer) -> None:
    """The dashboard's Plots tab, scene and timeline, two precomputed runs swapped."""
    base = presets.paper_case1()
    runs = [pipeline.run(base.with_values("platform.period", T)) for T in PERIODS]
    gui = server.gui
    gui.configure_theme(control_width="large", show_share_button=False,
                        titlebar_content=None, dark_mode=False)
    status = gui.add_markdown("")
    scene = SceneView(server)
    with gui.add_folder("Timeline"):
        playback = Playback(server, scene)
    with gui.add_folder("Setup"):
        # the dashboard's own control: a slider with its number box
        period = gui.add_slider("T period (s)", min=1.0, max=20.0, step=0.1,
                                initial_value=PERIODS[1])
    panel = gui.add_panel()
    with panel.add_tab("Plots", viser.Icon.CHART_LINE):
        plots = TimeSeries(gui, None, server)
    dock_panels(gui, panel)   # the dashboard's layout: its charts at their width
    lock = threading.Lock()

    def show(value: float) -> None:
        # Whatever is typed, the other run: its data differ from those on screen.
        run = runs[0] if value < 4.5 else runs[1]
        with lock:
            t0 = time.perf_counter()
            with playback.held():
                send_alone(server, lambda: plots.show(run))
            playback.set_run(run, scene.show(run))
            reset_view_to(server, scene.framing)
            push = 1e3 * (time.perf_counter() - t0)
        status.content = status_line(push, value)

    period.on_update(lambda e: show(float(e.target.value)))
    show(PERIODS[1])
    server.on_client_connect(lambda client: ClientFraming(scene, client).start())


def bare_chart_data(period: float, k: int) -> tuple[np.ndarray, ...]:
    t = np.linspace(0.0, 60.0, MAX_POINTS)
    return t, np.sin(2 * np.pi * t / period + k), 0.5 * np.cos(2 * np.pi * t / period)


def bare_floor(server: viser.ViserServer) -> None:
    """Eight synthetic charts, a box and a plate: the floor of a page of that shape."""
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
    charts = [gui.add_uplot(data=bare_chart_data(5.0, k),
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
                chart.data = bare_chart_data(value, k)

        with lock:  # as Playback.held(): no pose joins the charts' batch
            send_alone(server, send)
        status.content = status_line(1e3 * (time.perf_counter() - t0), value)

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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8090)
    p.add_argument("--bare", action="store_true",
                   help="the earlier floor: eight synthetic charts, no scene change")
    args = p.parse_args()
    server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
    (bare_floor if args.bare else content_floor)(server)
    print(f"orbitland latency floor: http://{args.host}:{server.get_port()}", flush=True)
    while True:
        time.sleep(3600)


if __name__ == "__main__":
    main()
