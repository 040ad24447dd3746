"""Real-time factor over the built-in scenes and fidelity levels, compile time and start-up.

rtf = simulated time / wall time (–): above 1 the simulator runs faster than real time.
Each scene is timed in two parts, warm (kernels compiled and loaded before timing; one
Simulator, reset() between the repeats, the first run's free part also reported on its own as
``free_wall_first_s``):

- ``free``: 0 → T_APPROACH (0.0121 s), the beam in free flight (exact propagation);
- ``contact``: T_APPROACH → T_APPROACH + window, the coupled integration after the approach
  (the whole rest of the scene, 17.9 ms, or 2 ms with --quick).

Fidelity levels are paper_20v with one setting changed (model.air_film off / quasi_static /
pde; model.residual_flexibility on/off; model.n_modes 6/12/20), plus the cheapest and the
richest combinations. Compile time and start-up are measured in fresh interpreter processes:
cold (NUMBA_CACHE_DIR = an empty temporary directory: every kernel is compiled) and warm (the
project's cache; run twice, the second one counts, so a kernel edited by someone else is
recompiled by the first), each from the process start (the parent's clock just before the
exec) to the first Samples returned, and to the first coupled (post-approach) Samples.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from micro_osc_sim.bench.isolate import OK, run_isolated
from micro_osc_sim.bench.machine import machine_info

T_APPROACH = 0.0121  # s
SCENES = ("paper_5v", "paper_10v", "paper_20v", "free_beam")
FIDELITY = [
    ("default (quasi_static, residual on, all modes < 2.5e5 rad/s, rtol 3e-2)", []),
    ("energy_balance=on", ["solver.energy_balance=true"]),
    ("rtol=1e-2", ["solver.rtol=1e-2"]),
    ("rtol=1e-4 (the paper report's)", ["solver.rtol=1e-4"]),
    ("air_film=off", ["model.air_film='off'"]),
    ("air_film=pde", ["model.air_film='pde'"]),
    ("residual_flexibility=off", ["model.residual_flexibility=false"]),
    ("n_modes=6", ["model.n_modes=6"]),
    ("n_modes=12", ["model.n_modes=12"]),
    ("n_modes=20", ["model.n_modes=20"]),
    ("cheapest: air off, residual off, 6 modes",
     ["model.air_film='off'", "model.residual_flexibility=false", "model.n_modes=6"]),
    ("richest: air pde, residual on, 20 modes", ["model.air_film='pde'", "model.n_modes=20"]),
]
CAP = 300.0  # s per timed configuration
REPEAT_BELOW = 1.0  # s: faster runs are repeated, best of REPEATS
REPEATS = 3
# Runs under FAST_BELOW (s) are repeated REPEATS_FAST times: a sub-ms free part only settles
# after ~10 runs in the forked child (its first writes copy the parent's pages, caches cold).
FAST_BELOW, REPEATS_FAST = 0.01, 20

_STARTUP = r"""
import os, sys, time
t_start = float(os.environ["MOS_T_START"])
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator
sim = Simulator(load_scene("paper_20v"))
s = sim.advance(1e-5)
assert len(s)
t_first = time.time() - t_start
s = sim.advance(0.0121 + 1e-5)
assert len(s)
t_coupled = time.time() - t_start
print({"first_samples_s": t_first, "first_coupled_samples_s": t_coupled})
"""

_COMPILE = r"""
import time
t0 = time.perf_counter()
from micro_osc_sim.warmup import compile_all
compile_all(verbose=False)
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator
sim = Simulator(load_scene("paper_20v", ["model.air_film='pde'"])); sim.advance(0.0121 + 2e-6)
sim = Simulator(load_scene("paper_20v")); sim.advance(0.0121)
sim.reference(0.0121 + 1e-6)
print({"compile_s": time.perf_counter() - t0})
"""


def _subprocess(code: str, cache_dir: str | None, timeout: float = 900.0) -> dict:
    """Run ``code`` in a fresh interpreter; returns the dict it prints (+ process wall_s)."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    env["MOS_T_START"] = repr(time.time())
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=timeout)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        return {"error": p.stderr[-2000:], "process_wall_s": wall}
    import ast

    out = ast.literal_eval(p.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = wall
    return out


def startup_times() -> dict:
    """Cold compile (empty numba cache) and warm start-up to the first Samples (s)."""
    res = {}
    with tempfile.TemporaryDirectory(prefix="mos_numba_cold_") as d:
        res["cold_compile"] = _subprocess(_COMPILE, d)
    with tempfile.TemporaryDirectory(prefix="mos_numba_cold_") as d:
        res["cold_startup"] = _subprocess(_STARTUP, d)
    _subprocess(_STARTUP, None)  # refreshes the project cache if a kernel changed
    res["warm_startup"] = _subprocess(_STARTUP, None)
    return res


def _finite(x) -> float | None:
    x = float(x)
    return x if x == x and abs(x) != float("inf") else None


def _time_scene(name: str, overrides: list[str], window: float | None) -> dict:
    """Wall time (s) of the free part and of the contact window, best of repeats when fast."""
    from micro_osc_sim.scene.load import load_scene
    from micro_osc_sim.simulator import Simulator

    scene = load_scene(name, overrides)
    has_approach = bool(scene.commands)
    t_free = T_APPROACH if has_approach else scene.duration
    t_end = (T_APPROACH + window if window else scene.duration) if has_approach else t_free
    best = None
    # One Simulator, reset() between repeats: the model build (and, for a sub-ms free part,
    # the cold caches right after it) is a one-off, reported as free_wall_first_s.
    sim = Simulator(scene)
    first = None
    repeats, i = REPEATS, 0
    while i < repeats:
        if i:
            sim.reset()
        i += 1
        w0 = time.perf_counter()
        sim.advance(t_free)
        w1 = time.perf_counter()
        sim.advance(t_end)
        w2 = time.perf_counter()
        row = {"free_sim_s": t_free, "free_wall_s": w1 - w0, "contact_sim_s": t_end - t_free,
               "contact_wall_s": w2 - w1, "n_steps": int(sim.counters.steps),
               "n_modes": int(sim.model.beam.n_modes),
               "transitions": sum(1 for e in sim.events if e.kind == "interface"),
               "energy_residual": _finite(sim.energy_report()["residual"])}
        first = w1 - w0 if first is None else first
        if best is None or row["free_wall_s"] + row["contact_wall_s"] < \
                best["free_wall_s"] + best["contact_wall_s"]:
            best = row
        if w2 - w0 > REPEAT_BELOW:
            break
        if w2 - w0 < FAST_BELOW:
            repeats = REPEATS_FAST
    for part in ("free", "contact"):
        w = best[f"{part}_wall_s"]
        best[f"{part}_rtf"] = best[f"{part}_sim_s"] / w if w > 0 and best[f"{part}_sim_s"] else None
    best["free_wall_first_s"] = first
    tot_w = best["free_wall_s"] + best["contact_wall_s"]
    best["total_sim_s"] = best["free_sim_s"] + best["contact_sim_s"]
    best["total_rtf"] = best["total_sim_s"] / tot_w if tot_w > 0 else None
    return best


def _warm_up() -> None:
    from micro_osc_sim.scene.load import load_scene
    from micro_osc_sim.simulator import Simulator
    from micro_osc_sim.warmup import compile_all

    compile_all(verbose=False)
    Simulator(load_scene("paper_20v", ["model.air_film='pde'"])).advance(T_APPROACH + 2e-5)


def plot(result: dict, path: Path) -> None:
    """Horizontal bars of the contact-window and whole-run RTF per configuration (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in result["runs"] if r.get("status") == "ok"]
    labels = [f"{r['scene']}: {r['label']}" if r["group"] == "fidelity" else r["scene"]
              for r in rows]
    fig, ax = plt.subplots(figsize=(8.5, 0.38 * len(rows) + 1.6))
    y = range(len(rows))
    cr = [r["contact_rtf"] or float("nan") for r in rows]
    tr = [r["total_rtf"] or float("nan") for r in rows]
    ax.barh([i + 0.2 for i in y], cr, height=0.4, label="contact window (after the approach)")
    ax.barh([i - 0.2 for i in y], tr, height=0.4, label="whole timed run (free + contact)")
    ax.axvline(1.0, color="k", lw=1, ls=":")
    ax.set_yticks(list(y))
    ax.set_yticklabels(labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("real-time factor = simulated time / wall time (–); > 1 is faster than real time")
    st = result.get("startup", {})
    cc = st.get("cold_compile", {}).get("compile_s")
    ws = st.get("warm_startup", {}).get("first_samples_s")
    ttl = "RTF at laser.sample_rate = scene default (1e5 Hz)"
    if cc is not None and ws is not None:
        ttl += f"; cold compile {cc:.0f} s, warm start to first samples {ws:.2f} s"
    ax.set_title(ttl, fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, axis="x", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_rtf(out: Path, quick: bool = False, startup: bool = True, log=print) -> dict:
    """The RTF table (+ start-up and compile times); writes out/rtf.json and out/rtf.png."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    window = 0.002 if quick else None
    machine = machine_info()
    w0 = time.perf_counter()
    result = {"machine": machine, "quick": quick,
              "definition": "rtf = simulated time / wall time; parts: free = 0 → 0.0121 s, "
                            "contact = 0.0121 s → end of window",
              "window_s": window, "runs": []}
    if startup:
        log("start-up and compile times (fresh processes) ...")
        result["startup"] = startup_times()
        log(f"  {result['startup']}")
    _warm_up()
    jobs = [("scene", s, s, []) for s in SCENES]
    jobs += [("fidelity", "paper_20v", lab, ov) for lab, ov in FIDELITY]
    for group, name, label, ov in jobs:
        status, res, wall = run_isolated(_time_scene, name, ov, window, timeout=CAP)
        row = {"group": group, "scene": name, "label": label, "overrides": ov, "status": status}
        if status == OK:
            row.update(res)
            log(f"  {name:10s} {label:60s} free rtf {res['free_rtf'] or 0:9.3g}  contact rtf "
                f"{res['contact_rtf'] or 0:9.3g}  ({res['contact_wall_s']:.3f} s wall)")
        else:
            row["detail"] = res if status != "timeout" else f"cap {CAP} s"
            log(f"  {name:10s} {label:60s} {status}: {str(res)[:200]}")
        result["runs"].append(row)
    machine["loadavg_end"] = machine_info()["loadavg"]
    result["bench_wall_s"] = time.perf_counter() - w0
    (out / "rtf.json").write_text(json.dumps(result, indent=1, allow_nan=False, default=str))
    plot(result, out / "rtf.png")
    return result


def main(out: Path, quick: bool = False) -> int:
    """CLI entry."""
    run_rtf(Path(out), quick=quick)
    print(f"wrote {Path(out) / 'rtf.json'}, {Path(out) / 'rtf.png'}")
    return 0
