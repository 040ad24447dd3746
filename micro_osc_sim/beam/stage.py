"""XYZ-stage kinematics (PHYSICS.md §4): per-axis time-optimal moves under speed and acceleration limits.

Each axis follows a piecewise-constant-acceleration profile (trapezoidal, or triangular when
the move is short) from its current position and velocity to rest at the target. The
acceleration is piecewise constant, so the base excitation −Γ ü_y of the beam is constant on
each piece and the exact beam propagator applies; the simulator splits its steps at
``breakpoints``. A command with infinite speed is an instantaneous reposition with no
inertial forcing (the paper's "approach at t = 0.0121 s").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Piece:
    """Constant acceleration a (m/s²) from t0 (s) for duration (s), from x0 (m) at v0 (m/s)."""

    t0: float
    duration: float
    x0: float
    v0: float
    a: float

    def at(self, t: float) -> tuple[float, float, float]:
        """Position (m), velocity (m/s), acceleration (m/s²) at time t within the piece."""
        tau = min(max(t - self.t0, 0.0), self.duration)
        return self.x0 + self.v0 * tau + 0.5 * self.a * tau * tau, self.v0 + self.a * tau, self.a


def plan_axis(t0: float, x0: float, v0: float, target: float, v_max: float, a_max: float) -> list[Piece]:
    """Time-optimal pieces taking one axis from (x0, v0) at t0 to rest at ``target``.

    v_max (m/s) > 0 may be +inf only together with an instantaneous jump (handled by the
    caller); a_max (m/s²) > 0. The final piece ends exactly at the target (its end position is
    set, not accumulated, so rounding cannot leave the stage short of it).
    """
    pieces: list[Piece] = []
    t, x, v = t0, x0, v0
    d = target - x
    # 1. If moving away from the target, or too fast to stop before it, brake to rest first.
    stop = v * abs(v) / (2 * a_max)
    if (v != 0.0) and (np.sign(v) != np.sign(d) or abs(stop) > abs(d)):
        dur = abs(v) / a_max
        a = -np.sign(v) * a_max
        pieces.append(Piece(t, dur, x, v, a))
        x, v, _ = pieces[-1].at(t + dur)
        v = 0.0
        t += dur
        d = target - x
    if d == 0.0:
        return pieces
    s = np.sign(d)
    dist, u = abs(d), s * v  # in the move's direction: u >= 0 now
    # 2. Peak speed of an accelerate–decelerate profile, capped by v_max.
    vp = min(v_max, math.sqrt(a_max * dist + 0.5 * u * u))
    if u > v_max:  # the new command is slower than the current motion: slow down first
        vp = v_max
    if not vp > 0.0:
        return pieces  # |d| ~ 1e-308 m: a_max·|d| underflows, no profile is representable
    d_acc = abs(vp * vp - u * u) / (2 * a_max)
    d_dec = vp * vp / (2 * a_max)
    # A triangular profile (peak below v_max) has no cruise: d_acc + d_dec = dist exactly, and
    # its rounding residue (≈ 1e-23 m) would make a cruise piece of ≈ 1e-19 s — a breakpoint,
    # hence a coupled segment one ulp of t long, for nothing.
    d_cruise = max(dist - d_acc - d_dec, 0.0) if vp >= v_max else 0.0
    t_acc = abs(vp - u) / a_max
    if t_acc > 0:
        pieces.append(Piece(t, t_acc, x, s * u, s * a_max * np.sign(vp - u)))
        t += t_acc
        x += s * d_acc
    if d_cruise > 0:
        pieces.append(Piece(t, d_cruise / vp, x, s * vp, 0.0))
        t += d_cruise / vp
        x += s * d_cruise
    t_dec = vp / a_max
    if t_dec > 0:
        # Start the braking piece where it must start to stop exactly on the target.
        pieces.append(Piece(t, t_dec, target - s * d_dec, s * vp, -s * a_max))
    return pieces


def resolve_target(position, target, relative: bool) -> tuple[float, float, float]:
    """The absolute stage target (m) a command means, from the stage ``position`` (m) now.

    target: (x, y, z) with None for an axis the command leaves alone; relative: the values are
    displacements from ``position`` (None = 0), else absolute positions (None = stay).
    """
    if relative:
        return tuple(float(position[k] + (target[k] or 0.0)) for k in range(3))
    return tuple(float(position[k] if target[k] is None else target[k]) for k in range(3))


@dataclass
class Stage:
    """Three-axis stage: position u = (u_x, u_y, u_z) of the beam root, m.

    travel_min/max (m) per axis; a_max (m/s²) the acceleration limit of every axis.
    """

    position0: tuple[float, float, float]
    a_max: float
    travel_min: tuple[float, float, float]
    travel_max: tuple[float, float, float]
    _pieces: list[list[Piece]] = field(default_factory=lambda: [[], [], []])
    _rest: list[float] = field(default_factory=list)
    # From _t_stop on every axis is at rest, at _at_rest (read-only position, velocity and
    # acceleration arrays): state() is called several times per advance() segment, and a
    # stage at rest is the common case. Renewed by _changed() whenever the pieces change.
    _t_stop: float = field(default=-math.inf, compare=False, repr=False)
    _at_rest: tuple = field(default=(), compare=False, repr=False)

    def __post_init__(self):
        self._rest = list(self.position0)
        self._changed()

    def _changed(self) -> None:
        self._t_stop = max((ps[-1].t0 + ps[-1].duration for ps in self._pieces if ps),
                           default=-math.inf)
        arrays = (np.array(self._rest, dtype=float), np.zeros(3), np.zeros(3))
        for a in arrays:
            a.flags.writeable = False
        self._at_rest = arrays

    def reset(self) -> None:
        """Back to the initial position, at rest."""
        self._pieces = [[], [], []]
        self._rest = list(self.position0)
        self._changed()

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position m, velocity m/s, acceleration m/s²) of all three axes at time t.

        At rest (t at or after the last piece's end) the arrays are shared and read-only."""
        if t >= self._t_stop:
            return self._at_rest  # exactly the targets, no accumulated rounding
        pos, vel, acc = np.empty(3), np.zeros(3), np.zeros(3)
        for k in range(3):
            ps = self._pieces[k]
            if not ps or t >= ps[-1].t0 + ps[-1].duration:
                pos[k] = self._rest[k]  # at rest: exactly the target, no accumulated rounding
                continue
            for p in ps:
                if t < p.t0 + p.duration:
                    pos[k], vel[k], acc[k] = p.at(t)
                    break
        return pos, vel, acc

    def moving(self, t: float) -> bool:
        """True while any axis has a piece running at time t."""
        return t < self._t_stop

    def get_state(self) -> tuple:
        """The running pieces and rest positions, a copy (pieces are immutable)."""
        return ([list(ps) for ps in self._pieces], list(self._rest))

    def set_state(self, state: tuple) -> None:
        """Restore a ``get_state`` copy."""
        pieces, rest = state
        self._pieces = [list(ps) for ps in pieces]
        self._rest = list(rest)
        self._changed()

    def moving_axes(self, t: float) -> str:
        """The axes ("x", "y", "z") with a piece running at time t (s), "" at rest."""
        if t >= self._t_stop:
            return ""
        return "".join(name for name, ps in zip("xyz", self._pieces, strict=True)
                       if ps and t < ps[-1].t0 + ps[-1].duration)

    def stop_time(self) -> float:
        """Time (s) at which the last piece of any axis ends (running or finished); −inf when
        no axis has a piece (none commanded to move since the last reset, jump or restore)."""
        return self._t_stop

    def command(self, t: float, target: tuple[float, float, float], max_speed: float) -> None:
        """Start a move at time t to ``target`` (m) at ``max_speed`` (m/s, +inf = jump).

        The caller has validated the target against the travel limits (``check_target``).
        """
        pos, vel, _ = self.state(t)
        for k in range(3):
            if math.isinf(max_speed):
                self._pieces[k] = []
                self._rest[k] = target[k]
                continue
            pieces = plan_axis(t, pos[k], vel[k], target[k], max_speed, self.a_max)
            self._pieces[k] = pieces
            self._rest[k] = pos[k] if not pieces else target[k]
        self._changed()

    def stop(self, t: float) -> None:
        """Brake every moving axis at time t at the acceleration limit a_max, to rest where it
        comes to a stop (one constant-deceleration piece of |v|/a_max s per moving axis); an
        axis at rest stays where it is."""
        pos, vel, _ = self.state(t)
        for k in range(3):
            v = float(vel[k])
            if v == 0.0:
                self._pieces[k] = []
                self._rest[k] = float(pos[k])
                continue
            p = Piece(t, abs(v) / self.a_max, float(pos[k]), v, -math.copysign(self.a_max, v))
            self._pieces[k] = [p]
            self._rest[k] = p.at(t + p.duration)[0]
        self._changed()

    def check_target(self, target) -> str | None:
        """A message naming the axis, value and limit when ``target`` is outside the travel."""
        for k, name in enumerate("xyz"):
            v = target[k]
            if not (self.travel_min[k] <= v <= self.travel_max[k]):
                return (f"target.{name} = {float(v)!r} m is outside the stage travel "
                        f"[{self.travel_min[k]}, {self.travel_max[k]}] m")
        return None

    def breakpoints(self, t_from: float, t_to: float) -> list[float]:
        """Times in (t_from, t_to) where any axis's acceleration changes (s), sorted."""
        if not (self._pieces[0] or self._pieces[1] or self._pieces[2]):
            return []
        out = set()
        for ps in self._pieces:
            for p in ps:
                for tb in (p.t0, p.t0 + p.duration):
                    if t_from < tb < t_to:
                        out.add(tb)
        return sorted(out)
