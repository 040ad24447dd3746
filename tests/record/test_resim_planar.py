"""resim of planar (pick-and-place) bags: a `run` bag of pick_5v re-simulates identically
through the planar run's own session and loop; a copy whose recorded output was altered (one
ulp of one planar field) is reported DIFFERENT (exit 1), one without the stepping metadata
(older planar bags) still re-simulates identically; a bag the node recorded with every
command on its topic (the support finger's approach and stop included, a rejected one, a
stamped drive change of direction, a pushing-finger stop) re-simulates identically."""

from __future__ import annotations

import contextlib
import io
import math
import re
from collections import Counter

import numpy as np
import pytest

from micro_osc_sim.cli import main
from micro_osc_sim.record.reader import fields, read_bag
from micro_osc_sim.record.recorder import BagRecorder
from micro_osc_sim.record.resim import recorded_commands, resim

DURATION = 0.012  # s: the support finger's approach (from 0.5 ms), the pushing finger's (10 ms)
RUN_TOPICS = {"/clock", "/diagnostics", "/laser/displacement", "/object/state", "/stage/state",
              "/support/stage/state", "/stage/approach", "/support/stage/approach"}


def _identical(rep: dict) -> None:
    assert rep["ok"], {t: r for t, r in rep["topics"].items() if not r["ok"]}
    for topic, r in rep["topics"].items():
        assert r["recorded"] == r["resim"] > 0, topic
        assert all(v == 0 for v in r["max_abs_diff"].values()), (topic, r["max_abs_diff"])
        assert not r["mismatched_fields"], topic


def _states(out: str) -> dict[str, str]:
    """{topic: identical | within tolerance | DIFFERENT} of resim's printed report."""
    return {m[1]: m[2] for m in re.finditer(
        r"^  (/\S+)\s+\d+ recorded\s+\d+ resim\s+(identical|within tolerance|DIFFERENT)$",
        out, re.M)}


@pytest.fixture(scope="module")
def planar_bag(tmp_path_factory):
    """The bag of `run pick_5v` for DURATION s (the scene's script on its command topics)."""
    out = tmp_path_factory.mktemp("resim_planar") / "pick.json"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["run", "pick_5v", "--set", f"duration={DURATION}", "--out", str(out)])
    assert rc == 0, buf.getvalue()
    return out.with_suffix(".mcap")


def test_run_bag_of_a_planar_scene_resims_identically(planar_bag, capsys):
    bag = read_bag(planar_bag)
    assert bag.planar and bag.info["advance_grid"] == "ns"
    assert [type(a).__name__ for _, a in recorded_commands(bag)] == [
        "SupportMove", "ApproachCommand"]
    rep = resim(planar_bag)
    assert set(rep["topics"]) == RUN_TOPICS
    _identical(rep)
    assert rep["topics"]["/object/state"]["recorded"] == 13  # 1 kHz, t = 0 .. 12 ms
    assert main(["resim", str(planar_bag)]) == 0
    out = capsys.readouterr()
    assert _states(out.out) == dict.fromkeys(RUN_TOPICS, "identical")
    assert "identical within tolerance" in out.out and "planar" not in out.err


def _altered_copy(src, dst, topic: str | None = None, index: int = 0, edit=None,
                  info=dict) -> None:
    """A copy of bag ``src`` written with BagRecorder (its topics; the metadata ``info(md)``),
    message ``index`` of ``topic`` changed by ``edit(fields) -> fields``."""
    bag = read_bag(src)
    rec = BagRecorder(dst, info(dict(bag.info)), topics=dict(bag.channels))
    k = 0
    for m in bag.messages:
        f = fields(m.msg)
        if m.topic == topic:
            if k == index:
                f = edit(f)
            k += 1
        rec.write_message(m.topic, f, m.log_time)
    rec.close()
    assert rec.error is None and (topic is None or k > index)


def test_planar_bag_without_the_stepping_keys_resims_identically(planar_bag, tmp_path):
    """Planar `run` bags before this release had no samples_per_message,
    object_state_rate_hz, advance_step_s, advance_grid: their defaults, the whole-ns grid."""
    old = tmp_path / "old.mcap"
    keys = ("samples_per_message", "object_state_rate_hz", "advance_step_s", "advance_grid")
    _altered_copy(planar_bag, old, info=lambda md: {k: v for k, v in md.items()
                                                    if k not in keys})
    assert not set(keys) & set(read_bag(old).info)
    _identical(resim(old))


def test_altered_planar_output_is_reported_different(planar_bag, tmp_path, capsys):
    """One ulp of the sphere's rotation (a planar-only field) in one /object/state."""
    bad = tmp_path / "altered.mcap"

    def nudge(f):
        f["angle"] = float(np.nextafter(f["angle"], math.inf))
        return f

    _altered_copy(planar_bag, bad, "/object/state", 7, nudge)
    assert main(["resim", str(bad)]) == 1
    out = capsys.readouterr().out
    states = _states(out)
    assert states.pop("/object/state") == "DIFFERENT"
    assert states == dict.fromkeys(RUN_TOPICS - {"/object/state"}, "identical")
    assert re.search(r"^      angle\s+max \|diff\| \S+ .*OUT OF TOLERANCE$", out, re.M), out
    rep = resim(bad)
    assert not rep["ok"] and rep["topics"]["/object/state"]["failed_fields"] == ["angle"]


@pytest.mark.dds
@pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")
def test_node_bag_of_a_planar_scene_with_commands_on_topics_resims_identically(sim, tmp_path):
    """The node (pick_5v without its script, in lockstep) records every command a controller
    sends on its topic (and its step calls on service_calls: each flushes the laser block);
    resim replays them through the planar command path."""
    pytest.importorskip("rclpy", reason="ROS 2 (rclpy) is not installed (docs/ros_install.md)")
    from micro_osc_sim_msgs.msg import StageApproach
    from std_msgs.msg import Empty

    from micro_osc_sim.ros.convert import approach_msg, drive_msg
    from micro_osc_sim.ros.qos import COMMAND_SUB_QOS

    path = tmp_path / "node.mcap"
    c = sim("pick_5v", **{"record.path": str(path), "scene_script": False})
    node = c.client
    c._pubs["support/stage/approach"] = node.create_publisher(
        StageApproach, "support/stage/approach", COMMAND_SUB_QOS)
    c._pubs["support/stage/stop"] = node.create_publisher(Empty, "support/stage/stop",
                                                          COMMAND_SUB_QOS)
    c._wait(lambda: all(p.get_subscription_count() > 0 for p in c._pubs.values()),
            "the node's support/stage topics")
    c.step(0.5e-3)
    # The support finger towards the sphere (stamped), the pushing finger up 1 um (now), and a
    # support move along x (refused: a planar scene keeps the stages' x).
    sup = c._publish("support/stage/approach",
                     approach_msg(0.0, 1.7415e-4, 1.597e-3, 1e-2), at=0.6e-3)
    push = c.approach(0.0, -1e-6, 0.0, max_speed=1e-3, relative=True)
    bad = c._publish("support/stage/approach", approach_msg(1e-3, 0.0, 0.0, 1e-2, True), None)
    c.step(1e-3)
    c.wait_applied(sup)
    c.wait_applied(push)
    c.assert_rejected(bad, "target.x")
    halt = c._publish("support/stage/stop", Empty(), None)
    stop = c.stop()
    # Up-down drive from 2.5 ms (stamped; the scene's drive is left-right).
    drive = c._publish("drive_voltage", drive_msg(3.0, 3598.015798478478, direction="y"),
                       at=2.5e-3)
    c.step(0.7e-3)  # off the grid
    c.wait_applied(halt)
    c.wait_applied(stop)
    c.step(1.3e-3)
    c.wait_applied(drive)
    c.node.close_sinks()

    bag = read_bag(path)
    assert bag.finished and bag.planar
    # (Across topics the node keeps DDS arrival order: compared as a multiset.)
    cmds = Counter(type(a).__name__ for _, a in recorded_commands(bag))
    assert cmds == {"ApproachCommand": 1, "SupportMove": 2, "StopSupport": 1, "StopStage": 1,
                    "DriveCommand": 1, "Flush": 4}, cmds
    rep = resim(path)
    _identical(rep)
    counts = {t: r["recorded"] for t, r in rep["topics"].items()}
    assert counts["/support/stage/approach"] == 2 and counts["/stage/approach"] == 1
    assert counts["/support/stage/stop"] == 1 and counts["/stage/stop"] == 1
    assert counts["/drive_voltage"] == 1 and counts["/support/stage/state"] > 0
    assert rep["duration_s"] == pytest.approx(3.5e-3, abs=1e-12)


def test_plot_draws_a_planar_bag(planar_bag, tmp_path):
    """`plot` of a planar bag: the laser figure and the sphere in the plane with its three
    contacts (it refused planar bags before)."""
    from micro_osc_sim.record.plot import PLANAR_KEYS, ObjectColumns, planar_value

    out = tmp_path / "figs"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["plot", str(planar_bag), "--out", str(out)]) == 0
    stem = planar_bag.stem
    for f in (f"{stem}_fig9_laser.png", f"{stem}_fig11_sphere.png"):
        assert (out / f).stat().st_size > 10_000
    # The columns it draws: every contact of the scene present, the sphere's centre moving.
    cols = ObjectColumns(PLANAR_KEYS, planar_value)
    for m in read_bag(planar_bag, topics=["/object/state"]).topic("/object/state"):
        cols.add(m.log_time / 1e9, m.msg)
    assert cols.n > 0
    for c in ("eo", "sf", "os"):
        _, g = cols.series(f"{c}_gap")
        assert np.all(np.isfinite(g)), c
    _, states = cols.series("sf_interface")
    assert states.max() == 2.0  # the support finger reaches the sphere within DURATION
