"""Command feedback, order and timing, and no silent loss: the node in its own process, the
controller (micro_osc_sim.testing.SimClient) in this one, over DDS.

- commands published back-to-back on two topics take effect in arrival order (sequence =
  arrival order, APPLIED in that order, each topic's commands in the order sent, the last drive
  setting on the latched drive/state);
- a command stamped t_now + 5 ms takes effect exactly then: APPLIED at that time (ns) and the
  laser changes at that sample (± one sample), in lockstep;
- a burst of commands sent while paused: every one is accepted and applied after resuming, or
  rejected with its reason; none is lost (diagnostics: commands_dropped 0).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 (rclpy) is not installed "
                            "(docs/ros_install.md)")

from micro_osc_sim.testing import SimClient  # noqa: E402

pytestmark = [pytest.mark.dds,
              pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")]

F = 3598.015798478478  # Hz
FS = 100_000.0  # Hz, the laser's sample rate in free_beam


@pytest.fixture
def node_process(sim_domain, tmp_path):
    """Factory: start `micro-osc-sim node --scene free_beam` (drive off) with ROS parameters;
    returns a SimClient in this process; the node is stopped with SIGINT afterwards."""
    from rclpy.executors import SingleThreadedExecutor

    procs, clients = [], []
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=sim_domain)
    executor = SingleThreadedExecutor(context=context)

    def start(*params: str) -> SimClient:
        log = open(tmp_path / f"node{len(procs)}.log", "w+")  # noqa: SIM115
        args = [sys.executable, "-m", "micro_osc_sim.cli", "node", "--scene", "free_beam",
                "--set", "drive.enabled=false", "--ros-args"]
        for p in params:
            args += ["-p", p]
        procs.append((subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                       cwd=Path(__file__).resolve().parents[2]), log))
        c = SimClient(context, executor, name=f"controller{len(clients)}")
        clients.append(c)
        return c

    try:
        yield start
    finally:
        for c in clients:
            c.close()
        executor.shutdown()
        context.try_shutdown()
        for p, log in procs:
            p.send_signal(2)
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
            log.close()


def test_back_to_back_commands_take_effect_in_order(node_process):
    c = node_process("real_time_factor:=1.0")
    c._wait(lambda: c.laser.n_samples > 500, "laser data")
    sent = [c.drive(5.0, F), c.approach(0.0, 1e-6, 0.0, relative=True), c.drive_off(),
            c.approach(0.0, 0.5, 0.0)]  # the last one outside the travel
    reason = c.assert_rejected(sent[3], r"target\.y = 0\.5")
    assert "outside the stage travel" in reason
    seqs = [c.verdict(s).sequence for s in sent]
    assert len(set(seqs)) == 4
    # Per topic the node keeps the sender's order (DDS orders one publisher's messages on one
    # topic). Across topics it keeps DDS's arrival order, which need not be the send order
    # (seen once under load: [1, 2, 4, 3]); docs/ros_node.md "Command timing".
    assert seqs[0] < seqs[2] and seqs[1] < seqs[3]
    applied = [c.wait_applied(s) for s in sent[:3]]
    assert ([m.sequence for m in c.statuses if m.status == c.CommandStatus.APPLIED]
            == sorted(seqs[:3]))  # APPLIED in the node's order
    by_seq = sorted(applied, key=lambda m: m.sequence)
    times = [m.applied_time for m in by_seq]
    assert times == sorted(times)
    times = [m.applied_time for m in applied]
    assert c.wait_done(sent[1]).header.stamp == applied[1].header.stamp  # a jump: arrived
    c._wait(lambda: c.drive_state is not None and not c.drive_state.enabled
            and abs(c.drive_state.header.stamp.sec + c.drive_state.header.stamp.nanosec * 1e-9
                    - times[2]) < 1e-9, "drive/state = off")
    # A late reader gets the latched drive setting at once.
    late = SimClient(c.context, c.executor, name="late_reader")
    try:
        late._wait(lambda: late.drive_state is not None, "latched drive/state")
        assert not late.drive_state.enabled
        late._wait(lambda: len(late.stage_states) > 0, "transient-local stage/state")
    finally:
        late.close()


def test_stamped_command_takes_effect_at_its_sample(node_process):
    """In lockstep (the node in its own process): a command stamped t_now + 5 ms takes effect
    exactly then, however the steps fall around it; no wall time is involved (issue 25 #7:
    running, a loaded machine delivered the command after the node had passed its stamp)."""
    c = node_process("start_paused:=true")
    c.step(10e-3)
    t_s = c.sim_time + 5e-3 + 0.37 / FS  # between two samples
    s = c.approach(0.0, 1e-6, 0.0, relative=True, at=t_s)
    assert c.verdict(s).status == c.CommandStatus.ACCEPTED
    c.step(4.9e-3)
    assert c.statuses[-1].status != c.CommandStatus.APPLIED  # not yet due
    with pytest.raises(AssertionError, match="within 0 s of simulation time"):
        c.wait_applied(s)
    c.step(3e-3)
    m = c.wait_applied(s)
    assert abs(m.applied_time - round(t_s * 1e9) / 1e9) < 1e-12
    t, d = c.laser_series()
    first = t[np.argmax(d > 0.5e-6)]
    assert np.all(d[t < t_s - 1 / FS] == 0.0)
    assert abs(first - t_s) <= 1 / FS + 1e-9, (first, t_s)


def test_burst_while_paused_every_command_applied_or_reported(node_process):
    from std_srvs.srv import SetBool

    c = node_process("real_time_factor:=1.0", "start_paused:=true")
    n = 100  # the documented burst: what command_status (keep-last 100) reports in full
    amps = [float(k % 40) if k % 7 else 500.0 for k in range(n)]  # every 7th: over the limit
    sent = [c.drive(a, F) for a in amps]
    verdicts = [c.verdict(s) for s in sent]
    rejected = [v for v in verdicts if v.status == c.CommandStatus.REJECTED]
    assert len(rejected) == sum(1 for a in amps if a > 150.0)
    assert all("amplifier limit" in v.reason for v in rejected)
    # `send` to the paused node: accepted, and it says the node is paused.
    p = subprocess.Popen([sys.executable, "-m", "micro_osc_sim.cli", "send", "drive",
                          "--amplitude", "1", "--frequency", str(F)], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    c._wait(lambda: p.poll() is not None, "send to exit", timeout=60.0)
    out = p.stdout.read()
    assert p.returncode == 0 and "node is paused" in out, out
    c._wait(lambda: len({m.sequence for m in c.statuses}) == n + 1, "send's status")
    cli = c.client.create_client(SetBool, "pause")
    c._wait(cli.service_is_ready, "the pause service")
    fut = cli.call_async(SetBool.Request(data=False))
    c._wait(fut.done, "pause false")
    for s, a in zip(sent, amps, strict=True):
        if a <= 150.0:
            assert c.wait_applied(s).status == c.CommandStatus.APPLIED
    assert len({v.sequence for v in verdicts}) == n  # every command reached the node
    last = 1.0  # send's, the last to arrive
    c._wait(lambda: c.drive_state is not None and c.drive_state.amplitude_v == last,
            "drive/state = the last accepted command")

    def dropped():
        for m in c.diagnostics:
            for st in m.status:
                for kv in st.values:
                    if kv.key == "commands_dropped":
                        return int(kv.value)
        return None
    c._wait(lambda: dropped() is not None, "a /diagnostics with commands_dropped")
    assert dropped() == 0
