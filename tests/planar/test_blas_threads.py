"""The planar integration runs BLAS on one thread whatever the caller's setting: LAPACK's LU
differs in the last digits with the thread count, and a boundary member of the pick and place
was picked on one thread and dropped on two (docs/pick_and_place.md); so run, the node and a
sweep's workers must give the same bits."""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from micro_osc_sim.planar.run import run_planar
from micro_osc_sim.planar.simulate import PlanarSimulator
from micro_osc_sim.scene.load import load_scene

SHORT = ["duration=0.004"]


def _blas_threads() -> set[int]:
    return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_the_integration_sees_one_blas_thread(monkeypatch):
    seen = []
    piece = PlanarSimulator._integrate_piece

    def spy(self, t_end):
        seen.append(_blas_threads())
        return piece(self, t_end)

    monkeypatch.setattr(PlanarSimulator, "_integrate_piece", spy)
    with threadpool_limits(limits=2, user_api="blas"):
        run_planar(load_scene("pick_5v", overrides=SHORT))
        assert _blas_threads() == {2}  # the caller's setting is back afterwards
    assert seen and all(s == {1} for s in seen)


def test_the_same_bits_whatever_the_callers_blas_threads():
    runs = []
    for n in (1, 2):
        with threadpool_limits(limits=n, user_api="blas"):
            runs.append(np.array(run_planar(load_scene("pick_5v", overrides=SHORT)).sim.samples))
    assert runs[0].shape == runs[1].shape and np.array_equal(runs[0], runs[1])
