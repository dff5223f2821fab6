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

Status codes: 0 ok, 1 diverged (non-finite or runaway state), 2 flipped (|φ| or |θ| past
the limit), 3 ground (altitude below zero before touchdown).

The loop releases the GIL (``nogil``): the dashboard's basin sweep runs it on a thread
while the interactive worker and viser's event loop go on in the same process.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

OK, DIVERGED, FLIPPED, GROUND = 0, 1, 2, 3
STATUS_NAMES = {OK: "ok", DIVERGED: "diverged", FLIPPED: "flipped", GROUND: "ground"}
RUNAWAY = 1e4  # m, m/s or rad: far outside anything the controller can bring back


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
                landing, landing_out, stop_at_touchdown=False):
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
    """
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
    zeta = np.empty(9)
    v = np.empty(4)
    use_noise = noise.shape[0] > 0
    touched = False
    # Trigonometry of the true attitude at the start of the step; without noise the
    # controller measures exactly this attitude and re-uses it.
    tr = _trig(s[3], s[4], s[5])
    ex, ey, ez = _e3(*tr)
    status = 0
    k_last = n_steps
    for k in range(n_steps + 1):
        t = k * dt
        for j in range(12):
            meas[j] = s[j] + (noise[k, j] if use_noise else 0.0)
        x, z, phi, theta, psi = meas[0], meas[2], meas[3], meas[4], meas[5]
        xd, zd, phid, thetad, psid = meas[6], meas[8], meas[9], meas[10], meas[11]
        # ---- orbital phase of the vehicle, its error against the plate's -------------
        om_v = omega * math.sqrt(1.0 + eps) if locking else omega
        ang_v = math.atan2(x, xd / om_v)
        delta = (ang_v - (omega * t + phase) + math.pi) % two_pi - math.pi
        if locking:
            # (b) pull the phase in: ε = sat(−kδ) (smooth), low-pass filtered, ν' = ν(1+ε)
            eps_cmd = eps_max * math.tanh(-k_lock * (delta + sig) / eps_max)
            eps = eps_cmd + (eps - eps_cmd) * eps_keep
            nu_p = nu * (1.0 + eps)
            # I for the orbit of λ̈ + gν'λ = 0 through the plate's amplitude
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
            elif locked and (abs(d_f) > unlock * delta_tol or abs(i_f) > unlock * i_tol):
                locked = False
        else:
            nu_p = nu
        # ---- plan z*(t) ------------------------------------------------------------------
        if locking:      # the ramp's rate toward the hold altitude, or the plate if locked
            plan_target = alt0 if t < r0 else (alt1 if locked else alt_hold)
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
        c = nu_p / (1.0 + nu_p * nu_p * x * x)
        tilt_ref = math.atan(nu_p * x)
        if locking:
            # (d) bound the energy correction: I enters the LQR through a smooth saturation
            zeta[0] = i_max * math.tanh(i_raw / i_max) if i_max > 0.0 else i_raw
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
        if locking:      # (a) schedule on the vehicle's own orbital phase
            ts = ((ang_v - phase) / omega) % period
        elif phase_schedule:
            ang = math.atan2(x, xd / omega)
            ts = ((ang - phase) / omega) % period
        else:
            ts = t % period
        _gain_rows(tab, ts, period, rows)
        r0z = 0.0
        for j in range(9):
            r0z += rows[j] * zeta[j]
        cf, sf, ct, st, cp, sp = _trig(phi, theta, psi) if use_noise else tr
        s_q = cp * st / ct + sp * sf / (cf * ct)
        rho1 = 2.0 * xd * s_q
        for i in range(4):
            acc = 0.0
            for j in range(9):
                acc += rows[9 + 9 * i + j] * zeta[j]
            if i == 0:
                acc += rho1 * r0z
            v[i] = -gamma_inv[i] * acc
        # ---- feedback transformation (14) ---------------------------------------------
        u = mass * (g - v[0]) / (cf * ct)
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
        for j in range(9):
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
        # ---- plant (28) over one hold interval ----------------------------------------
        h = dt
        hm = 0.5 * h
        a0x, a0y, a0z = -u * ex / mass, -u * ey / mass, g - u * ez / mass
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
        amx, amy, amz = -u * mx / mass, -u * my / mass, g - u * mz / mass
        a1x, a1y, a1z = -u * ex / mass, -u * ey / mass, g - u * ez / mass
        s[0] += h * s[6] + h * h / 6.0 * (a0x + 2.0 * amx)
        s[1] += h * s[7] + h * h / 6.0 * (a0y + 2.0 * amy)
        s[2] += h * s[8] + h * h / 6.0 * (a0z + 2.0 * amz)
        s[6] += h / 6.0 * (a0x + 4.0 * amx + a1x)
        s[7] += h / 6.0 * (a0y + 4.0 * amy + a1y)
        s[8] += h / 6.0 * (a0z + 4.0 * amz + a1z)
    return status, k_last
