"""The sphere's and the contacts' state at chosen times of a planar run, one line per time:
what docs/pick_and_place.md quotes about (g)-(h) of the symmetric cell.

    .venv/bin/python bench/planar_states.py [--scene pick_and_place] \\
        [--set KEY=VALUE ...] [--volts 0 5 20] [--times 0.0565 0.068 0.072 0.074]

Each voltage is ``plane.drive_amplitude`` (V) on top of the --set overrides; the run goes to
the last time. Per time: the sphere's centre z, y (µm, y down) and rotation θ (rad); per
contact its interface state (FLYING/DIVING/CONTACT) and normal force (µN, attracts +), the
support finger's friction force (µN); the pushing finger's contact point y (µm). SI inside.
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="pick_and_place")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE")
    ap.add_argument("--volts", type=float, nargs="+", default=[0.0, 5.0, 20.0])
    ap.add_argument("--times", type=float, nargs="+", default=[0.0565, 0.068, 0.072, 0.074])
    a = ap.parse_args()
    for line in state_lines(a.scene, a.overrides, a.volts, sorted(a.times)):
        print(line)


if __name__ == "__main__":
    main()
