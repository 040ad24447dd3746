"""The paper's three runs (5, 10, 20 V), figures like its Figs. 9 and 11, and its six findings.

``micro-osc-sim paper --out DIR`` writes DIR/paper_runs.json (every number below),
DIR/findings.md (the table), and PNGs: fig9_laser.png, fig11_sphere.png, spectra.png.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from micro_osc_sim.analysis.signals import (
    band_power,
    half_peak_to_peak,
    lockin_amplitude,
    mean_period,
    spectrum,
)
from micro_osc_sim.interfaces.states import CONTACT, FLYING
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator

T_APPROACH = 0.0121  # s, the paper's approach time
VOLTAGES = (5, 10, 20)
# The report reproduces the paper's numbers: a tolerance well under what the findings resolve
# (the scene default, 3e-2, is tuned for real-time runs) and the energy balance as a check.
PAPER_SOLVER = ("solver.rtol=1e-4", "solver.energy_balance=true")


def run_paper_scene(volts: int, duration: float, sample_rate: float, extra=()) -> dict:
    """Run paper_<V>v; return its samples, events, timings and energy report."""
    scene = load_scene(f"paper_{volts}v", [f"laser.sample_rate={sample_rate}",
                                           f"duration={duration}", *PAPER_SOLVER, *extra])
    sim = Simulator(scene)
    t0 = time.perf_counter()
    s = sim.run()
    wall = time.perf_counter() - t0
    return {"scene": scene, "sim": sim, "s": s, "wall": wall}


def findings(run: dict) -> dict:
    """Quantify PHYSICS.md §8's six findings for one run (SI units)."""
    s, sim = run["s"], run["sim"]
    om = 2 * math.pi * sim.scene.drive.frequency
    period = 2 * math.pi / om
    # 1. free amplitude: the end-effector at x_c over the 5 ms before the approach.
    pre = (s.t > T_APPROACH - 0.005) & (s.t <= T_APPROACH)
    post = s.t > T_APPROACH + 0.001
    y_b = s.y_b
    free_lockin = lockin_amplitude(s.t[pre], y_b[pre], om)
    free_hpp = half_peak_to_peak(y_b[pre])
    # 2. amplitude in contact (after the first millisecond of transient), relative to free.
    post_hpp = half_peak_to_peak(y_b[post])
    post_lockin = lockin_amplitude(s.t[post], y_b[post], om)
    # 3. lower modes and the period: power below mode 4 vs at the drive, before/after.
    f_d = om / (2 * math.pi)
    low_pre = band_power(s.t[pre], s.laser[pre], 20.0, 0.8 * f_d)
    low_post = band_power(s.t[post], s.laser[post], 20.0, 0.8 * f_d)
    drv_pre = band_power(s.t[pre], s.laser[pre], 0.8 * f_d, 1.2 * f_d)
    drv_post = band_power(s.t[post], s.laser[post], 0.8 * f_d, 1.2 * f_d)
    per_pre = mean_period(s.t[pre], s.laser[pre] - _moving_mean(s.laser[pre], s.t, period))
    per_post = mean_period(s.t[post], s.laser[post] - _moving_mean(s.laser[post], s.t, period))
    # 5. the sphere on the substrate.
    on_sub = s.s_os != FLYING
    lift = [e.t for e in sim.events if e.kind == "lift_off"]
    land = [e.t for e in sim.events if e.kind == "landing"]
    after = s.t >= T_APPROACH
    # 6. compression into the substrate, overall and while the end-effector touches it.
    comp = -s.g_os
    touching = (s.s_eo == CONTACT) & after
    contacts = [e for e in sim.events if e.kind == "interface" and e.detail.get("to") == "CONTACT"
                and e.detail.get("interface") == "eo"]
    return {
        "voltage_V": sim.scene.drive.amplitude,
        "free_amplitude_lockin_m": free_lockin,
        "free_amplitude_half_ptp_m": free_hpp,
        "contact_amplitude_half_ptp_m": post_hpp,
        "contact_amplitude_lockin_m": post_lockin,
        "contact_over_free": post_hpp / free_hpp,
        "low_mode_power_before_m2": low_pre,
        "low_mode_power_after_m2": low_post,
        "low_to_drive_power_before": low_pre / drv_pre,
        "low_to_drive_power_after": low_post / drv_post,
        "mean_period_before_s": per_pre,
        "mean_period_after_s": per_post,
        "drive_period_s": period,
        "fraction_on_substrate_after_approach": float(np.mean(on_sub[after])),
        "lift_off_times_s": lift,
        "landing_times_s": land,
        "max_sphere_height_above_substrate_m": float(np.max(s.g_os[after])),
        "end_on_substrate": bool(sim.s_os != FLYING),
        "end_attached_to_endeffector": bool(sim.s_eo != FLYING),
        "max_compression_m": float(np.max(comp[after])),
        "max_compression_during_eo_contact_m": float(np.max(comp[touching]))
        if touching.any() else float("nan"),
        "rest_compression_m": float(comp[0]),
        "eo_contacts": len(contacts),
        "mean_eo_closing_velocity_m_s": float(np.mean([e.detail["closing_velocity"]
                                                       for e in contacts])) if contacts
        else float("nan"),
        "wall_s": run["wall"],
        "real_time_factor": float(s.t[-1] / run["wall"]),
        "steps": int(sim.counters.steps),
        "energy_residual": float(sim.energy_report()["residual"]),
    }


def _moving_mean(y: np.ndarray, t: np.ndarray, window: float) -> np.ndarray:
    """Mean of y over a sliding window of one drive period (removes the low modes' drift)."""
    dt = float(t[1] - t[0])
    n = max(1, int(round(window / dt)))
    k = np.ones(n) / n
    return np.convolve(y, k, mode="same")


def plot_runs(runs: dict, out: Path) -> list[Path]:
    """Figures like the paper's Fig. 9 (end-effector/laser) and Fig. 11 (sphere)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 2.4 * len(runs)), sharex=True, dpi=110)
    for ax, (v, r) in zip(np.atleast_1d(axes), runs.items(), strict=True):
        s = r["s"]
        ax.plot(s.t * 1e3, s.laser * 1e6, lw=0.5)
        ax.axvline(T_APPROACH * 1e3, color="k", ls=":", lw=0.8)
        ax.set_ylabel("laser (µm)")
        ax.set_title(f"{v} V: laser displacement meter at x_L = x_c (relative)", fontsize=9)
    np.atleast_1d(axes)[-1].set_xlabel("time (ms)")
    fig.tight_layout()
    paths.append(out / "fig9_laser.png")
    fig.savefig(paths[-1])
    plt.close(fig)

    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 2.6 * len(runs)), sharex=True, dpi=110)
    for ax, (v, r) in zip(np.atleast_1d(axes), runs.items(), strict=True):
        s = r["s"]
        sel = s.t >= T_APPROACH - 2e-4
        # Sphere height: g_os (> 0 lifted off, < 0 pressed in), on a log-linear axis so the
        # nm-scale compression and the µm-scale lift-offs are both visible.
        ax.plot(s.t[sel] * 1e3, s.g_os[sel] * 1e9, lw=0.6,
                label="sphere above substrate g_os (< 0: pressed in)")
        ax.plot(s.t[sel] * 1e3, s.g_eo[sel] * 1e9, lw=0.6, alpha=0.7,
                label="gap end-effector/sphere g_eo")
        ax.set_yscale("symlog", linthresh=10.0)
        ax.set_ylabel("nm (symlog)")
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"{v} V: sphere motion (ground truth, not measurable on the bench)",
                     fontsize=9)
    np.atleast_1d(axes)[-1].set_xlabel("time (ms)")
    fig.tight_layout()
    paths.append(out / "fig11_sphere.png")
    fig.savefig(paths[-1])
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3.5), dpi=110)
    for v, r in runs.items():
        s = r["s"]
        for sel, ls, lab in ((s.t <= T_APPROACH, ":", "before"),
                             (s.t > T_APPROACH + 1e-3, "-", "after")):
            f, a = spectrum(s.t[sel], s.laser[sel])
            ax.semilogy(f / 1e3, a * 1e6, ls, lw=0.7, label=f"{v} V {lab} approach")
    ax.set_xlim(0, 15)
    ax.set_xlabel("frequency (kHz)")
    ax.set_ylabel("amplitude (µm)")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    paths.append(out / "spectra.png")
    fig.savefig(paths[-1])
    plt.close(fig)
    return paths


# The paper samples at 0.5 µs; released at g_os = 0 the capillary pull (≈8.8e-5 N on
# 9.5e-9 kg) gives the sphere ≈ a·Δt ≈ 4.6 mm/s by its first sample: the impact speed the
# paper's own method would have recorded on the substrate (m/s).
PAPER_SAMPLED_IMPACT_SPEED = 8.8e-5 / 9.5e-9 * 0.5e-6


def first_release(run: dict) -> dict:
    """Which contact opened first at the first release after the approach (times s, gaps m)."""
    sim = run["sim"]
    opens = {}
    for e in sim.events:
        if (e.kind == "interface" and e.t > T_APPROACH and e.detail["from"] == "CONTACT"
                and e.detail["interface"] not in opens):
            opens[e.detail["interface"]] = e.t
        if len(opens) == 2:
            break
    first = min(opens, key=opens.get) if opens else None
    return {"eo_opens_s": opens.get("eo"), "os_opens_s": opens.get("os"),
            "first_to_open": first}


def plot_release(run: dict, path: Path, span: float = 8e-5) -> Path:
    """Zoom on the first release: gaps, forces and states of both interfaces."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rel = first_release(run)
    t0 = min(t for t in (rel["eo_opens_s"], rel["os_opens_s"]) if t is not None)
    s = run["s"]
    sel = (s.t > t0 - span / 2) & (s.t < t0 + span / 2)
    fig, ax = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True, dpi=110)
    tt = s.t[sel] * 1e3
    ax[0].plot(tt, s.g_eo[sel] * 1e9, label="g_eo (end-effector/sphere)")
    ax[0].plot(tt, s.g_os[sel] * 1e9, label="g_os (sphere/substrate)")
    ax[0].set_ylim(-40, 20)
    ax[0].set_ylabel("gap (nm)")
    ax[0].legend(fontsize=7)
    ax[1].plot(tt, s.F_eo[sel] * 1e3, label="F_eo on the end-effector")
    ax[1].plot(tt, s.F_os[sel] * 1e3, label="F_os on the sphere")
    ax[1].set_ylabel("force (mN)")
    ax[1].legend(fontsize=7)
    ax[2].step(tt, s.s_eo[sel], label="eo state")
    ax[2].step(tt, s.s_os[sel] + 0.05, label="os state")
    ax[2].set_yticks([0, 1, 2], ["FLYING", "DIVING", "CONTACT"])
    ax[2].legend(fontsize=7)
    ax[2].set_xlabel("time (ms)")
    fig.suptitle(f"{run['scene'].drive.amplitude:g} V, first release: {rel['first_to_open']} "
                 f"opens first", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def findings_table(rows: list[dict]) -> str:
    """Markdown table of the six findings, one column per voltage."""
    def col(key, scale=1.0, fmt="{:.3g}"):
        return " | ".join(fmt.format(r[key] * scale) if isinstance(r[key], float) else str(r[key])
                          for r in rows)

    head = "| finding (PHYSICS.md §8) | measure | " + " | ".join(
        f"{r['voltage_V']:g} V" for r in rows) + " |\n|---|---|" + "---|" * len(rows) + "\n"
    lines = [
        ("1 free amplitude", "drive component of y_b, 5 ms before approach (µm)",
         col("free_amplitude_lockin_m", 1e6)),
        ("1 free amplitude", "half peak-to-peak, same window (µm)",
         col("free_amplitude_half_ptp_m", 1e6)),
        ("2 amplitude in contact", "half peak-to-peak of y_b after approach (µm)",
         col("contact_amplitude_half_ptp_m", 1e6)),
        ("2 amplitude in contact", "ratio to free", col("contact_over_free")),
        ("3 lower modes excited", "laser power < 0.8 f_drive / power at f_drive, before",
         col("low_to_drive_power_before")),
        ("3 lower modes excited", "the same after approach", col("low_to_drive_power_after")),
        ("3 period changes", "mean period before (µs)", col("mean_period_before_s", 1e6)),
        ("3 period changes", "mean period after (µs)", col("mean_period_after_s", 1e6)),
        ("4 trend with voltage", "see rows above", " | ".join("" for _ in rows)),
        ("5 sphere stays on substrate", "fraction of time after approach with os not FLYING",
         col("fraction_on_substrate_after_approach")),
        ("5 sphere stays on substrate", "lift-offs / landings",
         " | ".join(f"{len(r['lift_off_times_s'])} / {len(r['landing_times_s'])}" for r in rows)),
        ("5 sphere stays on substrate", "max height of the sphere above contact (nm)",
         col("max_sphere_height_above_substrate_m", 1e9)),
        ("6 compression", "at rest (nm)", col("rest_compression_m", 1e9)),
        ("6 compression", "max after approach (nm)", col("max_compression_m", 1e9)),
        ("6 compression", "max while the end-effector touches the sphere (nm)",
         col("max_compression_during_eo_contact_m", 1e9)),
        ("—", "end-effector contacts (count)", col("eo_contacts", fmt="{}")),
        ("—", "real-time factor of the run", col("real_time_factor")),
        ("—", "energy residual (fraction of input work)", col("energy_residual")),
    ]
    return head + "\n".join(f"| {a} | {b} | {c} |" for a, b, c in lines) + "\n"


def paper_report(out: Path, duration: float = 0.03, sample_rate: float = 1e6,
                 voltages=VOLTAGES, extra=()) -> dict:
    """Run the three scenes, write figures, JSON and the findings table into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    runs = {v: run_paper_scene(v, duration, sample_rate, extra) for v in voltages}
    rows = [findings(r) | first_release(r) for r in runs.values()]
    plot_runs(runs, out)
    plot_release(runs[voltages[0]], out / "release_zoom.png")
    # Sensitivity of finding 5 to the one thing the paper leaves open about the substrate
    # contact: the impact speed recorded when the sphere first touches it.
    sens = []
    for v in voltages:
        r = run_paper_scene(v, duration, 1e5, [*extra, "sphere.initial_impact_speed="
                                               f"{PAPER_SAMPLED_IMPACT_SPEED}"])
        f = findings(r)
        sens.append({"voltage_V": v, "initial_impact_speed_m_s": PAPER_SAMPLED_IMPACT_SPEED,
                     "fraction_on_substrate_after_approach":
                     f["fraction_on_substrate_after_approach"],
                     "lift_offs": len(f["lift_off_times_s"]), **first_release(r)})
    text = findings_table(rows)
    text += ("\n### First release after the approach\n\n| voltage | eo contact opens (ms) | "
             "os contact opens (ms) | first to open |\n|---|---|---|---|\n")
    for r in rows:
        text += (f"| {r['voltage_V']:g} V | {_ms(r['eo_opens_s'])} | {_ms(r['os_opens_s'])} | "
                 f"{r['first_to_open']} |\n")
    text += (f"\n### Sensitivity: substrate contact entered at "
             f"{PAPER_SAMPLED_IMPACT_SPEED * 1e3:.2f} mm/s (the paper's 0.5 µs sampling)\n\n"
             "| voltage | fraction of time on the substrate | lift-offs | first to open |\n"
             "|---|---|---|---|\n")
    for r in sens:
        text += (f"| {r['voltage_V']:g} V | {r['fraction_on_substrate_after_approach']:.3g} | "
                 f"{r['lift_offs']} | {r['first_to_open']} |\n")
    text += (f"\nProduced by `micro-osc-sim paper --out {out}` (duration {duration} s, laser "
             f"{sample_rate:g} Hz{', overrides ' + ' '.join(extra) if extra else ''}). Figures: "
             "fig9_laser.png, fig11_sphere.png, spectra.png, release_zoom.png.\n")
    (out / "findings.md").write_text(text)
    (out / "paper_runs.json").write_text(json.dumps(
        {"duration_s": duration, "sample_rate_hz": sample_rate, "overrides": list(extra),
         "runs": rows, "sensitivity_initial_impact_speed": sens}, indent=2))
    return {"rows": rows, "runs": runs, "sensitivity": sens}


def _ms(t):
    return "—" if t is None else f"{t * 1e3:.5f}"
