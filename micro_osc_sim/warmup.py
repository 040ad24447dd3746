"""Compile (or load from the on-disk cache) every numba kernel once: the load phase.

Run by the set-up so that the first simulation's wall time is not compile time; ``run``, the
sweep workers and the benchmarks call it before anything is timed and report it apart
(cold compile vs warm start). numba compiles (or loads) one machine-code version per argument
*type* signature on its first call with those types, so the warm-up must call every kernel
with the types a run uses, not just once: a signature it misses is compiled or loaded inside
the first timed run (issue 16: the hover check's air-film kernel and the meter's readout of
coupled samples cost 0.02 s with a warm cache, seconds on a fresh clone).
``tests/test_warmup.py`` runs every built-in scene after the warm-up and fails on any kernel
signature the warm-up did not load.
"""

from __future__ import annotations

import time

# Simulated time past the paper scenes' approach (s): long enough for coupled laser samples
# (1e5 Hz) and for a 1 ms skip window's hover check, i.e. every Python-side kernel call.
_COUPLED_WARM = 2e-4
# The paper scenes' approach time (s): free flight before it, coupled integration after.
_APPROACH = 0.0121
# The `lab` scene (sphere resting under a hovering end-effector): the hover check's window (s).
_HOVER_WARM = 2e-3


def compile_all(verbose: bool = True) -> float:
    """Run short simulations through every compiled path and type signature; seconds taken."""
    t0 = time.perf_counter()
    from micro_osc_sim.scene.load import load_scene
    from micro_osc_sim.simulator import Simulator

    Simulator(load_scene("free_beam")).advance(2e-4)
    # The hover check (sphere at rest under a flying end-effector): air_qs_damping from Python.
    Simulator(load_scene("lab")).advance(_HOVER_WARM)
    # The coupled kernels after the paper's approach, both integrators, with laser samples.
    for method, t_past in (("adaptive", _COUPLED_WARM), ("fixed", 2e-6)):
        sim = Simulator(load_scene("paper_20v", [f"solver.method='{method}'",
                                                 "solver.dt_fixed=1e-9"]))
        sim.advance(_APPROACH)
        sim.advance(_APPROACH + t_past)
    dt = time.perf_counter() - t0
    if verbose:
        print(f"numba kernels ready in {dt:.1f} s")
    return dt
