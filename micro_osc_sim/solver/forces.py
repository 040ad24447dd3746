"""Interface forces as the integrators see them: per-state force + air film, and partials.

Every dissipative force here is affine in ġ, so the power it dissipates is (∂F/∂ġ)·ġ²
(what the energy balance of ``solver.trbdf2`` uses).

Thin compiled wrappers over ``interfaces.states.interface_force`` that add the quasi-static
air squeeze film in FLYING (docs/coupled_model.md). Force on the upper body, +y, N.
"""

from __future__ import annotations

from numba import njit

from micro_osc_sim.interfaces.air_film_qs import air_qs_damping
from micro_osc_sim.interfaces.states import FLYING, interface_force, interface_potential


@njit(cache=True, inline="always")
def total_force(state, g, gdot, v_imp, p, films, air_on, ln_hc0, dln_hc, ln_g, slope):
    """(F, ∂F/∂g, ∂F/∂ġ) of one interface (N, N/m, N·s/m), air film included when FLYING.

    g solid gap (m), gdot its rate (m/s), v_imp closing speed at the last CONTACT entry (m/s),
    films the water-film sum on its faces (m); air_on selects the quasi-static air film.
    """
    f, dfg, dfgd = interface_force(state, g, gdot, v_imp, p)
    if state == FLYING and air_on:
        gg, dgg = air_qs_damping(g - films, ln_hc0, dln_hc, ln_g, slope)
        f += gg * gdot
        dfg += dgg * gdot
        dfgd += gg
    return f, dfg, dfgd


@njit(cache=True)
def potential(state, g, p):
    """Conservative interface energy V(g) (J), dV/dg = conservative force on the upper body."""
    return interface_potential(state, g, p)
