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
# 1/((k+2)(k+1)) and 1/(k+3) of the series' recursion (``_poly_series``): multiplications
# instead of two divisions per term (compile-time constants).
_INV_K21 = 1.0 / ((np.arange(60.0) + 2.0) * (np.arange(60.0) + 1.0))
_INV_K3 = 1.0 / (np.arange(60.0) + 3.0)


@njit(cache=True, inline="always")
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
        bn = ((h * h if k == 0 else 0.0) - ch * (k + 1) * b - wh2 * bm) * _INV_K21[k]
        aq += bn
        avh += (k + 2) * bn
        bqh += bn * _INV_K3[k]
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

    out: (N, N_PTAB) — columns 4..7 get the polynomial responses (``_poly_coefficients``).
    What ``advance_modes_p`` needs for a step of length h: computing it once per h
    and reusing it is what makes repeated steps of the same length cheap.
    """
    for i in range(omega.shape[0]):
        p11, p12, p21, p22 = mode_transition(omega[i], c, h)
        out[i, 0] = p11
        out[i, 1] = p12
        out[i, 2] = p21
        out[i, 3] = p22
        out[i, 4], out[i, 5], out[i, 6], out[i, 7] = _poly_coefficients(omega[i], c, h, p11, p12,
                                                                        p21, p22)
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
    advance_modes_sc(q, qd, z, h, ptab, e_res, omega, c, b, gam, phic, hr, hi, kv, om_d,
                     math.sin(th0), math.cos(th0), math.sin(th1), math.cos(th1), f0, f1, a_u)


@njit(cache=True, inline="always")
def advance_modes_sc(q, qd, z, h, ptab, e_res, omega, c, b, gam, phic, hr, hi, kv, om_d,
                     s0, co0, s1, co1, f0, f1, a_u):
    """``advance_modes_p`` with sin/cos of the drive phase at both ends given (s0, co0 at t0;
    s1, co1 at t0 + h): the integrator evaluates them once per node for every piece."""
    for i in range(omega.shape[0]):
        bkv = b[i] * kv
        # Drive particular b kV Im[H e^{iθ}] and its rate b kV Ω Re[H e^{iθ}], at τ = 0 and h.
        qp0 = bkv * (hr[i] * s0 + hi[i] * co0)
        qdp0 = bkv * om_d * (hr[i] * co0 - hi[i] * s0)
        qp1 = bkv * (hr[i] * s1 + hi[i] * co1)
        qdp1 = bkv * om_d * (hr[i] * co1 - hi[i] * s1)
        # Polynomial force p0 + p1 τ (coupling force and stage): its response from rest.
        aq, av, bq, bv = ptab[i, 4], ptab[i, 5], ptab[i, 6], ptab[i, 7]
        p0 = phic[i] * f0 - gam[i] * a_u
        p1 = phic[i] * f1
        dq = q[i] - qp0
        dqd = qd[i] - qdp0
        q[i] = _flush(ptab[i, 0] * dq + ptab[i, 1] * dqd + qp1 + aq * p0 + bq * p1)
        qd[i] = _flush(ptab[i, 2] * dq + ptab[i, 3] * dqd + qdp1 + av * p0 + bv * p1)
    # Residual lags C ż_j + z_j = f_j: piezo kv sin θ, force f0 + f1 τ, base −a_u.
    if c <= 0.0:
        z[0] = kv * s1
        z[1] = f0 + f1 * h
        z[2] = -a_u
        return
    # Steady sinusoid of the first-order lag: kv Im[e^{iθ}/(1 + iCΩ)].
    g = 1.0 / (1.0 + (c * om_d) ** 2)
    zp0 = kv * g * (s0 - c * om_d * co0)
    zp1 = kv * g * (s1 - c * om_d * co1)
    e = e_res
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


# How the free-flight sampler (sample_free) lays out its work.
LANES = 32  # consecutive samples advanced side by side: independent chains, SIMD-packed
BLOCK = 1024  # samples between exact re-anchorings (a multiple of LANES)
# A part of the deflection bounded, for all later times, below this fraction of the scale of
# the signal at a point is left out there: the 14 parts' omissions stay below 2e-17 of it,
# under the round-off of the sum.
DROP_REL = 1e-18
_KIDX = np.arange(BLOCK, dtype=np.float64)  # 0, 1, … as floats (a compile-time constant)


@njit(cache=True)
def _decay(omega, c):
    """(σ, ω_d, λ_fast) of a mode's free response: e^{στ}(cos, sin ω_d τ) if ω_d > 0, else
    e^{στ} and e^{λ_fast τ} (overdamped); σ = 0 (no decay bound) near critical damping."""
    w2 = omega * omega
    sig = -0.5 * c * w2
    d2 = sig * sig - w2
    if d2 < 0.0:
        return sig, math.sqrt(-d2), 0.0
    dl = math.sqrt(d2)
    if dl < 1e-3 * -sig:
        return 0.0, 0.0, 0.0  # near critical: the envelope is not a pure exponential
    return -w2 / (dl - sig), 0.0, sig - dl


@njit(cache=True)
def _envelope(u, v, sig, wd, lf):
    """R with |q_h(τ)| ≤ R e^{στ} for the free response from (q_h, q̇_h) = (u, v) (see _decay).

    Sums of magnitudes, not squares: a decayed state's squares would underflow (slowly)."""
    if wd > 0.0:
        return abs(u) + abs(v - sig * u) / wd  # ≥ √(u² + ((v − σu)/ω_d)²), without squares
    # q = A e^{σ τ} + B e^{λ_f τ}, λ_f < σ: |q| ≤ (|A| + |B|) e^{σ τ}.
    return (abs(v - lf * u) + abs(sig * u - v)) / (sig - lf)


@njit(cache=True)
def free_tables(omega, c, om_d, dt):
    """What ``sample_free`` needs for samples dt (s) apart, drive Ω = om_d (rad/s): (tab, env).

    Parts: the modes 0 … N−1, the drive's (sin θ, cos θ) (index N), the residual lags (N + 1).
    tab[r, l] (l < LANES): part r's propagator over l·dt, as (p11, p12, p21, p22) (l = 0: the
    identity); tab[r, LANES]: over LANES·dt. env[r]: its decay (σ 1/s, ω_d rad/s, λ_fast 1/s)
    (see _decay; σ = 0: no decay bound).
    """
    m = omega.shape[0]
    nr = m + 2
    tab = np.zeros((nr, LANES + 1, 4))
    env = np.zeros((nr, 3))
    for i in range(m):
        p11, p12, p21, p22 = mode_transition(omega[i], c, dt)
        r11, r12, r21, r22 = 1.0, 0.0, 0.0, 1.0
        for l in range(LANES):
            # P(l dt) = P(dt)^l: at most LANES − 1 roundings; the step P(LANES dt) is exact.
            tab[i, l, 0], tab[i, l, 1], tab[i, l, 2], tab[i, l, 3] = r11, r12, r21, r22
            r11, r12, r21, r22 = (p11 * r11 + p12 * r21, p11 * r12 + p12 * r22,
                                  p21 * r11 + p22 * r21, p21 * r12 + p22 * r22)
        p11, p12, p21, p22 = mode_transition(omega[i], c, LANES * dt)
        tab[i, LANES, 0], tab[i, LANES, 1], tab[i, LANES, 2], tab[i, LANES, 3] = p11, p12, p21, p22
        env[i, 0], env[i, 1], env[i, 2] = _decay(omega[i], c)
    for l in range(LANES + 1):
        ca, sa = math.cos(om_d * l * dt), math.sin(om_d * l * dt)
        tab[m, l, 0], tab[m, l, 1], tab[m, l, 2], tab[m, l, 3] = ca, sa, -sa, ca
        if c > 0.0:
            tab[m + 1, l, 0] = math.exp(-l * dt / c)
        else:
            tab[m + 1, l, 0] = 1.0 if l == 0 else 0.0  # C = 0: the lags follow their forcing
    env[m + 1, 0] = -1.0 / c if c > 0.0 else 0.0
    return tab, env


@njit(cache=True)
def sample_free(q, qd, z, t_s, k0, dt, omega, c, b, gam, kv, om_d, ph, hr, hi, a_u, phi_p, res_p,
                tab, env, track, ts, w_a, w_b):
    """Deflection at two points at the sample times t_k = (k0 + k)·dt (s), k < n, in free flight.

    q, qd, z: modal state at t_s ≤ t_0 (s), read only (units as in ``advance_modes``); F_b = 0
    and the stage acceleration a_u (m/s²) is constant from t_s on. phi_p: (2, N) φ_n at the
    points a, b; res_p: (2, 3) residual coefficients there. tab, env: ``free_tables(omega, c,
    om_d, dt)``. track = (u0 m, v m/s, a m/s², t_ref s): the stage's y, u0 + v τ + a τ²/2 with
    τ = t_k − t_ref, added at both points. Fills ts[k] = t_k and w_a[k], w_b[k] = track(t_k) +
    w(x, t_k) (m) at a and b, with n = len(ts).

    Every part of w is a two-component linear recurrence over the samples: a mode's
    homogeneous part x_h = x − x_p (x_p: steady drive response + static base load, closed
    form) with the propagator e^{A dt}; the drive's (sin θ, cos θ) with a rotation by Ω dt; the
    residual lags' homogeneous part with e^{−dt/C}. Every BLOCK samples each part is set
    exactly (its propagator from t_s, sin/cos of θ), then advanced LANES samples at a time with
    its propagator over LANES·dt: round-off grows over at most BLOCK/LANES steps whatever the
    run length, the lanes are independent (SIMD, no latency chain), and per sample there are
    only multiply-adds.

    A part whose contribution at a point is bounded below DROP_REL of the point's scale is
    left out there from then on (a part left out at both costs nothing): at each anchor, by a
    bound for all later times against the sum of the bounds (a mode's homogeneous energy
    ω² q_h² + q̇_h² never grows for C ≥ 0, so |φ q_h| ≤ |φ| (|q_h| + |q̇_h|/ω); the lags only
    decay; the drive is a fixed sinusoid), and within a block from the sample where its decay
    envelope falls below DROP_REL of the part that does not decay (drive + static load). Each
    point's output depends only on its own coefficients.
    """
    m = omega.shape[0]
    n = ts.shape[0]
    nr = m + 2  # parts: the modes 0 … m−1, the drive (index m), the residual lags (m + 1)
    ir = m + 1
    th_s = om_d * t_s + ph
    sn_s, cs_s = math.sin(th_s), math.cos(th_s)
    g = 1.0 / (1.0 + (c * om_d) ** 2) if c > 0.0 else 1.0
    x0 = np.zeros((nr, 2))  # state of each part at t_s
    wgt = np.zeros((nr, 2, 2))  # output weights of its two components at each point
    stat = np.zeros(2)  # static deflection under the base load
    for i in range(m):
        bkv = b[i] * kv
        bf = -gam[i] * a_u / (omega[i] * omega[i])
        x0[i, 0] = q[i] - (bkv * (hr[i] * sn_s + hi[i] * cs_s) + bf)
        x0[i, 1] = qd[i] - bkv * om_d * (hr[i] * cs_s - hi[i] * sn_s)
        for j in range(2):
            wgt[i, j, 0] = phi_p[j, i]
            wgt[m, j, 0] += phi_p[j, i] * bkv * hr[i]
            wgt[m, j, 1] += phi_p[j, i] * bkv * hi[i]
            stat[j] += phi_p[j, i] * bf
    # Drive: w_p = Σ φ b kV Im[H e^{iθ}] + R_p kv Im[e^{iθ}/(1 + iCΩ)], on (sin θ, cos θ).
    zh_p = z[0] - kv * g * (sn_s - c * om_d * cs_s)
    floor = np.empty(2)  # the scale that does not decay: static load + drive amplitude
    for j in range(2):
        wgt[m, j, 0] += res_p[j, 0] * kv * g
        wgt[m, j, 1] -= res_p[j, 0] * kv * g * c * om_d
        stat[j] -= res_p[j, 2] * a_u
        # The three lags decay alike: one part of state e^{−τ/C}, weight R·z_h(t_s).
        wgt[ir, j, 0] = res_p[j, 0] * zh_p + res_p[j, 1] * z[1] + res_p[j, 2] * (z[2] + a_u)
        floor[j] = abs(stat[j]) + math.sqrt(wgt[m, j, 0] ** 2 + wgt[m, j, 1] ** 2)
    u0, v_u, a_tr, t_ref = track[0], track[1], track[2], track[3]

    act = np.arange(nr)  # parts still computed, in a fixed order
    na = nr
    live = np.ones((nr, 2), dtype=np.bool_)  # part counted at the point
    bound = np.zeros((nr, 2))
    xa = np.zeros((nr, 2))
    cnt = np.zeros(2, dtype=np.int64)
    tot = np.empty(2)
    ub = np.empty(BLOCK + LANES)  # one part's two components over a block
    vb = np.empty(BLOCK + LANES)
    oa = np.empty(BLOCK)  # the points' sums over a block
    ob = np.empty(BLOCK)
    for kb in range(0, n, BLOCK):
        nb = min(BLOCK, n - kb)
        tk = (k0 + kb) * dt
        tau = tk - t_s
        # Exact anchors at t_kb, and the bounds of every part from there on.
        for a in range(na):
            r = act[a]
            if r < m:
                p11, p12, p21, p22 = mode_transition(omega[r], c, tau)
                u = _flush(p11 * x0[r, 0] + p12 * x0[r, 1])
                v = _flush(p21 * x0[r, 0] + p22 * x0[r, 1])
                # √(u² + (v/ω)²) ≤ |u| + |v|/ω: squares of decayed states would underflow,
                # and each underflow costs a slow microcode assist.
                amp = abs(u) + abs(v) / omega[r]
                for j in range(2):
                    bound[r, j] = abs(wgt[r, j, 0]) * amp
            elif r == m:
                th = om_d * tk + ph
                u, v = math.sin(th), math.cos(th)
                for j in range(2):
                    bound[r, j] = math.sqrt(wgt[r, j, 0] ** 2 + wgt[r, j, 1] ** 2)
            else:
                if c > 0.0:
                    u = math.exp(-tau / c)
                else:
                    u = 1.0 if tau == 0.0 else 0.0
                v = 0.0
                for j in range(2):
                    bound[r, j] = abs(wgt[r, j, 0]) * u
            xa[r, 0] = u
            xa[r, 1] = v
        for j in range(2):
            s = abs(stat[j])
            for a in range(na):
                if live[act[a], j]:
                    s += bound[act[a], j]
            tot[j] = s
        s_a, s_b = stat[0], stat[1]
        for k in range(nb):
            oa[k] = s_a
            ob[k] = s_b
        kept = 0
        for a in range(na):
            r = act[a]
            sig = env[r, 0]
            for j in range(2):
                cnt[j] = 0
                if live[r, j] and bound[r, j] > DROP_REL * tot[j]:
                    cnt[j] = nb
                    if sig < 0.0 and floor[j] > 0.0:
                        # Samples of this block before the decay envelope falls below
                        # DROP_REL of the part that does not decay.
                        if r < m:
                            big = abs(wgt[r, j, 0]) * _envelope(xa[r, 0], xa[r, 1], sig,
                                                                env[r, 1], env[r, 2])
                        else:
                            big = abs(wgt[r, j, 0]) * xa[r, 0]
                        tmax = math.log(big / (DROP_REL * floor[j])) / -sig if big > 0.0 else 0.0
                        if tmax < nb * dt:
                            cnt[j] = int(tmax / dt) + 1 if tmax > 0.0 else 0
                if cnt[j] < nb:
                    live[r, j] = False
            if live[r, 0] or live[r, 1]:
                act[kept] = r
                kept += 1
            nmax = max(cnt[0], cnt[1])
            if nmax == 0:
                continue
            # The part over this block: ub[k + LANES] = P(LANES dt) ub[k] from the anchor,
            # each value added to the points as it is made (one pass, all in registers or L1).
            u, v = xa[r, 0], xa[r, 1]
            for l in range(min(LANES, nmax)):
                ub[l] = tab[r, l, 0] * u + tab[r, l, 1] * v
                vb[l] = tab[r, l, 2] * u + tab[r, l, 3] * v
            m11, m12 = tab[r, LANES, 0], tab[r, LANES, 1]
            m21, m22 = tab[r, LANES, 2], tab[r, LANES, 3]
            w00, w01, w10, w11 = wgt[r, 0, 0], wgt[r, 0, 1], wgt[r, 1, 0], wgt[r, 1, 1]
            n2 = min(cnt[0], cnt[1])
            for k in range(n2):
                u = ub[k]
                v = vb[k]
                ub[k + LANES] = m11 * u + m12 * v
                vb[k + LANES] = m21 * u + m22 * v
                oa[k] += w00 * u + w01 * v
                ob[k] += w10 * u + w11 * v
            # Past the shorter count, only the other point.
            for k in range(n2, nmax):
                u = ub[k]
                v = vb[k]
                ub[k + LANES] = m11 * u + m12 * v
                vb[k + LANES] = m21 * u + m22 * v
            for k in range(n2, cnt[0]):
                oa[k] += w00 * ub[k] + w01 * vb[k]
            for k in range(n2, cnt[1]):
                ob[k] += w10 * ub[k] + w11 * vb[k]
        na = kept
        # Sample times (k0 + k)·dt, exactly as float(k0 + k)·dt: integers < 2^53 add exactly
        # in floating point, and a table of k keeps the loop free of int → float conversions.
        kf = float(k0 + kb)
        # Through block slices: indices that start at 0 are what lets LLVM vectorise here.
        t_blk, a_blk, b_blk = ts[kb:kb + nb], w_a[kb:kb + nb], w_b[kb:kb + nb]
        for k in range(nb):
            t_blk[k] = (kf + _KIDX[k]) * dt
        if v_u == 0.0 and a_tr == 0.0:
            for k in range(nb):
                a_blk[k] = u0 + oa[k]
                b_blk[k] = u0 + ob[k]
        else:
            for k in range(nb):
                tu = t_blk[k] - t_ref
                y = u0 + v_u * tu + 0.5 * a_tr * tu * tu
                a_blk[k] = y + oa[k]
                b_blk[k] = y + ob[k]
