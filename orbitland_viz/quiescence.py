"""The quiescent-period predictor: from the deck's measured heave, roll and pitch, forecast
the next seconds and say whether they are quiet (issue 28 §3; docs/deck.md, "Quiet
windows").

The predictor, per channel (heave, roll, pitch), at each query time t:

1. take the measured samples at the model rate f_m (every D-th sample; no prefilter, so
   the forecast has no delay), the last of them at the *anchor* t_a ≤ t;
2. fit an autoregressive model y_j = Σ_{l=1..p} a_l y_{j−l} by least squares over the
   samples of the last ``window`` seconds up to t_a (the covariance method: the normal
   equations are windowed sums of lagged products, read off cumulative sums, so every
   query costs O(p²) plus one p×p solve; a relative ridge of 10⁻¹⁰ keeps them
   solvable when p exceeds twice the number of sinusoids in the signal);
3. iterate the model forward from the last p samples to t + ``horizon``;
4. the heave rate is the five-point central difference of that sequence (measured
   samples before t_a, forecasts after), accurate to (ωΔ)⁴/30 for a component of
   frequency ω at the model step Δ = 1/f_m; the deck's tilt from the vertical is
   arccos(cos φ cos θ).

A window [t, t + horizon] is *quiet* when on every forecast point in it |heave rate| ≤
``limits.heave_rate`` and tilt ≤ ``limits.tilt``. Everything at a query time t uses only
samples taken at or before t (causal), so a table over the whole task can be computed
before the loop (the deck's motion never depends on the vehicle). A sum of m sinusoids
obeys a linear recurrence of order 2m exactly, so with p ≥ 2m and no noise the forecast
is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["QuietLimits", "QuietPrediction", "decimation", "predict_quiet"]

#: Five-point central-difference weights of the first derivative, × 1/(12Δ).
_STENCIL = np.array([1.0, -8.0, 0.0, 8.0, -1.0]) / 12.0
_RIDGE = 1e-10
_PASS_BYTES = 32 * 2**20


@dataclass(frozen=True)
class QuietLimits:
    """What counts as quiet: |heave rate| ≤ ``heave_rate`` (m/s) and tilt ≤ ``tilt`` (rad)."""

    heave_rate: float = 0.3
    tilt: float = math.radians(2.0)

    def __post_init__(self) -> None:
        for name in ("heave_rate", "tilt"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"limits.{name} = {value!r}: must be a positive number")


class QuietPrediction(NamedTuple):
    """The forecasts at N query times on S points each: point s of query n is at time
    ``anchor[n] + offsets[s]`` (anchor: the last model sample at or before the query)."""

    anchor: NDArray[np.float64]            #: (N,) s
    offsets: NDArray[np.float64]           #: (S,) s, 0, Δ, 2Δ, …
    heave: NDArray[np.float64]             #: (N, S) m
    heave_rate: NDArray[np.float64]        #: (N, S) m/s
    roll: NDArray[np.float64]              #: (N, S) rad
    pitch: NDArray[np.float64]             #: (N, S) rad
    tilt: NDArray[np.float64]              #: (N, S) rad, arccos(cos φ cos θ)
    in_window: NDArray[np.bool_]           #: (N, S) the points inside [t, t + horizon]
    peak_heave_rate: NDArray[np.float64]   #: (N,) max |heave rate| over the window, m/s
    peak_tilt: NDArray[np.float64]         #: (N,) max tilt over the window, rad
    quiet: NDArray[np.bool_]               #: (N,) the whole window within both limits
    available: NDArray[np.bool_]           #: (N,) enough samples to fit (else NaN, not quiet)


def _lagged_sums(y: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """Q[d, i + 1] = Σ_{i' ≤ i} y_{i'} y_{i'−d} (and Q[d, 0] = 0), d = 0..order."""
    q = np.zeros((order + 1, y.size + 1))
    for d in range(order + 1):
        q[d, d + 1:] = np.cumsum(y[d:] * y[:y.size - d])
    return q


def _fit(q: NDArray[np.float64], ends: NDArray[np.int64], starts: NDArray[np.int64],
         order: int) -> NDArray[np.float64]:
    """AR coefficients (N, p) from the rows j = starts..ends of each query's window."""
    lags = np.arange(order + 1)
    lo, hi = np.minimum.outer(lags, lags), np.maximum.outer(lags, lags)
    d = hi - lo
    # Σ_{j=s..e} y_{j−l} y_{j−m} = Q[m−l, e−l+1] − Q[m−l, s−l] for l ≤ m; flat indices
    # into Q are several times faster than the two-axis gather
    flat = q.ravel()
    base = (d * q.shape[1] - lo)[None]                            # (1, p+1, p+1)
    g = (np.take(flat, base + (ends + 1)[:, None, None])
         - np.take(flat, base + starts[:, None, None]))           # (N, p+1, p+1)
    r, rhs = g[:, 1:, 1:], g[:, 1:, 0]
    scale = np.trace(r, axis1=1, axis2=2) / order
    r = r + (_RIDGE * scale)[:, None, None] * np.eye(order)
    return np.linalg.solve(r, rhs[:, :, None])[:, :, 0]


def _forecast(y: NDArray[np.float64], ends: NDArray[np.int64], coef: NDArray[np.float64],
              steps: int) -> NDArray[np.float64]:
    """(N, 2 + 1 + steps): y at ends−2, ends−1, ends, then the model's forecasts."""
    order = coef.shape[1]
    hist = y[ends[:, None] - np.arange(order)[None, :]]           # newest first
    out = np.empty((ends.size, steps + 3))
    out[:, 0], out[:, 1], out[:, 2] = y[ends - 2], y[ends - 1], y[ends]
    for s in range(steps):
        nxt = np.einsum("np,np->n", coef, hist)
        out[:, 3 + s] = nxt
        hist = np.concatenate([nxt[:, None], hist[:, :-1]], axis=1)
    return out


def decimation(sample_period: float, model_rate: float = 4.0) -> int:
    """D: the model takes every D-th measured sample, D·``sample_period`` the nearest whole
    multiple to 1/``model_rate`` (at least 1)."""
    return max(1, round(1.0 / (model_rate * sample_period)))


def predict_quiet(samples: ArrayLike, sample_period: float, times: ArrayLike,
                  horizon: float = 4.0, limits: QuietLimits | None = None, *,
                  start_time: float = 0.0, model_rate: float = 4.0, order: int = 40,
                  window: float = 240.0) -> QuietPrediction:
    """Forecast the deck over [t, t + ``horizon``] at each query time and judge it quiet.

    ``samples`` (n, 3): measured heave (m), roll and pitch (rad), sample i taken at
    ``start_time`` + i·``sample_period`` (s). ``times`` (N,): the query times (s). The model
    runs at ``model_rate`` (Hz, rounded to a whole decimation of the samples) with
    ``order`` lags, fitted over the last ``window`` seconds (fewer while fewer are there,
    but at least 3·``order`` model samples). Defaults: 4 Hz, 40 lags (10 s of memory)
    and 240 s, from a sweep of the heave forecast's error on the patrol boat in sea state
    4 (``benchmarks/bench_quiescence.py``; docs/deck.md, "Quiet windows").

    Returns a :class:`QuietPrediction`. Queries with fewer than 3·``order`` model
    samples behind them, or a model step or more after the last one, are not
    ``available``: NaN forecasts, never quiet.
    """
    limits = limits if limits is not None else QuietLimits()
    x = np.asarray(samples, dtype=float)
    t = np.asarray(times, dtype=float).reshape(-1)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"samples must have shape (n, 3) (heave, roll, pitch), got {x.shape}")
    for name, value in (("sample_period", sample_period), ("horizon", horizon),
                        ("model_rate", model_rate), ("window", window)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: must be a positive number")
    if not (isinstance(order, int) and order >= 2):
        raise ValueError(f"order = {order!r}: must be a whole number ≥ 2")
    if not np.all(np.isfinite(x)) or not np.all(np.isfinite(t)):
        raise ValueError("samples and times must be finite")
    dec = decimation(sample_period, model_rate)
    step = dec * sample_period
    y = x[::dec]
    k = y.shape[0]
    # the last model sample at or before each query (a part in 10⁹ of slack for rounding)
    ends = np.floor((t - start_time) / step + 1e-9).astype(np.int64)
    past_the_samples = ends > k - 1     # the measurements stop before t: nothing to say
    ends = np.minimum(ends, k - 1)
    rows = max(3 * order, round(window / step))
    starts = np.maximum(order, ends - rows + 1)
    # at least 3·order model samples, and one within a model step of t
    available = (ends - starts + 1 >= 2 * order) & ~past_the_samples
    n_steps = math.ceil(horizon / step) + 1
    offsets = step * np.arange(n_steps + 1)
    anchor = start_time + step * ends.astype(float)
    shape = (t.size, offsets.size)
    channels = {name: np.full(shape, np.nan) for name in ("heave", "heave_rate", "roll",
                                                          "pitch")}
    # Queries between two model samples share their anchor, so its fit and forecast:
    # each anchor is computed once (a table at 1 kHz costs what one at 4 Hz does).
    anchors, back = np.unique(ends[available], return_inverse=True)
    todo = np.flatnonzero(available)
    # the normal equations take (p+1)² doubles per anchor: a few thousand of them a pass
    per_pass = max(1, _PASS_BYTES // (8 * (order + 1) ** 2))
    for j, name in enumerate(("heave", "roll", "pitch")):
        yj = y[:, j]
        q = _lagged_sums(yj, order)
        for a in range(0, anchors.size, per_pass):
            e = anchors[a:a + per_pass]
            coef = _fit(q, e, np.maximum(order, e - rows + 1), order)
            seq = _forecast(yj, e, coef, n_steps + 2)              # points −2 .. S+1
            mine = (back >= a) & (back < a + e.size)
            rows_of = back[mine] - a
            channels[name][todo[mine]] = seq[rows_of, 2:2 + offsets.size]
            if name == "heave":
                rate = sum(w * seq[:, i:i + offsets.size] for i, w in enumerate(_STENCIL))
                channels["heave_rate"][todo[mine]] = rate[rows_of] / step
    tilt = np.arccos(np.clip(np.cos(channels["roll"]) * np.cos(channels["pitch"]), -1.0, 1.0))
    when = anchor[:, None] + offsets[None, :]
    slack = 1e-9 * max(1.0, float(np.max(np.abs(t)))) if t.size else 0.0
    in_window = (when >= t[:, None] - slack) & (when <= t[:, None] + horizon + slack)
    peak_rate = np.where(in_window, np.abs(channels["heave_rate"]), -np.inf).max(axis=1,
                                                                               initial=-np.inf)
    peak_tilt = np.where(in_window, tilt, -np.inf).max(axis=1, initial=-np.inf)
    peak_rate[~available] = np.nan
    peak_tilt[~available] = np.nan
    quiet = available & (peak_rate <= limits.heave_rate) & (peak_tilt <= limits.tilt)
    return QuietPrediction(anchor, offsets, channels["heave"], channels["heave_rate"],
                           channels["roll"], channels["pitch"], tilt, in_window, peak_rate,
                           peak_tilt, quiet, available)
