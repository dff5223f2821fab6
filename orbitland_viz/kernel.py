"""The compiled closed loop: controller (14), (22)-(23) and plant (28) in one numba loop.

It computes exactly what :class:`orbitland_viz.control.ReferenceController` and the casadi
plant compute, for the class of constraint families used here (z = z*, one angle equal to
atan(νλ), the other two constant: the paper's roll family (32) and the pitch family).
For that class the AD terms reduce to (ERRATA 2-7, checked against AD in the tests):

- K = E L⁻¹ B⁻¹ G: K[0,0] = −cφcθ/m, K[t,0] = c(λ)(cφsθcψ + sφsψ)/m on the tilt row t,
  identity elsewhere; w = [g, …, 2ν³λλ̇²/(1+ν²λ²)² on row t, …];
- ρ̄ = [2λ̇ s(q), 0, 0, 0] with s(q) = cψ tanθ + sψ tanφ / cθ;
- c(λ) = ν/(1+ν²λ²).

Integration: under zero-order hold the attitude (28d)-(28f) is a double integrator, which
is integrated exactly; the translational part (28a)-(28c) then depends on time only through
the attitude, so RK4 reduces to Simpson's rule on it (4th order). The attitude at the end
of a step is the one at the start of the next, so each step evaluates the trigonometry at
two new points.

Landing strategies (``landing`` argument, built by :func:`orbitland_viz.landing.kernel_vector`):

- ``paper`` (``landing[0] == 0``): exactly the paper's law; the code path and its floating
  point operations are those of the loop before the other strategy existed.
- ``phase-locked`` (``landing[0] == 1``): the supervisor of :class:`orbitland_viz.landing.PhaseLock`
  (docs/phase_locked.md): R scheduled on the vehicle's orbital phase, the constraint slope
  ν' = ν(1 + ε) modulated to pull the phase onto the plate's, the ramp of z*(t) run while
  the phase locks but held at a hold altitude above the plate until it is locked (the plan
  of :class:`orbitland_viz.landing.DescentPlan`), and the energy error I bounded before it
  enters the LQR. Every ν above (tilt reference, c(λ), w, I) is then ν'.

The lateral axis (``options.lateral``, docs/lateral.md): ζ gains e_y = y − λ_y*(t_s) and
ė_y = ẏ − λ̇_y*(t_s) (t_s the schedule time), the angle that steers y (θ for the roll
family, φ for pitch) is referred to the feed-forward atan(λ̈_y*(t_s)/a) with a = ∓g the
lateral lever of ConstraintFamily, its acceleration is added to v on that row, and the
column c̄_y = [s_y(q), 0, 0, 0], s_y = e3_y/(cφcθ), joins V̄ of (22). Off (``ignored``),
none of this runs and the loop computes bit for bit what it computed before.

The plant's errors (``options.errors``, :class:`PlantErrors`, docs/robustness.md): the
plant uses m(1 + e_m), J_b(1 + e_J) (rigid body) and the thrust u(1 + e_u) where the
controller uses the model's; with wind, the drag −c_d(v − w) joins (28a)-(28c) (RK4 on the
translational part, the attitude still exact) with w read from a table made before the
loop; the measurement is the state of ``delay_steps`` steps ago (a ring buffer). Scales 1,
no wind and no delay compute bit for bit the paper's run.

The disturbance observer (``options.observer``, :class:`DisturbanceObserver`,
docs/robustness.md): integral action against those errors. Per translational axis an
observer of the acceleration the model does not explain, d̂, is cancelled through the
thrust (z), the tilt reference (x) and, with the lateral axis, the steering angle (y).
Off (l2 = 0), none of it runs and the loop computes bit for bit what it computed before.

Status codes: 0 ok, 1 diverged (non-finite or runaway state), 2 flipped (|φ| or |θ| past
the limit), 3 ground (altitude below zero before touchdown).

The loop releases the GIL (``nogil``): the dashboard's basin sweep runs it on a thread
while the interactive worker and viser's event loop go on in the same process.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from . import plate_estimator

OK, DIVERGED, FLIPPED, GROUND = 0, 1, 2, 3
STATUS_NAMES = {OK: "ok", DIVERGED: "diverged", FLIPPED: "flipped", GROUND: "ground"}
RUNAWAY = 1e4  # m, m/s or rad: far outside anything the controller can bring back


class PlantErrors(NamedTuple):
    """What the plant does that the controller does not know (``scenario.uncertainty``,
    docs/robustness.md), as the loop reads it. Built by
    :func:`orbitland_viz.simulate.plant_errors`; :data:`NO_ERRORS`-like values (scales 1,
    no wind, no delay) make the loop compute bit for bit the paper's run."""

    #: the plant's m, J_b and thrust over the controller's: 1 + the relative errors.
    mass_scale: float
    inertia_scale: float
    thrust_scale: float
    #: c_d of the drag F = −c_d (v − w), N·s/m; 0 without wind (then ``wind`` is empty).
    drag: float
    #: (n_steps + 1, 3) the air's velocity w (mean + gusts) at each control instant, m/s.
    wind: np.ndarray
    #: the controller measures the state of this many control steps ago.
    delay_steps: int


class DisturbanceObserver(NamedTuple):
    """The observer of the unmodelled translational acceleration (``control.
    disturbance_observer``, docs/robustness.md), as the loop reads it. Built by
    :func:`orbitland_viz.simulate.disturbance_observer`; ``l2 == 0`` (the default) runs
    none of it and the loop computes bit for bit what it computed before.

    Per axis j of (28a)-(28c) the model is v̇_j = a_j + d_j, ḋ_j = 0, with a the
    acceleration of the commanded thrust on the model's mass, a = g e_z − u e3/m; the
    observer v̂̇ = a + d̂ + l1 (v − v̂), d̂̇ = l2 (v − v̂) on the measured v gives
    d̂ = l2/(s² + l1 s + l2)·d (l1 = 2ω_o, l2 = ω_o²: a double pole at −ω_o), and the law
    cancels d̂: u = m (g − v1 + d̂_z)/(cφcθ) in (14), atan(νλ) + d̂_x/g as the tilt
    reference, and, with the lateral axis, d̂_y/a on the steering angle.
    """

    l1: float
    l2: float
    #: |d̂_j| ≤ limit, m/s² (a bound against a wild start, far above any drag)
    limit: float


NO_OBSERVER = DisturbanceObserver(0.0, 0.0, 0.0)


class LoopOptions(NamedTuple):
    """The compiled loop's options beyond the paper's, as one typed record (numba reads a
    NamedTuple by field). Built in one place, :func:`orbitland_viz.simulate.loop_options`."""

    #: ``control.lateral == "stabilized"``: the 11-state ζ and the lateral feed-forward.
    lateral: bool
    #: the entry of y (1 φ, 2 θ, 3 ψ) that steers y: ë_y ≈ lateral_lever · y_j.
    lateral_index: int
    #: a = ∂ÿ/∂y_j at λ = 0, m/s²/rad (−g for the roll family, +g for pitch).
    lateral_lever: float
    #: λ_y*(t) = amplitude_y sin(2πt/T + phase_y), m and rad.
    amplitude_y: float
    phase_y: float
    #: the plant: PLANT_MODEL28 (28) or PLANT_RIGID_BODY (26c) with J_b = diag(jx, jy, jz).
    plant: int
    jx: float
    jy: float
    jz: float
    #: the plant's errors against the model, :class:`PlantErrors`.
    errors: PlantErrors
    #: integral action against them, :class:`DisturbanceObserver` (l2 = 0: none).
    observer: DisturbanceObserver


PLANT_MODEL28, PLANT_RIGID_BODY = 0, 1


class PlateModel(NamedTuple):
    """What the controller knows of the plate (issue 13, docs/estimation.md), one typed
    record. Built in one place, :func:`orbitland_viz.estimation.plate_model`.

    ``enabled`` false: the paper's controller, designed once for (A_λ, T, ϑ_λ) and fed
    the exact start values; none of the estimation code runs and the loop computes bit
    for bit what it computed before. ``enabled`` true: the loop never reads the true
    λ*(t). It takes the noisy samples ``samples[j]`` (taken at j·``sample_period``) once
    their time has come, runs the filter of :mod:`orbitland_viz.plate_estimator` on them,
    and flies the estimates: ν = ω̂²/g, I (38) on the orbit of amplitude Â, the phase
    schedule and the phase lock on φ̂(t) = φ̂_k + ω̂(t − t_k), and the gains of the design
    family ``tables`` interpolated at (T̂, Â).
    """

    enabled: bool
    #: the measured plate positions, m, one per sample_period from t = 0
    samples: np.ndarray
    sample_period: float
    #: the filter's tuning (EstimatorParams) and first guess (A, ω, ϑ)
    r: float
    q_ab: float
    q_w: float
    amplitude0: float
    omega0: float
    phase0: float
    #: the design family: the grid of T and of A, and gain tables (nT, nA, n, cols) of
    #: simulate.gain_table, all with the orbit phase of ``phase`` (the table's origin)
    periods: np.ndarray
    amplitudes: np.ndarray
    tables: np.ndarray
    #: (N, 3) output: Â, T̂, φ̂(t) wrapped, at each control step
    estimate_out: np.ndarray


class ConstraintShape(NamedTuple):
    """The tilt constraint f(λ) = atan(s(λ)) of a general plate motion (docs/harmonics.md),
    as one typed record; ``general = False`` (the paper's sine) leaves every closed form
    (atan(νλ), c(λ), w, (38)) and every floating-point operation as it was.

    Built by :func:`orbitland_viz.inverse_constraint.kernel_shape`. s and h are Chebyshev
    series in u = (λ − centre)/radius, continued linearly (s) and consistently (h) past
    the turning points; ν'/ν scales s and h (the phase lock's modulation).
    """

    general: bool
    centre: float
    radius: float
    #: Chebyshev coefficients of s = tan f, ds/dλ, d²s/dλ², h = λ̇² on the orbit, and
    #: q = h/((λ − λ_min)(λ_max − λ)) (the orbit's phase rate squared, θ̇² = q)
    s: np.ndarray
    ds: np.ndarray
    dds: np.ndarray
    h: np.ndarray
    q: np.ndarray
    #: τ(θ) = tau_rate·θ + Σ tau[k−1] sin kθ: the time along the orbit from its minimum
    tau_rate: float
    tau: np.ndarray
    #: θ(t) = ω(t − t_min) + Σ theta[k−1] sin(kω(t − t_min)): the plate's orbital phase
    theta: np.ndarray
    t_min: float
    #: past the turning points s bends to the slope nu0 over the width blend (m)
    nu0: float
    blend: float


@nb.njit(cache=True, nogil=True)
def _cheb(c, u):
    """Σ c_k T_k(u) by Clenshaw's recurrence."""
    b1 = 0.0
    b2 = 0.0
    for k in range(c.shape[0] - 1, 0, -1):
        b1, b2 = 2.0 * u * b1 - b2 + c[k], b1
    return u * b1 - b2 + c[0]


@nb.njit(cache=True, nogil=True)
def _sines(b, x):
    """Σ b[k−1] sin(kx), k = 1.., by the recurrence sin((k+1)x) = 2cos x sin kx − sin((k−1)x)."""
    c2 = 2.0 * math.cos(x)
    s_prev, s_cur = 0.0, math.sin(x)
    acc = 0.0
    for k in range(b.shape[0]):
        acc += b[k] * s_cur
        s_prev, s_cur = s_cur, c2 * s_cur - s_prev
    return acc


@nb.njit(cache=True, nogil=True)
def _shape_terms(shape, x, scale, g):
    """f(λ), f′(λ), f″(λ) of f = atan(scale·s(λ)) and h(λ)·scale, at λ = x."""
    u = (x - shape.centre) / shape.radius
    uc = min(max(u, -1.0), 1.0)
    dl = (u - uc) * shape.radius
    s_e = _cheb(shape.s, uc)
    d_e = _cheb(shape.ds, uc)
    if dl == 0.0:
        sv = scale * s_e
        dv = scale * d_e
        ddv = scale * _cheb(shape.dds, uc)
        h = scale * _cheb(shape.h, uc)
    else:       # the restoring continuation of inverse_constraint.TiltSeries.slope
        eps, nu0 = shape.blend, shape.nu0
        a = abs(dl)
        sg = 1.0 if dl > 0.0 else -1.0
        ex = math.exp(-a / eps)
        sv = scale * (s_e + nu0 * dl + (d_e - nu0) * eps * (1.0 - ex) * sg)
        dv = scale * (nu0 + (d_e - nu0) * ex)
        ddv = -scale * (d_e - nu0) / eps * ex * sg
        h = scale * (_cheb(shape.h, uc) - 2.0 * g * (s_e * dl + 0.5 * nu0 * dl * dl + (
            d_e - nu0) * eps * (a - eps * (1.0 - ex))))
    q1 = 1.0 + sv * sv
    return math.atan(sv), dv / q1, ddv / q1 - 2.0 * sv * dv * dv / (q1 * q1), h


@nb.njit(cache=True, nogil=True)
def _shape_phase(shape, x, xd, scale):
    """The vehicle's orbital phase θ_v (λ = centre − radius·cos θ, λ̇ = radius·sin θ·θ̇)
    and the time τ(θ_v) along the orbit from its minimum."""
    u = min(max((x - shape.centre) / shape.radius, -1.0), 1.0)
    rate = math.sqrt(max(scale * _cheb(shape.q, u), 1e-300))
    ang = math.atan2(xd / (shape.radius * rate), (shape.centre - x) / shape.radius)
    return ang, shape.tau_rate * ang + _sines(shape.tau, ang)


@nb.njit(cache=True, nogil=True)
def _plate_phase(shape, t, omega):
    """θ(t) of the plate's realized orbit."""
    arg = omega * (t - shape.t_min)
    return arg + _sines(shape.theta, arg)


@nb.njit(cache=True, nogil=True)
def _omega_terms(phi, theta, dphi, dtheta, dpsi):
    """ω = Q η̇ (25) and Q̇ η̇, for roll-pitch-yaw angles (model.euler_rate_matrix[_dot])."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    w0 = dphi - st * dpsi
    w1 = cf * dtheta + sf * ct * dpsi
    w2 = -sf * dtheta + cf * ct * dpsi
    q0 = -ct * dtheta * dpsi
    q1 = -sf * dphi * dtheta + (cf * ct * dphi - sf * st * dtheta) * dpsi
    q2 = -cf * dphi * dtheta + (-sf * ct * dphi - cf * st * dtheta) * dpsi
    return w0, w1, w2, q0, q1, q2


@nb.njit(cache=True, nogil=True)
def _body_torque(s, t1, t2, t3, jx, jy, jz):
    """τ_b of Section III, Q^{-T}(M τ̄ + D η̇) with M = QᵀJQ and D of (27b), which
    simplifies to J(Q τ̄ + Q̇ η̇) + ω × Jω (model.body_torque)."""
    cf, sf, ct, st = math.cos(s[3]), math.sin(s[3]), math.cos(s[4]), math.sin(s[4])
    w0, w1, w2, q0, q1, q2 = _omega_terms(s[3], s[4], s[9], s[10], s[11])
    a0 = t1 - st * t3 + q0
    a1 = cf * t2 + sf * ct * t3 + q1
    a2 = -sf * t2 + cf * ct * t3 + q2
    return (jx * a0 + w1 * jz * w2 - w2 * jy * w1,
            jy * a1 + w2 * jx * w0 - w0 * jz * w2,
            jz * a2 + w0 * jy * w1 - w1 * jx * w0)


@nb.njit(cache=True, nogil=True)
def _rigid_rhs(s, u, tb, jx, jy, jz, mass, g, out):
    """(27a) with (26c), J_b ω̇ = −ω × J_b ω + τ_b, η̈ = Q⁻¹(ω̇ − Q̇ η̇) (model.rigid_body_rhs)."""
    phi, theta = s[3], s[4]
    cf, sf, ct, st, cp, sp = _trig(phi, theta, s[5])
    w0, w1, w2, q0, q1, q2 = _omega_terms(phi, theta, s[9], s[10], s[11])
    r0 = (tb[0] - (w1 * jz * w2 - w2 * jy * w1)) / jx - q0
    r1 = (tb[1] - (w2 * jx * w0 - w0 * jz * w2)) / jy - q1
    r2 = (tb[2] - (w0 * jy * w1 - w1 * jx * w0)) / jz - q2
    ex, ey, ez = _e3(cf, sf, ct, st, cp, sp)
    for j in range(6):
        out[j] = s[6 + j]
    out[6] = -u * ex / mass
    out[7] = -u * ey / mass
    out[8] = g - u * ez / mass
    tt = st / ct                              # Q⁻¹ in closed form
    out[9] = r0 + sf * tt * r1 + cf * tt * r2
    out[10] = cf * r1 - sf * r2
    out[11] = (sf * r1 + cf * r2) / ct


@nb.njit(cache=True, nogil=True)
def _add_drag(s, kd, wx, wy, wz, out):
    """The drag acceleration −(c_d/m)(v − w) added to the velocity rows of ``out``."""
    out[6] -= kd * (s[6] - wx)
    out[7] -= kd * (s[7] - wy)
    out[8] -= kd * (s[8] - wz)


@nb.njit(cache=True, nogil=True)
def _trig(phi: float, theta: float, psi: float):
    return (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi),
            math.sin(psi))


@nb.njit(cache=True, nogil=True)
def _e3(cf, sf, ct, st, cp, sp) -> tuple[float, float, float]:
    """Third column of R_b (24): the thrust direction."""
    return cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct


@nb.njit(cache=True, nogil=True)
def _gain_rows(tab: np.ndarray, ts: float, period: float, out: np.ndarray) -> None:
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


@nb.njit(cache=True, nogil=True)
def _drag_step(s, h, kd, wx, wy, wz, a0x, a0y, a0z, amx, amy, amz, a1x, a1y, a1z):
    """One RK4 step of ṗ = v, v̇ = a(t) − k_d (v − w) on the translational rows of s, with
    a(t) known at the step's start, middle and end (the attitude is integrated exactly)."""
    a0 = (a0x, a0y, a0z)
    am = (amx, amy, amz)
    a1 = (a1x, a1y, a1z)
    w = (wx, wy, wz)
    for i in range(3):
        v = s[6 + i]
        k1 = a0[i] - kd * (v - w[i])
        v2 = v + 0.5 * h * k1
        k2 = am[i] - kd * (v2 - w[i])
        v3 = v + 0.5 * h * k2
        k3 = am[i] - kd * (v3 - w[i])
        v4 = v + h * k3
        k4 = a1[i] - kd * (v4 - w[i])
        s[i] += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        s[6 + i] += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@nb.njit(cache=True, nogil=True)
def _grid_weight(grid: np.ndarray, x: float) -> tuple[int, float]:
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


@nb.njit(cache=True, nogil=True)
def _family_rows(plate, frac: float, period: float, amplitude: float, out: np.ndarray,
                 tmp: np.ndarray) -> None:
    """The gain rows at orbit phase fraction ``frac`` ∈ [0, 1), bilinear over the design
    family in (T, A) (docs/estimation.md measures the error of this interpolation)."""
    i, fi = _grid_weight(plate.periods, period)
    j, fj = _grid_weight(plate.amplitudes, amplitude)
    nt = plate.periods.shape[0]
    na = plate.amplitudes.shape[0]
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
            p_i = plate.periods[ii]
            _gain_rows(plate.tables[ii, jj], frac * p_i, p_i, tmp)
            for c in range(out.shape[0]):
                out[c] += wi * wj * tmp[c]


@nb.njit(cache=True, nogil=True)
def _toward(seg_alt: float, seg_t: float, target: float, rate: float, t: float):
    """The phase-locked plan's segment: from seg_alt at seg_t toward target at ``rate``;
    (altitude*, its rate) at t. :class:`orbitland_viz.landing.DescentPlan` in Python."""
    d = target - seg_alt
    travel = rate * (t - seg_t)
    if travel >= abs(d):
        return target, 0.0
    if d > 0.0:
        return seg_alt + travel, rate
    return seg_alt - travel, -rate


@nb.njit(cache=True, nogil=True)
def closed_loop(x0, n_steps, dt, mass, nu, g, gamma_inv, tilt, ref_angles, tab, period,
                phase, lam0, lamd0, plan, feedforward, phase_schedule, noise, flip_limit,
                landing_altitude, t_out, state_out, zeta_out, input_out, zref_out,
                landing, landing_out, options, shape, plate, stop_at_touchdown=False):
    """Simulate n_steps control periods; fill the outputs; return (status, last index).

    ``stop_at_touchdown`` ends the run (status ok) once it has touched down (been within
    1 cm of the landing altitude) and the plan z* has reached the plate: a sweep has its
    answer there. A run that crosses the plate's altitude while diverging, before the
    descent is over, does not stop.

    ``landing`` holds the strategy's parameters in the order of
    :data:`orbitland_viz.landing.KERNEL_PARAMS`; with
    ``landing[0] == 0`` (``paper``) the loop computes exactly the paper's law.
    ``landing_out[k]`` receives [δ, ε, locked, ν'] at each step: the wrapped phase error of
    the vehicle against the plate, the slope modulation, the lock flag (the plan may go
    below the hold altitude) and the slope used.
    ``options`` is a :class:`LoopOptions`; with ``options.lateral`` the table ``tab`` holds
    the six rows R[0], R[5:9], R[10] of the 11-state design and ``zeta_out`` has 11 columns.
    ``shape`` is a :class:`ConstraintShape`: with ``shape.general`` the tilt f(λ), its
    derivatives, I = λ̇² − h(λ) and the orbital phases come from its series.
    ``plate`` is a :class:`PlateModel`: with ``plate.enabled`` the controller flies its
    estimates of the plate instead of the exact start values.
    """
    gen = shape.general
    f2 = h_x = tau_v = 0.0     # f″(λ), h(λ), τ(θ_v): set each step when gen
    t_go, alt_freeze = -math.inf, 0.0   # gen: the timed touchdown's pause (phase-locked)
    omega = 2.0 * math.pi / period
    alt0, alt1, r0, r1 = plan[0], plan[1], plan[2], plan[3]
    slope = (alt1 - alt0) / (r1 - r0)
    # ---- phase-locked landing (docs/phase_locked.md) -----------------------------------
    locking = landing[0] == 1.0
    k_lock, eps_max, eps_keep = landing[1], landing[2], landing[3]
    delta_tol, n_dwell, i_tol = landing[4], landing[5], landing[6]
    i_max, amp, lock_keep = landing[7], landing[8], landing[9]
    ki_dt, band, sig_max = landing[10], landing[11], landing[12]
    alt_hold, unlock = landing[13], landing[14]
    eps = 0.0                 # the slope modulation ε (low-pass filtered), ν' = ν(1 + ε)
    sig = 0.0                 # the integral of δ (PI phase loop), in rad
    d_f = 0.0                 # δ and I low-pass filtered for the lock test
    i_f = 0.0
    dwell = 0                 # consecutive steps inside the lock tolerance
    locked = False            # below the hold altitude only while locked (hysteresis)
    plan_rate = abs(alt1 - alt0) / (r1 - r0)    # the plan's segments: the ramp's rate
    seg_alt, seg_t, seg_target = alt0, 0.0, alt0
    two_pi = 2.0 * math.pi
    s = x0.copy()
    meas = np.empty(12)
    rows = np.empty(tab.shape[1] // 2)
    # ---- the lateral axis (docs/lateral.md) --------------------------------------------
    lat = options.lateral
    nz = 11 if lat else 9
    lat_j = options.lateral_index
    lat_a = options.lateral_lever
    amp_y, phase_y = options.amplitude_y, options.phase_y
    zeta = np.empty(nz)
    v = np.empty(4)
    rk = np.empty((4, 12))      # the rigid-body plant's RK4 stages
    stage = np.empty(12)
    use_noise = noise.shape[0] > 0
    # ---- the plant's errors (docs/robustness.md): all 1 / 0 reproduce the paper's run ----
    err = options.errors
    m_plant = mass * err.mass_scale
    j_scale = err.inertia_scale
    windy = err.wind.shape[0] > 0
    kd = err.drag / m_plant
    n_delay = err.delay_steps
    # the measured state's ring buffer: slot k % (n_delay+1) gets s_k, the slot after it
    # holds s_{k−n_delay} (the initial state before that)
    ring = np.empty((n_delay + 1, 12))
    for i in range(n_delay + 1):
        for j in range(12):
            ring[i, j] = x0[j]
    exact_attitude = not use_noise and n_delay == 0
    # ---- the disturbance observer (docs/robustness.md): l2 = 0 runs none of it ----------
    dob = options.observer
    dob_on = dob.l2 > 0.0
    v_hat = np.empty(3)       # the observer's velocity, from the measured one at t = 0
    d_hat = np.zeros(3)       # the unmodelled acceleration, m/s²
    for j in range(3):
        v_hat[j] = x0[6 + j]
    # the commanded thrust and its part without d̂_z, aligned with the measurement
    u_ring = np.zeros((n_delay + 1, 2))
    touched = False
    # Trigonometry of the true attitude at the start of the step; without noise the
    # controller measures exactly this attitude and re-uses it.
    tr = _trig(s[3], s[4], s[5])
    ex, ey, ez = _e3(*tr)
    # ---- the plate as estimated (docs/estimation.md) -----------------------------------
    est_on = plate.enabled
    est = np.empty(plate_estimator.STATE_SIZE)
    tmp_rows = np.empty(rows.shape[0])
    n_samples = plate.samples.shape[0]
    j_next = 0                # the next sample to take
    t_sample = 0.0            # when the last one was taken
    phase_d = phase           # the tables' origin: the designs' orbit phase ϑ
    frac = 0.0                # the orbit phase fraction the family is read at
    if est_on:
        plate_estimator.init(est, plate.amplitude0, plate.omega0, plate.phase0)
    status = 0
    k_last = n_steps
    for k in range(n_steps + 1):
        t = k * dt
        if n_delay > 0:
            slot = k % (n_delay + 1)
            for j in range(12):
                ring[slot, j] = s[j]
            old = (k + 1) % (n_delay + 1)
            for j in range(12):
                meas[j] = ring[old, j] + (noise[k, j] if use_noise else 0.0)
        else:
            for j in range(12):
                meas[j] = s[j] + (noise[k, j] if use_noise else 0.0)
        x, z, phi, theta, psi = meas[0], meas[2], meas[3], meas[4], meas[5]
        if dob_on:      # the observer's correction from the measured velocity
            for j in range(3):
                e_v = meas[6 + j] - v_hat[j]
                d_hat[j] = min(max(d_hat[j] + dt * dob.l2 * e_v, -dob.limit), dob.limit)
                v_hat[j] += dt * dob.l1 * e_v
        xd, zd, phid, thetad, psid = meas[6], meas[8], meas[9], meas[10], meas[11]
        if est_on:
            # every sample whose time has come (causal: none from the future)
            while j_next < n_samples and j_next * plate.sample_period <= t + 1e-9 * dt:
                plate_estimator.step(est, plate.samples[j_next],
                                     plate.sample_period if j_next > 0 else 0.0, plate.r,
                                     plate.q_ab, plate.q_w)
                t_sample = j_next * plate.sample_period
                j_next += 1
            a_hat, w_hat, ph_hat = plate_estimator.outputs(est)
            # the family covers the range the estimate may take; outside it, its edge
            w_lo = two_pi / plate.periods[plate.periods.shape[0] - 1]
            w_hi = two_pi / plate.periods[0]
            omega = min(max(w_hat, w_lo), w_hi)
            period = two_pi / omega
            nu = omega * omega / g
            amp = min(max(a_hat, plate.amplitudes[0]),
                      plate.amplitudes[plate.amplitudes.shape[0] - 1])
            plate_phase = ph_hat + omega * (t - t_sample)
            plate.estimate_out[k, 0] = amp
            plate.estimate_out[k, 1] = period
            plate.estimate_out[k, 2] = (plate_phase + math.pi) % two_pi - math.pi
        else:
            plate_phase = omega * t + phase
        # ---- orbital phase of the vehicle, its error against the plate's -------------
        om_v = omega * math.sqrt(1.0 + eps) if locking else omega
        if gen:     # the phase on the realized orbit (its time parametrization)
            ang_v, tau_v = _shape_phase(shape, x, xd, 1.0 + eps if locking else 1.0)
            ang_p = _plate_phase(shape, t, omega)
        else:       # plate_phase: ωt + ϑ, or the estimate φ̂(t)
            ang_v = math.atan2(x, xd / om_v)
            ang_p = plate_phase
        delta = (ang_v - ang_p + math.pi) % two_pi - math.pi
        if locking:
            # (b) pull the phase in: ε = sat(−kδ) (smooth), low-pass filtered, ν' = ν(1+ε)
            eps_cmd = eps_max * math.tanh(-k_lock * (delta + sig) / eps_max)
            eps = eps_cmd + (eps - eps_cmd) * eps_keep
            nu_p = nu * (1.0 + eps)
            # I for the orbit of λ̈ + gν'λ = 0 through the plate's amplitude
            if gen:
                i_raw = xd * xd - _shape_terms(shape, x, 1.0 + eps, g)[3]
            else:
                i_raw = xd * xd + g * nu_p * (x * x - amp * amp)
            # (c) locked: the filtered |δ| and |I| inside their tolerances for the dwell
            if k == 0:
                d_f, i_f = delta, i_raw
            else:
                d_f += (1.0 - lock_keep) * ((delta - d_f + math.pi) % two_pi - math.pi)
                d_f = (d_f + math.pi) % two_pi - math.pi
                i_f = i_raw + (i_f - i_raw) * lock_keep
            if abs(d_f) < band:
                sig = min(max(sig + ki_dt * delta, -sig_max), sig_max)
            if abs(d_f) < delta_tol and abs(i_f) < i_tol:
                dwell += 1
            else:
                dwell = 0
            if not locked and dwell > 0 and dwell >= n_dwell:
                locked = True
                if gen:
                    # time the touchdown at the orbit's minimum, where the realized orbit
                    # and the plate agree in position, velocity (both zero) and
                    # acceleration (docs/harmonics.md): the plan pauses (less than a
                    # period) at its current altitude, then goes down at its rate
                    alt_freeze = _toward(seg_alt, seg_t, seg_target, plan_rate, t)[0]
                    t_start = max(t, r0)
                    t_arrive = t_start + (alt_freeze - alt1) / plan_rate
                    t_go = t_start + (shape.t_min - t_arrive) % period
            elif locked and (abs(d_f) > unlock * delta_tol or abs(i_f) > unlock * i_tol):
                locked = False
        else:
            nu_p = nu
        # ---- plan z*(t) ------------------------------------------------------------------
        if locking:      # the ramp's rate toward the hold altitude, or the plate if locked
            plan_target = alt0 if t < r0 else (alt1 if locked else alt_hold)
            if gen and locked and r0 <= t < t_go:
                plan_target = alt_freeze
            if plan_target != seg_target:
                seg_alt = _toward(seg_alt, seg_t, seg_target, plan_rate, t)[0]
                seg_t, seg_target = t, plan_target
            alt_ref, alt_rate = _toward(seg_alt, seg_t, seg_target, plan_rate, t)
        elif t < r0:     # the ramp is [r0, r1), as in AltitudePlan.z_ref_dot
            alt_ref, alt_rate = alt0, 0.0
        elif t >= r1:
            alt_ref, alt_rate = alt1, 0.0
        else:
            alt_ref, alt_rate = alt0 + slope * (t - r0), slope
        z_star = -alt_ref
        # ---- ζ = [I, y, ẏ] (9)-(11a), (38) -------------------------------------------
        if gen:
            tilt_ref, c, f2, h_x = _shape_terms(shape, x, nu_p / nu, g)
        else:
            c = nu_p / (1.0 + nu_p * nu_p * x * x)
            tilt_ref = math.atan(nu_p * x)
        if dob_on:      # ẍ ≈ −g tan(tilt): the tilt that cancels d̂_x
            tilt_ref += d_hat[0] / g
        if locking:
            # (d) bound the energy correction: I enters the LQR through a smooth saturation
            zeta[0] = i_max * math.tanh(i_raw / i_max) if i_max > 0.0 else i_raw
        elif gen:       # (38) generalized: the energy error λ̇² − h(λ)
            zeta[0] = xd * xd - h_x
        elif est_on:    # (38) on the orbit of amplitude Â: λ̇0² + gνλ0² = gνÂ²
            zeta[0] = xd * xd + g * nu * (x * x - amp * amp)
        else:
            zeta[0] = xd * xd - lamd0 * lamd0 + g * nu * (x * x - lam0 * lam0)
        zeta[1] = z - z_star
        zeta[5] = zd + (alt_rate if feedforward else 0.0)   # ż* = −(altitude rate)
        zeta[2] = phi - ref_angles[0] - (tilt_ref if tilt == 1 else 0.0)
        zeta[3] = theta - ref_angles[1] - (tilt_ref if tilt == 2 else 0.0)
        zeta[4] = psi - ref_angles[2] - (tilt_ref if tilt == 3 else 0.0)
        zeta[6] = phid - (c * xd if tilt == 1 else 0.0)
        zeta[7] = thetad - (c * xd if tilt == 2 else 0.0)
        zeta[8] = psid - (c * xd if tilt == 3 else 0.0)
        # ---- modified LQR (22)-(23) ----------------------------------------------------
        if est_on:       # the same three schedules, on the estimated plate
            if locking:
                frac = ((ang_v - phase_d) / two_pi) % 1.0
            elif phase_schedule:
                frac = ((math.atan2(x, xd / omega) - phase_d) / two_pi) % 1.0
            else:
                frac = ((plate_phase - phase_d) / two_pi) % 1.0
            ts = frac * period
        elif gen and (locking or phase_schedule):
            ts = (shape.t_min + tau_v) % period
        elif locking:      # (a) schedule on the vehicle's own orbital phase
            ts = ((ang_v - phase) / omega) % period
        elif phase_schedule:
            ang = math.atan2(x, xd / omega)
            ts = ((ang - phase) / omega) % period
        else:
            ts = t % period
        ff_acc = 0.0
        if lat:
            # the planar orbit: λ_y*(t_s) and the tilt that makes ÿ = λ̈_y* (a feed-forward
            # on the schedule, not a constraint), r = λ̈_y*/a, angle atan(r)
            arg = omega * ts + phase_y
            ly = amp_y * math.sin(arg)
            lyd = amp_y * omega * math.cos(arg)
            r = -omega * omega * ly / lat_a
            rd = -omega * omega * lyd / lat_a
            rdd = -omega * omega * r
            q1 = 1.0 + r * r
            zeta[lat_j + 1] -= math.atan(r)
            zeta[lat_j + 5] -= rd / q1
            ff_acc = rdd / q1 - 2.0 * r * rd * rd / (q1 * q1)
            zeta[9] = meas[1] - ly
            if dob_on:  # ÿ ≈ a·y_j: the steering angle that cancels d̂_y
                zeta[lat_j + 1] += d_hat[1] / lat_a
            zeta[10] = meas[7] - lyd
        if est_on:
            _family_rows(plate, frac, period, amp, rows, tmp_rows)
        else:
            _gain_rows(tab, ts, period, rows)
        r0z = 0.0
        for j in range(nz):
            r0z += rows[j] * zeta[j]
        cf, sf, ct, st, cp, sp = tr if exact_attitude else _trig(phi, theta, psi)
        s_q = cp * st / ct + sp * sf / (cf * ct)
        rho1 = 2.0 * xd * s_q
        for i in range(4):
            acc = 0.0
            for j in range(nz):
                acc += rows[nz + nz * i + j] * zeta[j]
            if i == 0:
                acc += rho1 * r0z
                if lat:         # the lateral column c̄_y of V̄, s_y(q) on the first input
                    rlz = 0.0
                    for j in range(nz):
                        rlz += rows[5 * nz + j] * zeta[j]
                    acc += (cf * st * sp - sf * cp) / (cf * ct) * rlz
            v[i] = -gamma_inv[i] * acc
        if lat:
            v[lat_j] += ff_acc
        # ---- feedback transformation (14) ---------------------------------------------
        if dob_on:
            u = mass * (g - v[0] + d_hat[2]) / (cf * ct)
            # The prediction over the step, with the thrust commanded when the measured
            # state was the true one (the delay's ring), on the measured attitude. The
            # horizontal rows take the thrust without d̂_z: d̂_z makes the delivered thrust
            # the intended one (a mass or thrust gain error scales the whole thrust
            # vector), and predicting x with the commanded one would make the x observer
            # cancel the correction's horizontal part (a 10 % mass error would then soften
            # the orbit by ~10 %).
            slot = k % (n_delay + 1)
            u_ring[slot, 0] = u
            u_ring[slot, 1] = mass * (g - v[0]) / (cf * ct)
            old = (k + 1) % (n_delay + 1)
            u_z, u_h = u_ring[old, 0] / mass, u_ring[old, 1] / mass
            m_x, m_y, m_z = _e3(cf, sf, ct, st, cp, sp)
            v_hat[0] += dt * (d_hat[0] - u_h * m_x)
            v_hat[1] += dt * (d_hat[1] - u_h * m_y)
            v_hat[2] += dt * (d_hat[2] + g - u_z * m_z)
        else:
            u = mass * (g - v[0]) / (cf * ct)
        if gen:         # w = −f″(λ)λ̇² on the tilt row
            w_t = -f2 * xd * xd
        else:
            w_t = 2.0 * nu_p**3 * x * xd * xd / (1.0 + nu_p * nu_p * x * x) ** 2
        k_t = c * (cf * st * cp + sf * sp) / mass
        tau_t = v[tilt] - w_t - k_t * u
        t1 = tau_t if tilt == 1 else v[1]
        t2 = tau_t if tilt == 2 else v[2]
        t3 = tau_t if tilt == 3 else v[3]
        # ---- record -------------------------------------------------------------------
        t_out[k] = t
        zref_out[k] = z_star
        for j in range(12):
            state_out[k, j] = s[j]
        for j in range(nz):
            zeta_out[k, j] = zeta[j]
        input_out[k, 0] = u
        input_out[k, 1] = t1
        input_out[k, 2] = t2
        input_out[k, 3] = t3
        landing_out[k, 0] = delta
        landing_out[k, 1] = eps
        landing_out[k, 2] = 1.0 if locked else 0.0
        landing_out[k, 3] = nu_p
        # ---- exit checks on the true state ----------------------------------------------
        # Non-finite first, then the flip limit, then a runaway: an attitude that leaps past
        # 80° in one step is reported as the flip it is.
        finite = math.isfinite(u)
        runaway = False
        for j in range(12):
            if not math.isfinite(s[j]):
                finite = False
            elif abs(s[j]) > RUNAWAY:
                runaway = True
        if not finite:
            status = 1
            k_last = k
            break
        if abs(s[3]) > flip_limit or abs(s[4]) > flip_limit:
            status = 2
            k_last = k
            break
        if runaway:
            status = 1
            k_last = k
            break
        altitude = -s[2]
        if abs(altitude - landing_altitude) <= 0.01:
            touched = True
        if stop_at_touchdown and touched and alt_ref == alt1:
            k_last = k
            break
        if altitude < 0.0 and not touched:
            status = 3
            k_last = k
            break
        if k == n_steps:
            break
        # the plant's thrust, mass and inertia (×1.0 is exact: the paper's run unchanged),
        # and the air's velocity held over the step
        u_p = u * err.thrust_scale
        if windy:
            wx, wy, wz = err.wind[k, 0], err.wind[k, 1], err.wind[k, 2]
        else:
            wx, wy, wz = 0.0, 0.0, 0.0
        if options.plant == PLANT_RIGID_BODY:
            # (26c): τ_b from the measured state with the controller's J_b, held over the
            # step; the plant's J_b(1 + e); classic RK4 as in simulate_reference
            tb = _body_torque(meas, t1, t2, t3, options.jx, options.jy, options.jz)
            pjx, pjy, pjz = options.jx * j_scale, options.jy * j_scale, options.jz * j_scale
            _rigid_rhs(s, u_p, tb, pjx, pjy, pjz, m_plant, g, rk[0])
            if windy:
                _add_drag(s, kd, wx, wy, wz, rk[0])
            for j in range(12):
                stage[j] = s[j] + 0.5 * dt * rk[0, j]
            _rigid_rhs(stage, u_p, tb, pjx, pjy, pjz, m_plant, g, rk[1])
            if windy:
                _add_drag(stage, kd, wx, wy, wz, rk[1])
            for j in range(12):
                stage[j] = s[j] + 0.5 * dt * rk[1, j]
            _rigid_rhs(stage, u_p, tb, pjx, pjy, pjz, m_plant, g, rk[2])
            if windy:
                _add_drag(stage, kd, wx, wy, wz, rk[2])
            for j in range(12):
                stage[j] = s[j] + dt * rk[2, j]
            _rigid_rhs(stage, u_p, tb, pjx, pjy, pjz, m_plant, g, rk[3])
            if windy:
                _add_drag(stage, kd, wx, wy, wz, rk[3])
            for j in range(12):
                s[j] += dt / 6.0 * (rk[0, j] + 2.0 * rk[1, j] + 2.0 * rk[2, j] + rk[3, j])
            tr = _trig(s[3], s[4], s[5])
            ex, ey, ez = _e3(*tr)
            continue
        # ---- plant (28) over one hold interval ----------------------------------------
        h = dt
        hm = 0.5 * h
        a0x, a0y, a0z = -u_p * ex / m_plant, -u_p * ey / m_plant, g - u_p * ez / m_plant
        mx, my, mz = _e3(*_trig(s[3] + s[9] * hm + 0.5 * t1 * hm * hm,
                                s[4] + s[10] * hm + 0.5 * t2 * hm * hm,
                                s[5] + s[11] * hm + 0.5 * t3 * hm * hm))
        s[3] += s[9] * h + 0.5 * t1 * h * h
        s[4] += s[10] * h + 0.5 * t2 * h * h
        s[5] += s[11] * h + 0.5 * t3 * h * h
        s[9] += t1 * h
        s[10] += t2 * h
        s[11] += t3 * h
        tr = _trig(s[3], s[4], s[5])
        ex, ey, ez = _e3(*tr)
        amx, amy, amz = -u_p * mx / m_plant, -u_p * my / m_plant, g - u_p * mz / m_plant
        a1x, a1y, a1z = -u_p * ex / m_plant, -u_p * ey / m_plant, g - u_p * ez / m_plant
        if windy:
            # the drag makes the acceleration depend on the velocity: classic RK4 on
            # (p, v) with the thrust's part at the step's start, middle and end
            _drag_step(s, h, kd, wx, wy, wz, a0x, a0y, a0z, amx, amy, amz, a1x, a1y, a1z)
            continue
        s[0] += h * s[6] + h * h / 6.0 * (a0x + 2.0 * amx)
        s[1] += h * s[7] + h * h / 6.0 * (a0y + 2.0 * amy)
        s[2] += h * s[8] + h * h / 6.0 * (a0z + 2.0 * amz)
        s[6] += h / 6.0 * (a0x + 4.0 * amx + a1x)
        s[7] += h / 6.0 * (a0y + 4.0 * amy + a1y)
        s[8] += h / 6.0 * (a0z + 4.0 * amz + a1z)
    return status, k_last
