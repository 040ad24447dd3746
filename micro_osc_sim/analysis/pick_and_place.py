"""The answer, step by step (issue 27 item 7): each step's success probability in the pick
and place of Fig. 1 against drive voltage and surface asymmetry, from the table of
`micro-osc-sim sweep sweeps/pick_and_place.toml` (docs/pick_and_place.md).

    micro-osc-sim pick-and-place sweeps/results/pick_and_place/results.parquet \\
        [--convergence sweeps/results/pick_and_place_convergence/results.parquet ...] \\
        --out docs/pick_and_place

A cell is one (asymmetry, voltage): an ensemble over the drive phase; a step's success is its
kind's success outcome (``planar.outcome.SUCCESS``: picked, placed, removed, released) with the
Wilson 95 % interval (``analysis.ensemble.proportion_ci``). A step whose run ended before it
(a simulation error) counts as failed and is reported. The convergence table (the same
members at the default and at a much tighter tolerance) gives each step's per-member agreement
and both intervals: the default is valid only where they agree.
A perturbation table (``--perturbation``: members with their drive phase moved by offsets far
below the solver's error, ``sweeps/pick_and_place_roundoff.toml``) tells whether a member that
differs between tolerances has an outcome its scene decides at all.
Writes OUT/pick_and_place.json (every cell, SI), OUT/pick_and_place.md (the tables) and
OUT/pick_and_place.png (success against voltage, one panel per step).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

from micro_osc_sim.analysis.ensemble import paired_proportion_test, proportion_ci
from micro_osc_sim.planar.outcome import SUCCESS
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.sweep.runner import step_column
from micro_osc_sim.sweep.store import read_results

VOLT = "plane.drive_amplitude"
ASYM = ("endeffector.contact_angle", "substrate.contact_angle")
RTOL = "solver.rtol"


def _record(results: Path) -> dict:
    """The sweep's own record (sweep.json beside its table); ValueError naming the file if
    it is missing or damaged."""
    f = Path(results).parent / "sweep.json"
    try:
        rec = json.loads(f.read_text())
        rec["spec"]["scene"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{f}: not a sweep's record ({type(e).__name__}: {e})") from None
    return rec


def _steps_of(results: Path) -> list[tuple[str, str]]:
    """(name, kind) of the swept scene's steps, from the sweep's own record (sweep.json)."""
    spec = _record(results)["spec"]
    scene = load_scene(spec["scene"])
    return [(s.name, s.kind) for s in scene.plane.steps]


def scene_sha256(results: Path) -> str | None:
    """The base scene's SHA-256 a sweep recorded in its sweep.json (None for a sweep of an
    older version, which did not record it)."""
    return _record(results).get("base_scene_sha256")


def table_arg(text: str) -> tuple[Path, list[str] | None]:
    """A convergence table argument: PATH, or PATH:STEP[,STEP...] to compare only those steps
    of it (a table of another version of the scene, comparable up to the steps named)."""
    head, sep, tail = str(text).rpartition(":")
    if sep and head and tail and all(n.isidentifier() for n in tail.split(",")):
        return Path(head), tail.split(",")
    return Path(text), None


def _rows(results: Path) -> list[dict]:
    return read_results(Path(results).parent).to_pylist()  # the sweep directory


def _rtol_rows(results: Path) -> list[dict]:
    """The table's rows, each with its solver.rtol: a table without that axis (the study
    itself) ran at its scene's rtol (the spec's overrides applied)."""
    rows = _rows(results)
    if rows and any(RTOL not in r for r in rows):
        spec = _record(results)["spec"]
        rtol = load_scene(spec["scene"], list(spec.get("overrides") or [])).solver.rtol
        rows = [{RTOL: rtol, **r} for r in rows]
    return rows


def cells(results: Path) -> tuple[list[dict], list[tuple[str, str]]]:
    """Per (asymmetry, voltage, solver rtol): n members, failed runs, and per step the outcome
    counts and the success proportion with its Wilson 95 % interval. A table swept over the
    tolerance gives one cell per rtol (members at two tolerances are not one ensemble)."""
    steps = _steps_of(results)
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in _rtol_rows(results):
        key = (tuple(r.get(k, 0.0) for k in ASYM), float(r[VOLT]), float(r[RTOL]))
        groups[key].append(r)
    out = []
    for (asym, volts, rtol), rows in sorted(groups.items()):
        cell = {"contact_angles_rad": {"endeffector": asym[0], "substrate": asym[1]},
                "voltage_V": volts, "rtol": rtol, "n": len(rows),
                "failed_runs": sum(r["status"] != "ok" for r in rows), "steps": {}}
        for name, kind in steps:
            outs = [r.get(step_column(name)) or "not_reached" for r in rows]
            counts: dict[str, int] = defaultdict(int)
            for o in outs:
                counts[o] += 1
            k = counts.get(SUCCESS[kind], 0)
            cell["steps"][name] = {"kind": kind, "success": SUCCESS[kind],
                                   "counts": dict(counts), **proportion_ci(k, len(rows))}
        out.append(cell)
    return out, steps


def _cell_key(r: dict) -> tuple:
    """(pushing finger's, substrate's contact angle rad, voltage V) of a table row."""
    return (*(float(r.get(k, 0.0)) for k in ASYM), float(r[VOLT]))


def _comparable_steps(tab: Path, only: list[str] | None, names: list[str],
                      ref: str | None) -> list[str]:
    """The steps of table tab that may be compared with the reference (scene sha256 ref):
    those named (only, each a step of the scene), else all of them if tab was swept from the
    reference's version of the scene; ValueError otherwise (``convergence``'s rule)."""
    if only is not None:
        bad = [n for n in only if n not in names]
        if bad:
            raise ValueError(f"{tab}: step {bad[0]!r} is not a step of the scene "
                             f"({', '.join(names)})")
        return [n for n in names if n in only]
    sha = scene_sha256(tab)
    if sha is not None and sha == ref:
        return list(names)
    raise ValueError(f"{tab}: swept from another version of the scene (base scene "
                     f"sha256 {sha or 'not recorded'}, the reference's {ref or 'not recorded'}); "
                     f"name the steps that are comparable: {tab}:{','.join(names)}")


def convergence(results, reference_sha256: str | None = None) -> dict:
    """From one or several convergence tables: each solver.rtol of them (two or more in all)
    but the tightest compared with the tightest, per cell (asymmetry, voltage) and step: the
    members whose outcome at that rtol equals the one at the tightest (every other parameter
    the same), the phases of those that differ, both success intervals, and whether the cell
    agrees (every member the same and the intervals overlapping: the brief's test of a
    default setting), and the paired test's p-value of the two success probabilities
    (``paired_test_p``: exact McNemar over the members succeeding at one rtol only, counted in
    ``success_default_only`` / ``success_tight_only``). ``comparisons`` loosest first.

    results: a path or a list of paths or (path, steps) pairs (``table_arg``). A table's steps
    are compared only if it was swept from the same scene text as the reference (the study's
    ``reference_sha256``, else the first table's): a table of another version, or of an older
    sweep that did not record it, needs its comparable steps named (ValueError otherwise)."""
    items = [results] if isinstance(results, (str, Path)) else list(results)
    items = [it if isinstance(it, tuple) else (Path(it), None) for it in items]
    steps = _steps_of(items[0][0])
    names = [n for n, _ in steps]
    ref = reference_sha256 if reference_sha256 is not None else scene_sha256(items[0][0])
    rows, tables = [], []
    for tab, only in items:
        if _steps_of(tab) != steps:
            raise ValueError(f"{tab}: its scene's steps differ from {items[0][0]}'s")
        sha = scene_sha256(tab)
        allowed = set(_comparable_steps(tab, only, names, ref))
        tables.append({"path": str(tab), "steps": [n for n in names if n in allowed],
                       "base_scene_sha256": sha})
        rows += [(r, allowed) for r in _rtol_rows(tab)]
    rtols = sorted({float(r[RTOL]) for r, _ in rows})
    if len(rtols) < 2:
        raise ValueError(f"{', '.join(str(t) for t, _ in items)}: convergence tables need two "
                         f"or more solver.rtol values in all, found {rtols}")
    # member -> rtol -> [(row, the steps it gives)]: a member may come from two tables at one
    # rtol (the study's and an older table's) if they give different steps.
    members: dict[tuple, dict] = defaultdict(lambda: defaultdict(list))
    for r, allowed in rows:
        at = members[(_cell_key(r), float(r["drive.phase"]))][float(r[RTOL])]
        if any(allowed & other for _, other in at):
            raise ValueError(f"the member (θ finger, θ substrate rad, V) = {_cell_key(r)}, "
                             f"drive.phase = {r['drive.phase']} rad is in the convergence "
                             f"tables twice at rtol {r[RTOL]}")
        at.append((r, allowed))
    tight = rtols[0]
    comps = [{"rtol": rt, "cells": _compare(members, steps, rt, tight)}
             for rt in reversed(rtols[1:])]
    return {"rtol_tight": tight, "comparisons": comps, "tables": tables,
            "reference_sha256": ref}


def _compare(members: dict, steps, rtol: float, tight: float) -> list[dict]:
    """``convergence``'s cells for the members run at both rtol and tight, each step over the
    members whose two tables both compare it."""
    by_cell: dict[tuple, dict] = {}
    for (cell, phase), runs in sorted(members.items()):
        if rtol not in runs or tight not in runs:
            continue
        v = by_cell.setdefault(cell, {})
        for name, kind in steps:
            ra = next((r for r, ok in runs[rtol] if name in ok), None)
            rb = next((r for r, ok in runs[tight] if name in ok), None)
            if ra is None or rb is None:
                continue
            a, b = ra.get(step_column(name)), rb.get(step_column(name))
            st = v.setdefault(name, {"same": 0, "n": 0, "k_default": 0, "k_tight": 0,
                                     "success_default_only": 0, "success_tight_only": 0,
                                     "differ_phases_rad": []})
            st["n"] += 1
            st["same"] += int(a == b)
            if a != b:
                st["differ_phases_rad"].append(phase)
            ok_a, ok_b = a == SUCCESS[kind], b == SUCCESS[kind]
            st["k_default"] += int(ok_a)
            st["k_tight"] += int(ok_b)
            st["success_default_only"] += int(ok_a and not ok_b)
            st["success_tight_only"] += int(ok_b and not ok_a)
    out = []
    for (th_e, th_s, volts), v in sorted(by_cell.items()):
        for st in v.values():
            st["default"] = proportion_ci(st["k_default"], st["n"])
            st["tight"] = proportion_ci(st["k_tight"], st["n"])
            lo_d, hi_d = st["default"]["ci95"]
            lo_t, hi_t = st["tight"]["ci95"]
            st["intervals_overlap"] = bool(lo_d <= hi_t and lo_t <= hi_d)
            st["agrees"] = st["same"] == st["n"] and st["intervals_overlap"]
            # The paired test of the two success probabilities (the same members at both
            # tolerances): the statistical question left where members' outcomes are not
            # settled by any tolerance (a phase change of 1e-12 rad flips them).
            st["paired_test_p"] = paired_proportion_test(st["success_default_only"],
                                                         st["success_tight_only"])
        if v:
            out.append({"contact_angles_rad": {"endeffector": th_e, "substrate": th_s},
                        "voltage_V": volts, "steps": v})
    return out


# Phases closer than this are one member perturbed (a perturbation table moves a member's
# phase by far less; an ensemble's members are 2 pi / N apart, N <= 10^5).
SAME_MEMBER_RAD = 1e-6


def perturbation(results, reference_sha256: str | None = None) -> dict:
    """Is each member's outcome robust to a tiny change of its drive phase? From a table of
    members run with their phase moved by offsets (``sweeps/pick_and_place_roundoff.toml``):
    phases of one cell and rtol spanning at most ``SAME_MEMBER_RAD`` are one member, its
    phase their mean (``offsets_rad`` from it). Per member and step: the outcome of each run
    that ended ok, the failed runs, and ``robust``: True when two or more runs gave one
    outcome, False when they differ, None with fewer than two. A member that a change far
    below the solver's tolerance flips is not robust at that tolerance: no tolerance that
    loose settles its outcome. (Robust under a few offsets is not proof of a converged
    outcome.)

    results: a path or (path, steps) (``table_arg``); the scene-version rule of
    ``convergence``: a table swept from another version of the scene than the reference
    (``reference_sha256``) needs its comparable steps named (ValueError otherwise)."""
    tab, only = results if isinstance(results, tuple) else (Path(results), None)
    steps = _steps_of(tab)
    names = [n for n, _ in steps]
    compared = _comparable_steps(tab, only, names, reference_sha256 or scene_sha256(tab))
    rows = _rtol_rows(tab)
    if not rows:
        raise ValueError(f"{tab}: the perturbation table has no rows")
    for col in ("drive.phase", "status", *(step_column(n) for n in compared)):
        if not any(col in r for r in rows):
            raise ValueError(f"{tab}: the perturbation table has no column {col!r}")
    by: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        by[(_cell_key(r), float(r[RTOL]))].append(r)
    members = []
    for (cell, rtol), rs in sorted(by.items()):
        rs.sort(key=lambda r: float(r["drive.phase"]))
        groups: list[list[dict]] = []
        for r in rs:   # a group spans at most SAME_MEMBER_RAD (no chaining)
            if groups and (float(r["drive.phase"]) - float(groups[-1][0]["drive.phase"])
                           <= SAME_MEMBER_RAD):
                groups[-1].append(r)
            else:
                groups.append([r])
        for g in groups:
            ph = [float(r["drive.phase"]) for r in g]
            mean = sum(ph) / len(ph)
            ok = [r for r in g if r["status"] == "ok"]
            m = {"contact_angles_rad": {"endeffector": cell[0], "substrate": cell[1]},
                 "voltage_V": cell[2], "rtol": rtol, "phase_rad": mean,
                 "offsets_rad": [p - mean for p in ph], "failed_runs": len(g) - len(ok),
                 "steps": {}}
            for name in compared:
                outs = [r.get(step_column(name)) or "not_reached" for r in ok]
                m["steps"][name] = {"outcomes": outs,
                                    "robust": None if len(outs) < 2 else len(set(outs)) == 1}
            members.append(m)
    return {"path": str(tab), "steps": compared, "same_member_rad": SAME_MEMBER_RAD,
            "members": members}


def robust(pert: dict | None, cell: tuple, rtol: float, phase: float, step: str):
    """The perturbation table's verdict on the member (cell, phase) in step at rtol: True
    (robust), False (flipped by the offsets), None (not in the table at that rtol, or fewer
    than two runs)."""
    for m in (pert or {}).get("members", []):
        a = m["contact_angles_rad"]
        if ((a["endeffector"], a["substrate"], m["voltage_V"]) == tuple(cell)
                and math.isclose(m["rtol"], rtol, rel_tol=1e-9)
                and abs(m["phase_rad"] - phase) <= SAME_MEMBER_RAD and step in m["steps"]):
            return m["steps"][step]["robust"]
    return None


def largest_offset_rad(pert: dict) -> float:
    """The largest |offset| of the perturbation table's members (rad)."""
    return max((abs(o) for m in pert["members"] for o in m["offsets_rad"]), default=0.0)


MARK = {False: "†", True: "‡", None: "°"}   # robust() -> the convergence table's mark


def _p(st: dict) -> str:
    lo, hi = st["ci95"]
    return f"{st['mean']:.2f} [{lo:.2f}, {hi:.2f}]"


def _paired(st: dict) -> str:
    """The paired test's cell: p (members succeeding at the rtol only / at the tight only)."""
    return (f"{st['paired_test_p']:.3g} ({st['success_default_only']}/"
            f"{st['success_tight_only']})")


def markdown(cell_list: list[dict], steps, conv: dict | None, command: str,
             pert: dict | None = None, pert_is_results: bool = False) -> str:
    """The report's tables (pert_is_results: the success table is the perturbation table's,
    whose offset runs are not independent members)."""
    several = len({c["rtol"] for c in cell_list}) > 1   # a table swept over the tolerance
    lines = [f"Generated by `{command}`.", "",
             "Success probability of each step (its success outcome's fraction of the members, "
             "Wilson 95 % interval), per surface asymmetry (pushing finger's and substrate's "
             "contact angles; sphere and support finger at 0 rad) and drive voltage"
             + (" and solver rtol" if several else "") + ":", "",
             "| θ finger, θ substrate (rad) | V | " + ("rtol | " if several else "") + "n | "
             + " | ".join(f"{name} ({SUCCESS[kind]})" for name, kind in steps)
             + " | other outcomes |",
             "|---|---|---|" + ("---|" if several else "") + "---|" * len(steps) + "---|"]
    for c in cell_list:
        a = c["contact_angles_rad"]
        other = "; ".join(f"{n}: " + ", ".join(f"{o} {k}" for o, k in sorted(
            c["steps"][n]["counts"].items()) if o != c["steps"][n]["success"])
            for n, _ in steps if any(o != c["steps"][n]["success"]
                                     for o in c["steps"][n]["counts"]))
        lines.append(f"| {a['endeffector']:g}, {a['substrate']:g} | {c['voltage_V']:g} | "
                     + (f"{c['rtol']:g} | " if several else "")
                     + f"{c['n']} | " + " | ".join(_p(c["steps"][n]) for n, _ in steps)
                     + f" | {other or '–'} |")
    if pert_is_results:
        lines += ["", "This success table counts each offset run of the perturbation table as a "
                  "member: they are not independent samples of the drive phase, so its "
                  "intervals are not the cell's; read the tables below."]
    if conv is not None:
        lines += ["", f"Convergence: the same members at each rtol and at rtol "
                  f"{conv['rtol_tight']:g}: members with the same outcome (and the phases, rad, "
                  "of those that differ), both success intervals, and the paired test of the "
                  "two success probabilities (exact McNemar: its p-value, and the members "
                  "succeeding at the rtol only / at the tight one only):", ""]
        ref = conv.get("reference_sha256")
        notes = [f"- `{tab['path']}`: only {', '.join(tab['steps'])} compared"
                 + (" (swept from another version of the scene)"
                    if tab["base_scene_sha256"] != ref else "")
                 for tab in conv.get("tables", []) if len(tab["steps"]) < len(steps)]
        lines += [*notes, *([""] if notes else []),
                  "| rtol | θ finger, θ substrate (rad) | V | step | same outcome | at rtol "
                  f"| at {conv['rtol_tight']:g} | intervals overlap | paired test p |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for comp in conv["comparisons"]:
            for c in comp["cells"]:
                a = c["contact_angles_rad"]
                key = (a["endeffector"], a["substrate"], c["voltage_V"])
                for name, st in c["steps"].items():
                    marks = [f"{ph:.2f}" + (MARK[robust(pert, key, conv["rtol_tight"], ph, name)]
                                            if pert is not None else "")
                             for ph in st["differ_phases_rad"]]
                    # a perturbation table's offset runs print alike: one entry with its count
                    differ = ", ".join(m if marks.count(m) == 1 else f"{m} ×{marks.count(m)}"
                                       for m in dict.fromkeys(marks))
                    lines.append(f"| {comp['rtol']:g} | {a['endeffector']:g}, "
                                 f"{a['substrate']:g} | {c['voltage_V']:g} | {name} | "
                                 f"{st['same']}/{st['n']}{f' (differ: {differ})' if differ else ''}"
                                 f" | {_p(st['default'])} | {_p(st['tight'])} | "
                                 f"{'yes' if st['intervals_overlap'] else 'NO'} | "
                                 f"{_paired(st)} |")
        if pert is not None:
            lines += ["", f"Marks on the differing phases, from the perturbation table "
                      f"(`{pert['path']}`, offsets up to {largest_offset_rad(pert):.1e} rad) at "
                      f"rtol {conv['rtol_tight']:g}: † its outcome changes under the offsets "
                      "(not robust at that tolerance: neither it nor a looser one settles the outcome); ‡ it "
                      "does not; ° not in the perturbation table at that rtol."]
    if pert is not None:
        lines += ["", f"Perturbation (`{pert['path']}`): each member's outcome with its drive "
                  "phase moved by the offsets (rad, from the member's mean phase), per run that "
                  "ended ok; robust when two or more runs give one outcome:", "",
                  "| rtol | θ finger, θ substrate (rad) | V | phase (rad) | offsets (rad) | "
                  "failed runs | step | outcomes | robust |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for m in pert["members"]:
            a = m["contact_angles_rad"]
            offs = ", ".join(f"{o:+.1e}" if abs(o) > 1e-15 else "0" for o in m["offsets_rad"])
            for name, st in m["steps"].items():
                verdict = {True: "yes", False: "NO", None: "–"}[st["robust"]]
                lines.append(f"| {m['rtol']:g} | {a['endeffector']:g}, {a['substrate']:g} | "
                             f"{m['voltage_V']:g} | {m['phase_rad']:.6f} | {offs} | "
                             f"{m['failed_runs']} | {name} | "
                             f"{', '.join(st['outcomes']) or '–'} | {verdict} |")
    return "\n".join(lines) + "\n"


def plot(cell_list: list[dict], steps, path: Path) -> None:
    """Success against voltage, one panel per step, one line per asymmetry."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from micro_osc_sim.files import savefig

    fig, axes = plt.subplots(1, len(steps), figsize=(3.2 * len(steps), 3.2), sharey=True,
                             constrained_layout=True, squeeze=False)
    asyms = sorted({(c["contact_angles_rad"]["endeffector"],
                     c["contact_angles_rad"]["substrate"], c["rtol"]) for c in cell_list})
    several = len({a[2] for a in asyms}) > 1
    for ax, (name, kind) in zip(axes[0], steps, strict=True):
        for a in asyms:
            cs = [c for c in cell_list if (c["contact_angles_rad"]["endeffector"],
                                           c["contact_angles_rad"]["substrate"],
                                           c["rtol"]) == a]
            v = [max(c["voltage_V"], 0.5) for c in cs]
            p = [c["steps"][name]["mean"] for c in cs]
            # max(0, ...): Wilson's bound equals the mean at 0 or n successes up to round-off
            lo = [max(0.0, c["steps"][name]["mean"] - c["steps"][name]["ci95"][0]) for c in cs]
            hi = [max(0.0, c["steps"][name]["ci95"][1] - c["steps"][name]["mean"]) for c in cs]
            ax.errorbar(v, p, yerr=[lo, hi], marker="o", ms=3, capsize=2,
                        label=f"θ finger {a[0]:g}, substrate {a[1]:g} rad"
                        + (f", rtol {a[2]:g}" if several else ""))
        ax.set_xscale("log")
        ax.set_xlabel("drive voltage (V; 0 V at 0.5)")
        ax.set_title(f"{name}: P({SUCCESS[kind]})")
        ax.set_ylim(-0.05, 1.05)
    axes[0][0].set_ylabel("success probability (Wilson 95 %)")
    axes[0][-1].legend(fontsize=6)
    savefig(fig, path, force=True)
    plt.close(fig)


def report(results: Path, out: Path, convergence_results=None,
           command: str = "micro-osc-sim pick-and-place", perturbation_results=None) -> dict:
    """Write OUT/pick_and_place.{json,md,png}; returns the JSON's content."""
    cell_list, steps = cells(results)
    conv = (convergence(convergence_results, scene_sha256(results))
            if convergence_results is not None else None)
    pert, pert_is_results = None, False
    if perturbation_results is not None:
        tab = (perturbation_results[0] if isinstance(perturbation_results, tuple)
               else perturbation_results)
        if _steps_of(tab) != steps:
            raise ValueError(f"{tab}: its scene's steps differ from {results}'s")
        pert = perturbation(perturbation_results, scene_sha256(results))
        pert_is_results = Path(tab).resolve() == Path(results).resolve()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = {"steps": [{"name": n, "kind": k} for n, k in steps], "cells": cell_list,
            "convergence": conv, "perturbation": pert}
    from micro_osc_sim.files import replace_own_text

    replace_own_text(out / "pick_and_place.json", json.dumps(data, indent=1))
    replace_own_text(out / "pick_and_place.md", markdown(cell_list, steps, conv, command, pert,
                                                              pert_is_results))
    plot(cell_list, steps, out / "pick_and_place.png")
    return data
