"""The node's bridge on a planar scene (Fig. 1's pick and place): ``SimBridge`` on the
``planar.session.PlanarSim``, with the support finger's commands (``support/stage/approach``,
``support/stage/stop``) and a stage move awaited per stage. No rclpy here."""

from __future__ import annotations

from micro_osc_sim.commands import SupportMove
from micro_osc_sim.outputs import DRIVE_STATE, drive_fields, to_ns
from micro_osc_sim.planar.session import PlanarSessionMixin
from micro_osc_sim.ros.bridge import SUPPORT, SimBridge, stage_prefix
from micro_osc_sim.samples import SimStatus
from micro_osc_sim.scene.schema import Scene


def _is_support(ticket) -> bool:
    return ticket is not None and stage_prefix(ticket.topic) == SUPPORT


class PlanarBridge(PlanarSessionMixin, SimBridge):
    """The node's bridge on a planar scene: ``SimBridge`` with the support finger's commands
    (``support/stage/approach``, ``support/stage/stop``, ``support/stage/move``) and a stage
    move awaited per stage (a support move never supersedes the pushing finger's)."""

    def __init__(self, scene: Scene, samples_per_message: int = 100,
                 object_state_rate_hz: float = 1000.0, lockstep: bool = False):
        self._init_planar(scene, samples_per_message, object_state_rate_hz, lockstep)
        self._init_feedback()
        self._support_move = None

    def drive_state(self, t: float | None = None) -> tuple:
        a, f, p, on = self.sim.drive
        t = self.sim.t if t is None else t
        return (DRIVE_STATE, drive_fields(t, a, f, p, on, self.sim.direction), to_ns(t))

    def stage_position(self, prefix: str = "") -> tuple:
        if prefix == SUPPORT:
            return self.sim.support_status()[0]
        return SimBridge.stage_position(self, prefix)

    def feedback(self, out):
        """SimBridge.feedback, the pushing finger's and the support finger's stage commands
        each tracked on their own stage."""
        pusher_applied = [(tk, r) for tk, r in out.applied if not _is_support(tk)]
        support_applied = [(tk, r) for tk, r in out.applied if _is_support(tk)]
        scripted_p = [r for r in out.scripted if not isinstance(r.action, SupportMove)]
        scripted_s = [r for r in out.scripted if isinstance(r.action, SupportMove)]
        out.applied, out.scripted = pusher_applied, scripted_p
        msgs = SimBridge.feedback(self, out)  # appends its messages to out.messages
        # The support finger's: the same state machine on its own stage.
        self._move, keep = self._support_move, self._move
        st_status = self.sim.status
        sup_pos, sup_moving, sup_stop = self.sim.support_status()
        self.sim.status = lambda: SimStatus(self.sim.t, None, "", self.sim.drive, sup_pos,
                                            sup_moving, sup_stop)
        try:
            sub = type(out)(applied=support_applied, scripted=scripted_s)
            more = SimBridge.feedback(self, sub)
            more = [m for m in more if m[0] != "/drive/state"]
        finally:
            self.sim.status = st_status
            self._support_move, self._move = self._move, keep
        out.applied = pusher_applied + support_applied
        out.scripted = scripted_p + scripted_s
        out.messages.extend(more)
        out.messages.sort(key=lambda m: m[2])
        return msgs + more

    def cancel_pending(self, why: str) -> list:
        msgs = SimBridge.cancel_pending(self, why)
        self._move, keep = self._support_move, self._move
        try:
            msgs.extend(self._supersede(self.t, 0, "the reset service"))
        finally:
            self._support_move, self._move = None, keep
        return msgs


def make_bridge(scene: Scene, **kw) -> SimBridge:
    """The node's bridge for ``scene``: a PlanarBridge for a scene with [plane]."""
    if scene.plane is not None:
        return PlanarBridge(scene, **kw)
    return SimBridge(scene, **kw)



