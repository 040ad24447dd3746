"""Work-precision benchmark: wall time against laser-signal error, per integrator (issue 7).

Every run starts from the same state, the Simulator advanced to the paper's approach at
T_APPROACH = 0.0121 s (free flight before it is exact and identical for every method), and only
the window after it is timed. The error is ``analysis.signals.normalised_rms_error`` of the
true laser signal y_laser (m) against a tight reference (SciPy Radau, rtol 1e-10, computed once
per scene and window and cached in the output directory). Methods:

- ``default``: the default TR-BDF2 integrator (solver.method = "adaptive") over solver.rtol;
- ``fixed``: the paper's fixed-step method over solver.dt_fixed (s); a SimulationError is
  recorded as status "unstable" (error null in the JSON, "inf" in the tables);
- ``Radau``, ``BDF``, ``LSODA``: ``solver.reference.reference_run`` (same equations) over rtol.

Each run is a forked child with a wall-time cap (``isolate.run_isolated``); a sweep stops
refining once a run hits the cap (finer settings only cost more).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from micro_osc_sim.bench.isolate import OK, RAISED, TIMEOUT, run_isolated
from micro_osc_sim.bench.machine import machine_info

T_APPROACH = 0.0121          # s, the paper's approach (built-in paper scenes)
WINDOW = 0.010               # s, timed window after the approach
QUICK_WINDOW = 0.002         # s, with --quick
SAMPLE_RATE = 1e6            # Hz, laser samples the error is computed on (1 µs grid)
REF_RTOL = 1e-10             # rtol of the Radau reference
TARGET_ERROR = 1e-2          # error level of the speed ratios (1 %)
SCENES = ("paper_20v", "paper_5v")
SCIPY_METHODS = ("Radau", "BDF", "LSODA")

FULL = {"default": [3e-1, 1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7],
        "fixed": [5e-7, 2e-7, 1e-7, 5e-8, 2e-8, 1e-8, 5e-9, 2e-9, 1e-9],
        "scipy": [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8]}
QUICK = {"default": [3e-1, 1e-1, 1e-2, 1e-3, 1e-5, 1e-7],
         "fixed": [5e-7, 1e-7, 2e-8, 5e-9],
         "scipy": [1e-1, 1e-3, 1e-5, 1e-7]}
CAP = 120.0                  # s, wall-time cap per run
QUICK_CAP = 15.0
REPEAT_BELOW = 0.5           # s: runs faster than this are repeated (best of REPEATS)
REPEATS = 3


def _scene(name: str, overrides=()):
    from micro_osc_sim.scene.load import load_scene

    return load_scene(name, [f"laser.sample_rate={SAMPLE_RATE}", *overrides])


def _prepared(name: str, overrides=()):
    """A Simulator of scene ``name`` advanced to T_APPROACH (approach applied)."""
    from micro_osc_sim.simulator import Simulator

    sim = Simulator(_scene(name, overrides))
    sim.advance(T_APPROACH)
    return sim


def reference(name: str, window: float, cache_dir: Path) -> dict:
    """Radau (rtol REF_RTOL) y_laser over (T_APPROACH, T_APPROACH + window], cached in cache_dir.

    The cache file name carries a hash of the scene's full data, so a changed scene or default
    is recomputed. Returns {"t" (s), "y_laser" (m), "meta"}.
    """

    scene = _scene(name)
    key = hashlib.sha1(json.dumps([scene.model_dump(mode="json"), window, REF_RTOL],
                                  sort_keys=True, default=str).encode()).hexdigest()[:12]
    path = cache_dir / f"reference_{name}_{window * 1e3:g}ms_{key}.npz"
    if path.is_file():
        d = np.load(path)
        return {"t": d["t"], "y_laser": d["y_laser"], "meta": json.loads(str(d["meta"])),
                "path": str(path)}
    sim = _prepared(name)
    w0 = time.perf_counter()
    r = sim.reference(T_APPROACH + window, rtol=REF_RTOL, method="Radau")
    meta = {"method": "Radau", "rtol": REF_RTOL, "wall_s": time.perf_counter() - w0,
            "nfev": r["nfev"], "n_transitions": len(r["events"]), "cached_from": None}
    cache_dir.mkdir(parents=True, exist_ok=True)
    np.savez(path, t=r["t"], y_laser=r["y_laser"], meta=json.dumps(meta))
    return {"t": r["t"], "y_laser": r["y_laser"], "meta": meta, "path": str(path)}


def _one_run(name: str, method: str, value: float, window: float, ref: dict) -> dict:
    """One method/setting over the window (in the forked child), best of REPEATS when fast.

    On a shared machine the minimum of repeats is the least disturbed measurement; the
    trajectory is deterministic, so the error is that of any repeat. wall_all: every repeat (s).
    """
    res = _timed_run(name, method, value, window, ref)
    walls = [res["wall_s"]]
    while res["status"] == "ok" and walls[0] < REPEAT_BELOW and len(walls) < REPEATS:
        walls.append(_timed_run(name, method, value, window, ref)["wall_s"])
    res["wall_s"] = min(walls)
    res["wall_all"] = walls
    return res


def _timed_run(name: str, method: str, value: float, window: float, ref: dict) -> dict:
    """Run one method/setting over the window; return the wall time (s), error and status."""
    from micro_osc_sim.analysis.signals import normalised_rms_error
    from micro_osc_sim.errors import SimulationError

    t_end = T_APPROACH + window
    out = {"detail": ""}
    if method in SCIPY_METHODS:

        sim = _prepared(name)
        w0 = time.perf_counter()
        try:
            r = sim.reference(t_end, rtol=value, method=method)
        except SimulationError as e:
            return {"wall_s": time.perf_counter() - w0, "status": "failed", "error": None,
                    "detail": str(e)}
        wall = time.perf_counter() - w0
        y, t = r["y_laser"], r["t"]
        out["detail"] = f"nfev {r['nfev']}, njev {r['njev']}, {len(r['events'])} transitions"
    else:
        ov = (["solver.method='adaptive'", f"solver.rtol={value}"] if method == "default" else
              ["solver.method='fixed'", f"solver.dt_fixed={value}"])
        sim = _prepared(name, ov)
        w0 = time.perf_counter()
        try:
            s = sim.advance(t_end)
        except SimulationError as e:
            return {"wall_s": time.perf_counter() - w0, "status": "unstable", "error": None,
                    "detail": str(e)}
        wall = time.perf_counter() - w0
        y, t = s.y_laser, s.t
        n_tr = sum(1 for e in sim.events if e.kind == "interface")
        out["detail"] = f"{int(sim.counters.steps)} steps, {n_tr} transitions"
    if len(t) != len(ref["t"]) or not np.allclose(t, ref["t"], rtol=0.0, atol=1e-12):
        return {"wall_s": wall, "status": "failed", "error": None,
                "detail": f"sample times differ from the reference ({len(t)} vs {len(ref['t'])})"}
    err = normalised_rms_error(y, ref["y_laser"])
    status = "ok" if math.isfinite(err) else "non-finite"
    out.update({"wall_s": wall, "status": status, "error": err if math.isfinite(err) else None})
    return out


def warm_up(name: str) -> float:
    """Compile or load every kernel the runs use, in this process (s); the forked children
    inherit them, so no timed run pays for compilation or cache loading."""

    w0 = time.perf_counter()
    t_end = T_APPROACH + 2e-5
    for ov in (["solver.method='adaptive'"], ["solver.method='fixed'", "solver.dt_fixed=1e-8"]):
        _prepared(name, ov).advance(t_end)
    for m in SCIPY_METHODS:
        _prepared(name).reference(t_end, rtol=1e-6, method=m)
    return time.perf_counter() - w0


def wall_at_error(runs: list[dict], target: float = TARGET_ERROR) -> dict:
    """Wall time (s) a method needs for error = target, from its runs (log-log interpolation).

    Uses the Pareto front of (error, wall) over the finite runs (a run that is both slower and
    less accurate than another is not what a user would pick). Returns {"wall_s", "kind"}:
    kind "interpolated"; "upper_bound" when every run is already more accurate than target
    (the cheapest run's wall bounds it); "not_reached" (wall_s None) when none reaches it.
    """
    pts = sorted((r["error"], r["wall_s"]) for r in runs
                 if r.get("error") is not None and r["error"] > 0 and r["status"] == "ok")
    front = []
    for e, w in pts:  # ascending error: keep points cheaper than every more accurate one
        if not front or w < front[-1][1]:
            front.append((e, w))
    if not front or front[0][0] > target:
        return {"wall_s": None, "kind": "not_reached"}
    if front[-1][0] <= target:
        return {"wall_s": front[-1][1], "kind": "upper_bound"}
    for (e0, w0), (e1, w1) in zip(front, front[1:], strict=False):
        if e0 <= target <= e1:
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return {"wall_s": math.exp(math.log(w0) + f * (math.log(w1) - math.log(w0))),
                    "kind": "interpolated"}
    return {"wall_s": None, "kind": "not_reached"}  # unreachable: front spans target


def speed_ratios(runs: list[dict], target: float = TARGET_ERROR) -> dict:
    """Wall at error ``target`` per method and the ratios wall(other) / wall(default) (–)."""
    methods = sorted({r["method"] for r in runs})
    at = {m: wall_at_error([r for r in runs if r["method"] == m], target) for m in methods}
    d = at.get("default", {}).get("wall_s")
    scipy = {m: at[m]["wall_s"] for m in SCIPY_METHODS if at.get(m, {}).get("wall_s")}
    fastest = min(scipy, key=scipy.get) if scipy else None
    ratios = {m: (at[m]["wall_s"] / d if d and at[m]["wall_s"] else None)
              for m in methods if m != "default"}
    kind_d = at.get("default", {}).get("kind")
    kind_s = at[fastest]["kind"] if fastest else None
    if kind_d == "interpolated" and kind_s == "interpolated":
        kind = "interpolated"
    elif kind_d == "upper_bound" and kind_s == "interpolated":
        kind = "lower_bound"  # the default would be at least this much faster
    elif kind_d == "interpolated" and kind_s == "upper_bound":
        kind = "upper_bound"
    else:
        kind = "cheapest_runs"  # both methods beat the target at their loosest setting
    return {"target_error": target, "wall_at_target": at, "fastest_scipy": fastest,
            "default_speedup_vs_fastest_scipy": (scipy[fastest] / d if d and fastest else None),
            "speedup_kind": kind, "ratio_wall_other_over_default": ratios,
            "note": "ratio > 1: the default integrator is that many times faster at equal "
                    "error; kinds: interpolated (both curves cross the target), lower_bound "
                    "(the default's loosest run is already below the target), cheapest_runs"}


def plot(result: dict, path: Path) -> None:
    """Log wall time against log error, one line per method; unstable runs marked at the edge."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    runs = result["runs"]
    finite = [r["error"] for r in runs if r.get("error")]
    edge = max(finite) * 3 if finite else 1.0
    styles = {"default": "o-", "fixed": "s-", "Radau": "^-", "BDF": "v-", "LSODA": "D-"}
    for m in ("default", "fixed", *SCIPY_METHODS):
        rs = [r for r in runs if r["method"] == m]
        ok = [r for r in rs if r.get("error")]
        if ok:
            ln, = ax.plot([r["error"] for r in ok], [r["wall_s"] for r in ok], styles[m],
                          label=m if m != "default" else "default (TR-BDF2)", ms=5)
            for r in ok:
                ax.annotate(f"{next(iter(r['setting'].values())):.0e}",
                            (r["error"], r["wall_s"]), fontsize=6, alpha=0.7,
                            xytext=(3, 3), textcoords="offset points")
            col = ln.get_color()
        else:
            col = "k"
        bad = [r for r in rs if r["status"] in ("unstable", "failed", "non-finite")]
        if bad:
            ax.plot([edge] * len(bad), [max(r["wall_s"], 1e-4) for r in bad], "x", color=col,
                    ms=9, label=f"{m}: unstable/failed (error = inf)")
    ax.axvline(TARGET_ERROR, color="0.6", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("normalised RMS error of y_laser vs Radau rtol 1e-10 (–)")
    ax.set_ylabel("wall time of the window (s)")
    w = result["window"]
    ax.set_title(f"{result['scene']}: {w['duration'] * 1e3:g} ms after the approach "
                 f"at {w['t_start']} s", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_scene(name: str, out: Path, quick: bool = False, cap: float | None = None,
              log=print) -> dict:
    """Work-precision sweep of one scene; writes out/work_precision.json and .png; returns it."""
    out.mkdir(parents=True, exist_ok=True)
    window = QUICK_WINDOW if quick else WINDOW
    grid = QUICK if quick else FULL
    cap = cap if cap is not None else (QUICK_CAP if quick else CAP)
    machine = machine_info()
    w0 = time.perf_counter()
    warm = warm_up(name)
    ref = reference(name, window, out)
    log(f"{name}: reference ready ({ref['meta']['wall_s']:.1f} s when computed; {ref['path']})")
    runs = []
    sweeps = [("default", "rtol", grid["default"]), ("fixed", "dt_fixed", grid["fixed"])]
    sweeps += [(m, "rtol", grid["scipy"]) for m in SCIPY_METHODS]
    for method, key, values in sweeps:
        for v in values:
            status, res, wall = run_isolated(_one_run, name, method, v, window, ref, timeout=cap)
            if status == OK:
                row = res
            elif status == TIMEOUT:
                row = {"wall_s": wall, "status": "timeout", "error": None,
                       "detail": f"wall-time cap {cap} s exceeded"}
            elif status == RAISED:
                row = {"wall_s": wall, "status": "failed", "error": None,
                       "detail": f"{res['type']}: {res['message']}"}
            else:
                row = {"wall_s": wall, "status": "crash", "error": None,
                       "detail": f"child exit code {res}"}
            row = {"method": method, "setting": {key: v}, "wall_s": row["wall_s"],
                   "sim_s": window, "rtf": window / row["wall_s"] if row["wall_s"] > 0 else None,
                   "error": row["error"], "status": row["status"], "detail": row["detail"],
                   "wall_all": row.get("wall_all", [row["wall_s"]])}
            runs.append(row)
            e = row["error"]
            log(f"  {method:8s} {key}={v:<8.0e} wall {row['wall_s']:8.3f} s  error "
                f"{'inf' if e is None else f'{e:.3e}'}  {row['status']}")
            if row["status"] == "timeout":
                break  # finer settings only cost more
    machine["loadavg_end"] = machine_info()["loadavg"]
    result = {"scene": name,
              "window": {"t_start": T_APPROACH, "duration": window, "sample_rate": SAMPLE_RATE},
              "machine": machine,
              "reference": {"method": "Radau", "rtol": REF_RTOL, **ref["meta"],
                            "cache": Path(ref["path"]).name},
              "error_definition": "normalised_rms_error(y_laser, y_laser_ref) = RMS(d − d_ref) "
                                  "/ RMS(d_ref − mean d_ref)",
              "cap_s": cap, "quick": quick, "warmup_s": warm, "runs": runs,
              "speed_ratios": speed_ratios(runs),
              "bench_wall_s": time.perf_counter() - w0}
    (out / "work_precision.json").write_text(json.dumps(result, indent=1, allow_nan=False))
    plot(result, out / "work_precision.png")
    return result


def main(scenes, out: Path, quick: bool = False, cap: float | None = None) -> int:
    """CLI entry: each scene into out/<scene>/; prints the speed ratios."""
    for name in scenes or SCENES:
        res = run_scene(name, Path(out) / name, quick=quick, cap=cap)
        sr = res["speed_ratios"]
        sp = sr["default_speedup_vs_fastest_scipy"]
        print(f"{name}: at error {sr['target_error']:g}, fastest SciPy = {sr['fastest_scipy']}; "
              f"default is {'n/a' if sp is None else f'{sp:.1f}x'} faster "
              f"(wrote {Path(out) / name}/work_precision.json, .png)")
    return 0
