"""Real-time factor of the free_beam scene at its laser rate (1e5 Hz), for issue 7.

    .venv/bin/python bench/free_beam_rtf.py [--repeats 3] [--durations 0.03 1]

rtf = simulated time / wall time (–). Kernels are loaded from numba's cache first; that one-off
cost and the model build are reported apart (``one_off``), and so are ``warmup`` untimed runs
of 0.03 s (their walls: what the first short runs in a fresh process see, before the
interpreter has specialised the per-run Python paths). For each duration T:

- ``run``: ``Simulator.reset()`` then ``Simulator.run(T)`` from t = 0, wall of the run alone,
  best (and median) of ``repeats``; the previous run's samples are dropped first, so their
  memory can be reused as in a loop of runs. ``wall_per_sample_ns`` = best wall / samples.
- ``kernel_ns_per_sample``: of that best run, the time inside the free-flight sampler
  (``simulator.sample_free``, timed by wrapping it), per sample; the rest is Python and numpy.
- ``chunked_1ms``: the same T advanced in 1 ms calls (what ``run`` and the ROS node do at the
  default object_state_rate 1 kHz), best of ``repeats``.

``per_call_us``: wall of one ``advance()`` by a single sample (the fixed cost of a call),
median of 2000. Wall clock, single thread; the machine is shared, so take the best of several
invocations when comparing. Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import micro_osc_sim.simulator as simulator
from micro_osc_sim.bench.machine import machine_info
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator


class _Timed:
    """Wraps simulator.sample_free and adds up the wall time spent in it (s)."""

    def __init__(self, fn):
        self.fn = fn
        self.spent = 0.0

    def __call__(self, *args):
        t0 = time.perf_counter()
        r = self.fn(*args)
        self.spent += time.perf_counter() - t0
        return r


def _run_stats(sim: Simulator, duration: float, repeats: int, chunk: float | None) -> dict:
    timed = simulator.sample_free
    walls, kernel, n = [], [], 0
    s = None
    for _ in range(repeats):
        sim.reset()
        s = None  # the previous samples' memory is free for this run
        timed.spent = 0.0
        t0 = time.perf_counter()
        if chunk is None:
            s = sim.run(duration)
            n = len(s)
        else:
            k, n = 1, 0
            while sim.t < duration:
                n += len(sim.advance(min(k * chunk, duration)))
                k += 1
        walls.append(time.perf_counter() - t0)
        kernel.append(timed.spent)
    best = min(range(repeats), key=walls.__getitem__)
    w = walls[best]
    return {"sim_s": duration, "samples": n, "wall_best_s": w,
            "wall_median_s": statistics.median(walls), "rtf_best": duration / w,
            "rtf_median": duration / statistics.median(walls),
            "wall_per_sample_ns": w / n * 1e9, "kernel_ns_per_sample": kernel[best] / n * 1e9}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--durations", type=float, nargs="+", default=[0.03, 1.0])
    ap.add_argument("--warmup", type=int, default=10, help="untimed run(0.03) before timing")
    args = ap.parse_args()

    t0 = time.perf_counter()
    scene = load_scene("free_beam")
    sim = Simulator(scene)
    t1 = time.perf_counter()
    sim.advance(1e-4)  # numba kernels load from the on-disk cache here
    t2 = time.perf_counter()
    # Warm-up runs: Python specialises its bytecode only after a path has run a few times
    # (here: about ten runs), and each of these paths runs once per run(); the first few
    # runs' walls are kept as what a single short run in a fresh process sees.
    early = []
    for _ in range(args.warmup):
        sim.reset()
        w0 = time.perf_counter()
        sim.run(0.03)
        early.append(time.perf_counter() - w0)
    simulator.sample_free = _Timed(simulator.sample_free)
    try:
        runs = []
        for duration in args.durations:
            row = {"run": _run_stats(sim, duration, args.repeats, None),
                   "chunked_1ms": _run_stats(sim, duration, args.repeats, 1e-3)}
            runs.append(row)
        sim.reset()
        sim.advance(1e-3)
        per_call = []
        for k in range(2000):
            c0 = time.perf_counter()
            sim.advance(1e-3 + (k + 1) * 1e-5)
            per_call.append(time.perf_counter() - c0)
    finally:
        simulator.sample_free = simulator.sample_free.fn
    out = {"scene": "free_beam", "laser_sample_rate_hz": scene.laser.sample_rate,
           "n_modes": int(sim.model.beam.n_modes), "repeats": args.repeats,
           "definition": "rtf = simulated time / wall time of Simulator.run(T) after reset()",
           "one_off": {"model_build_s": t1 - t0, "first_call_s": t2 - t1,
                       "warmup_runs_0.03s_wall_s": early},
           "per_call_us": statistics.median(per_call) * 1e6, "runs": runs,
           "machine": machine_info()}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
