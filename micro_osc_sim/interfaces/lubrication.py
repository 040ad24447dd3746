"""Viscous squeeze of the liquid bridge between a sphere and a plane (PHYSICS.md §6.4; paper
eqs. 21-27, 30).

The squeeze term of eq. (27), written with s = r2^2 / (2 r0) (m):

    c(h) = (6 pi mu r0^2 / h) [1 - (h / (h + s))^2]      (N s / m)
         = 6 pi mu r0^2 s (s + 2 h) / (h (h + s)^2)        (same, without cancellation)

The force on the upper body is +c * gdot (gdot = dh/dt, m/s): it opposes any change of the gap
and its power -c gdot^2 is never positive. For a flooded gap (s -> inf) c -> 6 pi mu r0^2 / h
(Reynolds). c diverges as 1/h (the lubrication paradox: solids could never touch), so h is
replaced by max(h, h_min) in c, h_min a named parameter (default 0.5 nm). The bridge radius r2
is always taken at the actual gap, so c -> 0 continuously as the bridge ruptures (r2 -> 0).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from micro_osc_sim.interfaces.meniscus import meniscus_geometry_dh

#: Default regularising minimum gap of the squeeze coefficient, m (chosen, PHYSICS §6.4).
H_MIN_DEFAULT = 0.5e-9


@njit(cache=True)
def squeeze_coefficient(h, r2, mu, r0, h_min):
    """Eq. (27) squeeze coefficient c (N s/m) at solid gap h (m), bridge neck radius r2 (m).

    mu liquid viscosity (Pa s), r0 sphere radius (m), h_min regularising gap (m, > 0).
    """
    return squeeze_coefficient_partials(h, r2, mu, r0, h_min)[0]


@njit(cache=True, inline="always")
def squeeze_coefficient_partials(h, r2, mu, r0, h_min):
    """(c [N s/m], dc/dh [N s/m^2], dc/dr2 [N s/m^2]) of eq. (27) with h -> max(h, h_min).

    dc/dh is the partial at fixed r2; it is 0 below h_min (the regularised branch).
    """
    he = h if h > h_min else h_min
    if r2 <= 0.0:
        return 0.0, 0.0, 0.0
    k = 6.0 * np.pi * mu * r0 * r0
    s = r2 * r2 / (2.0 * r0)
    hs = he + s
    c = k * s * (s + 2.0 * he) / (he * hs * hs)
    # c = k (1/he - he/(he+s)^2)
    dc_dh = 0.0
    if h > h_min:
        dc_dh = k * (-1.0 / (he * he) - (s - he) / (hs * hs * hs))
    dc_ds = k * 2.0 * he / (hs * hs * hs)
    dc_dr2 = dc_ds * r2 / r0
    return c, dc_dh, dc_dr2


@njit(cache=True)
def bridge_squeeze(h, r0, r1, theta_c, mu, h_min):
    """(c [N s/m], dc/dh [N s/m^2]) of the bridge at solid gap h (m), r2 from eqs. (10-11).

    r1 = Kelvin radius (m), theta_c (rad). Total derivative: dc/dh + dc/dr2 * dr2/dh.
    Zero when no bridge exists.
    """
    alpha, r2, dr2_dh, ok = meniscus_geometry_dh(h, r0, r1, theta_c)
    if not ok:
        return 0.0, 0.0
    c, dc_dh, dc_dr2 = squeeze_coefficient_partials(h, r2, mu, r0, h_min)
    return c, dc_dh + dc_dr2 * dr2_dh
