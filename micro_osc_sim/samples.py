"""What the Simulator hands to every sink: consecutive laser-rate Samples and the Events, and
two small records of its state at one time (Drake's output ports: values, not the Simulator).

A sink (the node, ``run``, ``resim``, sweeps, rerun, plots) needs nothing else: the columns
carry the ground truth and the meter's reading, ``moving`` says whether the stage moves at each
sample, and ``events`` lists what happened during the advance that produced the block.
``SimStatus`` (``Simulator.status``: counters, outcome, drive setting, stage) is what
/diagnostics, the node's command feedback and run's summary report; ``BeamShape``
(``Simulator.shape_record``) is the beam's deflected shape for rerun's view. No sink reads the
live Simulator. All quantities are SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def last_sample_index(t: float, dt: float) -> int:
    """Largest k with k·dt <= t (exact in floating point, no tolerance fudge)."""
    k = int(math.floor(t / dt))
    while (k + 1) * dt <= t:
        k += 1
    while k * dt > t:
        k -= 1
    return k


SAMPLE_FIELDS = ("t", "laser", "status", "y_laser", "y_b", "stage", "moving", "y_o", "v_o",
                 "g_eo", "g_os", "F_eo", "F_os", "s_eo", "s_os")


@dataclass
class Event:
    """Something that happened at simulation time t (s): kind and details.

    Kinds: ``interface`` (detail: interface eo/os, from, to, closing_velocity m/s at a CONTACT
    entry), ``lift_off``, ``landing``, ``drive``, ``approach``, ``zero_laser``, ``rejected``
    (detail: reason).
    """

    t: float
    kind: str
    detail: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SimStatus:
    """The Simulator at simulation time t (s): its integrator counters (a ``solver.layout
    .Counters`` copy, by name), the release outcome (``outcome.classify``), the drive setting
    in force (amplitude V, frequency Hz, phase rad, enabled), the stage position (x, y, z m),
    whether the stage moves, and when its motion ends (s; <= t at rest); a planar scene's
    steps judged so far ((name, outcome), ...)."""

    t: float
    counters: object
    outcome: str
    drive: tuple
    stage_position: tuple
    stage_moving: bool
    stage_stop_time: float
    # A planar scene's [[plane.steps]] judged so far: ((name, outcome), ...); () otherwise.
    steps: tuple = ()


@dataclass(frozen=True)
class BeamShape:
    """The beam's deflected shape at simulation time t (s): deflection w (m, relative to the
    root) at positions x (m from the clamp), the stage position (x, y, z m: the root's y is
    stage y), the sphere centre y_o (m), its rest position y_rest (m; nan without a sphere) and
    the contact point x_c (m from the clamp)."""

    t: float
    x: np.ndarray
    w: np.ndarray
    stage_position: tuple
    y_o: float
    y_rest: float
    x_c: float


@dataclass
class Samples:
    """Columns of consecutive laser-rate samples (all SI), and the events of the same advance.

    t (s); laser (m, the meter's relative reading); status (uint8); y_laser (m, true y_L —
    ground truth, never the meter's output); y_b (m, end-effector surface at x_c); stage
    (n, 3) (m); moving (bool, the stage moves at t); sphere: y_o (m), v_o (m/s), gaps g_eo,
    g_os (m), interface forces on the upper bodies F_eo (on the beam), F_os (on the sphere)
    (N), states s_eo, s_os (uint8). events: the Events of the advance that made this block
    (also those with no sample after them).
    Columns that are constant over a free-flight segment (the resting sphere's, the meter-free
    ones, a stage at rest) may be read-only zero-stride views: copy a column before writing.
    """

    t: np.ndarray
    laser: np.ndarray
    status: np.ndarray
    y_laser: np.ndarray
    y_b: np.ndarray
    stage: np.ndarray
    moving: np.ndarray
    y_o: np.ndarray
    v_o: np.ndarray
    g_eo: np.ndarray
    g_os: np.ndarray
    F_eo: np.ndarray
    F_os: np.ndarray
    s_eo: np.ndarray
    s_os: np.ndarray
    events: list[Event] = field(default_factory=list)

    @staticmethod
    def empty(events: list[Event] | None = None) -> Samples:
        cols = {f: np.empty(0) for f in SAMPLE_FIELDS}
        cols["stage"] = np.empty((0, 3))
        cols["moving"] = np.empty(0, bool)
        for f in ("status", "s_eo", "s_os"):
            cols[f] = np.empty(0, np.uint8)
        return Samples(**cols, events=list(events or []))

    @staticmethod
    def concat(blocks: list[Samples], events: list[Event] | None = None) -> Samples:
        """One block of the rows of ``blocks``; its events are ``events`` if given, else theirs."""
        evs = list(events) if events is not None else [e for b in blocks for e in b.events]
        blocks = [b for b in blocks if len(b)]
        if not blocks:
            return Samples.empty(evs)
        if len(blocks) == 1:
            # The block is the advance's own (made for this call): hand it on with the events.
            blocks[0].events = evs
            return blocks[0]
        return Samples(**{f: np.concatenate([getattr(b, f) for b in blocks])
                          for f in SAMPLE_FIELDS}, events=evs)

    def __len__(self) -> int:
        return len(self.t)
