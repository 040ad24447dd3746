"""Stress tier, slow part (``-m slow``): every grid extreme, ≥ 1000 random scenes and command
sequences, and a 1 s run at 20 V in contact with the energy residual tracked.

Every grid case has one expected outcome: ``completed``, or for the cases listed in
GRID_ERRORS a clear SimulationError with the stated reason (a pass of the tier, but a case that
should complete must not pass by raising one). No grid case fails today (docs/benchmarks.md,
"Stress"): a new failure fails the test, and a listed case that starts completing fails it too
(update GRID_ERRORS). The random tests assert, so a failure is shrunk to a minimal example.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from micro_osc_sim.bench.stress import (
    ENERGY_TOL,
    case_from_params,
    grid_cases,
    random_params,
    run_case,
)
from tests.stress.strategies import commands, scene_params

pytestmark = pytest.mark.slow

UNSTABLE = "the fixed-step method went unstable"
OVERLAP = "the sphere came under the end-effector already overlapping it"
# Labels whose run ends in a SimulationError, and the reason it must name (measured: the other
# 121 of the 142 cases complete).
GRID_ERRORS = {
    # The paper's explicit-contact step and those near it blow up (docs/benchmarks.md, finding 3).
    **{f"fixed dt={dt} @{v}V": UNSTABLE for dt in (5e-7, 2e-7, 1e-7) for v in (5, 150)},
    "fixed dt=5e-08 @150V": UNSTABLE,
    # 150 V swings the contact point by ~6 µm: a sphere moved sideways under it at a finite speed
    # meets the beam's flank, which the 1D contact cannot resolve (the jump at inf completes).
    **{f"approach z at {sp} m/s @150V": OVERLAP for sp in (1e-6, 1e-4, 1e-2, 1.0)},
    # approach_setup starts the stage 1 µm (+ travel) above the paper's clearance whatever the
    # drive, which is inside the 150 V swing: these stop at t = 0, before their approach.
    **{f"approach {m} at {sp} m/s @150V": OVERLAP
       for m in ("y", "y_press") for sp in (1e-6, 1e-4, 1e-2, 1.0, math.inf)},
}
GRID = grid_cases()


def test_grid_errors_name_grid_cases():
    assert set(GRID_ERRORS) <= {c.label for c in GRID}


@pytest.mark.parametrize("case", GRID, ids=[c.label for c in GRID])
def test_grid(case):
    r = run_case(case)
    why = GRID_ERRORS.get(case.label)
    if why is None:
        assert r["outcome"] == "completed", (r["outcome"], r["detail"], case.repro())
    else:
        assert r["outcome"] == "simulation_error" and why in r["detail"], \
            (r["outcome"], r["detail"], case.repro())
    assert r["passed"]


def _slow(n):
    return settings(max_examples=n, deadline=None, database=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@_slow(600)
@given(p=scene_params, cmds=commands)
def test_random_scenes(p, cmds):
    case = case_from_params({**p, "commands": cmds})
    r = run_case(case)
    assert r["passed"], (r["outcome"], r["detail"], case.repro())


@_slow(400)
@given(cmds=commands)
def test_random_command_sequences(cmds):
    case = case_from_params({"V_amp": 20.0, "commands": cmds})
    r = run_case(case)
    assert r["passed"], (r["outcome"], r["detail"], case.repro())


@pytest.mark.parametrize("seed", range(5))
def test_seeded_random_batch(seed):
    """The report's generator (bench/stress_report.py): 20 cases per seed, all must pass."""
    bad = []
    for i in range(20):
        case = case_from_params(random_params(np.random.default_rng([seed, i])))
        r = run_case(case)
        if not r["passed"]:
            bad.append((r["outcome"], r["detail"][:200], case.repro()))
    assert not bad, bad


def _long_run():
    from micro_osc_sim.scene.load import load_scene
    from micro_osc_sim.simulator import Simulator

    sim = Simulator(load_scene("paper_20v", ["duration=1.0121", "solver.energy_balance=true"]))
    sim.advance(0.0121)
    series = []
    for k in range(1, 101):  # 1 s of contact, the energy residual every 10 ms
        s = sim.advance(0.0121 + 0.01 * k)
        assert np.all(np.isfinite(s.y_laser)) and np.all(np.isfinite(s.y_o))
        series.append(float(sim.energy_report()["residual"]))
    return series, sim.energy_report()


def test_long_run_1s_at_20v_energy():
    from micro_osc_sim.bench.isolate import OK, run_isolated

    status, value, wall = run_isolated(_long_run, timeout=900.0)
    assert status == OK, (status, value)
    series, rep = value
    assert all(math.isfinite(r) for r in series)
    assert max(abs(r) for r in series) <= ENERGY_TOL, series
    assert rep["piezo_work"] > 0 and rep["dissipated"]["eo_impact"] > 0
