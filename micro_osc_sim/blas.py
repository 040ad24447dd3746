"""One BLAS thread for the computations whose last digits must not depend on the machine.

LAPACK's results (the beam's eigen-solve, the planar integrator's LU factorisations) differ
in the last digits with the number of BLAS threads, and the contact dynamics are chaotic: a
planar pick-and-place member whose outcome sits at a boundary is picked with one BLAS thread
and dropped with two (docs/pick_and_place.md, "Is the default converged?"). Every front end
(run, the node, a sweep's workers, which also set OMP/OPENBLAS_NUM_THREADS=1) therefore runs
them on one thread: the same scene gives the same bits everywhere. The matrices are small
(tens of rows), so one thread is also the fast choice.
"""

from __future__ import annotations

from threadpoolctl import ThreadpoolController

_controller: ThreadpoolController | None = None


def one_blas_thread():
    """A context manager: BLAS limited to one thread inside it (~9 us to enter and leave)."""
    global _controller
    if _controller is None:  # finding the loaded BLAS libraries takes ~ms: once
        _controller = ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")
