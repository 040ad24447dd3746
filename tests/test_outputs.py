"""micro_osc_sim.outputs, the one conversion of Samples to topics (no ROS, no Simulator state).

The rules are functions of the global sample index k only, so the same samples give the same
messages however they are chunked: checked exactly, on paper_5v's samples across the approach
(contact at 12.1 ms) and on free_beam (no sphere: no ObjectState). Closed forms: block stamps
k/f_s, states at k % stride == 0, max(0, max −g_os) per interval, the net force at rest 0 N,
StageState.moving from the Samples column. Units: s, m, N.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from micro_osc_sim.outputs import (
    DIAG_OK,
    LASER,
    OBJECT,
    STAGE,
    Health,
    Outputs,
    advance_step,
    diagnostics_summary,
    grid_after,
    grid_index,
    grid_time,
    message_target,
    stamp_ns,
    state_stride,
    to_ns,
)
from micro_osc_sim.samples import SAMPLE_FIELDS, Samples
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator

T = 0.014  # s


def _health() -> Health:
    return Health({"steps": 1, "rejected_steps": 2, "newton_iterations": 3, "events": 4,
                   "failed_newton": 5}, 1.0)


def _slice(s: Samples, a: int, b: int) -> Samples:
    return Samples(**{f: getattr(s, f)[a:b] for f in SAMPLE_FIELDS})


def _convert(scene_name: str, s: Samples, cuts, **kw) -> list:
    sc = load_scene(scene_name)
    o = Outputs(sc.laser.sample_rate, sc.sphere.mass, sc.sphere.present, **kw)
    bounds = [0, *cuts, len(s)]
    msgs = [m for a, b in zip(bounds, bounds[1:], strict=False) for m in o.samples(
        _slice(s, a, b), _health)]
    return msgs + o.finish(float(s.t[-1]), _health())


def _plain(msgs) -> list:
    def conv(v):
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v.tolist() if isinstance(v, np.ndarray) else v
    return [(tp, conv(f), ns) for tp, f, ns in msgs]


@pytest.fixture(scope="module")
def paper_samples() -> Samples:
    return Simulator(load_scene("paper_5v")).advance(T)


@pytest.mark.parametrize("kw", [{}, {"samples_per_message": 37, "object_state_rate": 3000.0}])
def test_same_samples_same_messages_whatever_the_chunks(paper_samples, kw):
    s = paper_samples
    one = _convert("paper_5v", s, [], **kw)
    rng = np.random.default_rng(7)
    for _ in range(3):
        cuts = sorted(set(rng.integers(1, len(s) - 1, 40).tolist()))
        assert _plain(_convert("paper_5v", s, cuts, **kw)) == _plain(one)
    single = _convert("paper_5v", s, list(range(1, len(s))), **kw)  # one sample at a time
    assert _plain(single) == _plain(one)


def test_laser_blocks_states_and_compression_follow_k(paper_samples):
    s = paper_samples
    sc = load_scene("paper_5v")
    msgs = _convert("paper_5v", s, [500, 501, 1207], samples_per_message=37,
                    object_state_rate=2e4)
    laser = [(f, ns) for tp, f, ns in msgs if tp == LASER]
    assert [len(f["displacement"]) for f, _ in laser] == [37] * (len(s) // 37) + [len(s) % 37]
    np.testing.assert_array_equal(np.concatenate([f["displacement"] for f, _ in laser]), s.laser)
    for i, (f, ns) in enumerate(laser):
        assert stamp_ns(f["header"]["stamp"]) == round(i * 37 * 1e-5 * 1e9)
        assert ns == round((i * 37 + len(f["displacement"]) - 1) * 1e-5 * 1e9)  # at the last
    obj = [f for tp, f, _ in msgs if tp == OBJECT]
    stride = state_stride(1e5, 2e4)
    idx = np.arange(0, len(s), stride)
    assert stride == 5 and [stamp_ns(f["header"]["stamp"]) for f in obj] == \
        [round(s.t[i] * 1e9) for i in idx]
    comp = -s.g_os
    expect = [max(0.0, comp[(idx[j - 1] + 1 if j else 0):i + 1].max()) for j, i in enumerate(idx)]
    assert [f["max_substrate_compression"] for f in obj] == pytest.approx(expect, rel=1e-12)
    weight = sc.sphere.mass * 9.80665
    assert abs(obj[0]["force"]) < 1e-6 * weight and obj[0]["on_substrate"]
    assert {f["endeffector_interface"] for f in obj} >= {0, 2}  # the approach made contact
    stage = [f for tp, f, _ in msgs if tp == STAGE]
    assert [f["moving"] for f in stage] == s.moving[idx].tolist()


def test_no_sphere_no_object_state():
    s = Simulator(load_scene("free_beam")).advance(3e-3)
    msgs = _convert("free_beam", s, [150])
    topics = {tp for tp, _, _ in msgs}
    assert OBJECT not in topics and {LASER, STAGE, "/clock", "/diagnostics"} <= topics
    assert sum(tp == STAGE for tp, _, _ in msgs) == 4  # t = 0, 1, 2, 3 ms


def test_moving_comes_from_the_samples_column(paper_samples):
    s = _slice(paper_samples, 0, 300)
    s.moving = np.zeros(len(s), bool)
    s.moving[100:201] = True  # the column is what StageState says, nothing else
    msgs = _convert("paper_5v", s, [50])
    moving = [f["moving"] for tp, f, _ in msgs if tp == STAGE]
    assert moving == [False, True, True]  # k = 0, 100, 200


def test_diagnostics_layout_and_summary():
    o = Outputs(1e5, 1e-9, True, name="/ns/node", hardware_id="paper_5v")
    out = o.command("/drive_voltage", {}, 0.5, _health, rejected="rejected drive_voltage ...")
    assert [tp for tp, _, _ in out] == ["/drive_voltage", "/diagnostics"]
    d = out[1][1]
    assert [st["name"] for st in d["status"]] == ["/ns/node: real-time", "/ns/node: solver",
                                                  "/ns/node: commands"]
    assert [st["level"] for st in d["status"]] == [DIAG_OK, DIAG_OK, 1]
    summ = diagnostics_summary(d)
    assert summ["level"] == 1 and summ["commands_rejected"] == 1 and summ["steps"] == 1
    assert summ["sim_time_s"] == 0.5 and "wall_time_s" not in summ
    # The next report is back to OK; a live-only one (report=False) would not have reset it.
    _, d2, _ = o.diagnostics(0.6, _health())
    assert diagnostics_summary(d2)["level"] == 0


def test_grid_and_targets():
    step = advance_step(1e5, 1000.0)
    assert step == 1e-3 == 1.0 / 1000.0 and advance_step(1e5, 1e4) == 1e-4
    assert state_stride(1e5, 3000.0) == 33 and state_stride(1e5, 1e9) == 1
    assert [grid_after(t, step) for t in (0.0, 0.0005, 0.003)] == [step, step, 4 * step]
    assert grid_index(3 * step, step) == 3 and grid_index(math.nextafter(3 * step, 0), step) == 2
    # Grid times are whole ns: a command recorded at one (ns stamp) comes back as that float
    # (36 · 0.001 = 0.036000000000000004 would not).
    g = [grid_time(j, step) for j in range(20001)]
    assert all(to_ns(x) / 1e9 == x for x in g) and g[36] == 0.036
    assert grid_time(36, step, ns=False) == 36 * step != 0.036  # the grid of older bags
    with pytest.raises(ValueError, match="object_state.rate_hz"):
        state_stride(1e5, 0.0)
    assert message_target((None, 2e-6, None), True, (1.0, 2.0, 3.0)) == (0.0, 2e-6, 0.0)
    assert message_target((None, None, 0.0), False, (1.0, 2.0, 3.0)) == (1.0, 2.0, 0.0)
