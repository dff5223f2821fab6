"""The ``orbitland`` command: batch runs and exports without the dashboard.

    orbitland presets
    orbitland simulate --preset paper-case1 --out run.npz [--summary s.json]
    orbitland simulate --config scenario.json --out run.csv
    orbitland export-html --preset paper-case1 --out replay.html [--fps 25] [--speed 1]
    orbitland figures --preset paper-case1 --out DIR [--case 1|2]
    orbitland video --preset paper-case1 --out landing.mp4 [--fps 30] [--speed 4] \
        [--width 1280] [--height 720] [--from 0 --to 60] [--chart y1] [--no-overlay]
    orbitland bench
    orbitland basin --preset paper-case1 --strategy phase-locked --grid 21 \
        --out basin.npz [--png basin.png] [--duration 90]
    orbitland montecarlo --preset paper-case1 --strategy phase-locked --n 1000 \
        --spread mass_error=0.1,inertia_error=0.2 --out mc.npz [--png mc.png]
    orbitland map --preset paper-case1 --strategy phase-locked \
        --x platform.period=2:10:21 --y platform.amplitude=0.1:1.0:21 \
        --out map.npz [--png map.png] [--metric landed]
    orbitland dashboard [--host 127.0.0.1] [--port 8080] [--preset paper-case1]
    orbitland snapshot --preset paper-case1 --t 10 --out frame.png [--page] [--tab Phase]
    orbitland precompile

``python -m orbitland_viz ...`` is the same command. The dashboard, the HTML replay and
the figures need the extras of the same names (``pip install 'orbitland_viz[dashboard]'``);
without them the command says which one to install.

Bad input (an invalid configuration, a bad flag, a missing file) exits with code 2 and
one line naming the problem; no traceback. Ctrl-C exits with code 130 and one line (the
dashboard, once it serves, with 0 within 2 s: :mod:`.dashboard.shutdown`); a reader that
closes stdout's pipe early (``orbitland presets | head``) ends the command quietly.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path
from typing import Any

from . import presets
from .scenario import LANDINGS, LATERALS, MAX_JSON_BYTES, Scenario, ScenarioError

EXIT_USAGE = 2
#: Ctrl-C before a command finished (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130
#: How many runs ``orbitland montecarlo --worst`` writes.
WORST_RUNS = 10
#: The extra that brings each optional module the commands import.
EXTRA_OF = {"viser": "dashboard", "trimesh": "dashboard", "plotly": "dashboard",
            "msgspec": "dashboard", "zstandard": "dashboard", "matplotlib": "figures",
            "dask": "dask", "distributed": "dask", "imageio_ffmpeg": "video", "PIL": "video",
            "playwright": "testing"}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as argparse does, no usage dump
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def _add_source(parser: argparse.ArgumentParser) -> None:
    """--preset or --config, exactly one: where a command's scenario comes from."""
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", help="a preset name (see `orbitland presets`)")
    src.add_argument("--config", help="a JSON file as written by Scenario.to_dict()")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="orbitland", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("presets", help="list the named scenarios")
    s = sub.add_parser("simulate", help="simulate one scenario and write its trajectory")
    _add_source(s)
    s.add_argument("--out", required=True, help="RUN.npz or RUN.csv")
    s.add_argument("--summary", help="write metrics, status and timings as JSON here")
    s.add_argument("--strategy", choices=LANDINGS,
                   help="landing strategy (control.landing); default: the scenario's")
    h = sub.add_parser("export-html", help="write a standalone HTML replay of the 3D landing")
    _add_source(h)
    h.add_argument("--out", required=True, help="REPLAY.html")
    h.add_argument("--fps", type=float, default=25.0,
                   help="frames per second of simulated time (default 25)")
    h.add_argument("--speed", type=float, default=1.0,
                   help="playback speed relative to real time (default 1)")
    _add_video_parser(sub)
    f = sub.add_parser("figures", help="reproduce the paper's figures as PNG and SVG")
    _add_source(f)
    f.add_argument("--out", required=True, help="folder for fig2..fig5 .png/.svg "
                                                "(created if its parent exists)")
    f.add_argument("--case", type=int, choices=(1, 2),
                   help="1: Figs. 2-3, 2: Figs. 4-5 (default: 2 when noise is on)")
    b = sub.add_parser("bench", help="print the design and simulation benchmarks")
    b.add_argument("--repeats", type=int, default=20, help="timed repeats (default 20)")
    b.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    b.add_argument("--quick", action="store_true",
                   help="a smoke run: one baseline method, no empty-cache fresh process")
    m = sub.add_parser("basin", help="sweep the initial x, xdot over a grid: the landing "
                                     "basin (status and touchdown offset per start)")
    _add_source(m)
    m.add_argument("--strategy", choices=LANDINGS,
                   help="the landing strategy (default: the scenario's control.landing)")
    m.add_argument("--grid", type=int, default=21, help="points per axis (default 21)")
    m.add_argument("--axes", default="x,xdot",
                   help="the two initial-state fields swept: x,xdot (default), y,ydot, x,y, "
                        "... (any two of x, y, xdot, ydot)")
    m.add_argument("--lateral", choices=LATERALS,
                   help="control.lateral (default: the scenario's); the y axes need "
                        "'stabilized' to land")
    m.add_argument("--x-range", type=float, nargs=2, default=(-1.0, 1.0),
                   metavar=("LO", "HI"), help="range of the first axis (default -1 1)")
    m.add_argument("--xdot-range", type=float, nargs=2, default=(-1.0, 1.0),
                   metavar=("LO", "HI"), help="range of the second axis (default -1 1)")
    m.add_argument("--duration", type=float,
                   help="task duration, s (default: the scenario's; phase-locked lands from "
                        "every phase within landing.recommended_duration, 50 s for the "
                        "paper's case)")
    m.add_argument("--workers", type=int, help="local processes (default: the cores)")
    m.add_argument("--stop-at-touchdown", action="store_true",
                   help="end each run at touchdown (faster; see basin.sweep)")
    m.add_argument("--out", required=True, help="BASIN.npz")
    m.add_argument("--png", help="write the heat map here (BASIN.png)")
    mc = sub.add_parser("montecarlo", help="sample the uncertainty group (mass, inertia, "
                                           "thrust, wind, delay) and report the landing "
                                           "probability")
    _add_source(mc)
    mc.add_argument("--strategy", choices=LANDINGS,
                    help="the landing strategy (default: the scenario's control.landing)")
    mc.add_argument("--n", type=int, default=1000, help="runs (default 1000)")
    mc.add_argument("--spread", required=True,
                    help="factor=half-width pairs, e.g. mass_error=0.1,inertia_error=0.2,"
                         "wind_gust_intensity=1,measurement_delay=0.02 (see "
                         "orbitland_viz.montecarlo); with sea.enabled every run draws its "
                         "own sea.seed, and 'none' samples the sea seeds alone")
    mc.add_argument("--seed", type=int, default=0, help="sampling seed (default 0)")
    mc.add_argument("--duration", type=float, help="task.duration override, s")
    mc.add_argument("--workers", type=int, help="local processes (default: the cores)")
    mc.add_argument("--scheduler", help="a Dask scheduler address (tcp://host:8786): run "
                                        "there instead of on local processes")
    mc.add_argument("--out", required=True, help="MC.npz")
    mc.add_argument("--png", help="write the histograms and the sensitivity here (MC.png)")
    mc.add_argument("--worst", help=f"write the {WORST_RUNS} worst runs (failures first, then the "
                    "largest offsets) with their scenarios as JSON")
    _add_map_parser(sub)
    _add_snapshot(sub)
    sub.add_parser("precompile", help="compile the closed loop into numba's cache now "
                                      "(install time), so the first run loads it")
    # Listed for --help; main() hands everything after "dashboard" to the dashboard's own
    # parser (the one of `python app.py`), so the two take the same flags.
    sub.add_parser("dashboard", add_help=False,
                   help="start the live dashboard (as python app.py; "
                        "orbitland dashboard --help for its flags)")
    return p


def _terminal_progress(unit: str):
    """A sweep's progress callback: "k/n <unit>" on stderr, when it is a terminal."""
    show = sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if show:
            print(f"\r  {done}/{total} {unit}", end="" if done < total else "\n",
                  file=sys.stderr, flush=True)

    return progress


@contextlib.contextmanager
def _scheduler_executor(address: str | None):
    """The executor of the Dask scheduler at ``address`` (closed after), or None: the
    sweep's local pool."""
    if not address:
        yield None
        return
    from distributed import Client

    client = Client(address)
    try:
        yield client.get_executor()
    finally:
        client.close()


def _add_map_parser(sub: argparse._SubParsersAction) -> None:
    from .maps import COLOUR_BY

    p = sub.add_parser("map", help="design and run a grid over any two numeric fields "
                                   "(e.g. platform.period and platform.amplitude)")
    _add_source(p)
    p.add_argument("--x", required=True, metavar="FIELD=LO:HI:N",
                   help="the first field and its grid, e.g. platform.period=2:10:21; a "
                        "vector entry is written with its index from 0: gains.theta[2]")
    p.add_argument("--y", required=True, metavar="FIELD=LO:HI:N",
                   help="the second field, e.g. platform.amplitude=0.1:1.0:21")
    p.add_argument("--strategy", choices=LANDINGS,
                   help="the landing strategy (default: the scenario's control.landing)")
    p.add_argument("--duration", type=float, help="task.duration override, s")
    p.add_argument("--metric", choices=COLOUR_BY, default="status",
                   help="what the PNG is coloured by (default: status, the outcome)")
    p.add_argument("--workers", type=int, help="local processes (default: the cores)")
    p.add_argument("--scheduler", help="a Dask scheduler address (tcp://host:8786): run "
                                       "there instead of on local processes")
    p.add_argument("--out", required=True, help="MAP.npz")
    p.add_argument("--png", help="write the map here (MAP.png)")


def _map(args: argparse.Namespace) -> int:
    from . import maps

    out = _output_path("--out", args.out, (".npz",))
    png = _output_path("--png", args.png, (".png",)) if args.png else None
    scenario = load_scenario(args.preset, args.config)
    x, y = maps.Axis.parse(args.x), maps.Axis.parse(args.y)
    with _scheduler_executor(args.scheduler) as executor:
        result = maps.sweep(scenario, x=x, y=y, strategy=args.strategy,
                            duration=args.duration, executor=executor,
                            workers=args.workers, progress=_terminal_progress("cells"))
    result.save_npz(out)
    print(f"{result.summary_line()} -> {out}")
    refused = result.message[result.status < 0]
    if refused.size:
        print(f"e.g. refused: {_one_line(refused.flat[0])}")
    if png is not None:
        backend = result.save_png(png, args.metric)
        how = "matplotlib" if backend == "matplotlib" else "numpy PNG writer"
        print(f"map by {args.metric} ({how}) -> {png}")
    return 0


def _add_snapshot(sub: argparse._SubParsersAction) -> None:
    from .testing.snapshot import TABS

    sn = sub.add_parser("snapshot", help="one frame of the dashboard in headless Chromium, "
                                         "as a PNG (golden images, docs)")
    _add_source(sn)
    sn.add_argument("--t", type=float, default=0.0, metavar="SECONDS",
                    help="timeline time of the frame (default 0)")
    sn.add_argument("--out", required=True, help="FRAME.png")
    sn.add_argument("--page", action="store_true",
                    help="the whole window (default: the 3D view alone)")
    sn.add_argument("--tab", choices=TABS, help="with --page: the results tab to show")
    sn.add_argument("--width", type=int, default=1280, help="window width (default 1280)")
    sn.add_argument("--height", type=int, default=800, help="window height (default 800)")


def _snapshot(args: argparse.Namespace) -> int:
    import math

    out = _output_path("--out", args.out, (".png",))
    if args.tab and not args.page:
        raise _UsageError(f"--tab {args.tab}: only with --page (the 3D view has no tabs)")
    for flag, value in (("--width", args.width), ("--height", args.height)):
        if not 200 <= value <= 4096:
            raise _UsageError(f"{flag} {value}: must be in [200, 4096] px")
    scenario = load_scenario(args.preset, args.config)
    end = scenario.task.duration
    if not (math.isfinite(args.t) and 0.0 <= args.t <= end):
        raise _UsageError(f"--t {args.t:g}: must be in [0, {end:g}] s (the task's duration)")
    from .testing.browser import browser_unavailable
    from .testing.snapshot import take_snapshot

    reason = browser_unavailable()
    if reason:
        raise _UsageError(f"snapshot needs headless Chromium: {reason}")
    png = take_snapshot(scenario, args.t, page=args.page, tab=args.tab,
                        viewport={"width": args.width, "height": args.height},
                        preset=args.preset)
    out.write_bytes(png)
    print(f"frame at t = {args.t:g} s -> {out}")
    return 0


def _dashboard(argv: list[str]) -> int:
    from .dashboard.app import main as dashboard_main

    return dashboard_main(argv, prog="orbitland dashboard")


def load_scenario(preset: str | None, config: str | None) -> Scenario:
    """The scenario of ``--preset`` or ``--config``; raises ScenarioError or OSError."""
    if preset is not None:
        return presets.get(preset)
    path = Path(config)
    if path.exists() and not path.is_file():
        raise _UsageError(f"--config {config}: is not a regular file")
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {config}")
    if path.stat().st_size > MAX_JSON_BYTES:
        raise ScenarioError("config", config, f"JSON must be at most {MAX_JSON_BYTES} bytes")
    with path.open("rb") as f:  # read no more than the cap even if the file grows meanwhile
        return Scenario.from_json(f.read(MAX_JSON_BYTES + 1))


def _output_path(flag: str, given: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Check, before any work, that the file the user named can be written where named
    and, given ``suffixes``, that its name ends in one of them."""
    path = Path(given)
    if not path.parent.is_dir():
        raise _UsageError(f"{flag} {given}: the folder {path.parent} does not exist")
    if path.is_dir():
        raise _UsageError(f"{flag} {given}: is a folder, not a file")
    _check_writable(flag, given, path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise _UsageError(f"{flag} {given}: the file must end in {' or '.join(suffixes)}")
    return path


def _check_writable(flag: str, given: str, path: Path) -> None:
    """Open ``path`` for writing without changing it (os.access says yes to root even on
    read-only spots): an existing file is opened for update and left as it is; a new one
    is created and removed again at once, in the folder the user named."""
    try:
        if path.exists():
            with path.open("r+b"):
                pass
        else:
            with path.open("xb"):
                pass
            path.unlink()
    except OSError as exc:
        raise _UsageError(f"{flag} {given}: cannot be written ({exc.strerror or exc})"
                          ) from None


def _simulate(args: argparse.Namespace) -> int:
    from .pipeline import DesignError, run

    out = _output_path("--out", args.out, (".npz", ".csv"))
    summary = _output_path("--summary", args.summary) if args.summary else None
    if summary is not None and summary.resolve() == out.resolve():
        raise _UsageError(f"--summary {args.summary}: must not be the same file as --out")
    scenario = load_scenario(args.preset, args.config)
    if args.strategy:
        scenario = scenario.with_values("control.landing", args.strategy)
    try:
        result = run(scenario)
    except DesignError as exc:
        print(f"orbitland: design failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    if out.suffix.lower() == ".npz":
        result.save_npz(out)
    else:
        result.save_csv(out)
    if summary is not None:
        summary.write_text(json.dumps(result.summary(), indent=2, default=str))
    print(f"{result.status}: {result.metrics.verdict} "
          f"(design {1e3 * result.timings['design_s']:.1f} ms, "
          f"simulate {1e3 * result.timings['simulate_s']:.1f} ms) -> {out}")
    note = _duration_note(result.scenario)
    if note:
        print(note)
    return 0 if result.ok else 3


def _duration_note(scenario: Scenario) -> str | None:
    """For phase-locked with a task shorter than ``landing.recommended_duration``: why
    some starts will not land within it."""
    from .landing import PhaseLockParams, lock_time_bound, recommended_duration

    if scenario.control.landing != "phase-locked":
        return None
    need = recommended_duration(scenario)
    if scenario.task.duration >= need:
        return None
    lock = lock_time_bound(PhaseLockParams.from_scenario(scenario))
    return (f"note: task.duration = {scenario.task.duration:g} s; phase-locked needs about "
            f"{need:g} s to land from every phase (it descends on the plan's ramp while "
            f"the phase locks, by ~{lock:.0f} s from the slowest phase, and waits "
            f"{scenario.control.lock_hold_height:g} m above the plate until then)")


def _run_or_report(scenario: Scenario):
    """The run of ``scenario``, or None after printing why its design failed."""
    from .pipeline import DesignError, run

    try:
        return run(scenario)
    except DesignError as exc:
        print(f"orbitland: design failed: {_one_line(exc)}", file=sys.stderr)
        return None


def _export_html(args: argparse.Namespace) -> int:
    import math

    out = _output_path("--out", args.out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise _UsageError(f"--out {args.out}: the file must end in .html")
    if not (math.isfinite(args.fps) and 1.0 <= args.fps <= 120.0):
        raise _UsageError(f"--fps {args.fps:g}: must be in [1, 120]")
    if not (math.isfinite(args.speed) and 0.05 <= args.speed <= 100.0):
        raise _UsageError(f"--speed {args.speed:g}: must be in [0.05, 100]")
    scenario = load_scenario(args.preset, args.config)
    result = _run_or_report(scenario)
    if result is None:
        return 1
    from .replay import MAX_FRAMES, export_html

    frames = (float(result.t[-1] - result.t[0])) * args.fps + 2
    if frames > MAX_FRAMES:
        raise _UsageError(f"--fps {args.fps:g}: {frames:.0f} frames for this run; at most "
                          f"{MAX_FRAMES} (lower --fps)")
    html = export_html(result, out, fps=args.fps, speed=args.speed)
    print(f"{result.status}: {result.metrics.verdict} -> {out} ({len(html) / 1e6:.1f} MB)")
    return 0


def _add_video_parser(sub: Any) -> None:
    v = sub.add_parser("video", help="render the 3D scene of a run to MP4, WebM or GIF")
    _add_source(v)
    v.add_argument("--out", required=True, help="VIDEO.mp4, VIDEO.webm or VIDEO.gif")
    v.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    v.add_argument("--speed", type=float, default=4.0,
                   help="seconds of the run per second of video (default 4)")
    v.add_argument("--width", type=int, default=1280, help="pixels (even; default 1280)")
    v.add_argument("--height", type=int, default=720, help="pixels (even; default 720)")
    v.add_argument("--from", dest="start", type=float, default=0.0,
                   help="start time in the run, s (default 0)")
    v.add_argument("--to", dest="end", type=float, default=None,
                   help="end time in the run, s (default: the run's end)")
    v.add_argument("--chart", default=None,
                   help="put one chart beside the scene: y1, y2, y34, I, x, y, u, tau, ...")
    v.add_argument("--no-overlay", action="store_true", help="leave out the time and verdict")
    v.add_argument("--strategy", choices=LANDINGS,
                   help="landing strategy (control.landing); default: the scenario's")


def _video(args: argparse.Namespace) -> int:
    """``orbitland video``: every flag is checked before the simulation and the render."""
    from .video import VideoSettings, video_format

    out = _output_path("--out", args.out)
    try:
        video_format(out)
        settings = VideoSettings(fps=args.fps, speed=args.speed, width=args.width,
                                 height=args.height, start=args.start, end=args.end,
                                 overlay=not args.no_overlay, chart=args.chart)
    except ScenarioError as exc:
        raise _UsageError(f"--{exc.path} {_shown(exc.value)}: {exc.allowed}") from None
    scenario = load_scenario(args.preset, args.config)
    if args.strategy:
        scenario = scenario.with_values("control.landing", args.strategy)
    duration = scenario.task.duration
    for flag, value in (("--from", settings.start), ("--to", settings.end)):
        if value is not None and value > duration:
            raise _UsageError(f"{flag} {value:g}: must be within the task's duration, "
                              f"{duration:g} s")
    import importlib

    needed = ("imageio_ffmpeg", "PIL", "trimesh", *(("matplotlib",) if args.chart else ()))
    for module in needed:   # before the minutes of work
        importlib.import_module(module)
    result = _run_or_report(scenario)
    if result is None:
        return 1
    from .video import frame_times, render

    try:
        total = len(frame_times(float(result.t[-1]), settings))
    except ScenarioError as exc:
        raise _UsageError(f"--{exc.path} {_shown(exc.value)}: {exc.allowed}") from None
    if settings.end is not None and settings.end > result.t[-1]:
        print(f"note: the run ends at {result.t[-1]:.2f} s ({result.status}); the video "
              f"stops there", file=sys.stderr)
    bar = _ProgressBar(total)
    video = render(result, out, settings, progress=bar)
    bar.done()
    print(f"{result.status}: {result.metrics.verdict} -> {out} ({video.frames} frames, "
          f"{video.frames / settings.fps:.1f} s of video at {settings.fps:g} fps, rendered "
          f"in {video.seconds:.1f} s)")
    return 0


def _shown(value: Any) -> str:
    """A flag's value as typed: 0 for 0.0, 1280 for 1280."""
    return f"{value:g}" if isinstance(value, float) else str(value)


class _ProgressBar:
    """``[#####-----] 123/450 frames, 12.3 s`` on stderr, redrawn in place on a terminal
    and at every tenth otherwise (a log file gets ten lines, not 450)."""

    def __init__(self, total: int) -> None:
        import time

        self.total, self.t0, self._time = total, time.monotonic(), time.monotonic
        self.tty = sys.stderr.isatty()
        self._last = -1

    def __call__(self, done: int, total: int) -> None:
        tenth = 10 * done // max(total, 1)
        if not self.tty and tenth == self._last:
            return
        self._last = tenth
        width = 30
        fill = width * done // max(total, 1)
        line = (f"[{'#' * fill}{'-' * (width - fill)}] {done}/{total} frames, "
                f"{self._time() - self.t0:.1f} s")
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n",
              file=sys.stderr, flush=True)

    def done(self) -> None:
        if self.tty:
            print(file=sys.stderr)


def _figures(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise _UsageError(f"--out {args.out}: is a file, not a folder")
    if not out.exists() and not out.parent.is_dir():
        raise _UsageError(f"--out {args.out}: the folder {out.parent} does not exist")
    try:
        from . import figures
        figures.require_matplotlib()
    except ImportError as exc:
        raise _UsageError(str(exc)) from None
    scenario = load_scenario(args.preset, args.config)
    result = _run_or_report(scenario)
    if result is None:
        return 1
    out.mkdir(exist_ok=True)
    paths = figures.write_paper_figures(result, out, case=args.case)
    print(f"{result.status}: {result.metrics.verdict} -> "
          + ", ".join(str(p) for p in paths))
    return 0


def _basin(args: argparse.Namespace) -> int:
    from . import basin
    from .landing import recommended_duration
    from .pipeline import DesignError

    out = _output_path("--out", args.out, (".npz",))
    # Each output has its own suffix, so the two can never be the same file.
    png = _output_path("--png", args.png, (".png",)) if args.png else None
    scenario = load_scenario(args.preset, args.config)
    if args.lateral:
        scenario = scenario.with_values("control.lateral", args.lateral)
    strategy = args.strategy or scenario.control.landing
    progress = _terminal_progress("starts")
    try:
        result = basin.sweep(scenario, strategy=strategy, grid=args.grid,
                             x_range=tuple(args.x_range), xdot_range=tuple(args.xdot_range),
                             duration=args.duration, workers=args.workers,
                             stop_at_touchdown=args.stop_at_touchdown, progress=progress,
                             axes=args.axes)
    except DesignError as exc:
        print(f"orbitland: design failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    result.save_npz(out)
    print(f"{result.summary_line()} -> {out}")
    note = _duration_note(result.scenario)
    if note:
        print(f"{note} (--duration {recommended_duration(result.scenario):g})")
    if png is not None:
        backend = result.save_png(png)
        print(f"heat map ({'matplotlib' if backend == 'matplotlib' else 'numpy PNG writer'})"
              f" -> {png}")
    return 0


def _montecarlo(args: argparse.Namespace) -> int:
    from . import montecarlo
    from .pipeline import DesignError

    out = _output_path("--out", args.out, (".npz",))
    # each output has its own suffix, so no two can be the same file
    png = _output_path("--png", args.png, (".png",)) if args.png is not None else None
    worst = (_output_path("--worst", args.worst, (".json",)) if args.worst is not None
             else None)
    spread = montecarlo.parse_spread(args.spread)
    scenario = load_scenario(args.preset, args.config)
    base = montecarlo.validate(scenario, spread, args.n, args.seed, strategy=args.strategy,
                               duration=args.duration, workers=args.workers)
    try:
        with _scheduler_executor(args.scheduler) as executor:
            result = montecarlo.run(base, spread, args.n, seed=args.seed, executor=executor,
                                    workers=args.workers,
                                    progress=_terminal_progress("runs"))
    except DesignError as exc:
        print(f"orbitland: design failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    result.save_npz(out)
    print(f"{result.summary_line()} -> {out}")
    if worst is not None:
        worst.write_text(json.dumps(result.worst(WORST_RUNS), indent=2))
        print(f"worst runs (scenario JSON for --config replay) -> {worst}")
    if png is not None:
        result.save_png(png)
        print(f"histograms -> {png}")
    return 0


def _presets() -> int:
    """Each preset: its name and title on one line, then its lesson, wrapped and indented."""
    import textwrap

    for name in presets.names():
        print(f"{name}: {presets.title(name)}")
        print(textwrap.fill(presets.describe(name), width=88, initial_indent="    ",
                            subsequent_indent="    ", break_on_hyphens=False))
        print()
    return 0


def _one_line(exc: BaseException) -> str:
    """The message on one line, whatever newlines a value or a solver put into it."""
    return " ".join(str(exc).split())


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        if argv[:1] == ["dashboard"]:
            return _dashboard(argv[1:])
        args = _parser().parse_args(argv)
        if args.command == "presets":
            return _presets()
        if args.command == "simulate":
            return _simulate(args)
        if args.command == "export-html":
            return _export_html(args)
        if args.command == "figures":
            return _figures(args)
        if args.command == "video":
            return _video(args)
        if args.command == "basin":
            return _basin(args)
        if args.command == "montecarlo":
            return _montecarlo(args)
        if args.command == "map":
            return _map(args)
        if args.command == "snapshot":
            return _snapshot(args)
        if args.command == "precompile":
            import os

            from .numba_cache import warm

            print(f"orbitland: the closed loop is compiled and cached ({warm():.1f} s; "
                  f"NUMBA_CACHE_DIR={os.environ.get('NUMBA_CACHE_DIR') or 'not set'})")
            return 0
        if args.command == "bench":
            from .bench import main as bench_main

            if args.repeats < 1:
                raise _UsageError(f"--repeats {args.repeats}: must be at least 1")
            return bench_main(repeats=args.repeats, check=args.check, quick=args.quick)
    except _UsageError as exc:
        print(f"orbitland: {_one_line(exc)}", file=sys.stderr)
    except ScenarioError as exc:
        print(f"orbitland: invalid configuration: {_one_line(exc)}", file=sys.stderr)
    except ModuleNotFoundError as exc:
        extra = EXTRA_OF.get((exc.name or "").split(".")[0])
        if extra is None:
            raise
        print(f"orbitland: {argv[0]} needs the '{extra}' extra ({exc.name} is not "
              f"installed): pip install 'orbitland_viz[{extra}]'", file=sys.stderr)
    except BrokenPipeError:
        return _reader_gone()
    except KeyboardInterrupt:
        print("orbitland: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (OSError, UnicodeDecodeError) as exc:
        print(f"orbitland: {_one_line(exc)}", file=sys.stderr)
    return EXIT_USAGE


def _reader_gone() -> int:
    """stdout's reader has closed the pipe (``orbitland presets | head``): end quietly, as
    the command the reader stopped. The rest of the output is pointed at /dev/null so that
    the interpreter's final flush of stdout does not complain about the pipe again."""
    import os

    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
