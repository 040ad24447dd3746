"""Topics, message types and rosbag2-style ``ros2msg`` schemas of the recorded bags.

A schema is the concatenated definition rosbag2 writes: the type's own .msg text, then each
dependency once, depth first, as ``"\\n" + "=" * 80 + "\\nMSG: pkg/Name\\n" + text``.
Definitions come from the embedded copies (``_msg_text``) or, for other types, from the
``share/<pkg>/msg/<Name>.msg`` files of an installed ROS 2 (AMENT_PREFIX_PATH, sys.prefix).
"""

from __future__ import annotations

import os
import re
import sys
from functools import cache
from pathlib import Path

from micro_osc_sim.record._msg_text import MSG_TEXT

SEPARATOR = "=" * 80

# Bag topic -> message type: the node's topics (INTERFACES.md) with a leading '/'.
TOPICS: dict[str, str] = {
    "/laser/displacement": "micro_osc_sim_msgs/msg/LaserDisplacement",
    "/object/state": "micro_osc_sim_msgs/msg/ObjectState",
    "/stage/state": "micro_osc_sim_msgs/msg/StageState",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/drive_voltage": "micro_osc_sim_msgs/msg/DriveVoltage",
    "/stage/approach": "micro_osc_sim_msgs/msg/StageApproach",
    "/stage/stop": "std_msgs/msg/Empty",
    "/command_status": "micro_osc_sim_msgs/msg/CommandStatus",
    "/drive/state": "micro_osc_sim_msgs/msg/DriveVoltage",
    "/service_calls": "std_msgs/msg/String",
    # The support finger's stage (planar scenes: docs/ros_node.md "Planar scenes").
    "/support/stage/state": "micro_osc_sim_msgs/msg/StageState",
    "/support/stage/approach": "micro_osc_sim_msgs/msg/StageApproach",
    "/support/stage/stop": "std_msgs/msg/Empty",
}
OUTPUT_TOPICS = ("/laser/displacement", "/object/state", "/stage/state", "/clock",
                 "/diagnostics")
# A planar scene's output beside OUTPUT_TOPICS: the support finger's stage.
SUPPORT_STATE = "/support/stage/state"
# Every command topic (the support finger's: planar scenes; a y-only node rejects them).
COMMAND_TOPICS = ("/drive_voltage", "/stage/approach", "/stage/stop", "/support/stage/approach",
                  "/support/stage/stop")
# The node's feedback on commands (not produced by run, not compared by resim).
FEEDBACK_TOPICS = ("/command_status", "/drive/state")
# What ``run`` records (the node records every topic of TOPICS).
RUN_TOPICS = {t: TOPICS[t] for t in OUTPUT_TOPICS + ("/drive_voltage", "/stage/approach")}
# ... and of a planar scene (its script may also move the support finger).
PLANAR_RUN_TOPICS = {t: TOPICS[t] for t in (
    "/laser/displacement", "/object/state", "/stage/state", SUPPORT_STATE, "/clock",
    "/diagnostics", "/drive_voltage", "/stage/approach", "/support/stage/approach")}
# A recording node's service calls ("reset", "zero_laser", "pause true|false", "step DT"), at
# the simulation time they took effect: bag-only, replayed by resim.
SERVICE_CALLS = "/service_calls"

# The message packages a bag's types may come from: ``play`` imports the Python module of a
# type, so a type outside these (or not of the form pkg/msg/Name) is reported and skipped,
# never imported (a file must not choose what code runs).
KNOWN_PACKAGES = frozenset({"micro_osc_sim_msgs", "rosgraph_msgs", "diagnostic_msgs", "std_msgs",
                            "builtin_interfaces", "geometry_msgs"})
_TYPE_RE = re.compile(r"^([a-z][a-z0-9_]*)/msg/([A-Z][A-Za-z0-9]*)$")


def known_type(type_name: str) -> bool:
    """True if ``type_name`` is 'pkg/msg/Name' with pkg one of KNOWN_PACKAGES."""
    m = _TYPE_RE.match(type_name or "")
    return bool(m) and m.group(1) in KNOWN_PACKAGES


PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}

# rosbag2's QoS description (channel metadata ``offered_qos_profiles``, rosbag2 format 9).
_INFINITE = "{sec: 9223372036, nsec: 854775807}"
_ZERO = "{sec: 0, nsec: 0}"


def qos_yaml(reliable: bool = True, transient_local: bool = False, depth: int = 10) -> str:
    """YAML of one offered QoS profile, as rosbag2 stores it per channel."""
    return (f"- history: keep_last\n  depth: {depth}\n"
            f"  reliability: {'reliable' if reliable else 'best_effort'}\n"
            f"  durability: {'transient_local' if transient_local else 'volatile'}\n"
            f"  deadline: {_INFINITE}\n  lifespan: {_INFINITE}\n  liveliness: automatic\n"
            f"  liveliness_lease_duration: {_INFINITE}\n"
            f"  avoid_ros_namespace_conventions: false")


def bag_topic(topic: str) -> str:
    """The name a topic has in the bag: absolute (leading '/')."""
    return topic if topic.startswith("/") else "/" + topic


def topic_type(topic: str) -> str | None:
    """The message type of a known topic, also under a namespace (/ns/laser/displacement)."""
    t = bag_topic(topic)
    if t in TOPICS:
        return TOPICS[t]
    for name, typ in TOPICS.items():
        if t.endswith(name) and name != "/clock" and name != "/diagnostics":
            return typ
    return None


def normalize_type(name: str) -> str:
    """'pkg/Name' or 'pkg/msg/Name' -> 'pkg/msg/Name'."""
    parts = name.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3:
        return name
    raise ValueError(f"message type {name!r} is not of the form pkg/msg/Name")


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
            if p]
    dirs.append(Path(sys.prefix) / "share")
    return dirs


@cache
def message_text(type_name: str) -> str:
    """The .msg text of a type ('pkg/msg/Name'); KeyError naming the type if not found."""
    full = normalize_type(type_name)
    if full in MSG_TEXT:
        return MSG_TEXT[full]
    pkg, _, name = full.split("/")
    for d in _share_dirs():
        p = d / pkg / "msg" / f"{name}.msg"
        if p.is_file():
            return p.read_text()
    raise KeyError(f"no message definition for {full} (not embedded, and no "
                   f"share/{pkg}/msg/{name}.msg under AMENT_PREFIX_PATH or {sys.prefix})")


_FIELD = re.compile(r"^\s*([A-Za-z][\w/]*)(?:<=\d+)?(?:\[[^\]]*\])?\s+[A-Za-z]\w*")


def dependencies(type_name: str) -> list[str]:
    """Types ('pkg/msg/Name') that the fields of ``type_name`` use directly, in order."""
    pkg = normalize_type(type_name).split("/")[0]
    out: list[str] = []
    for line in message_text(type_name).splitlines():
        line = line.split("#", 1)[0]
        m = _FIELD.match(line)
        if not m or "=" in line:
            continue  # comment, blank, or a constant (TYPE NAME=value)
        base = m.group(1)
        if base in PRIMITIVES:
            continue
        dep = "std_msgs/msg/Header" if base == "Header" else (
            normalize_type(base) if "/" in base else f"{pkg}/msg/{base}")
        if dep not in out:
            out.append(dep)
    return out


@cache
def full_definition(type_name: str) -> str:
    """rosbag2's concatenated ``ros2msg`` schema of a type, dependencies depth first, once."""
    root = normalize_type(type_name)
    seen = {root}

    def walk(t: str) -> str:
        text = message_text(t)
        for dep in dependencies(t):
            if dep not in seen:
                seen.add(dep)
                pkg, _, name = dep.split("/")
                text += f"\n{SEPARATOR}\nMSG: {pkg}/{name}\n" + walk(dep)
        return text

    return walk(root)
