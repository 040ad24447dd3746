"""Pool tasks carry chunks of points (issue 16 goal 6): every item once, in its own row."""

from micro_osc_sim.sweep.executors import MAX_CHUNK, PoolExecutor, chunk_size


def test_chunk_size_bounds():
    assert chunk_size(0, 2) == 1 and chunk_size(5, 2) == 1
    assert chunk_size(10_000, 2) == MAX_CHUNK
    assert 1 <= chunk_size(40, 2) <= MAX_CHUNK


def test_chunked_pool_returns_every_item_once():
    ex = PoolExecutor(2, initializer=None, chunk=3)  # no kernels needed for this task
    try:
        out = [(it, res, fail) for it, res, fail in ex.run(abs, [-1, -2, -3, -4, -5, -6, -7])]
    finally:
        ex.close()
    assert sorted(out) == [(-k, k, None) for k in range(7, 0, -1)]
