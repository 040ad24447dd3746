"""The points of a sweep: parameter values, canonical overrides, a stable id, the validated scene.

A point's id is the first 16 hex digits of the SHA-256 of its canonical overrides (the base
scene, then every ``key=value`` in key order, values in one TOML spelling), so the same point
has the same id in every run of the spec, whatever the order of the axes or the worker count.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from micro_osc_sim.errors import InputError, SceneError
from micro_osc_sim.limits import check_run_size
from micro_osc_sim.outputs import OBJECT_STATE_RATE, advance_step
from micro_osc_sim.scene.load import builtin_names, load_scene, parse_override
from micro_osc_sim.sweep.spec import SweepSpec


def toml_value(v: Any) -> str:
    """One canonical TOML spelling of a scalar or list (floats by repr: exact round trip)."""
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        v = float(v)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as a scene value")


def base_label(spec: SweepSpec) -> str:
    """The base scene in the id: a built-in's name, or 'file:<sha256 of the file's text>'."""
    if spec.scene in builtin_names():
        return spec.scene
    from micro_osc_sim.scene.load import read_scene_source

    # Read (size-checked, parsed with bounded depth) once, before any point is built.
    text = read_scene_source(spec.scene)
    return "file:" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def base_scene_sha256(spec: SweepSpec) -> str:
    """SHA-256 of the base scene as loaded (every field, defaults included; its comments and
    layout do not count): recorded in sweep.json so a resume into a directory swept from
    another version of the scene is refused (a built-in's point ids carry only its name) and
    tables of different scene versions are not compared as the same members
    (``analysis.pick_and_place``)."""
    from micro_osc_sim.scene.load import load_scene

    scene = load_scene(spec.scene).model_dump(mode="python")
    return hashlib.sha256(repr(scene).encode("utf-8")).hexdigest()


def canonical_overrides(spec: SweepSpec, params: dict) -> list[str]:
    """Base overrides, the duration and the point's axis values, one per key, in key order."""
    kv: dict[str, str] = {}
    for item in spec.overrides:
        path, value = parse_override(item)
        kv[".".join(path)] = toml_value(value)
    if spec.duration is not None:
        kv["duration"] = toml_value(float(spec.duration))
    for k, v in params.items():
        kv[k] = toml_value(v)
    return [f"{k}={kv[k]}" for k in sorted(kv)]


def point_id(label: str, overrides: list[str]) -> str:
    """16 hex digits of SHA-256 over the base label and the canonical overrides."""
    text = json.dumps({"scene": label, "overrides": overrides}, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def axis_params(spec: SweepSpec) -> list[dict]:
    """The axis values of every point, in sweep order (grid: last axis fastest)."""
    def params(values) -> dict:
        out: dict = {}
        for a, v in zip(spec.axis, values, strict=True):
            out.update(a.point_params(v))
        return out

    if spec.mode == "grid":
        return [params(combo)
                for combo in itertools.product(*(a.grid_values() for a in spec.axis))]
    rng = np.random.default_rng(spec.seed)
    cols = []
    for a in spec.axis:
        if a.kind == "uniform":
            col = rng.uniform(a.uniform.low, a.uniform.high, spec.samples).tolist()
        elif a.kind == "loguniform":
            lo, hi = math.log(a.loguniform.low), math.log(a.loguniform.high)
            col = np.exp(rng.uniform(lo, hi, spec.samples)).tolist()
        else:
            vals = a.grid_values()
            col = [vals[i] for i in rng.integers(0, len(vals), spec.samples)]
        cols.append(col)
    return [params(row) for row in zip(*cols, strict=True)]


def first_approach_time(scene) -> float | None:
    """Time (s) of the scene's first scripted approach command, None if it has none."""
    return next((c.t for c in scene.commands if c.approach is not None), None)


def build_points(spec: SweepSpec, bag_dir: str | None = None) -> list[dict]:
    """Every point, its scene validated now: a bad one carries its SceneError text instead.

    A point is plain data (picklable, no file paths needed on a worker): id, params,
    overrides, scene (Scene.model_dump() or None), scene_error, t_approach (s), settle (s),
    n_peaks, bag (path or None).
    """
    label = base_label(spec)
    points = []
    seen: set[str] = set()
    for params in axis_params(spec):
        ovr = canonical_overrides(spec, params)
        pid = point_id(label, ovr)
        if pid in seen:  # a random draw repeated (e.g. from a short list): run it once
            continue
        seen.add(pid)
        p = {"id": pid, "params": params, "overrides": ovr, "scene": None, "scene_error": "",
             "t_approach": spec.approach_time, "settle": spec.settle, "n_peaks": spec.n_peaks,
             "bag": None}
        try:
            scene = load_scene(spec.scene, ovr)
            fs = scene.laser.sample_rate
            check_run_size(f"point {pid}", scene.duration, fs,
                           advance_step(fs, min(OBJECT_STATE_RATE, fs)))
        except (SceneError, InputError) as e:
            p["scene_error"] = str(e)
        else:
            p["scene"] = scene.model_dump(mode="python")
            if p["t_approach"] is None:
                t_app = first_approach_time(scene)
                p["t_approach"] = 0.0 if t_app is None else t_app
            if bag_dir is not None:
                p["bag"] = str(Path(bag_dir) / f"{pid}.mcap")
        points.append(p)
    return points
