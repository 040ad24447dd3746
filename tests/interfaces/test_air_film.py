"""Air squeeze film (PHYSICS.md §6.5): generalized Reynolds PDE and its quasi-static reduction.

Checked against closed forms (Reynolds' sphere-plane squeeze film, continuum and first-order slip),
limits (incompressible, small squeeze number), discrete conservation and observed orders.
"""

from __future__ import annotations

import numpy as np
import pytest

from micro_osc_sim.interfaces.air_film import (
    SCHEME_BE,
    SCHEME_TRBDF2,
    air_pde_mass,
    air_pde_repulsion,
    air_pde_run,
    air_pde_step,
    air_pde_step_flux,
    air_qs_damping,
    air_qs_force,
    air_qs_g_direct,
    build_air_qs_table,
    film_grid,
    paper_grid,
    sigma_local,
)
from micro_osc_sim.interfaces.air_film_pde import TRBDF2_GAMMA
from micro_osc_sim.interfaces.flow_factor import qp_table

R0 = 9.7e-5  # m
H_LO = 3.5e-9  # m
MU_AIR = 1.86e-5  # Pa s
P_A = 101325.0  # Pa
LAM = 6.4e-8  # m
OMEGA = 22607.0  # rad/s

CONT = qp_table("continuum")
SLIP = qp_table("slip")
BGK = qp_table("bgk")


def _sine_run(table, r, h0, amp, omega, steps_per_period, periods, scheme=SCHEME_TRBDF2):
    """PDE forces F_upper [N] for h_c = h0 + amp sin(omega t), with exact stage gaps."""
    dt = 2.0 * np.pi / omega / steps_per_period
    t = np.arange(periods * steps_per_period + 1) * dt
    h = h0 + amp * np.sin(omega * t)
    h_mid = h0 + amp * np.sin(omega * (t[:-1] + TRBDF2_GAMMA * dt))
    f, _, ok = air_pde_run(
        np.ones_like(r), r, h, h_mid, dt, R0, H_LO, MU_AIR, P_A, LAM, *table, scheme
    )
    assert ok
    return t, h, amp * omega * np.cos(omega * t), f


# --------------------------------------------------------------------------------------------
# PDE
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("h_over_r0", [1e-4, 1e-3, 1e-2])
def test_pde_incompressible_continuum_limit_is_reynolds(h_over_r0):
    """Slow closing, small pressure rise: F_upper -> Reynolds' squeeze film force (h_lo = 0).

    Exact incompressible result on the paper's domain r <= r0 (P(r0) = 1) for the parabolic gap:
    F_rep = -(6 pi mu r0^2 hdot / h_c) (1 - h_c/h_out)^2, h_out = h_c + r0/2; the leading
    6 pi mu r0^2 hdot / h_c differs from it by about 4 h_c/r0.
    """
    h = h_over_r0 * R0
    tau = 24.0 * MU_AIR * R0 / (P_A * h)  # relaxation time of the film [s]
    hdot = -1e-4 * P_A * h * h / (3.0 * MU_AIR * R0)  # peak P - 1 about 1e-4: incompressible
    dt = tau / 5.0
    ns = 101
    hs = h + hdot * dt * (np.arange(ns) - (ns - 1))  # ends at h
    r = film_grid(R0, 0.0, h, 161)
    f, _, ok = air_pde_run(
        np.ones_like(r), r, hs, -np.ones(ns - 1), dt, R0, 0.0, MU_AIR, P_A, LAM, *CONT,
        SCHEME_TRBDF2,
    )
    assert ok
    reynolds = 6.0 * np.pi * MU_AIR * R0**2 * hdot / h
    exact = reynolds * (1.0 - h / (h + 0.5 * R0)) ** 2
    assert f[-1] < 0.0  # closing: the film pushes the end-effector away (-y)
    assert abs(f[-1] / exact - 1.0) < 0.01
    assert abs(f[-1] / reynolds - 1.0) < 0.01 + 4.0 * h_over_r0


def test_pde_space_order_on_film_grid():
    """Refining the stretched grid by 2 divides the error by about 4 (second order)."""
    forces = []
    for n in (41, 81, 161):
        r = film_grid(R0, H_LO, 0.04e-6, n)
        forces.append(_sine_run(SLIP, r, 0.14e-6, 0.1e-6, OMEGA, 100, 1)[3])
    e1 = np.max(np.abs(forces[0] - forces[1]))
    e2 = np.max(np.abs(forces[1] - forces[2]))
    order = np.log2(e1 / e2)
    assert 1.8 < order < 2.3


def test_pde_time_order_trbdf2():
    """TR-BDF2 with exact stage gaps: halving dt divides the error by about 4."""
    r = film_grid(R0, H_LO, 0.04e-6, 61)
    omega = 10.0 * OMEGA  # sigma_loc ~ 0.7: the time derivative matters
    ends = [_sine_run(SLIP, r, 0.14e-6, 0.1e-6, omega, n, 1)[3][-1] for n in (40, 80, 160)]
    order = np.log2(abs(ends[0] - ends[1]) / abs(ends[1] - ends[2]))
    assert 1.7 < order < 2.4


@pytest.mark.parametrize("scheme", [SCHEME_BE, SCHEME_TRBDF2])
@pytest.mark.parametrize("grid", ["film", "paper"])
@pytest.mark.parametrize(
    ("h_old", "h_new", "dt"),
    [
        (1.4e-7, 3e-9, 5e-7),  # closes to 3 nm in one paper time step
        (1e-7, 2e-9, 1e-8),
        (1e-6, 1e-9, 1e-12),  # violent closing: P ~ 1000
        (3e-9, 1e-6, 5e-7),  # opening
        (2e-9, 1e-4, 1e-9),  # violent opening
    ],
)
def test_pde_step_conserves_mass_and_stays_positive(scheme, grid, h_old, h_new, dt):
    r = film_grid(R0, H_LO, 2e-9, 121) if grid == "film" else paper_grid(R0)
    rng = np.random.default_rng(1)
    p = 1.0 + 0.5 * rng.random(r.size) * np.exp(-r / 5e-6)  # a non-trivial old state
    p[-1] = 1.0
    p1, ok, inflow = air_pde_step_flux(
        p, r, h_old, -1.0, h_new, dt, R0, H_LO, MU_AIR, P_A, LAM, *SLIP, scheme
    )
    assert ok
    assert np.all(np.isfinite(p1)) and np.all(p1 > 0.0)
    assert p1[-1] == 1.0
    m0 = air_pde_mass(p, r, h_old, R0, H_LO)
    m1 = air_pde_mass(p1, r, h_new, R0, H_LO)
    assert abs(m1 - m0 - inflow) < 1e-10 * m0  # discrete flux balance
    if h_new < h_old:
        assert inflow < 0.0 and p1.max() > p.max()  # squeezed air leaves, pressure rises
    else:
        assert p1.min() < 1.0  # expanding film sucks


def test_pde_sine_down_to_3nm_is_finite():
    r = film_grid(R0, H_LO, 3e-9, 121)
    _, h, hdot, f = _sine_run(SLIP, r, 0.14e-6, 0.137e-6, OMEGA, 100, 2)
    assert np.all(np.isfinite(f))
    closing = (hdot < 0) & (h < 0.1e-6)
    assert np.all(f[closing][5:] < 0.0)  # repulsive on the end-effector while closing


def test_pde_step_flags_instead_of_raising():
    r = paper_grid(R0)
    p = np.ones_like(r)
    args = (R0, H_LO, MU_AIR, P_A, LAM, *SLIP, SCHEME_TRBDF2)
    for h_old, h_new, dt in [(1e-7, -1e-9, 1e-6), (0.0, 1e-7, 1e-6), (1e-7, 1e-7, 0.0)]:
        p1, ok = air_pde_step(p, r, h_old, -1.0, h_new, dt, *args)
        assert not ok and np.array_equal(p1, p)
    bad = p.copy()
    bad[3] = np.nan
    _, ok = air_pde_step(bad, r, 1e-7, -1.0, 1e-7, 1e-6, *args)
    assert not ok


def test_force_sign_convention():
    r = paper_grid(R0)
    p = np.ones_like(r)
    p[:5] = 2.0
    from micro_osc_sim.interfaces.air_film import air_pde_force

    assert air_pde_repulsion(p, r, P_A) > 0.0
    assert air_pde_force(p, r, P_A) == -air_pde_repulsion(p, r, P_A)


# --------------------------------------------------------------------------------------------
# quasi-static reduction
# --------------------------------------------------------------------------------------------


def test_qs_continuum_equals_closed_form():
    tab = build_air_qs_table(R0, H_LO, MU_AIR, LAM, *CONT, n=121)
    r_eff = R0 + H_LO
    # the flow-factor table interpolates D/6 linearly in ln D: a 3e-4 bias at most here
    for h in np.geomspace(1.3e-10, 0.9e-4, 17):
        h_out = h + R0 * R0 / (2.0 * r_eff)
        g_exact = 6.0 * np.pi * MU_AIR * r_eff**2 / h * (1.0 - h / h_out) ** 2
        dg_exact = (
            -6.0 * np.pi * MU_AIR * r_eff**2 / h**2 * (1.0 - h / h_out) ** 2
            + 6.0 * np.pi * MU_AIR * r_eff**2 / h * 2.0 * (1.0 - h / h_out)
            * (-1.0 / h_out + h / h_out**2)
        )
        g, dg = air_qs_damping(h, *tab)
        assert abs(g / g_exact - 1.0) < 5e-4
        assert abs(dg / dg_exact - 1.0) < 2e-3
    # unbounded film: Reynolds' 6 pi mu r_eff^2 / h_c
    g_inf, _ = air_qs_g_direct(1e-7, R0, H_LO, MU_AIR, LAM, *CONT, r_out=np.inf)
    assert abs(g_inf / (6.0 * np.pi * MU_AIR * r_eff**2 / 1e-7) - 1.0) < 5e-4


def test_qs_slip_equals_closed_form():
    """First-order slip, Qbar = 1 + c/h with c = 12 lam / sqrt(pi), unbounded film:
    G = 12 pi mu r_eff^2 [ (c + h_c)/c^2 ln(1 + c/h_c) - 1/c ]."""
    r_eff = R0 + H_LO
    c = 12.0 * LAM / np.sqrt(np.pi)
    for h in (1e-9, 1.4e-7, 3e-6):
        g, _ = air_qs_g_direct(h, R0, H_LO, MU_AIR, LAM, *SLIP, r_out=np.inf)
        g_exact = 12.0 * np.pi * MU_AIR * r_eff**2 * (
            (c + h) / c**2 * np.log1p(c / h) - 1.0 / c
        )
        assert abs(g / g_exact - 1.0) < 1e-3


def test_qs_table_interpolates_direct_quadrature():
    tab = build_air_qs_table(R0, H_LO, MU_AIR, LAM, *SLIP, n=241)
    for h in (2.7e-10, 3.3e-9, 1.23e-7, 4.4e-6):
        g, dg = air_qs_damping(h, *tab)
        g_d, dg_d = air_qs_g_direct(h, R0, H_LO, MU_AIR, LAM, *SLIP)
        assert abs(g / g_d - 1.0) < 1e-5
        assert abs(dg / dg_d - 1.0) < 1e-3


@pytest.mark.parametrize("model", ["slip", "bgk"])
def test_qs_rarefaction_lowers_squeeze_force(model):
    table = {"slip": SLIP, "bgk": BGK}[model]
    for h in (1e-9, 1e-8, 1.4e-7, 1e-6):
        g_c, _ = air_qs_g_direct(h, R0, H_LO, MU_AIR, LAM, *CONT)
        g_r, _ = air_qs_g_direct(h, R0, H_LO, MU_AIR, LAM, *table)
        assert g_r < g_c
    # far in the continuum the correction vanishes like lam/h
    g_c, _ = air_qs_g_direct(3e-5, R0, H_LO, MU_AIR, LAM, *CONT)
    g_r, _ = air_qs_g_direct(3e-5, R0, H_LO, MU_AIR, LAM, *table)
    assert 0.97 < g_r / g_c < 1.0
    if model == "bgk":
        # Slip limit: Q_p -> D/6 + sigma_p, so to first order in lam/h the BGK correction
        # 1 - G/G_c is sigma_p = 1.0162 (BGK, diffuse walls) times the Maxwell one (1).
        g_s, _ = air_qs_g_direct(3e-5, R0, H_LO, MU_AIR, LAM, *SLIP)
        ratio = (1.0 - g_r / g_c) / (1.0 - g_s / g_c)
        assert ratio == pytest.approx(1.0162, rel=5e-3)


def test_qs_force_is_dissipative():
    tab = build_air_qs_table(R0, H_LO, MU_AIR, LAM, *SLIP, n=61)
    for h, v in [(1e-7, -1e-3), (1e-7, 1e-3), (5e-9, -0.1), (1e-5, 2.0)]:
        f = air_qs_force(h, v, *tab)
        assert f * v > 0.0  # F_upper = +G hdot: power on the pair -G hdot^2 < 0


def test_qs_against_pde_versus_squeeze_number():
    """Small-amplitude oscillation: QS error ~ sigma_loc (the missing air spring)."""
    tab = build_air_qs_table(R0, H_LO, MU_AIR, LAM, *SLIP, n=121)
    h0 = 0.14e-6
    r = film_grid(R0, H_LO, 0.99 * h0, 121)
    errs = {}
    for sig in (0.01, 1.0):
        omega = sig * P_A * h0 / (24.0 * MU_AIR * (R0 + H_LO))
        assert abs(sigma_local(MU_AIR, omega, P_A, R0, H_LO, h0) - sig) < 1e-12
        _, h, hdot, f = _sine_run(SLIP, r, h0, 0.01 * h0, omega, 200, 3)
        fq = np.array([air_qs_force(a, b, *tab) for a, b in zip(h, hdot, strict=True)])
        last = slice(-201, None)
        errs[sig] = np.max(np.abs(f[last] - fq[last])) / np.max(np.abs(f[last]))
    assert errs[0.01] < 1e-3
    assert 0.01 < errs[1.0] < 0.1
    assert errs[1.0] > 20.0 * errs[0.01]
