"""Message conversion: ``micro_osc_sim.outputs`` field dicts to rclpy messages (SI units).

The laser samples go in as one ``array.array('d')`` built from the numpy buffer (a memcpy):
the generated setter takes it without a per-element check, so there is no per-sample Python
work anywhere on the publishing path.
"""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from micro_osc_sim_msgs.msg import (
    DriveVoltage,
    LaserDisplacement,
    ObjectState,
    StageApproach,
    StageState,
)
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header


def stamp(t_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds of simulation time."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def stamp_ns(t: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _header(h: dict) -> Header:
    st = h["stamp"]
    return Header(stamp=Time(sec=st["sec"], nanosec=st["nanosec"]), frame_id=h["frame_id"])


def laser_msg(f: dict) -> LaserDisplacement:
    """LaserDisplacement from outputs fields (displacement: a float64 numpy array)."""
    m = LaserDisplacement()
    m.header = _header(f["header"])
    m.sample_period = float(f["sample_period"])
    m.displacement = array.array("d", np.ascontiguousarray(f["displacement"], np.float64).tobytes())
    m.status = int(f["status"])
    return m


def laser_array(m: LaserDisplacement) -> np.ndarray:
    """The displacement samples of a message as a float64 array (m), without a Python loop."""
    return np.frombuffer(m.displacement, dtype=np.float64) if len(m.displacement) else np.empty(0)


def object_state_msg(f: dict) -> ObjectState:
    """ObjectState from outputs fields."""
    return ObjectState(
        header=_header(f["header"]), position=f["position"], velocity=f["velocity"],
        endeffector_gap=f["endeffector_gap"], substrate_gap=f["substrate_gap"],
        max_substrate_compression=f["max_substrate_compression"],
        endeffector_interface=f["endeffector_interface"],
        substrate_interface=f["substrate_interface"], on_substrate=f["on_substrate"],
        force=f["force"])


def stage_state_msg(f: dict) -> StageState:
    """StageState from outputs fields."""
    p = f["position"]
    return StageState(header=_header(f["header"]), position=Point(x=p["x"], y=p["y"], z=p["z"]),
                      moving=f["moving"])


def clock_msg(f: dict) -> Clock:
    """rosgraph_msgs/Clock from outputs fields."""
    st = f["clock"]
    return Clock(clock=Time(sec=st["sec"], nanosec=st["nanosec"]))


def diagnostics_msg(f: dict) -> DiagnosticArray:
    """DiagnosticArray from outputs fields (levels 0/1/2 as the message's byte constants)."""
    return DiagnosticArray(header=_header(f["header"]), status=[
        DiagnosticStatus(level=bytes([st["level"]]), name=st["name"], message=st["message"],
                         hardware_id=st["hardware_id"],
                         values=[KeyValue(key=kv["key"], value=kv["value"])
                                 for kv in st["values"]])
        for st in f["status"]])


def drive_msg(amplitude_v: float, frequency_hz: float, phase_rad: float = 0.0,
              enabled: bool = True) -> DriveVoltage:
    """DriveVoltage (V, Hz, rad); the stamp is left 0: the node applies it on receipt."""
    return DriveVoltage(amplitude_v=float(amplitude_v), frequency_hz=float(frequency_hz),
                        phase_rad=float(phase_rad), enabled=bool(enabled))


def approach_msg(x: float, y: float, z: float, max_speed: float,
                 relative: bool = False) -> StageApproach:
    """StageApproach (target m, max_speed m/s, +inf = jump); stamp left 0 (applied on receipt)."""
    return StageApproach(target=Point(x=float(x), y=float(y), z=float(z)),
                         max_speed=float(max_speed), relative=bool(relative))
