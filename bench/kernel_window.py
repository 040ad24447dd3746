"""Wall time of the 17.9 ms contact window and the share of it inside the TR-BDF2 kernel.

    .venv/bin/python bench/kernel_window.py [--reps N] [--set key=value ...]

For paper_5v, paper_10v and paper_20v at default fidelity: the best of N runs of advancing
0.0121 → 0.030 s (after the approach), total wall and the time inside
``solver.trbdf2.coupled_segment`` (timed by wrapping it), in ms, printed as JSON. To compare
two versions of the code side by side, run it alternately in two checkouts
(``PYTHONPATH=CHECKOUT .venv/bin/python bench/kernel_window.py``) and compare the best times.
Also printed: the steps of the best run, its rejected steps, the steps riding the end-effector
(eo CONTACT, os FLYING: ``Counters.by_state``), the kernel calls, and the wall per step (µs);
``--set`` applies scene
overrides (e.g. ``--set contact.law=paper_impact`` to time another law on the same code).
"""

from __future__ import annotations

import argparse
import json
import time
from contextlib import contextmanager

import micro_osc_sim.solver.trbdf2 as tb
from micro_osc_sim.interfaces.states import CONTACT, FLYING
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator
from micro_osc_sim.solver.layout import C_REJECT, C_STEPS


@contextmanager
def kernel_timer(clock=time.perf_counter):
    """Within the block, ``coupled_segment`` calls add their ``clock`` time (s) to spent[0]."""
    inner = tb.coupled_segment
    spent = [0.0, 0]  # seconds, calls

    def timed(*a):
        t0 = clock()
        r = inner(*a)
        spent[0] += clock() - t0
        spent[1] += 1
        return r

    tb.coupled_segment = timed  # looked up at call time by the integrator
    try:
        yield spent
    finally:
        tb.coupled_segment = inner


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=8)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    out = {}
    with kernel_timer() as spent:
        for name in ("paper_5v", "paper_10v", "paper_20v"):
            best_k = best_w = float("inf")
            steps = 0
            for _ in range(args.reps):
                sim = Simulator(load_scene(name, args.overrides))
                sim.advance(0.0121)
                spent[0], spent[1] = 0.0, 0
                c0, b0 = sim.counters.array.copy(), sim.counters.by_state
                w0 = time.perf_counter()
                sim.advance(0.030)
                w = time.perf_counter() - w0
                if w < best_w:
                    d = sim.counters.array - c0
                    best_w, steps = w, int(d[C_STEPS])
                    extra = {"rejected": int(d[C_REJECT]),
                             "riding_steps": int((sim.counters.by_state - b0)[CONTACT, FLYING]),
                             "kernel_calls": spent[1]}
                best_k = min(best_k, spent[0])
            out[name] = {"window_wall_ms": round(best_w * 1e3, 3),
                         "kernel_ms": round(best_k * 1e3, 3),
                         "contact_rtf": round((0.030 - 0.0121) / best_w, 3),
                         "steps": steps, "us_per_step": round(best_w / steps * 1e6, 3),
                         **extra}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
