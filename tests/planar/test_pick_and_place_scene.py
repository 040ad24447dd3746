"""The protocol of the built-in scene pick_and_place: in (g) the pushing finger, still ringing
micrometres in its first vertical mode from (d)-(e), is repositioned over the sphere in free
air and comes down onto the top at a finite speed, so the contact starts by an approach (a
closing speed of mm/s and an elastic indentation of tens of nm), not by a jump that lands the
finger micrometres inside the sphere (before this test: eo gap -2.33 um at 56.52 ms and a
2.3 um plastic dent)."""

from __future__ import annotations

import numpy as np

from micro_osc_sim.planar.run import run_planar
from micro_osc_sim.scene.load import load_scene

T_G = 0.0565  # s: (g) starts
T_DRIVE = 0.067  # s: the drive up-down on (the finger on the top)


def test_g_reaches_the_top_by_an_approach_not_a_jump():
    res = run_planar(load_scene("pick_and_place", overrides=[f"duration={T_DRIVE}"]))
    assert res.rejections() == []
    tr = res.sim.trace()
    t = tr["t"]
    g = tr["eo.gap"][t > T_G]
    # In free air right after the repositioning: more than the ringing above the top.
    first = g[0]
    assert first > 5e-6, first
    # The first eo contact of (g): entered at a closing speed of a few mm/s (the stage's
    # 1 mm/s plus the ringing's 109 Hz x ~3 um), not at a jump.
    entries = [e for e in res.sim.events if e.t > T_G and e.contact == "eo"
               and e.what == "interface" and e.new == "CONTACT"]
    assert entries, "the pushing finger never reached the top in (g)"
    # 2.99 mm/s, -51.1 nm: bench/planar_states.py --volts 5 --window 0.0566 0.0665
    assert 0.0 < entries[0].v_imp < 0.01, entries[0]
    assert T_G + 5e-3 < entries[0].t < T_DRIVE, entries[0]
    # The deepest eo overlap of (g): an elastic indentation, far from the old 2.3 um.
    assert np.min(g) > -1e-7, np.min(g)
