"""An instantaneous stage move (max_speed = inf) that would put a finger, deflected as it is
at that instant, into the sphere is refused: a real stage cannot jump, and a contact that
starts micrometres deep is one no approach produces (the y-only Simulator's rule, g_eo < 0).
Refused alike by the simulator (StageJumpRefused and an event), by ``run_planar`` (the
scripted command not applied, counted in its row) and by the node's command path (a
rejection naming the topic). The gap the refusal reports is checked against the side face's
closed form."""

from __future__ import annotations

import math

import pytest

from micro_osc_sim.commands import SupportMove
from micro_osc_sim.planar.build import PUSHER, SUPPORT, build_planar
from micro_osc_sim.planar.run import format_steps, run_planar
from micro_osc_sim.planar.session import PlanarSession
from micro_osc_sim.planar.simulate import PlanarSimulator, StageJumpRefused
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.scene.schema import ApproachCommand, Command

R0 = 9.7e-5  # m: the sphere's radius
HALF_WIDTH = 1.5e-3  # m: half the strip's width (its side face is at centre z + this)
DEEP = 7e-6  # m: how far past touch the refused jumps aim


def _sim(t: float = 2e-4, overrides=()):
    scene = load_scene("pick_5v", overrides=list(overrides))
    setup = build_planar(scene)
    sim = PlanarSimulator(setup.model, setup.x0, setup.ist0,
                          dt_sample=1.0 / scene.laser.sample_rate)
    sim.advance(t)
    return sim


def test_a_jump_into_a_sphere_at_rest_reports_the_side_faces_closed_form_gap():
    """Drive off, everything at rest: no deflection, so the refused jump's gap is geometry
    alone, (z_o - r0) - (z_stage + w/2) = -DEEP."""
    sim = _sim(overrides=["drive.amplitude=0.0"])
    fi = sim.model.finger_index(PUSHER)
    pos = sim.stages[fi].state(sim.t)[0]
    assert sim.finger_points(sim.t)[fi] == pytest.approx([pos[2], pos[1]], abs=1e-15)
    with pytest.raises(StageJumpRefused) as err:
        sim.move_stage(PUSHER, (0.0, float(pos[1]), -(R0 + HALF_WIDTH) + DEEP), math.inf)
    got = float(err.value.reason.split("gap ")[1].split(" m")[0])  # printed to 3 digits
    assert got == pytest.approx(-DEEP, rel=5e-3)


def test_a_jump_into_the_sphere_is_refused_and_the_stage_stays():
    sim = _sim()
    fi = sim.model.finger_index(PUSHER)
    before = tuple(float(v) for v in sim.stages[fi].state(sim.t)[0])
    # The sphere at z = 0: the pushing finger's side face touches at centre z = -(r0 + w/2).
    z_touch = -(R0 + HALF_WIDTH)
    target = (before[0], before[1], z_touch + DEEP)
    n_events = len(sim.events)
    with pytest.raises(StageJumpRefused, match="into the sphere") as err:
        sim.move_stage(PUSHER, target, math.inf)
    assert tuple(float(v) for v in sim.stages[fi].state(sim.t)[0]) == before
    ev = sim.events[n_events:]
    assert [(e.what, e.contact) for e in ev] == [("rejected", PUSHER)]
    # Drive on: the reported gap includes the finger's lateral deflection at this instant
    # (the modal sum of finger_points, the routine the contact rows use too: a consistency
    # check; the closed form is the drive-off test above).
    dz = sim.finger_points(sim.t)[fi, 0] - before[2]
    z_o = float(sim.x[0])
    expected = (z_o - R0) - (target[2] + HALF_WIDTH + dz)
    got = float(str(err.value).split("gap ")[1].split(" m")[0])
    assert got == pytest.approx(expected, rel=1e-2, abs=2e-9)
    assert got == pytest.approx(-DEEP, abs=5e-7)
    sim.advance(sim.t + 1e-4)  # and the run goes on from where the stage was
    assert float(sim.stages[fi].state(sim.t)[0][2]) == before[2]


def test_a_jump_short_of_the_sphere_or_at_a_finite_speed_is_applied():
    sim = _sim()
    fi = sim.model.finger_index(PUSHER)
    y = float(sim.stages[fi].state(sim.t)[0][1])
    near = (0.0, y, -(R0 + HALF_WIDTH) - 1e-6)  # 1 um short of touch
    sim.move_stage(PUSHER, near, math.inf)
    assert float(sim.stages[fi].state(sim.t)[0][2]) == near[2]
    deep = (0.0, y, -(R0 + HALF_WIDTH) + DEEP)
    sim.move_stage(PUSHER, deep, 1e-3)  # a move at a finite speed: the contact decides
    assert not [e for e in sim.events if e.what == "rejected"]


def test_run_planar_does_not_apply_a_scripted_jump_into_the_sphere():
    scene = load_scene("pick_5v", overrides=["duration=0.0012"])
    z = -(R0 + HALF_WIDTH) + DEEP
    jump = Command(t=0.001, approach=ApproachCommand(z=z, max_speed=math.inf))
    scene = scene.model_copy(update={"commands": [*scene.commands, jump],
                                     "plane": scene.plane.model_copy(update={"steps": []})})
    res = run_planar(scene)
    assert [e.t for e in res.rejections()] == [pytest.approx(0.001)]
    assert res.row()["rejected"] == 1
    assert "refused at t = 0.001 s: pusher stage: an instantaneous move" in format_steps(res)
    fi = res.sim.model.finger_index(PUSHER)
    assert float(res.sim.stages[fi].state(res.sim.t)[0][2]) == pytest.approx(-1.617e-3)


@pytest.mark.parametrize("finger", [PUSHER, SUPPORT])
def test_the_node_rejects_a_jump_into_the_sphere_naming_the_topic(finger):
    ses = PlanarSession(load_scene("pick_5v"))
    ses.advance_to(2e-4)
    z_touch = R0 + HALF_WIDTH
    if finger == PUSHER:
        action, topic = ApproachCommand(z=-z_touch + DEEP, max_speed=math.inf), "stage/approach"
    else:
        action = SupportMove(ApproachCommand(z=z_touch - DEEP, max_speed=math.inf))
        topic = "support/stage/approach"
    stage = ses.sim.stage if finger == PUSHER else ses.sim.support_stage
    before = tuple(float(v) for v in stage.state(ses.sim.t)[0])
    res = ses.command(action)
    assert not res.accepted
    assert res.text.startswith(f"rejected {topic} at t = ")
    assert "into the sphere" in res.text and "use a finite max_speed" in res.text
    assert tuple(float(v) for v in stage.state(ses.sim.t)[0]) == before
    ses.advance_to(4e-4)  # the session goes on
    assert ses.sim.t == pytest.approx(4e-4)


def test_a_scripted_jump_into_the_sphere_is_rejected_on_the_command_path_when_due():
    """The node's and `run`'s path (``simulate_session``): the scene's command falls due,
    is refused when applied (the deflection then decides), and the rejection goes out as a
    message naming the topic; the run goes on."""
    from micro_osc_sim.session import simulate_session

    scene = load_scene("pick_5v", overrides=["duration=0.0012"])
    z = R0 + HALF_WIDTH - DEEP
    jump = Command(t=0.001, support=ApproachCommand(z=z, max_speed=math.inf))
    scene = scene.model_copy(update={"commands": [*scene.commands, jump],
                                     "plane": scene.plane.model_copy(update={"steps": []})})

    class Sink:
        def __init__(self):
            self.messages = []

        def write_message(self, topic, fields, t_ns):
            self.messages.append((topic, repr(fields), t_ns))

    ses = PlanarSession(scene)
    sink = Sink()
    simulate_session(ses, sink, scene.duration)
    hits = [m for m in sink.messages if "rejected support/stage/approach at t = 0.001" in m[1]]
    assert hits and all("into the sphere" in m[1] for m in hits), sink.messages[-5:]
    # Sent once at the command's time (later /diagnostics carry it as the last rejection).
    at = [m[0] for m in hits if m[2] == 1_000_000]
    assert at == ["/diagnostics"], [(m[0], m[2]) for m in hits]
    assert ses.sim.t == pytest.approx(0.0012)


def test_in_contact_a_jump_that_lessens_the_overlap_is_applied_and_one_that_deepens_it_not():
    from micro_osc_sim.planar.equations import C_G

    sim = _sim()
    fi = sim.model.finger_index(PUSHER)
    k = sim.model.contact_names.index("eo")
    y = float(sim.stages[fi].state(sim.t)[0][1])
    sim.move_stage(PUSHER, (0.0, y, -(R0 + HALF_WIDTH) + 2e-6), 1e-2)  # into contact
    while sim.rows_at(sim.t, sim.x)[k, C_G] >= 0.0:
        assert sim.t < 0.04, "the pushing finger never reached the sphere"
        sim.advance(sim.t + 2e-4)
    g0 = float(sim.rows_at(sim.t, sim.x)[k, C_G])
    z = float(sim.stages[fi].state(sim.t)[0][2])
    sim.move_stage(PUSHER, (0.0, y, z + 0.5 * g0), math.inf)  # out by half the overlap
    g1 = float(sim.rows_at(sim.t, sim.x)[k, C_G])
    assert g0 < g1 < 0.0, (g0, g1)
    with pytest.raises(StageJumpRefused, match="into the sphere"):
        sim.move_stage(PUSHER, (0.0, y, z + 0.5 * g0 + 1e-6), math.inf)  # 1 um deeper
    assert float(sim.stages[fi].state(sim.t)[0][2]) == pytest.approx(z + 0.5 * g0)
