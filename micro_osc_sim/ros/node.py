"""The rclpy node: converts messages and calls the ROS-free core (``bridge.SimBridge``).

Topics, services and parameters are those of INTERFACES.md (docs/ros_node.md). Simulation time
is the node's: every header stamp and /clock carry it. Timers run on the steady wall clock, so
``use_sim_time`` cannot make the node wait on its own /clock.

Each tick of the stepping timer advances the simulation by a bounded chunk (one laser message,
at least bridge.MIN_CHUNK s) and publishes what fell due; commands and service calls are served
between ticks and take effect at the simulation time at which they are received.

Every message comes from ``micro_osc_sim.outputs`` (via the bridge), the conversion ``run``
uses too; this module only turns the field dicts into what it publishes and records: CDR
bytes for the fixed-layout types (``record.cdr``, the encoder of run's bags: one encoding, no
rclpy message objects), rclpy messages for the others (``ros/convert.py``).
"""

from __future__ import annotations

import math
import os
import signal
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from micro_osc_sim_msgs.action import MoveStage
from micro_osc_sim_msgs.msg import (
    CommandStatus,
    DriveVoltage,
    LaserDisplacement,
    ObjectState,
    StageApproach,
    StageState,
)
from micro_osc_sim_msgs.srv import Step
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.action import ActionServer, CancelResponse
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Empty
from std_srvs.srv import SetBool, Trigger

from micro_osc_sim.outputs import (
    APPROACH,
    CLOCK,
    COMMAND_STATUS,
    DIAG_OK,
    DIAG_WARN,
    DIAGNOSTICS,
    DRIVE,
    DRIVE_STATE,
    LASER,
    OBJECT,
    STAGE,
    STOP,
    SUPPORT_APPROACH,
    SUPPORT_STAGE,
    SUPPORT_STOP,
    to_ns,
)
from micro_osc_sim.record import cdr
from micro_osc_sim.record.msgdefs import TOPICS
from micro_osc_sim.ros import convert
from micro_osc_sim.ros.bridge import (
    MIN_CHUNK,
    STAGES,
    StepOutput,
    drive_command_from_fields,
    stage_prefix,
)
from micro_osc_sim.ros.dds import gid_hex, origin_text
from micro_osc_sim.ros.pacing import Pacer
from micro_osc_sim.ros.planar_bridge import make_bridge
from micro_osc_sim.ros.qos import (
    CLOCK_QOS,
    COMMAND_STATUS_QOS,
    COMMAND_SUB_QOS,
    DIAGNOSTICS_QOS,
    DRIVE_STATE_QOS,
    LASER_QOS,
    STATE_QOS,
)
from micro_osc_sim.scene.load import load_scene

NODE_MIN_SAMPLE_RATE = 1.0  # Hz: the node's laser.sample_rate_hz starts here
DIAGNOSTICS_PERIOD = 1.0  # s of wall time between live-only /diagnostics heartbeats
CHUNK_WALL = 0.02  # s: wall time one tick may spend in advance()
# Most laser messages one as-fast-as-possible tick produces (a subscriber on the node's own
# single-threaded executor takes one message per wait cycle).
MAX_BLOCKS_PER_TICK = 20
RERUN_MODES = ("off", "save", "spawn", "connect")
# Publishers whose last command number the node remembers (per topic, least recently heard
# from forgotten first): bounded, so that many short-lived senders cannot grow the node.
MAX_PUBLISHERS = 10_000
RECORDING_FAILED = 4  # exit status when the recording failed (as `run`'s)
# The command subscriptions' relative names, in the order of SimNode._command_subs.
COMMAND_NAMES = ("drive_voltage", "stage/approach", "stage/stop", "support/stage/approach",
                 "support/stage/stop")


def _float_range(lo: float, hi: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]


class SimNode(Node):
    """The micro_osc_sim ROS 2 node (see the module docstring and docs/ros_node.md).

    scene: built-in name or TOML file (the ``scene`` parameter's default; ``-p scene:=``
    overrides it); overrides: ``dotted.key=value`` scene overrides (``--set``).
    """

    def __init__(self, scene: str = "lab", overrides: list[str] | tuple = (), *,
                 node_name: str = "micro_osc_sim", **node_kw):
        super().__init__(node_name, **node_kw)
        # Hook for the MCAP recorder (micro_osc_sim.record): when ``record.path`` is set, the
        # recorder's owner assigns an object with write_message(topic, msg, sim_time_ns); every
        # published and received message goes through _record().
        self.recorder = None
        self._overrides = list(overrides)
        self._declare_parameters(scene)
        if not self.get_parameter("scene_script").value:
            from micro_osc_sim.session import scene_without_topic_commands

            self._scene = scene_without_topic_commands(self._scene)
        self.bridge = make_bridge(
            self._scene,
            samples_per_message=self.get_parameter("laser.samples_per_message").value,
            object_state_rate_hz=self.get_parameter("object_state.rate_hz").value)
        self._open_sinks()
        # Recording: step on run's grid, so that the bag re-simulates bit for bit (resim).
        self.bridge.lockstep = self.recorder is not None
        self.bridge.realtime = self._realtime_health
        self.bridge.out.name = self.get_fully_qualified_name()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.pacer = Pacer(self.get_parameter("real_time_factor").value)
        self._paused = bool(self.get_parameter("start_paused").value)
        # Whole ns, the stamp resolution: the time the node pauses at is the one its bag shows.
        self._pause_at = to_ns(float(self.get_parameter("pause_at_time").value)) / 1e9
        self._speed = 0.0  # measured simulated s per wall s of advance()

        self.pub_laser = self.create_publisher(LaserDisplacement, "laser/displacement", LASER_QOS)
        self.pub_object = self.create_publisher(ObjectState, "object/state", STATE_QOS)
        self.pub_stage = self.create_publisher(StageState, "stage/state", STATE_QOS)
        # The support finger's stage (planar scenes; a y-only scene publishes nothing here
        # and rejects its commands, naming the topic).
        self.pub_support_stage = self.create_publisher(StageState, "support/stage/state",
                                                       STATE_QOS)
        self.pub_clock = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.pub_status = self.create_publisher(CommandStatus, "command_status",
                                                COMMAND_STATUS_QOS)
        self.pub_drive_state = self.create_publisher(DriveVoltage, "drive/state",
                                                     DRIVE_STATE_QOS)
        # Commands: every callback only queues the message with its DDS reception time; the
        # queue is drained (every command subscription emptied, then all applied in arrival
        # order) at once and before each simulation step (_drain).
        self._inbox: list = []
        self._arrivals = 0
        self._last_seq: dict = {}  # (topic, publisher gid hex) -> last publication number
        self.sub_drive = self._command_subscription(DriveVoltage, "drive_voltage")
        self.sub_approach = self._command_subscription(StageApproach, "stage/approach")
        self.sub_stop = self._command_subscription(Empty, "stage/stop")
        self.sub_support_approach = self._command_subscription(StageApproach,
                                                               "support/stage/approach")
        self.sub_support_stop = self._command_subscription(Empty, "support/stage/stop")
        self._command_subs = (self.sub_drive, self.sub_approach, self.sub_stop,
                              self.sub_support_approach, self.sub_support_stop)
        # Bag topic -> (publisher, fields -> message, topic name, type); command topics are
        # recorded only. The fixed-layout types are encoded once, by the encoder of run's bags
        # (record.cdr): the node publishes those CDR bytes and records the very same bytes.
        self._outputs = {
            topic: (pub, to_msg, pub.topic_name, TOPICS[topic]) for topic, pub, to_msg in (
                (LASER, self.pub_laser, cdr.encode_laser),
                (OBJECT, self.pub_object, cdr.encode_object_state),
                (STAGE, self.pub_stage, cdr.encode_stage_state),
                (SUPPORT_STAGE, self.pub_support_stage, cdr.encode_stage_state),
                (CLOCK, self.pub_clock, cdr.encode_clock),
                (DIAGNOSTICS, self.pub_diag, convert.diagnostics_msg),
                (COMMAND_STATUS, self.pub_status, convert.command_status_msg),
                (DRIVE_STATE, self.pub_drive_state, cdr.encode_drive))}
        # Messages published per output topic (fully qualified name) since the node started:
        # equal to the DDS publication sequence number of the last one, which a subscriber
        # sees in its MessageInfo. The step service reports what it published by these
        # counts, so a lockstep client knows when it has every output (SimClient.step).
        self.published = {name: 0 for _, _, name, _ in self._outputs.values()}
        self._command_topics = {DRIVE: self.sub_drive.topic_name,
                                APPROACH: self.sub_approach.topic_name,
                                STOP: self.sub_stop.topic_name,
                                SUPPORT_APPROACH: self.sub_support_approach.topic_name,
                                SUPPORT_STOP: self.sub_support_stop.topic_name}
        self.create_service(Trigger, "reset", self._srv_reset)
        self.create_service(Trigger, "zero_laser", self._srv_zero_laser)
        self.create_service(SetBool, "pause", self._srv_pause)
        self.create_service(Step, "step", self._srv_step)
        # PREFIXstage/move for each stage (bridge.STAGES: stage/move, support/stage/move): a
        # PREFIXstage/approach as an action (feedback: position; cancel = PREFIXstage/stop).
        # support/stage/move exists in every scene; a y-only scene rejects its goals as it
        # rejects the support/stage/* messages ("this scene has no support finger ...").
        self._action_waiters: list[Future] = []
        self._cancel_stops: dict = {}  # goal id -> the stop ticket its cancel made
        self._move_servers = {prefix: self._move_server(prefix) for prefix in STAGES}
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._emit([self.bridge.drive_state()])  # latched: the setting in force from the start
        self._step_timer = self.create_timer(self._tick_period(), self._tick, clock=self._steady)
        self.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics, clock=self._steady)
        sc = self._scene
        self.get_logger().info(
            f"scene {sc.name}: laser {self.bridge.sample_rate:g} Hz, "
            f"{self.bridge.samples_per_message} samples/message, object/state "
            f"{self.bridge.object_state_rate:g} Hz, real_time_factor {self.pacer.rtf:g}"
            f"{' (as fast as possible)' if self.pacer.rtf == 0 else ''}"
            f"{', paused' if self._paused else ''}")

    # ------------------------------------------------------------------ sinks
    def _open_sinks(self) -> None:
        """The MCAP recorder (``record.path``) and the rerun sink (``rerun.mode``/``rerun.path``).

        A recording that cannot be opened stops the node before it starts (InputError: one
        line, exit 2 — a lab asked to record must not run an experiment it loses); the rerun
        viewer is optional: reported in one line, and the node runs without it.
        """
        self.rr_log = None
        self._resets = 0  # resets while recording: each continues in a new file
        # A recording that failed while the node ran (full disk, file-size limit): the
        # reason (naming the file and what is on disk); the node runs on without recording
        # and exits 4 at shutdown (docs/ros_node.md "Recording").
        self.recording_error: str | None = None
        self._recording_path = ""
        self._record_path = str(self.get_parameter("record.path").value)
        mode = str(self.get_parameter("rerun.mode").value)
        arg = str(self.get_parameter("rerun.path").value) or None
        self._rr_tmp = self._rr_path = None
        if mode == "save":  # refused before anything is written
            self._check_rerun_save(arg)
        if self._record_path:
            self._open_recorder(self._record_path, required=True)
        if mode != "off":
            from micro_osc_sim.record.rerun_log import make_logger

            if mode == "save":
                arg = self._rerun_save_target(arg)
                if arg is None:
                    return
            try:
                # A planar scene: the plane view (PlanarRerunLogger), no beam shape.
                self.rr_log = make_logger(mode, arg, self._scene)
            except Exception as e:  # noqa: BLE001 - a viewer problem must not stop the node
                self.get_logger().error(f"rerun.mode {mode}: {e}; running without rerun")
                self._discard_rerun_tmp()
            else:  # each step then returns the beam's shape for the viewer
                self.bridge.shape_x = self.rr_log.shape_x

    def _check_rerun_save(self, path: str | None) -> None:
        """rerun.mode save: the rule of ``run --rerun save:`` (files.py). An existing file or
        symlink at rerun.path, a directory, no path, or the recording's own file stops the
        node before it starts (InputError: one line, exit 2; the node has no force
        parameter)."""
        from pathlib import Path

        from micro_osc_sim.errors import InputError
        from micro_osc_sim.files import refuse
        from micro_osc_sim.record.recorder import partial_path

        if not path:
            raise InputError("rerun.mode save needs rerun.path (the .rrd file to write)")
        p = Path(path)
        if self._record_path and p.resolve() in {Path(self._record_path).resolve(),
                                                partial_path(self._record_path).resolve()}:
            raise InputError(f"rerun.path = {path}: the same file as record.path")
        if p.is_dir() and not p.is_symlink():
            raise InputError(f"rerun.path = {path}: is a directory; give a file (.rrd)")
        refuse(p, None, "rerun.path =")

    def _rerun_save_target(self, path: str) -> str | None:
        """The fresh temporary name beside rerun.path the .rrd is written to, renamed to
        rerun.path only when complete (close_sinks), never over anything that appeared
        meanwhile; None (logged, the node runs without rerun) if it cannot be created."""
        from pathlib import Path

        from micro_osc_sim.files import temp_beside

        p = Path(path)
        try:
            fd, tmp = temp_beside(p, "partial")
        except OSError as e:
            self.get_logger().error(f"rerun.path = {path}: cannot write beside it: "
                                    f"{e.strerror or e}; running without rerun")
            return None
        os.close(fd)
        self._rr_tmp, self._rr_path = tmp, p
        return str(tmp)

    def _discard_rerun_tmp(self) -> None:
        if self._rr_tmp is not None:
            try:
                os.unlink(self._rr_tmp)
            except OSError:
                pass
            self._rr_tmp = None

    def _publish_rerun(self) -> None:
        """The finished .rrd to rerun.path (never over a file that appeared meanwhile)."""
        from micro_osc_sim.errors import InputError
        from micro_osc_sim.files import publish

        tmp, self._rr_tmp = self._rr_tmp, None
        if tmp is None:
            return
        try:
            publish(tmp, self._rr_path, force=False)
        except InputError as e:  # appeared meanwhile, or a write failure (OutputError)
            self.get_logger().error(f"rerun.path: {e} (the recording is at {tmp})")
        else:
            self.get_logger().info(f"rerun recording written to {self._rr_path}")

    def _open_recorder(self, path: str, required: bool = False) -> None:
        from micro_osc_sim.record.msgdefs import TOPICS
        from micro_osc_sim.record.recorder import BagRecorder, recording_metadata

        md = recording_metadata(self._scene, "micro-osc-sim node", {
            "samples_per_message": self.get_parameter("laser.samples_per_message").value,
            "object_state_rate_hz": repr(float(
                self.get_parameter("object_state.rate_hz").value)),
            "advance_step_s": repr(self.bridge.step), "advance_grid": "ns",
            "scripted_commands": "on_topics",
            # The partial laser block is flushed at each of these service calls (resim does
            # the same).
            "laser_flush": "pause step"})
        self.recorder = BagRecorder(path, md, topics=TOPICS, quiet=required, force_flag=None)
        if self.recorder.error is not None:
            err = self.recorder.error
            self.recorder = None
            if required:
                from micro_osc_sim.errors import InputError

                raise InputError(f"record.path = {path}: {err}; the node does not start "
                                 "without the recording it was asked for")
            self.get_logger().error(f"record.path: {err}; not recording")
        else:
            self.get_logger().info(f"recording to {path}")

    def _reset_path(self) -> str:
        """The file the recording continues in after the n-th reset: NAME.reset<n>.mcap."""
        from pathlib import Path

        p = Path(self._record_path)
        return str(p.with_name(f"{p.stem}.reset{self._resets}{p.suffix or '.mcap'}"))

    def _record_service(self, call: str) -> None:
        """Record a service call (reset, zero_laser, pause true|false, step DT) on the bag-only
        topic service_calls at the simulation time it took effect (resim replays them)."""
        if self.recorder is not None:
            ns = self.get_namespace().rstrip("/")
            self._record(f"{ns}/service_calls", {"data": call}, to_ns(self.bridge.t))

    def close_sinks(self) -> None:
        """End the stream (partial laser block, final /diagnostics), finish the bag and the
        rerun stream (called on shutdown)."""
        if self.recorder is not None:
            self._emit(self.bridge.finish(), at_shutdown=True)
        if self.recorder is not None:
            rec = self.recorder
            rec.close()
            self.recorder = None
            if not rec.finished and self.recording_error is None:
                self._recording_path = str(rec.path)
                self.recording_error = (f"{rec.error or 'the bag could not be finished'}; "
                                        f"on disk: {rec.on_disk()}")
                self.get_logger().error(f"recording failed at shutdown: "
                                        f"{self.recording_error}")
        if self.rr_log is not None:
            self.rr_log.close()
            self.rr_log = None
            self._publish_rerun()

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self, scene: str) -> None:
        d = self.declare_parameter
        d("scene", scene, ParameterDescriptor(
            description="built-in scene name (lab, paper_5v, paper_10v, paper_20v, free_beam) or "
            "TOML file", read_only=True))
        self._scene = load_scene(self.get_parameter("scene").value, self._overrides)
        if not self._scene.laser.sample_rate >= NODE_MIN_SAMPLE_RATE:
            # The scene allows any rate > 0; the node's parameter (below) starts at 1 Hz, and
            # rclpy would refuse the scene's value with its own exception.
            from micro_osc_sim.errors import InputError

            raise InputError(f"laser.sample_rate = {self._scene.laser.sample_rate!r} Hz: the "
                             f"node needs at least {NODE_MIN_SAMPLE_RATE:g} Hz (its read-only "
                             "parameter laser.sample_rate_hz)")
        d("real_time_factor", 1.0, ParameterDescriptor(
            description="simulated seconds per wall-clock second; 0 = as fast as possible",
            floating_point_range=_float_range(0.0, 1e6)))
        rate = d("laser.sample_rate_hz", float(self._scene.laser.sample_rate), ParameterDescriptor(
            description="laser samples per second of simulation time, Hz (default: the "
            "scene's laser.sample_rate)", read_only=True,
            floating_point_range=_float_range(NODE_MIN_SAMPLE_RATE, 1e8))).value
        if rate != self._scene.laser.sample_rate:
            self._overrides.append(f"laser.sample_rate={rate!r}")
            self._scene = load_scene(self.get_parameter("scene").value, self._overrides)
        d("laser.samples_per_message", 100, ParameterDescriptor(
            description="laser samples per LaserDisplacement message",
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)]))
        d("object_state.rate_hz", 1000.0, ParameterDescriptor(
            description="ObjectState/StageState rate, Hz (rounded to a whole number of laser "
            "samples)", floating_point_range=_float_range(1e-3, 1e8)))
        d("record.path", "", ParameterDescriptor(
            description="MCAP file to record to; empty = no recording", read_only=True))
        d("rerun.mode", "off", ParameterDescriptor(
            description="rerun viewer sink: off, save, spawn or connect", read_only=True,
            additional_constraints="one of: " + ", ".join(RERUN_MODES)))
        d("rerun.path", "", ParameterDescriptor(
            description="rerun .rrd file (save) or address (connect)", read_only=True))
        d("scene_script", True, ParameterDescriptor(
            description="run the scene's scripted drive/approach/support commands (false: "
            "only a controller's commands move anything, e.g. pick_and_place under "
            "examples/pick_and_place_controller.py)", read_only=True))
        d("start_paused", False, ParameterDescriptor(
            description="start paused (resume with the pause service, data: false)",
            read_only=True))
        d("pause_at_time", 0.0, ParameterDescriptor(
            description="pause when simulation time reaches this, s; 0 = never",
            floating_point_range=_float_range(0.0, 1e9)))

    def _on_set_parameters(self, params) -> SetParametersResult:
        try:
            for p in params:
                if p.name == "real_time_factor":
                    self.pacer.set_rtf(float(p.value), self.bridge.t, time.monotonic())
                    self._step_timer.timer_period_ns = int(self._tick_period() * 1e9)
                elif p.name == "laser.samples_per_message":
                    self.bridge.set_samples_per_message(int(p.value))
                    self._record_service(f"set {p.name} {int(p.value)}")
                elif p.name == "object_state.rate_hz":
                    self.bridge.set_object_state_rate(float(p.value))
                    self._record_service(f"set {p.name} {float(p.value)!r}")
                elif p.name == "pause_at_time":
                    self._pause_at = to_ns(float(p.value)) / 1e9
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ stepping
    def _tick_period(self) -> float:
        """Wall period of the stepping timer, s: 0 as fast as possible, else ~one message."""
        rtf = self.pacer.rtf
        if rtf == 0.0:
            return 0.0
        per_message = self.bridge.samples_per_message * self.bridge.sample_period / rtf
        return min(max(per_message, 1e-3), 2e-2)

    @property
    def running(self) -> bool:
        """True when the simulation advances (not paused, not stopped by an error)."""
        return not self._paused and not self.bridge.stopped

    def _tick(self) -> None:
        self._drain()
        if not self.running:
            return
        b = self.bridge
        if self.pacer.rtf == 0.0:
            # Whole messages, ~CHUNK_WALL s of wall time at the measured speed: fewer
            # advance() calls (each restarts the integrator's segment set-up), bounded delay
            # for commands and services.
            block = b.samples_per_message * b.sample_period
            n = int(min(MAX_BLOCKS_PER_TICK, max(1.0, self._speed * CHUNK_WALL / block)))
            t_end = b.next_block_end(n)
        else:
            t_end = self.pacer.target(b.t, time.monotonic())
            if b.lockstep:
                t_end = b.grid_floor(t_end)
            if t_end <= b.t:
                return
            # A bounded chunk (~CHUNK_WALL s of wall time at the measured speed), so that
            # commands and services are served between ticks.
            chunk = max(b.samples_per_message * b.sample_period, MIN_CHUNK,
                        self._speed * CHUNK_WALL)
            chunk_end = b.t + chunk
            if b.lockstep:
                chunk_end = max(b.grid_floor(chunk_end), b.grid_next(b.t))
            t_end = min(t_end, chunk_end)
        if self._pause_at > 0.0:
            t_end = min(t_end, self._pause_at)
        t0, w0 = b.t, time.monotonic()
        out = b.advance_to(t_end)
        b.feedback(out)
        w1 = time.monotonic()
        if w1 > w0:  # simulated seconds per wall second of advance(), smoothed
            self._speed = 0.7 * self._speed + 0.3 * (b.t - t0) / (w1 - w0)
        self.publish_step(out)
        self.pacer.record(b.t, time.monotonic())
        if self._pause_at > 0.0 and b.t >= self._pause_at and not self._paused:
            self.set_paused(True, f"reached pause_at_time = {self._pause_at:g} s")

    def _wake_actions(self) -> None:
        waiters, self._action_waiters = self._action_waiters, []
        for f in waiters:
            if not f.done():
                f.set_result(None)

    async def _next_step(self) -> None:
        """Resume after the next simulation step (or service call) has been published."""
        f = Future()
        self._action_waiters.append(f)
        await f

    def _move_server(self, prefix: str) -> ActionServer:
        """The action server of PREFIXstage/move (one implementation for every stage)."""
        async def execute(goal):
            return await self._move_execute(prefix, goal)

        return ActionServer(self, MoveStage, f"{prefix}stage/move", execute_callback=execute,
                            cancel_callback=lambda goal: self._move_cancel(prefix, goal))

    def _receive_stop(self, prefix: str):
        """A PREFIXstage/stop received now (a goal's cancel); its ticket."""
        stop, msgs, _ = self.bridge.receive(f"{prefix}stage/stop", 0, self.bridge.stop(prefix))
        self._emit(msgs)
        return stop

    def _move_cancel(self, prefix: str, goal) -> CancelResponse:
        """A cancel of PREFIXstage/move is a PREFIXstage/stop received now: it takes effect at
        the same simulation time as that stop message received at this moment would."""
        key = bytes(goal.goal_id.uuid)
        if key not in self._cancel_stops:
            self._drain()  # commands received before the cancel go first
            self._cancel_stops[key] = self._receive_stop(prefix)
        return CancelResponse.ACCEPT

    async def _move_execute(self, prefix: str, goal):
        """PREFIXstage/move: the goal goes through the command path like a PREFIXstage/approach
        message (sequence, statuses, recording); feedback after every step; succeeds when the
        stage arrives, aborts if rejected or superseded by another move of that stage; a
        cancel stops the stage (PREFIXstage/stop) and ends when it is at rest."""
        g = goal.request
        b = self.bridge
        name = f"{prefix}stage/move"
        action = b.move(prefix, g.target.x, g.target.y, g.target.z, g.max_speed, g.relative)
        ticket, messages, rejected = b.receive(name, 0, action)
        self._emit(messages)
        result = MoveStage.Result()
        if rejected is not None:
            self.get_logger().warning(rejected)
            goal.abort()
            result.success, result.message = False, ticket.rejected
            return self._move_result(prefix, result)
        self.get_logger().info(f"{name} #{ticket.sequence} accepted: {_what(action)}")
        stop = None
        key = bytes(goal.goal_id.uuid)
        while True:
            if goal.is_cancel_requested and stop is None:
                stop = self._cancel_stops.pop(key, None)
                if stop is None:  # cancelled without the callback (not expected)
                    stop = self._receive_stop(prefix)
            if stop is not None and (stop.done_time is not None or stop.rejected is not None
                                     or stop.superseded_by is not None):
                goal.canceled()
                result.success, result.message = False, "cancelled: the stage stopped"
                return self._move_result(prefix, result)
            if ticket.rejected is not None:
                goal.abort()
                result.success, result.message = False, ticket.rejected
                return self._move_result(prefix, result)
            if ticket.done_time is not None:
                goal.succeed()
                result.success, result.message = True, "arrived"
                return self._move_result(prefix, result)
            if ticket.superseded_by is not None and stop is None:
                goal.abort()
                result.success = False
                result.message = (f"superseded by command #{ticket.superseded_by}"
                                  if ticket.superseded_by else "superseded (reset or script)")
                return self._move_result(prefix, result)
            fb = MoveStage.Feedback()
            fb.position.x, fb.position.y, fb.position.z = b.stage_position(prefix)
            fb.sim_time = b.t
            goal.publish_feedback(fb)
            await self._next_step()

    def _move_result(self, prefix: str, result):
        result.position.x, result.position.y, result.position.z = \
            self.bridge.stage_position(prefix)
        result.sim_time = self.bridge.t
        return result

    def publish_step(self, out: StepOutput) -> None:
        if self.rr_log is not None and out.samples is not None and len(out.samples):
            self.rr_log.log_chunk(out.samples, out.shape)
        self._emit(out.messages)
        self._wake_actions()
        for text in out.rejections:
            self.get_logger().warning(text)
        for res in out.scripted:
            if res.accepted:
                self.get_logger().info(f"scripted command: {res.text} ({_what(res.action)})")
        if out.error:
            self.get_logger().error(f"{out.error}; simulation paused, call the reset service "
                                    "to recover")

    def _emit(self, messages, at_shutdown: bool = False) -> None:
        """Publish and record (bag topic, fields, t_ns) from the bridge; command topics are
        only recorded (they are the node's inputs). at_shutdown: the context may be gone, so
        a failed publish does not stop the recording."""
        for topic, fields, t_ns in messages:
            entry = self._outputs.get(topic)
            if entry is None:
                self._record(self._command_topics[topic], fields, t_ns)
                continue
            pub, to_msg, name, type_name = entry
            msg = to_msg(fields)
            try:
                pub.publish(msg)  # rclpy publishes bytes as serialized CDR
                self.published[name] += 1
            except Exception:  # noqa: BLE001 - only tolerated while shutting down
                if not at_shutdown:
                    raise
            if self.recorder is not None:
                if isinstance(msg, bytes):
                    self.recorder.write_raw(name, type_name, msg, t_ns)
                else:
                    self.recorder.write_message(name, msg, t_ns)
        self._check_recorder()

    def _record(self, topic: str, msg, t_ns: int) -> None:
        if self.recorder is not None:
            self.recorder.write_message(topic, msg, t_ns)
            self._check_recorder()

    def _check_recorder(self) -> None:
        """A write that failed (full disk, file-size limit) is reported at once: one ERROR
        line naming the file and what is on disk, /diagnostics at ERROR ("<node>: recording",
        published now and in every later report), the recording stopped (the recorder closed
        its file: ``<path>.partial`` keeps every message flushed before the failure, its name
        says the bag is incomplete). The node runs on; it exits 4 at shutdown."""
        rec = self.recorder
        if rec is None or rec.ok or rec.finished:
            return
        self.recorder = None
        self._recording_path = str(rec.path)
        self.recording_error = (f"{rec.error}; recording stopped at t = {self.bridge.t:.9g} s "
                                f"(the node runs on without it); on disk: {rec.on_disk()}")
        self.get_logger().error(f"recording failed: {self.recording_error}")
        try:
            self.publish_diagnostics()  # at once, not at the next heartbeat
        except Exception:  # noqa: BLE001 - at shutdown the context may be gone
            pass

    def set_paused(self, paused: bool, why: str = "") -> None:
        """Pause (flushing the partial laser block) or resume (re-anchoring the pacing)."""
        if paused and not self._paused:
            self._emit(self.bridge.flush())
        if paused != self._paused:
            self._record_service(f"pause {str(paused).lower()}")
        self._paused = paused
        self.pacer.reanchor(self.bridge.t, time.monotonic())
        state = "paused" if paused else "resumed"
        self.get_logger().info(f"{state} at t = {self.bridge.t:.9g} s"
                               f"{': ' + why if why else ''}")

    # ------------------------------------------------------------------ commands
    def _command_subscription(self, msg_type, topic: str):
        name = topic

        def on_message(msg, info) -> None:
            self._queue_message(name, msg, info)
            self._drain()

        def on_lost(status) -> None:  # DDS lost messages (e.g. a full reader history)
            n = int(getattr(status, "total_count_change", 0) or 0)
            self.bridge.dropped += n
            self.get_logger().error(f"{n} command(s) on {topic} lost by DDS before the node "
                                    f"could take them ({self.bridge.dropped} dropped in all)")

        try:
            return self.create_subscription(
                msg_type, topic, on_message, COMMAND_SUB_QOS,
                event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost))
        except Exception:  # noqa: BLE001 - an rmw without the message-lost event
            return self.create_subscription(msg_type, topic, on_message, COMMAND_SUB_QOS)

    def _queue_message(self, topic: str, msg, info) -> None:
        """Queue a taken command with its DDS reception time and its origin ('GID:N': the
        publisher and its publication number, echoed in every status of the command).

        A publisher numbers its messages 1, 2, ...: a gap is commands that never reached the
        node (e.g. more than the subscription's depth arrived while the node was busy in one
        step, which DDS's message-lost event does not report for a full reader history; or
        replaced in a keep-last publisher's own history before they were sent). Each gap is
        counted (commands_dropped), logged in one ERROR line and answered with one REJECTED
        status whose frame_id names the publisher and the numbers ('GID:FIRST-LAST'), so the
        sender knows exactly which of its commands were lost."""
        self._arrivals += 1
        rx = int(info.get("received_timestamp", 0) or 0) if info else 0
        seq = info.get("publication_sequence_number") if info else None
        gid = info.get("publisher_gid") if info else None
        origin = ""
        if seq is not None and gid is not None:
            gid = gid_hex(gid)
            seq = int(seq)
            origin = origin_text(gid, seq)
            key = (topic, gid)
            last = self._last_seq.pop(key, 0)  # re-inserted last: the dict is LRU-ordered
            self._last_seq[key] = max(seq, last)
            if len(self._last_seq) > MAX_PUBLISHERS:
                self._last_seq.pop(next(iter(self._last_seq)))
            if seq > last + 1:
                self._report_lost(topic, gid, last + 1, seq - 1)
        self._inbox.append((rx, self._arrivals, topic, msg, origin))

    def _report_lost(self, topic: str, gid: str, first: int, last: int) -> None:
        n = last - first + 1
        who = self._publisher_name(topic, gid)
        reason = (f"lost before the node: {n} command(s), publications {first}..{last} of "
                  f"{who} on {topic}, never arrived (more than the subscription's "
                  f"{COMMAND_SUB_QOS.depth} waiting while the node was busy, or replaced in "
                  f"the publisher's own keep-last history, or sent before the node's "
                  f"subscription matched it)")
        self._emit([self.bridge.lost(topic, origin_text(gid, first, last), n, reason)])
        self.get_logger().error(f"{reason}; {self.bridge.dropped} dropped in all "
                                "(/diagnostics commands_dropped)")

    def _publisher_name(self, topic: str, gid: str) -> str:
        """'publisher GID of node /ns/name' from the ROS graph (only on a loss)."""
        try:
            for i in self.get_publishers_info_by_topic(self._command_topic_name(topic)):
                if gid_hex(i.endpoint_gid) == gid:
                    ns = i.node_namespace.rstrip("/")
                    return f"publisher {gid} of node {ns}/{i.node_name}"
        except Exception:  # noqa: BLE001 - the graph is a courtesy for the log line
            pass
        return f"publisher {gid}"

    def _command_topic_name(self, topic: str) -> str:
        for s, name in zip(self._command_subs, COMMAND_NAMES, strict=True):
            if name == topic:
                return s.topic_name
        return topic

    def _drain(self) -> None:
        """Take every waiting command from every command subscription, then check and schedule
        them all in DDS arrival order (a status for each, see bridge.SimBridge.receive)."""
        for sub in self._command_subs:
            while True:
                try:
                    with sub.handle:
                        got = sub.handle.take_message(sub.msg_type, sub.raw)
                except Exception:  # noqa: BLE001 - destroyed at shutdown
                    break
                if got is None:
                    break
                self._queue_message(self._relative(sub), got[0], got[1])
        if not self._inbox:
            return
        inbox, self._inbox = sorted(self._inbox, key=lambda m: (m[0], m[1])), []
        for _, _, topic, msg, origin in inbox:
            self._receive(topic, msg, origin)

    def _relative(self, sub) -> str:
        for s, name in zip(self._command_subs, COMMAND_NAMES, strict=True):
            if s is sub:
                return name
        return sub.topic_name

    def _receive(self, topic: str, msg, origin: str = "") -> None:
        b = self.bridge
        stamp = convert.stamp_ns(msg.header.stamp) if hasattr(msg, "header") else 0
        if topic == "drive_voltage":
            action = drive_command_from_fields(msg.amplitude_v, msg.frequency_hz, msg.phase_rad,
                                               msg.enabled, b.sim_status().drive,
                                               getattr(msg, "direction", "y"))
        elif topic.endswith("stage/approach"):  # either stage's (bridge.STAGES)
            p = msg.target
            action = b.move(stage_prefix(topic), p.x, p.y, p.z, msg.max_speed, msg.relative)
        else:  # stage/stop, support/stage/stop
            action = b.stop(stage_prefix(topic))
        ticket, messages, rejected = b.receive(topic, stamp, action, origin)
        self._emit(messages)
        if rejected is not None:
            self.get_logger().warning(rejected)
        else:
            when = (f"at t = {stamp / 1e9:.9g} s" if stamp / 1e9 > b.t else
                    "at the start of the next step")
            self.get_logger().info(f"{topic} #{ticket.sequence} accepted at t = {b.t:.9g} s, "
                                   f"takes effect {when}: {_what(action)}"
                                   f"{' (node is paused)' if not self.running else ''}")

    # ------------------------------------------------------------------ services
    def _srv_reset(self, request, response):
        self._drain()
        self._emit(self.bridge.cancel_pending("cancelled by the reset service before it took "
                                              "effect"))
        rotated = None
        if self.recorder is not None:
            # Time never jumps back inside a bag: this one ends here (it re-simulates on its
            # own), the recording continues from t = 0 in a new file.
            self._record_service("reset")
            self._emit(self.bridge.finish())
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None
            self._resets += 1
            rotated = self._reset_path()
        self._emit(self.bridge.reset())
        if rotated is not None:
            self.bridge.out.reset_counters()
            self._open_recorder(rotated)
        self._emit([self.bridge.drive_state()])
        self._wake_actions()  # a stage/move in flight ends (superseded by the reset)
        self.pacer.reanchor(self.bridge.t, time.monotonic())
        response.success = True
        response.message = f"reset to the initial state of scene {self._scene.name} (t = 0 s)"
        self.get_logger().info(response.message)
        return response

    def _srv_zero_laser(self, request, response):
        self._drain()
        res = self.bridge.zero_laser()
        if res.accepted:
            self._record_service("zero_laser")
        response.success, response.message = res.accepted, res.text
        return response

    def _srv_pause(self, request, response):
        if not request.data and self.bridge.stopped:
            response.success = False
            response.message = f"cannot resume: {self.bridge.error}; call reset"
            return response
        if not request.data and 0.0 < self._pause_at <= self.bridge.t:
            # Reached already: resuming means running on, not pausing again at once.
            from rclpy.parameter import Parameter

            self.get_logger().info(f"pause_at_time = {self._pause_at:g} s has passed: cleared "
                                   "(set it again to pause later)")
            self.set_parameters([Parameter("pause_at_time", value=0.0)])
            self._pause_at = 0.0
        self._drain()
        self.set_paused(bool(request.data), "pause service")
        response.success = True
        response.message = f"{'paused' if request.data else 'running'} at t = {self.bridge.t:.9g} s"
        if request.data:  # what a client needs to have everything up to the pause
            response.message += self.published_since({})
        return response

    MAX_STEP = 10.0  # s of simulation time one step call may advance

    def _srv_step(self, request, response):
        """Lockstep: advance a paused node by exactly request.duration s, publish, reply."""
        d = float(request.duration)
        b = self.bridge
        response.sim_time = b.t
        problem = None
        if not self._paused:
            problem = "the node is running: pause it first (pause service, data: true)"
        elif b.stopped:
            problem = f"the simulation stopped after an error ({b.error}); call reset"
        elif not (math.isfinite(d) and 0.0 < d <= self.MAX_STEP):
            problem = (f"duration = {d!r} s: must be > 0 and at most {self.MAX_STEP:g} s "
                       "(finite)")
        if problem is not None:
            response.success, response.message = False, problem
            self.get_logger().warning(f"step refused: {problem}")
            return response
        before = dict(self.published)
        self._drain()  # commands received before the call take effect first
        t0 = b.t
        # Ends on a whole ns (the stamp resolution), as the bag records it: resim stops there.
        out = b.advance_to(max(to_ns(t0 + d) / 1e9, t0))
        b.feedback(out)
        self.publish_step(out)
        # The step ends the laser message: every sample up to the new time is published (the
        # recorded "step" call makes resim flush there too).
        self._emit(b.flush())
        self._record_service(f"step {d!r}")
        # /clock at the step's end too (published only): a lockstep client sees the time it
        # stepped to even when that is between two clock ticks.
        self.pub_clock.publish(convert.clock_msg({"clock": {"sec": to_ns(b.t) // 10**9,
                                                            "nanosec": to_ns(b.t) % 10**9}}))
        self.published[self.pub_clock.topic_name] += 1
        self.pacer.reanchor(b.t, time.monotonic())
        response.sim_time = b.t
        response.success = out.error is None
        response.message = ((f"advanced {b.t - t0:.9g} s to t = {b.t:.9g} s" if out.error is None
                             else out.error) + self.published_since(before))
        return response

    def published_since(self, before: dict) -> str:
        """'; published TOPIC N0..N1, ...': the topics with messages published since the
        counts ``before`` (the step reply's machine-readable tail, docs/ros_node.md)."""
        parts = [f"{name} {before.get(name, 0)}..{n}" for name, n in self.published.items()
                 if n != before.get(name, 0)]
        return "; published " + ", ".join(parts) if parts else "; published nothing"

    # ------------------------------------------------------------------ diagnostics
    def _realtime_health(self) -> dict:
        """The pacing part of /diagnostics (outputs.Health fields)."""
        b, p = self.bridge, self.pacer
        achieved = p.achieved
        if not self.running:
            level, text = DIAG_OK, "paused" if not b.stopped else "stopped after an error"
        elif p.rtf == 0.0:
            level, text = DIAG_OK, "as fast as possible"
        elif p.keeping_up():
            level, text = DIAG_OK, f"keeping up with real_time_factor {p.rtf:g}"
        else:
            level, text = DIAG_WARN, (f"cannot keep up: achieved {achieved:.3g} of requested "
                                      f"real_time_factor {p.rtf:g}")
        return {"requested_rtf": p.rtf, "achieved_rtf": achieved, "realtime_level": level,
                "realtime_message": text, "paused": not self.running,
                "commands_pending": b.pending, "commands_dropped": b.dropped,
                "recording_error": self.recording_error,
                "recording_path": self._recording_path}

    def publish_diagnostics(self) -> None:
        """The wall-clock heartbeat on /diagnostics (every DIAGNOSTICS_PERIOD s, also while
        paused): the same statuses as the recorded ones, published only. The recorded
        /diagnostics (every 1 s of simulation time, each rejection, an error, the end) come
        with the bridge's messages, as in a ``run`` bag."""
        topic, fields, _ = self.bridge.diagnostics(report=False)
        self.pub_diag.publish(convert.diagnostics_msg(fields))
        self.published[self.pub_diag.topic_name] += 1
        self.pacer.clear_behind()


def _what(action) -> str:
    """A command in words, for the log."""
    from micro_osc_sim.scene.schema import ApproachCommand, DriveCommand

    if isinstance(action, DriveCommand):
        return (f"drive {action.amplitude:g} V, {action.frequency:g} Hz, phase "
                f"{action.phase:g} rad" if action.enabled else "drive off")
    from micro_osc_sim.commands import StopSupport, SupportMove

    if isinstance(action, SupportMove):
        return "support " + _what(action.approach)
    if isinstance(action, StopSupport):
        return "support stage stop"
    if isinstance(action, ApproachCommand):
        xyz = ", ".join("-" if v is None else f"{v:g}" for v in (action.x, action.y, action.z))
        return (f"stage {'by' if action.relative else 'to'} ({xyz}) m at "
                f"{action.max_speed:g} m/s")
    return "stage stop"


def run_node(scene: str, overrides: list[str], ros_args: list[str]) -> int:
    """`micro-osc-sim node`: spin the node until Ctrl-C, SIGTERM or shutdown; 0 on a clean exit,
    4 (with one `error: recording failed: ...` line) if the recording failed while it ran.

    SIGINT and SIGTERM only ask the spin loop to stop (a flag, no exception in the middle of
    a tick): the tick in progress completes and is published, then the sinks close (the final
    partial laser block and /diagnostics, the bag finished). Nothing simulated is lost.
    """
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(args=["micro-osc-sim", *ros_args], context=context,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = []

    def on_signal(signum, frame):
        stop.append(signum)

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    node = None
    status = 0
    try:
        node = SimNode(scene, overrides, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        while not stop and context.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close_sinks()  # a clean end of the bag on Ctrl-C and SIGTERM alike
            if node.recording_error is not None:
                import sys

                print(f"error: recording failed: {node.recording_error}", file=sys.stderr,
                      flush=True)
                status = RECORDING_FAILED
            node.destroy_node()
        context.try_shutdown()
        for sig, h in old.items():
            signal.signal(sig, h)
    return status
