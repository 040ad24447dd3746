"""Command line: argument parsing only; every command calls into the library.

Every failure a user can cause ends with one line on stderr (``error: ...`` naming the flag
or file, the value and the rule) and a non-zero exit status, never a traceback: 2 for a
usage, scene or input-file mistake, 3 for a simulation that left the model's domain, 4 for a
recording that could not be written, 130 for an interrupt. Anything else is a bug: one
``internal error`` line (MICRO_OSC_SIM_DEBUG=1 shows the traceback), exit 1.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from micro_osc_sim.errors import InputError, OutputError, SceneError, SimulationError


class _Parser(argparse.ArgumentParser):
    """argparse with its mistakes on one line (no usage block): ``prog: error: message``."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_scene_args(p: argparse.ArgumentParser, positional: bool = True) -> None:
    if positional:
        p.add_argument("scene", nargs="?", default="paper_5v",
                       help="built-in scene name or TOML file (default: paper_5v)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE", help="override a scene value, e.g. drive.amplitude=10")


def cmd_modes(args) -> int:
    from micro_osc_sim.reports import modes_report
    from micro_osc_sim.scene.load import load_scene

    scene = load_scene(args.scene, args.overrides)
    rep = modes_report(scene)
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(f"scene {scene.name}: {rep['n_modes']} retained modes "
          f"(residual flexibility {'on' if rep['residual_flexibility'] else 'off'})")
    print(f"{'n':>3} {'omega (rad/s)':>15} {'f (Hz)':>12} {'zeta':>8}")
    for i, (w, f, z) in enumerate(zip(rep["omega_rad_s"], rep["frequency_hz"],
                                      rep["damping_ratio"], strict=True)):
        print(f"{i + 1:>3} {w:>15.2f} {f:>12.2f} {z:>8.4f}")
    for finger, dirs in rep.get("planar", {}).items():
        for direction, m in dirs.items():
            what = "vertical" if direction == "y" else "lateral"
            print(f"planar {finger} finger, {what} ({direction}): " + ", ".join(
                f"{f:.1f} Hz (zeta {z:.3g})" for f, z in zip(m["frequency_hz"],
                                                              m["damping_ratio"], strict=True)))
    src = "calibrated" if rep["k_mv_calibrated"] else "given"
    print(f"k_mv = {rep['k_mv']:.6e} N*m/V ({src}); free amplitude at x_c: "
          f"{rep['free_amplitude_m'] * 1e6:.4f} um at {rep['drive_voltage']} V, "
          f"{rep['drive_omega']:.1f} rad/s")
    return 0


def cmd_forces(args) -> int:
    from micro_osc_sim.forces import forces_command

    return forces_command(args.scene, args.overrides, args.interface, gaps=args.gaps,
                          as_json=args.json, plot=args.plot, force=args.force, rate=args.rate,
                          yscale=args.yscale)


def _add_forces_parser(sub) -> None:
    p = sub.add_parser("forces", help="force-distance curves of a contact pair, law by law, on "
                       "approach and retract (N, attractive positive; docs/forces.md)")
    _add_scene_args(p)
    p.add_argument("--interface", required=True, choices=("eo", "os"),
                   help="eo: end-effector-sphere, os: sphere-substrate")
    p.add_argument("--gaps", default=None, metavar="START:STOP:N",
                   help="N solid gaps from START to STOP, m (default -5e-9:2e-8:501; a "
                   "negative START needs the = form: --gaps=-5e-9:2e-8:501)")
    p.add_argument("--rate", type=float, default=0.0, metavar="M_PER_S",
                   help="gap speed, m/s: approach closes, retract opens at this speed, adding "
                   "the velocity-dependent laws (default 0: static curves)")
    p.add_argument("--json", action="store_true", help="machine-readable output (strict JSON)")
    p.add_argument("--plot", type=Path, default=None, metavar="PATH.png",
                   help="also write the curves as a PNG (never over an existing file)")
    p.add_argument("--force", action="store_true", help="replace an existing --plot file")
    p.add_argument("--yscale", choices=("linear", "symlog"), default="linear",
                   help="the plot's force axis (default linear)")
    p.set_defaults(func=cmd_forces)


def cmd_run(args) -> int:
    from micro_osc_sim.run import run_scene

    return run_scene(args.scene, args.overrides, duration=args.duration, out=args.out,
                     rerun=args.rerun, flush_interval=args.flush_interval,
                     flush_clock=args.flush_clock, samples_per_message=args.samples_per_message,
                     object_state_rate=args.object_state_rate, verbose=args.verbose,
                     force=args.force, record=not args.no_record,
                     allow_long=args.allow_long)


def cmd_pick_and_place(args) -> int:
    from micro_osc_sim.analysis.pick_and_place import report, table_arg

    conv = [table_arg(c) for c in (args.convergence or [])]
    pert = table_arg(args.perturbation) if args.perturbation is not None else None
    sweep_of = {"RESULTS": "sweeps/pick_and_place.toml",
                "--convergence": "sweeps/pick_and_place_convergence*.toml",
                "--perturbation": "sweeps/pick_and_place_roundoff.toml"}
    for flag, path in ([("RESULTS", args.results)] + [("--convergence", c) for c, _ in conv]
                       + ([("--perturbation", pert[0])] if pert else [])):
        if not path.is_file():
            raise InputError(f"{flag} {path}: no such file (run `micro-osc-sim sweep "
                             f"{sweep_of[flag]} --out DIR` first; its table is "
                             "DIR/results.parquet)")
    cmd = " ".join(["micro-osc-sim pick-and-place", str(args.results)]
                   + [f"--convergence {c}" for c in (args.convergence or [])]
                   + ([f"--perturbation {args.perturbation}"] if pert else [])
                   + [f"--out {args.out}"])
    try:
        report(args.results, args.out, conv or None, command=cmd, perturbation_results=pert)
    except (KeyError, ValueError) as e:
        # The messages of convergence() and perturbation() name their table.
        raise InputError(f"pick-and-place {args.results}: not a report its tables can give "
                         f"({type(e).__name__}: {e})") from None
    print(f"wrote {args.out}/pick_and_place.md, .json and .png")
    return 0


def cmd_play(args) -> int:
    from micro_osc_sim.record.play import play_bag

    return play_bag(args.bag, rate=args.rate, topics=args.topics, discovery_wait=args.delay,
                    ros_args=args.ros_args, wait_for=args.wait, wait_timeout=args.wait_timeout,
                    drain=args.drain)


def cmd_resim(args) -> int:
    from micro_osc_sim.record.resim import resim_bag

    return resim_bag(args.bag, atol=args.atol, rtol=args.rtol, as_json=args.json,
                     allow_long=args.allow_long)


def cmd_plot(args) -> int:
    from micro_osc_sim.record.plot import plot_bag

    for p in plot_bag(args.bag, args.out, force=args.force):
        print(f"wrote {p}")
    return 0


def _check_ensemble_args(args) -> None:
    """--ensemble (members, >= 2 for an interval) and --workers, as whole numbers, in place."""
    from micro_osc_sim import limits

    args.ensemble = limits.check_number("--ensemble", args.ensemble, "", ge=2, le=100000,
                                        integer=True)
    args.workers = limits.check_number("--workers", args.workers, "", ge=0, le=256, integer=True)


def cmd_release(args) -> int:
    from micro_osc_sim.analysis.release import MapTableError, release_report

    _check_ensemble_args(args)
    if args.map is not None and not args.map.is_file():
        raise InputError(f"--map {args.map}: no such file (run `micro-osc-sim sweep "
                         "sweeps/release_map.toml --out DIR` first; its table is "
                         "DIR/results.parquet)")
    if args.members is not None and not args.members.is_file():
        raise InputError(f"--members {args.members}: no such file (a release_members.json "
                         "written by an earlier `micro-osc-sim release`)")
    try:
        release_report(args.out, args.out.parent / "figures", args.out.parent / "release",
                       ensemble=args.ensemble, workers=args.workers, scheduler=args.scheduler,
                       map_path=args.map, members=args.members)
    except MapTableError as e:
        raise InputError(str(e)) from None
    print(f"wrote {args.out}")
    return 0


def cmd_paper(args) -> int:
    from micro_osc_sim.analysis.ensemble import findings_markdown
    from micro_osc_sim.analysis.paper import paper_report

    _check_ensemble_args(args)
    rep = paper_report(args.out, ensemble=args.ensemble, workers=args.workers,
                       scheduler=args.scheduler, extra=args.overrides)
    print(findings_markdown(rep["summary"], args.ensemble))
    print(f"wrote {args.out}/findings.md, findings.json, members.json, distributions.png, "
          "fig9_laser.png, fig11_sphere.png, spectra.png, release_zoom.png")
    return 0


def cmd_node(args) -> int:
    from micro_osc_sim.ros.node import run_node  # rclpy only for the ROS commands

    return run_node(args.scene, args.overrides, args.ros_args)


def _check_send(args) -> None:
    from micro_osc_sim import limits

    limits.check_number("--timeout", args.timeout, "s", gt=0.0, le=limits.MAX_WAIT)
    units = {"amplitude": "V", "frequency": "Hz", "phase": "rad", "x": "m", "y": "m", "z": "m",
             "speed": "m/s"}
    for name, unit in units.items():
        v = getattr(args, name, None)
        if v is not None:
            limits.check_number(f"--{name}", v, unit, allow_inf=name == "speed")


def cmd_send(args) -> int:
    _check_send(args)
    from micro_osc_sim.ros.send import send

    return send(args.kind, args, args.ros_args)


def cmd_bench(args) -> int:
    if args.cap is not None:
        from micro_osc_sim import limits

        limits.check_number("--cap", args.cap, "s", gt=0.0)
    scenes = [*args.scene_args, *(args.scenes or [])] or None
    if args.kind == "convergence":
        from micro_osc_sim.bench.convergence import main as convergence_main

        return convergence_main(scenes, args.out or Path("out/bench/convergence"),
                                members=32 if args.members is None else args.members,
                                rtols=args.rtols, workers=args.workers,
                                scheduler=args.scheduler, overrides=args.overrides,
                                force=args.force)
    if args.kind == "work-precision" and args.statistical:
        from micro_osc_sim.bench.work_precision_stat import main as wps_main

        return wps_main(scenes, args.out or Path("out/bench/work_precision_stat"),
                        members=args.members, quick=args.quick, cap=args.cap,
                        overrides=args.overrides, force=args.force)
    out = args.out or Path("out/bench")
    if args.kind == "work-precision":
        from micro_osc_sim.bench.work_precision import main as wp_main

        return wp_main(scenes, out, quick=args.quick, cap=args.cap)
    from micro_osc_sim.bench.rtf import main as rtf_main

    return rtf_main(out, quick=args.quick)


def _add_bench_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks: work-precision (error vs wall time per "
                       "integrator), rtf (real-time factor, compile and start-up times) or "
                       "convergence (release ensembles against the solver tolerance)")
    p.add_argument("kind", choices=("work-precision", "rtf", "convergence"))
    p.add_argument("scene_args", nargs="*", metavar="SCENE",
                   help="work-precision, convergence: scenes (like --scene; convergence "
                   "default: every built-in release_* scene)")
    p.add_argument("--scene", dest="scenes", action="append", default=None, metavar="S",
                   help="work-precision: scene (repeatable; default paper_20v and paper_5v)")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default out/bench; work-precision: DIR/<scene>/; "
                   "convergence: default out/bench/convergence, refused if not empty "
                   "without --force)")
    p.add_argument("--quick", action="store_true",
                   help="2 ms window and fewer settings (work-precision < 3 min)")
    p.add_argument("--cap", type=float, default=None, metavar="S",
                   help="work-precision: wall-time cap per run, s (default 120, quick 15; "
                   "--statistical: per member, default 120, quick 30)")
    p.add_argument("--statistical", action="store_true",
                   help="work-precision: per-member release-outcome agreement and the error "
                   "of the ensemble statistics against the tight reference, versus wall per "
                   "member (default scene release_5v; out/bench/work_precision_stat)")
    p.add_argument("--members", type=float, default=None, metavar="N",
                   help="convergence, work-precision --statistical: members per ensemble, "
                   "drive phases 2π(k + ½)/N (default 32, --quick 8; >= 2)")
    p.add_argument("--rtols", default=None, metavar="LIST",
                   help="convergence: the rtol ladder, comma-separated, each in (0, 1) "
                   "(default 3e-2,1e-2,1e-3,1e-4,1e-5,1e-6; atol scaled with rtol; the tight "
                   "run rtol 1e-7, atol 1e-14 m is always added)")
    p.add_argument("--workers", type=float, default=2, metavar="N",
                   help="convergence: worker processes (default 2; 0 = in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="convergence: Dask scheduler address (else a process pool)")
    p.add_argument("--force", action="store_true",
                   help="convergence, work-precision --statistical: write into a non-empty "
                   "--out")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="convergence, work-precision --statistical: override a scene value in "
                   "every member, before the "
                   "setting's solver keys and drive phase (e.g. duration=0.02; a candidate "
                   "default: solver.rtol=1e-3)")
    p.set_defaults(func=cmd_bench)


def _add_send_parser(sub) -> None:
    p = sub.add_parser("send", help="publish one command to a running node and exit "
                       "(like `ros2 topic pub --once`); accepts --ros-args")
    kinds = p.add_subparsers(dest="kind", required=True)
    d = kinds.add_parser("drive", help="drive_voltage: amplitude V, frequency Hz, phase rad")
    d.add_argument("--amplitude", type=float, default=None, metavar="V",
                   help="voltage amplitude, V")
    d.add_argument("--frequency", type=float, default=None, metavar="HZ", help="frequency, Hz")
    d.add_argument("--phase", type=float, default=0.0, metavar="RAD", help="phase, rad")
    d.add_argument("--off", action="store_true", help="drive off (the other values are ignored)")
    a = kinds.add_parser("approach", help="stage/approach: move the stage (m, m/s)")
    for axis in "xyz":
        a.add_argument(f"--{axis}", type=float, default=None, metavar="M",
                       help=f"target {axis}, m (omitted: stays; with --relative: 0)")
    a.add_argument("--speed", type=float, default=float("inf"), metavar="M_PER_S",
                   help="largest stage speed, m/s (default inf = instantaneous reposition)")
    a.add_argument("--relative", action="store_true", help="target is a displacement")
    st = kinds.add_parser("stop", help="stage/stop: brake at the acceleration limit and hold")
    for q in (d, a, st):
        q.add_argument("--timeout", type=float, default=10.0, metavar="S",
                       help="wall seconds to wait for a subscriber, the acknowledgement and "
                       "the node's command status")
        q.add_argument("--no-wait", action="store_true",
                       help="do not wait for the node's command status (exit once delivered)")
    p.set_defaults(func=cmd_send)


def cmd_sweep(args) -> int:
    from micro_osc_sim.sweep.driver import run_sweep

    summary = run_sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                        bags=args.bags)
    if summary["interrupted"]:
        return 130
    if summary.get("recording_failed"):
        print(f"error: {summary['recording_failed']} point bag(s) could not be written (status "
              f"recording_error in {summary['results']})", file=sys.stderr)
        return 4
    return 0


def cmd_sweep_plot(args) -> int:
    from micro_osc_sim.sweep.plot import plot_sweep

    for p in plot_sweep(args.dir, args.out, args.prefix, force=args.force):
        print(f"wrote {p}")
    return 0


def _add_sweep_parsers(sub) -> None:
    from micro_osc_sim.limits import default_workers

    p = sub.add_parser("sweep", help="run a parameter sweep spec (TOML) into DIR/results.parquet "
                       "(resumable; docs/sweeps.md)")
    p.add_argument("spec", type=Path, help="sweep spec TOML file")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default out/sweeps/<spec name>)")
    p.add_argument("--workers", type=int, default=default_workers(), metavar="N",
                   help="local worker processes (default: CPU count; 0: in this process); "
                   "with --scheduler local: LocalCluster workers")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="run on the Dask cluster at ADDR (tcp://host:8786), or 'local' for a "
                   "LocalCluster of --workers processes")
    p.add_argument("--bags", action="store_true", help="also record DIR/bags/<point id>.mcap")
    p.set_defaults(func=cmd_sweep)
    p = sub.add_parser("sweep-plot", help="PNG curves/maps of a sweep's results.parquet")
    p.add_argument("dir", type=Path, help="sweep output directory")
    p.add_argument("--out", type=Path, default=None, help="PNG directory (default: DIR)")
    p.add_argument("--prefix", default=None, help="PNG name prefix (default sweep_<DIR name>)")
    p.add_argument("--force", action="store_true",
                   help="replace existing PNGs (default: refuse; never through a symlink)")
    p.set_defaults(func=cmd_sweep_plot)


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="micro-osc-sim",
        description="Lab twin of an oscillating micro end-effector (Watanabe & Jiang): run scenes, "
        "the ROS 2 node, recordings, benchmarks and sweeps. SI units; docs/ has the details.")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scene headless and record its outputs")
    _add_scene_args(p)
    p.add_argument("--duration", type=float, default=None, help="simulated time, s")
    p.add_argument("--out", type=Path, default=None,
                   help="bag path (.mcap; a .png beside it); default bags/<scene>_<UTC>.mcap")
    p.add_argument("--rerun", default="off", metavar="off|save:PATH.rrd|spawn|connect[:ADDR]",
                   help="also stream to rerun (default off)")
    p.add_argument("--flush-interval", type=float, default=1.0, metavar="S",
                   help="write a complete chunk at least this often (s, default 1): bounds what "
                   "a crash can lose")
    p.add_argument("--flush-clock", choices=("wall", "sim"), default="wall",
                   help="clock of --flush-interval: wall time (default) or simulation time")
    p.add_argument("--samples-per-message", type=int, default=100, metavar="N",
                   help="laser samples per LaserDisplacement message (default 100)")
    p.add_argument("--object-state-rate", type=float, default=None, metavar="HZ",
                   help="rate of object/state, stage/state and /clock (default 1000 Hz, or "
                   "laser.sample_rate if lower)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --out bag, its PNG and a --rerun save: file "
                   "(default: refuse)")
    p.add_argument("--allow-long", action="store_true",
                   help="run past the size limits (1e7 laser samples, 1e6 advance steps; "
                   "docs/reliability.md)")
    p.add_argument("--no-record", action="store_true",
                   help="write no bag and no PNG: the same run (same stepping and messages), "
                   "to compare its wall time with a recorded one")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="print a line to stderr at every bag flush")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("play", help="republish a bag on its topics with its timing (rclpy)")
    p.add_argument("bag", type=Path)
    p.add_argument("--rate", type=float, default=1.0,
                   help="playback rate (default 1 = as recorded)")
    p.add_argument("--topics", nargs="*", default=None, help="only these topics")
    p.add_argument("--delay", type=float, default=1.0, metavar="S",
                   help="wall time to wait at most before the first message for every topic "
                   "to have a subscriber, for DDS discovery (default 1 s)")
    p.add_argument("--wait", nargs="+", default=None, metavar="TOPIC",
                   help="before the first message, wait until each of these topics has a "
                   "matched subscriber (instead of --delay)")
    p.add_argument("--wait-timeout", type=float, default=60.0, metavar="S",
                   help="how long --wait waits at most, s (default 60; then exit 1)")
    p.add_argument("--drain", type=float, default=30.0, metavar="S",
                   help="at the end, wait at most S s for every subscriber to acknowledge "
                   "every message (default 30)")
    p.epilog = ("ROS arguments follow --ros-args, e.g. remap a topic: "
                "play BAG --ros-args -r /laser/displacement:=/lab/laser, or a namespace: "
                "-r __ns:=/lab (docs/recording.md)")
    p.set_defaults(func=cmd_play)
    p = sub.add_parser("resim", help="re-simulate a bag's commands; compare with its outputs")
    p.add_argument("bag", type=Path)
    p.add_argument("--atol", type=float, default=0.0,
                   help="absolute tolerance per numeric field (SI units; default 0 = exact)")
    p.add_argument("--rtol", type=float, default=0.0,
                   help="relative tolerance per numeric field (default 0 = exact)")
    p.add_argument("--json", action="store_true", help="machine-readable report (strict JSON)")
    p.add_argument("--allow-long", action="store_true",
                   help="re-simulate past the size limits (docs/reliability.md)")
    p.set_defaults(func=cmd_resim)
    p = sub.add_parser("plot", help="PNG figures like the paper's Figs. 9 and 11 from a bag")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: beside the bag)")
    p.add_argument("--force", action="store_true",
                   help="replace existing PNGs (default: refuse; never through a symlink)")
    p.set_defaults(func=cmd_plot)
    p = sub.add_parser("modes", help="natural frequencies, damping ratios and k_mv of a scene")
    _add_scene_args(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("paper", help="the paper's 5/10/20 V runs as ensembles: findings with "
                       "confidence intervals, figures")
    p.add_argument("--out", type=Path, default=Path("docs/paper"), help="output directory")
    p.add_argument("--ensemble", type=float, default=64,
                   help="members per voltage (drive phase uniform over a period; default 64)")
    p.add_argument("--workers", type=float, default=2, help="worker processes (0 = inline)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (else a pool)")
    _add_scene_args(p, positional=False)
    p.set_defaults(func=cmd_paper)
    p = sub.add_parser("pick-and-place", help="each step's success probability in the pick "
                       "and place of Fig. 1 against voltage and surface asymmetry, from "
                       "`sweep sweeps/pick_and_place.toml` (docs/pick_and_place.md)")
    p.add_argument("results", type=Path, help="the sweep's results.parquet")
    p.add_argument("--convergence", action="append", default=None,
                   metavar="PATH[:STEP,...]",
                   help="results.parquet of `sweep sweeps/pick_and_place_convergence*.toml` "
                        "(repeat for several tables; each rtol is compared with the tightest); "
                        ":STEP,... compares only those steps (a table swept from another "
                        "version of the scene, comparable up to them)")
    p.add_argument("--perturbation", default=None, metavar="PATH[:STEP,...]",
                   help="results.parquet of `sweep sweeps/pick_and_place_roundoff.toml`: "
                        "members with their drive phase moved by tiny offsets (phases spanning "
                        "at most 1e-6 rad are one member); is each member's outcome robust to "
                        "them; :STEP,... as for --convergence")
    p.add_argument("--out", type=Path, default=Path("docs/pick_and_place"),
                   help="directory for pick_and_place.{md,json,png}")
    p.set_defaults(func=cmd_pick_and_place)
    p = sub.add_parser("release", help="the held release (release_<V>v): outcomes, "
                       "sensitivity to every modelling choice, the roughness study, the map "
                       "over surface asymmetry x voltage x RH (docs/release.md)")
    p.add_argument("--out", type=Path, default=Path("docs/release.md"), help="report file")
    p.add_argument("--ensemble", type=float, default=32,
                   help="members (drive phases) per driven case (default 32; 0 V: one run)")
    p.add_argument("--workers", type=float, default=2, help="worker processes (0 = inline)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (else a pool)")
    p.add_argument("--map", type=Path, default=None,
                   help="results.parquet of `sweep sweeps/release_map.toml` to include (the "
                   "map: per cell k/n with Wilson 95 %%, lowest voltage with >= 0.9)")
    p.add_argument("--members", type=Path, default=None,
                   help="re-render from an earlier run's release/release_members.json "
                   "instead of running the members again")
    p.set_defaults(func=cmd_release)
    p = sub.add_parser("node", help="run the ROS 2 node (options after --ros-args go to ROS)")
    p.add_argument("--scene", default="lab",
                   help="built-in scene name or TOML file (default: lab, the controller bench: "
                   "nothing moves until a command arrives)")
    _add_scene_args(p, positional=False)
    p.set_defaults(func=cmd_node)
    _add_forces_parser(sub)
    _add_send_parser(sub)
    _add_bench_parser(sub)
    _add_sweep_parsers(sub)
    return ap


def _one_line(e: BaseException) -> str:
    """An exception's message on one line (a SceneError's rules joined with '; '), control
    characters escaped (a name from a file never forges a line), at most MAX_LINE chars."""
    from micro_osc_sim.errors import bounded, escaped

    if isinstance(e, SceneError):
        rules = [" ".join(escaped(p).split()) for p in e.problems]
        if len(rules) > 12:
            rules = rules[:10] + [f"... and {len(rules) - 10} more"]
        head = " ".join(escaped(bounded(str(e).partition(":\n")[0], 600)).split())
        return bounded(f"{head}: {'; '.join(rules)}" if rules else head)
    return bounded(" ".join(escaped(str(e)).split()))


def _os_error_line(e: OSError) -> str:
    where = f"{e.filename}: " if e.filename else ""
    return f"{where}{e.strerror or e}"


def _survive_any_encoding() -> None:
    """stdout/stderr escape what their encoding cannot show (PYTHONIOENCODING=ascii and a
    non-ASCII scene name): a backslash escape, never a UnicodeEncodeError."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="backslashreplace")
        except (AttributeError, ValueError, OSError):
            pass  # not a text stream of the interpreter (a test's capture): left as it is


# The commands that join a DDS domain (ROS_DOMAIN_ID is checked before they start).
_ROS_COMMANDS = (cmd_node, cmd_send, cmd_play)


def main(argv: list[str] | None = None) -> int:
    _survive_any_encoding()
    argv = list(sys.argv[1:] if argv is None else argv)
    # Everything from --ros-args on belongs to ROS (node, send, play), not to argparse.
    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    args = build_parser().parse_args(argv[:cut])
    args.ros_args = argv[cut:]
    try:
        if args.ros_args or getattr(args, "func", None) in _ROS_COMMANDS:
            from micro_osc_sim.ros.dds import env_domain_id

            env_domain_id()  # a bad ROS_DOMAIN_ID: our one error line, not Fast DDS's
        return args.func(args)
    except SceneError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    except OutputError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 4
    except InputError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    except SimulationError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as e:
        print(f"error: {_os_error_line(e)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("error: out of memory (use a shorter --duration or a smaller sweep)",
              file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 - the last guard: a bug, but no traceback
        name = type(e).__name__
        if name == "RCLError" or (name.startswith("Invalid") and "Parameter" in name) or \
                name == "ParameterAlreadyDeclaredException":
            # rcl's own refusals: malformed --ros-args, parameter overrides of a wrong type.
            print(f"error: ROS 2: {_one_line(e)}", file=sys.stderr)
            return 2
        if os.environ.get("MICRO_OSC_SIM_DEBUG"):
            raise
        print(f"internal error: {type(e).__name__}: {_one_line(e)} (a bug: please report it; "
              f"MICRO_OSC_SIM_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
