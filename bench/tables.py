"""Markdown tables for docs/benchmarks.md from the benchmarks' JSON (no simulation is run).

    .venv/bin/python bench/tables.py [--dir out/bench]

Reads DIR/<scene>/work_precision.json (``micro-osc-sim bench work-precision``), DIR/rtf.json
(``micro-osc-sim bench rtf``), DIR/first_run/first_run.json (``bench/first_run.py``) and
DIR/sweep_scaling/sweep_scaling.json (``bench/sweep_scaling.py``) and prints the tables the
doc quotes, so every number there comes from a file a command wrote.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _g(x, fmt=".3g"):
    return "–" if x is None else format(x, fmt)


def work_precision_tables(d: dict) -> str:
    """The per-run table and the speed-at-1 % line of one scene's work_precision.json."""
    w = d["window"]
    lines = [f"### {d['scene']} ({w['duration'] * 1e3:g} ms after {w['t_start']:g} s, error on "
             f"the {w['sample_rate']:g} Hz grid)", "",
             f"Reference: {d['reference']['method']} rtol {d['reference']['rtol']:g}, "
             f"{d['reference']['wall_s']:.1f} s when computed. Load average "
             f"{d['machine']['loadavg'][0]:.2f} → {d['machine'].get('loadavg_end', ['?'])[0]:.2f}.",
             "", "| method | setting | wall (s) | RTF | error | status | detail |",
             "|---|---|---|---|---|---|---|"]
    for r in d["runs"]:
        setting = ", ".join(f"{k} = {v:g}" for k, v in r["setting"].items())
        lines.append(f"| {r['method']} | {setting} | {_g(r['wall_s'])} | {_g(r['rtf'])} | "
                     f"{_g(r['error'], '.2e')} | {r['status']} | {r.get('detail', '')[:70]} |")
    s = d["speed_ratios"]
    at = s["wall_at_target"]
    lines += ["", f"At error {s['target_error']:g}: " + ", ".join(
        f"{m} {v['wall_s']:.3g} s ({v['kind']})" for m, v in sorted(at.items())) +
        f"; fastest SciPy {s['fastest_scipy']}: default "
        f"{s['default_speedup_vs_fastest_scipy']:.1f}× faster ({s['speedup_kind']})."]
    return "\n".join(lines)


def rtf_table(d: dict) -> str:
    """The RTF table of rtf.json and its start-up block."""
    lines = ["| group | scene | configuration | modes | free RTF | contact RTF | contact wall (s) "
             "| total RTF | steps | transitions |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in d["runs"]:
        if r["status"] != "ok":
            lines.append(f"| {r['group']} | {r['scene']} | {r['label']} | – | {r['status']} | "
                         f"| | | | |")
            continue
        lines.append(f"| {r['group']} | {r['scene']} | {r['label']} | {r['n_modes']} | "
                     f"{_g(r['free_rtf'])} | {_g(r['contact_rtf'])} | "
                     f"{_g(r['contact_wall_s'])} | {_g(r['total_rtf'])} | {r['n_steps']} | "
                     f"{r['transitions']} |")
    st = d.get("startup", {})
    if st:
        lines += ["", "| start-up measurement | wall (s) |", "|---|---|"]
        lines.append(f"| cold compile of every kernel | {st['cold_compile']['compile_s']:.1f} |")
        for k in ("cold_startup", "warm_startup"):
            lines.append(f"| {k.replace('_', ' ')}: process start → first samples | "
                         f"{st[k]['first_samples_s']:.2f} |")
            lines.append(f"| {k.replace('_', ' ')}: process start → first coupled samples | "
                         f"{st[k]['first_coupled_samples_s']:.2f} |")
    return "\n".join(lines)


def first_run_table(d: dict) -> str:
    """First run against later runs per scene and code tree (bench/first_run.py)."""
    trees = list(d["trees"])
    lines = ["| scene | " + " | ".join(
        f"{t}: first / later (s), ratio, late kernels (s)" for t in trees) + " |",
        "|---|" + "---|" * len(trees)]
    scenes = list(dict.fromkeys(k for t in trees for k in d["trees"][t]))
    for sc in scenes:
        cells = []
        for t in trees:
            r = d["trees"][t].get(sc, {})
            if "first_run_s" not in r:
                cells.append("–")
                continue
            cells.append(f"{r['first_run_s']:.4f} / {r['later_median_s']:.4f}, "
                         f"×{r['ratio_first_to_later']:.2f}, {r['first_late_kernel_s']:.4f}")
        lines.append(f"| {sc} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def sweep_scaling_table(d: dict) -> str:
    """Points/s, scaling and the per-point accounting per code tree (bench/sweep_scaling.py)."""
    lines = ["| tree | back end | workers | chunk | points/s | scaling (goal ≥ 0.8) | compute s/pt "
             "| overhead s/pt | build s/pt | run s/pt | start-up s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for t, tree in d["trees"].items():
        for r in tree.get("runs", []):
            lines.append(
                f"| {t} | {r['backend']} | {r['workers']} | {r.get('chunk', '–')} | "
                f"{r['points_per_s']:.3g} | {_g(r.get('scaling'), '.2f')} | "
                f"{r['compute_s_per_point']:.3g} | {r['overhead_s_per_point']:+.3g} | "
                f"{_g(r.get('build_s_per_point'))} | {_g(r.get('run_s_per_point'))} | "
                f"{_g(r.get('startup_s'), '.1f')} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default="out/bench", help="where the benchmarks wrote their JSON")
    a = ap.parse_args()
    root = Path(a.dir)
    for p in sorted(root.glob("*/work_precision.json")):
        print(work_precision_tables(json.loads(p.read_text())), end="\n\n")
    p = root / "rtf.json"
    if p.is_file():
        print(rtf_table(json.loads(p.read_text())))
    p = root / "first_run" / "first_run.json"
    if p.is_file():
        print("", first_run_table(json.loads(p.read_text())), sep="\n")
    p = root / "sweep_scaling" / "sweep_scaling.json"
    if p.is_file():
        print("", sweep_scaling_table(json.loads(p.read_text())), sep="\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
