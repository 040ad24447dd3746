"""The node's planar session (``PlanarSim(keep_history=False)``) drops the samples and events
it has handed out, so a node that runs for days keeps bounded memory, and its messages are
the same as those of the run that keeps the whole history."""

from __future__ import annotations

from micro_osc_sim.planar.session import PlanarSession
from micro_osc_sim.planar.simulate import CHATTER_EVENTS
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.session import simulate_session

DURATION = 0.012  # s: pick_5v's support finger reaches the sphere (contacts, events)


class _Sink:
    def __init__(self):
        self.messages = []

    def write_message(self, topic, fields, t_ns):
        if topic != "/diagnostics":  # its wall-time fields differ run to run
            self.messages.append((topic, repr(fields), t_ns))


def _run(keep: bool):
    ses = PlanarSession(load_scene("pick_5v"))
    ses.sim.keep_history = keep
    sink = _Sink()
    grown = []
    simulate_session(ses, sink, DURATION, on_chunk=lambda out, wall=None: grown.append(
        (len(ses.sim.psim.samples), len(ses.sim.psim.events))))
    return sink.messages, grown, ses


def test_dropping_the_history_changes_no_message():
    kept, grown_kept, _ = _run(True)
    dropped, grown, ses = _run(False)
    assert dropped == kept
    assert grown_kept[-1][0] > 1000  # the whole run's samples when kept
    assert max(n for n, _ in grown) == 0  # none left after each hand-out
    assert max(e for _, e in grown) <= CHATTER_EVENTS
    assert ses.sim.psim.t == DURATION or abs(ses.sim.psim.t - DURATION) < 1e-12
