"""What ``micro-osc-sim run`` of a planar scene writes besides its bag (``run.run_planar_cli``;
docs/planar.md): the summary (JSON: steps' outcomes, counters, events) and the figure (PNG:
the sphere's path in the plane, the fingers, the laser, the interface states). No bags here:
the recorded run (``planar.session.simulate_planar``) and its bag and rerun stream are
``run``'s, so that the planar package does not depend on ``record`` (which re-simulates
planar bags on ``planar.session``; tests/test_layering.py)."""

from __future__ import annotations

from pathlib import Path

from micro_osc_sim.files import savefig
from micro_osc_sim.planar.run import PlanarResult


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
    outcome}; a command refused when applied as {t_s, what "rejected", finger, reason}; a
    transition as {t_s, contact, what, old, new, v_imp_m_per_s}."""
    if e.what == "step":
        return {"t_s": float(e.t), "what": "step", "step": e.contact, "kind": e.old,
                "outcome": e.new}
    if e.what == "rejected":
        return {"t_s": float(e.t), "what": "rejected", "finger": e.contact, "reason": e.new}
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
