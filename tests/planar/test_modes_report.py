"""`micro-osc-sim modes` of a planar scene lists every finger's vertical and lateral families
as the planar model has them; checked against limits: the vertical family of the pushing
finger is the y-only beam's, and a strip whose lateral second moments equal its vertical ones
bends alike both ways."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np

from micro_osc_sim.cli import main
from micro_osc_sim.reports import modes_report
from micro_osc_sim.scene.load import load_scene


def test_planar_vertical_family_is_the_y_only_beam():
    rep = modes_report(load_scene("pick_5v"))
    y = rep["planar"]["pusher"]["y"]
    np.testing.assert_allclose(y["omega_rad_s"], rep["omega_rad_s"], rtol=1e-12)
    np.testing.assert_allclose(y["damping_ratio"], rep["damping_ratio"], rtol=1e-9)
    assert set(rep["planar"]) == {"pusher", "support"}


def test_equal_second_moments_give_equal_families():
    s = load_scene("pick_5v", overrides=[
        "beam.lateral_second_moment=6.75e-15", "piezo.lateral_second_moment=2.45e-14"])
    p = modes_report(s)["planar"]["pusher"]
    np.testing.assert_allclose(p["z"]["omega_rad_s"], p["y"]["omega_rad_s"], rtol=1e-12)


def test_the_command_prints_the_lateral_family():
    rep = modes_report(load_scene("pick_5v"))["planar"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["modes", "pick_5v"]) == 0
    first = rep["pusher"]["z"]["frequency_hz"][0]
    assert f"planar pusher finger, lateral (z): {first:.1f} Hz" in buf.getvalue()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["modes", "pick_5v", "--json"]) == 0
    assert json.loads(buf.getvalue())["planar"] == rep
    # The lateral family is the stiffer one (lateral second moments 100x the vertical): its
    # first mode lies above the vertical first mode by about sqrt(100).
    for f in ("pusher", "support"):
        ratio = rep[f]["z"]["frequency_hz"][0] / rep[f]["y"]["frequency_hz"][0]
        assert 5.0 < ratio < 15.0, (f, ratio)
