"""Pool tasks can carry chunks of points (PoolExecutor(chunk=k)): every item once, with its result."""

from micro_osc_sim.sweep.executors import PoolExecutor


def test_chunked_pool_returns_every_item_once():
    ex = PoolExecutor(2, initializer=None, chunk=3)  # no kernels needed for this task
    try:
        out = [(it, res, fail) for it, res, fail in ex.run(abs, [-1, -2, -3, -4, -5, -6, -7])]
    finally:
        ex.close()
    assert sorted(out) == [(-k, k, None) for k in range(7, 0, -1)]
