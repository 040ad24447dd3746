"""support/stage/move: the support finger's stage as an action, the same implementation as
stage/move (one server per stage, ros/node.py ``_move_server``). In lockstep on the planar
scene pick_and_place without its script (nothing moves unless a test says so), and on a
y-only scene, where every support goal is rejected. Asserts on simulation time only."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("rclpy", reason="ROS 2 (rclpy) is not installed (docs/ros_install.md)")
pytestmark = [pytest.mark.dds,
              pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")]

ACCEPTED, REJECTED, APPLIED, DONE, ABORTED = range(5)
SPEED = 1e-3  # m/s
ACCEL = 1.0  # m/s^2: the scenes' stage acceleration limit ([support].max_acceleration)


class Mover:
    """An action client of a MoveStage server on the SimClient ``c``'s node."""

    def __init__(self, c, name: str):
        from micro_osc_sim_msgs.action import MoveStage
        from rclpy.action import ActionClient

        self.c, self.name, self.MoveStage = c, name, MoveStage
        self.ac = ActionClient(c.client, MoveStage, name)
        c._wait(self.ac.server_is_ready, f"the {name} action server")
        self.feedback: list = []

    def send(self, x=0.0, y=0.0, z=0.0, speed=SPEED, relative=True):
        """A goal, accepted by the action server (the node then checks it, as stage/move);
        returns once the node's verdict (ACCEPTED/REJECTED) is in, so that the next step
        applies it at its start."""
        verdicts = len(self._verdicts())
        g = self.MoveStage.Goal(max_speed=speed, relative=relative)
        g.target.x, g.target.y, g.target.z = x, y, z
        fut = self.ac.send_goal_async(
            g, feedback_callback=lambda f: self.feedback.append(f.feedback))
        self.c._wait(fut.done, f"the {self.name} goal response")
        gh = fut.result()
        assert gh.accepted
        self.c._wait(lambda: len(self._verdicts()) > verdicts, f"the {self.name} verdict")
        return gh

    def _verdicts(self) -> list:
        return [m for m in _statuses(self.c, self.name) if m.status in (ACCEPTED, REJECTED)]

    def result(self, gh, within: float, dt: float = 5e-4):
        """Step the paused node until the goal's result arrives, at most ``within`` s of
        simulation time."""
        res = gh.get_result_async()
        t_end = self.c.sim_time + within
        while not res.done():
            assert self.c.sim_time < t_end, f"no {self.name} result within {within:g} s"
            self.c.step(dt)
        return res.result()

    def rejected(self, gh):
        """The result of a goal the node rejects on arrival (no simulation time passes)."""
        res = gh.get_result_async()
        self.c._wait(res.done, f"the {self.name} result")
        return res.result()


def _statuses(c, topic: str) -> list:
    return [m for m in c.statuses if m.command_topic == topic]


def _xyz(p) -> tuple:
    return (p.x, p.y, p.z)


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.fixture
def planar(sim):
    """The node on pick_and_place without its script, its support/stage/state read too, one
    ms stepped (the first states of both stages)."""
    from micro_osc_sim_msgs.msg import StageState

    from micro_osc_sim.ros.qos import STATE_QOS

    c = sim("pick_and_place", scene_script=False)
    c.support_states = []
    c._subs.append(c._counted(c.client.create_subscription(
        StageState, "support/stage/state", c.support_states.append, STATE_QOS),
        c.support_states.append))
    c._wait(lambda: c._subs[-1].get_publisher_count() > 0, "support/stage/state")
    c.step(1e-3)
    assert c.support_states and c.stage_states
    return c


def _pusher_untouched(c, p0) -> None:
    assert all(_xyz(m.position) == p0 and not m.moving for m in c.stage_states)
    assert not _statuses(c, "stage/move") and not _statuses(c, "stage/approach")
    assert not _statuses(c, "stage/stop")


def test_a_support_goal_arrives_with_feedback_and_leaves_the_pushing_finger(planar):
    from rclpy.action.client import GoalStatus

    c = planar
    x0, y0, z0 = _xyz(c.support_states[-1].position)
    p0 = _xyz(c.stage_states[-1].position)
    mover = Mover(c, "support/stage/move")
    gh = mover.send(y=-5e-6)
    r = mover.result(gh, within=20e-3)
    assert r.status == GoalStatus.STATUS_SUCCEEDED and r.result.success
    assert r.result.message == "arrived"
    assert _xyz(r.result.position) == pytest.approx((x0, y0 - 5e-6, z0), abs=1e-15)
    # Feedback after every step: the support stage rising (−y) towards the target.
    c._wait(lambda: len(mover.feedback) >= 3, "the feedback")
    ys = [f.position.y for f in mover.feedback]
    assert ys == sorted(ys, reverse=True) and y0 - 5e-6 < ys[1] < y0
    assert all(f.position.x == x0 and f.position.z == z0 for f in mover.feedback)
    ts = [f.sim_time for f in mover.feedback]
    assert ts == sorted(ts) and ts[-1] <= r.result.sim_time
    # Its statuses, as a stage/move goal's: a trapezoid of 5 um at 1 mm/s, 1 m/s^2 (6 ms).
    st = _statuses(c, "support/stage/move")
    assert [m.status for m in st] == [ACCEPTED, APPLIED, DONE]
    assert all(m.header.frame_id == "" and m.reason == "" for m in st)
    assert st[1].applied_time == pytest.approx(1e-3, abs=1e-12)  # the next step's start
    assert _t(st[2].header.stamp) == pytest.approx(1e-3 + 5e-6 / SPEED + SPEED / ACCEL,
                                                   abs=1e-9)
    assert _t(st[2].header.stamp) <= r.result.sim_time
    c.step(1e-3)
    last = c.support_states[-1]
    assert _xyz(last.position) == pytest.approx((x0, y0 - 5e-6, z0), abs=1e-15)
    assert not last.moving
    _pusher_untouched(c, p0)
    mover.ac.destroy()


def test_a_new_support_goal_preempts_the_old_one_and_no_pusher_goal_does(planar):
    from rclpy.action.client import GoalStatus

    c = planar
    y0 = c.support_states[-1].position.y
    support, pusher = Mover(c, "support/stage/move"), Mover(c, "stage/move")
    old = support.send(y=-1e-4)  # 100 ms
    c.step(2e-3)
    push = pusher.send(y=-2e-6)  # the pushing finger's: supersedes nothing of the support
    c.step(1e-3)
    new = support.send(y=1e-6)
    r_old = support.result(old, within=5e-3)
    st = _statuses(c, "support/stage/move")
    new_seq = next(m.sequence for m in st if m.sequence != st[0].sequence)
    assert r_old.status == GoalStatus.STATUS_ABORTED and not r_old.result.success
    assert r_old.result.message == f"superseded by command #{new_seq}"
    old_st = [m for m in st if m.sequence == st[0].sequence]
    assert [m.status for m in old_st] == [ACCEPTED, APPLIED, ABORTED]
    assert old_st[-1].reason == f"superseded by support/stage/move #{new_seq}"
    r_new = support.result(new, within=20e-3)
    assert r_new.status == GoalStatus.STATUS_SUCCEEDED and r_new.result.success
    r_push = pusher.result(push, within=20e-3)
    assert r_push.status == GoalStatus.STATUS_SUCCEEDED
    assert [m.status for m in _statuses(c, "stage/move")] == [ACCEPTED, APPLIED, DONE]
    # 1 um back down from where the old goal had taken it by 4 ms (0.5 um accelerating, 2 um
    # cruising): the stage reverses.
    assert r_new.result.position.y == pytest.approx(y0 - 1.5e-6, abs=1e-12)
    support.ac.destroy()
    pusher.ac.destroy()


def test_cancel_stops_the_support_stage_where_it_was(planar):
    from rclpy.action.client import GoalStatus

    c = planar
    x0, _, z0 = _xyz(c.support_states[-1].position)
    p0 = _xyz(c.stage_states[-1].position)
    mover = Mover(c, "support/stage/move")
    gh = mover.send(y=-1e-4)  # 100 ms at 1 mm/s
    c.step(2e-3)  # cruising at 1 mm/s from 2 ms on
    t_cancel, last = c.sim_time, c.support_states[-1]
    assert _t(last.header.stamp) == pytest.approx(t_cancel, abs=1e-12) and last.moving
    y_cancel = last.position.y
    cf = gh.cancel_goal_async()
    c._wait(cf.done, "the cancel response")
    assert cf.result().return_code == 0 and len(cf.result().goals_canceling) == 1
    r = mover.result(gh, within=5e-3)
    assert r.status == GoalStatus.STATUS_CANCELED and not r.result.success
    assert r.result.message == "cancelled: the stage stopped"
    # Braked at the acceleration limit from where it was at the cancel: v^2 / 2a further.
    y_end = y_cancel - SPEED ** 2 / (2 * ACCEL)
    assert _xyz(r.result.position) == pytest.approx((x0, y_end, z0), abs=1e-12)
    stop = _statuses(c, "support/stage/stop")
    assert [m.status for m in stop] == [ACCEPTED, APPLIED, DONE]
    assert stop[1].applied_time == pytest.approx(t_cancel, abs=1e-12)
    assert _t(stop[2].header.stamp) == pytest.approx(t_cancel + SPEED / ACCEL, abs=1e-9)
    mv = _statuses(c, "support/stage/move")
    assert [m.status for m in mv] == [ACCEPTED, APPLIED, ABORTED]
    assert mv[-1].reason == f"superseded by support/stage/stop #{stop[0].sequence}"
    assert _t(mv[-1].header.stamp) == pytest.approx(t_cancel, abs=1e-12)
    c.step(2e-3)
    assert c.support_states[-1].position.y == pytest.approx(y_end, abs=1e-12)
    assert not c.support_states[-1].moving
    _pusher_untouched(c, p0)
    mover.ac.destroy()


def test_support_goals_are_validated_as_stage_move_goals(planar):
    """Outside the travel, a changed x, a bad speed, a non-finite target: rejected on arrival
    (ABORTED, the field, value and limit) with the message stage/move gives the pushing
    finger's stage, the support stage unmoved."""
    from rclpy.action.client import GoalStatus

    c = planar
    x0, y0, z0 = _xyz(c.support_states[-1].position)
    support, pusher = Mover(c, "support/stage/move"), Mover(c, "stage/move")
    pz = c.stage_states[-1].position.z
    bad = [  # (goal kwargs for the support stage, for the pusher, the support's message)
        ({"y": 0.5, "z": z0, "relative": False}, {"y": 0.5, "z": pz, "relative": False},
         "target.y = 0.5 m is outside the stage travel [-0.01, 0.01] m"),
        ({"y": 0.02}, {"y": 0.02}, f"target.y = {y0 + 0.02!r} m is outside the stage travel "
         "[-0.01, 0.01] m"),
        ({"x": 1e-3}, {"x": 1e-3}, "target.x = 0.001 m: a planar scene keeps the support "
         "finger's stage's x (the contact point along the strip) at 0.0 m"),
        ({"y": -1e-6, "speed": math.nan}, {"y": -1e-6, "speed": math.nan},
         "max_speed = nan m/s: must be > 0 (inf = instantaneous)"),
        ({"y": math.inf}, {"y": math.inf}, "target.y = inf m: must be a finite number")]
    for s_goal, p_goal, message in bad:
        r = support.rejected(support.send(**s_goal))
        assert r.status == GoalStatus.STATUS_ABORTED and not r.result.success
        assert r.result.message == message
        assert _xyz(r.result.position) == (x0, y0, z0)
        rp = pusher.rejected(pusher.send(**p_goal))
        assert rp.status == GoalStatus.STATUS_ABORTED
        assert rp.result.message == message.replace("support finger's", "pushing finger's")
    c.step(1e-3)
    st = _statuses(c, "support/stage/move")
    assert [m.status for m in st] == [REJECTED] * len(bad)
    assert [m.reason for m in st] == [m for _, _, m in bad]
    assert _xyz(c.support_states[-1].position) == (x0, y0, z0)
    assert not any(m.moving for m in c.support_states)
    support.ac.destroy()
    pusher.ac.destroy()


def test_a_y_only_scene_rejects_every_support_goal_naming_why(sim):
    """The server exists in every scene (one per stage); a y-only scene has no support
    finger and rejects its goals as it rejects support/stage/* messages."""
    from rclpy.action.client import GoalStatus

    c = sim("lab")
    c.step(1e-3)
    p0 = _xyz(c.stage_states[-1].position)
    mover = Mover(c, "support/stage/move")
    r = mover.rejected(mover.send(y=-1e-6))
    assert r.status == GoalStatus.STATUS_ABORTED and not r.result.success
    assert r.result.message.startswith("this scene has no support finger (y-only")
    assert "needs a planar scene" in r.result.message
    assert all(math.isnan(v) for v in _xyz(r.result.position))  # no such stage
    c.step(1e-3)
    st = _statuses(c, "support/stage/move")
    assert [m.status for m in st] == [REJECTED] and st[0].reason == r.result.message
    assert not mover.feedback
    _pusher_untouched(c, p0)
    mover.ac.destroy()
