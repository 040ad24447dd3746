#!/usr/bin/env python3
"""A reference controller for the whole pick and place of the paper's Fig. 1, (a)-(i).

It runs the protocol of the built-in scene ``pick_and_place`` (its TOML's comments say why
each number is what it is) against the node, in lockstep, using only what a real controller
has:

- the commands it sends: ``drive_voltage`` (with ``direction``: "z" left-right for (c) and
  (f), "y" up-down for (g)-(i)), ``stage/approach`` (the pushing finger's stage) and
  ``support/stage/approach`` (the support finger's), each stamped with the simulation time it
  must take effect at (the scene's times); with ``--support-action`` the support finger's
  moves are ``support/stage/move`` goals instead (the action: a goal has no stamp, so the
  controller steps to the move's time and sends it then; the goal's result says it arrived);
- the statuses of those commands (``command_status``: ACCEPTED, APPLIED at the stamp, DONE
  when a stage has arrived; a rejection ends the run with the node's reason);
- the stages' states (``stage/state``, ``support/stage/state``: position, ``moving``): a phase
  starts only when the earlier moves of the stages it moves are DONE and those stages are at
  rest (closed loop); absolute targets are computed from the stage positions it reads;
- the laser (``laser/displacement``): the oscillation amplitude seen in each phase is reported
  (the support finger's touch is not measurable from the pushing finger's laser, so (b) is
  open loop on position, as the scene is).

``object/state`` is read only as a judge, never for a decision: at each step's time
((d) pick 32 ms, (e) place 45.5 ms, (f) remove 56 ms, (i) release 123 ms) the outcome is
``planar.outcome.step_outcome`` of the interface states in ``ObjectState.contacts``.

    micro-osc-sim node --scene pick_and_place --ros-args -p start_paused:=true \\
        -p scene_script:=false -p object_state.rate_hz:=2000.0 &
    python examples/pick_and_place_controller.py

Units SI: s, m, V, Hz.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

F_LATERAL = 6582.425790673406  # Hz: the strip's 2nd lateral bending mode ((c), (f))
F_VERTICAL = 3598.015798478478  # Hz: the paper's drive ((g)-(i))
AMPLITUDE = 5.0  # V
# (name, kind, t s): the steps judged, as [[plane.steps]] of pick_and_place.toml.
STEPS = (("pick", "pick", 0.032), ("place", "place", 0.0455), ("remove", "remove", 0.056),
         ("release", "release", 0.123))
END = 0.124  # s: the scene's duration


def phases():
    """The protocol: (label, [(t s, command)]); a command is ("drive", amplitude V, f Hz,
    direction, enabled) or ("pusher"/"support", target (x, y, z) with None = unchanged,
    max_speed m/s, relative)."""
    inf = math.inf
    return [
        ("(b) support finger touches from the right",
         [(0.0005, ("support", (None, None, 1.597e-3), 1e-2, False))]),
        ("(c) oscillating pushing finger touches from the left",
         [(0.010, ("drive", AMPLITUDE, F_LATERAL, "z", True)),
          (0.010, ("pusher", (None, None, -1.59695e-3), 1e-2, False))]),
        ("(d) pick: both fingers up 10 um",
         [(0.020, ("drive", 0.0, F_LATERAL, "z", False)),
          (0.020, ("pusher", (0.0, -1.0e-5, 0.0), 1e-3, True)),
          (0.020, ("support", (0.0, -1.0e-5, 0.0), 1e-3, True))]),
        ("(e) place: both fingers down 12 um",
         [(0.032, ("pusher", (0.0, 1.2e-5, 0.0), 1e-3, True)),
          (0.032, ("support", (0.0, 1.2e-5, 0.0), 1e-3, True))]),
        ("(f) pushing finger removed to the left, oscillating left-right",
         [(0.046, ("drive", AMPLITUDE, F_LATERAL, "z", True)),
          (0.046, ("pusher", (0.0, 0.0, -2.0e-5), 1e-2, True)),
          (0.0555, ("drive", 0.0, F_LATERAL, "z", False))]),
        ("(g) pushing finger over the top, down onto it, oscillating up-down",
         [(0.0565, ("pusher", (None, -2.6e-5, None), inf, False)),
          (0.0565, ("pusher", (None, None, -1.45e-3), inf, False)),
          (0.0565, ("pusher", (None, -8.7e-6, None), inf, False)),
          (0.0565, ("pusher", (None, 4.5e-7, None), 1e-3, False)),
          (0.067, ("drive", AMPLITUDE, F_VERTICAL, "y", True))]),
        ("(h) support finger removed upwards",
         [(0.068, ("support", (0.0, -2.0e-4, 0.0), 1e-2, True))]),
        ("(i) pushing finger removed upwards, still oscillating",
         [(0.100, ("pusher", (0.0, -2.0e-5, 0.0), 1e-3, True)),
          (0.1215, ("drive", 0.0, F_VERTICAL, "y", False))]),
    ]


class ControllerError(RuntimeError):
    """The node rejected a command, or a stage did not arrive."""


class PickAndPlaceController:
    """See the module docstring. ``client``: a ``micro_osc_sim.testing.SimClient`` on a
    paused node of the scene pick_and_place; dt: s of simulation time per step call;
    support_action: move the support finger with the ``support/stage/move`` action instead
    of ``support/stage/approach`` messages."""

    def __init__(self, client, dt: float = 5e-4, support_action: bool = False):
        self.c = client
        self.dt = float(dt)
        node = client.client
        client.use_support()
        self.support_states = client.support_stage_states
        self.support_move = None  # the support/stage/move action client (support_action)
        self.results: dict = {}  # id(Sent) of a goal -> its result future
        if support_action:
            from micro_osc_sim_msgs.action import MoveStage
            from rclpy.action import ActionClient

            self.support_move = ActionClient(node, MoveStage, "support/stage/move")
            client._wait(self.support_move.server_is_ready,
                         "the node's support/stage/move action")
        # Where each stage will be once its commands so far have taken effect (m).
        self.expected: dict = {}
        self.sent: list = []
        self.log: list[str] = []

    # ------------------------------------------------------------------ what it reads
    def stage(self, which: str) -> tuple[np.ndarray, bool]:
        """(position m, moving) of a stage from its latest StageState."""
        states = self.c.stage_states if which == "pusher" else self.support_states
        if not states:
            raise ControllerError(f"no {which} stage state received")
        m = states[-1]
        return np.array([m.position.x, m.position.y, m.position.z]), bool(m.moving)

    def laser_amplitude(self, t0: float, t1: float) -> float:
        """Half the peak-to-peak laser reading over [t0, t1) s (m)."""
        t, d = self.c.laser_series(since=t0)
        d = d[t < t1]
        return 0.5 * float(d.max() - d.min()) if len(d) else math.nan

    # ------------------------------------------------------------------ what it does
    def send(self, t: float, cmd) -> None:
        """Publish ``cmd`` stamped to take effect at t (s)."""
        if cmd[0] == "drive":
            _, a, f, direction, on = cmd
            s = (self.c.drive(a, f, 0.0, at=t, direction=direction) if on
                 else self.c.drive_off(at=t, direction=direction))
        else:
            which, target, speed, relative = cmd
            if relative:
                xyz = tuple(0.0 if v is None else v for v in target)
                self.expected[which] = self.expected[which] + np.array(xyz)
            else:
                base = self.expected[which]
                xyz = tuple(base[k] if v is None else v for k, v in enumerate(target))
                self.expected[which] = np.array(xyz)
            if which == "support" and self.support_move is not None:
                s = self.move_goal(t, xyz, speed, relative)
            else:
                move = self.c.approach if which == "pusher" else self.c.support_approach
                s = move(*xyz, speed, relative, at=t)
        self.sent.append((cmd, s))

    def move_goal(self, t: float, xyz: tuple, speed: float, relative: bool):
        """The support finger's move as a support/stage/move goal. A goal has no stamp: it
        takes effect at the start of the next step, so the node is stepped to t (s) first,
        when the stamped message would take effect. Its statuses come on command_status as a
        message's do (command_topic support/stage/move, stamp 0: the client matches them and
        its next step waits for the goal's ACCEPTED); its end is also the goal's result."""
        from micro_osc_sim_msgs.action import MoveStage

        self.step_to(t)
        g = MoveStage.Goal(max_speed=float(speed), relative=bool(relative))
        g.target.x, g.target.y, g.target.z = (float(v) for v in xyz)
        s = self.c.track_goal("support/stage/move")
        fut = self.support_move.send_goal_async(g)
        self.c._wait(fut.done, "the support/stage/move goal response")
        self.results[id(s)] = fut.result().get_result_async()
        return s

    def arrived(self, s) -> bool:
        """The move ``s`` is DONE (its statuses); a goal's result then says it succeeded."""
        if not self.c.is_done(s):
            return False
        res = self.results.get(id(s))
        if res is not None:
            self.c._wait(res.done, "the support/stage/move result")
            r = res.result()
            if not r.result.success:
                raise ControllerError(f"support/stage/move: {r.result.message}")
        return True

    def step_to(self, t: float) -> None:
        """Step the paused node until simulation time t (s)."""
        while self.c.sim_time < t - 1e-12:
            now = self.c.sim_time
            d = round(min(self.dt, t - now) * 1e9) / 1e9
            self.c.step(max(d, 1e-9))

    def settle(self, t_limit: float, stages=("pusher", "support")) -> None:
        """Closed loop: step until every move sent so far to ``stages`` is DONE and those
        stages are at rest (from command_status and the stage states), at most until t_limit
        (s). (Only the stages the next phase moves: in (i) the support finger is still
        rising, clear of the sphere, as in the scene.)"""
        while True:
            for cmd, s in self.sent:
                if any(m.status == 1 for m in s.statuses):  # REJECTED
                    reason = next(m.reason for m in s.statuses if m.status == 1)
                    raise ControllerError(f"{cmd}: rejected: {reason}")
            moves = [s for cmd, s in self.sent if cmd[0] in stages]
            done = all(self.arrived(s) for s in moves)
            if done and not any(self.stage(w)[1] for w in stages):
                return
            if self.c.sim_time >= t_limit - 1e-12:
                raise ControllerError(f"stages still moving at t = {self.c.sim_time:.6g} s")
            self.c.step(self.dt)

    def judge(self, name: str, kind: str) -> dict:
        """The step's outcome from the latest object/state (ground truth, the judge only)."""
        from micro_osc_sim.planar.outcome import step_outcome

        m = self.c.object_states[-1]
        st = {c.name: int(c.interface) for c in m.contacts}
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        return {"name": name, "kind": kind, "t_s": t,
                "outcome": step_outcome(kind, st.get("eo", 0), st.get("sf", 0), st.get("os", 0)),
                "states": st}

    def run(self) -> dict:
        """(a)-(i); the report: each step's outcome, each phase's laser amplitude (m)."""
        self.c.step(self.dt)  # the first states of both stages
        self.expected = {w: self.stage(w)[0] for w in ("pusher", "support")}
        steps = list(STEPS)
        report = {"steps": [], "phases": []}
        plan = phases()
        for i, (label, cmds) in enumerate(plan):
            t_start = cmds[0][0]
            t_next = plan[i + 1][1][0][0] if i + 1 < len(plan) else END
            self.step_to(t_start - self.dt)
            moving = tuple(dict.fromkeys(c[0] for _, c in cmds if c[0] != "drive"))
            self.settle(t_start, moving)  # the stages this phase moves have arrived
            for t, cmd in cmds:
                self.send(t, cmd)
            # Step to the next phase's start, judging the steps that fall in between.
            while steps and steps[0][2] <= t_next:
                name, kind, t_judge = steps.pop(0)
                self.step_to(t_judge)
                report["steps"].append(self.judge(name, kind))
            self.step_to(t_next - self.dt)
            report["phases"].append({"phase": label, "t_s": t_start,
                                     "laser_amplitude_m": self.laser_amplitude(t_start,
                                                                               t_next)})
        self.step_to(END)
        report["outcomes"] = {s["name"]: s["outcome"] for s in report["steps"]}
        report["sim_time_s"] = self.c.sim_time
        return report


def main(argv=None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from micro_osc_sim.testing import SimClient

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dt", type=float, default=5e-4, help="s of simulation time per step")
    ap.add_argument("--support-action", action="store_true",
                    help="move the support finger with the support/stage/move action")
    args = ap.parse_args(argv)
    context = rclpy.Context()
    rclpy.init(context=context)
    ex = SingleThreadedExecutor(context=context)
    client = SimClient(context, ex, name="pick_and_place_controller", lockstep=True)
    try:
        report = PickAndPlaceController(client, dt=args.dt,
                                        support_action=args.support_action).run()
    except ControllerError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    finally:
        client.close()
        ex.shutdown()
        context.try_shutdown()
    for s in report["steps"]:
        print(f"{s['name']:<8} {s['kind']:<8} t = {s['t_s']:.4f} s  {s['outcome']}")
    print(json.dumps(report["outcomes"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
