"""Each step's outcome in the pick and place of Fig. 1 (docs/planar.md "Outcomes"): a pure
function of the three interface states (eo: pushing finger, sf: support finger, os:
substrate) at the time the step is judged. An interface holds the sphere by a bridge or a
contact (``outcome.holds``: not FLYING).

  pick    (b)-(d): picked   the substrate lets go (os FLYING), a finger holds it
                   dropped  the substrate still holds it
                   lost     nothing holds it
  place   (e):     placed   the substrate holds it
                   carried  only the fingers hold it
                   lost     nothing holds it
  remove  (f):     removed  the pushing finger lets go (eo FLYING)
                   carried  the pushing finger holds it and nothing else does
                   held     the pushing finger still holds it, and so does something else
  release (i):     released the substrate holds it and no finger does
                   carried  a finger holds it (either: the support finger counts) and the
                            substrate does not
                   held     the substrate and a finger hold it
                   lost     nothing holds it
                   With no support finger (sf FLYING) this is the y-only outcome
                   (``outcome.classify`` of eo and os).
"""

from __future__ import annotations

from micro_osc_sim.outcome import holds

STEP_OUTCOMES = {
    "pick": ("picked", "dropped", "lost"),
    "place": ("placed", "carried", "lost"),
    "remove": ("removed", "carried", "held"),
    "release": ("released", "carried", "lost", "held"),
}
#: The outcome of each kind that counts as the step's success.
SUCCESS = {"pick": "picked", "place": "placed", "remove": "removed", "release": "released"}


def step_outcome(kind: str, s_eo: int, s_sf: int, s_os: int) -> str:
    """The outcome (``STEP_OUTCOMES[kind]``) from the interface states of the pushing finger,
    the support finger (FLYING when there is none) and the substrate."""
    fingers = holds(s_eo) or holds(s_sf)
    if kind == "pick":
        if holds(s_os):
            return "dropped"
        return "picked" if fingers else "lost"
    if kind == "place":
        if holds(s_os):
            return "placed"
        return "carried" if fingers else "lost"
    if kind == "remove":
        if not holds(s_eo):
            return "removed"
        return "held" if (holds(s_sf) or holds(s_os)) else "carried"
    if kind == "release":
        if holds(s_os):
            return "held" if fingers else "released"
        return "carried" if fingers else "lost"
    raise ValueError(f"step kind {kind!r}: must be one of {sorted(STEP_OUTCOMES)}")
