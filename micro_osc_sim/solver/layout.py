"""Every flat parameter block the compiled integrators take, named in one place, with units.

numba kernels take plain float arrays; these indices give their fields names. A new field is
added here and nowhere else. Blocks:

* ``K_*`` — segment constants ``cst`` (built by ``solver.integrators.segment_constants``
  from the Model, the State and the segment's inputs; read-only in every kernel),
* ``S_*`` — columns of a sample row (what the integrators write at every laser sample),
* ``E_*`` — energy accumulators (J), ``C_*`` — counters (see ``Counters``),
* ``PP_*`` — the air-film PDE parameters, ``FB_*`` — the in/out coupling-force block,
* ``STATUS_*`` — what a segment call returns.
"""

from __future__ import annotations

import numpy as np

# ---- segment constants cst (read-only in the kernels) ---------------------------------------
K_KV = 0          # k_mv·V_amp, piezo moment amplitude (N·m); 0 with the drive off
K_OM = 1          # drive angular frequency Ω (rad/s)
K_PH = 2          # drive phase φ (rad)
K_MO = 3          # sphere mass m_o (kg)
K_R0 = 4          # sphere radius r0 (m)
K_YS = 5          # substrate top y_s (m)
K_GRAV = 6        # gravity (m/s², +y)
K_UNDER = 7       # 1: the sphere is under the beam's footprint (the eo interface acts)
K_AIR_EO = 8      # 1: quasi-static air film on eo in FLYING
K_FILMS_EO = 9    # h_le + h_lo (m)
K_FILMS_OS = 10   # h_lo + h_ls (m)
K_RTOL = 11       # relative tolerance (–)
K_ATOL = 12       # absolute tolerance (m; Ω·atol for velocities)
K_L = 13          # length scale of the error norm (m)
K_V = 14          # velocity scale of the error norm (m/s)
K_HMAX = 15       # largest step (s)
K_TREF = 16       # start of the segment, where the stage track below is anchored (s)
K_UY0 = 17        # stage u_y at K_TREF (m)
K_VY0 = 18        # stage u̇_y at K_TREF (m/s)
K_AY = 19         # stage ü_y over the segment (m/s², constant)
K_C = 20          # Kelvin–Voigt damping time C (s)
K_HMIN = 21       # smallest step (s)
K_PDE = 22        # 1: the eo air film is the PDE (default integrator only)
K_PDE_HMAX = 23   # above this air gap the quasi-static film replaces the PDE (m)
K_MAXSTEPS = 24   # accepted steps after which a call returns STATUS_FULL (progress check)
K_ENERGY = 25     # 1: integrate the energy balance (a diagnostic)
# Rest check at window boundaries (default integrator): every multiple of K_WINDOW s the call
# returns STATUS_WINDOW if the sphere rests on the substrate (os CONTACT, eo FLYING, |v_o| <
# K_REST_V, |y_o − K_YREST| < K_REST_Y), where the caller decides whether to skip integrating
# it; K_WINDOW = 0: no check (the call runs to t_end).
K_WINDOW = 26     # window length (s), 0 = none
K_YREST = 27      # resting sphere centre y_o on the substrate (m)
K_REST_V = 28     # rest speed bound (m/s)
K_REST_Y = 29     # rest offset bound (m)
N_CST = 30

# ---- the in/out coupling-force block fb ------------------------------------------------------
FB_F = 0          # F_b at the current time (N), consistent with the state
FB_DFAIR = 1      # air-film PDE correction F_pde − F_qs held over the next step (N)
N_FB = 2

# ---- air-film PDE parameters -----------------------------------------------------------------
PP_R0, PP_HLO, PP_MU, PP_PA, PP_LAM = range(5)  # r0, h_lo (m), μ_air (Pa·s), p_a (Pa), λ (m)
N_PP = 5

# ---- sample row columns ----------------------------------------------------------------------
S_T = 0           # time (s)
S_YL = 1          # y_L, beam at the laser spot (m)
S_YB = 2          # y_b, end-effector surface at x_c (m)
S_YO = 3          # y_o, sphere centre (m)
S_VO = 4          # v_o (m/s)
S_GEO = 5         # g_eo (m)
S_GOS = 6         # g_os (m)
S_FEO = 7         # F_eo = F_b, force on the beam (N)
S_FOS = 8         # F_os, force on the sphere from the substrate interface (N)
S_SEO = 9         # s_eo state
S_SOS = 10        # s_os state
N_SCOL = 11

# ---- event rows: (t s, interface 0 = eo / 1 = os, old state, new state, v_imp m/s) -----------
N_EVCOL = 5

# ---- energy accumulators (J) -----------------------------------------------------------------
E_PIEZO, E_STAGE, E_STRUCT, E_RES = 0, 1, 2, 3
E_EO = 4          # + state: dissipation in the eo interface while FLYING (air) / DIVING / CONTACT
E_OS = 7          # + state
E_TRANSITION = 10  # energy released at state transitions (V_before − V_after)
N_ENERGY = 11

# ---- counters --------------------------------------------------------------------------------
C_STEPS, C_REJECT, C_NEWTON, C_EVENTS, C_FAIL_NEWTON = 0, 1, 2, 3, 4
C_BY_STATE = 5    # + 3 s_eo + s_os: accepted steps in each pair of interface states
N_COUNT = 14

# ---- what a segment call returns -------------------------------------------------------------
STATUS_DONE, STATUS_FULL, STATUS_FAIL, STATUS_WINDOW = 0, 1, 2, 3


class Counters:
    """Integrator counters by name, over the int64 array the kernels increment (``array``)."""

    def __init__(self, array: np.ndarray | None = None):
        self.array = np.zeros(N_COUNT, np.int64) if array is None else array

    @property
    def steps(self) -> int:
        """Accepted steps (the reference: right-hand-side evaluations)."""
        return int(self.array[C_STEPS])

    @property
    def rejected(self) -> int:
        """Steps rejected by the error test."""
        return int(self.array[C_REJECT])

    @property
    def newton_iterations(self) -> int:
        return int(self.array[C_NEWTON])

    @property
    def events(self) -> int:
        """Steps that ended in an interface transition."""
        return int(self.array[C_EVENTS])

    @property
    def failed_newton(self) -> int:
        return int(self.array[C_FAIL_NEWTON])

    @property
    def by_state(self) -> np.ndarray:
        """(3, 3) accepted steps by (s_eo, s_os)."""
        return self.array[C_BY_STATE:C_BY_STATE + 9].reshape(3, 3).copy()

    def copy(self) -> Counters:
        return Counters(self.array.copy())

    def __sub__(self, other: Counters) -> Counters:
        return Counters(self.array - other.array)

    def as_dict(self) -> dict[str, int]:
        """The scalar counters by name."""
        return {"steps": self.steps, "rejected_steps": self.rejected,
                "newton_iterations": self.newton_iterations, "events": self.events,
                "failed_newton": self.failed_newton}
