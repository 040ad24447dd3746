"""What the drive-resolution step bound costs and what the findings depend on it (issue 16).

    .venv/bin/python bench/step_bound.py [--periods 20 10 5] [--ensemble 64] [--reps 8]
                                         [--out out/bench/step_bound]

While interacting the default integrator's step is bounded by 1/N of a drive period
(``simulator.STEPS_PER_DRIVE_PERIOD``, N = 20). For each N given: the paper ensemble
(``micro-osc-sim paper --ensemble E --workers 0``, in a fresh process with the bound set), and
the contact window 0.0121 → 0.030 s of paper_5v/10v/20v (best of ``--reps``, three rounds
alternating the N, kernels loaded before). Writes step_bound.json (every finding's mean and 95 %
interval per N, whether each interval overlaps the first N's, the window's steps, wall and RTF)
and step_bound.png. Impact dynamics are chaotic: single runs at two bounds follow different
transition sequences, so the bound is judged by the ensemble statistics, not by one run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from common import save_figure  # noqa: E402

import micro_osc_sim.simulator as S  # noqa: E402
from micro_osc_sim.scene.load import load_scene  # noqa: E402

SCENES = ("paper_5v", "paper_10v", "paper_20v")
T_APPROACH, T_END = 0.0121, 0.030  # s: the contact window of bench/kernel_window.py

_ENSEMBLE = ("import sys, micro_osc_sim.simulator as S; S.STEPS_PER_DRIVE_PERIOD = int(sys.argv[1]);"
             " from micro_osc_sim.cli import main; sys.exit(main(['paper', '--ensemble', sys.argv[2],"
             " '--workers', '0', '--out', sys.argv[3]]))")


def ensemble(n: int, members: int, out: Path) -> dict:
    """The paper findings (findings.json's "findings") with the step bound 1/n period."""
    subprocess.run([sys.executable, "-c", _ENSEMBLE, str(n), str(members), str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return json.loads((out / "findings.json").read_text())["findings"]


def window(n: int, reps: int) -> dict:
    """Best-of-reps contact window per scene with the bound 1/n period: steps, wall (s), RTF."""
    S.STEPS_PER_DRIVE_PERIOD = n
    out = {}
    for name in SCENES:
        best, steps = float("inf"), 0
        for _ in range(reps):
            sim = S.Simulator(load_scene(name, []))
            sim.advance(T_APPROACH)
            s0 = sim.counters.steps
            w0 = time.perf_counter()
            sim.advance(T_END)
            w = time.perf_counter() - w0
            if w < best:
                best, steps = w, sim.counters.steps - s0
        out[name] = {"steps": steps, "wall_s": best, "contact_rtf": (T_END - T_APPROACH) / best}
    return out


def overlaps(a: dict, b: dict) -> bool | None:
    """Whether two findings' 95 % intervals overlap (None if either has none)."""
    try:
        return not (a["ci95"][1] < b["ci95"][0] or b["ci95"][1] < a["ci95"][0])
    except (KeyError, TypeError, IndexError):
        return None


def plot(res: dict, path: Path) -> None:
    ns = [int(n) for n in res["periods"]]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for name in SCENES:
        ax[0].plot(ns, [res["window"][str(n)][name]["steps"] for n in ns], "o-", label=name)
        ax[1].plot(ns, [res["window"][str(n)][name]["contact_rtf"] for n in ns], "o-", label=name)
    ax[0].set_ylabel("steps in the 17.9 ms contact window")
    ax[1].set_ylabel("contact-window RTF (best of reps)")
    for a in ax:
        a.set_xlabel("N: step bound = drive period / N")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    n_diff = sum(1 for v in res["differs"].values() if v)
    fig.suptitle(f"step bound: {n_diff} finding×voltage intervals differ from N = {ns[0]}",
                 fontsize=9)
    save_figure(fig, path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, nargs="+", default=[20, 10, 5])
    ap.add_argument("--ensemble", type=int, default=64)
    ap.add_argument("--reps", type=int, default=8)
    ap.add_argument("--out", type=Path, default=Path("out/bench/step_bound"))
    a = ap.parse_args()
    if any(n < 1 for n in a.periods) or a.ensemble < 2 or a.reps < 1:
        print("error: --periods must be >= 1, --ensemble >= 2, --reps >= 1", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    found = {str(n): ensemble(n, a.ensemble, a.out / f"paper_n{n}") for n in a.periods}
    window(a.periods[0], 2)  # kernels loaded, caches warm
    win: dict[str, dict] = {}
    for _ in range(3):
        for n in a.periods:
            w = window(n, a.reps)
            for name, r in w.items():
                best = win.setdefault(str(n), {}).get(name)
                if best is None or r["wall_s"] < best["wall_s"]:
                    win[str(n)][name] = r
    base = found[str(a.periods[0])]
    differs = {f"{k}@{v}V N={n}": overlaps(base[k][v], found[str(n)][k][v]) is False
               for n in a.periods[1:] for k in base for v in base[k]}
    res = {"periods": a.periods, "ensemble": a.ensemble, "reps": a.reps, "findings": found,
           "window": win, "differs": differs}
    (a.out / "step_bound.json").write_text(json.dumps(res, indent=1))
    plot(res, a.out / "step_bound.png")
    for n in a.periods:
        print(f"N={n}: " + ", ".join(f"{s} {win[str(n)][s]['steps']} steps RTF "
                                    f"{win[str(n)][s]['contact_rtf']:.2f}" for s in SCENES))
    print(f"finding intervals that differ from N={a.periods[0]}: "
          f"{[k for k, v in differs.items() if v] or 'none'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
