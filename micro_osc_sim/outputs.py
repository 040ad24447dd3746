"""Samples, commands and health -> ROS 2 message fields: the one output path of every sink.

The node (``ros/bridge.py`` -> ``ros/node.py``), ``run`` (``session.simulate``), ``resim`` and
sweeps all turn the simulation into topics here, with the same rules. Nothing here imports ROS
or reads the live Simulator: ``Outputs`` takes consecutive ``Samples`` blocks (their stage
``moving`` column, their events) plus what the owner of the Simulator reports (solver
counters, wall time, pacing: ``Health``), and returns messages as
``(bag topic, fields, log time ns)``, the fields plain dicts in the message's layout (nested
dicts for nested messages; LaserDisplacement.displacement a float64 numpy array).

Rules. k = round(t·f_s) is the global laser sample index: contiguous from 0 (t = k / f_s) and
restarting at 0 after a reset. Every rule is a function of k, never of how the simulation was
chunked, so a node advanced by its executor and a ``run`` stepped on its grid give the same
messages (to the integrator's tolerance; bit for bit when stepped alike, see
``session.simulate``).

- /laser/displacement: blocks of ``samples_per_message`` consecutive samples; header stamp =
  the first sample's time, logged at the last one's; status = OUT_OF_RANGE if any sample of
  the block was. ``flush`` emits the partial block (pause, reset, end of a run).
- /object/state, /stage/state, /clock: at the samples with k % stride == 0 (the first at
  k = 0), stride = max(1, round(f_s / object_state_rate)); the realised rate is f_s / stride.
  ObjectState: ``max_substrate_compression`` = max(0, largest −g_os over the samples since
  the previous message, that one excluded, this one included); ``force`` = F_os − F_eo + m_o g
  (net on the sphere, +y); ``on_substrate`` = ``outcome.free_on_substrate``: substrate
  CONTACT and end-effector FLYING (the sphere touches the substrate and is free of the
  end-effector; not the outcome's "held by the substrate", which a bridge alone satisfies).
  Without a sphere (free_beam) there is no ObjectState at all; StageState and Clock remain.
  StageState.moving is the Samples' ``moving`` column at that sample.
- /diagnostics (``diagnostics_fields``, one layout): statuses ``<name>: real-time``,
  ``<name>: solver``, ``<name>: commands``; one at every whole DIAG_PERIOD (1 s) of
  simulation time (at that sample), one at each rejected command, one at the end of the
  stream (OK ``finished``, WARN ``interrupted``, ERROR with the simulation error).
- /drive_voltage, /stage/approach: each command (received or scripted, accepted or
  rejected) at the simulation time it takes effect (``drive_fields``, ``approach_fields``).

All times are simulation time; fields are SI (m, s, V, N).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from micro_osc_sim.beam.stage import resolve_target
from micro_osc_sim.outcome import free_on_substrate
from micro_osc_sim.solver.model import G_GRAVITY

SAMPLES_PER_MESSAGE = 100  # laser samples per LaserDisplacement message (default)
OBJECT_STATE_RATE = 1000.0  # Hz, ObjectState / StageState / Clock (default)
DIAG_PERIOD = 1.0  # s of simulation time between periodic /diagnostics messages
LASER_FRAME = "laser"
SCENE_FRAME = "scene"
# Status names are "<name>: real-time" etc.; run uses the name of the node with its default
# name and namespace, so that a run bag and a node bag look alike.
NODE_NAME = "/micro_osc_sim"
DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2

# Bag topics (the node's relative names with a leading '/').
LASER = "/laser/displacement"
OBJECT = "/object/state"
STAGE = "/stage/state"
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
DRIVE = "/drive_voltage"
APPROACH = "/stage/approach"
STOP = "/stage/stop"
# The support finger's stage of a planar scene (docs/ros_node.md "Planar scenes").
SUPPORT_STAGE = "/support/stage/state"
SUPPORT_APPROACH = "/support/stage/approach"
SUPPORT_STOP = "/support/stage/stop"
# The node's feedback on commands (docs/ros_node.md "Command status").
COMMAND_STATUS = "/command_status"
DRIVE_STATE = "/drive/state"
ACCEPTED, REJECTED, APPLIED, DONE, ABORTED = 0, 1, 2, 3, 4  # CommandStatus.status
# Every command ends in exactly one of these (docs/ros_node.md "Command status").
TERMINAL = (REJECTED, DONE, ABORTED)

# Diagnostic values that depend on the simulation and its stepping only (not on wall time):
# resim compares them, and the levels of every status but the real-time one.
DETERMINISTIC_DIAG_KEYS = ("sim_time_s", "steps", "rejected_steps", "newton_iterations",
                           "events", "failed_newton", "laser_samples", "commands_accepted",
                           "commands_rejected")
REALTIME_STATUS = "real-time"  # the status whose level follows the wall clock
# CONTACT of interfaces.states (ContactState.stick of a y-only scene: in CONTACT).
CONTACT_STATE = 2

# Simulator.validate names scene-command fields; users of the topics know the message fields.
_FIELD_NAMES = (
    ("approach.target", "target"),
    ("drive.amplitude", "amplitude_v"),
    ("drive.frequency", "frequency_hz"),
    ("drive.phase", "phase_rad"),
    ("approach.max_speed", "max_speed"),
    ("approach.x", "target.x"),
    ("approach.y", "target.y"),
    ("approach.z", "target.z"),
)


def to_ns(t: float) -> int:
    """Simulation time t (s) -> integer ns (rounded)."""
    return int(round(t * 1e9))


def stamp(t_ns: int) -> dict:
    """builtin_interfaces/Time fields of t_ns (ns)."""
    return {"sec": int(t_ns // 1_000_000_000), "nanosec": int(t_ns % 1_000_000_000)}


def stamp_ns(st: dict) -> int:
    """Integer ns of builtin_interfaces/Time fields."""
    return int(st["sec"]) * 1_000_000_000 + int(st["nanosec"])


def header(t_ns: int, frame_id: str = "") -> dict:
    """std_msgs/Header fields."""
    return {"stamp": stamp(t_ns), "frame_id": frame_id}


def message_field_text(reason: str) -> str:
    """Rewrite the Simulator's field names (drive.amplitude, …) as message field names."""
    for old, new in _FIELD_NAMES:
        reason = re.sub(rf"\b{re.escape(old)}\b", new, reason)
    # Stage positions come from numpy: print np.float64(v) as v.
    return re.sub(r"np\.float64\(([^)]*)\)", r"\1", reason)


def rejection_text(topic: str, t: float, reason: str) -> str:
    """The one line a rejected command is logged and reported with (topic: relative name)."""
    return f"rejected {topic} at t = {t:.9g} s: {reason}; simulation unchanged"


def state_stride(sample_rate: float, object_state_rate: float) -> int:
    """Laser samples between ObjectState/StageState/Clock messages: max(1, round(f_s / rate))."""
    if not (math.isfinite(object_state_rate) and object_state_rate > 0):
        raise ValueError(f"object_state.rate_hz = {object_state_rate!r} Hz: must be > 0 and "
                         f"finite")
    return max(1, int(round(sample_rate / object_state_rate)))


def advance_step(sample_rate: float, object_state_rate: float) -> float:
    """Step (s) of the advance grid of run, resim and a recording node: one object-state
    period, stride / f_s (= 1 / object_state_rate when that is a whole number of samples)."""
    return state_stride(sample_rate, object_state_rate) / float(sample_rate)


def grid_time(j: int, step: float, ns: bool = True) -> float:
    """The j-th time of the advance grid (s): j·step rounded to whole ns (the stamp
    resolution), so that a command recorded at a grid time comes back from its stamp as the
    very same float. ns=False: j·step unrounded (the grid of bags recorded before
    ``advance_grid = ns``, which resim reproduces)."""
    return round(j * step * 1e9) / 1e9 if ns else j * step


def grid_index(t: float, step: float, ns: bool = True) -> int:
    """The largest integer j with grid_time(j) <= t."""
    j = int(math.floor(t / step))
    while grid_time(j, step, ns) > t:
        j -= 1
    while grid_time(j + 1, step, ns) <= t:
        j += 1
    return j


def grid_after(t: float, step: float, ns: bool = True) -> float:
    """The first grid time strictly after t (s)."""
    return grid_time(grid_index(t, step, ns) + 1, step, ns)


def drive_fields(t: float, amplitude: float, frequency: float, phase: float,
                 enabled: bool, direction: str = "y") -> dict:
    """DriveVoltage fields of a command taking effect at t (s): V, Hz, rad, and the bending
    direction it drives ("y" up-down; "z" left-right, planar scenes only)."""
    return {"header": header(to_ns(t)), "amplitude_v": float(amplitude),
            "frequency_hz": float(frequency), "phase_rad": float(phase),
            "enabled": bool(enabled), "direction": direction or "y"}


def approach_fields(t: float, target, max_speed: float, relative: bool) -> dict:
    """StageApproach fields of a command taking effect at t (s): target (m), max_speed (m/s)."""
    x, y, z = (float(v) for v in target)
    return {"header": header(to_ns(t), SCENE_FRAME), "target": {"x": x, "y": y, "z": z},
            "max_speed": float(max_speed), "relative": bool(relative)}


def command_status_fields(t: float, sequence: int, command_topic: str, command_stamp_ns: int,
                          status: int, reason: str = "",
                          applied_time: float = math.nan, origin: str = "") -> dict:
    """CommandStatus fields at simulation time t (s): the command's node-assigned sequence,
    its topic (relative name), its header stamp as received (ns), ACCEPTED/REJECTED/APPLIED/
    DONE, the rejection reason, and the simulation time it took effect (s, NaN before).
    origin: the header's frame_id, the command's publisher and number ('GID:N', see
    ``ros.dds.origin_text``; empty for the scene's script and stage/move goals)."""
    return {"header": header(to_ns(t), origin), "sequence": int(sequence),
            "command_topic": command_topic, "command_stamp": stamp(int(command_stamp_ns)),
            "status": int(status), "reason": reason, "applied_time": float(applied_time)}


def message_target(target, relative: bool, position) -> tuple[float, float, float]:
    """StageApproach.target (m) of a command whose target axes may be None ('leave alone').

    A message cannot say 'unchanged': an absolute command's omitted axes are written as the
    stage ``position`` now, a relative command's as 0 (a displacement from the origin).
    """
    if relative:
        return resolve_target((0.0, 0.0, 0.0), target, True)
    return resolve_target(position, target, False)


@dataclass
class Health:
    """What /diagnostics reports besides the stream's own counters (from the Simulator's owner).

    counters: the Simulator's counters by name (``solver.layout.Counters.as_dict``);
    wall: wall time (s) since the start; requested_rtf (0 = as fast as possible) and
    achieved_rtf (None: simulation time / wall); the real-time status level and message
    ("" = a default from the requested factor); paused; outcome: the release outcome now
    (``micro_osc_sim.outcome``: released / carried / lost / held / none); steps: a planar
    scene's steps judged so far ((name, outcome), ...; /diagnostics ``step_<name>``).
    """

    counters: dict
    wall: float
    requested_rtf: float = 0.0
    achieved_rtf: float | None = None
    realtime_level: int = DIAG_OK
    realtime_message: str = ""
    paused: bool = False
    outcome: str = ""
    steps: tuple = ()
    # The node's command queue: received commands waiting for their time, and commands lost
    # (refused because the queue was full, or reported lost by DDS); None = not a node.
    commands_pending: int | None = None
    commands_dropped: int | None = None
    # The node's recording failed (a full disk, a file-size limit): the reason, naming the
    # file and what is on disk; then /diagnostics carries a fourth status, "<name>: recording"
    # at ERROR (None: no such status, as in every bag).
    recording_error: str | None = None
    recording_path: str = ""


def diagnostics_fields(t: float, health: Health, name: str, hardware_id: str, *,
                       solver_level: int, solver_message: str, commands_level: int,
                       commands_message: str, accepted: int, rejected: int,
                       last_rejection: str, laser_samples: int) -> dict:
    """DiagnosticArray at simulation time t (s): real-time, solver and commands statuses."""
    wall = float(health.wall)
    achieved = health.achieved_rtf
    if achieved is None:
        achieved = t / wall if wall > 0 else math.inf
    rt_text = health.realtime_message or (
        "as fast as possible" if health.requested_rtf == 0 else
        f"real_time_factor {health.requested_rtf:g}")
    c = health.counters

    def status(level, suffix, message, values):
        return {"level": int(level), "name": f"{name}: {suffix}", "message": message,
                "hardware_id": hardware_id,
                "values": [{"key": k, "value": v} for k, v in values]}

    return {"header": header(to_ns(t)), "status": [
        status(health.realtime_level, REALTIME_STATUS, rt_text, [
            ("sim_time_s", f"{t:.12g}"), ("wall_time_s", f"{wall:.6g}"),
            ("requested_rtf", f"{health.requested_rtf:g}"), ("achieved_rtf", f"{achieved:.4g}"),
            ("paused", str(bool(health.paused)))]),
        status(solver_level, "solver", solver_message, [
            *((k, str(int(v))) for k, v in c.items()),
            ("laser_samples", str(int(laser_samples))), ("outcome", health.outcome),
            *((f"step_{name}", out) for name, out in health.steps)]),
        status(commands_level, "commands", commands_message, [
            ("commands_accepted", str(int(accepted))), ("commands_rejected", str(int(rejected))),
            ("last_rejection", last_rejection),
            *((k, str(int(v))) for k, v in (("commands_pending", health.commands_pending),
                                             ("commands_dropped", health.commands_dropped))
              if v is not None)]),
        *([status(DIAG_ERROR, "recording", health.recording_error, [
            ("path", health.recording_path), ("recording", "stopped")])]
          if health.recording_error else [])]}


def diagnostics_summary(msg: dict) -> dict[str, float]:
    """The simulation-only content of DiagnosticArray fields, as numbers (resim compares it).

    Header stamp; ``level`` = the highest level of the statuses other than real-time (whose
    level follows the wall clock); each DETERMINISTIC_DIAG_KEYS value of any status. (Also
    reads the single-status layout of older bags.)
    """
    out: dict[str, float] = {f"header.stamp.{k}": v for k, v in msg["header"]["stamp"].items()}
    level = 0
    for st in msg["status"]:
        if not str(st["name"]).endswith(f": {REALTIME_STATUS}"):
            lv = st["level"]
            level = max(level, lv[0] if isinstance(lv, (bytes, bytearray)) else int(lv))
        for kv in st["values"]:
            if kv["key"] in DETERMINISTIC_DIAG_KEYS:
                out[kv["key"]] = float(kv["value"])
    out["level"] = level
    return out


class Outputs:
    """Consecutive Samples blocks, commands and health -> (bag topic, fields, log time ns).

    sample_rate (Hz) of the laser; sphere_mass (kg) for the net force's weight term;
    sphere_present: without a sphere no ObjectState is produced. name / hardware_id: of the
    diagnostic statuses. The command counters (accepted, rejected) survive ``reset_stream``.
    """

    def __init__(self, sample_rate: float, sphere_mass: float, sphere_present: bool = True,
                 samples_per_message: int = SAMPLES_PER_MESSAGE,
                 object_state_rate: float = OBJECT_STATE_RATE, name: str = NODE_NAME,
                 hardware_id: str = "micro_osc_sim", sphere_z: float = 0.0):
        self.fs = float(sample_rate)
        self.sphere_z = float(sphere_z)  # m: ObjectState.position_z of a y-only scene
        self.sample_period = 1.0 / self.fs
        self.weight = float(sphere_mass) * G_GRAVITY if sphere_present else 0.0
        self.present = bool(sphere_present)
        self.name = name
        self.hardware_id = hardware_id
        self.set_samples_per_message(samples_per_message)
        self.set_object_state_rate(object_state_rate)
        self.diag_stride = max(1, int(round(self.fs * DIAG_PERIOD)))
        self.accepted = 0
        self.rejected = 0
        self.last_rejection = ""
        self._unreported = 0  # rejections since the last reported /diagnostics
        self.reset_stream()

    # ------------------------------------------------------------------ settings
    def set_samples_per_message(self, n: int) -> None:
        """Laser samples per message (>= 1); takes effect from the next message."""
        if int(n) != n or int(n) < 1:
            raise ValueError(f"laser.samples_per_message = {n!r}: must be an integer >= 1")
        self.samples_per_message = int(n)

    def set_object_state_rate(self, rate_hz: float) -> None:
        """ObjectState/StageState/Clock rate (Hz, > 0), rounded to a whole number of samples."""
        self.stride = state_stride(self.fs, rate_hz)

    @property
    def object_state_rate(self) -> float:
        """The realised ObjectState rate, Hz (f_s / stride)."""
        return self.fs / self.stride

    @property
    def n_buffered(self) -> int:
        """Laser samples waiting for the rest of their message."""
        return len(self._buf_d)

    def reset_counters(self) -> None:
        """Command counters back to 0 (a recording that continues in a new file after a
        reset starts counting again, like its re-simulation)."""
        self.accepted = self.rejected = self._unreported = 0
        self.last_rejection = ""

    def reset_stream(self) -> None:
        """Back to k = 0 with nothing buffered (a reset of the simulation)."""
        self.k_next = 0  # global index of the next sample to arrive
        self._buf_t = np.empty(0)
        self._buf_d = np.empty(0)
        self._buf_s = np.empty(0, np.uint8)
        self._carry_comp = -math.inf  # running max of −g_os since the last ObjectState, m
        self.samples_out = 0  # samples put into laser messages since the reset

    # ------------------------------------------------------------------ samples
    def samples(self, s, health: Callable[[], Health]) -> list[tuple[str, dict, int]]:
        """The messages that Samples ``s`` complete, in log-time order.

        health() is called only when a periodic /diagnostics falls in the block.
        """
        n = len(s)
        if n == 0:
            return []
        k0 = int(round(float(s.t[0]) * self.fs))
        if k0 != self.k_next:  # the Simulator guarantees this; a violation is a bug upstream
            raise RuntimeError(f"laser samples not contiguous: got k = {k0}, expected "
                               f"{self.k_next}")
        self.k_next = k0 + n
        out = self._laser(s)
        states = self._states(s, k0)
        diags = self._periodic(s, k0, health)
        if states or diags:
            out.extend(states)
            out.extend(diags)
            out.sort(key=lambda m: m[2])  # stable: same-time messages keep their order
        return out

    def _laser(self, s) -> list:
        n = self.samples_per_message
        if len(self._buf_d) + len(s) < n:
            self._buf_t = np.concatenate((self._buf_t, s.t))
            self._buf_d = np.concatenate((self._buf_d, s.laser))
            self._buf_s = np.concatenate((self._buf_s, s.status))
            return []
        t = np.concatenate((self._buf_t, s.t))
        d = np.concatenate((self._buf_d, s.laser)).astype(np.float64, copy=False)
        st = np.concatenate((self._buf_s, s.status))
        cut = (len(d) // n) * n
        out = self._blocks(t[:cut], d[:cut], st[:cut], n)
        self._buf_t, self._buf_d, self._buf_s = t[cut:], d[cut:], st[cut:]
        return out

    def _blocks(self, t: np.ndarray, d: np.ndarray, st: np.ndarray, n: int) -> list:
        """LaserDisplacement messages of whole blocks of n samples (vectorised per block)."""
        m = len(d) // n
        status = st.reshape(m, n).max(axis=1).tolist()
        first = t[::n].tolist()
        last = t[n - 1::n].tolist()
        dt = self.sample_period
        self.samples_out += m * n
        return [(LASER, {"header": header(to_ns(first[i]), LASER_FRAME), "sample_period": dt,
                         "displacement": d[i * n:(i + 1) * n], "status": int(status[i])},
                 to_ns(last[i])) for i in range(m)]

    def _states(self, s, k0: int) -> list:
        """ObjectState (with a sphere), StageState and Clock at the samples k % stride == 0."""
        n = len(s)
        idx = np.arange((-k0) % self.stride, n, self.stride)
        if self.present:
            comp = -s.g_os
            if len(idx):
                starts = np.concatenate(([0], idx[:-1] + 1))
                seg = np.maximum.reduceat(comp[:idx[-1] + 1], starts)
                seg[0] = max(seg[0], self._carry_comp)
                tail = comp[idx[-1] + 1:]
                self._carry_comp = float(tail.max()) if len(tail) else -math.inf
                max_comp = np.maximum(seg, 0.0).tolist()
            else:
                self._carry_comp = max(self._carry_comp, float(comp.max()))
        if not len(idx):
            return []
        t_ns = [to_ns(t) for t in s.t[idx].tolist()]
        stage = s.stage[idx].tolist()
        moving = s.moving[idx].tolist()
        out = []
        if self.present:
            # Net force on the sphere (+y): the substrate interface (on the sphere as the upper
            # body), the reaction of the end-effector interface, and the weight.
            force = (s.F_os[idx] - s.F_eo[idx] + self.weight).tolist()
            f_eo, f_os = s.F_eo[idx].tolist(), s.F_os[idx].tolist()
            s_eo = s.s_eo[idx].tolist()
            s_os = s.s_os[idx].tolist()
            y_o, v_o = s.y_o[idx].tolist(), s.v_o[idx].tolist()
            g_eo, g_os = s.g_eo[idx].tolist(), s.g_os[idx].tolist()
        for j, tn in enumerate(t_ns):
            h = header(tn, SCENE_FRAME)
            if self.present:
                se, so = int(s_eo[j]), int(s_os[j])
                out.append((OBJECT, {
                    "header": h, "position": y_o[j], "velocity": v_o[j],
                    "endeffector_gap": g_eo[j], "substrate_gap": g_os[j],
                    "max_substrate_compression": max_comp[j],
                    "endeffector_interface": se, "substrate_interface": so,
                    "on_substrate": free_on_substrate(s_eo[j], s_os[j]),
                    "force": force[j],
                    # The planar fields of a y-only scene: fixed z, no rotation; eo and os,
                    # no tangential contact (stick = in CONTACT).
                    "position_z": self.sphere_z, "position_y": y_o[j], "angle": 0.0,
                    "velocity_z": 0.0, "velocity_y": v_o[j], "angular_velocity": 0.0,
                    "contacts": (
                        {"name": "eo", "interface": se, "gap": g_eo[j],
                         "normal_force": f_eo[j], "friction_force": 0.0,
                         "stick": se == CONTACT_STATE},
                        {"name": "os", "interface": so, "gap": g_os[j],
                         "normal_force": f_os[j], "friction_force": 0.0,
                         "stick": so == CONTACT_STATE})}, tn))
            x, y, z = stage[j]
            out.append((STAGE, {"header": h, "position": {"x": x, "y": y, "z": z},
                                "moving": bool(moving[j])}, tn))
            out.append((CLOCK, {"clock": h["stamp"]}, tn))
        return out

    def _periodic(self, s, k0: int, health) -> list:
        """/diagnostics at the samples k = j·f_s·DIAG_PERIOD, j >= 1."""
        ds = self.diag_stride
        j = max(1, -(-k0 // ds))
        out = []
        while j * ds < k0 + len(s):
            out.append(self.diagnostics(float(s.t[j * ds - k0]), health(),
                                        laser_samples=j * ds + 1))
            j += 1
        return out

    def flush(self) -> list[tuple[str, dict, int]]:
        """The buffered partial laser block as one (shorter) message, or nothing."""
        if not len(self._buf_d):
            return []
        out = self._blocks(self._buf_t, self._buf_d.astype(np.float64, copy=False),
                           self._buf_s, len(self._buf_d))
        self._buf_t, self._buf_d, self._buf_s = np.empty(0), np.empty(0), np.empty(0, np.uint8)
        return out

    # ------------------------------------------------------------------ commands, health
    def command(self, topic: str, fields: dict, t: float, health: Callable[[], Health],
                rejected: str | None = None) -> list[tuple[str, dict, int]]:
        """A command message on ``topic`` at t (s), counted as accepted, or as rejected with the
        line ``rejected`` (then followed by its /diagnostics)."""
        out = [(topic, fields, to_ns(t))]
        if rejected is None:
            self.accepted += 1
        else:
            out.extend(self.rejection(t, rejected, health))
        return out

    def rejection(self, t: float, text: str, health: Callable[[], Health]) -> list:
        """Count a rejected command (text: its line) and report it on /diagnostics at t (s)."""
        self.rejected += 1
        self.last_rejection = text
        self._unreported += 1
        return [self.diagnostics(t, health())]

    def diagnostics(self, t: float, health: Health, solver_level: int = DIAG_OK,
                    solver_message: str = "healthy", report: bool = True,
                    laser_samples: int | None = None) -> tuple[str, dict, int]:
        """/diagnostics at t (s). report=False: a live-only status (the node's wall-clock
        heartbeat) that leaves the 'rejected since the last report' state alone.
        laser_samples: the samples up to t (default: all converted so far, k_next)."""
        warn = self._unreported > 0
        fields = diagnostics_fields(
            t, health, self.name, self.hardware_id, solver_level=solver_level,
            solver_message=solver_message, commands_level=DIAG_WARN if warn else DIAG_OK,
            commands_message=self.last_rejection if warn else
            "no rejected command since the last report", accepted=self.accepted,
            rejected=self.rejected, last_rejection=self.last_rejection,
            laser_samples=self.k_next if laser_samples is None else laser_samples)
        if report:
            self._unreported = 0
        return (DIAGNOSTICS, fields, to_ns(t))

    def finish(self, t: float, health: Health, level: int = DIAG_OK,
               message: str = "finished") -> list[tuple[str, dict, int]]:
        """End of the stream at t (s): the partial laser block and the final /diagnostics."""
        return self.flush() + [self.diagnostics(t, health, level, message)]
