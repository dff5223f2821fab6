"""One scenario per capability of the compiled loop, and the SHA-256 of every array its run
returns: the safety net of the loop's redesign into stages (docs/architecture.md).

The expected digests in ``loop_fingerprints.json`` were written by the loop *before* the
redesign (the commit named in the file), not by the code under test: a stage that changes
the order of one floating-point operation changes a digest. A change of the design's
round-off changes them too, although the loop computes the same: then
``benchmarks/loop_equivalence.py`` runs the old loop and this one on the very same
designs, and only if every array agrees are the digests regenerated
(``python tests/loop_fingerprints.py --write``), with a note in the file and the commit.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

import orbitland_viz as ov
from orbitland_viz import presets
from orbitland_viz.scenario import Estimation, Platform, Scenario, Uncertainty

DIGESTS = Path(__file__).with_name("loop_fingerprints.json")
#: The Run arrays the compiled loop fills (directly or through the plate's model).
FIELDS = ("t", "state", "zeta", "inputs", "z_ref", "platform_x", "platform_y",
          "phase_error", "slope_modulation", "locked", "platform_estimate")


def _short(s: Scenario, duration: float, **task) -> Scenario:
    return s.replace(task=dataclasses.replace(s.task, duration=duration, **task))


def _case1() -> Scenario:
    return presets.get("paper-case1")


def _case2() -> Scenario:
    return presets.get("paper-case2")


def _phase_locked_far() -> Scenario:
    return (_case1().with_values("control.landing", "phase-locked")
            .with_values("initial_state.x", -0.8).with_values("initial_state.xdot", 0.9))


def _lateral() -> Scenario:
    return _short(_case2().with_values("control.lateral", "stabilized")
                  .with_values("initial_state.y", 0.3), 30.0)


def _sideways() -> Scenario:
    return (_case1().with_values("control.lateral", "stabilized")
            .with_values("control.landing", "phase-locked")
            .with_values("platform.amplitude_y", 0.3).with_values("platform.phase_y", 1.0))


def _pitch_phase_schedule() -> Scenario:
    return _short(_case1().with_values("control.family", "pitch")
                  .with_values("control.schedule", "phase"), 30.0)


def _rigid_body() -> Scenario:
    s = _case1().with_values("sim.plant", "rigid_body")
    return _short(s.with_values("initial_state.phi", 0.2).with_values("initial_state.phidot",
                                                                       0.5), 30.0)


def _uncertain_observer() -> Scenario:
    un = Uncertainty(mass_error=0.1, thrust_gain_error=-0.05, wind_mean=(0.5, -0.4, 0.2),
                     wind_gust_intensity=0.5, gust_seed=3, measurement_delay=0.01)
    s = _case2().replace(uncertainty=un)
    return _short(s.with_values("control.disturbance_observer", 4.0)
                  .with_values("control.landing", "phase-locked"), 40.0)


def _observer_lateral_rigid() -> Scenario:
    un = Uncertainty(mass_error=-0.1, inertia_error=0.2, wind_mean=(0.3, 0.6, 0.0))
    s = (_case1().replace(uncertainty=un).with_values("control.disturbance_observer", 3.0)
         .with_values("control.lateral", "stabilized").with_values("sim.plant", "rigid_body"))
    return _short(s, 20.0)


def _harmonics_paper() -> Scenario:
    ph = math.pi / 4
    return _case1().replace(platform=Platform(harmonics=((3, 0.05, 3 * ph + math.pi),
                                                         (5, 0.01, 5 * ph))))


def _harmonics_locked() -> Scenario:
    return (_case1().replace(platform=Platform(harmonics=((2, 0.075, 0.3),)))
            .with_values("control.landing", "phase-locked")
            .with_values("initial_state.x", 0.6))


def _drift() -> Scenario:
    return _case1().replace(platform=Platform(period_rate=0.01, amplitude_rate=0.004))


def _estimation() -> Scenario:
    return _case1().replace(platform=Platform(period_rate=0.01, amplitude_rate=0.004),
                            estimation=Estimation(enabled=True, initial_period_error=0.15))


def _estimation_locked() -> Scenario:
    return _short(_estimation().with_values("control.landing", "phase-locked")
                  .with_values("initial_state.x", -0.5), 40.0)


def _printed_kappa2() -> Scenario:
    return _short(_case1().with_values("control.kappa2", "printed"), 20.0)


CASES: dict[str, Callable[[], Scenario]] = {
    "paper-case1": _case1,
    "paper-case2": _case2,
    "phase-locked": _phase_locked_far,
    "lateral": _lateral,
    "sideways-plate": _sideways,
    "pitch-phase-schedule": _pitch_phase_schedule,
    "rigid-body": _rigid_body,
    "uncertainty-observer": _uncertain_observer,
    "observer-lateral-rigid": _observer_lateral_rigid,
    "harmonics": _harmonics_paper,
    "harmonics-phase-locked": _harmonics_locked,
    "drift": _drift,
    "estimation": _estimation,
    "estimation-phase-locked": _estimation_locked,
    "printed-kappa2": _printed_kappa2,
}


def digest(a: np.ndarray | None) -> str:
    """SHA-256 of the array's bytes with its dtype and shape (None: the string "none")."""
    if a is None:
        return "none"
    a = np.ascontiguousarray(a)
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def fingerprint(run) -> dict[str, str]:
    """The digest of each of :data:`FIELDS` of a Run, and its status."""
    out = {f: digest(getattr(run, f)) for f in FIELDS}
    out["status"] = run.status
    return out


#: Basin maps: the sweep's runner re-uses the loop's buffers and stops at touchdown.
BASINS: dict[str, tuple[Callable[[], Scenario], str]] = {
    "basin-paper": (_case1, "paper"),
    "basin-phase-locked": (_case1, "phase-locked"),
    "basin-lateral": (_sideways, "phase-locked"),
}


def basin_fingerprint(name: str) -> dict[str, str]:
    """The digest of every array of a 5×5 map (serial, stopping at touchdown)."""
    from orbitland_viz import basin
    make, strategy = BASINS[name]
    res = basin.sweep(make(), strategy=strategy, grid=5, workers=1, stop_at_touchdown=True)
    return {f.name: digest(getattr(res, f.name)) for f in dataclasses.fields(res)
            if isinstance(getattr(res, f.name), np.ndarray)}


def compute(name: str) -> dict[str, str]:
    if name in BASINS:
        return basin_fingerprint(name)
    return fingerprint(ov.run(CASES[name]()))


def load() -> dict:
    return json.loads(DIGESTS.read_text())


if __name__ == "__main__":
    import subprocess
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            check=True).stdout.strip()
    got = {name: compute(name) for name in [*CASES, *BASINS]}
    if "--write" in sys.argv:
        DIGESTS.write_text(json.dumps({"baseline_commit": commit, "cases": got}, indent=1)
                           + "\n")
    else:
        want = load()["cases"]
        bad = [n for n in got if want.get(n) != got[n]]
        print("differ:", bad or "none")
        sys.exit(1 if bad else 0)
