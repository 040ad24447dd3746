"""Exact propagation of the beam's modal states over a step of any length (PHYSICS.md §3).

Each retained mode is a damped oscillator q̈ + C ω² q̇ + ω² q = f(t); each residual load type
a first-order lag C ż + z = f(t) (see ``beam.modal``). Over one step the forcing is

    f(t0 + τ) = b kV sin(Ω (t0+τ) + φ)  +  φ_c (F0 + F1 τ)  −  Γ a_u,

a sinusoid (the piezo), a linear polynomial (the coupling force F_b over the step) and a
constant (the stage's piecewise-constant acceleration). For such forcing the particular
solution is known in closed form (steady sinusoid + polynomial), so

    x(t0 + h) = e^{A h} [x(t0) − x_p(t0)] + x_p(t0 + h)

is exact for any h — the Duhamel integral of the paper, evaluated analytically. e^{A h} uses
the Putzer form with over-/under-/critically damped branches chosen so nothing overflows or
cancels (modes above ≈ the 7th are overdamped). For short steps (h·max(ω, Cω²) < 0.1, or
h/C < 0.1 for the lags) the polynomial force's response is summed as a Taylor series: through
the particular solution its ∝ f1/ω² terms cancel to O(h²), which at h = 1e-19 s left no digit.

All kernels are numba-compiled (cache=True) and allocation-free in the step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_TINY = 1e-250  # far below any physical modal amplitude (≈1e-12 kg^½·m), far above subnormals
# Below this h·max(ω, Cω²) (mode) or h/C (residual lag) the response to the polynomial force is
# summed as a Taylor series instead of through the particular solution: the particular's
# coefficients grow like f1/ω² = ΔF/(ω² h) and cancel to O(h²) in x_p(h) − e^{Ah} x_p(0), so
# the closed form loses ≈ log10(1/(ω h)²) digits, more with damping (at h = 1e-19 s, one ulp of
# t ≈ 7e-4 s, the unit-ramp rate response of the 686 rad/s mode had no correct digit). At the
# switch the closed form's relative error is ≤ 1e-10; the series needs ≤ ~17 terms there.
_Z_SERIES = 0.1
# Columns of a transition table row (``transitions``): exp(A h) as p11, p12, p21, p22, then
# the response from rest over h to a unit constant force (q, q̇) and to a unit-rate ramp τ
# (q, q̇). A table with only the first 4 columns still works (the rest is computed per call).
N_PTAB = 8


@njit(cache=True)
def _flush(x):
    """x, or 0 when |x| < _TINY (keeps decayed transients out of the subnormal range)."""
    return 0.0 if abs(x) < _TINY else x


@njit(cache=True)
def mode_transition(omega, c, h):
    """exp(A h) for A = [[0, 1], [−ω², −C ω²]] as (p11, p12, p21, p22); ω rad/s, C s, h s."""
    w2 = omega * omega
    sig = -0.5 * c * w2
    d2 = sig * sig - w2
    x = d2 * h * h
    if abs(x) < 1e-6:
        # Near critical damping: series of cosh(δh) and sinh(δh)/δ, valid for either sign of δ².
        e = math.exp(sig * h)
        cc = e * (1.0 + x / 2.0 + x * x / 24.0)
        ss = e * h * (1.0 + x / 6.0 + x * x / 120.0)
    elif d2 < 0.0:
        wd = math.sqrt(-d2)
        e = math.exp(sig * h)
        cc = e * math.cos(wd * h)
        ss = e * math.sin(wd * h) / wd
    else:
        dl = math.sqrt(d2)
        slow = -w2 / (dl - sig)  # = σ + δ without cancellation (σ < 0)
        fast = sig - dl
        e1 = math.exp(slow * h)
        e2 = math.exp(fast * h)
        cc = 0.5 * (e1 + e2)
        ss = (e1 - e2) / (2.0 * dl)
    return cc - ss * sig, ss, -ss * w2, cc + ss * sig


@njit(cache=True)
def drive_response(omega, c, omega_drive):
    """(Re, Im) of H = 1/(ω² − Ω² + i C ω² Ω): steady modal response per unit sinusoidal force."""
    w2 = omega * omega
    dr = w2 - omega_drive * omega_drive
    di = c * w2 * omega_drive
    den = dr * dr + di * di
    return dr / den, -di / den


@njit(cache=True)
def _poly_series(w2, cw2, h):
    """(a_q, a_v, b_q, b_v) of ``_poly_coefficients`` by Taylor series; w2 = ω², cw2 = Cω².

    Used when h·max(ω, Cω²) < _Z_SERIES: the terms then fall by that factor per order, so the
    sum is accurate to rounding with no cancellation. q = Σ b_k (τ/h)^k for the force 1 from
    rest, from the ODE: (k+2)(k+1) b_{k+2} = [k = 0] h² − Cω²h (k+1) b_{k+1} − ω²h² b_k. The
    ramp's response is the step's integrated over time (linear, time-invariant): b_q = ∫ a_q,
    and its rate b_v = a_q.
    """
    if h <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    ch = cw2 * h
    wh2 = w2 * h * h
    bm, b = 0.0, 0.0  # b_k, b_{k+1} (b_0 = b_1 = 0)
    aq = 0.0
    avh = 0.0  # Σ k b_k = h a_v
    bqh = 0.0  # Σ b_k/(k+1) = b_q/h
    for k in range(60):
        bn = ((h * h if k == 0 else 0.0) - ch * (k + 1) * b - wh2 * bm) / ((k + 2) * (k + 1))
        aq += bn
        avh += (k + 2) * bn
        bqh += bn / (k + 3)
        if k >= 1 and abs(bn) <= 1e-17 * abs(aq) and abs(b) <= 1e-17 * abs(aq):
            break
        bm, b = b, bn
    return aq, avh / h, bqh * h, aq


@njit(cache=True)
def _poly_coefficients(omega, c, h, p11, p12, p21, p22):
    """(a_q, a_v, b_q, b_v): q(h), q̇(h) from rest of one mode forced by 1 (a) and by τ (b).

    omega (rad/s), c (s), h (s), p: exp(A h). Series below _Z_SERIES, else closed form
    through the particular solution (q_p = 1/ω² for 1; q_p = (τ − C)/ω² for τ).
    """
    w2 = omega * omega
    cw2 = c * w2
    if h * max(omega, cw2) < _Z_SERIES:
        return _poly_series(w2, cw2, h)
    return ((1.0 - p11) / w2, -p21 / w2, (h - p12 - c * (1.0 - p11)) / w2,
            (1.0 - p22 + c * p21) / w2)


@njit(cache=True)
def transitions(omega, c, h, out):
    """Fill out[i] with exp(A_i h) of every mode (see mode_transition); return exp(−h/C).

    out: (N, N_PTAB) — columns 4..7 get the polynomial responses (``_poly_coefficients``) —
    or (N, 4). What ``advance_modes_p`` needs for a step of length h: computing it once per h
    and reusing it is what makes repeated steps of the same length cheap.
    """
    full = out.shape[1] >= N_PTAB
    for i in range(omega.shape[0]):
        p11, p12, p21, p22 = mode_transition(omega[i], c, h)
        out[i, 0] = p11
        out[i, 1] = p12
        out[i, 2] = p21
        out[i, 3] = p22
        if full:
            out[i, 4], out[i, 5], out[i, 6], out[i, 7] = _poly_coefficients(omega[i], c, h, p11,
                                                                            p12, p21, p22)
    return math.exp(-h / c) if c > 0.0 else 0.0


@njit(cache=True)
def advance_modes(q, qd, z, t0, h, omega, c, b, gam, phic, hr, hi, kv, om_d, ph, f0, f1, a_u):
    """Advance modal states in place from t0 to t0 + h (s), exactly.

    q, qd: (N,) modal coordinates (kg^½·m) and rates; z: (3,) residual lags (z_p N·m,
    z_F N, z_u m/s², in the order of beam.modal.RES_*). omega (rad/s), b (piezo coupling),
    gam (Γ_n), phic (φ_n(x_c)), hr/hi (drive_response at om_d): (N,). c: Kelvin–Voigt C (s).
    kv = k_mv·V_amp (N·m, 0 when the drive is off), om_d (rad/s), ph (rad): piezo moment
    M_p = kv sin(om_d t + ph). F_b(t0 + τ) = f0 + f1 τ (N, N/s). a_u: stage ü_y (m/s²).
    """
    ptab = np.empty((omega.shape[0], N_PTAB))
    e_res = transitions(omega, c, h, ptab)
    advance_modes_p(q, qd, z, t0, h, ptab, e_res, omega, c, b, gam, phic, hr, hi, kv, om_d, ph,
                    f0, f1, a_u)


@njit(cache=True)
def advance_modes_p(q, qd, z, t0, h, ptab, e_res, omega, c, b, gam, phic, hr, hi, kv, om_d,
                    ph, f0, f1, a_u):
    """``advance_modes`` with the step's transitions precomputed (``transitions``)."""
    th0 = om_d * t0 + ph
    th1 = th0 + om_d * h
    s0, co0 = math.sin(th0), math.cos(th0)
    s1, co1 = math.sin(th1), math.cos(th1)
    full = ptab.shape[1] >= N_PTAB
    for i in range(omega.shape[0]):
        bkv = b[i] * kv
        # Drive particular b kV Im[H e^{iθ}] and its rate b kV Ω Re[H e^{iθ}], at τ = 0 and h.
        qp0 = bkv * (hr[i] * s0 + hi[i] * co0)
        qdp0 = bkv * om_d * (hr[i] * co0 - hi[i] * s0)
        qp1 = bkv * (hr[i] * s1 + hi[i] * co1)
        qdp1 = bkv * om_d * (hr[i] * co1 - hi[i] * s1)
        # Polynomial force p0 + p1 τ (coupling force and stage): its response from rest.
        if full:
            aq, av, bq, bv = ptab[i, 4], ptab[i, 5], ptab[i, 6], ptab[i, 7]
        else:
            aq, av, bq, bv = _poly_coefficients(omega[i], c, h, ptab[i, 0], ptab[i, 1],
                                                ptab[i, 2], ptab[i, 3])
        p0 = phic[i] * f0 - gam[i] * a_u
        p1 = phic[i] * f1
        dq = q[i] - qp0
        dqd = qd[i] - qdp0
        q[i] = _flush(ptab[i, 0] * dq + ptab[i, 1] * dqd + qp1 + aq * p0 + bq * p1)
        qd[i] = _flush(ptab[i, 2] * dq + ptab[i, 3] * dqd + qdp1 + av * p0 + bv * p1)
    _advance_residual(z, t0, h, c, kv, om_d, ph, f0, f1, a_u, e_res)


@njit(cache=True)
def _advance_residual(z, t0, h, c, kv, om_d, ph, f0, f1, a_u, e):
    """Residual lags C ż_j + z_j = f_j: piezo kv sin θ, force f0 + f1 τ, base −a_u."""
    th1 = om_d * (t0 + h) + ph
    if c <= 0.0:
        z[0] = kv * math.sin(th1)
        z[1] = f0 + f1 * h
        z[2] = -a_u
        return
    # Steady sinusoid of the first-order lag: kv Im[e^{iθ}/(1 + iCΩ)].
    g = 1.0 / (1.0 + (c * om_d) ** 2)
    th0 = om_d * t0 + ph
    zp0 = kv * g * (math.sin(th0) - c * om_d * math.cos(th0))
    zp1 = kv * g * (math.sin(th1) - c * om_d * math.cos(th1))
    z[0] = _flush(e * (z[0] - zp0) + zp1)
    x = h / c
    if x < _Z_SERIES:
        # Short step: z = e z0 + (1 − e^{−x}) f0 + C f1 s, s = x − (1 − e^{−x}) = Σ_{k≥2}
        # (−x)^k/k! by Horner (through the particular f0 − C f1 it cancels from O(C f1));
        # 1 − e^{−x} = x − s without cancellation (s < x/20).
        sh = 1.0
        for k in range(13, 2, -1):
            sh = 1.0 - x / k * sh
        sx = 0.5 * x * x * sh
        z[1] = _flush(e * z[1] + (x - sx) * f0 + c * f1 * sx)
    else:
        # Polynomial forcing f0 + f1 τ: particular (f0 − C f1) + f1 τ.
        zf0 = f0 - c * f1
        z[1] = _flush(e * (z[1] - zf0) + zf0 + f1 * h)
    z[2] = _flush(e * (z[2] + a_u) - a_u)


@njit(cache=True)
def deflection(q, z, phi_x, res_x):
    """w(x) (m) from modal coordinates and residual lags; phi_x = φ_n(x), res_x = R_j(x)."""
    w = 0.0
    for i in range(q.shape[0]):
        w += phi_x[i] * q[i]
    return w + res_x[0] * z[0] + res_x[1] * z[1] + res_x[2] * z[2]


@njit(cache=True)
def deflection_rate(qd, zdot, phi_x, res_x):
    """∂w/∂t (m/s) at x from modal rates and residual-lag rates."""
    v = 0.0
    for i in range(qd.shape[0]):
        v += phi_x[i] * qd[i]
    return v + res_x[0] * zdot[0] + res_x[1] * zdot[1] + res_x[2] * zdot[2]


@njit(cache=True)
def sample_free(q, qd, z, t0, dt, n, omega, c, b, gam, kv, om_d, ph, hr, hi, a_u, phi_p, res_p, out):
    """Advance n uniform steps of dt (s) with F_b = 0; out[k, j] = w(x_j) after step k + 1.

    phi_p: (P, N) φ_n at P output points; res_p: (P, 3) residual coefficients there; out: (n, P).
    The free-flight fast path: the mode transitions are the same every step, so they are
    computed once, and the drive's steady part at each point is one complex amplitude; the
    per-sample cost is one 2×2 update per mode.
    """
    m = omega.shape[0]
    npt = phi_p.shape[0]
    p = np.empty((m, 4))
    for i in range(m):
        p11, p12, p21, p22 = mode_transition(omega[i], c, dt)
        p[i, 0] = p11
        p[i, 1] = p12
        p[i, 2] = p21
        p[i, 3] = p22
    # Work with the homogeneous parts x_h = x − x_p: they only need the transition.
    bf = np.empty(m)
    for i in range(m):
        bf[i] = -gam[i] * a_u / (omega[i] * omega[i])  # constant particular of the base forcing
    th = om_d * t0 + ph
    for i in range(m):
        bkv = b[i] * kv
        q[i] -= bkv * (hr[i] * math.sin(th) + hi[i] * math.cos(th)) + bf[i]
        qd[i] -= bkv * om_d * (hr[i] * math.cos(th) - hi[i] * math.sin(th))
    g = 1.0 / (1.0 + (c * om_d) ** 2) if c > 0.0 else 1.0
    # Steady deflection at each point: drive amplitude (ar, ai) and the static base part.
    ar = np.zeros(npt)
    ai = np.zeros(npt)
    stat = np.zeros(npt)
    for j in range(npt):
        for i in range(m):
            ar[j] += phi_p[j, i] * b[i] * kv * hr[i]
            ai[j] += phi_p[j, i] * b[i] * kv * hi[i]
            stat[j] += phi_p[j, i] * bf[i]
        ar[j] += res_p[j, 0] * kv * g
        ai[j] += -res_p[j, 0] * kv * g * c * om_d
        stat[j] += res_p[j, 2] * (-a_u)
    e = math.exp(-dt / c) if c > 0.0 else 0.0
    zh_p = z[0] - kv * g * (math.sin(th) - c * om_d * math.cos(th))
    zh_f = z[1]
    zh_u = z[2] + a_u
    wj = np.empty(npt)
    for k in range(n):
        for j in range(npt):
            wj[j] = 0.0
        for i in range(m):
            a = q[i]
            b_ = qd[i]
            if a == 0.0 and b_ == 0.0:
                continue  # a decayed transient costs nothing
            a1 = p[i, 0] * a + p[i, 1] * b_
            b1 = p[i, 2] * a + p[i, 3] * b_
            # Flush decayed transients to zero: otherwise they settle on a subnormal fixed
            # point (0.6 × the smallest subnormal rounds back to it) and every later
            # multiplication runs ~20× slower.
            if abs(a1) < _TINY and abs(b1) < _TINY:
                a1 = 0.0
                b1 = 0.0
            q[i] = a1
            qd[i] = b1
            for j in range(npt):
                wj[j] += phi_p[j, i] * a1
        zh_p = _flush(zh_p * e)
        zh_f = _flush(zh_f * e)
        zh_u = _flush(zh_u * e)
        th = om_d * (t0 + (k + 1) * dt) + ph
        sn, cs = math.sin(th), math.cos(th)
        for j in range(npt):
            out[k, j] = (wj[j] + ar[j] * sn + ai[j] * cs + stat[j]
                         + res_p[j, 0] * zh_p + res_p[j, 1] * zh_f + res_p[j, 2] * zh_u)
    # Restore the full states at the end time.
    for i in range(m):
        bkv = b[i] * kv
        q[i] += bkv * (hr[i] * math.sin(th) + hi[i] * math.cos(th)) + bf[i]
        qd[i] += bkv * om_d * (hr[i] * math.cos(th) - hi[i] * math.sin(th))
    z[0] = zh_p + kv * g * (math.sin(th) - c * om_d * math.cos(th))
    z[1] = zh_f
    z[2] = zh_u - a_u
