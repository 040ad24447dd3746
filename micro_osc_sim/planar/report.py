"""``micro-osc-sim run`` for a planar scene: the run, its steps' outcomes printed, and its
summary (JSON), figure (PNG: the sphere's path in the plane, the fingers, the laser) and MCAP
bag (the node's topics: laser, object/state with the planar fields, stage/state and
support/stage/state, the commands, /diagnostics) written beside each other (docs/planar.md
"Running a planar scene"). The recorded run goes through ``planar.session.simulate_planar``,
the command path the node uses for the same scene; ``--rerun`` streams it to rerun's plane
view (``record.rerun_log.PlanarRerunLogger``; docs/recording.md "rerun")."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from micro_osc_sim.errors import InputError, escaped
from micro_osc_sim.files import publish, refuse, savefig, temp_beside, write_bytes_new
from micro_osc_sim.planar.run import PlanarResult, format_steps, run_planar
from micro_osc_sim.scene.schema import Scene


def summary(result: PlanarResult) -> dict:
    """The run's summary (SI): scene, simulated and wall time, counters, each step's outcome
    and states, the events (``_event``: transitions and the judged steps, in time order)."""
    sim = result.sim
    c = sim.counters
    return {
        "scene": result.setup.scene.name,
        "simulated_s": float(sim.t),
        "wall_s": float(result.wall_s),
        "steps": int(c.steps), "restarts": int(c.restarts), "function_evaluations": int(c.nfev),
        "outcomes": result.outcomes(),
        "step_table": [{"name": s.name, "kind": s.kind, "t_s": float(s.t),
                        "outcome": s.outcome, "states": s.states} for s in result.steps],
        "events": [_event(e) for e in sim.events],
    }


def _event(e) -> dict:
    """One PlanarEvent as the summary has it: a judged step as {t_s, what "step", step, kind,
    outcome}; a transition as {t_s, contact, what, old, new, v_imp_m_per_s}."""
    if e.what == "step":
        return {"t_s": float(e.t), "what": "step", "step": e.contact, "kind": e.old,
                "outcome": e.new}
    return {"t_s": float(e.t), "contact": e.contact, "what": e.what, "old": e.old,
            "new": e.new, "v_imp_m_per_s": float(e.v_imp)}


def plot(result: PlanarResult, path: Path, title: str, force: bool = False) -> None:
    """The sphere's centre (z, y) and the fingers' contact points over the run, and the laser
    and the interface states against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = result.sim.trace()
    t = tr["t"]
    fig, (ax0, ax1, ax2) = plt.subplots(3, 1, figsize=(8, 9), constrained_layout=True)
    ax0.plot(tr["z"] * 1e6, tr["y"] * 1e6, lw=0.8, label="sphere centre")
    for f in result.setup.model.fingers:
        ax0.plot(tr[f"{f.name}.z"] * 1e6, tr[f"{f.name}.y"] * 1e6, lw=0.6,
                 label=f"{f.name} (contact point, underside)")
    ax0.axhline(result.setup.scene.y_s * 1e6, color="k", lw=0.8, label="substrate")
    ax0.invert_yaxis()  # y points down, towards the substrate
    ax0.set_xlabel("z (µm)")
    ax0.set_ylabel("y (µm, down)")
    ax0.legend(fontsize=7)
    ax0.set_title(title)
    ax1.plot(t * 1e3, tr["laser"] * 1e6, lw=0.6)
    ax1.set_ylabel("laser (µm)")
    for k, name in enumerate(result.setup.model.contact_names):
        ax2.step(t * 1e3, tr[f"{name}.state"] + 3 * k, where="post", lw=0.8, label=name)
    ax2.set_yticks([0, 1, 2, 3, 4, 5, 6, 7, 8][:3 * result.setup.model.n_contacts])
    ax2.set_ylabel("state (FLYING 0, DIVING 1, CONTACT 2; +3 per contact)")
    for s in result.steps:
        for ax in (ax1, ax2):
            ax.axvline(s.t * 1e3, color="grey", lw=0.5, ls=":")
        ax2.annotate(f"{s.name}: {s.outcome}", (s.t * 1e3, 3 * result.setup.model.n_contacts - 0.5),
                     fontsize=7, rotation=90, va="top")
    ax2.set_xlabel("t (ms)")
    ax2.legend(fontsize=7)
    savefig(fig, path, force)
    plt.close(fig)


def run_planar_cli(scene: Scene, duration: float, out: Path | None, force: bool,
                   record: bool, rerun: str = "off") -> int:
    """Run a planar scene for ``duration`` s, print its steps, write OUT (.json; the caller
    names it), its .png and .mcap; rerun: off | save:PATH.rrd | spawn | connect[:ADDR] (the
    y-only run's rule: a save file is refused if it exists unless ``force``, is written to a
    temporary name and renamed when complete); the exit code (0; 3 when the simulation
    failed)."""
    from micro_osc_sim.errors import SimulationError
    from micro_osc_sim.record.rerun_log import parse_mode

    try:
        rr_mode, rr_arg = parse_mode(str(rerun))
    except ValueError as e:
        raise InputError(str(e)) from None

    if record:
        out = Path(out)
        png = out.with_suffix(".png")
        if png == out:
            raise InputError(f"--out {out}: the summary and its PNG would have the same name; "
                             f"give the summary the suffix .json")
        if not force:
            refuse(out, "--force", "--out")
            refuse(png, "--force", "--out's PNG")
    if duration != scene.duration:
        scene = scene.model_copy(update={"duration": duration})
    bag = None
    if record:
        bag = out.with_suffix(".mcap")
        if not force:
            refuse(bag, "--force", "--out's bag")
    if rr_mode == "save":
        rr_path = Path(rr_arg)
        from micro_osc_sim.record.recorder import partial_path

        if record and rr_path in (out, png, bag, partial_path(bag)):
            raise InputError(f"--rerun save:{rr_arg}: the same file as the summary, its PNG "
                             f"or its bag")
        if rr_path.is_dir() and not rr_path.is_symlink():
            raise InputError(f"--rerun save:{rr_arg}: is a directory; give a file (.rrd)")
        if not force:
            refuse(rr_path, "--force", "--rerun save:")
    rr_log, rr_tmp = (_open_rerun(scene, rr_mode, rr_arg, rerun) if rr_mode != "off"
                      else (None, None))
    on_chunk = None if rr_log is None else (lambda o: rr_log.log_chunk(o.samples, None))
    try:
        if record:
            result = _recorded_run(scene, bag, force, on_chunk)
        elif rr_log is not None:  # the command path, the messages dropped
            result = _recorded_run(scene, None, force, on_chunk)
        else:
            result = run_planar(scene)
    except SimulationError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    finally:
        _close_rerun(rr_log, rr_tmp, rr_arg, force)
    print(f"scene           {escaped(scene.name)} (planar, docs/planar.md)")
    print(format_steps(result))
    rr_line = (f"rerun           {rr_arg} ({rr_log.frames} frames of the plane)"
               if rr_log is not None and rr_mode == "save" else None)
    if not record:
        print("wrote           nothing (--no-record)")
        if rr_line:
            print(rr_line)
        return 0
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_new(out, json.dumps(summary(result), indent=1).encode(), force)
    plot(result, png, escaped(scene.name), force)
    print(f"wrote           {out}, {png} and {bag}")
    if rr_line:
        print(rr_line)
    return 0


def _open_rerun(scene: Scene, mode: str, arg: str | None, text: str):
    """(PlanarRerunLogger or None, the temporary .rrd or None): a viewer problem is a warning
    and the run goes on without rerun (as the y-only run)."""
    from micro_osc_sim.record.rerun_log import PlanarRerunLogger

    target, tmp = arg, None
    if mode == "save":  # the .rrd goes to a fresh name, renamed when it is complete
        try:
            fd, tmp = temp_beside(Path(arg), "partial")
            os.close(fd)
            target = str(tmp)
        except OSError as e:
            print(f"warning: rerun {text}: cannot write beside {arg}: {e.strerror or e}; "
                  f"running without rerun", file=sys.stderr)
            return None, None
    try:
        return PlanarRerunLogger(mode, target, scene), tmp
    except Exception as e:  # noqa: BLE001 - a viewer problem must not stop the run
        print(f"warning: rerun {text}: {e}; running without rerun", file=sys.stderr)
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
        return None, None


def _close_rerun(rr_log, tmp: Path | None, arg: str | None, force: bool) -> None:
    """Finish the stream; a save file renamed from its temporary name to ``arg``."""
    if rr_log is None:
        return
    rr_log.close()
    if tmp is not None:
        try:
            publish(tmp, Path(arg), force)
        except InputError as e:
            print(f"warning: rerun: {e} (the recording is at {tmp})", file=sys.stderr)


PLANAR_RUN_TOPICS = ("/laser/displacement", "/object/state", "/stage/state",
                     "/support/stage/state", "/clock", "/diagnostics", "/drive_voltage",
                     "/stage/approach", "/support/stage/approach")


def _recorded_run(scene: Scene, bag: Path | None, force: bool, on_chunk=None
                  ) -> PlanarResult:
    """The run through the command path, recorded to ``bag`` (MCAP; None: the messages
    dropped); its PlanarResult. on_chunk: ``simulate_planar``'s (rerun)."""
    from micro_osc_sim.planar.session import simulate_planar
    from micro_osc_sim.record.msgdefs import TOPICS
    from micro_osc_sim.record.recorder import BagRecorder, NullRecorder, recording_metadata

    if bag is None:
        rec = NullRecorder()
    else:
        md = recording_metadata(scene, "micro-osc-sim run", {
            "duration_s": repr(float(scene.duration)), "planar": "true",
            "scripted_commands": "on_topics"})
        bag.parent.mkdir(parents=True, exist_ok=True)
        rec = BagRecorder(bag, md, topics={t: TOPICS[t] for t in PLANAR_RUN_TOPICS},
                          overwrite=force)
    try:
        res = simulate_planar(scene, rec, on_chunk=on_chunk)
    finally:
        rec.close()
    if res.error is not None:
        raise res.error
    return PlanarResult(res.steps, res.sim, res.wall, res.setup)


