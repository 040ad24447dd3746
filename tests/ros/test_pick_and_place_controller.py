"""examples/pick_and_place_controller.py against the node (scene pick_and_place) in another
process, in lockstep: it reports an outcome for every judged step of Fig. 1, and the
outcomes agree with run_planar on the same scene; with the support finger moved by
support/stage/move goals too (slow). Asserts on simulation time only."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 (rclpy) is not installed "
                            "(docs/ros_install.md)")

pytestmark = [pytest.mark.dds,
              pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")]

ROOT = Path(__file__).resolve().parents[2]


def _example():
    spec = importlib.util.spec_from_file_location(
        "pick_and_place_controller", ROOT / "examples" / "pick_and_place_controller.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.timeout(600)
@pytest.mark.parametrize("support_action", [
    pytest.param(False, id="support_topic"),
    # The support finger's moves as support/stage/move goals (the same outcomes).
    pytest.param(True, marks=pytest.mark.slow, id="support_action")])
def test_pick_and_place_controller_reports_every_step_as_run_planar(sim_domain, tmp_path,
                                                                     support_action):
    from rclpy.executors import SingleThreadedExecutor

    from micro_osc_sim.testing import SimClient

    pc = _example()
    # The reference, run_planar on the same scene, in its own process beside the node's run
    # (the controller mostly waits): the test's wall time is the longer of the two, not both.
    ref_proc = subprocess.Popen(
        [sys.executable, "-c", "import json; from micro_osc_sim.planar.run import run_planar; "
         "from micro_osc_sim.scene.load import load_scene; "
         "print(json.dumps(run_planar(load_scene('pick_and_place')).outcomes()))"],
        stdout=subprocess.PIPE, text=True, cwd=ROOT)
    log = open(tmp_path / "node.log", "w+")  # noqa: SIM115
    node_proc = subprocess.Popen(
        [sys.executable, "-m", "micro_osc_sim.cli", "node", "--scene", "pick_and_place",
         "--ros-args", "-p", "start_paused:=true", "-p", "scene_script:=false",
         "-p", "object_state.rate_hz:=2000.0"],
        stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=sim_domain)
    ex = SingleThreadedExecutor(context=context)
    client = None
    try:
        client = SimClient(context, ex, name="pick_and_place_controller", lockstep=True)
        out = pc.PickAndPlaceController(client, support_action=support_action).run()
    except BaseException:
        ref_proc.kill()
        raise
    finally:
        if client is not None:
            client.close()
        ex.shutdown()
        context.try_shutdown()
        node_proc.send_signal(2)
        try:
            node_proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            node_proc.kill()
        log.seek(0)
        text = log.read()
        log.close()
    assert "scene pick_and_place" in text
    assert ("support/stage/move #" in text) == support_action  # the node logs each goal
    assert [s["name"] for s in out["steps"]] == ["pick", "place", "remove", "release"], out
    for s, (_, _, t) in zip(out["steps"], pc.STEPS, strict=True):
        assert s["t_s"] == pytest.approx(t, abs=1e-9), s
    assert out["sim_time_s"] == pytest.approx(pc.END, abs=1e-9)
    stdout, _ = ref_proc.communicate(timeout=600)
    assert ref_proc.returncode == 0, stdout
    reference = json.loads(stdout.strip().splitlines()[-1])
    assert out["outcomes"] == reference, (out, reference)
