"""Exact modal propagation against independent solutions."""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from micro_osc_sim.beam.propagate import (
    N_PTAB,
    advance_modes,
    drive_response,
    mode_transition,
    transitions,
)


@pytest.mark.parametrize("omega,c", [(1000.0, 1e-5), (2e5, 1e-5), (1.0 / 1e-5 * 2, 1e-5),
                                     (3e6, 1e-5), (5e4, 0.0)])
@pytest.mark.parametrize("h", [1e-9, 1e-6, 1e-4, 1e-2])
def test_mode_transition_is_expm(omega, c, h):
    a = np.array([[0.0, 1.0], [-omega**2, -c * omega**2]])
    ref = scipy.linalg.expm(a * h)
    got = np.array(mode_transition(omega, c, h)).reshape(2, 2)
    scale = np.abs(ref).max(axis=None) + 1e-300
    np.testing.assert_allclose(got, ref, atol=1e-10 * scale, rtol=1e-9)


def test_near_critical_damping_branch_is_continuous():
    c = 1e-5
    w_crit = 2.0 / c
    vals = [np.array(mode_transition(w_crit * (1 + e), c, 1e-5)) for e in (-1e-7, 0.0, 1e-7)]
    np.testing.assert_allclose(vals[0], vals[1], rtol=1e-5)
    np.testing.assert_allclose(vals[2], vals[1], rtol=1e-5)


@pytest.mark.parametrize("h", [4e-4, 1e-6])
def test_advance_matches_ode_solution_with_all_forcing_types(h):
    # Two modes, drive + linear force + base acceleration, against solve_ivp at tight tolerance.
    # h = 4e-4 s takes the closed form for both modes, 1e-6 s the short-step series (hω < 0.1).
    omega = np.array([686.43, 22607.4])
    c = 1.87e-5
    b = np.array([3.0, -7.0])
    gam = np.array([0.01, 0.003])
    phic = np.array([12.0, -9.0])
    om_d, kv, ph = 22607.0, 1.4e-4, 0.3
    f0, f1, a_u = 2e-5, 0.4, 0.7
    hr, hi = np.empty(2), np.empty(2)
    for i in range(2):
        hr[i], hi[i] = drive_response(omega[i], c, om_d)
    q0 = np.array([1e-9, -2e-9])
    qd0 = np.array([3e-6, 1e-6])
    t0 = 0.0013

    def rhs(t, y):
        tau = t - t0
        f = b * kv * math.sin(om_d * t + ph) + phic * (f0 + f1 * tau) - gam * a_u
        q, qd = y[:2], y[2:]
        return np.concatenate([qd, f - c * omega**2 * qd - omega**2 * q])

    sol = solve_ivp(rhs, (t0, t0 + h), np.concatenate([q0, qd0]), method="DOP853",
                    rtol=1e-12, atol=1e-20)
    q, qd, z = q0.copy(), qd0.copy(), np.zeros(3)
    advance_modes(q, qd, z, t0, h, omega, c, b, gam, phic, hr, hi, kv, om_d, ph, f0, f1, a_u)
    np.testing.assert_allclose(q, sol.y[:2, -1], rtol=1e-7)
    np.testing.assert_allclose(qd, sol.y[2:, -1], rtol=1e-7)


def test_residual_lag_matches_closed_form():
    c, om_d, kv, ph = 1.87e-5, 22607.0, 1e-4, 0.0
    z = np.zeros(3)
    q = np.zeros(0)
    e = np.zeros(0)
    h = 3e-5
    advance_modes(q, q.copy(), z, 0.0, h, e, c, e, e, e, e, e, kv, om_d, ph, 0.5, 0.0, 2.0)
    # C ż + z = 0.5 from z(0) = 0: z = 0.5 (1 − e^{−h/C}); base: −2 (1 − e^{−h/C}).
    assert z[1] == pytest.approx(0.5 * (1 - math.exp(-h / c)), rel=1e-12)
    assert z[2] == pytest.approx(-2.0 * (1 - math.exp(-h / c)), rel=1e-12)
    # Sinusoid: solve C ż + z = kv sin(Ω t) numerically.
    sol = solve_ivp(lambda t, y: (kv * math.sin(om_d * t) - y) / c, (0, h), [0.0],
                    rtol=1e-12, atol=1e-20, method="DOP853")
    assert z[0] == pytest.approx(sol.y[0, -1], rel=1e-7)


# Modes of the paper beam's range (rad/s, s): lightly damped, overdamped (Cω² = 1.1e6 /s > ω),
# undamped.
SHORT_MODES = [(686.43, 1.87e-5), (2.4e5, 1.87e-5), (5e4, 0.0)]


@pytest.mark.parametrize("omega,c", SHORT_MODES)
@pytest.mark.parametrize("h", [1e-19, 1e-16, 1e-13, 1e-10])
def test_unit_ramp_over_a_short_step_matches_its_taylor_limit(omega, c, h):
    # The integrator's unit response: F_b ramping 0 → 1 N over h from rest. Its rate is 1/h, so
    # the particular solution's terms are ∝ 1/(ω² h) and used to cancel to O(h²) — at h = 1e-19
    # s (a segment one ulp of t long) the rate response had no correct digit. Limit from the
    # ODE's Taylor series: q = φ(h²/6 − Cω²h³/24), q̇ = φ(h/2 − Cω²h²/6) (relative error
    # (h·max(ω, Cω²))² ≤ 1e-8 here); residual lag C ż + z = τ/h: z = x/2 − x²/6, x = h/C.
    phi = 110.0
    w = np.array([omega])
    q, qd, z = np.zeros(1), np.zeros(1), np.zeros(3)
    one = np.ones(1)
    advance_modes(q, qd, z, 0.0, h, w, c, one, one, np.array([phi]), np.zeros(1), np.zeros(1),
                  0.0, 1.0, 0.0, 0.0, 1.0 / h, 0.0)
    cw2 = c * omega**2
    assert q[0] == pytest.approx(phi * (h**2 / 6 - cw2 * h**3 / 24), rel=1e-7)
    assert qd[0] == pytest.approx(phi * (h / 2 - cw2 * h**2 / 6), rel=1e-7)
    if c > 0:
        x = h / c
        assert z[1] == pytest.approx(x / 2 - x * x / 6, rel=1e-9)
    else:
        assert z[1] == pytest.approx(1.0, rel=1e-15)  # C = 0: the lag is the forcing


@pytest.mark.parametrize("omega,c", SHORT_MODES)
def test_short_step_series_joins_the_closed_form(omega, c):
    # Either side of the switch (h·max(ω, Cω²) = 0.1) with every forcing type and a nonzero
    # start: the two evaluations of the same exact solution agree to rounding.
    h_sw = 0.1 / max(omega, c * omega**2)
    w = np.array([omega])
    hr, hi = np.empty(1), np.empty(1)
    hr[0], hi[0] = drive_response(omega, c, 22607.0)
    out = []
    for h in (h_sw * (1 - 1e-9), h_sw * (1 + 1e-9)):
        q, qd, z = np.array([2e-10]), np.array([-3e-6]), np.array([1e-5, 2e-3, -0.5])
        advance_modes(q, qd, z, 1e-3, h, w, c, np.array([3.0]), np.array([0.01]),
                      np.array([110.0]), hr, hi, 4e-4, 22607.0, 0.3, 2e-3, 40.0, 0.7)
        out.append((q[0], qd[0], *z))
    np.testing.assert_allclose(out[0], out[1], rtol=1e-7)


def test_residual_lag_over_a_short_step_matches_closed_form():
    # z(0) = 0.2, forcing 0.5 + 2/h τ over x = h/C = 1e-3: z = 0.2 e^{−x} + 0.5 (1 − e^{−x}) +
    # 2 C/h (x − 1 + e^{−x}), the last bracket from its series (it cancels in floating point).
    c = 1.87e-5
    h = 1e-3 * c
    z = np.array([0.0, 0.2, 0.0])
    e = np.zeros(0)
    advance_modes(e.copy(), e.copy(), z, 0.0, h, e, c, e, e, e, e, e, 0.0, 1.0, 0.0, 0.5,
                  2.0 / h, 0.0)
    x = 1e-3
    bracket = x**2 / 2 - x**3 / 6 + x**4 / 24 - x**5 / 120
    ref = 0.2 * math.exp(-x) - 0.5 * math.expm1(-x) + 2.0 * c / h * bracket
    assert z[1] == pytest.approx(ref, rel=1e-14)


def test_cached_polynomial_columns_are_the_exact_responses():
    # Columns 4..7 of a transition table are the polynomial-force responses of each mode:
    # the same numbers as _poly_coefficients on the table's own exp(A h).
    from micro_osc_sim.beam.propagate import _poly_coefficients

    omega = np.array([686.43, 2.4e5])
    c, h = 1.87e-5, 3e-8
    tab = np.empty((2, N_PTAB))
    transitions(omega, c, h, tab)
    for i in range(2):
        ref = _poly_coefficients(omega[i], c, h, tab[i, 0], tab[i, 1], tab[i, 2], tab[i, 3])
        np.testing.assert_array_equal(tab[i, 4:8], ref)
