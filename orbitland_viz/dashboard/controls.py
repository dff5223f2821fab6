"""The setup controls: one GUI input per Scenario field, validated by the Scenario itself.

Each input is described by a :class:`FieldSpec` (its Scenario path, label with units, and
the conversion between what the GUI shows and what the Scenario stores, e.g. degrees in the
GUI and radians in the Scenario). A change goes through one function,
:meth:`Controls.set_value`, whether it comes from a browser or from code:

1. the new value is applied to a copy of the last valid scenario with
   :meth:`Scenario.with_values`, which validates it;
2. if that raises :class:`ScenarioError`, the input is put back to the last valid value
   and the error text (field, value, allowed range) is shown — so the controls never hold a
   setting the core would reject;
3. otherwise the new scenario becomes the current one and is handed to ``on_change``
   (the worker) — inside the same lock, so the order of generations is the order of edits.

Server-side assignments (revert, preset, reset) set a thread-local flag so the callbacks
that viser runs synchronously for them are ignored instead of looping back.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import viser

from .. import plate_motion, presets, vessels
from ..scenario import (
    CONSTRAINT_FAMILIES,
    DECK_TIMINGS,
    HARMONIC_FIELDS,
    HARMONIC_ORDERS,
    KAPPA2_FORMS,
    LANDINGS,
    LATERALS,
    MAX_HARMONICS,
    MAX_TILT_DEG,
    PLANTS,
    SCHEDULES,
    Scenario,
    ScenarioError,
)
from ..wave_spectra import SPECTRA

#: Shown next to Θ; the paper prints 8 weights for 9 entries (ERRATA 1).
THETA_HINT = (
    "The paper prints Θ = diag(10, 600, 100, 100, 2000, 1, 1, 10), 8 values for the 9 "
    "entries of ζ. The default appends 10 as the weight on ẏ4 (yaw rate), the same as ẏ3 "
    "(ERRATA 1)."
)
GAINS_NOTE = (
    "Weights span decades, so they are typed, not dragged: try ×10 or ÷10 steps. "
    "Γ weighs the inputs v of (20), Θ the transverse state ζ = (I, y, ẏ)."
)
LOCK_HINT = "Used by the phase-locked landing strategy only (Options); paper ignores it."
#: Dropdown label -> preset name: the paper's two cases by their old labels, the teaching
#: presets by their names (scripts and lessons refer to them by name).
PRESET_LABELS: dict[str, str] = {
    "paper case 1": "paper-case1",
    "paper case 2": "paper-case2",
    **{name: name for name in presets.names() if name not in ("paper-case1", "paper-case2")},
}


def lesson_markdown(name: str) -> str:
    """The lesson of preset ``name`` as shown under the dropdown."""
    return f"**{presets.title(name)}.** {presets.describe(name)}"


def _show(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value) if isinstance(value, str) else str(value)


def _ident(x: Any) -> Any:
    return x


def _deg(x: float) -> float:
    return math.degrees(x)


def _rad(x: float) -> float:
    return math.radians(x)


@dataclass(frozen=True)
class FieldSpec:
    """One GUI input bound to a Scenario field (``index`` picks an entry of a vector)."""

    key: str                  # unique control key, e.g. "gains.theta[2]"
    path: str                 # Scenario path for with_values, e.g. "gains.theta"
    label: str
    kind: str                 # "slider", "number", "checkbox", "dropdown"
    index: int | None = None
    to_gui: Callable[[Any], Any] = _ident
    from_gui: Callable[[Any], Any] = _ident
    lo: float | None = None   # slider range (the Scenario validates the real limits)
    hi: float | None = None
    step: float | None = None
    options: tuple[str, ...] = ()
    hint: str | None = None
    integer: bool = False
    #: with ``index``: the column of a list-of-rows field (platform.harmonics[index][column])
    column: int | None = None


#: What an unused row of the harmonics editor shows (a new row starts from it too).
EMPTY_HARMONIC = (HARMONIC_ORDERS[0], 0.0, 0.0)
HARMONICS_HINT = (
    "λ*(t) = A_λ sin(ωt + ϑ_λ) + Σ A_k sin(kωt + ϑ_k), k in "
    f"{HARMONIC_ORDERS[0]}..{HARMONIC_ORDERS[1]}, each at most once, at most "
    f"{MAX_HARMONICS} rows. The constraint is derived from the motion; a motion that is not "
    "symmetric in time about its turning points is realized only approximately (the "
    "residual is shown in the Design tab, docs/harmonics.md).")


#: The lists of rows (k, A_k, ϑ_k) the dashboard edits, and the folder of each.
HARMONIC_LISTS = {"platform.harmonics": "Harmonics",
                  "platform.harmonics_y": "Harmonics sideways (y)",
                  "platform.harmonics_z": "Harmonics in heave (z)"}
HARMONICS_HINTS = {
    "platform.harmonics": HARMONICS_HINT,
    "platform.harmonics_y": "λ_y*(t) = A_y sin(ωt + ϑ_y) + Σ A_k sin(kωt + ϑ_k): the lateral "
                            "feed-forward follows them (docs/deck.md).",
    "platform.harmonics_z": "λ_z*(t) = A_z sin(ωt + ϑ_z) + Σ A_k sin(kωt + ϑ_k): the deck's "
                            "heave, followed with its feed-forward (docs/deck.md).",
}


def harmonic_specs(path: str = "platform.harmonics") -> tuple[FieldSpec, ...]:
    """The inputs of the harmonics editor of ``path``: k, A_k, ϑ_k of every possible row."""
    labels = (("k order", 1.0, _ident, _ident, True), ("A_k amplitude (m)", 0.001, _ident,
              _ident, False), ("ϑ_k phase (°)", 1.0, _deg, _rad, False))
    return tuple(
        FieldSpec(f"{path}[{i}].{name}", path, label, "number",
                  i, tg, fg, step=step, hint=HARMONICS_HINTS[path], integer=integer,
                  column=j)
        for i in range(MAX_HARMONICS)
        for j, (name, (label, step, tg, fg, integer)) in enumerate(
            zip(HARMONIC_FIELDS, labels, strict=True)))


UNCERTAINTY_HINT = ("What the plant does that the controller does not know "
                    "(docs/robustness.md); 0 everywhere is the paper's plant.")


def _number(key: str, label: str, step: float, hint: str | None = None, *,
            to_gui: Callable[[Any], Any] = _ident, from_gui: Callable[[Any], Any] = _ident,
            index: int | None = None, path: str | None = None,
            integer: bool = False) -> FieldSpec:
    return FieldSpec(key, path or key, label, "number", index, to_gui, from_gui,
                     step=step, hint=hint, integer=integer)


def field_specs() -> dict[str, tuple[FieldSpec, ...]]:
    """The controls, grouped by folder, in display order."""
    theta_labels = ("I", "y1", "y2", "y3", "y4", "ẏ1", "ẏ2", "ẏ3", "ẏ4")
    state = (
        ("x", "x (m)", 0.01, _ident, _ident),
        ("y", "y (m)", 0.01, _ident, _ident),
        ("z", "z (m, = −altitude)", 0.01, _ident, _ident),
        ("phi", "φ roll (°)", 0.1, _deg, _rad),
        ("theta", "θ pitch (°)", 0.1, _deg, _rad),
        ("psi", "ψ yaw (°)", 0.1, _deg, _rad),
        ("xdot", "ẋ (m/s)", 0.01, _ident, _ident),
        ("ydot", "ẏ (m/s)", 0.01, _ident, _ident),
        ("zdot", "ż (m/s)", 0.01, _ident, _ident),
        ("phidot", "φ̇ (°/s)", 0.1, _deg, _rad),
        ("thetadot", "θ̇ (°/s)", 0.1, _deg, _rad),
        ("psidot", "ψ̇ (°/s)", 0.1, _deg, _rad),
    )
    return {
        "Platform": (
            FieldSpec("platform.amplitude", "platform.amplitude", "A_λ amplitude (m)", "slider",
                      lo=0.05, hi=2.0, step=0.01,
                      hint="λ*(t) = A_λ sin(2πt/T + ϑ), (34). The tilt atan(ν A_λ) must "
                           f"stay below {MAX_TILT_DEG:g}°."),
            FieldSpec("platform.period", "platform.period", "T period (s)", "slider",
                      lo=1.0, hi=20.0, step=0.1, hint="T = 2π/√(gν), so ν = (2π/T)²/g."),
            FieldSpec("platform.phase", "platform.phase", "ϑ phase (°)", "slider",
                      to_gui=_deg, from_gui=_rad, lo=-180.0, hi=180.0, step=1.0,
                      hint="ϑ_λ of (34); the paper uses π/4 = 45°."),
            FieldSpec("platform.amplitude_y", "platform.amplitude_y", "A_y sideways (m)",
                      "slider", lo=0.0, hi=2.0, step=0.01,
                      hint="λ_y*(t) = A_y sin(2πt/T + ϑ_y): the plate also moves sideways, "
                           "same period. Only a stabilized lateral axis (Options) follows "
                           "it; the combined tilt must stay below "
                           f"{MAX_TILT_DEG:g}°."),
            FieldSpec("platform.phase_y", "platform.phase_y", "ϑ_y sideways phase (°)",
                      "slider", to_gui=_deg, from_gui=_rad, lo=-180.0, hi=180.0, step=1.0,
                      hint="ϑ_y of λ_y*(t)."),
        ),
        "Deck": (
            _number("platform.amplitude_z", "A_z heave (m)", 0.01,
                    "The deck's altitude is the landing altitude + A_z sin(2πt/T + ϑ_z): "
                    "the plan flies a clearance above it and phase-locked times the "
                    "touchdown at a crest (docs/deck.md)."),
            _number("platform.phase_z", "ϑ_z heave phase (°)", 1.0, to_gui=_deg,
                    from_gui=_rad),
            _number("platform.roll_amplitude", "roll amplitude (°)", 0.1,
                    "The deck rolls about x by this amplitude, same period.", to_gui=_deg,
                    from_gui=_rad),
            _number("platform.roll_phase", "roll phase (°)", 1.0, to_gui=_deg, from_gui=_rad),
            _number("platform.pitch_amplitude", "pitch amplitude (°)", 0.1,
                    "The deck pitches about y by this amplitude, same period.",
                    to_gui=_deg, from_gui=_rad),
            _number("platform.pitch_phase", "pitch phase (°)", 1.0, to_gui=_deg,
                    from_gui=_rad),
            _number("task.touchdown_speed_limit", "hard landing above (m/s)", 0.01,
                    "A touchdown sinking faster than this onto the deck is a hard landing."),
            _number("task.deck_tilt_limit", "hard landing on a tilt above (°)", 0.1,
                    "A touchdown on a deck tilted past this is a hard landing."),
        ),
        "Sea state": (
            FieldSpec("sea.enabled", "sea.enabled", "a ship in a sea state", "checkbox",
                      hint="The deck is a ship's pad moving with the waves: a seeded "
                           "random-phase sea over the spectrum through the vessel's RAOs, "
                           "added to the plate's motion on every axis (docs/deck.md)."),
            _number("sea.significant_height", "Hs significant height (m)", 0.01,
                    "Bales' North Atlantic sea state 3: 0.88 m; 4: 1.88 m."),
            _number("sea.peak_period", "Tp peak period (s)", 0.1,
                    "Sea state 3: 7.5 s; 4: 8.8 s."),
            FieldSpec("sea.spectrum", "sea.spectrum", "spectrum", "dropdown", options=SPECTRA,
                      hint="JONSWAP (with its peak enhancement γ) or Pierson-Moskowitz."),
            _number("sea.gamma", "γ JONSWAP peak enhancement", 0.1),
            _number("sea.heading", "heading (°, 180 = head seas)", 1.0,
                    "Where the waves come from, relative to the bow: 180° head seas "
                    "(pitch and heave), 90° beam seas (roll)."),
            FieldSpec("sea.vessel", "sea.vessel", "vessel", "dropdown",
                      options=tuple(vessels.names()),
                      hint="The hull whose response amplitude operators map the waves to "
                           "the pad's heave, roll, pitch, surge and sway."),
            _number("sea.seed", "seed", 1, "The sea's random phases.", integer=True),
            _number("sea.n_components", "wave components", 1, integer=True),
            _number("sea.attitude_noise", "σ measured roll, pitch (°)", 0.01,
                    "The deck's motion sensor; its heave's σ is the estimation's "
                    "measurement noise."),
        ),
        "Drift & estimation": (
            _number("platform.period_rate", "Ṫ period drift (s/s)", 0.001,
                    "T(t) = T + Ṫ·t, with a continuous phase (docs/estimation.md). The paper's "
                    "controller is never told of it."),
            _number("platform.amplitude_rate", "Ȧ amplitude drift (m/s)", 0.001,
                    "A(t) = A_λ + Ȧ·t."),
            FieldSpec("estimation.enabled", "estimation.enabled", "estimate the plate online",
                      "checkbox",
                      hint="Off: the paper's controller, designed once for the start values. "
                           "On: it sees only noisy samples of λ*(t), estimates A, T, ϑ (EKF) "
                           "and flies the design family at its estimate."),
            _number("estimation.measurement_noise", "σ plate sensor (m)", 0.001),
            _number("estimation.measurement_rate", "sensor rate (Hz)", 1.0),
            _number("estimation.initial_period_error", "first guess error of T (×)", 0.01),
            _number("estimation.initial_amplitude_error", "first guess error of A (×)", 0.01),
            _number("estimation.initial_phase_error", "first guess error of ϑ (°)", 1.0,
                    to_gui=_deg, from_gui=_rad),
            _number("estimation.initial_harmonics_error", "first guess error of A_k/A (×)",
                    0.01, "The controller's guess of each harmonic's ratio to the "
                    "fundamental is (1 + this)×; along x its constraint is designed for "
                    "that shape and flies the shape it estimates."),
        ),
        "Gains": (
            *(_number(f"gains.gamma[{i}]", f"Γ v{i + 1}", 1e-4, "Diagonal of Γ in (20).",
                      index=i, path="gains.gamma") for i in range(4)),
            *(_number(f"gains.theta[{i}]", f"Θ {name}", 1e-4, THETA_HINT, index=i,
                      path="gains.theta") for i, name in enumerate(theta_labels)),
            *(_number(f"gains.theta_lateral[{i}]", f"Θ {name}", 1e-4,
                      "Weight of the lateral states in Θ, used only when Options → lateral "
                      "is 'stabilized' (docs/lateral.md).", index=i,
                      path="gains.theta_lateral") for i, name in enumerate(("e_y", "ė_y"))),
        ),
        "Initial state": tuple(
            _number(f"initial_state.{name}", label, step, "State at t = 0 in the paper's "
                    "NED-like frame (ERRATA 10): z points down, altitude = −z.",
                    to_gui=tg, from_gui=fg)
            for name, label, step, tg, fg in state
        ),
        "Task": (
            _number("task.duration", "duration (s)", 0.1),
            _number("task.start_altitude", "start altitude (m)", 0.01,
                    "Altitude held until the ramp starts; also the orbit's linearization "
                    "point."),
            _number("task.landing_altitude", "landing altitude (m)", 0.01,
                    "Altitude of the plate's top."),
            _number("task.ramp_start", "ramp start (s)", 0.1),
            _number("task.ramp_end", "ramp end (s)", 0.1),
            _number("task.plate_size", "plate size (m)", 0.01, "Side of the square plate."),
        ),
        "Noise": (
            FieldSpec("noise.enabled", "noise.enabled", "measurement noise on", "checkbox",
                      hint="Gaussian white noise on the measurements, fresh at every control "
                           "step (case 2)."),
            _number("noise.sigma_translational", "σ translational (m, m/s)", 1e-4),
            _number("noise.sigma_rotational", "σ rotational (rad, rad/s)", 1e-5),
            _number("noise.seed", "seed", 1, "Seed of the noise generator.", integer=True),
        ),
        "Options": (
            FieldSpec("control.family", "control.family", "constraint family", "dropdown",
                      options=CONSTRAINT_FAMILIES,
                      hint="roll: the paper's (32); pitch tilts θ instead of φ."),
            FieldSpec("control.schedule", "control.schedule", "gain schedule", "dropdown",
                      options=SCHEDULES,
                      hint="time: R(t) as in (20)-(22); phase: R at the orbital phase of "
                           "(λ, λ̇) (ERRATA 9)."),
            FieldSpec("control.altitude_feedforward", "control.altitude_feedforward",
                      "altitude feed-forward", "checkbox",
                      hint="Feed ż* forward: removes the constant altitude error during the "
                           "ramp (ERRATA 8). Off is the paper's behaviour."),
            FieldSpec("control.landing", "control.landing", "landing strategy", "dropdown",
                      options=LANDINGS,
                      hint="paper: the paper's method, descent on the time plan. "
                           "phase-locked: gain on the orbital phase, the phase pulled onto "
                           "the plate's during the descent, the last part only once locked "
                           "(docs/phase_locked.md). The "
                           "Touchdown tab compares the two, the Basin tab maps them."),
            FieldSpec("control.deck_timing", "control.deck_timing", "deck timing", "dropdown",
                      options=DECK_TIMINGS,
                      hint="A heaving deck, phase-locked only. predicted: touch down at a "
                           "crest of a periodic heave, or over a sea when a quiet window is "
                           "predicted (docs/deck.md). on-arrival: the baseline, down as soon "
                           "as it is locked."),
            _number("control.deck_quiet_rate", "quiet window: |heave rate| ≤ (m/s)", 0.01,
                    "Over a sea, a window is quiet when the forecast heave rate stays "
                    "below this and the tilt below the next limit (docs/deck.md)."),
            _number("control.deck_quiet_tilt", "quiet window: tilt ≤ (°)", 0.1),
            FieldSpec("control.lateral", "control.lateral", "lateral", "dropdown",
                      options=LATERALS,
                      hint="ignored: the paper drops (28b) for control, y drifts (ERRATA 11). "
                           "stabilized: e_y = y − λ_y* and ė_y join the transverse state "
                           "(11 states) and y follows the plate (docs/lateral.md)."),
            FieldSpec("control.kappa2", "control.kappa2", "κ2 of (37b)", "dropdown",
                      options=KAPPA2_FORMS,
                      hint="corrected: κ2 as Section II derives it (ERRATA 6). printed: "
                           "the paper's typo, half of it, for teaching: the design's model is "
                           "then wrong; the Design tab shows what that does to the true "
                           "loop."),
            FieldSpec("sim.plant", "sim.plant", "plant", "dropdown", options=PLANTS,
                      hint="model28: the paper's model (28), η̈ = τ̄. rigid_body: the "
                           "attitude dynamics (26c) with J_b; the inertia error acts only "
                           "there (docs/lateral.md)."),
            _number("control.disturbance_observer", "disturbance observer ω_o (rad/s)", 1.0,
                    hint="0: off, the paper's law. Otherwise 0.5-50 rad/s: integral action "
                         "against drag, mass and thrust errors (docs/robustness.md); with "
                         "lateral stabilized, 30 lands the wind target."),
        ),
        "Phase lock": (
            _number("control.lock_gain", "k phase gain (1/rad)", 0.05, LOCK_HINT
                    + " ε = sat(−k(δ + ∫δ/T_i)) modulates the slope, ν' = ν(1 + ε)."),
            _number("control.lock_max_modulation", "ε_max bound on |ε|", 0.01, LOCK_HINT),
            _number("control.lock_integral_time", "T_i integral time (s, 0: off)", 0.5,
                    LOCK_HINT),
            _number("control.lock_tolerance_deg", "lock tolerance (°)", 0.1,
                    LOCK_HINT + " Locked when the filtered |δ| stays below it."),
            _number("control.lock_dwell", "lock dwell (s)", 0.1,
                    LOCK_HINT + " How long |δ| must stay inside the tolerance."),
            _number("control.lock_energy_bound", "energy bound (× gνA_λ²)", 0.1,
                    LOCK_HINT + " Bound on the energy error I fed to the LQR."),
            _number("control.lock_hold_height", "hold height above the plate (m)", 0.05,
                    LOCK_HINT + " The descent runs on the ramp while the phase locks and "
                    "waits this high above the plate until it is locked."),
        ),
        "Uncertainty": (
            *(_number(f"uncertainty.{name}", label, 0.01, UNCERTAINTY_HINT)
              for name, label in (("mass_error", "mass error (relative)"),
                                  ("inertia_error", "inertia error (rigid body)"),
                                  ("thrust_gain_error", "thrust gain error (relative)"))),
            *(_number(f"uncertainty.wind_mean[{i}]", f"mean wind {axis} (m/s)", 0.1,
                      UNCERTAINTY_HINT + " The air acts as the drag −c_d(v − w).", index=i,
                      path="uncertainty.wind_mean") for i, axis in enumerate("xyz")),
            _number("uncertainty.wind_gust_intensity", "gust σ (m/s, Dryden)", 0.1,
                    UNCERTAINTY_HINT),
            _number("uncertainty.gust_seed", "gust seed", 1, "Seed of the gusts.",
                    integer=True),
            _number("uncertainty.drag_coefficient", "drag c_d (N·s/m)", 0.05,
                    "F = −c_d (v − w), only when there is wind."),
            _number("uncertainty.measurement_delay", "measurement delay (ms)", 1.0,
                    UNCERTAINTY_HINT + " A whole number of control steps.",
                    to_gui=lambda v: 1e3 * v, from_gui=lambda v: float(v) / 1e3),
        ),
    }


def _rows(scenario: Scenario, path: str) -> tuple:
    """The rows of a list-of-rows field such as ``platform.harmonics_z``."""
    group, _, name = path.partition(".")
    return getattr(getattr(scenario, group), name)


def scenario_value(scenario: Scenario, spec: FieldSpec) -> Any:
    """The Scenario's value for ``spec``, converted to what the GUI shows."""
    group, _, name = spec.path.partition(".")
    value = getattr(getattr(scenario, group), name)
    if spec.column is not None:
        assert spec.index is not None
        row = value[spec.index] if spec.index < len(value) else EMPTY_HARMONIC
        value = row[spec.column]
    elif spec.index is not None:
        value = value[spec.index]
    value = spec.to_gui(value)
    return int(value) if spec.integer else value


def apply_value(scenario: Scenario, spec: FieldSpec, gui_value: Any) -> Scenario:
    """A validated copy of ``scenario`` with the GUI value applied; raises ScenarioError."""
    value = spec.from_gui(gui_value)
    if spec.column is not None:
        assert spec.index is not None
        group, _, name = spec.path.partition(".")
        rows = [list(r) for r in getattr(getattr(scenario, group), name)]
        if spec.index >= len(rows):
            raise ScenarioError(spec.key, gui_value, f"row {spec.index} is not in use "
                                f"(the list has {len(rows)} rows): add a harmonic first")
        rows[spec.index][spec.column] = value
        value = rows
    elif spec.index is not None:
        group, _, name = spec.path.partition(".")
        items = list(getattr(getattr(scenario, group), name))
        items[spec.index] = value
        value = items
    return scenario.with_values(spec.path, value)


class Controls:
    """The setup GUI: presets, reset and one input per Scenario field."""

    def __init__(self, gui: Any, scenario: Scenario,
                 on_change: Callable[[Scenario, str], None],
                 on_refuse: Callable[[str], None], *, preset: str = "paper case 1") -> None:
        self._on_change = on_change
        self._on_refuse = on_refuse
        self._lock = threading.RLock()
        self._local = threading.local()
        self._scenario = scenario
        self.specs: dict[str, FieldSpec] = {}
        #: the harmonics editors by list path: (row folders, remove buttons, add button)
        self.row_editors: dict[str, tuple[list[Any], list[Any], Any]] = {}
        self.handles: dict[str, Any] = {}

        self.preset = gui.add_dropdown("Preset", tuple(PRESET_LABELS), initial_value=preset,
                                       hint="The paper's two case studies of Section V and "
                                            "the teaching demos; the lesson is below.")
        self.lesson = gui.add_markdown(lesson_markdown(PRESET_LABELS[preset]))
        self.reset_button = gui.add_button("Reset to defaults", icon=viser.Icon.REFRESH,
                                           hint="Back to the selected preset's values.")
        self.preset.on_update(self._preset_changed)
        self.reset_button.on_click(lambda _e: self.reset())

        for folder, specs in field_specs().items():
            with gui.add_folder(folder, expand_by_default=folder == "Platform"):
                if folder == "Platform":
                    self.nu_text = gui.add_markdown(self._nu_text(scenario))
                if folder == "Gains":
                    gui.add_markdown(GAINS_NOTE + "  \n*Θ default:* " + THETA_HINT)
                for spec in specs:
                    self._add(gui, spec, scenario)
                if folder == "Platform":
                    self._add_harmonics_editor(gui, scenario, "platform.harmonics")
                    self._add_harmonics_editor(gui, scenario, "platform.harmonics_y")
                if folder == "Deck":
                    self._add_harmonics_editor(gui, scenario, "platform.harmonics_z")

    # --- building -----------------------------------------------------------------------

    def _add(self, gui: Any, spec: FieldSpec, scenario: Scenario) -> None:
        value = scenario_value(scenario, spec)
        if spec.kind == "slider":
            assert spec.lo is not None and spec.hi is not None and spec.step is not None
            handle = gui.add_slider(spec.label, min=min(spec.lo, value),
                                    max=max(spec.hi, value), step=spec.step,
                                    initial_value=value, hint=spec.hint)
        elif spec.kind == "number":
            handle = gui.add_number(spec.label, value, step=spec.step, hint=spec.hint)
        elif spec.kind == "checkbox":
            handle = gui.add_checkbox(spec.label, value, hint=spec.hint)
        elif spec.kind == "dropdown":
            handle = gui.add_dropdown(spec.label, spec.options, initial_value=value,
                                      hint=spec.hint)
        else:  # pragma: no cover - the table above is fixed
            raise ValueError(spec.kind)
        self.specs[spec.key] = spec
        self.handles[spec.key] = handle
        key = spec.key
        handle.on_update(lambda event, key=key: self._gui_changed(key, event.target.value))

    def _add_harmonics_editor(self, gui: Any, scenario: Scenario, path: str) -> None:
        """One folder per possible row of ``path`` (viser has no table): shown while the
        row is in use, with k, A_k, ϑ_k and a remove button; an add button appends a row."""
        rows_ui: list[Any] = []
        removes: list[Any] = []
        specs = harmonic_specs(path)
        with gui.add_folder(HARMONIC_LISTS[path], expand_by_default=False):
            for i in range(MAX_HARMONICS):
                with gui.add_folder(f"harmonic {i + 1}") as row:
                    for spec in specs[3 * i:3 * i + 3]:
                        self._add(gui, spec, scenario)
                    remove = gui.add_button("remove", icon=viser.Icon.TRASH,
                                            hint=f"Remove this row from {path}.")
                remove.on_click(lambda _e, i=i: self.remove_harmonic(i, path))
                rows_ui.append(row)
                removes.append(remove)
            add = gui.add_button("add harmonic", icon=viser.Icon.PLUS,
                                 hint=HARMONICS_HINTS[path])
            add.on_click(lambda _e: self.add_harmonic(path))
        self.row_editors[path] = (rows_ui, removes, add)
        if path == "platform.harmonics":     # the names the tests and the app know
            self.harmonic_rows, self.harmonic_remove = rows_ui, removes
            self.add_harmonic_button = add
        self._show_rows(scenario)

    def _show_rows(self, scenario: Scenario) -> None:
        for path, (rows_ui, _removes, add) in self.row_editors.items():
            n = len(_rows(scenario, path))
            for i, row in enumerate(rows_ui):
                if row.visible != (i < n):
                    row.visible = i < n
            add.disabled = n >= MAX_HARMONICS

    def set_harmonics(self, rows: Sequence[Sequence[Any]], reason: str,
                      path: str = "platform.harmonics") -> bool:
        """Replace the rows of ``path`` (in Scenario units); False if refused."""
        with self._lock:
            try:
                new = self._scenario.with_values(path, [list(r) for r in rows])
            except ScenarioError as exc:
                self._on_refuse(f"{reason}: {exc}. The harmonics were left as they were.")
                return False
            self._scenario = new
            for key, spec in self.specs.items():
                if spec.column is not None:
                    self._set_gui(key, scenario_value(new, spec))
            self._show_rows(new)
            self.nu_text.content = self._nu_text(new)
            self._on_change(new, reason)
            return True

    def add_harmonic(self, path: str = "platform.harmonics") -> bool:
        """Append a row to ``path``: the lowest unused k, A_k = 0 (the motion is
        unchanged)."""
        rows = _rows(self.scenario, path)
        used = {r[0] for r in rows}
        free = [k for k in range(HARMONIC_ORDERS[0], HARMONIC_ORDERS[1] + 1) if k not in used]
        if not free:
            self._on_refuse(f"add harmonic: {path} has {len(rows)} rows; at most "
                            f"{MAX_HARMONICS} are allowed")
            return False
        return self.set_harmonics([*rows, (free[0], 0.0, 0.0)], "add harmonic", path)

    def remove_harmonic(self, index: int, path: str = "platform.harmonics") -> bool:
        """Remove row ``index`` of ``path`` (the rows after it move up)."""
        rows = list(_rows(self.scenario, path))
        if not 0 <= index < len(rows):
            self._on_refuse(f"remove harmonic: row {index} is not in use "
                            f"({path} has {len(rows)} rows)")
            return False
        del rows[index]
        return self.set_harmonics(rows, f"remove {path}[{index}]", path)

    @staticmethod
    def _nu_text(scenario: Scenario) -> str:
        p = scenario.platform
        if p.harmonics:
            # the bound the scenario checks along the whole motion (docs/harmonics.md §1)
            slope = plate_motion.max_tilt_slope(p.amplitude, p.period, p.phase, p.harmonics)
            return (f"ν = (2π/T)²/g = **{p.nu:.4g} 1/m** · constraint tilt ≤ "
                    f"atan(max|λ̈*|/g) = {math.degrees(math.atan(slope)):.1f}° "
                    f"(max {MAX_TILT_DEG:g}°)")
        tilt = math.degrees(math.atan(p.nu * p.amplitude))
        return (f"ν = (2π/T)²/g = **{p.nu:.4g} 1/m** · constraint tilt atan(ν A_λ) = "
                f"{tilt:.1f}° (max {MAX_TILT_DEG:g}°)")

    # --- state --------------------------------------------------------------------------

    @property
    def scenario(self) -> Scenario:
        """The last valid scenario (what the controls show)."""
        with self._lock:
            return self._scenario

    @property
    def _internal(self) -> bool:
        return getattr(self._local, "internal", False)

    def _set_gui(self, key: str, value: Any) -> None:
        """Assign a control from the server without treating it as a user change."""
        handle = self.handles[key]
        spec = self.specs[key]
        if spec.kind == "slider":  # widen the slider if a preset/JSON goes beyond it
            if value < handle.min:
                handle.min = value
            if value > handle.max:
                handle.max = value
        self._local.internal = True
        try:
            handle.value = value
        finally:
            self._local.internal = False

    def _gui_changed(self, key: str, value: Any) -> None:
        if self._internal:
            return
        self.set_value(key, value)

    # --- changes ------------------------------------------------------------------------

    def set_value(self, key: str, gui_value: Any) -> bool:
        """Apply one control's value as a user would; False (and reverted) if refused."""
        spec = self.specs[key]
        with self._lock:
            try:
                new = apply_value(self._scenario, spec, gui_value)
            except ScenarioError as exc:
                old = scenario_value(self._scenario, spec)
                self._set_gui(key, old)
                self._on_refuse(f"{spec.label} = {_show(gui_value)}. {exc}. The control "
                                f"was put back to {_show(old)}.")
                return False
            if new == self._scenario:
                # The GUI rounds; a no-op edit must not start a job (and the handle may
                # hold a rounded copy of the same value).
                return True
            self._scenario = new
            if self.handles[key].value != gui_value:
                # A change from code (DashboardApp.set_value): show it in the control too.
                self._set_gui(key, gui_value)
            if spec.path.startswith("platform."):
                self.nu_text.content = self._nu_text(new)
            self._on_change(new, key)
            return True

    def apply_scenario(self, scenario: Scenario, reason: str = "scenario") -> None:
        """Show a whole (valid) scenario in the controls and hand it on: presets, reset."""
        if not isinstance(scenario, Scenario):
            raise ScenarioError("scenario", type(scenario).__name__, "must be a Scenario")
        with self._lock:
            for key, spec in self.specs.items():
                self._set_gui(key, scenario_value(scenario, spec))
            self._scenario = scenario
            self._show_rows(scenario)
            self.nu_text.content = self._nu_text(scenario)
            self._on_change(scenario, reason)

    def load_preset(self, label: str) -> None:
        """Select a preset by its label ("paper case 1") or name ("paper-case1")."""
        name = PRESET_LABELS.get(label, label)
        scenario = presets.get(name)  # raises ScenarioError for an unknown name
        shown = next(k for k, v in PRESET_LABELS.items() if v == name)
        with self._lock:
            self._local.internal = True
            try:
                self.preset.value = shown
            finally:
                self._local.internal = False
            self.lesson.content = lesson_markdown(name)
            self.apply_scenario(scenario, f"preset {shown}")

    def reset(self) -> None:
        """Back to the defaults of the selected preset."""
        self.load_preset(self.preset.value)

    def _preset_changed(self, event: Any) -> None:
        if self._internal:
            return
        self.load_preset(event.target.value)

    def keys(self) -> Sequence[str]:
        return tuple(self.specs)
