"""Markdown tables for docs/benchmarks.md from the benchmarks' JSON (no simulation is run).

    .venv/bin/python bench/tables.py [--dir out/bench]

Reads DIR/<scene>/work_precision.json (``micro-osc-sim bench work-precision``), DIR/rtf.json
(``micro-osc-sim bench rtf``), DIR/node_rtf.json (``bench/node_rtf.py``),
DIR/first_run/first_run.json (``bench/first_run.py``) and
DIR/sweep_scaling/sweep_scaling.json (``bench/sweep_scaling.py``) and prints the tables the
doc quotes, so every number there comes from a file a command wrote.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _g(x, fmt=".3g"):
    return "–" if x is None else format(x, fmt)


def _events(r: dict) -> tuple[str, str]:
    """(largest |Δt| s, "missed/extra") of a run's transition match; "–" before issue 16."""
    ev = r.get("events")
    if not ev:
        return "–", "–"
    return _g(ev.get("max_abs_dt_s"), ".2e"), f"{ev['missed']}/{ev['extra']}"


def _speed_line(s: dict, label: str) -> str:
    """One "at error 1 %" line of a speed_ratios block."""
    at = s["wall_at_target"]
    sp = s["default_speedup_vs_fastest_scipy"]
    return (f"At {label} error {s['target_error']:g}: " + ", ".join(
        f"{m} {_g(v['wall_s'])} s ({v['kind']})" for m, v in sorted(at.items())) +
        f"; fastest SciPy {s['fastest_scipy']}: default "
        f"{'–' if sp is None else f'{sp:.1f}×'} faster ({s['speedup_kind']}).")


def _brackets(s: dict) -> str:
    """Which runs the default's and the fastest SciPy method's walls at the target come from."""
    parts = []
    for m in ("default", s.get("fastest_scipy")):
        at = s["wall_at_target"].get(m) if m else None
        if at and at.get("bracket"):
            pts = " and ".join(f"{k} = {v:g} (error {p['error']:.3g}, {p['wall_s']:.3g} s)"
                               for p in at["bracket"] for k, v in p["setting"].items())
            parts.append(f"{m} from {pts}")
    return "; ".join(parts)


def work_precision_tables(d: dict) -> str:
    """The per-run table and the speed-at-1 % lines of one scene's work_precision.json."""
    w = d["window"]
    n_ref = len(d["reference"].get("transitions", [])) or d["reference"].get("n_transitions")
    lines = [f"### {d['scene']} ({w['duration'] * 1e3:g} ms after {w['t_start']:g} s, error on "
             f"the {w['sample_rate']:g} Hz grid)", "",
             f"Reference: {d['reference']['method']} rtol {d['reference']['rtol']:g}, "
             f"{d['reference']['wall_s']:.1f} s when computed, {n_ref} transitions. Load average "
             f"{d['machine']['loadavg'][0]:.2f} → {d['machine'].get('loadavg_end', ['?'])[0]:.2f}.",
             "", "| method | setting | wall (s) | RTF | laser error | y_o error | g_os error | "
             "largest Δt (s) | missed/extra | status | detail |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in d["runs"]:
        setting = ", ".join(f"{k} = {v:g}" for k, v in r["setting"].items())
        dt, me = _events(r)
        lines.append(f"| {r['method']} | {setting} | {_g(r['wall_s'])} | {_g(r['rtf'])} | "
                     f"{_g(r['error'], '.2e')} | {_g(r.get('error_y_o'), '.2e')} | "
                     f"{_g(r.get('error_g_os'), '.2e')} | {dt} | {me} | {r['status']} | "
                     f"{r.get('detail', '')[:60]} |")
    by = d.get("speed_ratios_by_metric") or {"laser": d["speed_ratios"]}
    lines.append("")
    for metric, s in by.items():
        label = "worst (max of laser, y_o)" if metric == "worst" else metric
        lines.append(_speed_line(s, label))
        b = _brackets(s)
        if b and s["speedup_kind"] == "interpolated":
            lines.append(f"  (log-log between: {b})")
        lines.append("")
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


def node_rtf_table(d: dict) -> str:
    """The node's achieved RTF in contact (node_rtf.json) per scene and window."""
    lines = ["| scene | real_time_factor | contact window (s) | node achieved RTF | node per CPU s "
             "| bare Simulator RTF | bare per CPU s | node / bare | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    target = d.get("target_rtf", 2.0)
    for scene, rows in d["scenes"].items():
        for r in rows["rtf0"]:
            met = "met" if (r["achieved_rtf"] or 0.0) >= target else "not met"
            lines.append(f"| {scene} | 0 | {r['span_s']:g} | {_g(r['achieved_rtf'])} | "
                         f"{_g(r.get('cpu_rtf'))} | {_g(r['bare_rtf'])} | "
                         f"{_g(r.get('bare_cpu_rtf'))} | {_g(r['node_over_bare'])} | "
                         f"≥ {target:g}: {met} |")
        r1 = rows["rtf1"]
        verdict = "keeps up" if r1["keeps_up"] else f"falls behind ({r1['diagnostics_last']})"
        lines.append(f"| {scene} | 1 | {r1['sim_s']:.3g} | {_g(r1['achieved_rtf'])} | "
                     f"{_g(r1.get('cpu_rtf'))} | – | – | – | "
                     f"{verdict}; {r1['diagnostics_warn']} of {r1['diagnostics_polls']} "
                     f"diagnostics polls warn |")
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
        print(rtf_table(json.loads(p.read_text())), end="\n\n")
    p = root / "node_rtf.json"
    if p.is_file():
        print(node_rtf_table(json.loads(p.read_text())))
    p = root / "first_run" / "first_run.json"
    if p.is_file():
        print("", first_run_table(json.loads(p.read_text())), sep="\n")
    p = root / "sweep_scaling" / "sweep_scaling.json"
    if p.is_file():
        print("", sweep_scaling_table(json.loads(p.read_text())), sep="\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
