"""The modified LQR (22)-(23): v = −Γ⁻¹(V̄ᵀ R(t_s) ζ) with the rows of R read from the design's
tables at the schedule time t_s.

The schedule (ERRATA 9): R on time (the paper), on the vehicle's orbital phase (``control.
schedule = "phase"``, and always for phase-locked), or on the realized orbit's time for a
general plate motion. On the estimated plate the rows are read bilinearly over the
design family at (T̂, Â), at the orbit phase fraction.

V̄ of (22) is [B, ρ̄]: ρ̄ = [2λ̇ s(q), 0, 0, 0] with s(q) = cψ tanθ + sψ tanφ / cθ, and with
the lateral axis the column c̄_y = [s_y(q), 0, 0, 0], s_y = e3_y/(cφcθ) (docs/lateral.md).
"""

from __future__ import annotations

import math

import numpy as np

from .jit import helper, stage


@stage
def schedule_time(design, lock, shape, estimated, phase_schedule, belief, guide, x, xd, t):
    """(t_s, frac): the time of R's schedule, and its orbit phase fraction (used by the
    design family on the estimated plate)."""
    two_pi = 2.0 * math.pi
    omega, period, phase = belief.omega, belief.period, design.phase
    if estimated:        # the same three schedules, on the estimated plate
        if shape.general and (lock.enabled or phase_schedule):
            # the realized orbit's time as a fraction of its period (the design's: the
            # scaled orbit runs through the same fractions, docs/deck.md)
            frac = ((shape.t_min + guide.orbit_time) / design.period) % 1.0
        elif lock.enabled:
            frac = ((guide.phase - phase) / two_pi) % 1.0
        elif phase_schedule:
            frac = ((math.atan2(x, xd / omega) - phase) / two_pi) % 1.0
        else:
            frac = ((belief.phase - phase) / two_pi) % 1.0
        return frac * period, frac
    if shape.general and (lock.enabled or phase_schedule):
        return (shape.t_min + guide.orbit_time) % period, 0.0
    if lock.enabled:      # (a) schedule on the vehicle's own orbital phase
        return ((guide.phase - phase) / omega) % period, 0.0
    if phase_schedule:
        ang = math.atan2(x, xd / omega)
        return ((ang - phase) / omega) % period, 0.0
    return t % period, 0.0


@helper
def gain_rows(tab: np.ndarray, ts: float, period: float, out: np.ndarray) -> None:
    """Cubic Hermite interpolation of the tabulated R rows at the schedule time ts.

    ``tab`` holds, per uniform node over one period, the values of the rows and then their
    time derivatives (from the Riccati equation itself), so the interpolant is 4th order.
    """
    n = tab.shape[0]
    ncol = out.shape[0]
    h = period / n
    u = ts / h
    i = int(u)             # ts ≥ 0, so truncation is the floor
    f = u - i
    i0 = i % n
    i1 = (i + 1) % n
    f2 = f * f
    f3 = f2 * f
    h00 = 2.0 * f3 - 3.0 * f2 + 1.0
    h10 = (f3 - 2.0 * f2 + f) * h
    h01 = -2.0 * f3 + 3.0 * f2
    h11 = (f3 - f2) * h
    for j in range(ncol):
        out[j] = (h00 * tab[i0, j] + h10 * tab[i0, ncol + j] + h01 * tab[i1, j]
                  + h11 * tab[i1, ncol + j])


@stage
def grid_weight(grid: np.ndarray, x: float) -> tuple[int, float]:
    """(i, f): x between grid[i] and grid[i+1] at fraction f, clamped to the grid's ends."""
    n = grid.shape[0]
    if n == 1 or x <= grid[0]:
        return 0, 0.0
    if x >= grid[n - 1]:
        return n - 2, 1.0
    i = 0
    while grid[i + 1] < x:
        i += 1
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


@helper
def family_rows(periods: np.ndarray, amplitudes: np.ndarray, tables: np.ndarray,
                shape_gains: np.ndarray, offsets: np.ndarray, period0: float, frac: float,
                period: float, amplitude: float, out: np.ndarray, tmp: np.ndarray) -> None:
    """The gain rows at orbit phase fraction ``frac`` ∈ [0, 1), bilinear over the design
    family in (T, A) (docs/estimation.md measures the error of this interpolation); with
    harmonics along x, plus Σ δc_j ∂R/∂c_j at the estimated shape's ``offsets``, the
    derivatives ``shape_gains`` tabulated over the start period ``period0``."""
    i, fi = grid_weight(periods, period)
    j, fj = grid_weight(amplitudes, amplitude)
    nt = periods.shape[0]
    na = amplitudes.shape[0]
    for c in range(out.shape[0]):
        out[c] = 0.0
    for di in range(2):
        wi = (1.0 - fi) if di == 0 else fi
        ii = min(i + di, nt - 1)
        if wi == 0.0:
            continue
        for dj in range(2):
            wj = (1.0 - fj) if dj == 0 else fj
            jj = min(j + dj, na - 1)
            if wj == 0.0:
                continue
            p_i = periods[ii]
            gain_rows(tables[ii, jj], frac * p_i, p_i, tmp)
            for c in range(out.shape[0]):
                out[c] += wi * wj * tmp[c]
    for k in range(shape_gains.shape[0]):
        gain_rows(shape_gains[k], frac * period0, period0, tmp)
        for c in range(out.shape[0]):
            out[c] += offsets[k] * tmp[c]


@stage
def lqr_input(ctrl, rows, zeta, trig, xd, v):
    """v of (22)-(23) from the rows R[0], R[5:9] (and R[10] with the lateral axis) at t_s,
    on the measured attitude ``trig``."""
    nz = zeta.shape[0]
    r0z = 0.0
    for j in range(nz):
        r0z += rows[j] * zeta[j]
    cf, sf, ct, st, cp, sp = trig
    s_q = cp * st / ct + sp * sf / (cf * ct)
    rho1 = 2.0 * xd * s_q
    for i in range(4):
        acc = 0.0
        for j in range(nz):
            acc += rows[nz + nz * i + j] * zeta[j]
        if i == 0:
            acc += rho1 * r0z
            if ctrl.lateral.enabled:    # the lateral column c̄_y of V̄, s_y(q) on input 1
                rlz = 0.0
                for j in range(nz):
                    rlz += rows[5 * nz + j] * zeta[j]
                acc += (cf * st * sp - sf * cp) / (cf * ct) * rlz
        v[i] = -ctrl.gamma_inv[i] * acc
