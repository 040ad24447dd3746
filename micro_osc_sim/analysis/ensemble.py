"""Ensembles of the paper's runs and of the release scenes: findings with confidence intervals.

Impact dynamics are chaotic: a drive phase of 0.5 rad instead of 0 changes a single run's
fraction of time held by the substrate by a factor of three (issue 13). So every finding is a statistic over
an ensemble whose members differ only by the drive phase φ at t = 0 (equivalently, the phase at
which the fixed approach at 0.0121 s meets the oscillation), on a uniform grid over one period:
φ_k = 2π (k + ½)/N, k = 0 … N−1 (a stratified sample; the intervals below, which assume
independent draws, are then conservative).

Statistics (``mean_ci``, ``proportion_ci``): the mean with a 95 % Student-t interval for
continuous measures; for a proportion (release probability, fraction of members without a
lift-off) the Wilson score interval, which stays inside [0, 1] and is honest at 0 or N
successes.

Members run on the sweep machinery's executors (``sweep.executors``: process pool, or Dask
with ``--scheduler``). ``micro-osc-sim paper --ensemble N`` writes findings.md, findings.json
(``{"ensemble": N, "findings": {name: {"5": {"mean", "ci95", "n"}, ...}}}``, each finding in the
unit its name ends in), members.json (one row per member, SI: ``Finding.member_key``) and
distribution figures.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from micro_osc_sim.sweep.metrics import FREE_WINDOW  # s before the approach: the free window

T_APPROACH = 0.0121  # s, the paper's approach time (paper_*v and approach_*v scenes)
VOLTAGES = (5, 10, 20)
SETTLE = 0.001  # s after the approach skipped for the amplitude in contact (impact transient)
# Members run at the scene's solver defaults (rtol 1e-6, atol 3e-17 m): the converged settings
# of `micro-osc-sim bench convergence` (>= 31 of 32 release members as at rtol 1e-7), so
# integration error is below the spread of the ensemble; no member loosens them.
MEMBER_SOLVER: tuple[str, ...] = ()

class Finding(NamedTuple):
    """One finding of findings.json: its unit there, what it measures, the member row's key it
    summarises (SI: m, s; the key's suffix is its unit) and the scale from that to ``unit``."""

    unit: str
    description: str
    member_key: str
    scale: float


#: finding name -> Finding; the findings of findings.json (names end in the unit shown there).
#: Every amplitude here is the laser's (the signal the paper measures); the sweep metrics of
#: ``sweep.metrics`` are of y_b, the end-effector at x_c, and say so in their names.
FINDINGS: dict[str, Finding] = {
    "free_amplitude_laser_um": Finding(
        "µm", "1: laser half peak-to-peak over the 5 ms before the approach (the paper's "
        "measure, Fig. 9)", "free_amplitude_laser_m", 1e6),
    "free_amplitude_lockin_laser_um": Finding(
        "µm", "1: drive-frequency component of the laser, same window (the calibrated "
        "0.2 µm/5 V; the half peak-to-peak above also holds the start-up transient of the low "
        "modes)", "free_amplitude_lockin_laser_m", 1e6),
    "contact_amplitude_ratio": Finding(
        "-", "2: laser half peak-to-peak after the approach (+1 ms) over the free value",
        "contact_amplitude_ratio", 1.0),
    "low_mode_power_ratio": Finding(
        "-", "3: laser power below 0.8 f_drive over the power at f_drive, after the approach",
        "low_mode_power_ratio", 1.0),
    "period_change_us": Finding(
        "µs", "3: period of the strongest laser line in 0.5–2 f_drive after the approach minus "
        "before (spectral peak)", "period_change_s", 1e6),
    "held_by_substrate_fraction": Finding(
        "-", "5: fraction of time after the approach with the substrate holding the sphere "
        "(os bridge or contact: not FLYING)", "held_by_substrate_fraction", 1.0),
    "lift_offs": Finding(
        "-", "5: number of lift-offs from the substrate after the approach", "lift_offs", 1.0),
    "no_lift_off": Finding(
        "-", "5: fraction of members in which the sphere never leaves the substrate (a "
        "proportion)", "no_lift_off", 1.0),
    "max_compression_nm": Finding(
        "nm", "6: deepest indentation into the substrate after the approach",
        "max_compression_m", 1e9),
    "release_probability": Finding(
        "-", "approach_<V>v members whose outcome is 'released' (sphere held by the substrate, "
        "end-effector free) (a proportion)", "release_probability", 1.0),
}
PROPORTIONS = ("no_lift_off", "release_probability")


def member_phases(n: int) -> list[float]:
    """Drive phases (rad) of an n-member ensemble: 2π (k + ½)/n."""
    if n < 1:
        raise ValueError(f"ensemble size must be >= 1, got {n}")
    return [2 * math.pi * (k + 0.5) / n for k in range(n)]


def mean_ci(values, level: float = 0.95) -> dict:
    """{"mean", "ci95": [lo, hi], "n"} of the finite values: Student-t interval of the mean."""
    from scipy import stats

    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    n = len(x)
    if n == 0:
        return {"mean": math.nan, "ci95": [math.nan, math.nan], "n": 0}
    m = float(np.mean(x))
    if n == 1:
        return {"mean": m, "ci95": [math.nan, math.nan], "n": 1}
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * np.std(x, ddof=1) / math.sqrt(n))
    return {"mean": m, "ci95": [m - half, m + half], "n": n}


def law_outcomes(rows: list[dict], laws, volts, outcome_names) -> dict:
    """{law: {str(V): {outcome: proportion_ci, "failed": n}}} of the member rows of each law
    (``variant``) and voltage; a failed member counts in no proportion."""
    out: dict = {}
    for law in laws:
        out[law] = {}
        for v in volts:
            sel = [r for r in rows if r["variant"] == law and r["volts"] == v]
            ok = [r for r in sel if r.get("status") == "ok"]
            out[law][str(v)] = {o: proportion_ci(sum(r["outcome"] == o for r in ok), len(ok))
                                for o in outcome_names}
            out[law][str(v)]["failed"] = len(sel) - len(ok)
    return out


def check_agreement(rows: list[dict], laws, volts) -> dict:
    """{"law@V": {"members", "same_outcome"}}: the rerun members ("law@check") ending as the
    member of the same phase did (the convergence of a study's comparison)."""
    agree = {}
    for law in laws:
        for v in volts:
            ref = {r["phase"]: r.get("outcome") for r in rows
                   if r["variant"] == law and r["volts"] == v}
            fine = [r for r in rows if r["variant"] == law + "@check" and r["volts"] == v]
            agree[f"{law}@{v}"] = {"members": len(fine),
                                   "same_outcome": sum(r.get("outcome") == ref[r["phase"]]
                                                       for r in fine)}
    return agree


def proportion_text(st: dict) -> str:
    """A ``proportion_ci`` result as text: "mean [lo, hi]" to three decimals."""
    return f"{st['mean']:.3f} [{st['ci95'][0]:.3f}, {st['ci95'][1]:.3f}]"


def release_panel(ax, outcomes: dict, volts, colors: dict, scene_fmt: str, title: str) -> None:
    """Release probability (Wilson 95 %) per law and voltage on ``ax``: outcomes[law][str(V)]
    ["released"] as ``proportion_ci`` gives it, the laws side by side at each voltage, x labels
    ``scene_fmt.format(v)`` (the study modules' right-hand panel)."""
    import numpy as np

    laws = list(outcomes)
    width = 0.8 / len(laws)
    for i, law in enumerate(laws):
        xs = np.arange(len(volts)) + (i - (len(laws) - 1) / 2) * width
        st = [outcomes[law][str(v)]["released"] for v in volts]
        m = np.array([s["mean"] for s in st])
        lo = m - np.array([s["ci95"][0] for s in st])
        hi = np.array([s["ci95"][1] for s in st]) - m
        ax.errorbar(xs, m, yerr=[lo, hi], fmt="o", capsize=4, color=colors[law], label=law)
    ax.set_xticks(range(len(volts)), [scene_fmt.format(v) for v in volts])
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("release probability (Wilson 95 %)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)


def proportion_ci(k: int, n: int, level: float = 0.95) -> dict:
    """{"mean", "ci95": [lo, hi], "n"} of k successes in n: the Wilson score interval."""
    from scipy import stats

    if n == 0:
        return {"mean": math.nan, "ci95": [math.nan, math.nan], "n": 0}
    z = float(stats.norm.ppf(0.5 + level / 2))
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # At k = 0 (k = n) the lower (upper) bound is exactly 0 (1); computed, it misses by an ulp
    # and would leave the estimate outside its own interval.
    lo = 0.0 if k == 0 else max(0.0, mid - half)
    hi = 1.0 if k == n else min(1.0, mid + half)
    return {"mean": p, "ci95": [lo, hi], "n": n}


def paired_proportion_test(b: int, c: int) -> float:
    """Exact McNemar test of two paired proportions: the two-sided p-value of b members
    succeeding only under the first setting and c only under the second, if both settings
    have one success probability (then each discordant member is either kind with
    probability ½: b ~ Binomial(b + c, ½)). Concordant members carry no information on the
    difference. 1.0 when b + c = 0 (McNemar 1947; the exact form: Fagerland, Lydersen & Laake,
    BMC Med. Res. Methodol. 13:91, 2013)."""
    from scipy import stats

    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be >= 0, got b = {b}, c = {c}")
    if b + c == 0:
        return 1.0
    return float(stats.binomtest(min(b, c), b + c, 0.5).pvalue)


def substrate_member_metrics(s, events, t_from: float = T_APPROACH) -> dict:
    """What the substrate did after the interaction began (t > t_from, s: the approach, or 0
    for a sphere held from the start), from a member's Samples and events:
    ``held_by_substrate_fraction`` (fraction of the samples with the os interface holding the
    sphere, ``outcome.holds``; nan without a sample after t_from), ``lift_offs`` (number of os
    lift-off events) and ``no_lift_off`` (none of them). The keys of FINDINGS; a paper member's
    row and a release member's row both carry them."""
    from micro_osc_sim.outcome import holds

    after = s.t > t_from
    lifts = [e for e in events if e.kind == "lift_off" and e.t > t_from]
    return {"held_by_substrate_fraction":
            float(np.mean(holds(s.s_os[after]))) if np.any(after) else math.nan,
            "lift_offs": float(len(lifts)),
            "no_lift_off": not lifts}


def paper_member_metrics(s, events, omega: float) -> dict:
    """The member row of one paper_<V>v member from its Samples and events: the
    ``Finding.member_key`` values (SI units, in the key's suffix) and the two periods."""
    from micro_osc_sim.signals import (
        band_power,
        half_peak_to_peak,
        lockin_amplitude,
        peak_period,
    )

    f_d = omega / (2 * math.pi)
    pre = (s.t > T_APPROACH - FREE_WINDOW) & (s.t <= T_APPROACH)
    after = s.t > T_APPROACH
    post = s.t > T_APPROACH + SETTLE
    free = half_peak_to_peak(s.laser[pre])
    free_li = lockin_amplitude(s.t[pre], s.laser[pre], omega)
    cont = half_peak_to_peak(s.laser[post])
    low = band_power(s.t[post], s.laser[post], 20.0, 0.8 * f_d)
    drv = band_power(s.t[post], s.laser[post], 0.8 * f_d, 1.2 * f_d)
    per_pre = peak_period(s.t[pre], s.laser[pre], 0.5 * f_d, 2 * f_d)
    per_post = peak_period(s.t[post], s.laser[post], 0.5 * f_d, 2 * f_d)
    return {
        "free_amplitude_laser_m": free,
        "free_amplitude_lockin_laser_m": free_li,
        "contact_amplitude_ratio": cont / free if free > 0 else math.nan,
        "low_mode_power_ratio": low / drv if drv > 0 else math.nan,
        "period_change_s": per_post - per_pre,
        "period_before_s": per_pre,
        "period_after_s": per_post,
        **substrate_member_metrics(s, events),
        "max_compression_m": float(np.max(-s.g_os[after])),
    }


def run_member(item: dict) -> dict:
    """One ensemble member (picklable item: kind 'paper' or 'release', scene, overrides):
    the member's metrics (a paper member's ``paper_member_metrics``, a release member's
    ``substrate_member_metrics``; both the outcome), wall_s (s, perf_counter around the
    Simulator's run, after this process's warm-up), cpu_s (s, this process's CPU time over the
    same span, less disturbed by a shared machine's other jobs), or status/error. Never raises (a worker's
    failure is a row)."""
    from micro_osc_sim.scene.load import load_scene
    from micro_osc_sim.simulator import Simulator
    from micro_osc_sim.sweep.runner import ensure_warm

    row = {k: item[k] for k in ("kind", "volts", "phase", "variant")}
    try:
        ensure_warm()
        scene = load_scene(item["scene"], list(item["overrides"]))
        sim = Simulator(scene)
        t0, c0 = time.perf_counter(), time.process_time()
        s = sim.run()
        row["wall_s"] = time.perf_counter() - t0
        row["cpu_s"] = time.process_time() - c0
        if item["kind"] == "paper":
            row.update(paper_member_metrics(s, s.events, 2 * math.pi * scene.drive.frequency))
        else:
            # A held sphere interacts from t = 0; the approach scenes from the approach on.
            held = scene.sphere.initial_state == "held"
            row.update(substrate_member_metrics(s, s.events, 0.0 if held else T_APPROACH))
        row["outcome"] = sim.outcome()
        row["release_probability"] = row["outcome"] == "released"
        row["status"] = "ok"
    except Exception as e:  # noqa: BLE001 - reported per member, the ensemble goes on
        row.update(status="error", error=f"{type(e).__name__}: {e}")
    return row


# The built-in scene family of each member kind: "held" is the lab's held release
# (release_<V>v, Fig. 1 (g)->(i): the sphere starts held by the finger on the substrate), the
# members of ``micro-osc-sim release`` (analysis/release.py); "release" the paper's approach from
# above (approach_<V>v, Fig. 1 (h)->(i)), the members of analysis/release_squeeze.py.
SCENE_FAMILY = {"paper": "paper", "release": "approach", "held": "release"}


def ensemble_items(n: int, voltages=VOLTAGES, variants: dict | None = None,
                   kinds=("paper", "release"), extra=()) -> list[dict]:
    """The members: for each variant (name -> overrides), voltage, kind and phase (the scene
    ``SCENE_FAMILY[kind]_<V>v``)."""
    variants = variants or {"default": []}
    items = []
    for name, ovr in variants.items():
        for v in voltages:
            for kind in kinds:
                for ph in member_phases(n):
                    items.append({"kind": kind, "volts": v, "phase": ph, "variant": name,
                                  "scene": f"{SCENE_FAMILY[kind]}_{v}v",
                                  "overrides": [*MEMBER_SOLVER, *extra, *ovr,
                                                f"drive.phase={ph!r}"]})
    return items


def run_members(items: list[dict], workers: int = 2, scheduler: str | None = None,
                progress: bool = False) -> list[dict]:
    """Run every member on the sweep executors; rows in the order of ``items``."""
    from micro_osc_sim.sweep.executors import make_executor

    ex = make_executor(workers, scheduler)
    out: dict[int, dict] = {}
    keyed = [dict(it, _i=i) for i, it in enumerate(items)]
    try:
        for k, (it, res, err) in enumerate(ex.run(run_member, keyed), start=1):
            if err is not None:
                res = {kk: it[kk] for kk in ("kind", "volts", "phase", "variant")}
                res.update(status="error", error=err)
            out[it["_i"]] = res
            if progress and (k % 50 == 0 or k == len(items)):
                print(f"  {k}/{len(items)} members", flush=True)
    finally:
        ex.close()
    return [out[i] for i in range(len(items))]


def summarize(rows: list[dict], voltages=VOLTAGES, variant: str = "default") -> dict:
    """{finding: {"5": {"mean", "ci95", "n"}, ...}} in the units of FINDINGS (from the member
    rows' SI ``Finding.member_key`` values)."""
    res: dict[str, dict] = {}
    for name, f in FINDINGS.items():
        res[name] = {}
        for v in voltages:
            kind = "release" if name == "release_probability" else "paper"
            sel = [r for r in rows if r["variant"] == variant and r["volts"] == v
                   and r["kind"] == kind and r.get("status") == "ok"]
            if name in PROPORTIONS:
                res[name][str(v)] = proportion_ci(sum(bool(r[f.member_key]) for r in sel),
                                                  len(sel))
            else:
                res[name][str(v)] = mean_ci([r[f.member_key] * f.scale for r in sel])
    return res


def _fmt(st: dict, digits: int = 3) -> str:
    if st["n"] == 0 or not math.isfinite(st["mean"]):
        return "—"
    lo, hi = st["ci95"]
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return f"{st['mean']:.{digits}g}"
    return f"{st['mean']:.{digits}g} [{lo:.{digits}g}, {hi:.{digits}g}]"


def findings_markdown(summary: dict, n: int, voltages=VOLTAGES, command: str = "") -> str:
    """The findings table: mean [95 % CI] per voltage."""
    head = ("| finding | measure | " + " | ".join(f"{v} V" for v in voltages) + " |\n|---|---|"
            + "---|" * len(voltages) + "\n")
    lines = []
    for name, f in FINDINGS.items():
        cells = " | ".join(_fmt(summary[name][str(v)]) for v in voltages)
        lines.append(f"| `{name}` ({f.unit}) | {f.description} | {cells} |")
    return (f"Ensemble of {n} members per voltage (drive phase uniform over a period); mean "
            f"[95 % CI].{(' Produced by `' + command + '`.') if command else ''}\n\n"
            + head + "\n".join(lines) + "\n")


def plot_distributions(rows: list[dict], path: Path, voltages=VOLTAGES) -> Path:
    """Per finding, the members' values per voltage (strip + box): distributions, not runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in FINDINGS if n not in PROPORTIONS]
    fig, axes = plt.subplots(2, (len(names) + 1) // 2, figsize=(13, 6), dpi=100)
    rng = np.random.default_rng(0)  # jitter only
    for ax, name in zip(axes.flat, names, strict=False):
        unit, _, key, scale = FINDINGS[name]
        data = [[r[key] * scale for r in rows if r["volts"] == v and r["kind"] == "paper"
                 and r.get("status") == "ok" and r["variant"] == "default"
                 and math.isfinite(r[key])] for v in voltages]
        ax.boxplot(data, showfliers=False)
        for i, d in enumerate(data, start=1):
            ax.plot(i + rng.uniform(-0.15, 0.15, len(d)), d, ".", ms=3, alpha=0.6)
        ax.set_xticks(range(1, len(voltages) + 1), [f"{v} V" for v in voltages])
        ax.set_title(f"{name} ({unit})", fontsize=9)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    fig.suptitle("Ensemble distributions of the findings (one dot per member)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_json(path: Path, obj, indent: int | None = 1) -> None:
    """Strict JSON with inf/nan as the strings 'inf', '-inf', 'nan' and numpy scalars as Python
    numbers (``record.recorder.json_safe``, the project's one spelling; an infinite approach
    speed stays readable); indent None = compact (the per-member files)."""
    from micro_osc_sim.record.recorder import json_safe

    path.write_text(json.dumps(json_safe(obj), indent=indent, allow_nan=False,
                               separators=None if indent else (",", ":")) + "\n")
