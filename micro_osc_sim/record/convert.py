"""Simulator outputs and commands -> ROS 2 message fields (plain dicts), as the node publishes them.

``SampleConverter`` turns consecutive ``Samples`` blocks into the output topics:
- /laser/displacement: blocks of ``samples_per_message`` laser samples (default 100); header
  stamp = first sample's time; logged at the last sample's time (when the block is complete);
- /object/state, /stage/state, /clock: at ``object_state_rate`` (Hz, default 1000), on the
  laser samples whose index k crosses a multiple of sample_rate / object_state_rate;
  ``max_substrate_compression`` = max(0, max -g_os) over the samples since the previous
  message (that one excluded, this one included).
Diagnostics (``diagnostics_fields``) and commands (``drive_fields``, ``approach_fields``)
are built here too, so the node and ``run`` write the same messages.
All times are simulation time; fields are SI (m, s, V, N).
"""

from __future__ import annotations

import math

import numpy as np

from micro_osc_sim.interfaces.states import CONTACT, FLYING
from micro_osc_sim.solver.model import G_GRAVITY

SAMPLES_PER_MESSAGE = 100  # laser samples per LaserDisplacement message (node default)
OBJECT_STATE_RATE = 1000.0  # Hz, ObjectState / StageState / Clock (node default)
LASER_FRAME = "laser"
SCENE_FRAME = "scene"
DIAG_NAME = "micro_osc_sim: simulator"
DIAG_HARDWARE_ID = "micro_osc_sim"
DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2
# Diagnostic values that depend on the simulation only (not on wall time): resim compares them.
DETERMINISTIC_DIAG_KEYS = ("sim_time_s", "steps", "rejected_steps", "newton_iterations",
                           "events", "failed_newton", "commands_rejected")


def to_ns(t: float) -> int:
    """Simulation time t (s) -> integer ns (rounded)."""
    return int(round(t * 1e9))


def stamp(t_ns: int) -> dict:
    """builtin_interfaces/Time fields of t_ns (ns)."""
    return {"sec": int(t_ns // 1_000_000_000), "nanosec": int(t_ns % 1_000_000_000)}


def header(t_ns: int, frame_id: str = "") -> dict:
    """std_msgs/Header fields."""
    return {"stamp": stamp(t_ns), "frame_id": frame_id}


def drive_fields(t: float, amplitude: float, frequency: float, phase: float,
                 enabled: bool) -> dict:
    """DriveVoltage fields of a command taking effect at t (s): V, Hz, rad."""
    return {"header": header(to_ns(t)), "amplitude_v": float(amplitude),
            "frequency_hz": float(frequency), "phase_rad": float(phase),
            "enabled": bool(enabled)}


def approach_fields(t: float, target, max_speed: float, relative: bool) -> dict:
    """StageApproach fields of a command taking effect at t (s): target (m), max_speed (m/s)."""
    x, y, z = (float(v) for v in target)
    return {"header": header(to_ns(t), SCENE_FRAME), "target": {"x": x, "y": y, "z": z},
            "max_speed": float(max_speed), "relative": bool(relative)}


def diagnostics_fields(t: float, wall: float, counters, commands_rejected: int,
                       level: int = DIAG_OK, message: str = "running") -> dict:
    """DiagnosticArray at sim time t (s): real-time factor t/wall, solver counters."""
    rtf = t / wall if wall > 0 else math.inf
    c = counters.as_dict()
    values = {"sim_time_s": f"{t:.9g}", "wall_time_s": f"{wall:.6g}",
              "real_time_factor": f"{rtf:.6g}",
              **{k: str(v) for k, v in c.items()},
              "commands_rejected": str(int(commands_rejected))}
    status = {"level": level, "name": DIAG_NAME, "message": message,
              "hardware_id": DIAG_HARDWARE_ID,
              "values": [{"key": k, "value": v} for k, v in values.items()]}
    return {"header": header(to_ns(t)), "status": [status]}


class SampleConverter:
    """Consecutive Samples blocks -> (topic, fields, log time ns) of the output topics."""

    def __init__(self, sample_rate: float, sphere_mass: float, sphere_present: bool = True,
                 samples_per_message: int = SAMPLES_PER_MESSAGE,
                 object_state_rate: float = OBJECT_STATE_RATE):
        """sample_rate (Hz) of the laser; sphere_mass (kg) for the net force's weight term."""
        if samples_per_message < 1:
            raise ValueError(f"samples_per_message = {samples_per_message}: must be >= 1")
        if not 0 < object_state_rate <= sample_rate:
            raise ValueError(f"object_state_rate = {object_state_rate} Hz: must be in "
                             f"(0, laser sample rate {sample_rate}] Hz")
        self.fs = float(sample_rate)
        self.n_batch = int(samples_per_message)
        self.rate = float(object_state_rate)
        self.weight = sphere_mass * G_GRAVITY
        self.present = sphere_present
        self._buf_t: list[np.ndarray] = []
        self._buf_d: list[np.ndarray] = []
        self._buf_s: list[np.ndarray] = []
        self._n_buf = 0
        self._comp = 0.0  # running max of -g_os since the last ObjectState
        self._last_tick = -1

    def _ticks(self, k: np.ndarray) -> np.ndarray:
        """Bool mask: sample k is an ObjectState sample (k·rate/fs crosses an integer)."""
        m = np.floor(k * (self.rate / self.fs) + 1e-9).astype(np.int64)
        prev = np.concatenate([[self._last_tick], m[:-1]])
        return m > prev

    def convert(self, s, stage_moving) -> list[tuple[str, dict, int]]:
        """Messages for Samples ``s``; stage_moving(t) -> bool gives StageState.moving."""
        out: list[tuple[str, dict, int]] = []
        n = len(s)
        if n == 0:
            return out
        out.extend(self._laser(s))
        k = np.rint(s.t * self.fs).astype(np.int64)
        tick = self._ticks(k)
        comp = -s.g_os if self.present else np.zeros(n)
        idx = np.flatnonzero(tick)
        start = 0
        for i in idx:
            seg = comp[start:i + 1]
            mx = max(self._comp, float(np.max(seg)) if len(seg) else 0.0)
            out.extend(self._tick_messages(s, int(i), max(mx, 0.0), stage_moving))
            self._comp = 0.0
            start = i + 1
        if start < n:
            self._comp = max(self._comp, float(np.max(comp[start:])))
        self._last_tick = int(np.floor(k[-1] * (self.rate / self.fs) + 1e-9))
        return out

    def _tick_messages(self, s, i: int, comp: float, stage_moving):
        t = float(s.t[i])
        t_ns = to_ns(t)
        s_eo, s_os = int(s.s_eo[i]), int(s.s_os[i])
        if self.present:
            force = float(s.F_os[i]) - float(s.F_eo[i]) + self.weight
        else:
            force = math.nan
        obj = {"header": header(t_ns, SCENE_FRAME), "position": float(s.y_o[i]),
               "velocity": float(s.v_o[i]), "endeffector_gap": float(s.g_eo[i]),
               "substrate_gap": float(s.g_os[i]), "max_substrate_compression": comp,
               "endeffector_interface": s_eo, "substrate_interface": s_os,
               "on_substrate": bool(self.present and s_os == CONTACT and s_eo == FLYING),
               "force": force}
        x, y, z = (float(v) for v in s.stage[i])
        stage = {"header": header(t_ns, SCENE_FRAME), "position": {"x": x, "y": y, "z": z},
                 "moving": bool(stage_moving(t))}
        return [("/object/state", obj, t_ns), ("/stage/state", stage, t_ns),
                ("/clock", {"clock": stamp(t_ns)}, t_ns)]

    def _laser(self, s) -> list[tuple[str, dict, int]]:
        self._buf_t.append(s.t)
        self._buf_d.append(s.laser)
        self._buf_s.append(s.status)
        self._n_buf += len(s)
        if self._n_buf < self.n_batch:
            return []
        t = np.concatenate(self._buf_t)
        d = np.concatenate(self._buf_d)
        st = np.concatenate(self._buf_s)
        n_full = (len(t) // self.n_batch) * self.n_batch
        out = [self._laser_msg(t[a:a + self.n_batch], d[a:a + self.n_batch],
                               st[a:a + self.n_batch]) for a in range(0, n_full, self.n_batch)]
        self._buf_t, self._buf_d, self._buf_s = [t[n_full:]], [d[n_full:]], [st[n_full:]]
        self._n_buf = len(t) - n_full
        return out

    def _laser_msg(self, t, d, st) -> tuple[str, dict, int]:
        msg = {"header": header(to_ns(float(t[0])), LASER_FRAME), "sample_period": 1.0 / self.fs,
               "displacement": d.astype(float).tolist(), "status": int(np.max(st))}
        return ("/laser/displacement", msg, to_ns(float(t[-1])))

    def finish(self) -> list[tuple[str, dict, int]]:
        """The last, partial laser block (if any samples are left)."""
        if self._n_buf == 0:
            return []
        t = np.concatenate(self._buf_t)
        d = np.concatenate(self._buf_d)
        st = np.concatenate(self._buf_s)
        self._buf_t, self._buf_d, self._buf_s, self._n_buf = [], [], [], 0
        return [self._laser_msg(t, d, st)]
