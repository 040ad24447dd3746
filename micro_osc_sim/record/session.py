"""One recorded simulation: advance on the grid, apply timed commands, emit every topic.

Used by ``run`` (commands from the scene's script), ``resim`` (commands from a bag) and
recorded sweeps, so all step the simulator identically: boundaries at j·step (step = one
object-state period, ``outputs.advance_step``) and at each command's time, where the command
is checked, applied and written to its topic. Same scene + same commands + same step ->
bit-identical outputs on one machine; a node that records steps on the same grid.

The stepping, the command path and the conversion to messages are
``micro_osc_sim.session.SimSession`` and ``micro_osc_sim.outputs`` (shared with the node);
this module only loops, writes to the sink and collects the laser trace.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from micro_osc_sim.errors import SimulationError
from micro_osc_sim.outputs import (
    DIAG_OK,
    DIAG_WARN,
    OBJECT_STATE_RATE,
    SAMPLES_PER_MESSAGE,
)
from micro_osc_sim.samples import Event
from micro_osc_sim.session import (  # noqa: F401 (re-exported)
    SimSession,
    scene_without_topic_commands,
    scripted_commands,
)
from micro_osc_sim.simulator import Simulator


class MemorySink:
    """Collects (topic, fields, t_ns) instead of writing a bag."""

    def __init__(self):
        self.messages: list[tuple[str, dict, int]] = []

    def write_message(self, topic, msg, sim_time_ns, msg_type=None) -> None:
        """Keep the message."""
        self.messages.append((topic, msg, int(sim_time_ns)))


@dataclass
class RunResult:
    """What a recorded run produced: the simulator (counts), laser trace, events, timings."""

    sim: Simulator
    t: np.ndarray
    laser: np.ndarray
    wall: float
    interrupted: bool = False
    error: SimulationError | None = None
    rejected: list[str] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    # Wall time (s) of ``wall`` spent in the sink's write_message (encoding and writing the
    # messages: the cost of recording, the rest is simulation and conversion to fields).
    sink_wall: float = 0.0
    # This thread's CPU time (s) in the loop: unlike ``wall`` not lengthened by other
    # processes on a shared machine (benchmarks compare it).
    cpu: float = 0.0


def simulate(scene, commands: list[tuple[float, object]], sink, duration: float | None = None,
             samples_per_message: int = SAMPLES_PER_MESSAGE,
             object_state_rate: float = OBJECT_STATE_RATE, on_chunk=None,
             keep_laser: bool = True, advance_step: float | None = None,
             ns_grid: bool = True) -> RunResult:
    """Run ``scene`` (its drive/approach script replaced by ``commands``) and write every topic.

    Steps on the grid of ``micro_osc_sim.session.SimSession`` (lockstep; advance_step s,
    default one object-state period; ns_grid False: the grid of older bags).
    sink.write_message(topic, fields, t_ns) receives messages in time order. on_chunk(sim,
    samples, wall) is called after each step (progress bar, rerun). KeyboardInterrupt and
    SimulationError end the run early; the result says which.
    """
    T = scene.duration if duration is None else float(duration)
    ses = SimSession(scene, samples_per_message, object_state_rate, commands=commands,
                     lockstep=True, advance_step=advance_step, ns_grid=ns_grid)
    sim = ses.sim
    res = RunResult(sim, np.empty(0), np.empty(0), 0.0)
    t_parts: list[np.ndarray] = []
    l_parts: list[np.ndarray] = []
    last_ns = 0

    def emit(msgs):
        # Log times never go back in the file (the last laser block may end before a
        # command at the very end of the run).
        nonlocal last_ns
        w0 = time.perf_counter()
        for topic, fields, t_ns in msgs:
            last_ns = max(last_ns, t_ns)
            sink.write_message(topic, fields, last_ns)
        res.sink_wall += time.perf_counter() - w0

    t0 = time.perf_counter()
    c0 = time.thread_time()
    ses.wall0 = t0
    try:
        while True:
            out = ses.advance_to(min(ses.grid_next(sim.t), T))
            emit(out.messages)
            s = out.samples
            res.rejected.extend(out.rejections)
            res.events.extend(s.events)
            if keep_laser and len(s):
                t_parts.append(s.t)
                l_parts.append(s.laser)
            if on_chunk is not None:
                on_chunk(sim, s, time.perf_counter() - t0)
            if out.exception is not None:
                res.error = out.exception
                break
            if sim.t >= T:
                break
    except KeyboardInterrupt:
        res.interrupted = True
    wall = time.perf_counter() - t0
    res.cpu = time.thread_time() - c0
    sink_wall = res.sink_wall  # of the loop only, like wall
    emit(ses.finish(DIAG_WARN, "interrupted") if res.interrupted else ses.finish(DIAG_OK))
    res.sink_wall = sink_wall
    res.wall = wall
    if t_parts:
        res.t, res.laser = np.concatenate(t_parts), np.concatenate(l_parts)
    return res
