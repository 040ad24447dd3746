"""The planar simulator behind the y-only twin's interfaces: what the node, ``run`` and the
recorder use (Drake-like: the PlanarSimulator computes, the outputs leave through the same
ports as the y-only Simulator's).

- ``PlanarSim``: a ``PlanarSimulator`` presented as the ``Simulator`` that ``SimSession``
  drives: ``t``, ``commands`` (the one ``commands.CommandQueue``), ``advance(t_end) ->
  PlanarSamples`` (stops at the first command of the owner's command path that falls due),
  ``submit``/``validate``, ``stage`` (the pushing finger's), ``support_stage``, ``status()``,
  ``reset()``, ``drive``. Commands: ``DriveCommand`` (with its ``direction``), ``ApproachCommand``
  (the pushing finger's stage), ``commands.SupportMove`` / ``StopSupport`` (the support
  finger's), ``StopStage``, ``ZeroLaser``.
- ``PlanarSamples``: ``samples.Samples`` (the y-only columns: y_o, v_o, eo and os gaps, forces
  and states, the laser, the pushing finger's stage) plus the planar columns (the sphere's z,
  θ and rates; every contact's gap, state, normal and friction force, stick flag; the support
  stage and its ``moving``).
- ``PlanarOutputs``: ``outputs.Outputs`` with ObjectState's planar fields filled from the
  planar columns and the support finger's ``/support/stage/state`` beside ``/stage/state``.
- ``PlanarSessionMixin``: SimSession's command path on a PlanarSim (``PlanarSession``;
  the node's ``ros.planar_bridge.PlanarBridge`` combines it with ``SimBridge``).
- ``simulate_planar``: a whole recorded planar run (``micro-osc-sim run`` of a planar scene):
  the script through the command path, every message to a sink, each ``[[plane.steps]]``
  judged at its time; the loop is the y-only run's (``session.simulate_session``), and so is
  the one ``resim`` re-simulates a planar bag with (a PlanarSession given the bag's commands).

The laser is what the VL10 sees: the PlanarSimulator's ``laser`` column (the pushing finger's
vertical displacement at the laser spot, zeroed at t = 0 and by ``zero_laser``).
No rclpy here. SI units.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from micro_osc_sim import limits
from micro_osc_sim.commands import CommandQueue, StopSupport, SupportMove
from micro_osc_sim.errors import CommandError, SimulationError
from micro_osc_sim.interfaces.states import CONTACT, STATE_NAMES
from micro_osc_sim.outcome import classify
from micro_osc_sim.outputs import (
    APPROACH,
    DRIVE,
    OBJECT,
    OBJECT_STATE_RATE,
    SAMPLES_PER_MESSAGE,
    SCENE_FRAME,
    STAGE,
    STOP,
    SUPPORT_APPROACH,
    SUPPORT_STAGE,
    SUPPORT_STOP,
    Outputs,
    approach_fields,
    drive_fields,
    header,
    message_target,
    to_ns,
)
from micro_osc_sim.planar.build import PUSHER, SUPPORT, build_planar
from micro_osc_sim.planar.friction import STICK
from micro_osc_sim.planar.layout import I_STATE
from micro_osc_sim.planar.run import script_amplitude
from micro_osc_sim.planar.simulate import CHATTER_EVENTS, PlanarSimulator, StageJumpRefused
from micro_osc_sim.samples import SAMPLE_FIELDS, Event, Samples, SimStatus
from micro_osc_sim.scene.schema import ApproachCommand, DriveCommand, Scene
from micro_osc_sim.simulator import StopStage, ZeroLaser

# The planar columns a PlanarSamples carries beyond the y-only ones.
PLANAR_FIELDS = ("z_o", "theta", "vz_o", "omega", "contact", "support_stage",
                 "support_moving", "fingers")


@dataclass
class PlanarSamples(Samples):
    """``Samples`` plus the planar columns: z_o (m), theta (rad), vz_o (m/s), omega (rad/s);
    contact (n, K, 6): per contact gap (m), state, normal force (N, attracts +), friction
    force (N), stick (1/0), rolling-stick (1/0); support_stage (n, 3) (m), support_moving;
    fingers (n, F, 2): each finger's deflected contact point (z = its centre, y = its
    underside; m). ``names``: the K contact names; ``finger_names``: the F finger names."""

    z_o: np.ndarray = None
    theta: np.ndarray = None
    vz_o: np.ndarray = None
    omega: np.ndarray = None
    contact: np.ndarray = None
    support_stage: np.ndarray = None
    support_moving: np.ndarray = None
    fingers: np.ndarray = None
    names: tuple = ()
    finger_names: tuple = ()

    @staticmethod
    def concat_planar(blocks: list) -> Samples:
        """One block of the rows of ``blocks`` (PlanarSamples), with their events."""
        evs = [e for b in blocks for e in b.events]
        full = [b for b in blocks if len(b)]
        if not full:
            return Samples.empty(evs)
        if len(full) == 1:
            full[0].events = evs
            return full[0]
        cols = {f: np.concatenate([getattr(b, f) for b in full])
                for f in SAMPLE_FIELDS + PLANAR_FIELDS}
        return PlanarSamples(**cols, events=evs, names=full[0].names,
                             finger_names=full[0].finger_names)


class _Counters:
    """The PlanarSimulator's counters by name (``as_dict``, as /diagnostics reports them)."""

    def __init__(self, c):
        self._d = {"steps": int(c.steps), "restarts": int(c.restarts), "nfev": int(c.nfev)}

    def as_dict(self) -> dict:
        return dict(self._d)

    def __getattr__(self, name):
        try:
            return self.__dict__["_d"][name]
        except KeyError:
            raise AttributeError(name) from None


class PlanarSim:
    """A PlanarSimulator as the ``Simulator`` of a ``SimSession`` (module docstring).

    scene: a planar scene whose drive/approach/support script the owner's command path runs
    (its zero_laser commands are the Simulator's own, as in the y-only twin); keep_history:
    see ``__init__``."""

    def __init__(self, scene: Scene, keep_history: bool = True):
        self.scene = scene
        # False (the node, which runs for days): samples and events handed out by ``advance``
        # are dropped (the chatter guard's last CHATTER_EVENTS events kept); True (run,
        # resim): the PlanarSimulator keeps the whole run (the summary and figure use it).
        self.keep_history = bool(keep_history)
        self.setup = build_planar(scene)
        self.model = self.setup.model
        self.max_amplitude = float(scene.drive.max_amplitude)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the scene's initial state at t = 0, the queue emptied."""
        s = self.setup
        self.psim = PlanarSimulator(s.model, s.x0, s.ist0,
                                    dt_sample=1.0 / self.scene.laser.sample_rate)
        d = self.scene.drive
        self.psim.set_drive(PUSHER, script_amplitude(self.scene, d.amplitude, d.enabled),
                            d.frequency, d.phase, d.enabled, d.direction)
        self.drive5 = (float(d.amplitude), float(d.frequency), float(d.phase), bool(d.enabled),
                       d.direction)
        self.commands = CommandQueue()
        for c in self.scene.commands:
            if c.zero_laser:
                self.commands.push(c.t, ZeroLaser())
        self._k = 0  # samples handed out
        self._n_events = 0
        self._pending_events: list[Event] = []
        # The scene's [[plane.steps]] not yet judged, in time order, and the judged ones
        # (planar.run.StepResult): each is judged once every command of its time is applied.
        self._steps = sorted(self.scene.plane.steps, key=lambda st: st.t)
        self.judged: list = []

    @property
    def t(self) -> float:
        return self.psim.t

    @property
    def stage(self):
        """The pushing finger's stage (``beam.stage.Stage``)."""
        return self.psim.stages[self.model.finger_index(PUSHER)]

    @property
    def support_stage(self):
        """The support finger's stage."""
        return self.psim.stages[self.model.finger_index(SUPPORT)]

    @property
    def drive(self) -> tuple:
        """(amplitude V, frequency Hz, phase rad, enabled) in force."""
        return self.drive5[:4]

    @property
    def direction(self) -> str:
        return self.drive5[4]

    def status(self) -> SimStatus:
        st = self.psim.ist[:, I_STATE]
        names = self.model.contact_names
        s_eo = int(st[names.index("eo")]) if "eo" in names else 0
        s_os = int(st[names.index("os")]) if "os" in names else 0
        t = self.t
        pos = tuple(float(v) for v in self.stage.state(t)[0])
        return SimStatus(t, _Counters(self.psim.counters), classify(s_eo, s_os), self.drive,
                         pos, bool(self.stage.moving(t)), float(self.stage.stop_time()),
                         steps=tuple((r.name, r.outcome) for r in self.judged))

    def support_status(self) -> tuple:
        """(position (x, y, z) m, moving, stop time s) of the support finger's stage."""
        t = self.t
        st = self.support_stage
        return (tuple(float(v) for v in st.state(t)[0]), bool(st.moving(t)),
                float(st.stop_time()))

    def shape_record(self, x):
        return None

    def energy_report(self) -> dict:
        return {}

    def _judge_due(self) -> None:
        """Judge the scene's steps due by now (called where no queue entry is due: every
        command of their time has been applied, as ``planar.run.run_planar`` orders them)."""
        from micro_osc_sim.planar.run import judge

        while self._steps and self._steps[0].t <= self.t:
            st = self._steps.pop(0)
            self.judged.append(judge(self.psim, st.name, st.kind))

    # ------------------------------------------------------------------ commands
    def validate(self, action) -> None:
        """CommandError (field, value, limit) if ``action`` may not be applied."""
        if isinstance(action, SupportMove):
            limits.check_command(action.approach, self.max_amplitude)
        elif isinstance(action, (DriveCommand, ApproachCommand)):
            limits.check_command(action, self.max_amplitude)
        elif not isinstance(action, (ZeroLaser, StopStage, StopSupport)):
            raise CommandError(f"unknown command type {type(action).__name__}")

    def submit(self, action) -> None:
        self.commands.push(self.t, action)

    def target(self, stage, a: ApproachCommand) -> tuple:
        """The absolute (x, y, z) target (m) of ``a`` for ``stage`` from where it is now."""
        pos = stage.state(self.t)[0]
        out = [float(v) for v in pos]
        for k, name in enumerate("xyz"):
            v = getattr(a, name)
            if v is not None:
                out[k] = out[k] + v if a.relative else float(v)
        return tuple(out)

    def check_move(self, stage, a: ApproachCommand, what: str) -> str | None:
        """Why the move ``a`` of ``stage`` is refused (message field names), or None."""
        pos = stage.state(self.t)[0]
        tgt = self.target(stage, a)
        if tgt[0] != float(pos[0]):
            return (f"target.x = {tgt[0]!r} m: a planar scene keeps the {what} stage's x (the "
                    f"contact point along the strip) at {float(pos[0])!r} m")
        return stage.check_target(tgt)

    def _apply(self, action) -> None:
        p = self.psim
        if isinstance(action, DriveCommand):
            direction = getattr(action, "direction", "y") or "y"
            if not action.enabled:
                direction = self.direction  # a drive-off keeps the setting
            p.set_drive(PUSHER, action.amplitude, action.frequency, action.phase,
                        action.enabled, direction)
            self.drive5 = (float(action.amplitude), float(action.frequency),
                           float(action.phase), bool(action.enabled), direction)
            self._pending_events.append(Event(self.t, "drive", {"enabled": action.enabled}))
        elif isinstance(action, (ApproachCommand, SupportMove)):
            support = isinstance(action, SupportMove)
            a = action.approach if support else action
            finger, stage = (SUPPORT, self.support_stage) if support else (PUSHER, self.stage)
            try:
                p.move_stage(finger, self.target(stage, a), a.max_speed)
            except StageJumpRefused as e:  # checked when applied: it depends on the deflection
                self._pending_events.append(Event(self.t, "rejected", {
                    "reason": f"approach: {e.reason}",
                    "topic": "support/stage/approach" if support else "stage/approach"}))
                return
            self._pending_events.append(Event(self.t, "support" if support else "approach", {}))
        elif isinstance(action, StopStage):
            self.stage.stop(self.t)
        elif isinstance(action, StopSupport):
            self.support_stage.stop(self.t)
        elif isinstance(action, ZeroLaser):
            p.zero_laser()
            self._pending_events.append(Event(self.t, "zero_laser", {}))

    # ------------------------------------------------------------------ time
    def advance(self, t_end: float) -> Samples:
        """Advance to t_end (s), applying the queue's own entries at their times; stops at
        the first owner entry that falls due (left queued). The new samples and events."""
        q = self.commands
        try:
            while True:
                while q.entries and not q.entries[0].owner and q.entries[0].t <= self.t:
                    self._apply(q.pop().action)
                if q.entries and q.entries[0].owner and q.entries[0].t <= self.t:
                    break
                self._judge_due()
                t_next = min(t_end, q.entries[0].t) if q.entries else t_end
                if self._steps:
                    t_next = min(t_next, self._steps[0].t)
                if t_next > self.t:
                    self.psim.advance(t_next)
                if self.t >= t_end and not (q.entries and q.entries[0].t <= self.t):
                    self._judge_due()
                    break
        except ValueError as exc:  # a stage refusal at apply time
            raise SimulationError(str(exc)) from exc
        return self._take()

    def _take(self) -> PlanarSamples:
        rows = self.psim.samples[self._k:]
        self._k = len(self.psim.samples)
        evs = self._pending_events
        self._pending_events = []
        for e in self.psim.events[self._n_events:]:
            if e.what == "interface":
                evs.append(Event(e.t, "interface", {"interface": e.contact, "from": e.old,
                                                    "to": e.new, "closing_velocity": e.v_imp}))
            elif e.what == "step":
                evs.append(Event(e.t, "step", {"step": e.contact, "kind": e.old,
                                               "outcome": e.new}))
            elif e.what == "rejected":
                pass  # _apply's own Event "rejected" (with the topic) carries it
            else:
                evs.append(Event(e.t, e.what, {"contact": e.contact, "from": e.old,
                                               "to": e.new}))
        self._n_events = len(self.psim.events)
        if not self.keep_history:
            del self.psim.samples[:]
            self._k = 0
            n_drop = max(0, self._n_events - CHATTER_EVENTS)
            del self.psim.events[:n_drop]
            self._n_events -= n_drop
        evs.sort(key=lambda e: e.t)
        return self._columns(np.array(rows) if rows else None, evs)

    def _columns(self, a, events) -> PlanarSamples:
        m = self.model
        names = tuple(m.contact_names)
        k = len(names)
        if a is None:
            a = np.zeros((0, 8 + 8 * k + 2 * len(m.fingers)))
        n = len(a)
        t = a[:, 0]
        # Columns: t z y theta v_z v_y omega laser | per contact 8 | per finger z, y.
        per = a[:, 8:8 + 8 * k].reshape(n, k, 8)
        fingers = a[:, 8 + 8 * k:8 + 8 * k + 2 * len(m.fingers)].reshape(n, len(m.fingers), 2)

        def contact(name, col):
            return per[:, names.index(name), col] if name in names else np.zeros(n)

        # The stages (x, y, z) at the samples.
        stage = np.array([self.stage.state(ti)[0] for ti in t]) if n else np.zeros((0, 3))
        sup = (np.array([self.support_stage.state(ti)[0] for ti in t]) if n
               else np.zeros((0, 3)))
        moving = np.array([self.stage.moving(ti) for ti in t], bool)
        sup_moving = np.array([self.support_stage.moving(ti) for ti in t], bool)
        # ContactState per sample: gap, state, normal force, friction, stick, roll stick.
        contact_cols = per[:, :, [0, 1, 2, 4, 6, 7]].copy()
        contact_cols[:, :, 4] = np.where(per[:, :, 1] == CONTACT,
                                         (per[:, :, 6] == STICK).astype(float), 0.0)
        s_eo, s_os = contact("eo", 1).astype(np.uint8), contact("os", 1).astype(np.uint8)
        return PlanarSamples(
            t=t, laser=a[:, 7], status=np.zeros(n, np.uint8), y_laser=a[:, 7],
            y_b=np.zeros(n), stage=stage, moving=moving, y_o=a[:, 2], v_o=a[:, 5],
            g_eo=contact("eo", 0), g_os=contact("os", 0),
            F_eo=contact("eo", 2), F_os=contact("os", 2), s_eo=s_eo, s_os=s_os,
            events=events, z_o=a[:, 1], theta=a[:, 3], vz_o=a[:, 4], omega=a[:, 6],
            contact=contact_cols, support_stage=sup, support_moving=sup_moving,
            fingers=fingers.copy(), names=names,
            finger_names=tuple(f.name for f in m.fingers))


class PlanarOutputs(Outputs):
    """``Outputs`` for a planar scene: ObjectState's planar fields and every contact, the
    support finger's StageState on ``/support/stage/state`` (same samples as /stage/state).

    The y-only fields keep their meaning: position/velocity the sphere's y, the end-effector
    interface the pushing finger's (eo), force the net force's y component (−F_eo + F_os +
    m g along y only; the planar net force's y), on_substrate os CONTACT and eo FLYING."""

    def _states(self, s, k0: int) -> list:
        out = Outputs._states(self, s, k0)
        if not isinstance(s, PlanarSamples) or not len(s):
            return out
        idx = np.arange((-k0) % self.stride, len(s), self.stride)
        rows = {int(i): j for j, i in enumerate(idx.tolist())}
        by_t = {to_ns(float(s.t[i])): i for i in rows}
        names = s.names
        res = []
        for msg in out:
            topic, f, tn = msg
            if topic == OBJECT:
                i = by_t[tn]
                c = s.contact[i]
                f = dict(f)
                f.update({
                    "position_z": float(s.z_o[i]), "position_y": float(s.y_o[i]),
                    "angle": float(s.theta[i]), "velocity_z": float(s.vz_o[i]),
                    "velocity_y": float(s.v_o[i]), "angular_velocity": float(s.omega[i]),
                    "contacts": tuple({"name": names[k], "interface": int(c[k, 1]),
                                       "gap": float(c[k, 0]), "normal_force": float(c[k, 2]),
                                       "friction_force": float(c[k, 3]),
                                       "stick": bool(c[k, 4])} for k in range(len(names)))})
                res.append((topic, f, tn))
            elif topic == STAGE:
                res.append(msg)
                i = by_t[tn]
                x, y, z = (float(v) for v in s.support_stage[i])
                res.append((SUPPORT_STAGE, {"header": header(tn, SCENE_FRAME),
                                            "position": {"x": x, "y": y, "z": z},
                                            "moving": bool(s.support_moving[i])}, tn))
            else:
                res.append(msg)
        return res


def planar_scripted_commands(scene) -> list[tuple[float, object]]:
    """(t s, DriveCommand | ApproachCommand | SupportMove) of a planar scene's script."""
    out = []
    for c in scene.commands:
        if c.drive is not None:  # plane.drive_amplitude, when set, for an oscillating drive
            amp = script_amplitude(scene, c.drive.amplitude, c.drive.enabled)
            out.append((c.t, c.drive.model_copy(update={"amplitude": amp})))
        elif c.approach is not None:
            out.append((c.t, c.approach))
        elif c.support is not None:
            out.append((c.t, SupportMove(c.support)))
    return out


# The session: SimSession's command path on a PlanarSim.
from micro_osc_sim.session import (  # noqa: E402
    SimSession,
    limit_problem,
    simulate_session,
)


class PlanarSessionMixin:
    """What a SimSession does differently on a PlanarSim (module docstring)."""

    def _init_planar(self, scene: Scene, samples_per_message: int, object_state_rate: float,
                     lockstep: bool, name: str = "/micro_osc_sim", commands=None,
                     advance_step: float | None = None, ns_grid: bool = True,
                     keep_history: bool = False) -> None:
        """SimSession.__init__ on a PlanarSim; commands: the script as (t s, action), default
        the scene's (``planar_scripted_commands``), advance_step, ns_grid: SimSession's;
        keep_history: ``PlanarSim``'s (False: the node's memory stays bounded)."""
        self.scene = scene
        self.sim = PlanarSim(scene, keep_history)
        self.sample_rate = float(scene.laser.sample_rate)
        self.sample_period = 1.0 / self.sample_rate
        self.has_sphere = True
        self.out = PlanarOutputs(self.sample_rate, scene.sphere.mass, True,
                                 samples_per_message, object_state_rate, name=name,
                                 hardware_id=scene.name, sphere_z=float(scene.sphere.z or 0.0))
        self.lockstep = lockstep
        self._step = advance_step
        self.ns_grid = ns_grid
        self._set_script(planar_scripted_commands(scene) if commands is None else commands)
        self._held = []
        self.error = None
        self.ended = False
        self.wall0 = time.perf_counter()
        self.realtime = None
        self.shape_x = None

    def _problem(self, action) -> str | None:
        if self.stopped:
            return "the simulation stopped after an error (call reset)"
        if isinstance(action, (StopStage, StopSupport)):
            return None
        if isinstance(action, DriveCommand) and (action.direction or "y") not in ("y", "z"):
            return f"direction = {action.direction!r}: must be 'y' (up-down) or 'z' (left-right)"
        a = action.approach if isinstance(action, SupportMove) else action
        why = limit_problem(self.sim, action, a)
        if why is not None:
            return why
        if isinstance(action, ApproachCommand):
            return self.sim.check_move(self.sim.stage, action, "pushing finger's")
        if isinstance(action, SupportMove):
            return self.sim.check_move(self.sim.support_stage, action.approach,
                                       "support finger's")
        return None

    def _fields(self, action) -> tuple[str, dict]:
        t = self.sim.t
        if isinstance(action, DriveCommand):
            d = (action.direction or "y") if action.enabled else self.sim.direction
            return DRIVE, drive_fields(t, action.amplitude, action.frequency, action.phase,
                                       action.enabled, d)
        if isinstance(action, StopStage):
            return STOP, {}
        if isinstance(action, StopSupport):
            return SUPPORT_STOP, {}
        if isinstance(action, SupportMove):
            a, stage, topic = action.approach, self.sim.support_stage, SUPPORT_APPROACH
        else:
            a, stage, topic = action, self.sim.stage, APPROACH
        pos = stage.state(t)[0]
        target = message_target((a.x, a.y, a.z), a.relative, pos)
        return topic, approach_fields(t, target, a.max_speed, a.relative)

    def _until(self, action, t: float) -> float | None:
        """SimSession's hook: the support finger's commands wait for its own stage."""
        if isinstance(action, (SupportMove, StopSupport)):
            return max(t, float(self.sim.support_stage.stop_time()))
        return SimSession._until(self, action, t)

    @staticmethod
    def _concat_samples(blocks):
        """SimSession's hook: one step's blocks keep their planar columns (rerun's plane)."""
        return PlanarSamples.concat_planar(blocks)


class PlanarSession(PlanarSessionMixin, SimSession):
    """A SimSession on a planar scene (``run`` of a planar scene and ``resim`` of its bag record
    through it); the arguments are SimSession's (commands default the scene's script,
    ``planar_scripted_commands``)."""

    def __init__(self, scene: Scene, samples_per_message: int = SAMPLES_PER_MESSAGE,
                 object_state_rate: float = OBJECT_STATE_RATE, *, commands=None,
                 lockstep: bool = True, advance_step: float | None = None,
                 ns_grid: bool = True, name: str = "/micro_osc_sim"):
        self._init_planar(scene, samples_per_message, object_state_rate, lockstep, name,
                          commands, advance_step, ns_grid, keep_history=True)


# ---------------------------------------------------------------------- whole runs
@dataclass
class PlanarRunResult:
    """A recorded planar run: the judged steps (``planar.run.StepResult``), the wall time (s),
    the rejections, the simulation error (or None), the PlanarSimulator."""

    steps: list
    wall: float
    sim: object
    rejected: list = field(default_factory=list)
    error: SimulationError | None = None
    setup: object = None

    def outcomes(self) -> dict:
        return {s.name: s.outcome for s in self.steps}

    def planar_result(self):
        """The run as a ``planar.run.PlanarResult`` (what ``run_planar`` returns; the input of
        the summary and the figure, ``planar.report``)."""
        from micro_osc_sim.planar.run import PlanarResult

        return PlanarResult(self.steps, self.sim, self.wall, self.setup)


def simulate_planar(scene: Scene, sink, duration: float | None = None,
                    samples_per_message: int = SAMPLES_PER_MESSAGE,
                    object_state_rate: float = OBJECT_STATE_RATE,
                    on_chunk=None) -> PlanarRunResult:
    """Run a planar scene through the command path: ``session.simulate_session`` (the y-only
    run's loop, lockstep on the object-state grid) on a PlanarSession, every message to
    ``sink.write_message(topic, fields, t_ns)`` in time order; each ``[[plane.steps]]`` is
    judged at its time (``PlanarSim._judge_due``). on_chunk(out): called with the
    ``StepOutput`` of every grid step (its ``samples`` a PlanarSamples; rerun's plane). A
    KeyboardInterrupt ends the stream (a WARN /diagnostics "interrupted"), then is raised
    again."""
    ses = PlanarSession(scene, samples_per_message, object_state_rate, lockstep=True)
    run = simulate_session(ses, sink, scene.duration if duration is None else duration,
                           None if on_chunk is None else (lambda out, wall: on_chunk(out)),
                           keep_laser=False)
    if run.interrupted:
        raise KeyboardInterrupt
    return PlanarRunResult(list(ses.sim.judged), run.wall, ses.sim.psim, run.rejected,
                           run.error, ses.sim.setup)


__all__ = ["PlanarSim", "PlanarSamples", "PlanarOutputs", "PlanarSession",
           "PlanarSessionMixin", "simulate_planar", "planar_scripted_commands", "STATE_NAMES"]
