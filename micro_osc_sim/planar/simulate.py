"""The planar simulator: owns time, steps the planar vector field with SciPy's Radau IIA
(order 5, L-stable) and switches the hybrid states at located events (docs/planar.md).

Between two events the state X (``planar.layout``) follows ``planar.equations.rhs`` with the
interface states, friction regimes and histories frozen; the fingers' inputs (stage tracks,
drives) are constant polynomials between the stages' breakpoints and the commands, where the
integration restarts. After every accepted step the event values (``event_values``) are
checked; a sign change is located by bisection on Radau's own dense output (the collocation
polynomial, of the method's order), the state set there and the transition applied:

* an interface transition (``interfaces.states.settle_state``): a CONTACT entry latches the
  closing speed and starts a stick with ξ = 0, a CONTACT exit ends the tangential contact;
* stick → slip where μN − |F_t| reaches 0 (the slip's direction the one the spring force
  resisted), slip → stick where the slip velocity reaches 0 (ξ = 0); rolling likewise, on
  δ_r N − |M_r| and the spin ω (φ = 0).

Each contact's history (the largest indentation, ``interfaces.states.updated_history``) is
updated at step ends, as the y-only integrators do. The sphere's position is integrated
relative to its value at the last restart, so the error control sees nanometres, not the
0.2 mm coordinate; tolerances: rtol, and atol (m) on lengths, atol·Ω on speeds, atol/r0 on
angles (Ω the model's omega_scale, rad/s).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import Radau

from micro_osc_sim.beam.stage import Stage
from micro_osc_sim.blas import one_blas_thread
from micro_osc_sim.errors import SimulationError
from micro_osc_sim.interfaces.states import CONTACT, STATE_NAMES, settle_state, updated_history
from micro_osc_sim.planar.equations import (
    C_FN,
    C_FT,
    C_G,
    C_GD,
    C_MR,
    C_N,
    C_VT,
    N_CROW,
    N_EVENTS,
    contact_rows,
    event_values,
    finger_point,
    mode_offset,
    rhs,
)
from micro_osc_sim.planar.friction import SLIP, STICK
from micro_osc_sim.planar.layout import (
    G_FINGER,
    I_DIR,
    I_DMAX,
    I_MODE,
    I_RDIR,
    I_RMODE,
    I_STATE,
    I_VIMP,
    KIND_FINGER,
    M_FINGER,
    M_PHI,
    M_PHIL,
    N_INPUT,
    N_IST,
    N_SPHERE,
    S_M,
    S_R0,
    T_MU,
    T_ROLL,
    U_AY,
    U_AZ,
    U_DIR,
    U_KV,
    U_OM,
    U_PH,
    U_T0,
    U_VY0,
    U_VZ0,
    U_Y0,
    U_Z0,
    X_OM,
    X_TH,
    X_VZ,
    X_Y,
    X_Z,
)
from micro_osc_sim.planar.model import DIRECTIONS, PlanarModel

#: Relative width (of the step) to which an event time is bisected.
EVENT_XTOL = 1e-12
#: Most transitions applied at one instant before the simulator gives up (chattering).
MAX_SETTLE = 8
#: A Zeno chatter: CHATTER_EVENTS transitions within CHATTER_WINDOW s stop the run.
CHATTER_EVENTS = 1000
CHATTER_WINDOW = 1e-9


class StageJumpRefused(ValueError):
    """An instantaneous stage move refused because it would put a finger into the sphere:
    ``finger`` and ``reason`` (``PlanarSimulator.jump_overlap``)."""

    def __init__(self, finger: str, reason: str):
        super().__init__(f"{finger} stage: {reason}")
        self.finger, self.reason = finger, reason


@dataclass
class Drive:
    """A finger's drive: amplitude (V), frequency (Hz), phase (rad at t = 0), on/off, and the
    bending direction it excites ("y" or "z")."""

    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0
    enabled: bool = False
    direction: str = "y"


@dataclass
class PlanarEvent:
    """A transition: time (s), contact name, what changed ("interface" / "friction"), old and
    new state names, the closing speed at a CONTACT entry (m/s)."""

    t: float
    contact: str
    what: str
    old: str
    new: str
    v_imp: float = 0.0


@dataclass
class Counters:
    """Accepted steps, restarts (events, breakpoints), function evaluations."""

    steps: int = 0
    restarts: int = 0
    nfev: int = 0


def _vector_field(m: PlanarModel, inputs: np.ndarray, ist: np.ndarray, xref: np.ndarray):
    """SciPy's fun(t, d) for X = xref + d (``planar.equations.rhs``), the hybrid states ist and
    the fingers' inputs held (the caller restarts the solver when either changes)."""
    rows = np.zeros((m.n_contacts, N_CROW))
    args = (m.sphere, m.kind, m.geom, m.pairs, m.tangential, m.modes, inputs, ist, m.air, rows)

    def fun(t, d):
        out = np.empty_like(d)
        rhs(t, xref + d, *args, out)
        return out

    return fun


@dataclass
class PlanarSimulator:
    """The planar twin: state (t, X, hybrid states), the fingers' stages and drives, samples.

    x0: initial X (``planar.layout``); ist0: initial (K, N_IST) hybrid states; dt_sample (s):
    the output period.
    """

    model: PlanarModel
    x0: np.ndarray
    ist0: np.ndarray
    dt_sample: float = 1e-5
    t: float = 0.0
    x: np.ndarray = field(init=False)
    ist: np.ndarray = field(init=False)
    stages: list = field(init=False)
    drives: list = field(init=False)
    samples: list = field(init=False, default_factory=list)
    events: list = field(init=False, default_factory=list)
    counters: Counters = field(init=False, default_factory=Counters)
    laser_zero: float = field(init=False, default=0.0)

    def __post_init__(self):
        m = self.model
        self.x = np.array(self.x0, dtype=float)
        self.ist = np.array(self.ist0, dtype=float)
        n_x = mode_offset(m.n_contacts) + 2 * m.n_modes
        if self.x.shape != (n_x,) or self.ist.shape != (m.n_contacts, N_IST):
            raise ValueError(f"planar state: X must have {n_x} entries and ist shape "
                             f"({m.n_contacts}, {N_IST}); got {self.x.shape}, {self.ist.shape}")
        self.stages = [Stage(tuple(f.stage_start), f.a_max, tuple(f.travel_min),
                             tuple(f.travel_max)) for f in m.fingers]
        self.drives = [Drive() for _ in m.fingers]
        self._h = None
        self._rows = np.zeros((m.n_contacts, N_CROW))
        self._k_next = 0
        self._atol = self._atol_vector()
        # The smallest force that matters: one that moves the sphere by its length tolerance
        # (atol + rtol L) within 1/Ω: m (atol + rtol L) Ω² (N).
        self.force_tolerance = float(m.sphere[S_M] * self._atol[X_VZ] * m.omega_scale)
        # The meter reads relative displacement, zeroed on its first sample (sensors.laser).
        self.laser_zero = self.laser_y(self.t, self.x, self._inputs(self.t))

    # ---- inputs -----------------------------------------------------------------------------

    def move_stage(self, finger: str, target: tuple, max_speed: float) -> None:
        """Start finger's stage moving at the current time to target (x, y, z) m at max_speed
        (m/s; inf = jump). Refused with a message naming the axis when outside the travel
        (ValueError), and a jump into the sphere (``jump_overlap``) with StageJumpRefused and a
        PlanarEvent what "rejected" (contact = the finger, new = the reason)."""
        fi = self.model.finger_index(finger)
        st = self.stages[fi]
        target = tuple(float(v) for v in target)
        why = st.check_target(target)
        if why:
            raise ValueError(f"{finger} stage: {why}")
        if math.isinf(max_speed):
            why = self.jump_overlap(fi, target)
            if why:  # the stage stays; the refusal is an event of the run
                self.events.append(PlanarEvent(self.t, finger, "rejected", "jump", why))
                raise StageJumpRefused(finger, why)
        st.command(self.t, target, float(max_speed))

    def jump_overlap(self, fi: int, target: tuple) -> str | None:
        """Why an instantaneous move of finger fi's stage to target (x, y, z) m is refused, or
        None. A real stage cannot jump: a jump that would put the finger, deflected as it is
        now, deeper into the sphere than it is (a contact gap < 0 and smaller than now) would
        start a contact at a penetration no approach produces (the same rule as the y-only
        Simulator's, g_eo < 0)."""
        m = self.model
        ks = [k for k in range(m.n_contacts)
              if m.kind[k] == KIND_FINGER and int(m.geom[k, G_FINGER]) == fi]
        if not ks:
            return None
        before = self.rows_at(self.t, self.x)[:, C_G]
        trial = copy.deepcopy(self.stages[fi])  # the stage's own rule of where a jump ends
        trial.command(self.t, target, math.inf)
        stages = [trial if i == fi else st for i, st in enumerate(self.stages)]
        after = self.rows_at(self.t, self.x, self._inputs(self.t, stages))[:, C_G]
        for k in ks:
            if after[k] < 0.0 and after[k] < before[k]:
                return (f"an instantaneous move to {target} m would put the finger "
                        f"{-after[k]:.3g} m into the sphere (contact {m.contact_names[k]} gap "
                        f"{after[k]:.3g} m < 0, now {before[k]:.3g} m; the finger's deflection "
                        f"now included); use a finite max_speed")
        return None

    def set_drive(self, finger: str, amplitude: float, frequency: float, phase: float = 0.0,
                  enabled: bool = True, direction: str = "y") -> None:
        """Set finger's drive from now on (V, Hz, rad: the sine's phase at t = 0; direction
        "y" or "z", the bending direction it excites)."""
        fi = self.model.finger_index(finger)
        if not self.model.fingers[fi].piezo and enabled and amplitude > 0.0:
            raise ValueError(f"{finger}: this finger has no piezo to drive")
        if direction not in DIRECTIONS:
            raise ValueError(f"{finger}: drive direction {direction!r} must be 'y' or 'z'")
        self.drives[fi] = Drive(float(amplitude), float(frequency), float(phase), bool(enabled),
                                direction)

    def zero_laser(self) -> None:
        """Zero the laser meter at its current reading (the VL10 reads relative displacement)."""
        self.laser_zero = self.laser_y(self.t, self.x, self._inputs(self.t))

    def _inputs(self, t0: float, stages: list | None = None) -> np.ndarray:
        """The fingers' input rows at t0 (s) from their stages (``stages``, else the
        simulator's) and drives."""
        m = self.model
        inp = np.zeros((len(m.fingers), N_INPUT))
        stages = self.stages if stages is None else stages
        for fi, (f, st, dr) in enumerate(zip(m.fingers, stages, self.drives, strict=True)):
            pos, vel, acc = st.state(t0)
            row = inp[fi]
            row[U_T0] = t0
            row[U_Z0], row[U_VZ0], row[U_AZ] = pos[2], vel[2], acc[2]
            row[U_Y0], row[U_VY0], row[U_AY] = pos[1], vel[1], acc[1]
            if dr.enabled:
                row[U_KV] = f.k_mv * dr.amplitude
                row[U_OM] = 2.0 * math.pi * dr.frequency
                row[U_PH] = dr.phase
                row[U_DIR] = float(DIRECTIONS.index(dr.direction))
        return inp

    # ---- evaluation ---------------------------------------------------------------------------

    def _atol_vector(self) -> np.ndarray:
        """SciPy's absolute tolerance per component: the y-only kernel's error scales, a length
        atol + rtol·L (L the model's length_scale, m) on lengths, times Ω on speeds (Ω the
        omega_scale, rad/s), over r0 on angles, over |φ_n(x_c)| on modal coordinates."""
        m = self.model
        a, om, r0 = m.atol + m.rtol * m.length_scale, m.omega_scale, m.sphere[S_R0]
        n_k, n_m = m.n_contacts, m.n_modes
        v = np.empty(mode_offset(n_k) + 2 * n_m)
        v[0:2] = a
        v[2] = a / r0
        v[3:5] = a * om
        v[5] = a * om / r0
        v[N_SPHERE:N_SPHERE + n_k] = a
        v[N_SPHERE + n_k:N_SPHERE + 2 * n_k] = a / r0
        phi = np.abs(m.modes[:, M_PHI]) if n_m else np.zeros(0)
        q0 = mode_offset(n_k)
        v[q0:q0 + n_m] = a / np.maximum(phi, 1e-300)
        v[q0 + n_m:] = a * om / np.maximum(phi, 1e-300)
        return v

    def rows_at(self, t: float, x: np.ndarray, inputs: np.ndarray | None = None) -> np.ndarray:
        """The contacts' evaluation (``planar.equations.contact_rows``) at (t, X), a copy."""
        m = self.model
        inputs = self._inputs(t) if inputs is None else inputs
        rows = np.zeros((m.n_contacts, N_CROW))
        contact_rows(t, x, m.sphere, m.kind, m.geom, m.pairs, m.tangential, m.modes, inputs,
                     self.ist, m.air, rows)
        return rows

    def finger_points(self, t: float, x: np.ndarray | None = None) -> np.ndarray:
        """(z, y) of each finger's deflected contact point (m) at t (s), shape (F, 2)."""
        m = self.model
        x = self.x if x is None else x
        inp = self._inputs(t)
        out = np.zeros((len(m.fingers), 2))
        for fi in range(len(m.fingers)):
            pz, py, _, _ = finger_point(fi, t, x, m.modes, inp, m.n_contacts)
            out[fi] = pz, py
        return out

    def _events(self, t, x, inputs) -> np.ndarray:
        m = self.model
        contact_rows(t, x, m.sphere, m.kind, m.geom, m.pairs, m.tangential, m.modes, inputs,
                     self.ist, m.air, self._rows)
        out = np.empty(N_EVENTS * m.n_contacts)
        event_values(self._rows, m.pairs, m.tangential, self.ist, x[X_OM], self.force_tolerance,
                     m.sphere[S_R0], out)
        return out

    # ---- time ---------------------------------------------------------------------------------

    def advance(self, t_end: float) -> None:
        """Integrate to t_end (s), restarting at every stage breakpoint. On one BLAS thread
        (``micro_osc_sim.blas``): the same bits in every front end."""
        if not t_end >= self.t:
            raise ValueError(f"advance: t_end = {t_end!r} s is before the current time {self.t} s")
        with one_blas_thread():
            while self.t < t_end:
                cuts = [t_end]
                for st in self.stages:
                    cuts += st.breakpoints(self.t, t_end)
                t_cut = min(cuts)
                self._integrate_piece(t_cut)

    def _integrate_piece(self, t_end: float) -> None:
        """Integrate with constant inputs to t_end, restarting at located events."""
        m = self.model
        inputs = self._inputs(self.t)
        self.settle(inputs)
        while self.t < t_end:
            xref = self.x.copy()
            xref[N_SPHERE:] = 0.0  # the sphere's position and angle relative to the restart
            xref[X_TH] = 0.0
            xref[X_VZ:X_OM + 1] = 0.0
            fun = _vector_field(m, inputs, self.ist, xref)

            d0 = self.x - xref
            first = None if self._h is None else min(self._h, t_end - self.t)
            solver = Radau(fun, self.t, d0, t_end, rtol=m.rtol, atol=self._atol,
                           first_step=first)
            ev_prev = self._events(self.t, self.x, inputs)
            restarted = False
            while solver.status == "running":
                t_old = solver.t
                # SciPy's finite-difference Jacobian grows its increment without bound on a
                # column the field does not depend on (a frozen stick state): harmless.
                with np.errstate(over="ignore"):
                    msg = solver.step()
                if solver.status == "failed":
                    raise SimulationError(solver.t, self._states_text(), "Radau failed",
                                          str(msg))
                self.counters.steps += 1
                self._h = solver.step_size if solver.step_size else self._h
                x_new = xref + solver.y
                ev_new = self._events(solver.t, x_new, inputs)
                # Fired: reached ≤ 0 from above. (A value that starts at 0 — a stick's bound
                # at first touch — fires once it has been positive; a contact that starts
                # sliding starts in slip, ``_settle_contact``.)
                fired = np.nonzero((ev_new <= 0.0) & (ev_prev > 0.0))[0]
                dense = solver.dense_output()
                if fired.size:
                    t_ev = self._locate(dense, xref, inputs, ev_prev, fired, t_old, solver.t)
                    x_ev = xref + dense(t_ev)
                    self._record(dense, xref, inputs, t_old, t_ev)
                    self.t, self.x = t_ev, x_ev
                    self._update_histories(inputs)
                    self.settle(inputs)
                    self._guard_chatter()
                    self.counters.restarts += 1
                    restarted = True
                    break
                self._record(dense, xref, inputs, t_old, solver.t)
                self.t, self.x = solver.t, x_new
                # _events left the contacts evaluated at (t, X) in self._rows: no second pass.
                self._update_histories(inputs, self._rows)
                ev_prev = ev_new
            self.counters.nfev += solver.nfev
            if not restarted:
                self.t = t_end
        self.t = t_end

    def _locate(self, dense, xref, inputs, ev_prev, fired, t_lo, t_hi) -> float:
        """Earliest crossing time (s) of the fired event values on the dense output: bisection
        to EVENT_XTOL of the step, returning the first time where one is ≤ 0."""
        lo, hi = t_lo, t_hi
        width = max(t_hi - t_lo, 1e-300)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if hi - lo <= EVENT_XTOL * width or not lo < mid < hi:  # to the float's resolution
                break
            ev = self._events(mid, xref + dense(mid), inputs)[fired]
            if np.any(ev <= 0.0):
                hi = mid
            else:
                lo = mid
        return hi

    def _update_histories(self, inputs, rows: np.ndarray | None = None) -> None:
        """Each contact's history at the current (t, X) (rows: the contacts evaluated there,
        else evaluated now)."""
        if rows is None:
            rows = self.rows_at(self.t, self.x, inputs)
        for k in range(self.model.n_contacts):
            self.ist[k, I_DMAX] = updated_history(int(self.ist[k, I_STATE]), rows[k, C_G],
                                                  self.ist[k, I_DMAX], self.model.pairs[k])

    def _guard_chatter(self) -> None:
        """Refuse to go on when transitions pile up at one instant (a Zeno chatter): more
        than CHATTER_EVENTS events within CHATTER_WINDOW s."""
        ev = self.events
        if len(ev) > CHATTER_EVENTS and ev[-1].t - ev[-CHATTER_EVENTS].t < CHATTER_WINDOW:
            last = ev[-CHATTER_EVENTS:]
            kinds = sorted({f"{e.contact} {e.what}" for e in last})
            raise SimulationError(self.t, self._states_text(), "the hybrid states chatter",
                                  f"{CHATTER_EVENTS} transitions within "
                                  f"{ev[-1].t - ev[-CHATTER_EVENTS].t:.3g} s: "
                                  f"{', '.join(kinds)}")

    def settle(self, inputs=None) -> None:
        """Apply every transition due at the current (t, X) until none is (``MAX_SETTLE``)."""
        m = self.model
        inputs = self._inputs(self.t) if inputs is None else inputs
        for _ in range(MAX_SETTLE):
            rows = self.rows_at(self.t, self.x, inputs)
            changed = False
            for k in range(m.n_contacts):
                changed |= self._settle_contact(k, rows[k])
            if not changed:
                return
        raise SimulationError(self.t, self._states_text(), "the transitions do not settle",
                              f"{MAX_SETTLE} rounds")

    def _states_text(self) -> str:
        return ", ".join(f"{n} {'/'.join(v)}" for n, v in self.state_names().items())

    def _settle_contact(self, k: int, row: np.ndarray) -> bool:
        m = self.model
        ist = self.ist[k]
        old = int(ist[I_STATE])
        new = int(settle_state(old, row[C_G], m.pairs[k]))
        name = m.contact_names[k]
        if new != old:
            ist[I_STATE] = new
            if new == CONTACT or old == CONTACT:
                ist[I_MODE] = ist[I_RMODE] = STICK
                self.x[N_SPHERE + k] = self.x[N_SPHERE + m.n_contacts + k] = 0.0
            if new == CONTACT:
                ist[I_VIMP] = -row[C_GD]
                # A contact that touches sliding (rolling) starts in slip: at first touch the
                # bound μN is 0, so any slip velocity above the solver's velocity scale slides.
                v_tol = self._atol[X_VZ]
                for i_mode, i_dir, rate in ((I_MODE, I_DIR, row[C_VT]),
                                            (I_RMODE, I_RDIR, self.x[X_OM] * m.sphere[S_R0])):
                    if abs(rate) > v_tol:
                        ist[i_mode] = SLIP
                        ist[i_dir] = math.copysign(1.0, rate)
            self.events.append(PlanarEvent(self.t, name, "interface", STATE_NAMES[old],
                                           STATE_NAMES[new], ist[I_VIMP]))
            return True
        if old != CONTACT:
            return False
        n_k = m.n_contacts
        tan = m.tangential[k]
        # (regime column, direction column, X index, bound, load, rate, what) of sliding and
        # of rolling: the same stick-slip rule on each.
        for i_mode, i_dir, ix, coef, load, rate, what in (
                (I_MODE, I_DIR, N_SPHERE + k, tan[T_MU], row[C_FT], row[C_VT], "friction"),
                (I_RMODE, I_RDIR, N_SPHERE + n_k + k, tan[T_ROLL], row[C_MR], self.x[X_OM],
                 "rolling")):
            if coef == 0.0:  # frictionless / rolling freely: no regimes
                continue
            bound = coef * max(row[C_N], 0.0)
            if int(ist[i_mode]) == STICK and bound - abs(load) <= 0.0 and (
                    load != 0.0 or rate != 0.0):
                ist[i_mode] = SLIP
                # The slip goes the way the stick's spring was resisting.
                ist[i_dir] = -math.copysign(1.0, load) if load != 0.0 else math.copysign(1.0,
                                                                                          rate)
                self.events.append(PlanarEvent(self.t, name, what, "STICK", "SLIP"))
                return True
            f_tol = self.force_tolerance * (1.0 if what == "friction" else m.sphere[S_R0])
            if int(ist[i_mode]) == SLIP and rate * ist[i_dir] <= 0.0 and bound >= f_tol:
                ist[i_mode] = STICK
                self.x[ix] = 0.0
                self.events.append(PlanarEvent(self.t, name, what, "SLIP", "STICK"))
                return True
        return False

    # ---- outputs ------------------------------------------------------------------------------

    def _record(self, dense, xref, inputs, t_lo, t_hi) -> None:
        """Samples at the multiples of dt_sample in (t_lo, t_hi] (the first at t = 0)."""
        dt = self.dt_sample
        while True:
            ts = self._k_next * dt
            if ts > t_hi * (1.0 + 1e-15):
                return
            if ts >= t_lo:
                x = xref + dense(min(max(ts, t_lo), t_hi))
                self.samples.append(self._sample(ts, x, inputs))
            self._k_next += 1

    def laser_y(self, t: float, x: np.ndarray, inputs: np.ndarray) -> float:
        """What the laser meter reads before its zero (m): the pushing finger's (finger 0)
        stage y plus its vertical modes' deflection at the laser spot, Σ φ_n(x_L) q_n."""
        m = self.model
        if not m.fingers:
            return 0.0
        inp = inputs[0]
        tau = t - inp[U_T0]
        y = inp[U_Y0] + inp[U_VY0] * tau + 0.5 * inp[U_AY] * tau * tau
        q0 = mode_offset(m.n_contacts)
        for i in range(m.n_modes):
            if int(m.modes[i, M_FINGER]) == 0:
                y += m.modes[i, M_PHIL] * x[q0 + i]
        return y

    def _sample(self, t, x, inputs) -> np.ndarray:
        rows = self.rows_at(t, x, inputs)
        pts = [self.laser_y(t, x, inputs) - self.laser_zero]
        for fi in range(len(self.model.fingers)):
            pz, py, _, _ = finger_point(fi, t, x, self.model.modes, inputs, self.model.n_contacts)
            pts += [pz, py]
        per = []
        for k in range(self.model.n_contacts):
            per += [rows[k, C_G], self.ist[k, I_STATE], rows[k, C_FN], rows[k, C_N],
                    rows[k, C_FT], rows[k, C_MR], self.ist[k, I_MODE], self.ist[k, I_RMODE]]
        return np.array([t, *x[:N_SPHERE], pts[0], *per, *pts[1:]])

    def sample_columns(self) -> list[str]:
        """Names of a sample row's columns (SI units in ``docs/planar.md``)."""
        cols = ["t", "z", "y", "theta", "v_z", "v_y", "omega"]
        for name in self.model.contact_names:
            cols += [f"{name}.gap", f"{name}.state", f"{name}.force", f"{name}.load",
                     f"{name}.friction", f"{name}.rolling_moment", f"{name}.stick",
                     f"{name}.roll_stick"]
        for f in self.model.fingers:
            cols += [f"{f.name}.z", f"{f.name}.y"]
        return cols[:7] + ["laser"] + cols[7:]

    def trace(self) -> dict:
        """The samples as named columns (arrays)."""
        arr = np.array(self.samples) if self.samples else np.zeros((0, len(self.sample_columns())))
        return {c: arr[:, i] for i, c in enumerate(self.sample_columns())}

    def state_names(self) -> dict:
        """Each contact's interface state and friction regime now."""
        out = {}
        for k, name in enumerate(self.model.contact_names):
            s = int(self.ist[k, I_STATE])
            sliding, rolling = ("STICK" if int(self.ist[k, col]) == STICK else "SLIP"
                                for col in (I_MODE, I_RMODE))
            out[name] = ((STATE_NAMES[s], sliding, rolling) if s == CONTACT
                         else (STATE_NAMES[s], "-", "-"))
        return out


__all__ = ["PlanarSimulator", "PlanarEvent", "Drive", "X_Z", "X_Y"]
