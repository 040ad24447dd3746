"""Sweep throughput: the process pool against a single run, and where a point's time goes.

    .venv/bin/python bench/sweep_scaling.py [--code LABEL=ROOT ...] [--points 16]
        [--workers 2] [--backends pool [dask]] [--out out/bench/sweep_scaling]

Issue 16 goal 6: points per second on the pool >= 0.8 x workers x the single-run rate, both
measured in one run. For every code tree (``--code before=/old/checkout after=.``; default:
this tree) a fresh interpreter with PYTHONPATH = ROOT and one-thread BLAS (as the pool's
workers have, ``sweep.executors.BLAS_ENV``) measures, on the points of the voltage sweep
(paper_10v, 0.0141 s each, distinct voltages per batch):

- ``single``: ``run_point`` one point after the other in that process, kernels loaded and one
  untimed point run first, on points no earlier batch of the process ran (twice, before and
  after the executors, on distinct points): the single-run rate (points/s);
- ``pool`` (and ``dask``) with W workers: start the executor, run one warm-up task per worker,
  then short tasks until every worker has taken one (``startup_s``: process start, imports,
  kernel load, first points, ``workers_started``), then the timed batch: points/s,
  ``scaling = rate / (W x single rate)``.

Per-point accounting (s): ``compute_s_per_point`` = mean time a worker spends on a point
(its wall_s, model build + run, plus the metrics after it where the tree reports them); the
point files' ``timing_s`` split it into validate / build / run / metrics and the process CPU
time (trees without ``timing_s`` leave those out, and their compute is wall_s alone);
``overhead_s_per_point`` = elapsed x W / points - compute: pickling, transfer, scheduling and
workers idle at the end of the batch, of which ``pickle_s_per_point`` (point out, row back,
measured in the parent) and ``store_s_per_point`` (``sweep.store.write_row``, the driver's
per-point file) are measured apart; the rest is ``other``. ``kernel_load_s`` is the load phase
of one process (what each worker pays once). ``control``: a pure-Python CPU-bound task
(~0.02 s) alone and on W spawned processes, measured right after: the scaling the shared
machine allows at that moment, any pool's ceiling. ``cpu_total_s_per_point``: CPU time of the whole
batch (the single process; or the parent plus the workers, from /proc) per point, and
``cpu_efficiency`` = single / pool of it: below 1 the pool does extra work per point, at 1 any
shortfall of the wall-clock scaling is waiting for a core. The machine is shared: load
averages are in the JSON.

Output: OUT/sweep_scaling.json and OUT/sweep_scaling.png.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import add_code_argument, code_trees, save_figure

HERE = Path(__file__).resolve()
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _points(n: int, salt: float) -> list[dict]:
    """n distinct points (voltages 1..40 V, shifted by ``salt`` so no two batches share one)."""
    from micro_osc_sim.sweep.points import build_points
    from micro_osc_sim.sweep.spec import parse_spec

    spec = parse_spec({"scene": "paper_10v", "duration": 0.0141, "axis": [
        {"key": "drive.amplitude", "linspace": {"start": 1.0 + salt, "stop": 40.0 + salt,
                                                "num": n}}]})
    return build_points(spec)


def _breakdown(rows: list[dict]) -> dict:
    """Means (s) of the rows' wall_s and of their timing_s parts (where the tree has them)."""
    out = {"wall_s_per_point": statistics.fmean(r["wall_s"] for r in rows)}
    parts = [r["timing_s"] for r in rows if isinstance(r.get("timing_s"), dict)]
    if parts:
        for k in parts[0]:
            out[f"{k}_s_per_point"] = statistics.fmean(p[k] for p in parts)
    # What a worker spends on a point: wall_s (model build + run) plus, where the tree reports
    # it, the metrics computed after wall_s was taken.
    out["compute_s_per_point"] = out["wall_s_per_point"] + out.get("metrics_s_per_point", 0.0)
    return out


def _side_costs(points: list[dict], rows: list[dict]) -> dict:
    """Pickling (point out, row back) and the driver's point file, per point (s), in this process."""
    from micro_osc_sim.sweep import store

    t0 = time.perf_counter()
    nbytes = 0
    for p, r in zip(points, rows, strict=False):
        a, b = pickle.dumps(p), pickle.dumps(r)
        pickle.loads(a), pickle.loads(b)
        nbytes += len(a) + len(b)
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mos_scaling_") as d:
        for r in rows:
            store.write_row(Path(d), r)
    t2 = time.perf_counter()
    n = max(1, len(rows))
    return {"pickle_s_per_point": (t1 - t0) / n, "pickle_bytes_per_point": nbytes / n,
            "store_s_per_point": (t2 - t1) / n}


def _proc_cpu(pids: list[int]) -> float:
    """CPU time (user + system, s) of the processes ``pids`` so far (Linux /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return total


def _single(n_points: int, salt: float = 0.0) -> dict:
    """The single-run rate: run_point serially in this (warm) process, on points no earlier
    batch of this process ran (``salt``): the Model's memoised parts (``solver.model``) are
    then built as they are in a pool worker, which sees each point once."""
    from micro_osc_sim.sweep.runner import ensure_warm, run_point

    t0 = time.perf_counter()
    ensure_warm()
    t_load = time.perf_counter() - t0
    run_point(_points(1, 0.125)[0])  # untimed: the first point's one-off costs
    pts = _points(n_points, salt)
    t1 = time.perf_counter()
    c1 = time.process_time()
    rows = [run_point(p) for p in pts]
    elapsed = time.perf_counter() - t1
    cpu = time.process_time() - c1
    return {"backend": "single", "workers": 1, "points": len(rows),
            "cpu_total_s_per_point": cpu / len(rows),
            "ok": sum(r["status"] == "ok" for r in rows), "kernel_load_s": t_load,
            "elapsed_s": elapsed, "points_per_s": len(rows) / elapsed,
            "overhead_s_per_point": elapsed / len(rows) - _breakdown(rows)["compute_s_per_point"],
            **_breakdown(rows)}


def _make(backend: str, workers: int, chunk: str):
    """The executor; chunk 'auto' = the tree's default, an integer = items per pool task (trees
    whose PoolExecutor has no chunking cannot take one: None)."""
    from micro_osc_sim.sweep.executors import PoolExecutor, make_executor

    if backend == "pool" and chunk != "auto":
        try:
            return PoolExecutor(workers, chunk=int(chunk))
        except TypeError:
            return None
    return make_executor(workers, "local" if backend == "dask" else None)


def _executor_run(backend: str, workers: int, n_points: int, chunk: str = "auto") -> dict | None:
    """Start-up (one warm-up task per worker, then until every worker has taken one), then
    the timed batch on the executor."""
    from micro_osc_sim.sweep.runner import run_point

    t0 = time.perf_counter()
    ex = _make(backend, workers, chunk)
    if ex is None:
        return None
    try:
        k = 1 if chunk == "auto" else int(chunk)
        for _ in ex.run(run_point, _points(workers * k, 0.25)):
            pass
        started = _all_started(ex, workers, k)
        pts = _points(n_points, 0.0)  # built (scenes validated) before the clock starts
        pids = ex.worker_pids() if hasattr(ex, "worker_pids") else []
        t1 = time.perf_counter()
        p1, w1 = time.process_time(), _proc_cpu(pids)
        rows = [r for _, r, fail in ex.run(run_point, pts) if fail is None]
        t2 = time.perf_counter()
        parent_cpu, worker_cpu = time.process_time() - p1, _proc_cpu(pids) - w1
        cpu = parent_cpu + worker_cpu
    finally:
        ex.close()
    elapsed = t2 - t1
    br = _breakdown(rows)
    side = _side_costs(pts, rows)
    overhead = elapsed * workers / len(rows) - br["compute_s_per_point"]
    return {"backend": backend, "workers": workers, "workers_started": started,
            "chunk": chunk, "points": len(rows),
            "ok": sum(r["status"] == "ok" for r in rows), "startup_s": t1 - t0,
            "elapsed_s": elapsed, "points_per_s": len(rows) / elapsed,
            # CPU of the parent and the workers over the batch (Linux; None for Dask).
            "cpu_total_s_per_point": cpu / len(rows) if pids else None,
            "cpu_parent_s_per_point": parent_cpu / len(rows) if pids else None,
            # The workers' CPU outside the points (receiving chunks, returning rows, idle
            # threads): their total from /proc less the points' own (timing_s cpu).
            "cpu_workers_outside_points_s_per_point": (
                worker_cpu / len(rows) - br["cpu_s_per_point"]
                if pids and "cpu_s_per_point" in br else None),
            "overhead_s_per_point": overhead, **br, **side,
            "other_overhead_s_per_point": overhead - side["pickle_s_per_point"]
            - side["store_s_per_point"]}


def _pid_after(seconds: float) -> int:
    """Sleep, then this worker's PID (to see which workers take tasks)."""
    time.sleep(seconds)
    return os.getpid()


def _all_started(ex, workers: int, chunk: int, timeout: float = 120.0) -> int:
    """Wait until every worker has started and taken a task. A process pool starts a worker
    only when a task finds no idle one, and a worker takes tasks only after its warm-up
    (~2 s): with chunks of k points the warm-up points above are fewer tasks than workers,
    and a batch timed before the late worker is up measures one worker (scaling ≈ 1/W)."""
    seen: set[int] = set()
    t_end = time.monotonic() + timeout
    while len(seen) < workers and time.monotonic() < t_end:
        seen.update(r for _, r, fail in ex.run(_pid_after, [0.05] * (workers * chunk))
                    if fail is None)
    return len(seen)  # reported: below W the batch ran on fewer workers than it says


def _busy(n: int) -> float:
    """A pure-Python loop of n iterations (no numba, no I/O); its wall time (s)."""
    t = time.perf_counter()
    acc = 0
    for i in range(n):
        acc += i
    return time.perf_counter() - t


def _control(workers: int, n_tasks: int = 64, n_iter: int = 400_000) -> dict:
    """The scaling the machine allows now: the same CPU-bound task (~0.02 s) one after the
    other in this process, and on ``workers`` spawned processes (2 tasks per submit): any
    pool's ceiling while other jobs share the cores."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    for _ in range(n_tasks):
        _busy(n_iter)
    single = n_tasks / (time.perf_counter() - t0)
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as ex:
        list(ex.map(_busy, [10] * workers))  # processes started
        t0 = time.perf_counter()
        list(ex.map(_busy, [n_iter] * n_tasks, chunksize=2))
        pool = n_tasks / (time.perf_counter() - t0)
    return {"backend": "control (busy loop)", "workers": workers, "single_tasks_per_s": single,
            "pool_tasks_per_s": pool, "scaling": pool / (workers * single)}


def child(n_points: int, workers: list[int], backends: list[str], chunks: list[str]) -> dict:
    """Everything for one code tree, in this process (started by ``measure_tree``)."""
    load0 = os.getloadavg()
    single = _single(n_points)
    runs = [single]
    for b in backends:
        for w in workers:
            for c in (chunks if b == "pool" else ["auto"]):
                r = _executor_run(b, w, n_points, c)
                if r is not None:
                    runs.append(r)
    # The single rate once more after the executors (the load of the shared cores drifts);
    # the goal is judged against the mean of the two.
    again = {**_single(n_points, salt=0.375), "backend": "single (again)"}
    runs.append(again)
    rate1 = 0.5 * (single["points_per_s"] + again["points_per_s"])
    for r in runs:
        if r["backend"] in ("pool", "dask"):
            r["single_rate_used"] = rate1
            r["scaling"] = r["points_per_s"] / (r["workers"] * rate1)
            r["goal_met"] = r["scaling"] >= 0.8
            # CPU per point of the single run over that of the whole pool (parent + workers):
            # 1 = the pool spends no extra CPU per point; wall scaling below it is time spent
            # waiting for a core (other jobs on the machine), not work the pool adds.
            cpu1 = 0.5 * (single["cpu_total_s_per_point"] + again["cpu_total_s_per_point"])
            if r.get("cpu_total_s_per_point"):
                r["cpu_efficiency"] = cpu1 / r["cpu_total_s_per_point"]
    controls = [_control(w) for w in workers]
    return {"loadavg_start": load0, "loadavg_end": os.getloadavg(), "runs": runs,
            "control": controls}


def measure_tree(root: Path, args) -> dict:
    """This script as a child on code tree ``root`` (its package, its numba cache)."""
    env = dict(os.environ, PYTHONPATH=str(root), **BLAS_ENV)
    env.pop("NUMBA_CACHE_DIR", None)
    cmd = [sys.executable, str(HERE), "--child", "--points", str(args.points), "--workers",
           *map(str, args.workers), "--backends", *args.backends, "--chunks", *args.chunks]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=3600)
    if p.returncode != 0:
        return {"error": p.stderr[-3000:]}
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["process_s"] = time.perf_counter() - t0
    return out


def plot(result: dict, path: Path) -> None:
    """Points/s per tree: single run, each executor, and the goal 0.8 x W x single."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, vals, goals = [], [], []
    for lab, tree in result["trees"].items():
        runs = tree.get("runs", [])
        for r in runs:
            labels.append(f"{lab}: {r['backend']} ×{r['workers']}"
                          + (f" chunk {r['chunk']}" if r.get("chunk", "auto") != "auto" else "")
                          + (f" (scaling {r['scaling']:.2f})" if "scaling" in r else ""))
            vals.append(r["points_per_s"])
            goals.append(0.8 * r["workers"] * r["single_rate_used"]
                         if "single_rate_used" in r else float("nan"))
    fig, ax = plt.subplots(figsize=(8.5, 0.45 * len(labels) + 1.6))
    y = list(range(len(labels)))
    ax.barh(y, vals, height=0.6, label="measured points/s")
    ax.scatter(goals, y, marker="|", s=300, color="k", label="goal 0.8 × workers × single")
    ax.set_yticks(y)
    ax.set_yticklabels(labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("points per second (paper_10v, 0.0141 s per point)")
    ax.set_title("sweep throughput: pool vs single run (same process tree, one run)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    save_figure(fig, path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_code_argument(ap, HERE.parent.parent)
    ap.add_argument("--points", type=int, default=16, help="timed points per configuration")
    ap.add_argument("--workers", type=int, nargs="+", default=[2])
    ap.add_argument("--backends", nargs="+", default=["pool"], choices=["pool", "dask"])
    ap.add_argument("--out", type=Path, default=Path("out/bench/sweep_scaling"))
    ap.add_argument("--chunks", nargs="+", default=["auto"],
                    help="pool items per task: 'auto' (the tree's default) and/or integers")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.points, args.workers, args.backends, args.chunks)))
        return 0
    from micro_osc_sim.bench.machine import machine_info

    result = {"machine": machine_info(), "points": args.points, "workers": args.workers,
              "trees": {}}
    for label, root in code_trees(args.code).items():
        tree = result["trees"][label] = measure_tree(root, args)
        if "error" in tree:
            print(f"{label}: error {tree['error'][-500:]}", flush=True)
            continue
        for r in tree["runs"]:
            print(f"{label:7s} {r['backend']:14s} ×{r['workers']} chunk {r.get('chunk', '-'):4s} "
                  f"{r['points_per_s']:7.2f} pt/s  "
                  f"compute {r['compute_s_per_point']:.4f} s/pt  overhead "
                  f"{r['overhead_s_per_point']:+.4f} s/pt"
                  + (f"  scaling {r['scaling']:.2f}" if "scaling" in r else "")
                  + (f"  cpu eff {r['cpu_efficiency']:.2f}" if "cpu_efficiency" in r else "")
                  + (f"  start-up {r['startup_s']:.1f} s" if "startup_s" in r else ""),
                  flush=True)
        for c in tree.get("control", []):
            print(f"{label:7s} control: a pure-Python task on {c['workers']} processes scales "
                  f"{c['scaling']:.2f} on this machine now", flush=True)
    result["machine"]["loadavg_end"] = machine_info()["loadavg"]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sweep_scaling.json").write_text(json.dumps(result, indent=1))
    plot(result, args.out / "sweep_scaling.png")
    print(f"wrote {args.out / 'sweep_scaling.json'}, {args.out / 'sweep_scaling.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
