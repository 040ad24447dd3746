"""Quasi-static, linearised air squeeze film: F_upper = +G(h_c) hdot_c (PHYSICS.md §6.5).

For a small squeeze number the Reynolds equation loses its time derivative of P and, with
P ~ 1 in P h^3 and in D, becomes linear in the pressure rise. Integrating twice,

    F_rep = -hdot_c G(h_c),  G(h_c) = int_0^r_out 2 pi r dr int_r^r_out 6 mu_air s ds / (Qbar h^3),

with h(s) = h_c + s^2/(2 r_eff), r_eff = r0 + h_lo, Qbar = Qbar(D) at ambient pressure
(D = (sqrt(pi)/2) h / lam). Swapping the order (s ds = r_eff dh) gives one integral,

    G(h_c) = 12 pi mu_air r_eff^2 int_{h_c}^{h_out} (h - h_c) / (Qbar(h) h^3) dh,

h_out = h(r_out). Continuum (Qbar = 1): G = (6 pi mu_air r_eff^2 / h_c) (1 - h_c/h_out)^2, which is
Reynolds' 6 pi mu r_eff^2 / h_c for r_out -> infinity. The default r_out = r0 is the PDE's outer
boundary (P(R = 1) = 1), so the QS and PDE forces describe the same domain.

In the project convention the force on the upper body (end-effector) is F_upper = +G hdot_c:
closing (hdot_c < 0) pushes the end-effector to -y; the power -G hdot_c^2 is never positive.

``build_air_qs_table`` tabulates ln G and its slope d ln G / d ln h_c on a uniform ln h_c grid
once per scene; ``air_qs_damping`` interpolates it (cubic Hermite, C1) in O(1).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from micro_osc_sim.interfaces.flow_factor import qbar_from_table

_SQRT_PI_HALF = 0.5 * np.sqrt(np.pi)


class AirQSTable(NamedTuple):
    """ln G(h_c) on a uniform ln h_c grid: ln_hc0 [ln m], dln_hc, ln_g [ln (N s/m)], slope [-]."""

    ln_hc0: float
    dln_hc: float
    ln_g: np.ndarray
    slope: np.ndarray


@njit(cache=True)
def _qbar_array(d, log_d, qp):
    out = np.empty(d.shape[0])
    for i in range(d.shape[0]):
        out[i] = qbar_from_table(d[i], log_d, qp)
    return out


def _gauss_nodes(u_max: float, panel: float = 0.025, order: int = 6):
    """Composite Gauss-Legendre nodes/weights on [0, u_max]; panels narrower than the flow table's
    ln D spacing (0.058) so its piecewise-linear kinks cost little accuracy."""
    npan = max(1, int(np.ceil(u_max / panel)))
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, u_max, npan + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    u = (mid[:, None] + half[:, None] * x[None, :]).ravel()
    wu = (half[:, None] * w[None, :]).ravel()
    return u, wu


def air_qs_g_direct(
    h_c: float,
    r0: float,
    h_lo: float,
    mu_air: float,
    lam: float,
    log_d: np.ndarray,
    qp: np.ndarray,
    r_out: float | None = None,
) -> tuple[float, float]:
    """G(h_c) [N s/m] and dG/dh_c [N s/m^2] by quadrature (no table).

    h_c air gap [m], r0 sphere radius [m], h_lo film on the sphere [m], mu_air [Pa s], lam mean
    free path at p_a [m], (log_d, qp) a flow-factor table, r_out outer radius [m] (default r0;
    np.inf for the unbounded film). In u = ln(h/h_c):
        G = (12 pi mu r_eff^2 / h_c) int_0^u_out (e^-u - e^-2u) / Qbar du,
        dG/dh_c = 12 pi mu r_eff^2 [ (h_out - h_c)/(Qbar(h_out) h_out^3) - int dh/(Qbar h^3) ].
    """
    r_eff = r0 + h_lo
    r_out = r0 if r_out is None else r_out
    if np.isfinite(r_out):
        h_out = h_c + r_out * r_out / (2.0 * r_eff)
        u_max = np.log(h_out / h_c)
    else:
        h_out = np.inf
        u_max = 40.0  # e^-40: the tail is below round-off
    u, wu = _gauss_nodes(u_max)
    h = h_c * np.exp(u)
    qb = _qbar_array(_SQRT_PI_HALF * h / lam, log_d, qp)
    pre = 12.0 * np.pi * mu_air * r_eff * r_eff
    g = pre / h_c * np.sum(wu * (np.exp(-u) - np.exp(-2.0 * u)) / qb)
    j = np.sum(wu * np.exp(-2.0 * u) / qb) / (h_c * h_c)
    if np.isfinite(h_out):
        qb_out = _qbar_array(np.array([_SQRT_PI_HALF * h_out / lam]), log_d, qp)[0]
        edge = (h_out - h_c) / (qb_out * h_out**3)
    else:
        edge = 0.0
    return float(g), float(pre * (edge - j))


def build_air_qs_table(
    r0: float,
    h_lo: float,
    mu_air: float,
    lam: float,
    log_d: np.ndarray,
    qp: np.ndarray,
    h_c_min: float = 1e-10,
    h_c_max: float = 1e-4,
    n: int = 241,
    r_out: float | None = None,
) -> AirQSTable:
    """Tabulate ln G and d ln G / d ln h_c on n points uniform in ln h_c in [h_c_min, h_c_max] [m].

    Parameters and units as ``air_qs_g_direct``. Build once per scene (about 0.1 s).
    """
    if not (0.0 < h_c_min < h_c_max) or n < 2:
        raise ValueError("build_air_qs_table needs 0 < h_c_min < h_c_max and n >= 2")
    ln_h = np.linspace(np.log(h_c_min), np.log(h_c_max), int(n))
    ln_g = np.empty(n)
    slope = np.empty(n)
    for i, x in enumerate(ln_h):
        hc = float(np.exp(x))
        g, dg = air_qs_g_direct(hc, r0, h_lo, mu_air, lam, log_d, qp, r_out)
        ln_g[i] = np.log(g)
        slope[i] = hc * dg / g
    return AirQSTable(float(ln_h[0]), float(ln_h[1] - ln_h[0]), ln_g, slope)


@njit(cache=True, inline="always")
def air_qs_damping(h_c, ln_hc0, dln_hc, ln_g, slope):
    """(G [N s/m], dG/dh_c [N s/m^2]) at air gap h_c > 0 [m] from an ``AirQSTable``.

    Cubic Hermite in ln h_c on (ln G, d ln G / d ln h_c), so G and its derivative are continuous.
    Outside the table: power-law extrapolation with the end slope (G ~ 1/h_c at large gaps in the
    continuum; at tiny gaps the free-molecular end). h_c <= 0 is clamped to the table start.
    """
    n = ln_g.shape[0]
    x = np.log(h_c) if h_c > 0.0 else ln_hc0
    s = (x - ln_hc0) / dln_hc
    if s <= 0.0:
        y = ln_g[0] + slope[0] * (x - ln_hc0)
        dy = slope[0]
    elif s >= n - 1:
        y = ln_g[n - 1] + slope[n - 1] * (x - (ln_hc0 + (n - 1) * dln_hc))
        dy = slope[n - 1]
    else:
        i = int(s)
        if i > n - 2:
            i = n - 2
        t = s - i
        t2 = t * t
        t3 = t2 * t
        h00 = 2.0 * t3 - 3.0 * t2 + 1.0
        h10 = t3 - 2.0 * t2 + t
        h01 = -2.0 * t3 + 3.0 * t2
        h11 = t3 - t2
        m0 = slope[i] * dln_hc
        m1 = slope[i + 1] * dln_hc
        y = h00 * ln_g[i] + h10 * m0 + h01 * ln_g[i + 1] + h11 * m1
        dh00 = 6.0 * t2 - 6.0 * t
        dh10 = 3.0 * t2 - 4.0 * t + 1.0
        dh01 = -6.0 * t2 + 6.0 * t
        dh11 = 3.0 * t2 - 2.0 * t
        dy = (dh00 * ln_g[i] + dh10 * m0 + dh01 * ln_g[i + 1] + dh11 * m1) / dln_hc
    g = np.exp(y)
    hc = np.exp(x)
    return g, g * dy / hc


@njit(cache=True)
def air_qs_force(h_c, hdot_c, ln_hc0, dln_hc, ln_g, slope):
    """Quasi-static air-film force on the END-EFFECTOR (upper body), +y positive [N].

    F_upper = +G(h_c) hdot_c; h_c [m], hdot_c [m/s]. Closing (hdot_c < 0) gives a negative
    (repulsive) force on the end-effector; the sphere gets the reaction.
    """
    g, _ = air_qs_damping(h_c, ln_hc0, dln_hc, ln_g, slope)
    return g * hdot_c


def continuum_g(h_c, r0: float, h_lo: float, mu_air: float, r_out: float | None = None):
    """Closed-form continuum G = (6 pi mu r_eff^2 / h_c)(1 - h_c/h_out)^2 [N s/m] (h_c in m).

    r_out = np.inf gives Reynolds' 6 pi mu r_eff^2 / h_c.
    """
    r_eff = r0 + h_lo
    r_out = r0 if r_out is None else r_out
    h_c = np.asarray(h_c, dtype=float)
    if np.isfinite(r_out):
        h_out = h_c + r_out * r_out / (2.0 * r_eff)
        corr = (1.0 - h_c / h_out) ** 2
    else:
        corr = 1.0
    return 6.0 * np.pi * mu_air * r_eff**2 / h_c * corr
