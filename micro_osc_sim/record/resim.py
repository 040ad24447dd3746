"""`micro-osc-sim resim BAG`: re-simulate a bag from its scene and commands, compare outputs.

The scene comes from the bag's metadata (JSON, as loaded with overrides); the commands from
the command topics (/drive_voltage, /stage/approach, /stage/stop, and the support finger's
/support/stage/approach and /support/stage/stop), each applied at max(header.stamp, log time),
and from a node's service_calls. A bag written by ``run`` or by the node (metadata
scripted_commands = on_topics) has the scene's script on those topics, so the script is not
applied twice; for older node bags (no such key) the scene's script runs as well. Stepping
(advance_step_s), samples per message and object-state rate are taken from the metadata.

Both models re-simulate through the loop and the command path that recorded them
(``session.simulate_session``): a y-only bag on a ``SimSession``, a planar bag (a
pick-and-place scene, ``[plane]``) on a ``planar.session.PlanarSession``, the session ``run``
and the node use for such a scene. So a ``run`` bag and a node bag re-simulate bit for bit on
the same machine (docs/recording.md "resim").

Per topic: message counts and, per numeric field, the largest |recorded - new| (SI units;
arrays elementwise; NaN equals NaN). /diagnostics is compared on its simulation-only content
(``outputs.diagnostics_summary``: stamp, levels, DETERMINISTIC_DIAG_KEYS), not on wall time
or real-time factor.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from micro_osc_sim.errors import BagError, escaped
from micro_osc_sim.outputs import (
    OBJECT_STATE_RATE,
    SAMPLES_PER_MESSAGE,
    advance_step,
    diagnostics_summary,
)
from micro_osc_sim.record.msgdefs import COMMAND_TOPICS, OUTPUT_TOPICS, SUPPORT_STATE
from micro_osc_sim.record.reader import Bag, fields, iter_bag, read_bag
from micro_osc_sim.scene.schema import ApproachCommand, DriveCommand
from micro_osc_sim.session import SimSession, scripted_commands, simulate_session


def _t_of(m) -> float:
    """Time a recorded command takes effect (s): max(header stamp, log time), ns exact."""
    st = m.msg.header.stamp
    return max(st.sec * 1_000_000_000 + st.nanosec, m.log_time) / 1e9


def _approach(a) -> ApproachCommand:
    """The ApproachCommand of a StageApproach message (either finger's stage)."""
    return ApproachCommand.model_construct(x=a.target.x, y=a.target.y, z=a.target.z,
                                           max_speed=a.max_speed, relative=a.relative)


def recorded_commands(bag: Bag) -> list[tuple[float, object]]:
    """(t s, action) of the bag's command topics, in time order: DriveCommand (with its
    direction; empty means "y"), ApproachCommand, StopStage (stage/stop), the support finger's
    SupportMove (support/stage/approach) and StopSupport (support/stage/stop), and from a
    node's service_calls ZeroLaser (zero_laser) and Boundary (pause, step: where the node's
    advance stopped). A zero_laser goes first among actions of one time (the node applies it
    before the commands due then)."""
    from micro_osc_sim.commands import StopSupport, SupportMove
    from micro_osc_sim.session import Boundary, Flush, SetParameter
    from micro_osc_sim.simulator import StopStage, ZeroLaser

    # Where the node flushed its partial laser block: at every pause (all node bags), and at
    # the end of every step call when the metadata says so (laser_flush).
    flushes = {"pause"} | set(str(bag.info.get("laser_flush", "pause")).split())
    out = []
    for m in bag.messages:
        if m.topic.endswith("/support/stage/stop"):
            out.append((m.log_time / 1e9, StopSupport()))
            continue
        if m.topic.endswith("/stage/stop"):
            out.append((m.log_time / 1e9, StopStage()))
            continue
        if m.topic.endswith("/service_calls"):
            call = str(m.msg.data).split()
            if call and call[0] == "zero_laser":
                out.append((m.log_time / 1e9, ZeroLaser()))
            elif call and call[0] == "set" and len(call) == 3:
                out.append((m.log_time / 1e9, SetParameter(call[1], float(call[2]))))
            elif call and call[0] in ("pause", "step"):
                flush = call[0] in flushes and call[1:2] != ["false"]
                out.append((m.log_time / 1e9, Flush() if flush else Boundary()))
            continue
        if m.topic == "/drive_voltage":
            d = m.msg
            out.append((_t_of(m), DriveCommand.model_construct(
                amplitude=d.amplitude_v, frequency=d.frequency_hz, phase=d.phase_rad,
                enabled=d.enabled, direction=getattr(d, "direction", "") or "y")))
        elif m.topic == "/stage/approach":
            out.append((_t_of(m), _approach(m.msg)))
        elif m.topic == "/support/stage/approach":
            out.append((_t_of(m), SupportMove(_approach(m.msg))))
    return sorted(out, key=lambda c: (c[0], not isinstance(c[1], ZeroLaser)))


def _flatten(obj, prefix: str = "") -> dict[str, object]:
    """{'header.stamp.sec': 0, 'displacement': array, ...} of nested dicts/lists."""
    out: dict[str, object] = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    name = prefix[:-1]
    if isinstance(obj, (list, tuple)) and (not obj or not isinstance(obj[0], dict)):
        out[name] = np.asarray(obj, dtype=float) if all(
            isinstance(v, (int, float)) for v in obj) else list(obj)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            out.update(_flatten(v, f"{prefix[:-1]}[{i}]."))
    else:
        out[name] = obj
    return out




def _absdiff(a, b) -> float:
    """max |a - b| (NaN == NaN; inf == inf)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return math.inf
    if a.size == 0:
        return 0.0
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    with np.errstate(invalid="ignore"):  # inf - inf where only one side is inf: NaN -> inf
        d = np.where(same, 0.0, np.abs(a - b))
    d = np.where(np.isnan(d), math.inf, d)
    return float(np.max(d))


# Messages one side of the streaming comparison may be ahead of the other on one topic; a
# re-simulation that falls further out of step is reported different ("out_of_step").
MAX_PENDING = 100_000


class Comparison:
    """``compare`` as the messages come: ``recorded(topic, fields, t_ns)`` and
    ``new(topic, fields, t_ns)`` in each side's order; the i-th message of a topic on one side
    is compared with the i-th on the other as soon as both are there, then dropped, so only
    the messages one side is ahead by are held (at most MAX_PENDING per topic)."""

    def __init__(self, atol: float = 0.0, rtol: float = 0.0):
        from collections import deque

        self.atol, self.rtol = atol, rtol
        self._deque = deque
        self._t: dict[str, dict] = {}

    def _topic(self, topic: str) -> dict:
        st = self._t.get(topic)
        if st is None:
            st = self._t[topic] = {"n_rec": 0, "n_new": 0, "fmax": {"log_time": 0.0},
                                   "fscale": {"log_time": 0.0}, "other": {},
                                   "rec": self._deque(), "new": self._deque()}
        return st

    def recorded(self, topic: str, msg: dict, t_ns: int) -> None:
        self._add(topic, "rec", "n_rec", msg, t_ns)

    def new(self, topic: str, msg: dict, t_ns: int) -> None:
        self._add(topic, "new", "n_new", msg, t_ns)

    def _add(self, topic: str, side: str, count: str, msg: dict, t_ns: int) -> None:
        st = self._topic(topic)
        st[count] += 1
        if st["other"].get("out_of_step"):
            return
        st[side].append((msg, t_ns))
        if st["rec"] and st["new"]:
            (ma, ta), (mb, tb) = st["rec"].popleft(), st["new"].popleft()
            self._pair(topic, st, ma, ta, mb, tb)
        elif len(st[side]) > MAX_PENDING:
            st["other"]["out_of_step"] = len(st[side])
            st["rec"].clear()
            st["new"].clear()

    @staticmethod
    def _pair(topic: str, st: dict, ma, ta: int, mb, tb: int) -> None:
        fmax, fscale, other = st["fmax"], st["fscale"], st["other"]
        diag = topic == "/diagnostics"
        fa = diagnostics_summary(ma) if diag else _flatten(ma)
        fb = diagnostics_summary(mb) if diag else _flatten(mb)
        fmax["log_time"] = max(fmax["log_time"], abs(ta - tb) * 1e-9)
        # The recorded message's fields: a bag of an older release has fewer (its
        # /diagnostics values; ObjectState before the planar fields, record/legacy/), and what
        # it did not record cannot be checked; a recorded field the re-simulation lacks
        # mismatches.
        for k in sorted(fa):
            va, vb = fa.get(k), fb.get(k)
            numeric = all(isinstance(v, (int, float, np.ndarray)) and not isinstance(v, str)
                          for v in (va, vb))
            if numeric:
                fmax[k] = max(fmax.get(k, 0.0), _absdiff(va, vb))
                a = np.abs(np.asarray(va, dtype=float))
                a = a[np.isfinite(a)]
                fscale[k] = max(fscale.get(k, 0.0), float(np.max(a, initial=0.0)))
            elif va != vb:
                other[k] = other.get(k, 0) + 1

    def report(self, drop_unpaired_new: bool = False) -> dict:
        """Per topic (those with messages): counts, max |diff| per numeric field,
        mismatching non-numeric fields, ok (see ``compare``). drop_unpaired_new: the
        re-simulation's messages beyond the recorded ones are not counted (an incomplete
        bag is compared up to its last message)."""
        rep = {}
        for topic in sorted(self._t):
            st = self._t[topic]
            n_new = st["n_new"]
            if drop_unpaired_new:
                n_new = min(n_new, st["n_rec"])
            if not st["n_rec"] and not n_new:
                continue
            fmax, fscale = st["fmax"], st["fscale"]
            failed = sorted(k for k, d in fmax.items()
                            if not d <= self.atol + self.rtol * fscale[k])
            ok = st["n_rec"] == n_new and not st["other"] and not failed
            rep[topic] = {"recorded": st["n_rec"], "resim": n_new, "max_abs_diff": fmax,
                          "scale": fscale, "failed_fields": failed,
                          "mismatched_fields": dict(st["other"]), "ok": ok}
        return rep


def compare(recorded: dict[str, list[tuple[dict, int]]], new: dict[str, list[tuple[dict, int]]],
            atol: float = 0.0, rtol: float = 0.0) -> dict:
    """Per topic: counts, max |diff| per numeric field, mismatching non-numeric fields, ok.

    A field is within tolerance when max |diff| <= atol + rtol · (largest |recorded value| of
    that field on the topic): relative to the field's range, not to values crossing zero.
    (``Comparison`` does the same as the messages come.)
    """
    c = Comparison(atol, rtol)
    for topic in sorted(set(recorded) | set(new)):
        ra, nb = recorded.get(topic, []), new.get(topic, [])
        for i in range(max(len(ra), len(nb))):  # in step: each pair as soon as it is there
            if i < len(ra):
                c.recorded(topic, *ra[i])
            if i < len(nb):
                c.new(topic, *nb[i])
    rep = c.report()
    for topic in sorted(set(recorded) | set(new)):  # a topic with no message on either side
        if topic not in rep:
            rep[topic] = {"recorded": 0, "resim": 0, "max_abs_diff": {"log_time": 0.0},
                          "scale": {"log_time": 0.0}, "failed_fields": [],
                          "mismatched_fields": {}, "ok": True}
    return dict(sorted(rep.items()))


def _check_recorded(bag: Bag, duration, spm, rate, step, scene, allow_long: bool = False,
                    held: int | None = None) -> None:
    """The metadata's run settings obey the rules of ``run`` (BagError naming the key), the
    size limits of a run (``limits.check_run_size``) and what the bag holds: a finished bag
    whose metadata asks for more laser samples than it recorded is refused (a crafted bag
    whose scene asks for 1e4 s would otherwise run for hours)."""
    from micro_osc_sim import limits
    from micro_osc_sim.errors import InputError

    try:
        limits.check_duration("duration_s", duration, scene.laser.sample_rate)
        limits.check_number("samples_per_message", spm, integer=True, ge=1,
                            le=limits.MAX_SAMPLES_PER_MESSAGE)
        limits.check_object_state_rate("object_state_rate_hz", rate, scene.laser.sample_rate,
                                       OBJECT_STATE_RATE)
        if step is not None:
            limits.check_number("advance_step_s", step, "s", gt=0.0, le=1e4)
        fs = scene.laser.sample_rate
        limits.check_run_size("duration_s", duration, fs, step if step is not None else
                              advance_step(fs, rate), allow_long)
    except InputError as e:
        raise BagError(f"{bag.path}: metadata {e}") from None
    if held is None:  # the laser samples the bag holds
        held = sum(len(m.msg.displacement) for m in bag.messages
                   if m.topic == "/laser/displacement" and m.msg is not None)
    asked = duration * scene.laser.sample_rate
    if bag.finished and not bag.damaged and held and asked > 1.01 * held + spm + 1:
        raise BagError(f"{bag.path}: metadata duration_s = {duration:g} s asks for "
                       f"{asked:.4g} laser samples at {scene.laser.sample_rate:g} Hz; the bag "
                       f"holds {held}: not the recording of this run (a crafted or edited "
                       f"bag)")


class _ComparingSink:
    """simulate_session()'s sink in resim: each re-simulated message goes to the Comparison,
    and the bag is read on (``messages``, its iterator) up to that message's time, so the
    recorded partner is there and little waits on either side."""

    def __init__(self, messages, cmp: Comparison, cut: float, topics):
        self._it, self.cmp, self.cut, self.topics = messages, cmp, cut, set(topics)
        self._next = next(self._it, None)

    def _pull(self, t_ns: float) -> None:
        m = self._next
        while m is not None and m.log_time <= t_ns:
            if m.msg is not None and m.log_time <= self.cut and m.topic in self.topics:
                self.cmp.recorded(m.topic, fields(m.msg), m.log_time)
            m = next(self._it, None)
        self._next = m

    def write_message(self, topic, msg, sim_time_ns, msg_type=None) -> None:
        self._pull(sim_time_ns)
        if topic in self.topics and sim_time_ns <= self.cut:
            self.cmp.new(topic, msg, int(sim_time_ns))

    def finish(self) -> None:
        """The rest of the bag (messages after the re-simulation's last)."""
        self._pull(math.inf)


def resim(path: str | Path, atol: float = 0.0, rtol: float = 0.0,
          allow_long: bool = False) -> dict:
    """Re-simulate the bag at ``path``; the comparison report (see ``compare``).

    A bag cut short or damaged is re-simulated up to its last recorded message only, compared
    on the messages up to then, and reported ``incomplete`` (never ``ok``: exit 1)."""
    # Pass 1: the metadata, the problems, the commands and service calls (kept: few), the
    # laser samples held and the last log time (counted; nothing else is kept).
    tally = {"held": 0, "last": 0}

    def keep_small(m) -> bool:
        tally["last"] = max(tally["last"], m.log_time)
        if m.topic == "/laser/displacement":
            if m.msg is not None:
                tally["held"] += len(m.msg.displacement)
            return False
        return m.topic in COMMAND_TOPICS or m.topic.endswith(("/stage/stop", "/service_calls"))

    bag = read_bag(path, on_message=keep_small)
    for line in bag.problems():
        print(f"warning: {line}", file=sys.stderr)
    scene = bag.scene()
    info = bag.info
    # The session that recorded the bag: a planar scene's (run, node) or the y-only one.
    if bag.planar:
        from micro_osc_sim.planar.session import PlanarSession, planar_scripted_commands

        session, script = PlanarSession, planar_scripted_commands
    else:
        session, script = SimSession, scripted_commands
    cmds = recorded_commands(bag)
    if info.get("scripted_commands") != "on_topics":
        cmds = sorted(script(scene) + cmds, key=lambda c: c[0])
    duration = bag.info_number("duration_s", tally["last"] / 1e9)
    spm = bag.info_number("samples_per_message", SAMPLES_PER_MESSAGE, int)
    rate = bag.info_number("object_state_rate_hz", OBJECT_STATE_RATE)
    step = bag.info_number("advance_step_s", None)
    incomplete = None
    if bag.truncated or bag.damaged or not bag.finished:
        last = tally["last"] / 1e9
        why = bag.truncated or bag.damaged or "no end record"
        incomplete = (f"the bag is incomplete ({why}); compared up to its last message at "
                      f"t = {last:.9g} s only")
        if last < duration:
            duration = last
    if incomplete is not None and duration <= 0:
        raise BagError(f"{path}: the bag is incomplete and holds no message to compare "
                       f"({bag.truncated or bag.damaged or 'no end record'})")
    _check_recorded(bag, duration, spm, rate, step, scene, allow_long, held=tally["held"])
    if any(m.topic.endswith("/service_calls") and str(m.msg.data).startswith(
            "set object_state.rate_hz ") for m in bag.messages):
        step = None  # the node's grid follows the object-state rate (one period): so does this
    # Pass 2: the re-simulation compared with the bag as both go, message by message (the
    # recorded stream read up to the time the re-simulation has reached): memory does not
    # grow with the bag (``Comparison``).
    topics = OUTPUT_TOPICS + (SUPPORT_STATE,) + COMMAND_TOPICS
    cut = math.inf if incomplete is None else round(duration * 1e9)
    # An incomplete bag: both sides up to the last recorded message (the re-simulation's own
    # end-of-stream messages, past it or at it, are not compared).
    cmp = Comparison(atol, rtol)
    sink = _ComparingSink(iter_bag(path, topics)[1], cmp, cut, topics)
    # Planar sessions have always stepped on the whole-ns grid (bags without advance_grid).
    grid = info.get("advance_grid", "ns" if bag.planar else None)
    ses = session(scene, spm, rate, commands=cmds, lockstep=True, advance_step=step,
                  ns_grid=grid == "ns")
    res = simulate_session(ses, sink, duration, keep_laser=False)
    sink.finish()
    rep = cmp.report(drop_unpaired_new=incomplete is not None)
    return {"bag": str(path), "scene": scene.name, "duration_s": duration, "atol": atol,
            "rtol": rtol, "truncated": bag.truncated, "damaged": bag.damaged,
            "incomplete": incomplete, "topics": rep,
            "error": None if res.error is None else str(res.error),
            "ok": all(r["ok"] for r in rep.values()) and res.error is None
            and incomplete is None}


def resim_bag(path: str | Path, atol: float = 0.0, rtol: float = 0.0,
              as_json: bool = False, allow_long: bool = False) -> int:
    """Print the report; 0 if every topic matches within tolerance (see ``compare``), else 1."""
    from micro_osc_sim import limits

    for name, v in (("--atol", atol), ("--rtol", rtol)):
        limits.check_number(name, v, ge=0.0, le=limits.MAX_TOLERANCE)
    rep = resim(path, atol, rtol, allow_long)
    if as_json:
        # Strict JSON: inf / nan as the strings 'inf', '-inf', 'nan' (recorder.json_safe).
        from micro_osc_sim.record.recorder import json_safe

        print(json.dumps(json_safe(rep), indent=2, allow_nan=False))
        return 0 if rep["ok"] else 1
    print(f"resim of {rep['bag']}: scene {escaped(rep['scene'])}, {rep['duration_s']:.6g} s, "
          f"tolerance atol = {atol:g}, rtol = {rtol:g}"
          + (f" (bag cut short: {rep['truncated']})" if rep["truncated"] else "")
          + (f" (bag damaged: {rep['damaged']})" if rep["damaged"] else ""))
    for topic, r in rep["topics"].items():
        state = "identical" if all(v == 0 for v in r["max_abs_diff"].values()) and \
            not r["mismatched_fields"] and r["recorded"] == r["resim"] else \
            ("within tolerance" if r["ok"] else "DIFFERENT")
        print(f"  {topic:<22} {r['recorded']:>6} recorded {r['resim']:>6} resim   {state}")
        for k, v in r["max_abs_diff"].items():
            if v != 0:
                rel = v / r["scale"][k] if r["scale"][k] > 0 else float("inf")
                flag = "  OUT OF TOLERANCE" if k in r["failed_fields"] else ""
                print(f"      {k:<34} max |diff| {v:.3g} ({rel:.2g} of its range){flag}")
        for k, n in r["mismatched_fields"].items():
            print(f"      {k:<34} differs in {n} messages")
    if rep["error"]:
        print(f"  re-simulation stopped: {rep['error']}")
    if rep["incomplete"]:
        print(f"  {rep['incomplete']}: not a full comparison")
    print("identical within tolerance" if rep["ok"] else "outputs differ")
    return 0 if rep["ok"] else 1
