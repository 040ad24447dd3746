"""Run a planar scene: its command script on the planar simulator, each step judged at its
time (``[[plane.steps]]``; docs/planar.md). ROS-free; ``micro-osc-sim run`` calls it for a
scene with [plane]."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from micro_osc_sim.interfaces.states import FLYING, STATE_NAMES
from micro_osc_sim.planar.build import PUSHER, SUPPORT, PlanarSetup, build_planar
from micro_osc_sim.planar.layout import I_STATE
from micro_osc_sim.planar.outcome import step_outcome
from micro_osc_sim.planar.simulate import PlanarEvent, PlanarSimulator, StageJumpRefused
from micro_osc_sim.scene.schema import Scene


@dataclass
class StepResult:
    """A judged step: its name, kind, time (s), outcome, and the interface states then."""

    name: str
    kind: str
    t: float
    outcome: str
    states: dict


@dataclass
class PlanarResult:
    """What a planar run returns: the steps' outcomes, the simulator (samples, events,
    counters), the wall time (s)."""

    steps: list[StepResult]
    sim: PlanarSimulator
    wall_s: float
    setup: PlanarSetup
    events: list = field(default_factory=list)

    def outcomes(self) -> dict:
        """{step name: outcome}."""
        return {s.name: s.outcome for s in self.steps}

    def rejections(self) -> list:
        """The commands refused when applied (PlanarEvent what "rejected"), in time order."""
        return [e for e in self.sim.events if e.what == "rejected"]

    def row(self) -> dict:
        """A sweep table's columns of the run: each step's outcome (``step_<name>``), the last
        step's as ``outcome``, rejected (commands refused when applied), steps, rtf, t_end_s
        (s), status."""
        sim = self.sim
        row = {f"step_{s.name}": s.outcome for s in self.steps}
        row.update(outcome=self.steps[-1].outcome if self.steps else "",
                   rejected=len(self.rejections()),
                   steps=int(sim.counters.steps), t_end_s=float(sim.t),
                   rtf=float(sim.t) / self.wall_s if self.wall_s > 0 else math.nan,
                   status="ok", error="")
        return row


def _target(sim: PlanarSimulator, finger: str, cmd) -> tuple:
    """The (x, y, z) target (m) of an approach command for finger's stage; x must stay."""
    st = sim.stages[sim.model.finger_index(finger)]
    pos, _, _ = st.state(sim.t)
    out = list(pos)
    for k, name in enumerate("xyz"):
        v = getattr(cmd, name)
        if v is None:
            continue
        out[k] = pos[k] + v if cmd.relative else v
    if out[0] != pos[0]:
        raise ValueError(f"{finger} stage: a planar scene keeps x (the contact point along the "
                         f"strip) fixed; x = {out[0]!r} m asked, {pos[0]!r} m now")
    return tuple(out)


def script_amplitude(scene: Scene, amplitude: float, enabled: bool) -> float:
    """A scripted drive's amplitude (V): plane.drive_amplitude for a drive that oscillates
    (enabled, amplitude > 0) when the scene sets it, else the command's own."""
    v = scene.plane.drive_amplitude if scene.plane is not None else None
    return v if (v is not None and enabled and amplitude > 0.0) else amplitude


def apply_command(sim: PlanarSimulator, c, scene: Scene | None = None) -> None:
    """Apply one scene command (``scene.schema.Command``) at the simulator's time (the
    scene's plane.drive_amplitude, when set, for an oscillating drive)."""
    if c.drive is not None:
        d = c.drive
        amp = d.amplitude if scene is None else script_amplitude(scene, d.amplitude, d.enabled)
        sim.set_drive(PUSHER, amp, d.frequency, d.phase, d.enabled, d.direction)
    elif c.approach is not None:
        sim.move_stage(PUSHER, _target(sim, PUSHER, c.approach), c.approach.max_speed)
    elif c.support is not None:
        sim.move_stage(SUPPORT, _target(sim, SUPPORT, c.support), c.support.max_speed)
    elif c.zero_laser:
        sim.zero_laser()


def judge(sim: PlanarSimulator, name: str, kind: str) -> StepResult:
    """Judge a step now (``planar.outcome.step_outcome``); the outcome is also an event of
    the run (``PlanarEvent`` what "step": contact = the step's name, old = its kind, new = the
    outcome)."""
    m = sim.model
    st = {n: int(sim.ist[k, I_STATE]) for k, n in enumerate(m.contact_names)}
    out = step_outcome(kind, st.get("eo", FLYING), st.get("sf", FLYING), st.get("os", FLYING))
    sim.events.append(PlanarEvent(sim.t, name, "step", kind, out))
    return StepResult(name, kind, sim.t, out, {n: STATE_NAMES[s] for n, s in st.items()})


def run_planar(scene: Scene, rtol: float | None = None, atol: float | None = None
               ) -> PlanarResult:
    """Run the whole planar scene; returns its ``PlanarResult``."""
    t0 = time.perf_counter()
    setup = build_planar(scene, rtol=rtol, atol=atol)
    sim = PlanarSimulator(setup.model, setup.x0, setup.ist0,
                          dt_sample=1.0 / scene.laser.sample_rate)
    d = scene.drive
    sim.set_drive(PUSHER, script_amplitude(scene, d.amplitude, d.enabled), d.frequency, d.phase,
                  d.enabled, d.direction)
    # Commands before steps at one instant: a step judged at t sees the commands of t applied.
    agenda = [(c.t, 0, i, c) for i, c in enumerate(scene.commands)]
    agenda += [(s.t, 1, i, s) for i, s in enumerate(scene.plane.steps)]
    agenda.sort(key=lambda a: (a[0], a[1], a[2]))
    steps = []
    for t, kind, _, item in agenda:
        if t > scene.duration:
            break
        sim.advance(t)
        if kind == 0:
            try:
                apply_command(sim, item, scene)
            except StageJumpRefused:
                pass  # not applied, as the node refuses it; an event "rejected" of the run
        else:
            steps.append(judge(sim, item.name, item.kind))
    sim.advance(scene.duration)
    return PlanarResult(steps, sim, time.perf_counter() - t0, setup)


def format_steps(result: PlanarResult) -> str:
    """The steps' outcomes as a small table."""
    lines = [f"{'step':<12} {'kind':<8} {'t (s)':>9}  outcome    eo / sf / os"]
    for s in result.steps:
        states = " / ".join(s.states.get(n, "-") for n in ("eo", "sf", "os"))
        lines.append(f"{s.name:<12} {s.kind:<8} {s.t:>9.4f}  {s.outcome:<10} {states}")
    for e in (e for e in result.sim.events if e.what == "rejected"):
        lines.append(f"refused at t = {e.t:.6g} s: {e.contact} stage: {e.new}")
    c = result.sim.counters
    lines.append(f"{c.steps} steps, {c.restarts} restarts, {result.wall_s:.2f} s wall, "
                 f"simulated {result.sim.t:.4g} s (RTF {result.sim.t / result.wall_s:.3g})"
                 if result.wall_s > 0 and math.isfinite(result.wall_s) else "")
    return "\n".join(lines)
