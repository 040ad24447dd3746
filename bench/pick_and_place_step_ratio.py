"""The cost of a tighter tolerance in the pick and place: per member run at two tolerances in
one convergence table, the ratio of integrator steps (and of wall time, which depends on what
ran beside the sweep), tight over default; the median per table and over all of them.

    .venv/bin/python bench/pick_and_place_step_ratio.py \\
        sweeps/results/pick_and_place_convergence_rest \\
        sweeps/results/pick_and_place_convergence_5v \\
        sweeps/results/pick_and_place_convergence_150v

With --pool the tables are one: a member's two tolerances may come from different sweeps
(the 1e-9 runs of sweeps/pick_and_place_convergence_robust_1e9.toml against their 1e-8 and
1e-6 runs in the roundoff tables):

    .venv/bin/python bench/pick_and_place_step_ratio.py --pool --default 1e-8 --tight 1e-9 \
        sweeps/results/pick_and_place_roundoff sweeps/results/pick_and_place_roundoff_150v \
        sweeps/results/pick_and_place_convergence_robust_1e9
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from micro_osc_sim.analysis.pick_and_place import ASYM, VOLT
from micro_osc_sim.sweep.store import read_results

MEMBER = (*ASYM, VOLT, "drive.phase")   # what makes two rows one member at two tolerances


def ratios(sweep_dirs, default: float, tight: float) -> tuple[list[float], list[float]]:
    """(steps ratios, wall ratios) tight / default of the members run at both rtols, in one
    sweep directory or several pooled into one table."""
    dirs = [sweep_dirs] if isinstance(sweep_dirs, (str, Path)) else list(sweep_dirs)
    rows = [r for d in dirs for r in read_results(d).to_pylist()]
    at = {rt: {tuple(r[k] for k in MEMBER): r for r in rows if r["solver.rtol"] == rt}
          for rt in (default, tight)}
    both = sorted(set(at[default]) & set(at[tight]))
    return ([at[tight][m]["steps"] / at[default][m]["steps"] for m in both],
            [at[tight][m]["wall_s"] / at[default][m]["wall_s"] for m in both])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep_dirs", nargs="+", type=Path)
    p.add_argument("--default", type=float, default=1e-6, help="the default rtol")
    p.add_argument("--tight", type=float, default=1e-8, help="the tight rtol")
    p.add_argument("--pool", action="store_true", help="the directories are one table")
    a = p.parse_args(argv)
    every = []
    for d in ([a.sweep_dirs] if a.pool else a.sweep_dirs):
        try:
            steps, wall = ratios(d, a.default, a.tight)
        except (OSError, KeyError) as e:
            print(f"error: {d}: not a convergence sweep's table ({type(e).__name__}: {e})",
                  file=sys.stderr)
            return 1
        if not steps:
            print(f"error: {d}: no member at both rtol {a.default:g} and {a.tight:g}",
                  file=sys.stderr)
            return 1
        every += steps
        name = " + ".join(map(str, d)) if a.pool else d
        print(f"{name}: {len(steps)} members, steps ratio median {statistics.median(steps):.2f} "
              f"(range {min(steps):.2f}-{max(steps):.2f}), "
              f"wall ratio median {statistics.median(wall):.2f}")
    print(f"all: {len(every)} members, steps ratio median {statistics.median(every):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
