"""One recorded simulation: advance in fixed steps, apply timed commands, emit every topic.

Used by ``run`` (commands from the scene's script) and ``resim`` (commands from a bag), so
both step the simulator identically: boundaries at k·step (step = 1 / object_state_rate, s)
and at each command's time, where the command is written to its topic, then submitted and
applied. Same scene + same commands + same step -> bit-identical outputs on one machine.

The scene's drive/approach commands are taken out of the Simulator's scene and fed through
here instead (zero_laser commands, which have no topic, stay in the scene).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from micro_osc_sim.errors import SimulationError
from micro_osc_sim.record.convert import (
    DIAG_ERROR,
    DIAG_OK,
    DIAG_WARN,
    OBJECT_STATE_RATE,
    SAMPLES_PER_MESSAGE,
    SampleConverter,
    approach_fields,
    diagnostics_fields,
    drive_fields,
    to_ns,
)
from micro_osc_sim.scene.schema import ApproachCommand, DriveCommand
from micro_osc_sim.simulator import CommandError, Simulator

DIAG_PERIOD = 1.0  # s of simulation time between /diagnostics messages


def scripted_commands(scene) -> list[tuple[float, object]]:
    """(t s, DriveCommand | ApproachCommand) of the scene's script, in order."""
    return [(c.t, c.drive or c.approach) for c in scene.commands
            if c.drive is not None or c.approach is not None]


def scene_without_topic_commands(scene):
    """The scene with only its zero_laser commands left (the others go through topics)."""
    return scene.model_copy(update={"commands": [c for c in scene.commands if c.zero_laser]})


class MemorySink:
    """Collects (topic, fields, t_ns) instead of writing a bag."""

    def __init__(self):
        self.messages: list[tuple[str, dict, int]] = []

    def write_message(self, topic, msg, sim_time_ns, msg_type=None) -> None:
        """Keep the message."""
        self.messages.append((topic, msg, int(sim_time_ns)))


@dataclass
class RunResult:
    """What a recorded run produced: the simulator (events, counts), laser trace, timings."""

    sim: Simulator
    t: np.ndarray
    laser: np.ndarray
    wall: float
    interrupted: bool = False
    error: SimulationError | None = None
    rejected: list[str] = field(default_factory=list)


def _command_message(sim: Simulator, t: float, action) -> tuple[str, dict, object]:
    """(topic, fields, action to submit) for a command at t; absolute omitted axes are filled
    with the stage position now (the message has no 'unchanged' value)."""
    if isinstance(action, DriveCommand):
        return ("/drive_voltage", drive_fields(t, action.amplitude, action.frequency,
                                               action.phase, action.enabled), action)
    pos = sim.stage.state(sim.t)[0]
    vals = [getattr(action, a) for a in "xyz"]
    if action.relative:
        tgt = [0.0 if v is None else v for v in vals]
    else:
        tgt = [float(pos[k]) if v is None else v for k, v in enumerate(vals)]
    full = ApproachCommand(x=tgt[0], y=tgt[1], z=tgt[2], max_speed=action.max_speed,
                           relative=action.relative)
    return ("/stage/approach", approach_fields(t, tgt, action.max_speed, action.relative), full)


def simulate(scene, commands: list[tuple[float, object]], sink, duration: float | None = None,
             samples_per_message: int = SAMPLES_PER_MESSAGE,
             object_state_rate: float = OBJECT_STATE_RATE, on_chunk=None,
             keep_laser: bool = True) -> RunResult:
    """Run ``scene`` (its drive/approach script replaced by ``commands``) and write every topic.

    sink.write_message(topic, fields, t_ns) receives messages in time order. on_chunk(sim,
    samples, wall) is called after each step (progress bar, rerun). KeyboardInterrupt and
    SimulationError end the run early; the result says which.
    """
    T = scene.duration if duration is None else float(duration)
    sim = Simulator(scene_without_topic_commands(scene))
    conv = SampleConverter(scene.laser.sample_rate, scene.sphere.mass, scene.sphere.present,
                           samples_per_message, object_state_rate)
    step = 1.0 / object_state_rate
    # Times snapped to whole ns, the resolution of a message stamp, so that a bag's commands
    # re-simulate exactly; sorted stably: same-time commands keep their order.
    queue = sorted(((to_ns(t) / 1e9, a) for t, a in commands), key=lambda c: c[0])
    res = RunResult(sim, np.empty(0), np.empty(0), 0.0)
    t_parts: list[np.ndarray] = []
    l_parts: list[np.ndarray] = []
    n_rejected = 0
    n_events = 0
    next_diag = DIAG_PERIOD
    k = 1
    t0 = time.perf_counter()

    last_ns = [0]

    def emit(msgs):
        # Log times never go back in the file (the last laser block may end before a
        # command at the very end of the run).
        msgs.sort(key=lambda m: m[2])
        for topic, fields, t_ns in msgs:
            last_ns[0] = max(last_ns[0], t_ns)
            sink.write_message(topic, fields, last_ns[0])

    try:
        while True:
            msgs: list[tuple[str, dict, int]] = []
            # Commands due now: to their topic, then into the simulator, applied at once.
            while queue and queue[0][0] <= sim.t:
                t_c, action = queue.pop(0)
                try:
                    topic, fields, full = _command_message(sim, sim.t, action)
                    msgs.append((topic, fields, to_ns(sim.t)))
                    sim.submit(full, sim.t)
                    sim.advance(sim.t)
                except CommandError as e:
                    n_rejected += 1
                    res.rejected.append(str(e))
                    msgs.append(("/diagnostics", diagnostics_fields(
                        sim.t, time.perf_counter() - t0, sim.counters, n_rejected, DIAG_WARN,
                        f"rejected command: {e}"), to_ns(sim.t)))
            if sim.t >= T:
                emit(msgs)
                break
            t_next = min(k * step, T)
            if queue and queue[0][0] < t_next:
                t_next = max(queue[0][0], sim.t)
            s = sim.advance(t_next)
            if t_next >= k * step:
                k += 1
            msgs.extend(conv.convert(s, sim.stage.moving))
            if keep_laser:
                t_parts.append(s.t)
                l_parts.append(s.laser)
            for e in sim.events[n_events:]:
                if e.kind == "rejected":
                    n_rejected += 1
                    reason = e.detail.get("reason", "")
                    res.rejected.append(reason)
                    msgs.append(("/diagnostics", diagnostics_fields(
                        e.t, time.perf_counter() - t0, sim.counters, n_rejected, DIAG_WARN,
                        f"rejected command: {reason}"), to_ns(e.t)))
            n_events = len(sim.events)
            wall = time.perf_counter() - t0
            if sim.t >= next_diag - 1e-12:
                msgs.append(("/diagnostics", diagnostics_fields(sim.t, wall, sim.counters,
                                                                n_rejected), to_ns(sim.t)))
                next_diag = (math.floor(sim.t / DIAG_PERIOD + 1e-9) + 1) * DIAG_PERIOD
            emit(msgs)
            if on_chunk is not None:
                on_chunk(sim, s, wall)
    except KeyboardInterrupt:
        res.interrupted = True
    except SimulationError as e:
        res.error = e
    wall = time.perf_counter() - t0
    tail = conv.finish()
    level, text = DIAG_OK, "finished"
    if res.interrupted:
        level, text = DIAG_WARN, "interrupted"
    if res.error is not None:
        level, text = DIAG_ERROR, str(res.error)
    tail.append(("/diagnostics", diagnostics_fields(sim.t, wall, sim.counters, n_rejected, level,
                                                    text), to_ns(sim.t)))
    emit(tail)
    res.wall = wall
    if t_parts:
        res.t, res.laser = np.concatenate(t_parts), np.concatenate(l_parts)
    return res
