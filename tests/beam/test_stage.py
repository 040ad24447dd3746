"""Stage kinematics: limits respected, exact arrival, jumps without forcing."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from micro_osc_sim.beam.stage import Stage, plan_axis


def sample(stage, t0, t1, n=4001):
    ts = np.linspace(t0, t1, n)
    return ts, np.array([np.concatenate(stage.state(t)) for t in ts])


def test_trapezoid_respects_limits_and_ends_on_target():
    s = Stage((0.0, 0.0, 0.0), 2.0, (-1, -1, -1), (1, 1, 1))
    s.command(0.0, (0.01, -0.02, 0.0), 0.05)
    ts, x = sample(s, 0.0, 1.0)
    vel, acc = x[:, 3:6], x[:, 6:9]
    assert np.max(np.abs(vel)) <= 0.05 * (1 + 1e-12)
    assert np.max(np.abs(acc)) <= 2.0 * (1 + 1e-12)
    pos, v, a = s.state(1.0)
    assert tuple(pos) == (0.01, -0.02, 0.0)  # exactly
    assert not s.moving(1.0)


def test_short_move_is_triangular():
    pieces = plan_axis(0.0, 0.0, 0.0, 1e-4, 1.0, 1.0)
    assert len(pieces) == 2  # accelerate, decelerate, no cruise
    assert sum(p.duration for p in pieces) == pytest.approx(2 * math.sqrt(1e-4 / 1.0))


@settings(max_examples=300, deadline=None)
@given(d=st.floats(1e-10, 1e-3), t0=st.floats(0.0, 2e-3), x0=st.floats(-1e-3, 1e-3))
def test_triangular_move_has_no_sliver_of_cruise(d, t0, x0):
    # Peak speed below v_max: d_acc + d_dec = dist exactly; their rounding residue must not
    # become a cruise piece of ~1e-19 s (a breakpoint one ulp after the apex: the simulator
    # then integrated a segment that short).
    pieces = plan_axis(t0, x0, 0.0, x0 + d, 1e3, 1.0)
    assert len(pieces) == 2
    assert pieces[1].t0 - pieces[0].t0 == pytest.approx(math.sqrt(d), rel=1e-12)


def test_stress_case_apex_is_one_breakpoint():
    # The 2.2e-7 m, 1.9 m/s move of a stress case whose apex came out as two breakpoints
    # 1.1e-19 s apart.
    s = Stage((0.0, 0.0, 0.0), 1.0, (-1, -1, -1), (1, 1, 1))
    t0 = 0.00021562084882382283
    s.command(t0, (0.0, 2.203565508692363e-07, 0.0), 1.9082897564848176)
    bps = s.breakpoints(t0, 1.0)
    assert len(bps) == 2 and bps[1] - bps[0] > 1e-4  # apex and arrival


def test_infinite_speed_is_a_jump_without_acceleration():
    s = Stage((0.0, 0.0, 0.005), 1.0, (-1, -1, -1), (1, 1, 1))
    s.command(0.0121, (0.0, 0.0, 0.0), math.inf)
    pos, vel, acc = s.state(0.0121)
    assert tuple(pos) == (0.0, 0.0, 0.0)
    assert not np.any(vel) and not np.any(acc)
    assert s.breakpoints(0.0, 1.0) == []


def test_travel_limits_named_in_message():
    s = Stage((0.0, 0.0, 0.0), 1.0, (-0.01, -0.01, -0.01), (0.01, 0.01, 0.01))
    msg = s.check_target((0.0, 0.02, 0.0))
    assert "target.y" in msg and "0.02" in msg and "0.01" in msg


@settings(max_examples=200, deadline=None)
@given(x0=st.floats(-0.01, 0.01), v0=st.floats(-0.05, 0.05), target=st.floats(-0.01, 0.01),
       vmax=st.floats(1e-4, 0.1), amax=st.floats(0.05, 10.0))
# Found by a fresh clone's random run: a subnormal speed whose stopping distance underflows.
@example(x0=0.0, v0=5e-324, target=5e-324, vmax=0.0625, amax=0.5)
def test_any_move_from_any_state_arrives_within_limits(x0, v0, target, vmax, amax):
    pieces = plan_axis(0.0, x0, v0, target, vmax, amax)
    if not pieces:
        # Already there, or a distance so small (subnormal) that a_max·d underflows, from rest
        # or from a speed whose stopping distance v0²/(2 a_max) underflows too (no
        # representable piece could brake it: a piece of |v0|/a_max ≈ 1e-323 s is a time
        # step of nothing).
        assert abs(x0 - target) < 1e-300 and v0 * v0 / (2 * amax) == 0.0
        return
    # Continuity of position and velocity between pieces, limits, final rest at target.
    for p, q in zip(pieces, pieces[1:], strict=False):
        x_end, v_end, _ = p.at(p.t0 + p.duration)
        assert q.t0 == pytest.approx(p.t0 + p.duration, abs=1e-12)
        assert q.x0 == pytest.approx(x_end, abs=1e-9)
        assert q.v0 == pytest.approx(v_end, abs=1e-9)
    for p in pieces:
        assert abs(p.a) <= amax * (1 + 1e-12)
        if p is not pieces[0] or abs(v0) <= vmax:
            assert abs(p.v0) <= max(vmax, abs(v0)) * (1 + 1e-9)
    last = pieces[-1]
    x_end, v_end, _ = last.at(last.t0 + last.duration)
    assert x_end == pytest.approx(target, abs=1e-9)
    assert v_end == pytest.approx(0.0, abs=1e-9)
