"""The configuration of one experiment: frozen dataclasses, validated in one place.

A :class:`Scenario` groups everything the pipeline needs, in the order data flows
(scenario → design → run → views):

- ``platform``: the plate's oscillation λ*(t) = A_λ sin(2πt/T + ϑ_λ), (34);
- ``gains``: Γ (4 diagonal entries) and Θ (9 diagonal entries) of (20)-(21);
- ``vehicle``: mass m and body inertia J_b, (26);
- ``initial_state``: the 12 plant states of (28);
- ``task``: duration and the altitude plan z*(t) of Section V, the plate size;
- ``noise``: the measurement noise of case 2;
- ``sim``: the control rate;
- ``control``: options beyond the paper (constraint family, gain schedule, feed-forward);
- ``uncertainty``: what the plant does that the controller does not know (none: the paper).
- ``estimation``: what the vehicle knows of the plate (off: the exact start values).
- ``sea``: a sea state and the vessel carrying the pad (off: no sea), in
  :mod:`orbitland_viz.sea_state`.

Altitudes are positive up. The paper's frame is NED-like (ERRATA 10): z = −altitude.

Every constructor validates its fields; :meth:`Scenario.from_dict` validates JSON the
same way.  Any problem raises :class:`ScenarioError` naming the field path, the value
given and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import numbers
import reprlib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from . import deck_motion, plate_motion, turning_points
from .physics import G
from .sea_state import Sea

#: The constraint tilt atan(ν A_λ) must stay below this. The transverse linearization
#: is taken about the orbit, and thrust tilts past ~30° leave little margin to the
#: 80° flip limit once the transients of the initial error are added.
MAX_TILT_DEG = 30.0
#: Roll or pitch beyond this ends a simulation as ``flipped``: it keeps the run clear of
#: the Euler-angle singularity θ = ±π/2 of (25).
FLIP_LIMIT_DEG = 80.0
#: duration × control rate; each step stores ~30 doubles, so 600k steps ≈ 150 MB.
MAX_STEPS = 600_000
#: JSON documents larger than this are refused before parsing.
MAX_JSON_BYTES = 64 * 1024
#: |Ṫ| and |Ȧ| caps of the drifting plate (issue 13), s/s and m/s; the whole task is checked
#: on top of these (Scenario.__post_init__).
MAX_PERIOD_RATE = 1.0
MAX_AMPLITUDE_RATE = 1.0
MIN_PERIOD, MAX_PERIOD = 0.5, 120.0
MAX_AMPLITUDE = 50.0
#: Rows of ``platform.harmonics`` (one per k in 2..8 at most).
MAX_HARMONICS = 7
HARMONIC_ORDERS = (2, 8)
#: Row fields of ``platform.harmonics``, for field paths such as platform.harmonics[1].amplitude.
HARMONIC_FIELDS = ("k", "amplitude", "phase")
#: The deck (docs/deck.md): its heave amplitude, the largest vertical acceleration the
#: vehicle is asked to follow (the thrust's margin: u = m(g + λ̈_z)/cos, so half of g up or
#: down), and its largest roll or pitch amplitude.
MAX_HEAVE = 5.0
MAX_HEAVE_ACCELERATION = 0.5 * G
MAX_DECK_TILT_DEG = 20.0
#: Grid points per axis of a basin-of-attraction sweep (101 × 101 ≈ 10k runs at most).
MAX_BASIN_GRID = 101

GAMMA_NAMES = ("v1", "v2", "v3", "v4")
THETA_NAMES = ("I", "y1", "y2", "y3", "y4", "y1dot", "y2dot", "y3dot", "y4dot")
#: The two transverse states that ``control.lateral = "stabilized"`` appends to ζ
#: (docs/lateral.md): e_y = y − λ_y*(t) and its rate.
LATERAL_NAMES = ("e_y", "e_ydot")
STATE_NAMES = (
    "x", "y", "z", "phi", "theta", "psi",
    "xdot", "ydot", "zdot", "phidot", "thetadot", "psidot",
)


class ScenarioError(ValueError):
    """An invalid configuration. The message names the field path, the value and the range."""

    def __init__(self, path: str, value: Any, allowed: str) -> None:
        self.path = path
        self.value = value
        self.allowed = allowed
        super().__init__(f"{path} = {_show(value)}: {allowed}")

    def __reduce__(self):  # picklable across processes (the default would pass one arg)
        return type(self), (self.path, self.value, self.allowed)


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 12, 12, 6
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 60, 60, 40


def _show(value: Any) -> str:
    """A short repr of any value: bounded in depth and size, never raises."""
    try:
        text = _REPR.repr(value)
    except Exception:  # a hostile __repr__, or one too deep for reprlib's own limits
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 80 else text[:77] + "..."


def _key(key: Any) -> str:
    """A dictionary key as it can appear in a field path: printable and short."""
    if isinstance(key, str) and key and key.isprintable() and len(key) <= 60:
        return key
    return _show(key)[:60]


def _is_number(value: Any) -> bool:
    """int, float and numpy's numbers; not bool (JSON true/false) and not strings."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


# --- field checks: each returns the cleaned value or raises ScenarioError ---------------

def _number(path: str, value: Any, lo: float | None = None, hi: float | None = None,
            *, lo_open: bool = False, why: str = "") -> float:
    if not _is_number(value):
        raise ScenarioError(path, value, f"must be a number{_range_text(lo, hi, lo_open)}")
    try:
        x = float(value)
    except (OverflowError, TypeError, ValueError):  # e.g. a 400-digit JSON integer
        raise ScenarioError(path, value, f"is too large: must be a number"
                                         f"{_range_text(lo, hi, lo_open)}") from None
    if not math.isfinite(x):
        raise ScenarioError(path, value, f"must be finite{_range_text(lo, hi, lo_open)}")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise ScenarioError(path, value, f"must be{_range_text(lo, hi, lo_open)}{why}")
    if hi is not None and x > hi:
        raise ScenarioError(path, value, f"must be{_range_text(lo, hi, lo_open)}{why}")
    return x


def _range_text(lo: float | None, hi: float | None, lo_open: bool) -> str:
    if lo is None and hi is None:
        return ""
    left = "(" if lo_open else "["
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f" in {left}{lo_s}, {hi_s}]"


def _integer(path: str, value: Any, lo: int, hi: int) -> int:
    if not _is_number(value) or (
        not isinstance(value, numbers.Integral) and not _float_is_integer(value)
    ):
        raise ScenarioError(path, value, f"must be a whole number in [{lo}, {hi}]")
    x = int(value)
    if not lo <= x <= hi:
        raise ScenarioError(path, value, f"must be a whole number in [{lo}, {hi}]")
    return x


def _off_or_number(path: str, value: Any, lo: float, hi: float, why: str) -> float:
    """0 (off) or a number in [lo, hi]."""
    x = _number(path, value)
    if x != 0.0 and not lo <= x <= hi:
        raise ScenarioError(path, value, f"must be 0 (off) or a number in [{lo:g}, {hi:g}]"
                                         f"{why}")
    return x


def _float_is_integer(value: Any) -> bool:
    try:
        return float(value).is_integer()
    except (OverflowError, TypeError, ValueError):
        return False


def _boolean(path: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(path, value, "must be true or false")
    return value


def _choice(path: str, value: Any, allowed: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ScenarioError(path, value, "must be one of " + ", ".join(repr(a) for a in allowed))
    return value


def _vector(path: str, value: Any, n: int, lo: float, hi: float, *, lo_open: bool,
            names: tuple[str, ...]) -> tuple[float, ...]:
    if isinstance(value, str | bytes | Mapping) or not hasattr(value, "__len__"):
        raise ScenarioError(path, value, f"must be a list of {n} numbers")
    try:
        size = len(value)
        items = list(value) if size == n else []   # never copy a huge list
    except TypeError:  # e.g. a 0-d numpy array has __len__ but no length
        raise ScenarioError(path, value, f"must be a list of {n} numbers") from None
    if len(items) != n:
        raise ScenarioError(path, value, f"must have exactly {n} entries ({', '.join(names)}), "
                                         f"got {size}")
    return tuple(_number(f"{path}[{i}]", v, lo, hi, lo_open=lo_open) for i, v in enumerate(items))


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def replace_unvalidated(group: Any, **values: Any) -> Any:
    """A copy of a (valid, frozen) group or Scenario with fields set to values that are
    valid for it, without re-running its validation: for copies the program makes itself
    (a design key, a design family's node), where validation cost most of the time or
    would judge a copy that is never run. The group itself if nothing changes."""
    if all(getattr(group, k) == v for k, v in values.items()):
        return group
    out = copy.copy(group)
    for k, v in values.items():
        _set(out, k, v)
    return out


# --- the groups -------------------------------------------------------------------------

@dataclass(frozen=True)
class Platform:
    """The plate's oscillation (34): λ*(t) = A_λ sin(2πt/T + ϑ_λ), and sideways
    λ_y*(t) = A_y sin(2πt/T + ϑ_y) with the same period (``amplitude_y = 0``: the paper's
    plate, which moves along x only).

    ``harmonics``: rows (k, A_k, ϑ_k) added along x, λ*(t) = A_λ sin(ωt + ϑ_λ) +
    Σ A_k sin(kωt + ϑ_k), k a whole number in 2..8, each at most once (docs/harmonics.md).
    The empty default is the paper's sine; then nothing downstream changes.

    The deck (docs/deck.md, :mod:`orbitland_viz.deck_motion`): ``amplitude_z``/``phase_z``
    heave it (its altitude is ``task.landing_altitude`` + λ_z*(t), same period),
    ``harmonics_y`` and ``harmonics_z`` add harmonics sideways and in heave (rows as in
    ``harmonics``), and ``roll_amplitude``/``roll_phase``, ``pitch_amplitude``/
    ``pitch_phase`` (rad) turn it about its centre. The drift scales every amplitude by
    A(t)/A_λ. All zero: the paper's plate, bit for bit.
    """

    amplitude: float = 0.5
    period: float = 5.0
    phase: float = math.pi / 4
    amplitude_y: float = 0.0
    phase_y: float = 0.0
    harmonics: tuple[tuple[int, float, float], ...] = ()
    #: Ṫ, s per s, and Ȧ, m per s: the drift of the period and the amplitude, T(t) = T + Ṫ t,
    #: A(t) = A_λ + Ȧ t (orbitland_viz.plate_motion); 0 is the paper's plate.
    period_rate: float = 0.0
    amplitude_rate: float = 0.0
    amplitude_z: float = 0.0
    phase_z: float = 0.0
    harmonics_y: tuple[tuple[int, float, float], ...] = ()
    harmonics_z: tuple[tuple[int, float, float], ...] = ()
    roll_amplitude: float = 0.0
    roll_phase: float = 0.0
    pitch_amplitude: float = 0.0
    pitch_phase: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "period", _number("platform.period", self.period, MIN_PERIOD, MAX_PERIOD))
        _set(self, "period_rate", _number("platform.period_rate", self.period_rate,
                                          -MAX_PERIOD_RATE, MAX_PERIOD_RATE, why=" s per s"))
        _set(self, "amplitude_rate", _number(
            "platform.amplitude_rate", self.amplitude_rate, -MAX_AMPLITUDE_RATE,
            MAX_AMPLITUDE_RATE, why=" m per s"))
        _set(self, "phase", _number("platform.phase", self.phase, -2 * math.pi, 2 * math.pi))
        nu = nu_from_period(self.period)
        a_max = math.tan(math.radians(MAX_TILT_DEG)) / nu
        _set(self, "amplitude", _number(
            "platform.amplitude", self.amplitude, 0.0, min(a_max, MAX_AMPLITUDE), lo_open=True,
            why=f" for T = {self.period:g} s: the constraint tilt atan(ν·A_λ) with "
                f"ν = {nu:.4g} must stay below {MAX_TILT_DEG:g}° so that the linearization "
                f"about the orbit holds and the vehicle keeps a margin to the "
                f"{FLIP_LIMIT_DEG:g}° flip limit"))
        _set(self, "phase_y", _number("platform.phase_y", self.phase_y, -2 * math.pi,
                                      2 * math.pi))
        _set(self, "amplitude_y", _number("platform.amplitude_y", self.amplitude_y, 0.0,
                                          min(a_max, 50.0)))
        _set(self, "harmonics", _harmonics("platform.harmonics", self.harmonics))
        _check_deck_fields(self)
        if self.harmonics:
            _check_motion(self)
        tilt = combined_tilt_deg(nu, self.amplitude, self.phase, self.amplitude_y,
                                 self.phase_y, harmonics=self.harmonics, period=self.period,
                                 lateral_slope=self._lateral_slope())
        if tilt > MAX_TILT_DEG and self.harmonics:
            i = max(range(len(self.harmonics)),
                    key=lambda j: self.harmonics[j][0] ** 2 * self.harmonics[j][1])
            raise ScenarioError(
                f"platform.harmonics[{i}].amplitude", self.harmonics[i][1],
                f"the constraint tilt atan(|λ̈*|/g) along the whole motion (with the lateral "
                f"feed-forward for platform.amplitude_y) reaches {tilt:.1f}°; it must stay "
                f"below {MAX_TILT_DEG:g}° (the k-th harmonic adds k²·A_k·ω²/g to the slope: "
                f"lower the harmonics' amplitudes or platform.amplitude)")
        if tilt > MAX_TILT_DEG and self.harmonics_y:
            raise ScenarioError(
                "platform.harmonics_y", self.harmonics_y,
                f"the lateral feed-forward's tilt atan(|λ̈_y*|/g) with these harmonics, "
                f"combined with the tilt along x, reaches {tilt:.1f}°; it must stay below "
                f"{MAX_TILT_DEG:g}° (the k-th harmonic adds k²·A_k·ω²/g to the slope: lower "
                f"the harmonics' amplitudes or platform.amplitude_y)")
        if tilt > MAX_TILT_DEG:
            raise ScenarioError(
                "platform.amplitude_y", self.amplitude_y,
                f"with platform.amplitude = {self.amplitude:g} m the combined tilt of the "
                f"thrust, atan(ν·λ*) along x with the lateral feed-forward atan(ν·λ_y*), "
                f"reaches {tilt:.1f}°; it must stay below {MAX_TILT_DEG:g}° (lower "
                f"platform.amplitude_y or platform.amplitude)")
        if self.harmonics:
            _check_turning_points(self)

    def _lateral_slope(self) -> float | None:
        """max |λ̈_y*|/g with ``harmonics_y`` (None: the sine's ν·A_y)."""
        return deck_motion.max_lateral_slope(self) if self.harmonics_y else None

    @property
    def nu(self) -> float:
        """ν = (2π/T)²/g, from T = 2π/√(gν) in (34)."""
        return nu_from_period(self.period)

    @property
    def omega(self) -> float:
        return 2 * math.pi / self.period


def _harmonics(path: str, value: Any) -> tuple[tuple[int, float, float], ...]:
    """Rows [k, A_k, ϑ_k]: k whole in 2..8 and unique, A_k ≥ 0 m, ϑ_k in [−2π, 2π]."""
    if isinstance(value, str | bytes | Mapping) or not hasattr(value, "__len__"):
        raise ScenarioError(path, value, "must be a list of rows [k, amplitude, phase]")
    try:
        size = len(value)
        rows = list(value) if size <= MAX_HARMONICS else []   # never copy a huge list
    except TypeError:
        raise ScenarioError(path, value, "must be a list of rows [k, amplitude, phase]") from None
    if size > MAX_HARMONICS:
        raise ScenarioError(path, value, f"has {size} rows; at most {MAX_HARMONICS} are allowed "
                            f"(one per k in {HARMONIC_ORDERS[0]}..{HARMONIC_ORDERS[1]})")
    out: list[tuple[int, float, float]] = []
    seen: dict[int, int] = {}
    for i, row in enumerate(rows):
        rp = f"{path}[{i}]"
        if isinstance(row, str | bytes | Mapping) or not hasattr(row, "__len__"):
            raise ScenarioError(rp, row, "must be a row [k, amplitude, phase]")
        try:
            items = list(row) if len(row) == 3 else None
        except TypeError:
            items = None
        if items is None:
            raise ScenarioError(rp, row, "must have exactly 3 entries (k, amplitude, phase)")
        k = _integer(f"{rp}.k", items[0], *HARMONIC_ORDERS)
        if k in seen:
            raise ScenarioError(f"{rp}.k", items[0], f"appears twice (also in row {seen[k]}); "
                                f"each harmonic k may appear at most once")
        seen[k] = i
        amp = _number(f"{rp}.amplitude", items[1], 0.0, 50.0, why=" m")
        ph = _number(f"{rp}.phase", items[2], -2 * math.pi, 2 * math.pi, why=" rad")
        out.append((k, amp, ph))
    return tuple(out)


def _check_deck_fields(p: Platform) -> None:
    """The deck's own fields (docs/deck.md): heave, its harmonics, roll and pitch."""
    _set(p, "amplitude_z", _number("platform.amplitude_z", p.amplitude_z, 0.0, MAX_HEAVE,
                                   why=" m"))
    _set(p, "phase_z", _number("platform.phase_z", p.phase_z, -2 * math.pi, 2 * math.pi))
    _set(p, "harmonics_y", _harmonics("platform.harmonics_y", p.harmonics_y))
    _set(p, "harmonics_z", _harmonics("platform.harmonics_z", p.harmonics_z))
    tilt_max = math.radians(MAX_DECK_TILT_DEG)
    for name in ("roll", "pitch"):
        _set(p, f"{name}_amplitude", _number(
            f"platform.{name}_amplitude", getattr(p, f"{name}_amplitude"), 0.0, tilt_max,
            why=f" rad ({MAX_DECK_TILT_DEG:g}°: a deck that tilts further is not landed on)"))
        _set(p, f"{name}_phase", _number(f"platform.{name}_phase",
                                         getattr(p, f"{name}_phase"), -2 * math.pi,
                                         2 * math.pi))
    if deck_motion.heaves(p):
        acc = deck_motion.max_heave_acceleration(p)
        if acc > MAX_HEAVE_ACCELERATION:
            field_, value = (("platform.amplitude_z", p.amplitude_z) if not p.harmonics_z
                             else ("platform.harmonics_z", p.harmonics_z))
            raise ScenarioError(
                field_, value,
                f"the deck's heave accelerates by up to {acc:.3g} m/s² (A_z·ω² for a sine, "
                f"ω = 2π/T = {p.omega:.3g} rad/s); the vehicle follows it with its thrust, "
                f"which keeps a margin only up to {MAX_HEAVE_ACCELERATION:.3g} m/s² (g/2): "
                f"lower the heave or lengthen platform.period")


def _check_motion(p: Platform) -> None:
    """A geometric constraint can only follow a motion with one max and one min per period
    (the limit system is conservative: λ̇² must be a function of λ, docs/harmonics.md)."""
    n = plate_motion.velocity_sign_changes(p.amplitude, p.period, p.phase, p.harmonics)
    if n != 2:
        i = max(range(len(p.harmonics)), key=lambda j: p.harmonics[j][0] * p.harmonics[j][1])
        raise ScenarioError(
            f"platform.harmonics[{i}].amplitude", p.harmonics[i][1],
            f"with these harmonics λ*(t) has {n // 2} maxima and {n // 2} minima per period; "
            f"a virtual constraint φ = f(λ) makes the limit system λ̈ = −g tan f(λ) "
            f"conservative, so λ̇² is a function of λ alone and the vehicle can only sweep "
            f"once back and forth per period: exactly one maximum and one minimum are "
            f"allowed (lower the amplitude of the higher harmonics)")


def _check_turning_points(p: Platform, phase_locked: bool = False) -> None:
    """Refuse a motion the phase lock cannot land on (turning_points.unflyable: flat turning
    points, a plate that dawdles mid-stroke and, for ``phase_locked``, a constraint that
    bends the tilt too fast), naming the harmonic to lower and the amplitude to keep (its
    phase kept)."""
    tp = turning_points
    why = tp.unflyable(p.amplitude, p.period, p.phase, tuple(p.harmonics), phase_locked)
    if not why:
        return
    i = max(range(len(p.harmonics)), key=lambda j: p.harmonics[j][0] ** 2 * p.harmonics[j][1])
    k, a_k, _ = p.harmonics[i]

    def flyable(rows) -> bool:
        return (plate_motion.velocity_sign_changes(p.amplitude, p.period, p.phase, rows) == 2
                and not tp.unflyable(p.amplitude, p.period, p.phase, tuple(rows),
                                     phase_locked))

    keep = tp.largest_amplitude(p.amplitude, p.period, p.phase, p.harmonics, i, flyable)
    if keep > 0.0:
        fix = f"keep A_{k} below {keep:.3g} m at this phase"
        if k % 2 and why == "flat":
            fix += f", or shift ϑ_{k} by π so that it sharpens them"
    else:
        fix = ("lower the other harmonics' amplitudes: even without this one the phase lock "
               "cannot land on it")
    defect = tp.isochrony_defect(p.amplitude, p.period, p.phase, tuple(p.harmonics))
    bound = (f"the phase lock lands where the period changes by at most "
             f"±{tp.MAX_ISOCHRONY_DEFECT:g} % and the acceleration there is at least "
             f"{tp.MIN_SHARPNESS:.0%} of a sine's, docs/harmonics.md")
    if why == "flat":
        kappa = tp.sharpness(p.amplitude, p.period, p.phase, p.harmonics)
        change = ("is not defined (a turning point is an equilibrium of the limit system, or "
                  "no orbit of it joins the turning points)" if math.isinf(defect)
                  else f"changes by {defect:.1f} %")
        text = (f"the plate's turning points are too flat: its acceleration there is "
                f"{kappa:.0%} of a sine's, so the orbit's period {change} per 1 % of its "
                f"energy (a sine's: 0 %; {bound})")
    elif why == "uneven":
        rho, lam = tp.stroke_speed(p.amplitude, p.period, p.phase, tuple(p.harmonics))
        consequence = (f"a vehicle with slightly less energy than the plate's orbit could not "
                       f"pass λ = {lam:.3f} m at all (the orbit splits)" if math.isinf(defect)
                       else f"the orbit's period changes by {defect:.1f} % per 1 % of its "
                       f"energy (a sine's: 0 %)")
        text = (f"the plate's speed along its stroke is too uneven: it slows to {rho:.0%} "
                f"of a sine's at λ = {lam:.3f} m, so {consequence}; {bound}")
    else:
        acc = tp.tilt_acceleration(p.amplitude, p.period, p.phase, p.harmonics)
        sine = tp.tilt_acceleration(p.amplitude, p.period, p.phase, ())
        w2 = p.omega ** 2
        text = (f"the constraint bends the tilt too fast: following the plate, the tilt "
                f"accelerates by up to {acc:.1f} rad/s² = {acc / w2:.1f}·ω² (a sine's: "
                f"{sine / w2:.2f}·ω²), and from a start 1 m and 1 m/s off the orbit the "
                f"vehicle crosses these bends faster still; the phase lock lands up to "
                f"{tp.MAX_TILT_ACCELERATION:g}·ω² ({tp.MAX_TILT_ACCELERATION * w2:.1f} rad/s² "
                f"at T = {p.period:g} s, docs/harmonics.md)")
    raise ScenarioError(f"platform.harmonics[{i}].amplitude", a_k, f"{text}: {fix}")


def combined_tilt_deg(nu: float, amplitude: float, phase: float, amplitude_y: float,
                      phase_y: float, *, nu_x: float | None = None,
                      harmonics: tuple = (), period: float | None = None,
                      lateral_slope: float | None = None) -> float:
    """The largest angle of the thrust from the vertical over one period, deg.

    Along x the constraint tilts by atan(ν'·λ*) (ν' = ``nu_x``, ν by default); sideways
    the feed-forward for λ_y* tilts by atan(ν·λ_y*) (docs/lateral.md), the other angle.
    The thrust's vertical component is then cos·cos of the two, so
    tan²(tilt) = tan²a + tan²b + tan²a·tan²b.

    With ``harmonics`` (and the ``period``) the tilt along x is bounded by
    atan((ν'/ν)·max|λ̈*|/g) over the motion (plate_motion.max_tilt_slope), combined with the
    largest lateral tilt. ``lateral_slope`` (``platform.harmonics_y``) is max|λ̈_y*|/g, which
    bounds the lateral feed-forward's tilt the same way.
    """
    nu_x = nu if nu_x is None else nu_x
    if harmonics or lateral_slope is not None:
        tx = (nu_x / nu * plate_motion.max_tilt_slope(amplitude, period, phase, harmonics)
              if harmonics else nu_x * amplitude)
        ty = nu * amplitude_y if lateral_slope is None else lateral_slope
        return math.degrees(math.atan(math.sqrt(tx * tx + ty * ty + tx * tx * ty * ty)))
    s = [2 * math.pi * k / 720 for k in range(720)]
    worst = 0.0
    for a in s:
        tx = nu_x * amplitude * math.sin(a + phase)
        ty = nu * amplitude_y * math.sin(a + phase_y)
        worst = max(worst, tx * tx + ty * ty + tx * tx * ty * ty)
    return math.degrees(math.atan(math.sqrt(worst)))


def nu_from_period(period: float) -> float:
    """ν of the constraint (32c) that gives the limit system (33) the period T."""
    return (2 * math.pi / period) ** 2 / G


@dataclass(frozen=True)
class Gains:
    """Diagonals of Γ (m×m) and Θ ((2m+1)×(2m+1)) in (20)-(21).

    The paper prints 8 values for the 9 entries of Θ; the default appends 10 as the
    weight on ẏ4 (yaw rate), the same as ẏ3 (ERRATA 1).

    ``theta_lateral`` = [w_y, w_ẏ] weighs the lateral error e_y and its rate, the two
    states that ``control.lateral = "stabilized"`` appends to ζ (Θ is then 11×11); the
    paper's design (``"ignored"``) does not read it. The defaults are measured in
    docs/lateral.md.
    """

    gamma: tuple[float, ...] = (0.1, 0.1, 0.1, 0.1)
    theta: tuple[float, ...] = (10.0, 600.0, 100.0, 100.0, 2000.0, 1.0, 1.0, 10.0, 10.0)
    theta_lateral: tuple[float, ...] = (10.0, 1.0)

    def __post_init__(self) -> None:
        _set(self, "gamma", _vector("gains.gamma", self.gamma, 4, 0.0, 1e6, lo_open=True,
                                    names=GAMMA_NAMES))
        _set(self, "theta", _vector("gains.theta", self.theta, 9, 0.0, 1e6, lo_open=True,
                                    names=THETA_NAMES))
        _set(self, "theta_lateral", _vector("gains.theta_lateral", self.theta_lateral, 2,
                                            0.0, 1e6, lo_open=True, names=LATERAL_NAMES))


@dataclass(frozen=True)
class Vehicle:
    """Mass m and the diagonal of the body inertia J_b of (26c)."""

    mass: float = 1.25
    inertia: tuple[float, float, float] = (1.25, 1.25, 2.5)

    def __post_init__(self) -> None:
        _set(self, "mass", _number("vehicle.mass", self.mass, 0.0, 100.0, lo_open=True))
        _set(self, "inertia", _vector("vehicle.inertia", self.inertia, 3, 0.0, 1e3,
                                      lo_open=True, names=("Jxx", "Jyy", "Jzz")))


@dataclass(frozen=True)
class InitialState:
    """The 12 states of (28) at t = 0, in the paper's NED-like frame (z = −altitude)."""

    x: float = 0.46
    y: float = 0.0
    z: float = -2.0
    phi: float = 0.0
    theta: float = 0.0
    psi: float = math.pi / 2
    xdot: float = 0.31
    ydot: float = 0.0
    zdot: float = 0.0
    phidot: float = 0.0
    thetadot: float = 0.0
    psidot: float = 0.0

    def __post_init__(self) -> None:
        limit = math.radians(FLIP_LIMIT_DEG)
        for name in ("x", "y"):
            _set(self, name, _number(f"initial_state.{name}", getattr(self, name), -100, 100))
        _set(self, "z", _number("initial_state.z", self.z, -100.0, 0.0, lo_open=False,
                                why=" (z = −altitude: the vehicle must start above the ground)"))
        if self.z == 0.0:
            raise ScenarioError("initial_state.z", self.z,
                                "must be < 0 (z = −altitude: the vehicle must start above the "
                                "ground)")
        for name in ("phi", "theta"):
            _set(self, name, _number(f"initial_state.{name}", getattr(self, name),
                                     -limit, limit, why=f" rad (±{FLIP_LIMIT_DEG:g}°, the flip "
                                                        f"limit)"))
        _set(self, "psi", _number("initial_state.psi", self.psi, -2 * math.pi, 2 * math.pi))
        for name in ("xdot", "ydot", "zdot"):
            _set(self, name, _number(f"initial_state.{name}", getattr(self, name), -50, 50))
        for name in ("phidot", "thetadot", "psidot"):
            _set(self, name, _number(f"initial_state.{name}", getattr(self, name), -50, 50))

    def as_tuple(self) -> tuple[float, ...]:
        return tuple(getattr(self, n) for n in STATE_NAMES)


@dataclass(frozen=True)
class Task:
    """The altitude plan of Section V and the landing target.

    z*(t): hold ``start_altitude`` until ``ramp_start``, ramp linearly to
    ``landing_altitude`` at ``ramp_end``, then hold. The plate's top is at the landing
    altitude; ``plate_size`` is the side of the square plate.

    A touchdown faster than ``touchdown_speed_limit`` (the relative vertical speed, m/s) or
    on a deck tilted past ``deck_tilt_limit`` (deg) is a hard landing, not a landing
    (docs/deck.md).
    """

    duration: float = 60.0
    start_altitude: float = 2.0
    landing_altitude: float = 0.75
    ramp_start: float = 5.0
    ramp_end: float = 45.0
    plate_size: float = 0.5
    touchdown_speed_limit: float = 0.5
    deck_tilt_limit: float = 5.0

    def __post_init__(self) -> None:
        _set(self, "duration", _number("task.duration", self.duration, 0.0, 600.0,
                                       lo_open=True))
        _set(self, "start_altitude", _number("task.start_altitude", self.start_altitude,
                                             0.0, 100.0, lo_open=True))
        _set(self, "landing_altitude", _number(
            "task.landing_altitude", self.landing_altitude, 0.0, 100.0, lo_open=True,
            why=" m above the ground (the plate is on a rover, so it cannot be at or "
                "below the ground)"))
        _set(self, "ramp_start", _number("task.ramp_start", self.ramp_start, 0.0, 600.0))
        _set(self, "ramp_end", _number("task.ramp_end", self.ramp_end, 0.0, 600.0))
        if self.ramp_end <= self.ramp_start:
            raise ScenarioError("task.ramp_end", self.ramp_end,
                                f"must be after task.ramp_start = {self.ramp_start:g} s "
                                f"(a ramp cannot end before it starts)")
        _set(self, "plate_size", _number("task.plate_size", self.plate_size, 0.0, 10.0,
                                         lo_open=True))
        _set(self, "touchdown_speed_limit", _number(
            "task.touchdown_speed_limit", self.touchdown_speed_limit, 0.0, 10.0,
            lo_open=True, why=" m/s"))
        _set(self, "deck_tilt_limit", _number("task.deck_tilt_limit", self.deck_tilt_limit,
                                              0.0, 45.0, lo_open=True, why=" deg"))


@dataclass(frozen=True)
class Noise:
    """Gaussian white measurement noise of case 2, drawn fresh at every control step."""

    enabled: bool = False
    sigma_translational: float = 1e-2
    sigma_rotational: float = 1e-3
    seed: int = 0

    def __post_init__(self) -> None:
        _set(self, "enabled", _boolean("noise.enabled", self.enabled))
        _set(self, "sigma_translational", _number(
            "noise.sigma_translational", self.sigma_translational, 0.0, 1.0))
        _set(self, "sigma_rotational", _number(
            "noise.sigma_rotational", self.sigma_rotational, 0.0, 1.0))
        _set(self, "seed", _integer("noise.seed", self.seed, 0, 2**32 - 1))


PLANTS = ("model28", "rigid_body")


@dataclass(frozen=True)
class Sim:
    """The controller's fixed rate (zero-order hold between samples) and the plant.

    ``plant``: ``model28`` integrates (28), where the attitude obeys η̈ = τ̄ (the paper);
    ``rigid_body`` integrates the rigid-body attitude dynamics (26c) with J_b, the body
    torques computed from τ̄ as in Section III once per control step and held.
    """

    control_rate: float = 1000.0
    plant: str = "model28"

    def __post_init__(self) -> None:
        _set(self, "control_rate", _number("sim.control_rate", self.control_rate, 50.0,
                                           10_000.0))
        _set(self, "plant", _choice("sim.plant", self.plant, PLANTS))


#: The longest measurement delay accepted, s (a tenth of the fastest plate period).
MAX_MEASUREMENT_DELAY = 0.1


@dataclass(frozen=True)
class Uncertainty:
    """What the plant does that the controller's model does not know (docs/robustness.md).

    Every default is zero: the plant is the model the controller inverts, (14) and (28),
    and the run is bit for bit the paper's.

    - ``mass_error``, ``inertia_error``: the plant's m(1 + e) and J_b(1 + e) against the
      m and J_b the controller uses; J_b enters only the rigid-body plant (``sim.plant =
      "rigid_body"``), since (28) has none (η̈ = τ̄).
    - ``thrust_gain_error``: the rotors give u(1 + e) for the commanded u.
    - ``wind_mean`` (m/s, x y z of the paper's frame) and ``wind_gust_intensity`` (σ of
      the horizontal Dryden gusts, m/s; :mod:`orbitland_viz.dryden`), seeded by
      ``gust_seed``. The air acts on the vehicle as the linear drag F = −c_d (v − w),
      c_d = ``drag_coefficient`` (N·s/m), only when there is wind: with no wind the plant
      is the paper's drag-free (28).
    - ``measurement_delay``: the controller sees the state of this long ago, s; a whole
      number of control steps (1/``sim.control_rate``).
    """

    mass_error: float = 0.0
    inertia_error: float = 0.0
    thrust_gain_error: float = 0.0
    wind_mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_gust_intensity: float = 0.0
    gust_seed: int = 0
    drag_coefficient: float = 0.3
    measurement_delay: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass_error", "inertia_error", "thrust_gain_error"):
            _set(self, name, _number(f"uncertainty.{name}", getattr(self, name), -0.5, 0.5,
                                     why=" (relative: the plant's value is the model's "
                                         "times 1 + e)"))
        _set(self, "wind_mean", _vector("uncertainty.wind_mean", self.wind_mean, 3, -20.0,
                                        20.0, lo_open=False, names=("x", "y", "z")))
        _set(self, "wind_gust_intensity", _number(
            "uncertainty.wind_gust_intensity", self.wind_gust_intensity, 0.0, 10.0,
            why=" m/s (RMS of the horizontal gust)"))
        _set(self, "gust_seed", _integer("uncertainty.gust_seed", self.gust_seed, 0,
                                         2**32 - 1))
        _set(self, "drag_coefficient", _number(
            "uncertainty.drag_coefficient", self.drag_coefficient, 0.0, 10.0,
            why=" N·s/m"))
        _set(self, "measurement_delay", _number(
            "uncertainty.measurement_delay", self.measurement_delay, 0.0,
            MAX_MEASUREMENT_DELAY, why=" s"))

    @property
    def windy(self) -> bool:
        """Whether the wind model (and with it the drag) is on."""
        return self.wind_gust_intensity > 0.0 or any(w != 0.0 for w in self.wind_mean)


def delay_steps(delay: float, control_rate: float) -> int:
    """The measurement delay in control steps; ScenarioError if it is not a whole number
    of them (to 10⁻⁹ of a step)."""
    steps = delay * control_rate
    n = round(steps)
    if abs(steps - n) > 1e-9 * max(1.0, steps):
        dt = 1.0 / control_rate
        raise ScenarioError(
            "uncertainty.measurement_delay", delay,
            f"must be a whole number of control steps: one of 0, {dt:g}, {2 * dt:g}, … "
            f"(multiples of 1/sim.control_rate = {dt:g} s) up to "
            f"{MAX_MEASUREMENT_DELAY:g} s")
    return n
@dataclass(frozen=True)
class Estimation:
    """What the vehicle knows of the plate (issue 13; docs/estimation.md).

    ``enabled = false`` is the paper's controller: designed once for the start values of
    ``platform`` and never told of any drift. With it on, the controller never reads the
    true λ*(t): it sees samples of it every 1/``measurement_rate`` s with Gaussian noise
    of σ = ``measurement_noise`` (seeded from ``noise.seed``), estimates A, T and ϑ online
    (:mod:`orbitland_viz.plate_estimator`) and flies the design of its estimates. The
    estimator starts from T(1 + ``initial_period_error``), A(1 + ``initial_amplitude_error``)
    and ϑ + ``initial_phase_error``.

    ``initial_harmonics_error`` is the first guess's error in the plate's *shape*: every
    harmonic's amplitude relative to its fundamental is guessed ρ_k(1 + e_H) (on every
    axis). Along x the controller's constraint is designed for that guessed shape and
    flies the shape its filter estimates (docs/estimation.md, "Flying the estimated shape").
    """

    enabled: bool = False
    measurement_noise: float = 0.01
    measurement_rate: float = 50.0
    initial_period_error: float = 0.0
    initial_amplitude_error: float = 0.0
    initial_phase_error: float = 0.0
    initial_harmonics_error: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "enabled", _boolean("estimation.enabled", self.enabled))
        _set(self, "measurement_noise", _number(
            "estimation.measurement_noise", self.measurement_noise, 0.0, 1.0, why=" m"))
        _set(self, "measurement_rate", _number(
            "estimation.measurement_rate", self.measurement_rate, 1.0, 10_000.0, why=" Hz"))
        _set(self, "initial_period_error", _number(
            "estimation.initial_period_error", self.initial_period_error, -0.5, 0.5,
            why=" (relative error of the first guess of T)"))
        _set(self, "initial_amplitude_error", _number(
            "estimation.initial_amplitude_error", self.initial_amplitude_error, -0.5, 0.5,
            why=" (relative error of the first guess of A_λ)"))
        _set(self, "initial_phase_error", _number(
            "estimation.initial_phase_error", self.initial_phase_error, -math.pi, math.pi,
            why=" rad"))
        _set(self, "initial_harmonics_error", _number(
            "estimation.initial_harmonics_error", self.initial_harmonics_error, -0.5, 0.5,
            why=" (relative error of the first guess of each harmonic's A_k/A_λ)"))


#: Bandwidth range of ``control.disturbance_observer``, rad/s (0: off): slower than the
#: LQR's attitude loop would starve it, faster than ~50 rad/s amplifies measurement noise
#: and the delay (docs/robustness.md).
DISTURBANCE_OBSERVER_RANGE = (0.5, 50.0)
CONSTRAINT_FAMILIES = ("roll", "pitch")
SCHEDULES = ("time", "phase")
LANDINGS = ("paper", "phase-locked")
#: when ``phase-locked`` closes the last clearance over a sea deck (docs/deck.md)
DECK_TIMINGS = ("predicted", "on-arrival")
LATERALS = ("ignored", "stabilized")
#: κ2 of (36a)/(37b): as derived (ERRATA 6), or as printed, half of it (teaching only).
KAPPA2_FORMS = ("corrected", "printed")


@dataclass(frozen=True)
class Control:
    """Options beyond the paper; every default is the paper's choice.

    - ``family``: the constraint set, ``roll`` is (32); ``pitch`` tilts θ instead of φ.
    - ``schedule``: R(t) on time as in (20)-(22) (ERRATA 9) or on orbital phase.
    - ``altitude_feedforward``: use ẏ1 = ż − ż* instead of ż (ERRATA 8).
    - ``landing``: the landing strategy; ``paper`` is the paper's method.
      ``phase-locked`` (docs/phase_locked.md) schedules the gain on the vehicle's orbital
      phase (whatever ``schedule`` says), pulls that phase onto the plate's by modulating
      the constraint slope, ν' = ν(1 + ε), and descends on the ramp while it locks, going
      below a hold altitude above the plate only when locked.
      The ``lock_*`` fields tune it; ``paper`` ignores them:
    - ``lock_gain``: k of ε = sat(−k(δ + ∫δ/T_i)), per rad of phase error δ;
    - ``lock_max_modulation``: the bound ε_max of |ε|;
    - ``lock_integral_time``: T_i of the phase loop's integral action, s (0: none);
    - ``lock_tolerance_deg`` and ``lock_dwell``: locked when the filtered |δ| stays under
      the tolerance (and I near zero) for the dwell time, s;
    - ``lock_energy_bound``: the bound on the energy error I fed to the LQR, in units of
      the orbit's energy g·ν·A_λ²;
    - ``lock_hold_height``: the descent runs on the paper's ramp while the phase locks,
      but waits this high above the landing altitude (m) until it is locked.
    - ``lateral``: ``ignored`` is the paper's choice, (28b) dropped for control (ERRATA 11);
      ``stabilized`` appends e_y = y − λ_y*(t) and ė_y to the transverse state and solves
      (21) for the 11-state system (docs/lateral.md).
    - ``disturbance_observer``: 0 (off) is the paper's controller. A bandwidth ω_o in
      rad/s turns on integral action against the plant's errors (docs/robustness.md): an
      observer estimates the translational acceleration the model does not explain (the
      drag of the wind, a wrong mass or thrust gain) and the law cancels it, through the
      thrust (z), the constraint's tilt (x) and, with ``lateral = "stabilized"``, the
      steering angle (y).
    - ``deck_timing`` (a heaving deck, ``phase-locked`` only): ``predicted`` (the default)
      times the last descent, at a crest of a periodic heave or, over a sea, when it is
      predicted to touch down in a quiet window (small heave rate below
      ``deck_quiet_rate`` m/s, tilt below ``deck_quiet_tilt`` degrees; docs/deck.md);
      ``on-arrival`` is the baseline that closes the clearance as soon as it is locked.
    - ``kappa2``: ``corrected`` (the default) designs with κ2 of (19b) as Section II
      derives it, [0, −2gλ̇*(1 + ν²λ*²), 0, 0] for the paper's constraint (ERRATA 6);
      ``printed`` designs with the value printed in (36a)/(37b), half of that: the
      paper's typo, offered for teaching only. The plant is the same either way, so the
      design's model is then wrong; the design also reports the Floquet multipliers of
      the true linearized loop under the gains it made (docs/errata.md).
    """

    family: str = "roll"
    schedule: str = "time"
    altitude_feedforward: bool = False
    landing: str = "paper"
    lock_gain: float = 0.5
    lock_max_modulation: float = 0.2
    lock_integral_time: float = 10.0
    lock_tolerance_deg: float = 2.0
    lock_dwell: float = 2.0
    lock_energy_bound: float = 1.0
    lock_hold_height: float = 0.25
    lateral: str = "ignored"
    disturbance_observer: float = 0.0
    kappa2: str = "corrected"
    deck_timing: str = "predicted"
    deck_quiet_rate: float = 0.3
    deck_quiet_tilt: float = 2.0

    def __post_init__(self) -> None:
        _set(self, "family", _choice("control.family", self.family, CONSTRAINT_FAMILIES))
        _set(self, "deck_timing", _choice("control.deck_timing", self.deck_timing,
                                          DECK_TIMINGS))
        _set(self, "deck_quiet_rate", _number(
            "control.deck_quiet_rate", self.deck_quiet_rate, 0.0, 5.0, lo_open=True,
            why=" m/s, the largest |heave rate| of a quiet window"))
        _set(self, "deck_quiet_tilt", _number(
            "control.deck_quiet_tilt", self.deck_quiet_tilt, 0.0, 20.0, lo_open=True,
            why=" deg, the largest deck tilt of a quiet window"))
        _set(self, "kappa2", _choice("control.kappa2", self.kappa2, KAPPA2_FORMS))
        _set(self, "lateral", _choice("control.lateral", self.lateral, LATERALS))
        _set(self, "schedule", _choice("control.schedule", self.schedule, SCHEDULES))
        _set(self, "altitude_feedforward", _boolean("control.altitude_feedforward",
                                                    self.altitude_feedforward))
        _set(self, "landing", _choice("control.landing", self.landing, LANDINGS))
        _set(self, "lock_gain", _number("control.lock_gain", self.lock_gain, 0.0, 10.0,
                                        lo_open=True, why=" per rad of phase error"))
        _set(self, "lock_max_modulation", _number(
            "control.lock_max_modulation", self.lock_max_modulation, 0.0, 0.5, lo_open=True,
            why=" (ν' = ν(1 + ε) must stay positive and near the designed ν)"))
        _set(self, "lock_integral_time", _number(
            "control.lock_integral_time", self.lock_integral_time, 0.0, 600.0,
            why=" s (0 turns the integral action off)"))
        _set(self, "lock_tolerance_deg", _number(
            "control.lock_tolerance_deg", self.lock_tolerance_deg, 0.0, 45.0, lo_open=True))
        _set(self, "lock_dwell", _number("control.lock_dwell", self.lock_dwell, 0.0, 60.0,
                                         why=" s"))
        _set(self, "lock_energy_bound", _number(
            "control.lock_energy_bound", self.lock_energy_bound, 0.0, 100.0, lo_open=True,
            why=" (in units of the orbit's energy g·ν·A_λ²)"))
        _set(self, "lock_hold_height", _number(
            "control.lock_hold_height", self.lock_hold_height, 0.05, 100.0,
            why=" m above the landing altitude (at least 5 times the 1 cm touchdown "
                "tolerance; beyond the start altitude it holds there)"))
        _set(self, "disturbance_observer", _off_or_number(
            "control.disturbance_observer", self.disturbance_observer,
            *DISTURBANCE_OBSERVER_RANGE, " rad/s, the bandwidth ω_o of the observer of the "
            "unmodelled force (drag, mass and thrust errors)"))


_GROUPS: dict[str, type] = {
    "platform": Platform,
    "gains": Gains,
    "vehicle": Vehicle,
    "initial_state": InitialState,
    "task": Task,
    "noise": Noise,
    "sim": Sim,
    "control": Control,
    "uncertainty": Uncertainty,
    "estimation": Estimation,
    "sea": Sea,
}


@dataclass(frozen=True)
class Scenario:
    """One experiment. Groups default to the paper's case 1."""

    platform: Platform = field(default_factory=Platform)
    gains: Gains = field(default_factory=Gains)
    vehicle: Vehicle = field(default_factory=Vehicle)
    initial_state: InitialState = field(default_factory=InitialState)
    task: Task = field(default_factory=Task)
    noise: Noise = field(default_factory=Noise)
    sim: Sim = field(default_factory=Sim)
    control: Control = field(default_factory=Control)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    estimation: Estimation = field(default_factory=Estimation)
    sea: Sea = field(default_factory=Sea)

    def __post_init__(self) -> None:
        for name, cls in _GROUPS.items():
            if not isinstance(getattr(self, name), cls):
                raise ScenarioError(name, getattr(self, name), f"must be a {cls.__name__}")
        _check_drift(self.platform, self.task.duration,
                     1.0 + (self.control.lock_max_modulation
                            if self.control.landing == "phase-locked" else 0.0))
        if self.control.landing == "phase-locked":
            plat = self.platform
            nu, amp = plat.nu, plat.amplitude
            eps = self.control.lock_max_modulation
            tilt = math.degrees(math.atan(nu * (1.0 + eps) * amp))
            if plat.amplitude_y > 0.0 or plat.harmonics or plat.harmonics_y:
                tilt = combined_tilt_deg(nu, amp, plat.phase, plat.amplitude_y,
                                         plat.phase_y, nu_x=nu * (1.0 + eps),
                                         harmonics=plat.harmonics, period=plat.period,
                                         lateral_slope=plat._lateral_slope())
            if tilt > MAX_TILT_DEG:
                raise ScenarioError(
                    "control.lock_max_modulation", eps,
                    "with control.landing = 'phase-locked' the modulated constraint tilt "
                    "atan(ν(1 + ε_max)·A_λ)"
                    + (" combined with the lateral feed-forward for platform.amplitude_y"
                       if plat.amplitude_y > 0.0 else "")
                    + f" = {tilt:.1f}° must stay below {MAX_TILT_DEG:g}°; "
                    f"lower it or platform.amplitude")
            if plat.harmonics:
                _check_turning_points(plat, phase_locked=True)
        delay_steps(self.uncertainty.measurement_delay, self.sim.control_rate)
        est = self.estimation
        if est.enabled and est.initial_harmonics_error != 0.0 and self.platform.harmonics:
            _check_guessed_shape(self)
        _check_deck_clearance(self)
        if est.enabled and est.measurement_rate > self.sim.control_rate:
            raise ScenarioError(
                "estimation.measurement_rate", est.measurement_rate,
                f"must be at most sim.control_rate = {self.sim.control_rate:g} Hz (the "
                f"estimator runs inside the control loop, one sample per step at most)")
        steps = self.task.duration * self.sim.control_rate
        if steps > MAX_STEPS:
            raise ScenarioError(
                "task.duration", self.task.duration,
                f"times sim.control_rate = {self.sim.control_rate:g} Hz gives {steps:.0f} "
                f"steps; at most {MAX_STEPS} are allowed (memory cap, ~150 MB)")

    @property
    def n_steps(self) -> int:
        return round(self.task.duration * self.sim.control_rate)

    def replace(self, **groups: Any) -> Scenario:
        """A copy with whole groups replaced, e.g. ``s.replace(platform=Platform(period=4))``."""
        data = {name: getattr(self, name) for name in _GROUPS}
        for name, value in groups.items():
            if name not in _GROUPS:
                raise ScenarioError(name, value, "unknown group; allowed: " + ", ".join(_GROUPS))
            data[name] = value
        return Scenario(**data)

    def with_values(self, path: str, value: Any) -> Scenario:
        """A copy with one field changed by its path, e.g. ``"platform.period"``."""
        if not isinstance(path, str):
            raise ScenarioError(_show(path), value, "the field path must be a string such as "
                                "'platform.period'")
        group, _, key = path.partition(".")
        d = self.to_dict()
        if group not in d or key not in d[group]:
            raise ScenarioError(path, value, "unknown field")
        d[group][key] = value
        return Scenario.from_dict(d)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}
        for name in _GROUPS:
            group = getattr(self, name)
            out[name] = {
                f.name: _plain(getattr(group, f.name)) for f in fields(group)
            }
        return out

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls, data: Any) -> Scenario:
        """Build from the JSON that :meth:`to_dict` writes.

        Missing groups and keys take their defaults; unknown keys are refused.
        """
        if not isinstance(data, dict):
            raise ScenarioError("scenario", data, "must be a JSON object of groups: "
                                + ", ".join(_GROUPS))
        groups: dict[str, Any] = {}
        for name, value in data.items():
            if name not in _GROUPS:
                raise ScenarioError(_key(name), value, "unknown group; allowed: "
                                    + ", ".join(_GROUPS))
            groups[name] = _group_from_dict(name, _GROUPS[name], value)
        return cls(**groups)

    @classmethod
    def from_json(cls, text: str | bytes) -> Scenario:
        """Parse with :func:`json.loads` only (never eval or pickle); at most MAX_JSON_BYTES."""
        if not isinstance(text, str | bytes | bytearray):
            raise ScenarioError("scenario", type(text).__name__, "JSON must be given as text "
                                "(str or bytes)")
        # A str counts its UTF-8 bytes; check the cheap bound first (chars ≤ bytes).
        size = len(text) if len(text) > MAX_JSON_BYTES or not isinstance(text, str) else len(
            text.encode("utf-8", "surrogatepass"))
        if size > MAX_JSON_BYTES:
            raise ScenarioError("scenario", f"<{size} bytes>",
                                f"JSON must be at most {MAX_JSON_BYTES} bytes")
        try:
            data = json.loads(text)
        except (ValueError, RecursionError) as exc:
            raise ScenarioError("scenario", "<document>", f"is not valid JSON ({exc})") from None
        return cls.from_dict(data)


def guessed_harmonics(rows, error: float) -> tuple[tuple[int, float, float], ...]:
    """``rows`` (k, A_k, ϑ_k) as the first guess of ``estimation.initial_harmonics_error`` =
    ``error`` has them: every A_k times 1 + error (the fundamental and the phases kept)."""
    return tuple((int(k), float(a) * (1.0 + error), float(ph)) for k, a, ph in rows)


def guessed_platform(s: Scenario) -> Platform:
    """The plate the controller designs its constraint for with ``estimation`` on: the
    start plate with the guessed shape (:func:`guessed_harmonics` along x); the plate
    itself without estimation or without a shape error."""
    p, e = s.platform, s.estimation
    if not e.enabled or e.initial_harmonics_error == 0.0 or not p.harmonics:
        return p
    return dataclasses.replace(p, harmonics=guessed_harmonics(p.harmonics,
                                                              e.initial_harmonics_error))


def _check_guessed_shape(s: Scenario) -> None:
    """The guessed shape must be a plate the controller can design for: the scenario with
    the guessed plate (and no shape error of its own) must pass every check, one maximum
    and one minimum per period, the tilt caps (with the phase lock's ε_max), the phase
    lock's turning points and the deck's clearance."""
    e = s.estimation.initial_harmonics_error
    try:
        dataclasses.replace(s, platform=guessed_platform(s), estimation=dataclasses.replace(
            s.estimation, initial_harmonics_error=0.0))
    except ScenarioError as exc:
        raise ScenarioError(
            "estimation.initial_harmonics_error", e,
            f"the guessed shape (every platform.harmonics amplitude times {1.0 + e:g}) is "
            f"a plate the controller cannot design for: {exc.path} {exc.allowed}") from None


def _check_deck_clearance(s: Scenario) -> None:
    """The heaving, tilting deck (docs/deck.md) stays above the ground over the whole task
    (its lowest point, the pad's edge included), and the vehicle starts above its highest
    point. The drift's envelope e(t) = A(t)/A_λ scales the heave and the tilt."""
    p, task = s.platform, s.task
    if not deck_motion.moves(s):
        return
    a_end = p.amplitude + p.amplitude_rate * task.duration
    env = max(1.0, a_end / p.amplitude)
    up, down = deck_motion.max_heave(p) if deck_motion.heaves(p) else (0.0, 0.0)
    tilt = env * max(p.roll_amplitude, p.pitch_amplitude)
    what = "its heave"
    if s.sea.enabled:       # deterministic per seed: the extremes over the task
        env, what = 1.0, f"its heave over the task in this sea (sea.seed = {s.sea.seed})"
        up, down, tilt = _sea_deck_extremes(s)
    elif env > 1.0:
        if math.degrees(tilt) > MAX_DECK_TILT_DEG:
            raise ScenarioError(
                "platform.amplitude_rate", p.amplitude_rate,
                f"the drift scales the deck's roll and pitch by A(t)/A_λ = {env:.3g} by the "
                f"end of the task: they reach {math.degrees(tilt):.1f}°, past "
                f"{MAX_DECK_TILT_DEG:g}°")
        t_end = p.period + min(p.period_rate * task.duration, 0.0)
        acc = deck_motion.max_heave_acceleration(p) * env * (p.period / t_end) ** 2
        if acc > MAX_HEAVE_ACCELERATION:
            raise ScenarioError(
                "platform.amplitude_rate", p.amplitude_rate,
                f"the drift makes the deck's heave accelerate by up to {acc:.3g} m/s² by the "
                f"end of the task, past {MAX_HEAVE_ACCELERATION:.3g} m/s² (g/2)")
    edge = 0.5 * task.plate_size * math.sqrt(2.0) * math.sin(tilt)
    lowest = task.landing_altitude - env * down - edge
    if lowest <= 0.0:
        raise ScenarioError(
            "task.landing_altitude", task.landing_altitude,
            f"the deck's lowest point, {what} ({env * down:.3g} m down) and its tilted "
            f"pad's corner ({edge:.3g} m) below the landing altitude, would reach "
            f"{lowest:.3g} m, at or below the ground: raise task.landing_altitude above "
            f"{env * down + edge:.3g} m or lower the heave and tilt")
    highest = task.landing_altitude + env * up + edge
    start = -s.initial_state.z
    if start <= highest:
        raise ScenarioError(
            "initial_state.z", s.initial_state.z,
            f"the vehicle starts at altitude {start:.3g} m (−z), at or below the deck's "
            f"highest point, {highest:.3g} m (task.landing_altitude + the heave up + the "
            f"tilted pad's corner): start higher (z below {-highest:.3g} m)")


#: Hz of the grid on which a sea deck's extremes over the task are found (its fastest
#: components, 6 ωp, are sampled 8 times a period or more for Tp ≥ 2 s)
SEA_CHECK_RATE = 25.0


def _sea_deck_extremes(s: Scenario) -> tuple[float, float, float]:
    """(highest heave, deepest heave, largest tilt) of the true deck (the platform plus the
    sea) over [0, task.duration], m, m, rad."""
    t = np.linspace(0.0, s.task.duration, max(2, math.ceil(s.task.duration * SEA_CHECK_RATE)))
    z = deck_motion.true_heave(s, t).position
    att = deck_motion.true_attitude(s, t)
    tilt = deck_motion.tilt_angle(att[:, 0], att[:, 1])
    return float(max(np.max(z), 0.0)), float(max(-np.min(z), 0.0)), float(np.max(tilt))


def _check_drift(plat: Platform, duration: float, slope_factor: float) -> None:
    """The drifting plate must stay valid over the whole task, 0 ≤ t ≤ ``duration``: T(t) in
    [MIN_PERIOD, MAX_PERIOD], A(t) in (0, MAX_AMPLITUDE] and the constraint tilt
    atan(ν(t)·A(t)), ν(t) = (2π/T(t))²/g (times ``slope_factor`` = 1 + ε_max for
    phase-locked), below MAX_TILT_DEG. The refusal names the rate, its value and the end
    value of T or A that breaks the range, and when."""
    if plat.period_rate == 0.0 and plat.amplitude_rate == 0.0:
        return                      # the start values are checked by Platform itself
    t_end = duration
    p_end = plat.period + plat.period_rate * t_end
    if not MIN_PERIOD <= p_end <= MAX_PERIOD:
        # T(t) is linear: when does it leave the range?
        edge = MIN_PERIOD if p_end < MIN_PERIOD else MAX_PERIOD
        t_out = (edge - plat.period) / plat.period_rate
        raise ScenarioError(
            "platform.period_rate", plat.period_rate,
            f"T(t) = T + Ṫ·t goes from {plat.period:g} s to {p_end:.4g} s at the end of the "
            f"task (task.duration = {duration:g} s) and leaves [{MIN_PERIOD:g}, "
            f"{MAX_PERIOD:g}] s at t = {t_out:.4g} s; it must be in that range over the whole "
            f"task")
    a_end = plat.amplitude + plat.amplitude_rate * t_end
    if not 0.0 < a_end <= MAX_AMPLITUDE:
        edge = 0.0 if a_end <= 0.0 else MAX_AMPLITUDE
        t_out = (edge - plat.amplitude) / plat.amplitude_rate
        raise ScenarioError(
            "platform.amplitude_rate", plat.amplitude_rate,
            f"A(t) = A_λ + Ȧ·t goes from {plat.amplitude:g} m to {a_end:.4g} m at the end of "
            f"the task (task.duration = {duration:g} s) and leaves (0, {MAX_AMPLITUDE:g}] m "
            f"at t = {t_out:.4g} s; it must be in that range over the whole task")
    # ν(t)A(t) = c·A(t)/T(t)²: its derivative has a linear numerator, so the maximum is at
    # an end or at one interior point; a fine grid plus both ends finds it.
    # the combined tilt costs 720 points, the harmonics' 4096
    n = 16 if plat.harmonics else 32 if plat.amplitude_y > 0.0 else 256
    ts = [t_end * k / n for k in range(n + 1)]
    worst_t, worst = 0.0, -1.0
    for t in ts:
        nu_t = nu_from_period(plat.period + plat.period_rate * t) * slope_factor
        a_t = plat.amplitude + plat.amplitude_rate * t
        if plat.harmonics:      # every amplitude scales with A(t)/A_λ
            scale = a_t / plat.amplitude
            p_t = plat.period + plat.period_rate * t
            rows = tuple((k, scale * a, ph) for k, a, ph in plat.harmonics)
            tilt = combined_tilt_deg(nu_t / slope_factor, a_t, plat.phase,
                                     scale * plat.amplitude_y, plat.phase_y, nu_x=nu_t,
                                     harmonics=rows, period=p_t)
        elif plat.amplitude_y > 0.0:
            tilt = combined_tilt_deg(nu_t / slope_factor, a_t, plat.phase, plat.amplitude_y,
                                     plat.phase_y, nu_x=nu_t)
        else:
            tilt = math.degrees(math.atan(nu_t * a_t))
        if tilt > worst:
            worst_t, worst = t, tilt
    # At t = 0 the start values are to blame, not a rate: Platform (without ε) and the
    # phase-locked check of Scenario (with ε) refuse them, naming their own field.
    if worst > MAX_TILT_DEG and worst_t > 0.0:
        field = "platform.amplitude_rate" if plat.amplitude_rate > 0.0 else "platform.period_rate"
        value = plat.amplitude_rate if field == "platform.amplitude_rate" else plat.period_rate
        a_w = plat.amplitude + plat.amplitude_rate * worst_t
        p_w = plat.period + plat.period_rate * worst_t
        raise ScenarioError(
            field, value,
            f"the drifting plate reaches A = {a_w:.4g} m with T = {p_w:.4g} s at t = "
            f"{worst_t:.4g} s (task.duration = {duration:g} s): the constraint tilt "
            f"atan(ν(t)·A(t)){' with ε_max' if slope_factor != 1.0 else ''} becomes "
            f"{worst:.1f}°; it must be below {MAX_TILT_DEG:g}° over the whole task")


def _plain(value: Any) -> Any:
    """Tuples (also nested, as platform.harmonics' rows) as lists, for JSON."""
    return [_plain(v) for v in value] if isinstance(value, tuple) else value


def _group_from_dict(name: str, cls: type, value: Any) -> Any:
    if not isinstance(value, dict):
        raise ScenarioError(name, value, "must be a JSON object with keys "
                            + ", ".join(f.name for f in fields(cls)))
    known = {f.name for f in fields(cls)}
    for key in value:
        if key not in known:
            raise ScenarioError(f"{name}.{_key(key)}", value[key],
                                "unknown key; allowed: " + ", ".join(sorted(known)))
    return cls(**value)


def _guard_arguments(cls: type, prefix: str) -> None:
    """Make ``cls(...)`` refuse unknown, surplus or doubled arguments with ScenarioError
    (named by field path) instead of the TypeError a dataclass raises."""
    init = cls.__init__
    names = tuple(f.name for f in fields(cls) if f.init)

    def path(key: Any) -> str:
        return f"{prefix}.{_key(key)}" if prefix else _key(key)

    @functools.wraps(init)
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        if len(args) > len(names):
            raise ScenarioError(prefix or "scenario", args, f"takes at most {len(names)} "
                                f"values ({', '.join(names)})")
        for key in kwargs:
            if key not in names:
                raise ScenarioError(path(key), kwargs[key], ("unknown key; allowed: "
                                    if prefix else "unknown group; allowed: ")
                                    + ", ".join(sorted(names) if prefix else names))
            if names.index(key) < len(args):
                raise ScenarioError(path(key), kwargs[key], "is given twice (by position "
                                    "and by name)")
        init(self, *args, **kwargs)

    cls.__init__ = __init__


for _name, _cls in _GROUPS.items():
    _guard_arguments(_cls, _name)
_guard_arguments(Scenario, "")
