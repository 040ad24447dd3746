"""Each step's outcome (planar.outcome.step_outcome) over every combination of the three
interface states: the release step reduces to the y-only outcome without a support finger, and
counts the support finger as a finger when there is one (docs/planar.md "Outcomes")."""

from __future__ import annotations

import itertools

import pytest

from micro_osc_sim.interfaces.states import CONTACT, DIVING, FLYING
from micro_osc_sim.outcome import classify
from micro_osc_sim.planar.outcome import STEP_OUTCOMES, step_outcome

STATES = (FLYING, DIVING, CONTACT)


@pytest.mark.parametrize("s_eo,s_os", list(itertools.product(STATES, STATES)))
def test_release_without_a_support_finger_is_the_y_only_outcome(s_eo, s_os):
    assert step_outcome("release", s_eo, FLYING, s_os) == classify(s_eo, s_os)


def test_release_counts_the_support_finger():
    # (h) went wrong: the support finger lifted the sphere off the substrate.
    assert step_outcome("release", FLYING, CONTACT, FLYING) == "carried"
    assert step_outcome("release", FLYING, DIVING, FLYING) == "carried"
    # Both fingers gone, sphere on the substrate: the success.
    assert step_outcome("release", FLYING, FLYING, CONTACT) == "released"
    # A bridge to the support finger still stands: not released yet.
    assert step_outcome("release", FLYING, DIVING, CONTACT) == "held"
    assert step_outcome("release", FLYING, FLYING, FLYING) == "lost"


@pytest.mark.parametrize("kind", sorted(STEP_OUTCOMES))
def test_every_state_combination_has_a_listed_outcome(kind):
    seen = {step_outcome(kind, *s) for s in itertools.product(STATES, repeat=3)}
    assert seen <= set(STEP_OUTCOMES[kind])
    assert seen == set(STEP_OUTCOMES[kind])  # each listed outcome can happen


def test_an_unknown_step_kind_is_refused():
    with pytest.raises(ValueError, match="step kind 'grab'"):
        step_outcome("grab", FLYING, FLYING, FLYING)
