"""The ROS-free core of the node: a ``SimSession`` plus what the node's pacing and its
subscriptions need. No rclpy here: everything worth testing runs without DDS.

The messages themselves come from ``micro_osc_sim.outputs`` (the one conversion, shared with
``run``, ``resim`` and sweeps) through ``micro_osc_sim.session.SimSession``: ``advance_to``
returns them as (bag topic, fields, log time ns); the node only turns the fields into rclpy
messages (``ros/convert.py``) and publishes them. The scene's scripted commands run through
the same command path as received ones and are written to their topics when they take effect.

Commands arrive as message field values; they are validated by the Simulator itself
(``Simulator.validate`` -> ``limits.check_command``, the single source of the limits) plus the
stage travel check, and a rejection changes nothing and returns one line naming the message
field, the value and the limit. Accepted commands take effect at the current simulation time.
What the bridge reports about the simulation (drive setting, stage motion) comes from the
session's ``sim_status()`` record, never from the Simulator itself.

``lockstep`` (the node sets it when it records): the simulation also stops at every grid time
of ``run`` (one object-state period), so that the bag re-simulates bit for bit; otherwise a
tick advances in one call (faster; the trajectory agrees to the integrator's tolerance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from micro_osc_sim.commands import StopSupport, SupportMove, drive_off
from micro_osc_sim.outputs import (
    ABORTED,
    ACCEPTED,
    APPLIED,
    COMMAND_STATUS,
    DONE,
    DRIVE_STATE,
    REJECTED,
    command_status_fields,
    drive_fields,
    message_field_text,
    rejection_text,
    to_ns,
)
from micro_osc_sim.scene.schema import ApproachCommand, DriveCommand, Scene
from micro_osc_sim.session import MAX_PENDING, CommandResult, SimSession, StepOutput
from micro_osc_sim.simulator import StopStage

__all__ = ["MIN_CHUNK", "STAGES", "SUPPORT", "CommandResult", "SimBridge", "StepOutput", "Ticket",
           "message_field_text", "seconds_to_ns", "drive_command_from_fields",
           "approach_command_from_fields", "stage_prefix"]

# The stages the node moves, by the prefix of their topics: "" the pushing finger's
# (stage/approach, stage/stop, stage/move, stage/state), SUPPORT the support finger's
# (support/stage/..., planar scenes; a y-only scene rejects its commands).
SUPPORT = "support/"
STAGES = ("", SUPPORT)

# Smallest simulation step of one as-fast-as-possible tick (s): below this the per-call
# overhead of advance() and the executor would dominate.
MIN_CHUNK = 1e-4


def seconds_to_ns(t: float) -> int:
    """Simulation time t (s) as integer nanoseconds (rounded), for header stamps."""
    return to_ns(t)


def drive_command_from_fields(amplitude_v: float, frequency_hz: float, phase_rad: float,
                              enabled: bool, current: tuple, direction: str = "y"
                              ) -> DriveCommand:
    """The DriveCommand a DriveVoltage message means (not validated).

    With enabled = false the message's other fields are ignored (DriveVoltage.msg): the drive
    keeps ``current`` = (amplitude V, frequency Hz, phase rad, enabled) and only switches off.
    direction: the message's ("y" up-down, "z" left-right; empty = "y"), not checked here.
    """
    if not enabled:
        return drive_off(current)
    return DriveCommand.model_construct(amplitude=float(amplitude_v), frequency=float(frequency_hz),
                                        phase=float(phase_rad), enabled=True,
                                        direction=str(direction or "y"))


def approach_command_from_fields(x: float, y: float, z: float, max_speed: float,
                                 relative: bool) -> ApproachCommand:
    """The ApproachCommand a StageApproach means (target m, max_speed m/s); not validated."""
    return ApproachCommand.model_construct(x=float(x), y=float(y), z=float(z),
                                           max_speed=float(max_speed), relative=bool(relative))


def stage_prefix(topic: str) -> str:
    """The stage (STAGES) of a stage topic's relative name: 'support/stage/move' -> SUPPORT,
    'stage/stop' -> ''."""
    return SUPPORT if topic.startswith(SUPPORT) else ""


@dataclass
class Ticket:
    """A received command on its way: node-assigned sequence, topic (relative name), header
    stamp as received (ns), and the simulation time it took effect (s, NaN before)."""

    sequence: int
    topic: str
    stamp_ns: int
    applied_time: float = math.nan
    # What became of it (exactly one terminal status): DONE (a drive setting in force, a
    # stage move or stop arrived: time s), ABORTED (a stage move cut short by a later stage
    # command: its sequence, 0 for a reset or the scene's script), rejected (the reason).
    done_time: float | None = None
    superseded_by: int | None = None
    rejected: str | None = None
    # A stage move or stop: when the stage comes to rest (s), from when it was applied.
    until: float | None = None
    # Who sent it: 'GID:N' (publisher gid, its publication number; ros.dds.origin_text),
    # echoed in the frame_id of each of its statuses; "" when not known (stage/move goals).
    origin: str = ""


class SimBridge(SimSession):
    """A SimSession for the node: pacing helpers and commands from message fields.

    samples_per_message: laser samples per LaserDisplacement message (>= 1).
    object_state_rate_hz: rate of ObjectState/StageState/Clock (Hz); realised as every
    ``stride = max(1, round(sample_rate / rate))`` samples (sample_rate / stride Hz).
    """

    def __init__(self, scene: Scene, samples_per_message: int = 100,
                 object_state_rate_hz: float = 1000.0, lockstep: bool = False):
        super().__init__(scene, samples_per_message, object_state_rate_hz, lockstep=lockstep)
        self._init_feedback()

    def next_block_end(self, n_blocks: int = 1) -> float:
        """Simulation time (s) of the last sample of the n_blocks-th next full laser message.

        Advancing exactly there leaves no partial block (as-fast-as-possible mode); the step is
        at least MIN_CHUNK so per-call overheads stay small. With lockstep: the grid time at or
        after it.
        """
        o = self.out
        k_end = o.k_next - o.n_buffered + max(1, n_blocks) * o.samples_per_message - 1
        t_end = max(k_end, o.k_next) * self.sample_period
        if t_end - self.t < MIN_CHUNK:
            t_end = self.t + MIN_CHUNK
        return self.grid_ceil(t_end) if self.lockstep else t_end

    def drive(self, amplitude_v: float, frequency_hz: float, phase_rad: float = 0.0,
              enabled: bool = True) -> CommandResult:
        """A DriveVoltage (V, Hz, rad): validate and apply at the current simulation time."""
        return self.command(drive_command_from_fields(amplitude_v, frequency_hz, phase_rad,
                                                      enabled, self.sim_status().drive))

    def approach(self, x: float, y: float, z: float, max_speed: float,
                 relative: bool = False) -> CommandResult:
        """A StageApproach (target m, max_speed m/s, +inf = jump): validate and apply now."""
        return self.command(approach_command_from_fields(x, y, z, max_speed, relative))

    # ------------------------------------------------------------------ command feedback
    def _init_feedback(self) -> None:
        self.sequence = 0  # of the last received command
        self.dropped = 0  # commands lost: refused with a full queue, or lost by DDS
        self._move: Ticket | None = None  # the stage move or stop whose arrival is awaited
        self.max_pending = MAX_PENDING

    def status(self, ticket: Ticket, status: int, t: float, reason: str = "") -> tuple:
        """A /command_status message (bag topic, fields, log time ns) at t (s)."""
        return (COMMAND_STATUS, command_status_fields(t, ticket.sequence, ticket.topic,
                                                      ticket.stamp_ns, status, reason,
                                                      ticket.applied_time, ticket.origin),
                to_ns(t))

    def lost(self, topic: str, origin: str, n: int, reason: str) -> tuple:
        """Commands that never reached the node (a gap in one publisher's numbers): counted
        in ``dropped``; their one status, REJECTED with ``reason``, sequence 0 (never
        received), frame_id ``origin`` ('GID:FIRST-LAST')."""
        self.dropped += n
        t = self.t
        return (COMMAND_STATUS, command_status_fields(t, 0, topic, 0, REJECTED, reason,
                                                      math.nan, origin), to_ns(t))

    def drive_state(self, t: float | None = None) -> tuple:
        """A /drive/state message: the drive setting in force (stamp: t s, default now)."""
        st = self.sim_status()
        a, f, p, on = st.drive
        t = st.t if t is None else t
        return (DRIVE_STATE, drive_fields(t, a, f, p, on), to_ns(t))

    def receive(self, topic: str, stamp_ns: int, action,
                origin: str = "") -> tuple[Ticket, list, str | None]:
        """A received command (relative topic name, header stamp ns, the action it means;
        origin: its publisher and number, echoed in every status, see ``Ticket.origin``).

        Checked now: rejected (recorded on its topic with a /diagnostics, as before, and a
        REJECTED status) or scheduled for max(stamp, now) through the scripted commands' path
        (an ACCEPTED status). Returns (ticket, messages, rejection line or None).
        """
        self.sequence += 1
        ticket = Ticket(self.sequence, topic, int(stamp_ns), origin=origin)
        t = self.t
        reason = self._problem(action)
        if reason is None and self.pending >= self.max_pending:
            self.dropped += 1
            reason = (f"command queue full: {self.pending} commands waiting (limit "
                      f"{self.max_pending}); command dropped")
        if reason is not None:
            text = rejection_text(topic, t, reason)
            btopic, fields = self._fields(action)
            msgs = self.out.command(btopic, fields, t, self.health, text)
            msgs.append(self.status(ticket, REJECTED, t, reason))
            ticket.rejected = reason
            return ticket, msgs, text
        self.schedule(stamp_ns / 1e9 if stamp_ns > 0 else None, action, ticket)
        return ticket, [self.status(ticket, ACCEPTED, t)], None

    def feedback(self, out: StepOutput) -> list:
        """The statuses (and /drive/state) for what one advance_to applied, in time order.

        The state machine (docs/ros_node.md "Command status"): ACCEPTED (or REJECTED) on
        receipt; APPLIED when it takes effect (or REJECTED then); then exactly one terminal
        status: a drive command DONE at once (the setting is in force); a stage move or stop
        DONE when the stage is at rest, or ABORTED when a later stage command (stop, move,
        the scene's script, a reset) takes over first (reason names the superseding one).
        Appended to ``out.messages`` and returned."""
        msgs, drive_t = [], None
        events = [(res.t, 0, ticket, res) for ticket, res in out.applied]
        events += [(res.t, 1, None, res) for res in out.scripted]
        for _t, _, ticket, res in sorted(events, key=lambda e: (e[0], e[1])):
            if ticket is None:  # the scene's scripted command
                if res.accepted and isinstance(res.action, DriveCommand):
                    drive_t = res.t if drive_t is None else max(drive_t, res.t)
                elif res.accepted:
                    msgs.extend(self._supersede(res.t, 0, "the scene's scripted "
                                                f"stage/approach at t = {res.t:.9g} s"))
                continue
            if not res.accepted:
                reason = res.text.split(": ", 1)[-1].removesuffix("; simulation unchanged")
                ticket.rejected = reason
                msgs.append(self.status(ticket, REJECTED, res.t, reason))
                continue
            ticket.applied_time = res.t
            msgs.append(self.status(ticket, APPLIED, res.t))
            if isinstance(res.action, DriveCommand):
                drive_t = res.t
                ticket.done_time = res.t
                msgs.append(self.status(ticket, DONE, res.t))
            else:
                msgs.extend(self._supersede(res.t, ticket.sequence,
                                            f"{ticket.topic} #{ticket.sequence}"))
                ticket.until = res.until
                self._move = ticket
        if drive_t is not None:
            msgs.append(self.drive_state(drive_t))
        mv = self._move
        st = self.sim_status() if mv is not None else None
        if mv is not None and not st.stage_moving:
            t_done = max(mv.applied_time, st.stage_stop_time)
            msgs.append(self.status(mv, DONE, t_done))
            mv.done_time = t_done
            self._move = None
        msgs.sort(key=lambda m: m[2])  # stable
        out.messages.extend(msgs)
        return msgs

    def _supersede(self, t: float, by: int, what: str) -> list:
        """The awaited stage move/stop ends as a later stage command takes effect at t (s):
        DONE if it had arrived by then, else ABORTED naming ``what`` (sequence ``by``)."""
        mv, self._move = self._move, None
        if mv is None:
            return []
        if mv.until is not None and mv.until <= t:
            mv.done_time = max(mv.applied_time, mv.until)
            return [self.status(mv, DONE, mv.done_time)]
        mv.superseded_by = by
        return [self.status(mv, ABORTED, t, f"superseded by {what}")]

    def cancel_pending(self, why: str) -> list:
        """Before a reset: REJECTED for every scheduled command still waiting, ABORTED for the
        stage move in progress."""
        t = self.t
        msgs = []
        for tk in self.pending_tickets():
            tk.rejected = why
            msgs.append(self.status(tk, REJECTED, t, why))
        msgs.extend(self._supersede(t, 0, "the reset service"))
        return msgs

    # ------------------------------------------------------------------ the stages (STAGES)
    def move(self, prefix: str, x: float, y: float, z: float, max_speed: float,
             relative: bool):
        """The action a PREFIXstage/approach message or a PREFIXstage/move goal means (target
        m, max_speed m/s; not validated): an ApproachCommand of the pushing finger's stage
        (prefix ""), a SupportMove of the support finger's (SUPPORT)."""
        a = approach_command_from_fields(x, y, z, max_speed, relative)
        return SupportMove(a) if prefix == SUPPORT else a

    def stop(self, prefix: str = "") -> StopStage | StopSupport:
        """The action a PREFIXstage/stop message (or a cancelled PREFIXstage/move) means."""
        return StopSupport() if prefix == SUPPORT else StopStage()

    def stage_position(self, prefix: str = "") -> tuple:
        """(x, y, z) m of the stage under ``prefix`` now; NaN for the support finger's in a
        y-only scene (it has none)."""
        if prefix == SUPPORT:
            return (math.nan,) * 3
        return self.sim_status().stage_position
