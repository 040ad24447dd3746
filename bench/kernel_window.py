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

Side by side: ``--code LABEL=ROOT ...`` runs this script in a fresh interpreter with
PYTHONPATH = ROOT for every checkout, alternating, ``--rounds`` times (the shared machine's
load drifts), and writes ``--out`` (JSON: every round, and per checkout and scene the best
window) — the data of docs/benchmarks.md's goal 3 row.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from common import code_spec, code_trees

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


def side_by_side(codes: list[str], reps: int, rounds: int, overrides: list[str]) -> dict:
    """This script in every checkout (LABEL=ROOT), alternating, ``rounds`` times."""
    trees = code_trees(codes)
    res = {"command": " ".join(["bench/kernel_window.py", *sys.argv[1:]]),
           "checkouts": {k: str(v) for k, v in trees.items()},
           "load_average_start": os.getloadavg()[0], "rounds": [], "best": {}}
    for _ in range(rounds):
        for label, root in trees.items():
            env = {**os.environ, "PYTHONPATH": str(root)}
            cmd = [sys.executable, __file__, "--reps", str(reps)]
            for o in overrides:
                cmd += ["--set", o]
            p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            r = json.loads(p.stdout.strip().splitlines()[-1])
            res["rounds"].append({"checkout": label, "result": r})
            for scene, v in r.items():
                b = res["best"].setdefault(label, {}).get(scene)
                if b is None or v["window_wall_ms"] < b["window_wall_ms"]:
                    res["best"][label][scene] = v
    res["load_average_end"] = os.getloadavg()[0]
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=8)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--code", nargs="+", metavar="LABEL=ROOT", type=code_spec,
                    help="checkouts to time side by side (default: only this process's code)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("out/bench/kernel_window.json"))
    args = ap.parse_args()
    if args.code:
        res = side_by_side(args.code, args.reps, args.rounds, args.overrides)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))
        for label, scenes in res["best"].items():
            print(label, {k: v["contact_rtf"] for k, v in scenes.items()})
        print(f"wrote {args.out}")
        return 0
    out = {}
    with kernel_timer() as spent:
        for name in ("paper_5v", "paper_10v", "paper_20v"):
            best_k = best_w = float("inf")
            steps = 0
            for _ in range(args.reps):
                sim = Simulator(load_scene(name, args.overrides))
                sim.advance(0.0121)
                spent[0], spent[1] = 0.0, 0
                # by_state: accepted steps per interface-state pair (not in older trees).
                c0, b0 = sim.counters.array.copy(), getattr(sim.counters, "by_state", None)
                w0 = time.perf_counter()
                sim.advance(0.030)
                w = time.perf_counter() - w0
                if w < best_w:
                    d = sim.counters.array - c0
                    best_w, steps = w, int(d[C_STEPS])
                    extra = {"rejected": int(d[C_REJECT]), "kernel_calls": spent[1]}
                    if b0 is not None:
                        extra["riding_steps"] = int((sim.counters.by_state - b0)[CONTACT,
                                                                                   FLYING])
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
