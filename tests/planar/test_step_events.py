"""Each judged step of a planar scene is an event of the run, in the same place on both run
paths: ``run_planar`` (the sweeps') and the recorded command path (``simulate_planar``:
``micro-osc-sim run``, the node), whose /diagnostics carries ``step_<name>`` = outcome."""

from __future__ import annotations

import pytest

from micro_osc_sim.planar.run import run_planar
from micro_osc_sim.planar.session import simulate_planar
from micro_osc_sim.scene.load import load_scene


class _Sink:
    def __init__(self):
        self.messages = []

    def write_message(self, topic, fields, t_ns):
        self.messages.append((topic, fields, t_ns))


@pytest.fixture(scope="module")
def both_paths():
    scene = load_scene("pick_5v")
    sink = _Sink()
    return run_planar(scene), simulate_planar(scene, sink), sink, scene


def test_both_run_paths_judge_the_same_steps_at_their_times(both_paths):
    direct, recorded, _, scene = both_paths
    assert [s.name for s in recorded.steps] == [s.name for s in scene.plane.steps]
    assert [(s.name, s.t, s.outcome, s.states) for s in recorded.steps] == \
        [(s.name, s.t, s.outcome, s.states) for s in direct.steps]


def test_each_judged_step_is_an_event(both_paths):
    direct, recorded, _, _ = both_paths
    for res in (direct, recorded):
        ev = [(e.t, e.contact, e.old, e.new) for e in res.sim.events if e.what == "step"]
        assert ev == [(s.t, s.name, s.kind, s.outcome) for s in res.steps]


def test_the_last_diagnostics_carry_every_step_outcome(both_paths):
    _, recorded, sink, _ = both_paths
    diag = [f for topic, f, _ in sink.messages if topic == "/diagnostics"][-1]
    values = {v["key"]: v["value"] for st in diag["status"] for v in st["values"]}
    for s in recorded.steps:
        assert values[f"step_{s.name}"] == s.outcome
