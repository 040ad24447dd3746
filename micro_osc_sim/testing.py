"""Test a controller against the twin: a pytest plugin and a small public API (docs/testing.md).

Registered as a pytest plugin (entry point ``pytest11``: ``micro_osc_sim``), so a lab's test
suite gets these fixtures once micro_osc_sim is installed (or with ``-p micro_osc_sim.testing``):

- ``sim_domain``: the DDS domain of the test: ``ROS_DOMAIN_ID`` if set, else a random one;
  discovery confined to this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``).
- ``sim``: a factory ``sim(scene="lab", overrides=(), **parameters) -> SimClient`` that
  starts the node in this process (default: paused, real_time_factor 0, so the test paces it
  with ``SimClient.step``) and a client node on the same executor; all are shut down after the
  test.
- ``lab``: ``sim()`` of the built-in ``lab`` scene (drive off, stage at its start, sphere on the
  substrate, no scripted commands).

``SimClient`` (what a controller has, plus the ground truth for checking): ``drive``,
``drive_off``, ``approach``, ``stop`` (each returns a ``Sent`` handle), ``verdict`` /
``wait_applied`` / ``wait_done`` / ``assert_rejected`` on a handle, ``step(dt)`` (lockstep),
``wait_sim_time(t)``, ``laser_series()``, ``statuses``, ``object_states``, ``stage_states``,
``drive_state``. Times are simulation seconds unless a name says wall; units SI.

``Harness`` (this repository's node tests, ``tests/ros``): one rclpy context and executor, a
tester node, SimNodes made on the same executor. The DDS environment of every fixture, of
``Harness`` users and of the node measurements is ``micro_osc_sim.ros.dds.domain_env``
(re-exported here as ``domain_env``), the one definition.
"""

from __future__ import annotations

import difflib
import math
import re
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

from micro_osc_sim import limits
from micro_osc_sim.errors import InputError
from micro_osc_sim.ros.dds import UNSET, domain_env, spin_until

__all__ = ["Harness", "SimClient", "Sent", "domain_env", "lab", "sim", "sim_domain"]


def _sim_time_arg(name: str, t) -> float:
    """A simulation time (s) given to the plugin: a finite number in [0, MAX_STAMP_S] (ROS
    stamps hold int32 seconds); else InputError naming the argument, the value and the rule."""
    return limits.check_number(name, t, "s", ge=0.0, le=limits.MAX_STAMP_S)

# s of wall time a wait may take before the test fails: only a backstop against a node that
# is gone or stuck; what a test waits for is bounded in simulation time (``within``).
WALL_TIMEOUT = 60.0
# s of simulation time a wait on a running (free-running) node allows by default.
RUNNING_WITHIN = 10.0
# s: the steps a lockstep wait with ``within`` > 0 advances by.
AUTO_STEP = 1e-4
_PUBLISHED = re.compile(r"(\S+) (\d+)\.\.(\d+)")


@dataclass
class Sent:
    """A command this client published: its topic (relative name), header stamp (ns), and
    once known the node's sequence number and statuses."""

    topic: str
    stamp_ns: int
    sequence: int | None = None
    statuses: list = field(default_factory=list)
    # Its number among this client's messages on the topic (the DDS publication sequence
    # number the node echoes in each status' frame_id, ``ros.dds.origin_text``), and whether
    # the node reported it lost before it arrived (its one status then is REJECTED).
    publication: int = 0
    lost: bool = False


class SimClient:
    """A controller-side rclpy node (publishers, subscriptions) on ``executor``; ``node`` is the
    in-process SimNode when the fixture started one (None for a node in another process)."""

    def __init__(self, context, executor, node=None, name: str = "sim_client",
                 lockstep: bool | None = None):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from micro_osc_sim_msgs.msg import (
            CommandStatus,
            DriveVoltage,
            ObjectState,
            StageApproach,
            StageState,
        )
        from micro_osc_sim_msgs.srv import Step
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Empty
        from std_srvs.srv import SetBool

        from micro_osc_sim.outputs import TERMINAL
        from micro_osc_sim.ros.dds import LaserCollector
        from micro_osc_sim.ros.qos import (
            CLOCK_QOS,
            COMMAND_STATUS_QOS,
            COMMAND_SUB_QOS,
            DIAGNOSTICS_QOS,
            DRIVE_STATE_QOS,
            STATE_QOS,
        )

        self.CommandStatus = CommandStatus
        self.TERMINAL = TERMINAL
        self.context, self.executor, self.node = context, executor, node
        # True: the node is paused and paced by step() (the fixtures' default); False: it runs
        # on its own; None: not known yet (a successful step or pause() sets it).
        self.lockstep = lockstep
        self._seq: dict[str, int] = {}  # topic -> last DDS publication sequence number seen
        self._rx: dict[str, int] = {}  # topic -> messages received
        self.client = rclpy.create_node(name, context=context)
        executor.add_node(self.client)
        c = self.client
        # Deep as the node's subscriptions: a burst is never cut short on this side.
        self._pubs = {"drive_voltage": c.create_publisher(DriveVoltage, "drive_voltage",
                                                          COMMAND_SUB_QOS),
                      "stage/approach": c.create_publisher(StageApproach, "stage/approach",
                                                           COMMAND_SUB_QOS),
                      "stage/stop": c.create_publisher(Empty, "stage/stop", COMMAND_SUB_QOS)}
        self.statuses: list = []
        self.object_states: list = []
        self.stage_states: list = []
        self.drive_state = None
        self.clock_ns = -1
        self.diagnostics: list = []
        self._sent: list[Sent] = []
        self._published: dict[str, int] = {}  # topic -> messages this client published on it
        self._gids: dict[str, str] = {}  # topic -> this client's publisher gid (hex)
        self._by_origin: dict[tuple[str, int], Sent] = {}  # (topic, publication) -> Sent
        self._by_sequence: dict[int, Sent] = {}
        self.laser = LaserCollector(c)
        self._counted(self.laser.sub, self.laser._cb)
        sub = c.create_subscription
        self._subs = [self._counted(sub(t, name, cb, qos), cb) for t, name, cb, qos in (
            # As deep as the node's publisher: this side never drops a status of a burst.
            (CommandStatus, "command_status", self._on_status, COMMAND_STATUS_QOS),
            (ObjectState, "object/state", self.object_states.append, STATE_QOS),
            (StageState, "stage/state", self.stage_states.append, STATE_QOS),
            (DriveVoltage, "drive/state", self._on_drive_state, DRIVE_STATE_QOS),
            (Clock, "/clock", self._on_clock, CLOCK_QOS),
            (DiagnosticArray, "/diagnostics", self.diagnostics.append, DIAGNOSTICS_QOS))]
        self._pause = c.create_client(SetBool, "pause")
        self._step = c.create_client(Step, "step")
        self._Step = Step
        self._wait(lambda: all(p.get_subscription_count() > 0 for p in self._pubs.values())
                   and self._subs[0].get_publisher_count() > 0
                   and self.laser.sub.get_publisher_count() > 0,
                   "the node's command topics and command_status")

    # ------------------------------------------------------------------ spinning
    def spin(self, wall_s: float) -> None:
        """Spin for wall_s seconds of wall time (the in-process node advances meanwhile)."""
        deadline = time.monotonic() + wall_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)

    def _wait(self, cond, what, timeout: float = WALL_TIMEOUT, fail: bool = True) -> bool:
        """Spin until cond(); after ``timeout`` s of wall time (a backstop, see WALL_TIMEOUT)
        AssertionError naming ``what`` (a string or a callable giving one)."""
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                if not fail:
                    return False
                text = what() if callable(what) else what
                raise AssertionError(f"timed out after {timeout:g} s of wall time waiting for "
                                     f"{text}")
            self.executor.spin_once(timeout_sec=0.005)
        return True

    # ------------------------------------------------------------------ subscriptions
    def _counted(self, sub, cb):
        """Make ``sub`` count what it receives and the DDS publication sequence number of
        the last message (the node's step reply says up to which it published)."""
        name = sub.topic_name

        def on_message(m, info) -> None:
            self._rx[name] = self._rx.get(name, 0) + 1
            seq = info.get("publication_sequence_number") if info else None
            self._seq[name] = max(self._seq.get(name, 0),
                                  int(seq) if seq else self._rx[name])
            cb(m)

        sub.callback = on_message
        return sub

    def _gid(self, topic: str) -> str | None:
        gid = self._gids.get(topic)
        if gid is None:
            from micro_osc_sim.ros.dds import publisher_gid

            gid = publisher_gid(self.client, self._pubs[topic])
            if gid is not None:
                self._gids[topic] = gid
        return gid

    def _on_status(self, m) -> None:
        from micro_osc_sim.ros.convert import stamp_ns
        from micro_osc_sim.ros.dds import parse_origin

        self.statuses.append(m)
        origin = parse_origin(m.header.frame_id)
        topic = m.command_topic
        ours = self._gid(topic) if origin is not None and topic in self._pubs else None
        if ours is not None:
            # The node names the publisher and its number: exactly ours, or not ours at all
            # (our gid unknown: matched by topic and stamp below).
            gid, first, last, lost = origin
            if gid != ours:
                return
            for n in range(first, last + 1):
                s = self._by_origin.get((topic, n))
                if s is None:
                    continue
                if lost:
                    s.lost = True
                elif s.sequence is None:
                    s.sequence = m.sequence
                    self._by_sequence[m.sequence] = s
                s.statuses.append(m)
            return
        s = self._by_sequence.get(m.sequence) if m.sequence else None
        if s is not None:
            s.statuses.append(m)
            return
        if m.status in (self.CommandStatus.ACCEPTED, self.CommandStatus.REJECTED):
            for s in self._sent:  # the first unclaimed command of that topic and stamp is ours
                if (s.sequence is None and s.topic == m.command_topic
                        and s.stamp_ns == stamp_ns(m.command_stamp)):
                    s.sequence = m.sequence
                    self._by_sequence[m.sequence] = s
                    s.statuses.append(m)
                    return

    def _on_drive_state(self, m) -> None:
        self.drive_state = m

    def _on_clock(self, m) -> None:
        self.clock_ns = max(self.clock_ns, m.clock.sec * 1_000_000_000 + m.clock.nanosec)

    @property
    def sim_time(self) -> float:
        """The latest /clock, s (−1e-9 before any)."""
        return self.clock_ns / 1e9

    # ------------------------------------------------------------------ commands
    def _publish(self, topic: str, msg, at: float | None) -> Sent:
        from micro_osc_sim.ros.convert import stamp

        stamp_ns = 0 if at is None else int(round(_sim_time_arg("at", at) * 1e9))
        if hasattr(msg, "header"):
            msg.header.stamp = stamp(stamp_ns)
        n = self._published.get(topic, 0) + 1
        self._published[topic] = n
        s = Sent(topic, stamp_ns, publication=n)
        self._sent.append(s)
        self._by_origin[(topic, n)] = s
        self._pubs[topic].publish(msg)
        return s

    def drive(self, amplitude_v: float, frequency_hz: float, phase_rad: float = 0.0,
              at: float | None = None, direction: str = "y") -> Sent:
        """drive_voltage on (V, Hz, rad); at: simulation time it takes effect (None: now);
        direction: "y" up-down, "z" left-right (planar scenes only)."""
        from micro_osc_sim.ros.convert import drive_msg

        return self._publish("drive_voltage", drive_msg(amplitude_v, frequency_hz, phase_rad,
                                                        direction=direction), at)

    def drive_off(self, at: float | None = None, direction: str = "y") -> Sent:
        from micro_osc_sim.ros.convert import drive_msg

        return self._publish("drive_voltage", drive_msg(0.0, 1.0, 0.0, enabled=False,
                                                        direction=direction), at)

    def use_support(self) -> None:
        """The support finger's topics (planar scenes): publishers on support/stage/approach
        and support/stage/stop, ``support_stage_states`` from support/stage/state; waits until
        the node has matched them. Called by ``support_approach``/``support_stop``; once."""
        if "support/stage/approach" in self._pubs:
            return
        from micro_osc_sim_msgs.msg import StageApproach, StageState
        from std_msgs.msg import Empty

        from micro_osc_sim.ros.qos import COMMAND_SUB_QOS, STATE_QOS

        c = self.client
        self._pubs["support/stage/approach"] = c.create_publisher(
            StageApproach, "support/stage/approach", COMMAND_SUB_QOS)
        self._pubs["support/stage/stop"] = c.create_publisher(
            Empty, "support/stage/stop", COMMAND_SUB_QOS)
        self.support_stage_states: list = []
        cb = self.support_stage_states.append
        self._subs.append(self._counted(c.create_subscription(
            StageState, "support/stage/state", cb, STATE_QOS), cb))
        self._wait(lambda: all(p.get_subscription_count() > 0 for p in self._pubs.values()),
                   "the node's support/stage topics")

    def support_approach(self, x: float, y: float, z: float, max_speed: float = math.inf,
                         relative: bool = False, at: float | None = None) -> Sent:
        """support/stage/approach (planar scenes): the support finger's stage to (x, y, z) m
        (or by it, relative) at max_speed m/s; at: simulation time it takes effect."""
        from micro_osc_sim.ros.convert import approach_msg

        self.use_support()
        return self._publish("support/stage/approach",
                             approach_msg(x, y, z, max_speed, relative), at)

    def support_stop(self) -> Sent:
        """support/stage/stop: the support finger's stage brakes and holds."""
        from std_msgs.msg import Empty

        self.use_support()
        return self._publish("support/stage/stop", Empty(), None)

    def track_goal(self, action: str) -> Sent:
        """A Sent for a goal this client sends on ``action`` (e.g. "support/stage/move") with
        its own action client: its statuses arrive on command_status as a message's do
        (command_topic = the action's name, stamp 0) and are matched to it."""
        s = Sent(action, 0)
        self._sent.append(s)
        return s

    def approach(self, x: float, y: float, z: float, max_speed: float = math.inf,
                 relative: bool = False, at: float | None = None) -> Sent:
        """stage/approach to (x, y, z) m (or by it, relative) at max_speed m/s."""
        from micro_osc_sim.ros.convert import approach_msg

        return self._publish("stage/approach", approach_msg(x, y, z, max_speed, relative), at)

    def stop(self) -> Sent:
        """stage/stop: brake at the acceleration limit and hold."""
        from std_msgs.msg import Empty

        return self._publish("stage/stop", Empty(), None)

    # ------------------------------------------------------------------ statuses
    def _status(self, s: Sent, codes) -> object | None:
        return next((m for m in s.statuses if m.status in codes), None)

    def _name(self, code: int) -> str:
        return {0: "ACCEPTED", 1: "REJECTED", 2: "APPLIED", 3: "DONE", 4: "ABORTED"}.get(
            code, str(code))

    def _describe(self, s: Sent) -> str:
        seq = f" #{s.sequence}" if s.sequence is not None else f" (stamp {s.stamp_ns} ns)"
        got = ", ".join(self._name(m.status) for m in s.statuses) or "none"
        return f"{s.topic}{seq} (statuses so far: {got})"

    def _await_verdicts(self, sent=None) -> None:
        """Wait until the node has received every command this client sent (its ACCEPTED or
        REJECTED, published on receipt): then a step applies them at its start, whatever
        the wall speed. Simulation time does not advance meanwhile."""
        c = self.CommandStatus
        todo = [s for s in (self._sent if sent is None else sent)
                if self._status(s, (c.ACCEPTED, c.REJECTED)) is None]
        if todo:
            self._wait(lambda: all(self._status(s, (c.ACCEPTED, c.REJECTED)) is not None
                                   for s in todo),
                       lambda: "the node's verdict (ACCEPTED/REJECTED) on " + "; ".join(
                           self._describe(s) for s in todo
                           if self._status(s, (c.ACCEPTED, c.REJECTED)) is None))

    def _await(self, s: Sent, codes, what: str, within: float | None):
        """The first status of ``s`` in ``codes``, waiting at most ``within`` s of simulation
        time: in lockstep the node is stepped (AUTO_STEP at a time) that far, 0 = only what
        the steps so far produced (default); running: until /clock passes now + within
        (default RUNNING_WITHIN). AssertionError naming the command and its statuses."""
        m = self._status(s, codes)
        if m is not None:
            return m
        self._await_verdicts([s])
        t0 = self.sim_time
        if self.lockstep:
            within = 0.0 if within is None else float(within)
            end = t0 + within
            while (m := self._status(s, codes)) is None and self.sim_time < end - 1e-12:
                self.step(min(AUTO_STEP, end - self.sim_time))
        else:
            within = RUNNING_WITHIN if within is None else float(within)
            end_ns = int(round((t0 + within) * 1e9))
            self._wait(lambda: self._status(s, codes) is not None or self.clock_ns > end_ns,
                       lambda: f"simulation time to reach {t0 + within:g} s (the node is not "
                       f"advancing) while waiting for {what} of {self._describe(s)}")
            m = self._status(s, codes)
            if m is None:  # the status of a time before the clock may still be on its way
                self._wait(lambda: self._status(s, codes) is not None, "", 1.0, fail=False)
                m = self._status(s, codes)
        if m is None:
            names = "/".join(self._name(c) for c in codes)
            raise AssertionError(
                f"{what}: no {names} status of {self._describe(s)} within {within:g} s of "
                f"simulation time (t = {self.sim_time:.9g} s)"
                + ("; step further or pass within=" if self.lockstep and not within else ""))
        return m

    def verdict(self, s: Sent):
        """The ACCEPTED or REJECTED status of ``s`` (waits for the node to receive it)."""
        c = self.CommandStatus
        self._await_verdicts([s])
        return self._status(s, (c.ACCEPTED, c.REJECTED))

    def wait_applied(self, s: Sent, within: float | None = None):
        """The APPLIED status of ``s``; AssertionError with the node's reason if rejected.
        within: simulation time it may take (see ``_await``; lockstep default 0: by the
        steps so far)."""
        c = self.CommandStatus
        m = self._await(s, (c.APPLIED, c.REJECTED), f"{s.topic} to take effect", within)
        if m.status == c.REJECTED:
            raise AssertionError(f"{s.topic} #{m.sequence} rejected: {m.reason}")
        return m

    def wait_done(self, s: Sent, within: float | None = None):
        """The terminal status of ``s`` (exactly one per command): DONE (a drive setting in
        force, the stage arrived / at rest), REJECTED or ABORTED (a stage move cut short by
        a later stage command; the reason names it). Check ``.status`` (or ``is_done``)."""
        return self._await(s, self.TERMINAL, f"the end of {s.topic}", within)

    def is_done(self, s: Sent) -> bool:
        """True if ``s`` ended DONE (no waiting)."""
        return self._status(s, (self.CommandStatus.DONE,)) is not None

    def assert_rejected(self, s: Sent, match: str | None = None,
                        within: float | None = None) -> str:
        """Assert the node rejected ``s`` (at receipt or when due); the reason, which must
        contain the regular expression ``match`` if given."""
        c = self.CommandStatus
        self.verdict(s)
        if self._status(s, (c.REJECTED,)) is None:  # accepted: may still fail when due
            self._await(s, (c.APPLIED, c.REJECTED), f"{s.topic} to take effect or be rejected",
                        within)
        m = self._status(s, (c.REJECTED,))
        assert m is not None, f"{s.topic} #{s.sequence} was not rejected"
        if match is not None:
            assert re.search(match, m.reason), f"reason {m.reason!r} does not match {match!r}"
        return m.reason

    # ------------------------------------------------------------------ time
    def step(self, duration: float) -> float:
        """Advance the paused node by exactly ``duration`` s of simulation time (the step
        service); returns the simulation time after it.

        First waits until the node has every command this client sent (so they take effect
        at the start of this step); returns when this client has received every output the
        node published up to the new time: laser samples (a step ends the laser message),
        object/state, stage/state, /clock, command_status, drive/state, /diagnostics (the
        reply lists what was published). So a test never depends on the wall speed."""
        self._await_verdicts()
        req = self._Step.Request(duration=float(duration))
        self._wait(self._step.service_is_ready, "the step service")
        fut = self._step.call_async(req)
        self._wait(fut.done, "the step service's reply")
        res = fut.result()
        if not res.success:
            raise AssertionError(f"step {duration:g} s: {res.message}")
        self.lockstep = True
        self._sync(res.message, f"step to t = {res.sim_time:.9g} s")
        return res.sim_time

    def _sync(self, reply: str, what: str, skip=()) -> None:
        """Wait until every topic this client subscribes has the messages the node's reply
        says it published (``; published TOPIC N0..N1, ...``)."""
        tail = reply.rsplit("; published ", 1)
        want = {name: int(n1) for name, _, n1 in _PUBLISHED.findall(tail[-1])} \
            if len(tail) == 2 else {}
        mine = self._topic_names()
        want = {k: v for k, v in want.items() if k in mine and k.rsplit("/", 1)[-1]
                not in [x.rsplit("/", 1)[-1] for x in skip]}

        def missing() -> list[str]:
            return [f"{k} (up to message {self._seq.get(k, 0)} of {v})"
                    for k, v in want.items() if self._seq.get(k, 0) < v]

        self._wait(lambda: not missing(), lambda: f"the outputs of the {what}: " +
                   ", ".join(missing()))

    def _topic_names(self) -> set[str]:
        return {s.topic_name for s in (*self._subs, self.laser.sub)}

    def pause(self, paused: bool = True) -> str:
        """Pause (lockstep from now on: pace it with ``step``) or resume the node; the reply."""
        from std_srvs.srv import SetBool

        self._await_verdicts()
        self._wait(self._pause.service_is_ready, "the pause service")
        fut = self._pause.call_async(SetBool.Request(data=bool(paused)))
        self._wait(fut.done, "the pause service's reply")
        res = fut.result()
        if not res.success:
            raise AssertionError(f"pause {paused}: {res.message}")
        self.lockstep = bool(paused)
        if paused:  # every output up to the pause (the reply's totals; not the heartbeat)
            self._sync(res.message, "pause", skip=("/diagnostics",))
        return res.message

    def wait_sim_time(self, t: float, timeout: float = WALL_TIMEOUT) -> None:
        """Until /clock reaches t s of simulation time: a running node is waited for (the
        wall ``timeout`` only catches a node that does not advance); a lockstep one is
        stepped there."""
        t = _sim_time_arg("wait_sim_time(t)", t)
        timeout = limits.check_number("wait_sim_time(timeout)", timeout, "s", gt=0.0,
                                      le=limits.MAX_WAIT)
        if self.lockstep:
            if t > self.sim_time + 1e-12:
                self.step(t - self.sim_time)
            return
        self._wait(lambda: self.clock_ns >= int(round(t * 1e9)), f"simulation time {t:g} s "
                   "(the node is not advancing)", timeout)

    def laser_series(self, since: float = -math.inf) -> tuple[np.ndarray, np.ndarray]:
        """(t s, displacement m) of every laser sample received, from ``since`` s on."""
        t, d = self.laser.series()
        keep = t >= since
        return t[keep], d[keep]

    def close(self) -> None:
        self.executor.remove_node(self.client)
        self.client.destroy_node()


class Harness:
    """One rclpy context, one executor, a tester node; SimNodes added on the same executor.

    ``make_node`` builds a SimNode with parameters (real_time_factor defaults to 0 and
    start_paused to true, so nothing is simulated before the tester is matched).
    """

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.tester = rclpy.create_node("tester", context=self.context)
        self.executor.add_node(self.tester)
        self.nodes = []

    def make_node(self, scene: str, overrides=(), namespace: str = "/", **params):
        from rclpy.parameter import Parameter

        from micro_osc_sim.ros.node import SimNode

        params = {"real_time_factor": 0.0, "start_paused": True, **params}
        node = SimNode(scene, list(overrides), context=self.context, namespace=namespace,
                       parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def publisher(self, msg_type, topic: str):
        from micro_osc_sim.ros.qos import COMMAND_QOS

        return self.tester.create_publisher(msg_type, topic, COMMAND_QOS)

    def spin_until(self, cond, timeout: float = 20.0) -> bool:
        return spin_until(self.executor, cond, timeout, step=0.0)

    def matched(self, *endpoints, timeout: float = 15.0) -> bool:
        """Wait until every publisher has a subscriber and every subscription a publisher."""
        def ok():
            return all((e.get_subscription_count() if hasattr(e, "get_subscription_count")
                        else e.get_publisher_count()) > 0 for e in endpoints)
        return spin_until(self.executor, ok, timeout, step=0.01)

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        """Call a service of a node on this executor; returns the response."""
        client = self.tester.create_client(srv_type, name)
        try:
            if not spin_until(self.executor, client.service_is_ready, timeout, step=0.01):
                raise TimeoutError(f"service {name} not available")
            future = client.call_async(request)
            if not spin_until(self.executor, future.done, timeout, step=0.0):
                raise TimeoutError(f"service {name}: no response")
            return future.result()
        finally:
            self.tester.destroy_client(client)

    def close(self) -> None:
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        self.tester.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def sim_domain(monkeypatch) -> int:
    """The test's DDS domain: ROS_DOMAIN_ID if set, else random; localhost discovery."""
    domain_id, env = domain_env()
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    for k in UNSET:
        monkeypatch.delenv(k, raising=False)
    return domain_id


@pytest.fixture
def sim(sim_domain):
    """Factory: ``sim(scene="lab", overrides=(), **parameters) -> SimClient`` with the node
    in this process (parameters default to start_paused=True, real_time_factor=0)."""
    pytest.importorskip("rclpy", reason="ROS 2 (rclpy) is not installed (docs/ros_install.md)")
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from micro_osc_sim.ros.node import SimNode

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=sim_domain)
    executor = SingleThreadedExecutor(context=context)
    made: list = []

    def make(scene: str = "lab", overrides=(), **params) -> SimClient:
        if isinstance(overrides, (str, bytes)) or not all(isinstance(o, str)
                                                          for o in overrides):
            raise InputError(f"sim(overrides = {overrides!r}): must be a list of 'key=value' "
                             "strings (one string would be split into characters)")
        params = {"real_time_factor": 0.0, "start_paused": True, **params}
        node = SimNode(scene, list(overrides), context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        unknown = [k for k in params if not node.has_parameter(k)]
        if unknown:  # rclpy ignores an override it has no declaration for: a typo goes unseen
            names = sorted(node.get_parameters_by_prefix(""))
            node.close_sinks()
            node.destroy_node()
            hints = {k: difflib.get_close_matches(k, names, 1) for k in unknown}
            raise InputError("sim(): no node parameter " + ", ".join(
                f"{k!r}" + (f" (did you mean {hints[k][0]!r}?)" if hints[k] else "")
                for k in unknown) + "; the node's parameters: docs/ros_node.md")
        executor.add_node(node)
        client = SimClient(context, executor, node, name=f"sim_client_{len(made)}",
                           lockstep=bool(params["start_paused"]))
        made.append((node, client))
        return client

    try:
        yield make
    finally:
        for node, client in made:
            client.close()
            executor.remove_node(node)
            node.close_sinks()
            node.destroy_node()
        executor.shutdown()
        context.try_shutdown()


@pytest.fixture
def lab(sim) -> SimClient:
    """The ``lab`` scene's node in this process, paused (pace it with ``lab.step``)."""
    return sim("lab")
