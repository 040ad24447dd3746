"""A Simulator with its command path and its outputs: what run, resim, sweeps and the node share.

``SimSession`` owns the Simulator and an ``outputs.Outputs`` (the one conversion to topics),
and returns every message as ``(bag topic, fields, log time ns)``; ``simulate_session`` is the
loop of a whole recorded run on a session, y-only or planar (``run``, ``resim``, recorded
sweeps; ``simulate`` builds the y-only session for it, ``planar.session.simulate_planar`` the
planar one), ``run_samples`` the Simulator's own loop without messages (plain sweep points):

- The scene's scripted drive/approach commands are taken out of the Simulator's scene and go
  through the command path at their times (snapped to whole ns, the stamp resolution): they
  are checked, applied and written to their topic when they take effect, exactly like a
  received command. ``zero_laser`` commands have no topic and stay in the scene.
- There is one command queue, the Simulator's (``commands.CommandQueue``): the session queues
  its scripted and scheduled commands there for its command path (``owner`` entries, at which
  ``Simulator.advance`` stops), next to the Simulator's own.
- ``command(action)``: a received (or scripted) command is checked with the Simulator's own
  limits (``Simulator.validate``), the scene schema, and the stage travel from where the stage
  is now; a rejected one changes nothing and is reported (one line naming the message field,
  the value and the limit; /diagnostics). An accepted one takes effect at once, at the current
  simulation time. Either way it is written on its topic at that time.
- ``advance_to(t_end)``: advances and converts. With ``lockstep`` the advance also stops at
  every grid time j·step (step = ``outputs.advance_step``, one object-state period): the
  adaptive integrator restarts at each advance boundary, so sessions that step alike (run and
  its resim, a recording node and the resim of its bag) produce the same bits.

No sink reads the Simulator: events come from the Samples of each advance, StageState.moving
from their ``moving`` column, the solver counters and outcome of /diagnostics and the node's
command feedback from ``sim_status()`` (a ``samples.SimStatus``), rerun's beam view from
``StepOutput.shape`` (a ``samples.BeamShape`` at the end of each advance, made only when
``shape_x`` is set).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydantic import ValidationError

from micro_osc_sim.beam.stage import resolve_target
from micro_osc_sim.commands import StopSupport, SupportMove, drive_off
from micro_osc_sim.errors import CommandError, SimulationError
from micro_osc_sim.outputs import (
    APPROACH,
    CLOCK,
    DIAG_ERROR,
    DIAG_OK,
    DIAG_WARN,
    DIAGNOSTICS,
    DRIVE,
    LASER,
    NODE_NAME,
    OBJECT,
    OBJECT_STATE_RATE,
    SAMPLES_PER_MESSAGE,
    STAGE,
    STOP,
    SUPPORT_APPROACH,
    SUPPORT_STOP,
    Health,
    Outputs,
    advance_step,
    approach_fields,
    drive_fields,
    grid_after,
    grid_index,
    grid_time,
    message_field_text,
    message_target,
    rejection_text,
    to_ns,
)
from micro_osc_sim.samples import BeamShape, Event, Samples, SimStatus
from micro_osc_sim.scene.schema import ApproachCommand, DriveCommand, Scene
from micro_osc_sim.simulator import Simulator, StopStage, ZeroLaser
from micro_osc_sim.trace import LaserTrace

# Most received commands waiting for their time (``schedule``); beyond it a command is refused
# (counted and reported like any rejection), so a flood cannot grow the node without bound.
MAX_PENDING = 10_000
# Events a RunResult keeps (the first ones; counts by kind stay exact): a run of hours keeps
# bounded memory (issue 26, part two).
MAX_RUN_EVENTS = 10_000


def limit_problem(sim, action, fields) -> str | None:
    """Why ``action`` is refused by the simulator's limits (``sim.validate``: field, value,
    limit) or by its schema (``fields``, the action's pydantic model, re-validated), as a
    status text; None when it passes. Every session's command path uses it."""
    try:
        sim.validate(action)  # the Simulator owns the limits (field, value, limit)
        type(fields).model_validate(fields.model_dump())  # and the schema agrees
    except CommandError as exc:
        return message_field_text(str(exc))
    except ValidationError as exc:
        err = exc.errors()[0]
        prefix = "drive" if isinstance(fields, DriveCommand) else "approach"
        name = message_field_text(f"{prefix}.{err['loc'][0]}")
        return f"{name} = {err.get('input')!r}: {err['msg']}"
    return None


def scripted_commands(scene) -> list[tuple[float, object]]:
    """(t s, DriveCommand | ApproachCommand) of the scene's script, in order."""
    return [(c.t, c.drive or c.approach) for c in scene.commands
            if c.drive is not None or c.approach is not None]


def scene_without_topic_commands(scene):
    """The scene with only its zero_laser commands left (the others go through topics)."""
    return scene.model_copy(update={"commands": [c for c in scene.commands if c.zero_laser]})


@dataclass
class Boundary:
    """No command: only a time the advance stops at (resim: where a recording node paused or
    ended a step, so that it steps alike)."""


@dataclass
class SetParameter(Boundary):
    """A node parameter changed at this time (resim of a node bag's ``set NAME VALUE``):
    laser.samples_per_message or object_state.rate_hz."""

    name: str = ""
    value: float = 0.0


@dataclass
class Flush(Boundary):
    """A boundary where the partial laser block is sent as a shorter message (resim: where a
    recording node paused or ended a lockstep step, which flush it)."""


@dataclass
class CommandResult:
    """Outcome of one command: accepted, the simulation time t (s) it took effect, its log
    line, and its messages (the command on its topic; a /diagnostics if rejected)."""

    accepted: bool
    t: float
    text: str
    messages: list = field(default_factory=list)
    action: object = None
    # A stage move or stop: when the stage comes to rest (s), known when it is applied.
    until: float | None = None


@dataclass
class StepOutput:
    """What one ``advance_to`` produced: messages (bag topic, fields, log time ns) in log-time
    order, the Samples (with their events), rejection lines, and the error that stopped it."""

    messages: list = field(default_factory=list)
    samples: Samples | None = None
    rejections: list[str] = field(default_factory=list)
    error: str | None = None
    exception: SimulationError | None = None
    # (ticket, CommandResult) of each scheduled command that went through the command path
    # (``SimSession.schedule``), in the order they did; the CommandResults of scripted ones.
    applied: list = field(default_factory=list)
    scripted: list = field(default_factory=list)
    # Simulation time (s) at the end; the beam's shape there if the session's shape_x is set.
    t: float = 0.0
    shape: BeamShape | None = None

    def on(self, topic: str) -> list[dict]:
        """The fields of the messages on ``topic``."""
        return [f for tp, f, _ in self.messages if tp == topic]

    @property
    def laser(self) -> list[dict]:
        return self.on(LASER)

    @property
    def object_state(self) -> list[dict]:
        return self.on(OBJECT)

    @property
    def stage_state(self) -> list[dict]:
        return self.on(STAGE)

    @property
    def clock(self) -> list[dict]:
        return self.on(CLOCK)

    @property
    def diagnostics(self) -> list[dict]:
        return self.on(DIAGNOSTICS)

    @property
    def events(self) -> list[Event]:
        return [] if self.samples is None else self.samples.events

    @property
    def n_samples(self) -> int:
        return 0 if self.samples is None else len(self.samples)


class SimSession:
    """Owns a Simulator and its Outputs; see the module docstring.

    commands: the script as (t s, DriveCommand | ApproachCommand), default the scene's;
    lockstep: stop at every grid time (see the module docstring); advance_step: the grid step
    (s), default ``outputs.advance_step`` of the object-state rate; ns_grid: grid times
    rounded to whole ns (``outputs.grid_time``; False only to re-simulate older bags); name:
    of the diagnostic statuses. ``realtime``: None, or a callable returning the pacing part of Health
    (requested_rtf, achieved_rtf, realtime_level, realtime_message, paused) as a dict.
    ``shape_x``: None, or positions (m from the clamp) of the beam shape each advance_to
    returns (``StepOutput.shape``, for rerun).
    """

    def __init__(self, scene: Scene, samples_per_message: int = SAMPLES_PER_MESSAGE,
                 object_state_rate: float = OBJECT_STATE_RATE, *, commands=None,
                 lockstep: bool = True, advance_step: float | None = None,
                 ns_grid: bool = True, name: str = NODE_NAME):
        self.scene = scene
        self.sim = Simulator(scene_without_topic_commands(scene))
        self.sample_rate = float(scene.laser.sample_rate)
        self.sample_period = 1.0 / self.sample_rate
        self.has_sphere = bool(scene.sphere.present)
        self.out = Outputs(self.sample_rate, scene.sphere.mass, self.has_sphere,
                           samples_per_message, object_state_rate, name=name,
                           hardware_id=scene.name)
        self.lockstep = lockstep
        self._step = advance_step
        self.ns_grid = ns_grid
        self._set_script(scripted_commands(scene) if commands is None else commands)
        self._held: list[Samples] = []  # event-only blocks of commands applied between advances
        self.error: str | None = None
        self.ended = False
        self.wall0 = time.perf_counter()
        self.realtime = None
        self.shape_x: np.ndarray | None = None

    def _set_script(self, script) -> None:
        """The script (t s, action) this command path runs, queued. Snapped to whole ns (a
        stamp's resolution) so that a bag's commands re-simulate exactly; sorted stably:
        same-time commands keep their order. Queued in the Simulator's command queue for this
        command path (ticket None; ``schedule``'s carry the caller's)."""
        self._script = sorted(((to_ns(t) / 1e9, a) for t, a in script), key=lambda c: c[0])
        self._queue_script()

    def _queue_script(self) -> None:
        for t, action in self._script:
            self.sim.commands.push(t, action, owner=True)

    # ------------------------------------------------------------------ settings, state
    @property
    def t(self) -> float:
        """Simulation time, s."""
        return self.sim.t

    @property
    def stopped(self) -> bool:
        """True after a SimulationError, until reset()."""
        return self.error is not None

    @property
    def samples_per_message(self) -> int:
        return self.out.samples_per_message

    def set_samples_per_message(self, n: int) -> None:
        """Laser samples per message (>= 1); takes effect from the next message."""
        self.out.set_samples_per_message(n)

    def set_object_state_rate(self, rate_hz: float) -> None:
        """ObjectState/StageState rate (Hz, > 0), rounded to a whole number of samples."""
        self.out.set_object_state_rate(rate_hz)

    @property
    def stride(self) -> int:
        return self.out.stride

    @property
    def object_state_rate(self) -> float:
        """The realised ObjectState rate, Hz."""
        return self.out.object_state_rate

    @property
    def step(self) -> float:
        """The advance grid's step, s."""
        if self._step is not None:
            return self._step
        return advance_step(self.sample_rate, self.sample_rate / self.out.stride)

    @property
    def accepted(self) -> int:
        return self.out.accepted

    @property
    def rejected(self) -> int:
        return self.out.rejected

    @property
    def last_rejection(self) -> str:
        return self.out.last_rejection

    @property
    def samples_out(self) -> int:
        """Samples emitted in laser messages since the last reset."""
        return self.out.samples_out

    def grid_floor(self, t: float) -> float:
        """The last grid time at or before t (s)."""
        return grid_time(grid_index(t, self.step, self.ns_grid), self.step, self.ns_grid)

    def grid_next(self, t: float) -> float:
        """The first grid time strictly after t (s)."""
        return grid_after(t, self.step, self.ns_grid)

    def grid_ceil(self, t: float) -> float:
        """The first grid time at or after t (s)."""
        g = self.grid_floor(t)
        return g if g >= t else self.grid_next(t)

    def sim_status(self) -> SimStatus:
        """The Simulator's status now: counters, outcome, drive setting, stage (SimStatus)."""
        return self.sim.status()

    def health(self) -> Health:
        """Solver counters, wall time since the start, and the pacing (``realtime``)."""
        st = self.sim.status()
        h = Health(st.counters.as_dict(), time.perf_counter() - self.wall0, outcome=st.outcome,
                   steps=st.steps)
        if self.realtime is not None:
            for k, v in self.realtime().items():
                setattr(h, k, v)
        return h

    # ------------------------------------------------------------------ time
    def advance_to(self, t_end: float) -> StepOutput:
        """Advance to t_end (s), applying scripted commands as they fall due; the messages.

        A SimulationError is caught: the stream ends (the partial laser block, an ERROR
        /diagnostics), ``stopped`` is True, ``error`` holds the message; reset() recovers.
        """
        out = StepOutput()
        blocks, self._held = self._held, []
        if self.stopped or self.ended:
            out.samples = self._concat_samples(blocks)
            return out
        sim = self.sim
        try:
            self._apply_due(out, blocks)
            while sim.t < t_end:
                t_next = t_end
                if self.lockstep:
                    t_next = min(t_next, self.grid_next(sim.t))
                s = sim.advance(t_next)  # stops earlier at a command of this command path
                blocks.append(s)
                self._convert(s, out)
                self._apply_due(out, blocks)
        except SimulationError as exc:
            # Samples of the failed call are lost inside advance(); the stream restarts at reset.
            self.error = str(exc)
            out.error, out.exception = self.error, exc
            out.messages.extend(self.out.finish(sim.t, self.health(), DIAG_ERROR, self.error))
            self.ended = True
        out.samples = self._concat_samples(blocks)
        out.messages.sort(key=lambda m: m[2])
        out.t = sim.t
        if self.shape_x is not None:
            out.shape = sim.shape_record(self.shape_x)
        return out

    @staticmethod
    def _concat_samples(blocks: list) -> Samples:
        """One step's Samples blocks as one (a planar session keeps its planar columns)."""
        return Samples.concat(blocks)

    def _convert(self, s: Samples, out: StepOutput) -> None:
        if len(s):
            out.messages.extend(self.out.samples(s, self.health))
        self._apply_time_rejections(s.events, out.messages, out.rejections)

    def _apply_time_rejections(self, events, messages: list, rejections: list) -> None:
        """A target checked when applied (e.g. an instantaneous move into the sphere)."""
        for ev in events:
            if ev.kind == "rejected":
                text = rejection_text(ev.detail.get("topic", "stage/approach"), ev.t,
                                      message_field_text(ev.detail.get("reason", "")))
                rejections.append(text)
                messages.extend(self.out.rejection(ev.t, text, self.health))

    def _apply_due(self, out: StepOutput, blocks: list) -> None:
        """Scripted and scheduled commands due now, through the command path."""
        queue = self.sim.commands
        pending = queue.entries
        while pending and pending[0].t <= self.sim.t:
            due = pending[0]
            if not due.owner:  # the Simulator's own, due now (a zero_laser): it goes first
                s = self.sim.advance(self.sim.t)
                blocks.append(s)
                self._convert(s, out)
                continue
            queue.pop()
            action, ticket = due.action, due.ticket
            if isinstance(action, Flush):
                out.messages.extend(self.flush())
                continue
            if isinstance(action, SetParameter):
                if action.name == "laser.samples_per_message":
                    self.set_samples_per_message(int(action.value))
                elif action.name == "object_state.rate_hz":
                    self.set_object_state_rate(float(action.value))
                continue
            if isinstance(action, Boundary):
                continue
            if isinstance(action, ZeroLaser):  # a recorded zero_laser service call
                self.sim.submit(action)
                self._held.append(self.sim.advance(self.sim.t))
                blocks.extend(self._held)
                self._held = []
                continue
            res = self.command(action)
            out.messages.extend(res.messages)
            if not res.accepted:
                out.rejections.append(res.text)
            if ticket is None:
                out.scripted.append(res)
            else:
                out.applied.append((ticket, res))
            blocks.extend(self._held)
            self._held = []

    def schedule(self, t: float | None, action, ticket) -> float:
        """Queue a received command for the command path at simulation time t (s), the way the
        scene's scripted commands go: t is snapped to whole ns; None, or a time not after now,
        means now (the start of the next advance). Commands of one time keep the order they
        were scheduled in. ``ticket`` (not None) comes back with the result in
        ``StepOutput.applied``. Returns the time it is queued for; ``pending`` counts them."""
        now = self.sim.t
        te = now if t is None else max(to_ns(t) / 1e9, now)
        self.sim.commands.push(te, action, ticket, owner=True)
        return te

    @property
    def pending(self) -> int:
        """Scheduled received commands that have not gone through the command path yet."""
        return self.sim.commands.n_tickets

    def pending_tickets(self) -> list:
        """The tickets of the scheduled commands still waiting, in queue order."""
        return self.sim.commands.tickets()

    def next_command_time(self) -> float:
        """Simulation time (s) of the next queued command (scripted or scheduled); inf if none."""
        return self.sim.commands.next_time(owner=True)

    def flush(self) -> list:
        """The buffered partial laser block (pause, reset), or nothing."""
        return [] if self.ended else self.out.flush()

    def finish(self, level: int = DIAG_OK, message: str = "finished") -> list:
        """End of the stream: the partial laser block and the final /diagnostics (nothing if a
        simulation error already ended it)."""
        if self.ended:
            return []
        self.ended = True
        return self.out.finish(self.sim.t, self.health(), level, message)

    def diagnostics(self, report: bool = True) -> tuple[str, dict, int]:
        """/diagnostics now (report=False: a live-only status, see Outputs.diagnostics)."""
        level, text = (DIAG_ERROR, self.error) if self.stopped else (DIAG_OK, "healthy")
        return self.out.diagnostics(self.sim.t, self.health(), level, text, report)

    def reset(self) -> list:
        """Back to the scene's initial state (t = 0); returns the flushed partial laser block."""
        flushed = self.flush()
        self.sim.reset()
        self._queue_script()
        self.out.reset_stream()
        self._held = []
        self.error = None
        self.ended = False
        return flushed

    # ------------------------------------------------------------------ commands
    def _problem(self, action) -> str | None:
        """Why ``action`` may not be applied now (message field names), or None."""
        if self.stopped:
            return "the simulation stopped after an error (call reset)"
        if isinstance(action, StopStage):
            return None  # always possible: brake from wherever the stage is
        if isinstance(action, (SupportMove, StopSupport)):
            return ("this scene has no support finger (y-only: one finger above the sphere); "
                    "support/stage/* needs a planar scene with [support], e.g. pick_and_place")
        if isinstance(action, DriveCommand) and getattr(action, "direction", "y") not in ("y", ""):
            return (f"direction = {action.direction!r}: this scene is y-only (one finger, "
                    "motion in y): its drive is up-down, 'y'; 'z' (left-right) needs a planar "
                    "scene ([plane], e.g. pick_and_place)")
        why = limit_problem(self.sim, action, action)
        if why is not None:
            return why
        if isinstance(action, ApproachCommand):
            # The travel as the Simulator checks it when applying (relative: from here).
            pos = self.sim.stage.state(self.sim.t)[0]
            return self.sim.stage.check_target(
                resolve_target(pos, (action.x, action.y, action.z), action.relative))
        return None

    def _fields(self, action) -> tuple[str, dict]:
        t = self.sim.t
        if isinstance(action, DriveCommand):
            return DRIVE, drive_fields(t, action.amplitude, action.frequency, action.phase,
                                       action.enabled, getattr(action, "direction", "y"))
        if isinstance(action, StopStage):
            return STOP, {}
        if isinstance(action, StopSupport):
            return SUPPORT_STOP, {}
        if isinstance(action, SupportMove):  # a y-only scene: written as received
            a = action.approach
            target = tuple(0.0 if v is None else v for v in (a.x, a.y, a.z))
            return SUPPORT_APPROACH, approach_fields(t, target, a.max_speed, a.relative)
        pos = self.sim.stage.state(t)[0]
        target = message_target((action.x, action.y, action.z), action.relative, pos)
        return APPROACH, approach_fields(t, target, action.max_speed, action.relative)

    def command(self, action) -> CommandResult:
        """Check ``action`` (DriveCommand | ApproachCommand | StopStage) and apply it now, or
        reject it."""
        if isinstance(action, DriveCommand) and not action.enabled:
            action = drive_off(self.sim.drive)  # the message's other fields are ignored
        topic, fields = self._fields(action)
        name = topic[1:]
        t = self.sim.t
        reason = self._problem(action)
        if reason is not None:
            text = rejection_text(name, t, reason)
            return CommandResult(False, t, text,
                                 self.out.command(topic, fields, t, self.health, text))
        self.sim.submit(action)  # now: the command takes effect when received
        applied = self.sim.advance(self.sim.t)  # applied at once (no time passes)
        self._held.append(applied)
        late = [e for e in applied.events if e.kind == "rejected"]
        if late:  # refused when applied (an instantaneous move into the sphere)
            text = rejection_text(name, t, message_field_text(late[0].detail.get("reason", "")))
            return CommandResult(False, t, text,
                                 self.out.command(topic, fields, t, self.health, text))
        return CommandResult(True, t, f"{name} accepted at t = {t:.9g} s",
                             self.out.command(topic, fields, t, self.health), action,
                             self._until(action, t))

    def _until(self, action, t: float) -> float | None:
        """When the stage an accepted ``action`` moves or stops comes to rest (s; None for a
        drive command)."""
        if isinstance(action, DriveCommand):
            return None
        return max(t, float(self.sim.stage.stop_time()))

    def zero_laser(self) -> CommandResult:
        """Latch the laser's zero reference at the current simulation time (next advance)."""
        if self.stopped:
            return CommandResult(False, self.sim.t, "the simulation stopped after an error "
                                 "(call reset)")
        self.sim.submit(ZeroLaser())
        return CommandResult(True, self.sim.t, f"laser zero latched at t = {self.sim.t:.9g} s")


# ---------------------------------------------------------------------- whole runs
class MemorySink:
    """Collects (topic, fields, t_ns) instead of writing a bag."""

    def __init__(self):
        self.messages: list[tuple[str, dict, int]] = []

    def write_message(self, topic, msg, sim_time_ns, msg_type=None) -> None:
        """Keep the message."""
        self.messages.append((topic, msg, int(sim_time_ns)))


@dataclass
class RunResult:
    """What a recorded run produced: laser trace, events, timings, and the Simulator's status
    and energy report at the end (``status``: t, counters, outcome; ``energy``:
    ``Simulator.energy_report``)."""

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
    status: SimStatus | None = None
    energy: dict = field(default_factory=dict)
    # keep_laser: the run's laser trace in bounded memory (``trace.LaserTrace``: every sample
    # of a short run, an envelope of a long one); ``t``/``laser`` are its ``series()``.
    trace: LaserTrace | None = None
    # Events of the run: ``events`` holds the first MAX_RUN_EVENTS; the counts are exact.
    n_events: int = 0
    event_counts: dict = field(default_factory=dict)

    def add_events(self, events: list[Event]) -> None:
        self.n_events += len(events)
        for e in events:
            self.event_counts[e.kind] = self.event_counts.get(e.kind, 0) + 1
        room = MAX_RUN_EVENTS - len(self.events)
        if room > 0:
            self.events.extend(events[:room])

    @property
    def n_samples(self) -> int:
        """Laser samples of the run (exact; ``len(t)`` is the drawn series')."""
        return self.trace.n if self.trace is not None else len(self.t)


def simulate(scene, commands: list[tuple[float, object]], sink, duration: float | None = None,
             samples_per_message: int = SAMPLES_PER_MESSAGE,
             object_state_rate: float = OBJECT_STATE_RATE, on_chunk=None,
             keep_laser: bool = True, advance_step: float | None = None,
             ns_grid: bool = True, shape_x: np.ndarray | None = None) -> RunResult:
    """Run ``scene`` (its drive/approach script replaced by ``commands``) and write every topic.

    ``simulate_session`` on a lockstep ``SimSession`` (y-only; a planar scene's session is
    ``planar.session.PlanarSession``, ``simulate_planar``): the loop of ``run`` (commands from
    the scene's script), ``resim`` (commands from a bag) and recorded sweeps. advance_step: the
    grid step (s), default one object-state period (``outputs.advance_step``); ns_grid False:
    the grid of older bags. shape_x: positions (m) of the beam shape each step's
    ``out.shape`` holds (rerun).
    """
    ses = SimSession(scene, samples_per_message, object_state_rate, commands=commands,
                     lockstep=True, advance_step=advance_step, ns_grid=ns_grid)
    ses.shape_x = shape_x
    return simulate_session(ses, sink, scene.duration if duration is None else duration,
                            on_chunk, keep_laser)


def simulate_session(ses: SimSession, sink, duration: float, on_chunk=None,
                     keep_laser: bool = True) -> RunResult:
    """A whole recorded run of the lockstep session ``ses`` (a ``SimSession``, y-only or
    planar) from its start to ``duration`` s: the one loop of every recorded run (``run`` of
    either model, ``resim``, recorded sweeps), so all step the simulator identically: on the
    session's grid (boundaries at j·step) and at each command's time, where the command is
    checked, applied and written to its topic. Same scene + same commands + same step ->
    bit-identical outputs on one machine; a node that records steps on the same grid.

    sink.write_message(topic, fields, t_ns) receives messages in time order. on_chunk(out,
    wall) is called after each grid step with its ``StepOutput`` (progress bar, rerun).
    KeyboardInterrupt and SimulationError end the run early; the result says which. The end
    of the stream (the partial laser block, the final /diagnostics) is written last.
    """
    T = float(duration)
    sim = ses.sim
    res = RunResult(np.empty(0), np.empty(0), 0.0)
    # Bounded: every sample of a short run, an envelope of a long one (trace.py); the samples
    # themselves go to the sink chunk by chunk and are not kept.
    trace = LaserTrace(tail_from=0.8 * T) if keep_laser else None
    res.trace = trace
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
            res.add_events(s.events)
            if trace is not None and len(s):
                trace.add(s.t, s.laser)
            if on_chunk is not None:
                on_chunk(out, time.perf_counter() - t0)
            if out.exception is not None:
                res.error = out.exception
                break
            if sim.t >= T or ses.ended:
                break
    except KeyboardInterrupt:
        res.interrupted = True
    wall = time.perf_counter() - t0
    res.cpu = time.thread_time() - c0
    sink_wall = res.sink_wall  # of the loop only, like wall
    res.status, res.energy = sim.status(), sim.energy_report()
    emit(ses.finish(DIAG_WARN, "interrupted") if res.interrupted else ses.finish(DIAG_OK))
    res.sink_wall = sink_wall
    res.wall = wall
    if trace is not None and trace.n:
        res.t, res.laser = trace.series()
    return res


@dataclass
class SamplesRun:
    """What ``run_samples`` produced: the Samples (with their events), the SimulationError
    that ended it early (or None), the wall time (s) of the advances, and the Simulator's
    status and energy report at the end."""

    samples: Samples
    error: SimulationError | None
    wall: float
    status: SimStatus
    energy: dict


def run_samples(scene: Scene, duration: float, stops=()) -> SamplesRun:
    """The Simulator alone (no command path, no messages; the scene's script applied by the
    Simulator itself), advanced to each of ``stops`` (s, in order, before ``duration``) and to
    duration (s). A stop at a segment boundary (a command's time) leaves the result as one
    call's; a failure after it keeps the samples before it."""
    sim = Simulator(scene)
    blocks = []
    err = None
    t0 = time.perf_counter()
    try:
        for t in (*[t for t in stops if 0 < t < duration], duration):
            blocks.append(sim.advance(t))
    except SimulationError as e:
        err = e
    wall = time.perf_counter() - t0
    return SamplesRun(Samples.concat(blocks), err, wall, sim.status(), sim.energy_report())
