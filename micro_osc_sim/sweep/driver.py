"""`micro-osc-sim sweep SPEC`: run every point of a sweep spec, resumably, into DIR.

DIR/sweep.json (the spec as run and its axes), DIR/points/<id>.json (one per finished point),
DIR/results.parquet (all points of the spec, one row each), DIR/bags/<id>.mcap with --bags.
Points already in DIR/points are not run again; points lost to a dying worker are in the
table with status 'lost' but not saved, so the next run retries them.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

from micro_osc_sim.errors import bounded, escaped
from micro_osc_sim.files import describe, replace_own_text
from micro_osc_sim.sweep import store
from micro_osc_sim.sweep.executors import make_executor
from micro_osc_sim.sweep.metrics import empty_metrics, metric_columns
from micro_osc_sim.sweep.points import base_label, base_scene_sha256, build_points
from micro_osc_sim.sweep.runner import run_point, step_column
from micro_osc_sim.sweep.spec import SweepSpec, load_spec


def default_out(spec_path: str | Path) -> Path:
    """out/sweeps/<spec file stem>."""
    return Path("out") / "sweeps" / Path(spec_path).stem


def recorder_available() -> str | None:
    """None if micro_osc_sim.record can write bags here, else why not."""
    try:
        from micro_osc_sim.record.recorder import BagRecorder  # noqa: F401
        from micro_osc_sim.session import simulate  # noqa: F401
    except Exception as e:  # noqa: BLE001 - any import failure means: no bags
        return f"{type(e).__name__}: {e}"
    return None


def _progress(total: int, enabled: bool | None):
    enabled = sys.stderr.isatty() if enabled is None else enabled
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="pt", desc="sweep", leave=False)


def _where(workers: int, scheduler: str | None) -> str:
    if scheduler:
        return f"on the Dask cluster {scheduler}" + (
            f" ({workers} workers)" if scheduler == "local" else "")
    if workers <= 0:
        return "in this process"
    return f"on {workers} local worker{'s' if workers != 1 else ''}"


def _sigterm_to_interrupt(signum, frame):
    raise KeyboardInterrupt


# What makes two specs the same experiment: a DIR holding another's results is refused
# (resuming with more or other axis values, samples or seed is allowed: the rows are by id).
_SAME_EXPERIMENT = ("scene", "overrides", "duration", "mode", "approach_time", "settle",
                    "n_peaks", "metrics")


def _refuse_other_spec(out: Path, spec: SweepSpec, scene_sha256: str) -> bool | None:
    """InputError if ``out`` holds the results of another spec (its sweep.json differs in
    a key of _SAME_EXPERIMENT, in the axis keys or, when recorded, in the base scene's hash
    (``scene_sha256``, ``points.base_scene_sha256``), or a sweep.json that is not one.
    Returns whether the base scene's hash was recorded (None: no sweep.json yet)."""
    from micro_osc_sim.errors import InputError
    from micro_osc_sim.parsing import loads_json

    f = out / "sweep.json"
    if not os.path.lexists(f):
        return None
    if f.is_symlink() or not f.is_file():
        raise InputError(f"--out {out}: sweep.json is {describe(f)}, not a sweep's file: "
                         f"refusing to write into it")
    try:
        if f.stat().st_size > 64 << 20:
            raise ValueError("larger than 64 MB")
        record = loads_json(f.read_text())
        old = record["spec"]
        old_axes = [a["key"] for a in old["axis"]]
        old_sha = record.get("base_scene_sha256")  # absent in directories of older versions
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(f"--out {out}: its sweep.json is damaged ({type(e).__name__}: "
                         f"{bounded(escaped(e), 200)}): refusing to write into it") from None
    new = spec.model_dump(mode="json")
    diff = [k for k in _SAME_EXPERIMENT if old.get(k) != new.get(k)]
    if old_axes != [a.key for a in spec.axis]:
        diff.append("axis keys")
    if old_sha is not None and old_sha != scene_sha256:
        diff.append(f"the base scene ({spec.scene} has changed since: its rows would "
                    f"be stale)")
    if diff:
        raise InputError(f"--out {out}: holds the results of another sweep (its sweep.json "
                         f"differs in {', '.join(diff)}): refusing to mix them; choose "
                         f"another --out")
    return old_sha is not None


def _lost_row(point: dict, why: str) -> dict:
    return {"point_id": point["id"], **point["params"], **empty_metrics(point["n_peaks"]),
            "status": "lost", "error": why}


def run_sweep(spec: SweepSpec | str | Path, out: Path | None = None, workers: int = 1,
              scheduler: str | None = None, bags: bool = False, progress: bool | None = None,
              log=print) -> dict:
    """Run the spec's missing points into ``out``; write results.parquet; return a summary.

    workers: local processes (or, with scheduler='local', LocalCluster workers); scheduler:
    a Dask scheduler address ('tcp://host:8786'), 'local', or None for the local pool.
    Summary keys: out, points, done_before, ran, by_status, wall_s, points_per_s, results.
    """
    if not isinstance(spec, SweepSpec):
        spec_path = Path(spec)
        spec = load_spec(spec_path)
        out = default_out(spec_path) if out is None else out
    if out is None:
        raise ValueError("out is required when the spec is given as an object")
    from micro_osc_sim.errors import InputError
    from micro_osc_sim.limits import check_workers

    workers = check_workers("--workers", workers)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory (a sweep writes a "
                         f"directory of tables)")
    if out.is_dir() and any(out.iterdir()) and not (out / "sweep.json").is_file():
        raise InputError(f"--out {out}: a non-empty directory that is not a sweep's output "
                         f"(no sweep.json): refusing to write into it")
    base_label(spec)  # the base scene file read and checked (size, depth) before any write
    # A directory written before the hash was recorded keeps no hash (it is not blessed by a
    # resume): every later resume warns again.
    scene_sha = base_scene_sha256(spec)
    unrecorded = _refuse_other_spec(out, spec, scene_sha) is False
    if unrecorded:
        log(f"warning: {out}/sweep.json records no base scene hash (written by an older "
            f"version): if {spec.scene} has changed since, the rows it holds are stale")
    out.mkdir(parents=True, exist_ok=True)
    bag_dir = None
    if bags:
        why = recorder_available()
        if why is None:
            bag_dir = out / "bags"
            bag_dir.mkdir(exist_ok=True)
        else:
            log(f"warning: --bags: the recording module micro_osc_sim.record is not usable "
                f"({why}); running without bags")
    points = build_points(spec, None if bag_dir is None else str(bag_dir.resolve()))
    param_keys = [k for a in spec.axis for k in a.param_keys]
    cols = metric_columns(spec.metrics, spec.n_peaks)
    for p in points:  # a planar scene's steps are columns too (their outcomes)
        if p["scene"] is not None and p["scene"].get("plane"):
            cols += [step_column(st["name"]) for st in p["scene"]["plane"]["steps"]
                     if step_column(st["name"]) not in cols]
            if "rejected" not in cols:  # commands refused when applied (PlanarResult.row)
                cols.append("rejected")
    replace_own_text(out / "sweep.json", json.dumps(
        {"spec": spec.model_dump(mode="json"),
         **({} if unrecorded else {"base_scene_sha256": scene_sha}),
         "axes": param_keys, "points": len(points),
         "point_ids": [p["id"] for p in points]}, indent=1))
    saved = store.read_rows(out)
    todo = [p for p in points if p["id"] not in saved]
    sim_s = sum(p["scene"]["duration"] for p in todo if p["scene"] is not None)
    samples = sum(p["scene"]["duration"] * p["scene"]["laser"]["sample_rate"] for p in todo
                  if p["scene"] is not None)
    log(f"sweep: {len(points)} points, {len(points) - len(todo)} already done in {out}, "
        f"{len(todo)} to run " + _where(workers, scheduler)
        + f"; {sim_s:.4g} s simulated in all ({samples:.3g} laser samples)")
    lost: dict[str, dict] = {}
    ran = 0
    t0 = time.perf_counter()
    bar = _progress(len(todo), progress)
    # Invalid scenes need no worker: their row is their SceneError text.
    bad = [p for p in todo if p["scene"] is None]
    good = [p for p in todo if p["scene"] is not None]
    interrupted = False
    old_term = None
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, _sigterm_to_interrupt)
    try:
        for p in bad:
            store.write_row(out, run_point(p))
            if bar is not None:
                bar.update(1)
        if good:
            ex = make_executor(workers, scheduler)
            try:
                for p, row, failure in ex.run(run_point, good):
                    if failure is None:
                        store.write_row(out, row)
                        ran += 1
                    else:
                        lost[p["id"]] = _lost_row(p, failure)
                    if bar is not None:
                        bar.update(1)
            except BaseException:
                ex.abort()  # SIGINT/SIGTERM or an error: no worker outlives the sweep
                raise
            finally:
                ex.close()
    except KeyboardInterrupt:
        interrupted = True
        log("sweep: interrupted; finished points are saved, rerun to resume")
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    saved = store.read_rows(out)
    rows = [saved.get(p["id"]) or lost.get(p["id"]) for p in points]
    rows = [r for r in rows if r is not None]
    path = store.write_results(out, rows, param_keys, cols)
    by_status: dict[str, int] = {}
    for r in rows:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    summary = {"out": str(out), "points": len(points), "done_before": len(points) - len(todo),
               "ran": ran, "by_status": by_status, "wall_s": wall,
               "points_per_s": ran / wall if wall > 0 and ran else 0.0,
               "results": str(path), "interrupted": interrupted,
               "recording_failed": by_status.get("recording_error", 0)}
    log(f"sweep: ran {ran} points in {wall:.1f} s; table {path} has {len(rows)} rows ("
        + ", ".join(f"{n} {k}" for k, n in sorted(by_status.items())) + ")")
    for r in rows:
        if r["status"] not in ("ok",):
            lines = r["error"].splitlines() or [""]
            # A SceneError's first line is the long source label; its rules follow.
            first = "; ".join(x.strip(" -") for x in lines[1:]) if (
                r["status"] == "scene_error" and len(lines) > 1) else lines[0]
            log(f"  {r['point_id']} {r['status']}: "
                f"{', '.join(f'{k}={r.get(k)}' for k in param_keys)}: {first}")
    return summary
