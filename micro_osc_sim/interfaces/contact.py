"""Hertz contact and impact damping between a sphere and a plane (PHYSICS.md §6.6; paper
eqs. 16-18, 37-39).

Sign convention: g is the solid gap (m), delta = max(-g, 0) the indentation; forces are on the
upper body, positive in +y (towards the lower body). Hertz repels, so F_H <= 0; impact damping
is +C_m gdot with C_m >= 0 (power -C_m gdot^2 <= 0).

Impact damping C_m = C_coef |v_imp| (eqs. 18, 39), v_imp = closing speed -gdot recorded at the
CONTACT entry (m/s). Two readings of the paper's rule "C = 1 for v_imp > 0, 10 for v_imp < 0"
are selectable (DAMPING_READINGS):
  0 "loading_unloading" (default): C_coef = C_close while closing (gdot < 0), C_open while
    opening (gdot > 0); at gdot = 0 the force is 0 whichever is used (C_close is returned).
  1 "paper_sign": C_coef fixed at the entry from the sign of the recorded closing speed v_imp
    (paper convention: > 0 -> C_close, < 0 -> C_open). A located entry always has v_imp >= 0, so
    this is C_close; v_imp == 0 gives C_close too, but then C_m = C_coef * 0 = 0 anyway.
v_imp_min (m/s, default 0 = paper) is an optional floor of |v_imp| so that a contact that
starts at rest (the paper's initial state) is not left undamped.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Names of the impact-damping readings, index = code stored in the parameter array.
DAMPING_READINGS = ("loading_unloading", "paper_sign")


@njit(cache=True)
def effective_modulus(E1, nu1, E2, nu2):
    """Contact modulus E* (Pa): 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 (eqs. 16, 37)."""
    return 1.0 / ((1.0 - nu1 * nu1) / E1 + (1.0 - nu2 * nu2) / E2)


@njit(cache=True, inline="always")
def hertz_force(g, E_star, r0):
    """Hertz force on the upper body (N, <= 0): -(4/3) E* sqrt(r0) delta^1.5, delta = max(-g, 0).

    g solid gap (m), E_star contact modulus (Pa), r0 sphere radius (m).
    """
    if g >= 0.0:
        return 0.0
    d = -g
    return -(4.0 / 3.0) * E_star * np.sqrt(r0) * d * np.sqrt(d)


@njit(cache=True, inline="always")
def hertz_stiffness(g, E_star, r0):
    """Hertz contact stiffness k = dF_H/d delta = 2 E* sqrt(r0 delta) (N/m, >= 0).

    On the upper body dF_upper/dg = +k.
    """
    if g >= 0.0:
        return 0.0
    return 2.0 * E_star * np.sqrt(r0 * (-g))


@njit(cache=True)
def hertz_energy(g, E_star, r0):
    """Hertz elastic energy (8/15) E* sqrt(r0) delta^2.5 (J, >= 0); dE/dg = F_H(g)."""
    if g >= 0.0:
        return 0.0
    d = -g
    return (8.0 / 15.0) * E_star * np.sqrt(r0) * d * d * np.sqrt(d)


@njit(cache=True, inline="always")
def damping_coefficient(gdot, v_imp, C_close, C_open, reading, v_imp_min):
    """Impact damping coefficient C_m = C_coef * max(|v_imp|, v_imp_min) (N s/m).

    gdot gap rate (m/s), v_imp closing speed recorded at CONTACT entry (m/s), C_close/C_open
    (N s^2/m^2), reading 0 = loading/unloading, 1 = paper sign (see module docstring).
    """
    if reading == 1:
        coef = C_close if v_imp >= 0.0 else C_open
    else:
        coef = C_open if gdot > 0.0 else C_close
    v = abs(v_imp)
    if v < v_imp_min:
        v = v_imp_min
    return coef * v


@njit(cache=True, inline="always")
def impact_damping_force(gdot, v_imp, C_close, C_open, reading, v_imp_min):
    """(F_d [N], dF_d/dgdot [N s/m]) on the upper body: F_d = +C_m gdot (eqs. 17, 38)."""
    cm = damping_coefficient(gdot, v_imp, C_close, C_open, reading, v_imp_min)
    return cm * gdot, cm


def static_indentation(E_star: float, r0: float, r_K: float, gamma: float, theta_c: float,
                       m_o: float, g_grav: float = 9.80665) -> float:
    """Indentation delta (m) of a sphere resting on a plane under capillary pull + weight.

    Solves F_H(delta) = F_cap(-delta) + m_o g_grav with brentq (plain Python, called once).
    E_star (Pa), r0, r_K (m), gamma (N/m), theta_c (rad), m_o (kg), g_grav (m/s^2).
    """
    from scipy.optimize import brentq

    from micro_osc_sim.interfaces.meniscus import capillary_force

    def residual(d: float) -> float:
        return -hertz_force(-d, E_star, r0) - capillary_force(-d, r0, r_K, gamma, theta_c) \
            - m_o * g_grav

    hi = 1e-12
    while residual(hi) < 0.0:
        hi *= 2.0
        if hi > r0:
            raise ValueError("no static indentation below r0: capillary pull exceeds Hertz")
    return brentq(residual, 0.0, hi, xtol=1e-18, rtol=1e-14)
