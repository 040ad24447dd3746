"""First run against later runs in a fresh process (issue 16 goal 2), before/after side by side.

    .venv/bin/python bench/first_run.py [--code LABEL=ROOT ...] [--scenes paper_5v ...]
        [--runs 6] [--recorded] [--cold LABEL ...] [--out out/bench/first_run]

For every code tree (``--code before=/path/to/old/checkout after=.``; default: this tree) and
scene, a fresh interpreter with PYTHONPATH = ROOT (its own numba cache entries) does what
``micro-osc-sim run`` does: import, the load phase (``warmup.compile_all``: kernels loaded from
numba's cache, reported apart), then ``--runs`` times: load the scene, build the Simulator
(model build, reported apart) and ``run()`` it (the timed run). numba's dispatcher is
instrumented in the child only: every kernel signature compiled or loaded from the cache
*after* the load phase is listed with its seconds, i.e. what the warm-up missed. ``--recorded``
adds the run command's path (``record.session.simulate`` into an MCAP bag) per scene.
``--cold LABEL`` also runs ``micro-osc-sim run paper_5v`` of that tree with an empty numba cache
(a fresh clone's first command: minutes of compile) and keeps what it prints.

Output: OUT/first_run.json (every wall time in s) and OUT/first_run.png (first run against the
median of the later ones, per scene and tree). Ratios are first / median(later runs).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from micro_osc_sim.bench.machine import machine_info

HERE = Path(__file__).resolve().parent

# The child: the run command's order of work, with numba's dispatcher timed after the load.
CHILD = r"""
import json, os, sys, tempfile, time
t0 = time.perf_counter()
import micro_osc_sim  # sets NUMBA_CACHE_DIR before numba is imported
from micro_osc_sim.warmup import compile_all
t_import = time.perf_counter() - t0
load_s = compile_all(verbose=False)
from numba.core import dispatcher as _nd
late = []
_orig = _nd.Dispatcher.compile
def _timed_compile(self, sig):
    n = len(self.overloads)
    a = time.perf_counter()
    r = _orig(self, sig)
    if len(self.overloads) != n:  # a new signature: loaded from the cache or compiled now
        late.append({"kernel": self.py_func.__module__ + "." + self.py_func.__qualname__,
                     "signature": str(sig), "s": time.perf_counter() - a})
    return r
_nd.Dispatcher.compile = _timed_compile
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator
scene_name, n_runs, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
runs = []
tmp = tempfile.mkdtemp(prefix="mos_first_run_")
for i in range(n_runs):
    del late[:]
    a = time.perf_counter()
    scene = load_scene(scene_name)
    if mode == "recorded":
        from micro_osc_sim.record.recorder import BagRecorder, recording_metadata
        from micro_osc_sim.record.session import scripted_commands, simulate
        b = time.perf_counter()
        rec = BagRecorder(os.path.join(tmp, f"{i}.mcap"),
                          recording_metadata(scene, "bench first_run", {}), overwrite=True)
        res = simulate(scene, scripted_commands(scene), rec, scene.duration)
        rec.close()
        c = time.perf_counter()
        run_s, build_s = res.wall, (c - b) - res.wall
    else:
        sim = Simulator(scene)
        b = time.perf_counter()
        sim.run()
        c = time.perf_counter()
        run_s, build_s = c - b, b - a
    runs.append({"run_s": run_s, "build_s": build_s, "late_kernels": list(late),
                 "late_kernel_s": sum(k["s"] for k in late)})
print(json.dumps({"import_s": t_import, "load_s": load_s, "runs": runs}))
"""


def child(root: Path, scene: str, runs: int, mode: str, env_extra: dict | None = None) -> dict:
    """One fresh interpreter on code tree ``root``; its JSON plus the process wall (s)."""
    env = dict(os.environ, PYTHONPATH=str(root), **(env_extra or {}))
    env.pop("NUMBA_CACHE_DIR", None)  # each tree's own (micro_osc_sim/__init__.py)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", CHILD, scene, str(runs), mode], cwd=root, env=env,
                       capture_output=True, text=True, timeout=1800)
    if p.returncode != 0:
        return {"error": p.stderr[-3000:], "process_s": time.perf_counter() - t0}
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["process_s"] = time.perf_counter() - t0
    first, later = out["runs"][0]["run_s"], [r["run_s"] for r in out["runs"][1:]]
    out["first_run_s"] = first
    out["later_median_s"] = statistics.median(later) if later else None
    out["later_min_s"] = min(later) if later else None
    out["ratio_first_to_later"] = first / out["later_median_s"] if later else None
    out["first_late_kernel_s"] = out["runs"][0]["late_kernel_s"]
    return out


def cold_cli(root: Path) -> dict:
    """``micro-osc-sim run paper_5v`` of tree ``root`` with an empty numba cache: its output."""
    with tempfile.TemporaryDirectory(prefix="mos_cold_") as d:
        env = dict(os.environ, PYTHONPATH=str(root), NUMBA_CACHE_DIR=str(Path(d) / "numba"))
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "micro_osc_sim.cli", "run", "paper_5v",
                            "--out", str(Path(d) / "cold.mcap")], cwd=root, env=env,
                           capture_output=True, text=True, timeout=3000)
        return {"returncode": p.returncode, "stdout": p.stdout, "stderr": p.stderr[-2000:],
                "process_s": time.perf_counter() - t0}


def plot(result: dict, path: Path) -> None:
    """Bars: first run and median later run (s) per scene, one group per code tree."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [(lab, sc, r) for lab, by in result["trees"].items() for sc, r in by.items()
            if "first_run_s" in r]
    fig, ax = plt.subplots(figsize=(9, 0.42 * len(rows) + 1.6))
    y = range(len(rows))
    ax.barh([i - 0.2 for i in y], [r["first_run_s"] for _, _, r in rows], height=0.4,
            label="first run in the process")
    ax.barh([i + 0.2 for i in y], [r["later_median_s"] for _, _, r in rows], height=0.4,
            label="median of the later runs")
    ax.set_yticks(list(y))
    ax.set_yticklabels([f"{lab}: {sc} (×{r['ratio_first_to_later']:.2f})"
                        for lab, sc, r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("run wall time (s), kernels loaded and model built before (reported apart)")
    ax.set_title("first run vs later runs in a fresh process", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--code", nargs="+", default=[f"this={HERE.parent}"],
                    help="LABEL=ROOT code trees (e.g. before=../base after=.)")
    ap.add_argument("--scenes", nargs="+",
                    default=["paper_5v", "paper_10v", "paper_20v", "free_beam", "release_5v"])
    ap.add_argument("--runs", type=int, default=6, help="runs per process (first + later)")
    ap.add_argument("--recorded", action="store_true",
                    help="also the run command's recorded path (bag) per scene")
    ap.add_argument("--cold", nargs="*", default=[],
                    help="LABELs whose `run paper_5v` is also run with an empty numba cache")
    ap.add_argument("--out", type=Path, default=Path("out/bench/first_run"))
    args = ap.parse_args()
    trees = dict(c.split("=", 1) for c in args.code)
    result = {"machine": machine_info(), "runs_per_process": args.runs, "trees": {}, "cold": {}}
    for label, root in trees.items():
        root = Path(root).resolve()
        by = result["trees"].setdefault(label, {})
        modes = ["plain"] + (["recorded"] if args.recorded else [])
        for scene in args.scenes:
            for mode in modes:
                key = scene if mode == "plain" else f"{scene} (recorded)"
                r = child(root, scene, args.runs, mode)
                by[key] = r
                if "error" in r:
                    print(f"{label:8s} {key:24s} error: {r['error'][-300:]}", flush=True)
                    continue
                print(f"{label:8s} {key:24s} load {r['load_s']:6.2f} s  first {r['first_run_s']:.4f}"
                      f" s  later {r['later_median_s']:.4f} s  ×{r['ratio_first_to_later']:.2f}"
                      f"  late kernels {r['first_late_kernel_s']:.4f} s "
                      f"{[k['kernel'].rsplit('.', 1)[1] for k in r['runs'][0]['late_kernels']]}",
                      flush=True)
    for label in args.cold:
        result["cold"][label] = c = cold_cli(Path(trees[label]).resolve())
        print(f"{label}: cold `run paper_5v` ({c['process_s']:.0f} s):\n{c['stdout']}", flush=True)
    result["machine"]["loadavg_end"] = machine_info()["loadavg"]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "first_run.json").write_text(json.dumps(result, indent=1))
    plot(result, args.out / "first_run.png")
    print(f"wrote {args.out / 'first_run.json'}, {args.out / 'first_run.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
