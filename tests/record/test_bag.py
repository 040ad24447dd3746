"""A bag from `micro-osc-sim run`, decoded by two independent readers (rosbags, mcap-ros2).

Expected values come from the scene and the message contract, not from the recorder: the
laser at 1e5 Hz in blocks of 100 (1251 samples in 12.5 ms -> 13 messages), object/stage/clock
at 1 kHz (t = 0..12 ms -> 13), the scripted commands, one rejection, one final diagnostics.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

import micro_osc_sim
from micro_osc_sim.interfaces.states import CONTACT, FLYING
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.scene.schema import Scene
from tests.record.conftest import COMMANDS

TYPES = {
    "/laser/displacement": "micro_osc_sim_msgs/msg/LaserDisplacement",
    "/object/state": "micro_osc_sim_msgs/msg/ObjectState",
    "/stage/state": "micro_osc_sim_msgs/msg/StageState",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/drive_voltage": "micro_osc_sim_msgs/msg/DriveVoltage",
    "/stage/approach": "micro_osc_sim_msgs/msg/StageApproach",
}
COUNTS = {"/laser/displacement": 13, "/object/state": 13, "/stage/state": 13, "/clock": 13,
          "/diagnostics": 2, "/drive_voltage": 1, "/stage/approach": 2}
NS = 1_000_000_000


def _rosbags(path: Path):
    """[(topic, msgtype, log time ns, message)] in file order, decoded by rosbags."""
    out = []
    with AnyReader([path]) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        counts = {c.topic: c.msgcount for c in r.connections}
        for c, t, raw in r.messages():
            out.append((c.topic, c.msgtype, t, r.deserialize(raw, c.msgtype)))
    return out, types, counts


def _stamp_ns(h) -> int:
    return h.stamp.sec * NS + h.stamp.nanosec


def test_rosbags_reads_every_message(recorded):
    bag, _, _ = recorded
    msgs, types, counts = _rosbags(bag)
    assert types == TYPES
    assert counts == COUNTS
    assert Counter(m[0] for m in msgs) == COUNTS
    log = [m[2] for m in msgs]
    assert log == sorted(log)  # file order is log-time order
    by = {t: [m for m in msgs if m[0] == t] for t in TYPES}
    for t in ("/laser/displacement", "/object/state", "/stage/state", "/clock"):
        times = [m[2] for m in by[t]]
        assert all(b > a for a, b in zip(times, times[1:], strict=False)), t

    # Laser: stamp = first sample k·10 µs, 100 samples each, 1251 in all, logged at the last.
    laser = by["/laser/displacement"]
    assert [len(m[3].displacement) for m in laser] == [100] * 12 + [51]
    for i, (_, _, log_t, m) in enumerate(laser):
        assert _stamp_ns(m.header) == i * 1_000_000
        assert m.sample_period == 1e-5 and m.status == m.STATUS_OK == 0
        assert log_t == _stamp_ns(m.header) + (len(m.displacement) - 1) * 10_000
    # Object/stage/clock on the 1 kHz grid, the clock equal to the states' stamps.
    for name in ("/object/state", "/stage/state"):
        assert [_stamp_ns(m[3].header) for m in by[name]] == [k * 1_000_000 for k in range(13)]
    assert [m[3].clock.sec * NS + m[3].clock.nanosec for m in by["/clock"]] == \
        [k * 1_000_000 for k in range(13)]


def test_message_contents_follow_scene_and_commands(recorded):
    bag, _, _ = recorded
    msgs, _, _ = _rosbags(bag)
    by = {t: [m for m in msgs if m[0] == t] for t in TYPES}
    scene = load_scene("paper_5v", [COMMANDS])
    # Stage: z = 5 mm beside the sphere until the approach at 12.1 ms, then 0; jumps only.
    for _, _, _, m in by["/stage/state"]:
        t = _stamp_ns(m.header) / NS
        assert (m.position.x, m.position.y) == (0.0, 0.0)
        assert m.position.z == (0.005 if t < 0.0121 else 0.0)
        assert not m.moving
    # Commands at their scripted times; the rejected one is recorded as received.
    (drv,) = by["/drive_voltage"]
    assert drv[2] == 5_000_000 and _stamp_ns(drv[3].header) == 5_000_000
    assert (drv[3].amplitude_v, drv[3].frequency_hz, drv[3].phase_rad, drv[3].enabled) == \
        (6.0, 3598.0, 0.0, True)
    a1, a2 = by["/stage/approach"]
    assert a1[2] == 3_000_000 and (a1[3].target.x, a1[3].target.y, a1[3].target.z) == \
        (1.0, 0.0, 0.005)
    assert a2[2] == 12_100_000 and (a2[3].target.x, a2[3].target.y, a2[3].target.z) == \
        (0.0, 0.0, 0.0)
    assert a2[3].max_speed == float("inf") and not a2[3].relative
    # Diagnostics (the node's layout: real-time, solver, commands): the rejection (commands
    # WARN, naming the message field and the limit), then the final status.
    d1, d2 = by["/diagnostics"]
    names = ["/micro_osc_sim: real-time", "/micro_osc_sim: solver", "/micro_osc_sim: commands"]
    assert [st.name for st in d1[3].status] == names == [st.name for st in d2[3].status]
    assert d1[2] == 3_000_000 and [st.level for st in d1[3].status] == [0, 0, 1]
    assert d1[3].status[2].message.startswith("rejected stage/approach at t = 0.003 s: "
                                              "target.x = 1.0 m is outside the stage travel")
    assert d2[2] == 12_500_000 and [st.level for st in d2[3].status] == [0, 0, 0]
    assert d2[3].status[1].message == "finished"
    vals = {kv.key: kv.value for st in d2[3].status for kv in st.values}
    assert float(vals["sim_time_s"]) == 0.0125 and vals["commands_rejected"] == "1"
    assert vals["commands_accepted"] == "2" and vals["laser_samples"] == "1251"
    assert float(vals["achieved_rtf"]) > 0 and int(vals["steps"]) > 0
    # The sphere rests on the substrate before the approach: net force zero (equilibrium
    # against its weight m_o g ~ 9e-8 N), compression = -g_os > 0, states FLYING/CONTACT.
    weight = scene.sphere.mass * 9.80665
    for _, _, _, m in by["/object/state"][:12]:
        assert abs(m.force) < 1e-6 * weight
        assert m.velocity == 0.0 and m.on_substrate
        assert (m.endeffector_interface, m.substrate_interface) == (FLYING, CONTACT)
        assert m.substrate_gap < 0 and m.max_substrate_compression == -m.substrate_gap
        assert abs(m.position + m.substrate_gap - (scene.y_s - scene.sphere.radius)) < 1e-18
    for _, _, _, m in by["/object/state"]:
        assert m.max_substrate_compression >= max(-m.substrate_gap, 0.0)


def test_mcap_ros2_agrees_with_rosbags(recorded):
    bag, _, _ = recorded
    ref, _, _ = _rosbags(bag)
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        got = [(ch.topic, sch.name, msg.log_time, dec, sch, ch)
               for sch, ch, msg, dec in reader.iter_decoded_messages(log_time_order=False)]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert header.profile == "ros2"
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert summary.statistics.message_count == sum(COUNTS.values())
    assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
    hdr = "=" * 80 + "\nMSG: std_msgs/Header\n"
    assert all(hdr in s.data.decode() for s in summary.schemas.values()
               if s.name != "rosgraph_msgs/msg/Clock")
    assert len(got) == len(ref)
    for (ta, typ_a, la, a), (tb, typ_b, lb, b, _, _) in zip(ref, got, strict=True):
        assert (ta, typ_a, la) == (tb, typ_b, lb)
        if ta == "/laser/displacement":
            assert np.array_equal(np.asarray(a.displacement), np.asarray(b.displacement))
            assert _stamp_ns(a.header) == _stamp_ns(b.header)
        elif ta == "/object/state":
            for k in ("position", "velocity", "endeffector_gap", "substrate_gap",
                      "max_substrate_compression", "endeffector_interface",
                      "substrate_interface", "on_substrate", "force"):
                assert getattr(a, k) == getattr(b, k), k
    # Metadata: the scene as loaded (with the --set), the version, the revision.
    md = metadata["micro_osc_sim"]
    assert Scene.model_validate(json.loads(md["scene"])) == load_scene("paper_5v", [COMMANDS])
    assert md["software_version"] == micro_osc_sim.__version__
    assert md["git_revision"] == "unknown" or re.fullmatch(r"[0-9a-f]{40}", md["git_revision"])
    assert md["scripted_commands"] == "on_topics"


def test_laser_topic_equals_the_simulator(recorded):
    """The published displacement is the simulator's laser reading, sample for sample: exact
    in free flight; after the approach within the integrator's tolerance (the recorded run
    restarts steps on its 1 ms grid, a single advance() does not)."""
    from micro_osc_sim.record.plot import laser_series
    from micro_osc_sim.record.reader import read_bag
    from micro_osc_sim.simulator import Simulator

    bag, _, _ = recorded
    t, d = laser_series(read_bag(bag))
    s = Simulator(load_scene("paper_5v", [COMMANDS])).advance(0.0125)
    assert np.allclose(t, s.t, rtol=0, atol=1e-15)
    pre = s.t < 0.0121
    assert np.max(np.abs(d[pre] - s.laser[pre])) <= 1e-18
    assert np.max(np.abs(d - s.laser)) <= 1e-4 * np.max(np.abs(s.laser))
