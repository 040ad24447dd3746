"""Stress tier, slow part (``-m slow``): every grid extreme, ≥ 1000 random scenes and command
sequences, and a 1 s run at 20 V in contact with the energy residual tracked.

Cases that fail today are findings for the simulator's owner (docs/benchmarks.md, "Stress");
they are marked xfail (not strict) in the grid so that the tier shows them and turns XPASS
when they are fixed. The random tests assert, so a failure is shrunk to a minimal example.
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

# Grid labels that fail today (see docs/benchmarks.md): C = 0 with the residual correction on;
# the energy balance when an interface starts in deep penetration (stage moved or teleported
# into the sphere, or the sphere entering under a 150 V beam).
KNOWN = ("C=0.0 @", "approach y at", "approach y_press at", "approach z at 1e-06 m/s @150V",
         "approach z at 0.0001 m/s @150V", "approach z at 0.01 m/s @150V",
         "approach z at 1.0 m/s @150V")
GRID = grid_cases()


def _mark(case):
    known = any(case.label.startswith(k) for k in KNOWN)
    return pytest.param(case, id=case.label,
                        marks=[pytest.mark.xfail(reason="stress finding", strict=False)]
                        if known else [])


@pytest.mark.parametrize("case", [_mark(c) for c in GRID])
def test_grid(case):
    r = run_case(case)
    assert r["passed"], (r["outcome"], r["detail"], case.repro())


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
