"""`micro-osc-sim run`: run a scene headless, record an MCAP bag and a PNG, print a summary.

The bag has the node's topics and schemas (micro_osc_sim.record); the scene's scripted drive
and approach commands are written on /drive_voltage and /stage/approach at their sim times.
Default output: bags/<scene>_<UTC time>.mcap, with <same name>.png (laser signal) beside it
(the scene name is reduced to a safe file name: the bag stays in bags/). An existing bag is
never overwritten without ``force`` (``--force``); every flag is checked first
(``micro_osc_sim.limits``). SIGINT/SIGTERM end the run early with a finished bag; a recording
that fails exits 4 and says what is on disk.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from micro_osc_sim import limits
from micro_osc_sim.errors import InputError, escaped
from micro_osc_sim.files import publish, refuse, savefig, temp_beside, write_bytes_new
from micro_osc_sim.outputs import OBJECT_STATE_RATE, SAMPLES_PER_MESSAGE, advance_step
from micro_osc_sim.scene.load import load_scene

RECORDING_FAILED = 4  # exit status of a run whose bag could not be written


def plot_laser(t: np.ndarray, laser: np.ndarray, path: Path, title: str,
               force: bool = False) -> None:
    """PNG of the laser displacement (µm) against time (ms); t in s, laser in m. Written as a
    new file (``files.savefig``: never over an existing file or through a symlink unless
    ``force``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.5), dpi=110)
    ax.plot(t * 1e3, laser * 1e6, lw=0.6)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("laser displacement (µm)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    try:
        savefig(fig, path, force=force)
    finally:
        plt.close(fig)


def safe_file_stem(name: str, default: str = "scene") -> str:
    """``name`` as one safe file-name part: letters, digits, '.', '_', '-' only (every other
    character, path separators included, becomes '_'), no leading '.', at most 100 chars."""
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", str(name)).lstrip(".")[:100]
    return stem or default


def default_bag_path(scene_name: str) -> Path:
    """bags/<scene>_<YYYYmmddTHHMMSSZ>.mcap (UTC), the scene name made a safe file name; a
    name already taken (two runs in one second) gets _2, _3, ... (the default never refuses)."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    base = f"{safe_file_stem(scene_name)}_{stamp}"
    p = Path("bags") / f"{base}.mcap"
    n = 1
    while os.path.lexists(p) or os.path.lexists(p.with_name(p.name + ".partial")):
        n += 1
        p = Path("bags") / f"{base}_{n}.mcap"
    return p


def script_warnings(scene, duration: float) -> list[str]:
    """One line per scripted command that cannot act as written: after the end of the run
    (never applied), or an approach whose target (relative ones: from the previous scripted
    target) lies outside the stage travel (rejected when it falls due)."""
    out = []
    pos = list(scene.stage.position)
    lo, hi = scene.stage.travel_min, scene.stage.travel_max
    for i, c in enumerate(scene.commands):
        if c.t > duration:
            out.append(f"commands[{i}] at t = {c.t:g} s is after the end of the run "
                       f"({duration:g} s): never applied")
        a = c.approach
        if a is None:
            continue
        tgt = list(pos)
        for k, name in enumerate("xyz"):
            v = getattr(a, name)
            if v is not None:
                tgt[k] = pos[k] + v if a.relative else v
        bad = [f"{name} = {tgt[k]:g} m outside [{lo[k]:g}, {hi[k]:g}] m"
               for k, name in enumerate("xyz") if not lo[k] <= tgt[k] <= hi[k]]
        if bad:
            out.append(f"commands[{i}].approach at t = {c.t:g} s: target {', '.join(bad)} "
                       f"(stage travel): it will be rejected")
        else:
            pos = tgt
    return out


class _Progress:
    """tqdm bar over simulated time with the real-time factor; off when stdout is no TTY."""

    def __init__(self, total: float, enabled: bool | None = None):
        enabled = sys.stdout.isatty() if enabled is None else enabled
        self.bar = None
        if enabled:
            from tqdm import tqdm

            # delay: short runs never show a bar.
            self.bar = tqdm(total=total, unit="s", unit_scale=False, delay=1.0, leave=False,
                            bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} s sim "
                                       "[{elapsed}<{remaining}{postfix}]")
        self._last = 0.0

    def update(self, t: float, wall: float) -> None:
        if self.bar is None:
            return
        self.bar.update(t - self._last)
        self._last = t
        if wall > 0:
            self.bar.set_postfix_str(f"RTF {t / wall:.3g}", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _write_png(res, png: Path, name: str, force: bool) -> tuple[str, str | None]:
    """The laser PNG beside the bag: (what was written, in words; the error line or None)."""
    try:
        png.parent.mkdir(parents=True, exist_ok=True)
        plot_laser(res.t, res.laser, png, f"{name}: laser displacement", force=force)
    except InputError as e:  # OutputError (a write failure) or a file that appeared
        print(f"warning: {e}", file=sys.stderr)
        return f"no PNG ({e})", str(e)
    return str(png), None


class _Signals:
    """SIGINT and SIGTERM as KeyboardInterrupt while the simulation runs, raised only at a
    chunk boundary (``check``, between the recorder's writes: a signal raised inside a write
    left a half-written chunk in a bag that was then closed as finished); while the bag is
    being closed (``hold``) a signal is only noted, so the bag is always finished."""

    def __init__(self):
        self.held = False
        self.deferred = False
        self.got: int | None = None
        self._old = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, frame):
        self.got = signum
        if not self.held and not self.deferred:
            raise KeyboardInterrupt

    def defer(self) -> None:
        """From here on a signal is raised at the next ``check``, not where it arrives."""
        self.deferred = True

    def check(self) -> None:
        """Raise the noted signal as KeyboardInterrupt (a safe point: no write in progress)."""
        if self.got is not None and not self.held:
            raise KeyboardInterrupt

    def hold(self) -> None:
        self.held = True

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        return False


def _recording_line(record: bool, sink: float, wall: float, t_open: float,
                    t_close: float) -> str:
    """The summary line with the cost of recording (s): in the loop (encoding and writing the
    messages, part of the wall time) and outside it (opening; closing: summary, fsync)."""
    if not record:
        return (f"recording       off (--no-record; messages converted and dropped: "
                f"{sink:.3f} s of the wall time)")
    share = f" ({100 * sink / wall:.1f} %)" if wall > 0 else ""
    return (f"recording       {sink:.3f} s of the wall time{share}; + {t_open:.3f} s open, "
            f"{t_close:.3f} s close")


def stepping_metadata(scene, duration: float, samples_per_message: int,
                      object_state_rate: float) -> dict:
    """The metadata keys of a ``run`` bag that say how it was stepped (resim steps alike;
    docs/recording.md "Metadata"): duration, samples per laser message, object-state rate,
    the advance grid (step s, whole ns) and the scene's script on the command topics."""
    return {"duration_s": repr(float(duration)), "samples_per_message": samples_per_message,
            "object_state_rate_hz": repr(float(object_state_rate)),
            "advance_step_s": repr(advance_step(scene.laser.sample_rate, object_state_rate)),
            "advance_grid": "ns", "scripted_commands": "on_topics"}


def run_scene(source: str, overrides: list[str], duration: float | None = None,
              out: Path | None = None, rerun: str = "off", flush_interval: float = 1.0,
              flush_clock: str = "wall", samples_per_message: int = SAMPLES_PER_MESSAGE,
              object_state_rate: float | None = None, progress: bool | None = None,
              verbose: bool = False, force: bool = False, record: bool = True,
              allow_long: bool = False) -> int:
    """Run, record ``out`` (.mcap) and ``out`` with .png, print the summary; exit code.

    record False (``--no-record``): the same run (same stepping, same messages converted)
    with the messages dropped and nothing written, so its wall time is the recorded run's
    minus the cost of recording.

    duration (s) overrides the scene's; flush_interval (s, of ``flush_clock`` 'wall'|'sim')
    bounds what a crash can lose; rerun: off | save:PATH.rrd | spawn | connect[:ADDR];
    object_state_rate None: 1000 Hz, or laser.sample_rate if lower; force: replace an
    existing ``out`` (and its PNG, the rerun file); allow_long: run past the size limits
    (``limits.check_run_size``). InputError (before anything runs) for a value outside its
    limits. The bag, its PNG and a rerun file are each written to a temporary name and
    renamed: never over a file this run did not create, never through a symlink.
    """
    from micro_osc_sim.record.msgdefs import RUN_TOPICS
    from micro_osc_sim.record.recorder import (
        BagRecorder,
        NullRecorder,
        partial_path,
        recording_metadata,
        refuse_existing,
    )
    from micro_osc_sim.record.rerun_log import RerunLogger, parse_mode
    from micro_osc_sim.session import scripted_commands, simulate
    from micro_osc_sim.warmup import compile_all

    scene = load_scene(source, overrides)
    fs = scene.laser.sample_rate
    T = limits.check_duration("duration (scene)" if duration is None else "--duration",
                              scene.duration if duration is None else duration, fs)
    if scene.plane is not None:  # the pick and place of Fig. 1: the planar model
        if record and out is None:
            out = default_bag_path(scene.name).with_suffix(".json")
        return run_planar_cli(scene, T, out, force, record, rerun=str(rerun))
    samples_per_message = limits.check_number(
        "--samples-per-message", samples_per_message, integer=True, ge=1,
        le=limits.MAX_SAMPLES_PER_MESSAGE)
    object_state_rate = limits.check_object_state_rate("--object-state-rate",
                                                       object_state_rate, fs, OBJECT_STATE_RATE)
    flush_interval = limits.check_number("--flush-interval", flush_interval, "s", ge=0.0,
                                         le=limits.MAX_FLUSH_INTERVAL)
    if flush_clock not in ("wall", "sim"):
        raise InputError(f"--flush-clock = {flush_clock!r}: must be 'wall' or 'sim'")
    try:
        rr_mode, rr_arg = parse_mode(str(rerun))
    except ValueError as e:
        raise InputError(str(e)) from None
    if not record and (out is not None or force):
        raise InputError("--no-record writes no bag: it cannot be combined with "
                         f"{'--out' if out is not None else '--force'}")
    limits.check_run_size(f"scene {escaped(scene.name)}", T, fs,
                          advance_step(fs, object_state_rate), allow_long)
    png = None
    if record:
        out = default_bag_path(scene.name) if out is None else Path(out)
        if out.is_dir():
            raise InputError(f"--out {out}: is a directory; give the bag's file name (.mcap)")
        png = out.with_suffix(".png")
        if png == out:
            raise InputError(f"--out {out}: the bag and its PNG would have the same name; "
                             f"give the bag another suffix (.mcap)")
        if not force:
            why = refuse_existing(out)
            if why is not None:
                raise InputError(f"--out {why}")
            refuse(png, "--force", "--out's PNG")
        elif png.is_dir() and not png.is_symlink():
            raise InputError(f"--out's PNG {png}: is a directory")
    rr_tmp = None
    if rr_mode == "save":
        rr_path = Path(rr_arg)
        if rr_path in (out, png) or (out is not None and rr_path == partial_path(out)):
            raise InputError(f"--rerun save:{rr_arg}: the same file as the bag or its PNG")
        if rr_path.is_dir() and not rr_path.is_symlink():
            raise InputError(f"--rerun save:{rr_arg}: is a directory; give a file (.rrd)")
        if not force:
            refuse(rr_path, "--force", "--rerun save:")
    from micro_osc_sim.scene.validity import physics_notes

    for line in physics_notes(scene) + script_warnings(scene, T):
        print(f"warning: {line}", file=sys.stderr)
    # Kernels load from the on-disk cache (or compile, the first time): timed on their own.
    t_compile = compile_all(verbose=False)
    md = recording_metadata(scene, "micro-osc-sim run", {
        **stepping_metadata(scene, T, samples_per_message, object_state_rate),
        "flush_interval_s": repr(float(flush_interval)), "flush_clock": flush_clock})

    def on_flush(n, t_ns):
        if verbose:
            print(f"flushed {n} messages up to sim t = {t_ns * 1e-9:.6f} s", file=sys.stderr,
                  flush=True)

    sig = _Signals().__enter__()
    res = None
    try:
        # From the recorder's opening on, a signal stops the run between chunks only (one
        # that landed while the .partial was being created left it unfinished: the
        # KeyboardInterrupt came before anything could close it).
        sig.defer()
        w_open = time.perf_counter()
        rec = (BagRecorder(out, md, flush_interval=flush_interval, flush_clock=flush_clock,
                           on_flush=on_flush, topics=RUN_TOPICS, overwrite=force)
               if record else NullRecorder())
        t_open = time.perf_counter() - w_open
        rr_log, rr_tmp = (_open_rerun(RerunLogger, scene, rr_mode, rr_arg, rerun)
                          if rr_mode != "off" else (None, None))
        bar = _Progress(T, progress)

        def on_chunk(out, wall):
            sig.check()  # the chunk's messages are written: a safe point to stop
            bar.update(out.t, wall)
            if rr_log is not None:
                rr_log.log_chunk(out.samples, out.shape)

        t0 = time.perf_counter()
        try:
            res = simulate(scene, scripted_commands(scene), rec, T, samples_per_message,
                           object_state_rate, on_chunk=on_chunk,
                           shape_x=None if rr_log is None else rr_log.shape_x)
        except KeyboardInterrupt:
            res = None  # interrupted outside the stepping loop (building the model)
        finally:
            sig.hold()  # from here on a signal is noted, never stops the closing
            bar.close()
            w_close = time.perf_counter()
            rec.close()
            t_close = time.perf_counter() - w_close
            _close_rerun(rr_log, rr_tmp, rr_arg, force)
        if res is None:
            print(f"interrupted; wrote {rec.on_disk()}", file=sys.stderr)
            return 130
        wall = res.wall
        t_build = time.perf_counter() - t0 - wall - t_close
        status = res.status
        sim_t = status.t
        png_note, png_error = "no PNG (--no-record)", None
        if record:
            if rec.ok or rec.finished:
                png_note, png_error = _write_png(res, png, escaped(scene.name), force)
            else:
                png_note = "no PNG (the bag was not written)"
    finally:
        sig.__exit__()
        if rr_tmp is not None and os.path.lexists(rr_tmp) and os.path.getsize(rr_tmp) == 0:
            os.unlink(rr_tmp)  # reserved, never written (no rerun, or interrupted early)
    interrupted = res.interrupted or sig.got is not None
    n = res.n_samples
    # Over the last 20 %: exact when the run reached its duration (the trace tracks it as
    # the samples go by); an early end takes it from the trace (trace.py).
    tr = res.trace
    if not n:
        amp = float("nan")
    elif sim_t >= T and not math.isnan(tr.tail_amplitude):
        amp = tr.tail_amplitude
    else:
        amp = tr.amplitude_after(0.8 * sim_t)
    print(f"scene           {escaped(scene.name)}")
    print(f"simulated time  {sim_t:.6g} s ({n} laser samples)"
          + (" (interrupted)" if interrupted else ""))
    print(f"wall time       {wall:.3f} s (+ {t_build:.3f} s model build, {t_compile:.1f} s "
          f"numba load/compile)")
    print(f"real-time factor {sim_t / wall:.4g}" if wall > 0 else "real-time factor inf")
    print(_recording_line(record, res.sink_wall, wall, t_open, t_close))
    print(f"laser amplitude {amp * 1e6:.4f} um over the last 20 % of the run")
    c = status.counters
    print(f"integrator      {c.steps} steps, {c.rejected} rejected, {c.newton_iterations} "
          f"Newton iterations")
    if c.steps and scene.solver.energy_balance:
        print(f"energy residual {res.energy['residual']:.3e} of the input work")
    print(f"events          {res.n_events}: "
          + ", ".join(f"{e.kind}@{e.t:.6g}s" for e in res.events[:8]))
    lifts = res.event_counts.get("lift_off", 0)
    print(f"outcome         {status.outcome} ({lifts} lift-off{'s' if lifts != 1 else ''} from "
          "the substrate; micro_osc_sim/outcome.py)")
    if not record:
        print("wrote           nothing (--no-record)")
    elif rec.error is None:
        print(f"wrote           {out} ({rec.count} messages) and {png_note}")
    else:
        print(f"wrote           {rec.on_disk()}; {png_note}")
    if rr_log is not None and rr_mode == "save":
        print(f"rerun           {rr_arg}")
    if res.error is not None:
        print(f"error: {res.error}", file=sys.stderr)
        return 3
    if png_error is not None:
        print(f"error: {png_error}", file=sys.stderr)
        return RECORDING_FAILED
    if rec.error is not None:
        print(f"error: {rec.error}; on disk: {rec.on_disk()}", file=sys.stderr)
        return RECORDING_FAILED
    return 130 if interrupted else 0


# ---------------------------------------------------------------------- planar scenes
def run_planar_cli(scene, duration: float, out: Path | None, force: bool,
                   record: bool, rerun: str = "off") -> int:
    """``run`` of a planar scene (the pick and place of Fig. 1; docs/planar.md): run it for
    ``duration`` s through the command path the node uses for the same scene
    (``planar.session.simulate_planar``), print its steps' outcomes, write OUT (.json, the
    summary; the caller names it), its .png (``planar.report``) and .mcap (the node's topics:
    laser, object/state with the planar fields, stage/state and support/stage/state, the
    commands, /diagnostics); rerun: off | save:PATH.rrd | spawn | connect[:ADDR] (the y-only
    run's rule: a save file is refused if it exists unless ``force``, is written to a
    temporary name and renamed when complete); the exit code (0; 3 when the simulation
    failed)."""
    from micro_osc_sim.errors import SimulationError
    from micro_osc_sim.planar.report import plot, summary
    from micro_osc_sim.planar.run import format_steps, run_planar
    from micro_osc_sim.record.rerun_log import PlanarRerunLogger, parse_mode

    try:
        rr_mode, rr_arg = parse_mode(str(rerun))
    except ValueError as e:
        raise InputError(str(e)) from None

    if record:
        out = Path(out)
        png = out.with_suffix(".png")
        if png == out:
            raise InputError(f"--out {out}: the summary and its PNG would have the same name; "
                             f"give the summary the suffix .json")
        if not force:
            refuse(out, "--force", "--out")
            refuse(png, "--force", "--out's PNG")
    if duration != scene.duration:
        scene = scene.model_copy(update={"duration": duration})
    bag = None
    if record:
        bag = out.with_suffix(".mcap")
        if not force:
            refuse(bag, "--force", "--out's bag")
    if rr_mode == "save":
        rr_path = Path(rr_arg)
        from micro_osc_sim.record.recorder import partial_path

        if record and rr_path in (out, png, bag, partial_path(bag)):
            raise InputError(f"--rerun save:{rr_arg}: the same file as the summary, its PNG "
                             f"or its bag")
        if rr_path.is_dir() and not rr_path.is_symlink():
            raise InputError(f"--rerun save:{rr_arg}: is a directory; give a file (.rrd)")
        if not force:
            refuse(rr_path, "--force", "--rerun save:")
    rr_log, rr_tmp = (_open_rerun(PlanarRerunLogger, scene, rr_mode, rr_arg, rerun)
                      if rr_mode != "off" else (None, None))
    on_chunk = None if rr_log is None else (lambda o: rr_log.log_chunk(o.samples, None))
    try:
        if record:
            result = _recorded_run(scene, bag, force, on_chunk)
        elif rr_log is not None:  # the command path, the messages dropped
            result = _recorded_run(scene, None, force, on_chunk)
        else:
            result = run_planar(scene)
    except SimulationError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    finally:
        _close_rerun(rr_log, rr_tmp, rr_arg, force)
    print(f"scene           {escaped(scene.name)} (planar, docs/planar.md)")
    print(format_steps(result))
    rr_line = (f"rerun           {rr_arg} ({rr_log.frames} frames of the plane)"
               if rr_log is not None and rr_mode == "save" else None)
    if not record:
        print("wrote           nothing (--no-record)")
        if rr_line:
            print(rr_line)
        return 0
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_new(out, json.dumps(summary(result), indent=1).encode(), force)
    plot(result, png, escaped(scene.name), force)
    print(f"wrote           {out}, {png} and {bag}")
    if rr_line:
        print(rr_line)
    return 0


def _open_rerun(logger_cls, scene, mode: str, arg: str | None, text: str):
    """(``logger_cls(mode, target, scene)`` or None, the temporary .rrd or None): a save file
    goes to a fresh name beside ``arg`` (renamed by ``_close_rerun`` when it is complete); a
    viewer problem is a warning and the run goes on without rerun."""
    target, tmp = arg, None
    if mode == "save":
        try:
            fd, tmp = temp_beside(Path(arg), "partial")
            os.close(fd)
            target = str(tmp)
        except OSError as e:
            print(f"warning: rerun {text}: cannot write beside {arg}: {e.strerror or e}; "
                  f"running without rerun", file=sys.stderr)
            return None, None
    try:
        return logger_cls(mode, target, scene), tmp
    except Exception as e:  # noqa: BLE001 - a viewer problem must not stop the run
        print(f"warning: rerun {text}: {e}; running without rerun", file=sys.stderr)
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
        return None, None


def _close_rerun(rr_log, tmp: Path | None, arg: str | None, force: bool) -> None:
    """Finish the stream; a save file renamed from its temporary name to ``arg``."""
    if rr_log is None:
        return
    rr_log.close()
    if tmp is not None:
        try:
            publish(tmp, Path(arg), force)
        except InputError as e:
            print(f"warning: rerun: {e} (the recording is at {tmp})", file=sys.stderr)


def _recorded_run(scene, bag: Path | None, force: bool, on_chunk=None):
    """The planar run through the command path, recorded to ``bag`` (MCAP; None: the messages
    dropped); its ``planar.run.PlanarResult``. on_chunk: ``simulate_planar``'s (rerun)."""
    from micro_osc_sim.planar.session import simulate_planar
    from micro_osc_sim.record.msgdefs import PLANAR_RUN_TOPICS
    from micro_osc_sim.record.recorder import BagRecorder, NullRecorder, recording_metadata

    if bag is None:
        rec = NullRecorder()
    else:
        md = recording_metadata(scene, "micro-osc-sim run", {
            **stepping_metadata(scene, scene.duration, SAMPLES_PER_MESSAGE, OBJECT_STATE_RATE),
            "planar": "true"})
        bag.parent.mkdir(parents=True, exist_ok=True)
        rec = BagRecorder(bag, md, topics=PLANAR_RUN_TOPICS, overwrite=force)
    try:
        res = simulate_planar(scene, rec, on_chunk=on_chunk)
    finally:
        rec.close()
    if res.error is not None:
        raise res.error
    return res.planar_result()
