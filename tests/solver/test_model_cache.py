"""The per-process cache of the Model's costly parts (issue 16 goal 6: model build per point).

A sweep worker builds one Model per point; the beam (FEM + modes), the k_mv calibration and the
quasi-static air table are memoised by the scene values they depend on. A cached part must be
the one a fresh build gives (bit for bit) and must not be reused when one of its inputs changes.
"""

import numpy as np

from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.solver import model as M


def test_points_that_keep_the_beam_share_its_parts_bit_identically():
    M.clear_part_cache()
    a = M.build_model(load_scene("paper_10v", ["drive.amplitude=5.0"]))
    b = M.build_model(load_scene("paper_10v", ["drive.amplitude=20.0",
                                               "fluid.relative_humidity=0.8"]))
    assert b.beam is a.beam and b.air is a.air and b.k_mv == a.k_mv
    M.clear_part_cache()
    fresh = M.build_model(load_scene("paper_10v", ["drive.amplitude=20.0"]))
    assert fresh.beam is not a.beam and fresh.k_mv == a.k_mv
    assert np.array_equal(fresh.beam.omega, a.beam.omega)
    assert np.array_equal(fresh.air.ln_g, a.air.ln_g)


def test_a_changed_input_rebuilds_the_part():
    base = M.build_model(load_scene("paper_10v"))
    other = M.build_model(load_scene("paper_10v", ["model.n_modes=6", "sphere.film=2e-9"]))
    assert other.beam is not base.beam and other.beam.n_modes == 6
    assert other.air is not base.air
    assert not np.array_equal(other.air.ln_g, base.air.ln_g)
