"""The sphere's and the contacts' state at chosen times of a planar run, one line per time:
what docs/pick_and_place.md quotes about (g)-(h) of the symmetric cell.

    .venv/bin/python bench/planar_states.py [--scene pick_and_place] \\
        [--set KEY=VALUE ...] [--volts 0 5 20] [--times 0.0565 0.068 0.072 0.074]
    .venv/bin/python bench/planar_states.py --volts 5 --window 0.0465 0.0565

Each voltage is ``plane.drive_amplitude`` (V) on top of the --set overrides; the run goes to
the last time. Per time: the sphere's centre z, y (µm, y down) and rotation θ (rad); per
contact its interface state (FLYING/DIVING/CONTACT) and normal force (µN, attracts +), the
support finger's friction force (µN); the pushing finger's contact point y (µm). With
--window: ``window_lines`` (the ringing of (f) before the jump of (g), the approach of (g)).
SI inside.
"""

from __future__ import annotations

import argparse

import numpy as np

from micro_osc_sim.interfaces.states import STATE_NAMES
from micro_osc_sim.planar.run import run_planar
from micro_osc_sim.scene.load import load_scene


def state_lines(scene: str, overrides: list[str], volts: list[float],
                times: list[float]) -> list[str]:
    """One line per (voltage, time)."""
    lines = []
    for v in volts:
        sc = load_scene(scene, overrides=[*overrides, f"plane.drive_amplitude={v}",
                                          f"duration={max(times)}"])
        res = run_planar(sc)
        tr = res.sim.trace()
        t = tr["t"]
        names = res.sim.model.contact_names
        for t0 in times:
            i = min(int(np.searchsorted(t, t0)), len(t) - 1)
            parts = [f"{v:6.1f} V  t {t[i]:.4f} s  sphere z {tr['z'][i] * 1e6:7.3f} "
                     f"y {tr['y'][i] * 1e6:7.3f} um  theta {tr['theta'][i]:8.5f}"]
            for n in names:
                parts.append(f"{n} {STATE_NAMES[int(tr[f'{n}.state'][i])]:<7} "
                             f"F {tr[f'{n}.force'][i] * 1e6:8.2f} uN")
            if "sf" in names:
                parts.append(f"sf friction {tr['sf.friction'][i] * 1e6:8.2f} uN")
            parts.append(f"pusher y {tr['pusher.y'][i] * 1e6:7.2f} um")
            lines.append(" | ".join(parts))
    return lines


class _NoSink:
    def write_message(self, topic, fields, t_ns):
        pass


def window_lines(scene: str, overrides: list[str], volts: list[float], t0: float,
                 t1: float) -> list[str]:
    """Per voltage, over [t0, t1] s: the pushing finger's deflection at its contact point
    (contact point y minus its stage's y, from the samples' own stage column; µm, y down) min
    and max, and half their difference; the first eo CONTACT entry in the window and its
    closing speed (mm/s); the deepest eo gap (nm). Through the command path
    (``simulate_planar``, as `run`), whose samples carry the stage."""
    from micro_osc_sim.planar.session import PlanarSamples, simulate_planar

    lines = []
    for v in volts:
        sc = load_scene(scene, overrides=[*overrides, f"plane.drive_amplitude={v}",
                                          f"duration={t1}"])
        blocks = []
        simulate_planar(sc, _NoSink(), on_chunk=lambda out, b=blocks: b.append(out.samples))
        s = PlanarSamples.concat_planar([b for b in blocks if b is not None])
        w = (s.t >= t0) & (s.t <= t1)
        k = s.finger_names.index("pusher")
        d = s.fingers[w, k, 1] - s.stage[w, 1]
        entry = next((e for e in s.events if t0 <= e.t <= t1 and e.kind == "interface"
                      and e.detail.get("interface") == "eo"
                      and e.detail.get("to") == "CONTACT"), None)
        first = (f"first eo CONTACT at {entry.t:.5f} s, closing "
                 f"{entry.detail['closing_velocity'] * 1e3:.2f} mm/s" if entry
                 else "no eo CONTACT")
        lines.append(f"{v:6.1f} V  [{t0:.4f}, {t1:.4f}] s  pusher deflection "
                     f"{d.min() * 1e6:.2f} .. {d.max() * 1e6:.2f} um (half range "
                     f"{0.5 * (d.max() - d.min()) * 1e6:.2f} um) | {first} | deepest eo gap "
                     f"{s.g_eo[w].min() * 1e9:.1f} nm")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="pick_and_place")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE")
    ap.add_argument("--volts", type=float, nargs="+", default=[0.0, 5.0, 20.0])
    ap.add_argument("--times", type=float, nargs="+", default=[0.0565, 0.068, 0.072, 0.074])
    ap.add_argument("--window", type=float, nargs=2, metavar=("T0", "T1"), default=None,
                    help="instead: the pushing finger's deflection range, the first eo "
                         "contact and the deepest eo gap over [T0, T1] s")
    a = ap.parse_args()
    lines = (window_lines(a.scene, a.overrides, a.volts, *a.window) if a.window else
             state_lines(a.scene, a.overrides, a.volts, sorted(a.times)))
    for line in lines:
        print(line)


if __name__ == "__main__":
    main()
