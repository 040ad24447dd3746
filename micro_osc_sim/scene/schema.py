"""The validated scene schema: every parameter of PHYSICS.md §2 with its unit and limits.

A scene is a TOML file whose tables mirror the classes below; every key has the paper's value
as default (PHYSICS.md §2), so a scene file states only what differs. Units are SI and
are listed per field (``unit`` in the JSON schema, and in docs/scene.md, generated from here
by ``python -m micro_osc_sim.scene.docs``).

Validation errors name the key, the value and the rule; ``scene.load`` adds the file.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

OMEGA_PAPER = 22607.0  # rad/s, the 4th bending mode, the paper's drive (eq. 44)


def F(default, unit: str, description: str, **limits):
    """A float field with its unit recorded in the schema."""
    return Field(default, description=description, json_schema_extra={"unit": unit}, **limits)


# The only strings a number field takes: how the recorder writes inf/nan in a bag's strict
# JSON (record.recorder.json_safe); every other string, and a bool, is refused.
_NUMBER_WORDS = frozenset({"inf", "-inf", "nan"})


def _number_shape(ann) -> str | None:
    """'number' if the annotation is a (possibly optional) int/float with no string choice,
    'numbers' for a tuple of those, else None."""
    args = typing.get_args(ann) if typing.get_origin(ann) in (typing.Union, types.UnionType) \
        else (ann,)
    if any(a is str or typing.get_origin(a) is Literal for a in args):
        return None
    if args == (bool,):
        return "bool"
    if any(a in (int, float) for a in args):
        return "number"
    for a in args:
        if typing.get_origin(a) is tuple and all(x in (int, float) for x in typing.get_args(a)):
            return "numbers"
    return None


def _refuse_non_number(v) -> None:
    if isinstance(v, bool):
        raise ValueError(f"must be a valid number, not a bool ({str(v).lower()})")
    if isinstance(v, str) and v not in _NUMBER_WORDS:
        raise ValueError("must be a valid number, not a string (write numbers without quotes)")


class Strict(BaseModel):
    """Base: unknown keys are errors, NaN/inf are rejected unless a field allows inf, and a
    number field takes no bool and no string (``duration = true``, ``duration = "0.01"``)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True)

    @field_validator("*", mode="before")
    @classmethod
    def _strict_numbers(cls, v, info):
        shape = _number_shape(cls.model_fields[info.field_name].annotation)
        if shape == "number":
            _refuse_non_number(v)
        elif shape == "bool" and not isinstance(v, bool):
            raise ValueError(f"must be true or false, not {type(v).__name__}")
        elif shape == "numbers" and isinstance(v, (list, tuple)):
            for x in v:
                _refuse_non_number(x)
        return v


class BeamCfg(Strict):
    """The copper end-effector beam, clamped on the stage at x = 0."""

    length: float = F(0.040, "m", "beam length l", gt=0, le=1.0)
    width: float = F(3.0e-3, "m", "beam width; the sphere interacts while |z offset| <= width/2",
                     gt=0)
    density: float = F(8.9e3, "kg/m^3", "beam density rho_b", gt=0)
    area: float = F(9.0e-7, "m^2", "beam cross-section A_b", gt=0)
    youngs_modulus: float = F(10.2e10, "Pa", "beam Young's modulus E_b", gt=0)
    second_moment: float = F(6.75e-15, "m^4", "beam second moment of area I_b", gt=0)
    lateral_second_moment: float = F(
        6.75e-13, "m^4", "second moment of area for bending across the width (z), the "
        "direction the finger swings in Fig. 1 (c)-(f) (planar scenes): thickness * width^3 / 12 "
        "of the 3 mm x 0.3 mm strip", gt=0)
    damping_c: float = F(1.87e-5, "s", "Kelvin-Voigt structural damping C, EI(1 + C d/dt)",
                         ge=0, le=1e-2)
    initial_state: Literal["rest", "steady"] = Field(
        "rest", description="beam at t = 0: at rest (the paper), or already in the steady "
        "oscillation of the initial drive (a bench that has been running)")


class PiezoCfg(Strict):
    """The PZT layer bonded over [x_start, x_end] = [l1, l2] (summed-layer section)."""

    x_start: float = F(1.0e-3, "m", "l1, start of the piezo along the beam", ge=0)
    x_end: float = F(3.0e-3, "m", "l2, end of the piezo along the beam", gt=0)
    density: float = F(7.65e3, "kg/m^3", "PZT density rho_p", gt=0)
    area: float = F(6.0e-7, "m^2", "PZT cross-section A_p", gt=0)
    youngs_modulus: float = F(6.2e10, "Pa", "PZT Young's modulus E_p", gt=0)
    second_moment: float = F(2.45e-14, "m^4", "PZT second moment of area I_p", gt=0)
    lateral_second_moment: float = F(
        6.75e-13, "m^4", "PZT second moment of area for bending across the width (z; planar "
        "scenes): thickness * width^3 / 12 of the 3 mm x 0.3 mm cell, centred on the strip", gt=0)
    k_mv: float | Literal["calibrate"] = Field(
        "calibrate", description="moment per volt k_mv (eq. 43), or 'calibrate'",
        json_schema_extra={"unit": "N*m/V"})
    calibration_amplitude: float = F(0.2e-6, "m", "free steady amplitude at x_c to calibrate to",
                                     gt=0)
    calibration_voltage: float = F(5.0, "V", "drive amplitude of the calibration point", gt=0)
    calibration_omega: float = F(OMEGA_PAPER, "rad/s", "drive frequency of the calibration point",
                                 gt=0)

    @field_validator("k_mv")
    @classmethod
    def _k_mv_positive(cls, v):
        if not isinstance(v, str) and not (math.isfinite(v) and v > 0):
            raise ValueError(f"must be a positive finite number or 'calibrate', got {v!r}")
        return v

    @model_validator(mode="after")
    def _span(self):
        if self.x_start >= self.x_end:
            raise ValueError(f"piezo.x_start = {self.x_start} m must be < piezo.x_end = "
                             f"{self.x_end} m (l1 < l2)")
        return self


#: Yield strength (Pa) of the copper surfaces (end-effector, substrate): annealed C11000 (ETP)
#: copper, the low end of its 0.2 % proof range 70-100 MPa (O60/O61 temper; C11000 technical data
#: sheet, https://www.shlionmetal.com/copper/c11000-copper-alloy-technical-data-sheet). Read only
#: under contact.solid_law = "elastic_plastic".
COPPER_YIELD_STRENGTH = 70e6


def _yield_field(default: float | None, description: str):
    """A surface's yield_strength field (Pa): one set of bounds for every surface (>= 0.1 MPa,
    far below any solid's: a smaller value divides by ~0 in the yield point; <= 10 GPa)."""
    return Field(default, ge=1e5, le=1e10, json_schema_extra={"unit": "Pa"},
                 description=description)


def _copper_yield(surface: str):
    """The yield_strength field of a copper surface (its default COPPER_YIELD_STRENGTH)."""
    return _yield_field(
        COPPER_YIELD_STRENGTH,
        f"yield strength sigma_y of the {surface} (copper; null = does not yield): "
        "annealed C11000 (ETP) copper, 0.2 % proof 70-100 MPa (O60/O61; cold-worked "
        "H02/H04/H08: 200/280/320 MPa; C11000 technical data sheet, "
        "shlionmetal.com/copper/c11000-copper-alloy-technical-data-sheet). Read "
        "only by contact.solid_law = 'elastic_plastic': the pair yields at the peak "
        "Hertz pressure C(nu) sigma_y of its softer surface (docs/"
        "physics_interfaces.md 'Elastic-plastic contact')")


class SurfaceCfg(Strict):
    """What differs between real surfaces, per surface (pair rules: ``solver.contacts``)."""

    contact_angle: float | None = Field(
        None, ge=0, lt=math.pi / 2, json_schema_extra={"unit": "rad"},
        description="water contact angle on this surface; unset: fluid.contact_angle (the "
                    "shorthand for every surface). contact.meniscus = printed: a pair of "
                    "unequal angles uses the angle whose cosine is the mean of the two; "
                    "corrected: the meniscus meets each solid at its own angle "
                    "(solver/contacts.py)")
    roughness: float | None = Field(
        None, ge=0, le=1e-7, json_schema_extra={"unit": "m"},
        description="RMS hydrodynamic roughness of this surface; a pair's is the RMS "
                    "combination sqrt(s1^2 + s2^2), a surface left unset counting as "
                    "contact.roughness / sqrt(2); unset on both: contact.roughness")
    yield_strength: float | None = _yield_field(
        None, "yield strength sigma_y of this surface; unset = does not yield (glass is brittle: "
              "it does not flow plastically at these loads). Read only by contact.solid_law = "
              "'elastic_plastic' (solver/contacts.py)")
    hamaker: float | None = Field(
        None, ge=0, le=1e-18, json_schema_extra={"unit": "J"},
        description="Hamaker constant across vacuum A_ii; unset = no van der Waals law for this "
                    "surface's pairs (the paper has none); glass ~9e-20 J, water 3.7e-20 J "
                    "(Lyklema, Fundamentals of Interface and Colloid Science I, Table 12.2)")


class EndEffectorCfg(SurfaceCfg):
    """Contact properties of the beam surface."""

    preload: float = F(1e-5, "N", "sphere.initial_state = 'held': the compressive force with "
                       "which the finger presses the sphere onto the substrate at t = 0 (a "
                       "scene choice: 10 uN, below the 89 uN capillary pull of one bridge)",
                       gt=0, le=1e-2)

    youngs_modulus: float = F(10.2e10, "Pa", "E_e for Hertz contact", gt=0)
    poisson_ratio: float = F(0.35, "-", "nu_e", ge=0, lt=0.5)
    film: float = F(3.5e-9, "m", "adsorbed water film h_le", ge=0, le=1e-6)
    yield_strength: float | None = _copper_yield("end-effector")


class SphereCfg(SurfaceCfg):
    """The glass micro sphere."""

    present: bool = Field(True, description="false: no sphere (free beam)")
    initial_state: Literal["on_substrate", "held"] = Field(
        "on_substrate", description="on_substrate: at rest on the substrate, the finger away; "
        "held: placed by the finger and pressed onto the substrate with endeffector.preload, "
        "both bridges formed, at rest (the lab's state before a release, paper Fig. 1 (g); "
        "the stage's y is then set to hold it, stage.position's y is ignored)")
    radius: float = F(9.7e-5, "m", "sphere radius r0", gt=0, le=1e-2)
    mass: float = F(9.5e-9, "kg", "sphere mass m_o", gt=0)
    youngs_modulus: float = F(7.5e10, "Pa", "E_o", gt=0)
    poisson_ratio: float = F(0.17, "-", "nu_o", ge=0, lt=0.5)
    film: float = F(3.5e-9, "m", "adsorbed water film h_lo", ge=0, le=1e-6)
    contact_point: float = F(0.0399, "m",
                             "x_c: sphere x relative to the beam root at the initial stage x "
                             "(paper l' = 39.9 mm)", gt=0)
    z: float = F(0.0, "m", "sphere z in the lab frame")
    initial_impact_speed: float = F(0.0, "m/s",
                                    "v_imp of the initial sphere/substrate contact (the paper "
                                    "leaves it open; 0 = placed at rest, no impact damping)",
                                    ge=0, le=10.0)


class SubstrateCfg(SurfaceCfg):
    """The copper substrate under the sphere."""

    clearance: float = F(1.5e-7, "m", "y_s - 2 r0: gap end-effector/sphere at the initial state",
                         ge=0)
    youngs_modulus: float = F(10.2e10, "Pa", "E_s", gt=0)
    poisson_ratio: float = F(0.35, "-", "nu_s", ge=0, lt=0.5)
    film: float = F(3.5e-9, "m", "adsorbed water film h_ls", ge=0, le=1e-6)
    yield_strength: float | None = _copper_yield("substrate")


class FluidCfg(Strict):
    """Water (films, bridges) and air (squeeze film), and the ambient state."""

    water_viscosity: float = F(1.0e-3, "Pa*s", "mu", gt=0)
    air_viscosity: float = F(1.86e-5, "Pa*s", "mu_air", gt=0)
    surface_tension: float = F(73e-3, "N/m", "gamma", gt=0)
    contact_angle: float = F(0.0, "rad", "theta_c of every surface that does not set its own "
                             "(endeffector/sphere/substrate.contact_angle)", ge=0, lt=math.pi / 2)
    hamaker: float = F(3.7e-20, "J", "Hamaker constant of water A_33, the medium of a pair "
                       "with water films (Lyklema, Table 12.2)", gt=0, le=1e-18)
    mean_free_path: float = F(6.4e-8, "m", "lambda of air at p_a", gt=0)
    ambient_pressure: float = F(101325.0, "Pa", "p_a (chosen)", gt=0)
    temperature: float = F(298.15, "K", "T (chosen)", gt=0)
    molar_volume: float = F(1.8e-5, "m^3/mol", "V_m of water (chosen)", gt=0)
    relative_humidity: float = F(0.8594, "-",
                                 "RH (chosen: Kelvin radius 3.5 nm, PHYSICS.md §6.2)", gt=0, lt=1)


class ContactCfg(Strict):
    """Hertz contact and its damping, lubrication of the bridges, bridge-state options."""

    law: Literal["hunt_crossley", "paper_impact"] = Field(
        "hunt_crossley", description="contact damping: Hunt-Crossley (history-free, zero at "
        "first touch) or the paper's impact law C_coef |v_imp| (docs/physics.md §5)")
    restitution: float = F(0.9, "-", "Hunt-Crossley: coefficient of restitution e at "
                           "restitution_speed (alpha = (1 - e)/v)", gt=0, le=1)
    restitution_speed: float = F(1.0, "m/s", "Hunt-Crossley: impact speed at which e holds",
                                 gt=0, le=100)
    c_closing: float = F(1.0, "N*s^2/m^2", "paper impact law: C_eo/C_os while closing (loading)",
                         ge=0)
    c_opening: float = F(10.0, "N*s^2/m^2",
                         "paper impact law: C_eo/C_os while opening (unloading)", ge=0)
    hysteresis: Literal["loading_unloading", "paper_sign"] = Field(
        "loading_unloading", description="paper impact law: reading of the paper's C_coef rule "
        "(PHYSICS.md §6.6)")
    meniscus: Literal["printed", "corrected"] = Field(
        "corrected", description="liquid-bridge law: the paper's eqs. 10-14 (cos(theta) in the "
        "Kelvin radius and again in the geometry, one angle per pair, no surface-tension term) "
        "or the corrected toroidal bridge (Kelvin curvature without cos(theta), the sphere's and "
        "the flat's own angles where the meniscus meets them, force at the neck with the "
        "surface tension 2 pi r2 gamma; PHYSICS.md §6.1, docs/physics_interfaces.md)")
    lubrication_law: Literal["reynolds", "printed"] = Field(
        "reynolds", description="bridge squeeze: the Reynolds integral s^2/(h (h+s)^2) or the "
        "paper's printed eq. 27 s(s+2h)/(h (h+s)^2) (PHYSICS.md §6.4)")
    roughness: float = F(1.0e-9, "m", "hydrodynamic roughness: the squeeze film drains at the "
                         "asperity-tip gap + this (regularises the lubrication singularity, "
                         "docs/release.md)", ge=0, le=1e-7)
    squeeze_in_contact: bool = Field(
        True, description="the bridge squeeze also acts while the solids touch (drainage "
        "through the roughness layer, c(roughness)); false: DIVING only, as PHYSICS.md §6 "
        "(docs/physics_interfaces.md 'Bridge squeeze in contact')")
    squeeze_in_contact_law: Literal["rigid", "hertz"] = Field(
        "hertz", description="the squeeze while the solids touch: 'rigid' c(roughness) of the "
        "undeformed profile over the whole wetted disk at the uniform gap rate; 'hertz' the "
        "Reynolds squeeze of the annulus between the Hertz contact circle and the neck on the "
        "Hertz-deformed gap at its local rate (lower: 0.056 against 0.147 N*s/m at rest; "
        "docs/physics_interfaces.md 'Bridge squeeze in contact: the Hertz-deformed gap'). "
        "Only with squeeze_in_contact and lubrication_law = reynolds")
    solid_law: Literal["elastic", "elastic_plastic"] = Field(
        "elastic_plastic", description="the solid contact (default elastic_plastic: the Hertz "
        "peak pressure of the paper's runs, 169-493 MPa, exceeds annealed copper's first-yield "
        "pressure 117 MPa): 'elastic' Hertz; 'elastic_plastic' "
        "Thornton's (1997) elastic-perfectly plastic sphere: Hertz up to the first-yield "
        "pressure of the pair's softer surface (its yield_strength), plastic flattening "
        "beyond, elastic unloading from the flattened radius with the residual dent (history: "
        "each contact's largest indentation), van der Waals adhesion over the flattened area "
        "(docs/physics_interfaces.md 'Elastic-plastic contact')")
    @model_validator(mode="before")
    @classmethod
    def _printed_lubrication_squeezes_rigid(cls, data):
        # The Hertz-deformed squeeze continues the Reynolds integral; the printed eq. 27 has no
        # such continuation, so with it the squeeze in contact is the rigid one unless the
        # scene asks for 'hertz' (then the pair builder refuses the combination by name).
        if (isinstance(data, dict) and data.get("lubrication_law") == "printed"
                and "squeeze_in_contact_law" not in data):
            data = {**data, "squeeze_in_contact_law": "rigid"}
        return data

    @model_validator(mode="after")
    def _hertz_needs_reynolds(self):
        if self.squeeze_in_contact_law == "hertz" and self.lubrication_law != "reynolds":
            raise ValueError("contact.squeeze_in_contact_law = 'hertz' continues the Reynolds "
                             "integral into the contact; with contact.lubrication_law = "
                             f"{self.lubrication_law!r} set squeeze_in_contact_law = 'rigid'")
        return self

    h_min: float = F(0.5e-9, "m", "numerical floor of the squeeze gap (active only where "
                     "gap + roughness is below it)", gt=0, le=1e-7)
    bridge_hysteresis: float = F(1e-12, "m", "band that keeps interface states from chattering",
                                 gt=0, le=1e-9)


class DriveCfg(Strict):
    """Function generator + amplifier at t = 0: V_in = V_amp sin(2 pi f t + phase) (eq. 44)."""

    amplitude: float = F(5.0, "V", "V_amp", ge=0)
    frequency: float = F(OMEGA_PAPER / (2 * math.pi), "Hz", "f = omega / 2 pi", gt=0, le=1e7)
    phase: float = F(0.0, "rad", "phase of the sine at t = 0 (absolute simulation time)")
    enabled: bool = Field(True, description="amplifier output on")
    direction: Literal["y", "z"] = Field(
        "y", description="the bending direction the piezo drives: y, up-down (Fig. 1 (g)-(i), "
        "the y-only scenes); z, left-right across the width (Fig. 1 (c)-(f), planar scenes "
        "only; docs/planar.md 'The drive's direction')")
    max_amplitude: float = F(150.0, "V", "amplifier limit: larger commands are rejected", gt=0)


class StageCfg(Strict):
    """XYZ stage carrying the beam root."""

    position: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="initial root position (x, y, z)",
        json_schema_extra={"unit": "m"})
    max_acceleration: float = F(1.0, "m/s^2", "acceleration limit of every axis", gt=0)
    travel_min: tuple[float, float, float] = Field((-0.05, -0.01, -0.05),
                                                   json_schema_extra={"unit": "m"},
                                                   description="lower travel limit per axis")
    travel_max: tuple[float, float, float] = Field((0.05, 0.01, 0.05),
                                                   json_schema_extra={"unit": "m"},
                                                   description="upper travel limit per axis")


class LaserCfg(Strict):
    """The laser displacement meter (SONY VL10 model), fixed in the lab."""

    spot: float | None = Field(None, description="x_L along the beam at the initial stage x; "
                               "default: the contact point", json_schema_extra={"unit": "m"})
    sample_rate: float = F(1.0e5, "Hz", "samples per second", gt=0, le=1e8)
    bandwidth: float = Field(math.inf, gt=0, allow_inf_nan=True, description="first-order "
                             "bandwidth, inf = ideal", json_schema_extra={"unit": "Hz"})
    resolution: float = F(0.0, "m", "quantisation step, 0 = none; else at least 1e-18 m (a "
                          "subnormal step overflows the quantised reading)", ge=0)

    @field_validator("resolution")
    @classmethod
    def _resolution_step(cls, v):
        if 0 < v < 1e-18:
            raise ValueError(f"must be 0 (no quantisation) or >= 1e-18 m, not {v:g} m")
        return v
    noise_std: float = F(0.0, "m", "white noise standard deviation", ge=0)
    seed: int = Field(0, ge=0, description="noise generator seed")
    range: float = F(5.0e-4, "m", "half measurement span about the zero", gt=0)

    @field_validator("bandwidth")
    @classmethod
    def _no_nan(cls, v):
        if math.isnan(v):
            raise ValueError("must be a number (inf = ideal), got nan")
        return v


class ModelCfg(Strict):
    """Fidelity choices."""

    n_elements: int = Field(120, ge=8, le=480, description="beam finite elements (above ~500 "
                            "the eigen-solve loses mode 1 to round-off)")
    n_modes: int = Field(0, ge=0, le=200, description="retained modes, 0 = all up to mode_cutoff")
    mode_cutoff: float = F(2.5e5, "rad/s", "highest retained natural frequency when n_modes = 0",
                           gt=0)
    residual_flexibility: bool = Field(True, description="Kelvin-Voigt residual of the "
                                       "truncated modes (beam.modal)")
    air_film: Literal["off", "quasi_static", "pde"] = Field("quasi_static",
                                                            description="air squeeze film model")
    flow_factor: Literal["continuum", "slip", "bgk"] = Field("bgk",
                                                             description="Q_p(D) model")
    accommodation: float = F(1.0, "-", "tangential momentum accommodation alpha_acc (below "
                             "1e-3 the walls are specular to round-off: 5e-324 is exactly "
                             "specular, an unbounded flow factor); alpha_acc != 1 with the bgk "
                             "flow factor computes a table once (minutes, with a progress line; "
                             "cached)", ge=1e-3, le=1)
    air_grid: Literal["resolved", "paper"] = Field("resolved", description="PDE grid")
    air_nodes: int = Field(50, ge=5, le=2000, description="PDE nodes")
    air_pde_qs_error: float = F(1e-3, "-", "with air_film = pde, use the quasi-static film where "
                                "its estimated error (2.4 % per unit local squeeze number, "
                                "docs/physics_air_film.md) is below this; 0 = the PDE everywhere",
                                ge=0, le=1)
    after_liftoff: Literal["air_film", "none"] = Field(
        "air_film", description="sphere/substrate force model once the sphere has left")


class SolverCfg(Strict):
    """Integrator choice and tolerances."""

    method: Literal["adaptive", "fixed", "reference"] = Field("adaptive",
                                                              description="integrator")
    # 1e-6 (atol 3e-17 m, the rtol-scaled atol of the convergence ladder; the error norm's
    # scale atol + rtol·0.2 µm is then set by rtol): the loosest rung of `micro-osc-sim bench
    # convergence` at which every held release scene's 32-phase ensemble gives the same
    # per-member outcome as rtol 1e-7 / atol 1e-14 in >= 31 of 32 members and no statistic's
    # interval separates (docs/convergence/held, issue 23 item 8); 1e-5 flips 2 of 32 at 5 V.
    # 3e-2, the earlier default, kept the laser error ~1e-3 but flipped up to 7 of 32 outcomes.
    rtol: float = F(1e-6, "-", "relative tolerance (adaptive, reference)", gt=0, lt=1)
    atol: float = F(3e-17, "m", "absolute position tolerance, scaled with rtol (velocities: "
                    "omega atol); keep it well below the sphere's static indentation (about "
                    "1e-10 m for a 1 um glass sphere on copper, docs/reliability.md)", gt=0)
    dt_fixed: float = F(5e-7, "s", "step of the fixed (paper) method", gt=0, le=1e-3)
    scipy_method: Literal["Radau", "BDF", "LSODA"] = Field(
        "Radau", description="SciPy integrator of the reference method (solve_ivp's method)")
    scipy_atol: float = F(0.0, "m", "absolute position tolerance of the reference method "
                          "(velocities: omega atol); 0 = rtol times the state scales "
                          "(rtol * 1e-7 m on positions)", ge=0)
    dt_max: float = F(1e-4, "s", "largest step while interacting", gt=0, le=1.0)
    energy_balance: bool = Field(False, description="integrate the power of every term into "
                                 "an energy balance (a diagnostic: ~25 % of a contact step's "
                                 "cost; adaptive integrator only)")
    air_force_fraction: float = F(1e-3, "-",
                                  "a sphere resting under a hovering end-effector is not "
                                  "integrated while the air-film force bound stays below this "
                                  "fraction of the force holding it on the substrate; 0 = always "
                                  "integrate", ge=0, le=1)
    skip_rest: bool = Field(True, description="skip integrating a sphere at rest that nothing "
                            "touches (free flight in one exact step, the hovering bound above); "
                            "false = integrate whenever a sphere is present (the baseline of "
                            "bench/skips.py)")


class DriveCommand(Strict):
    """Change the function generator: the same fields as the DriveVoltage message."""

    amplitude: float = F(..., "V", "V_amp", ge=0)
    frequency: float = F(..., "Hz", "f", gt=0, le=1e7)
    phase: float = F(0.0, "rad", "phase at t = 0 of the sine (absolute time)")
    enabled: bool = True
    direction: Literal["y", "z"] = Field(
        "y", description="bending direction the piezo drives (drive.direction)")


def field_limits(cls, name: str) -> dict[str, float]:
    """The numeric bounds (``ge``, ``gt``, ``le``, ``lt``) a schema field declares: the one
    source of a command's limits, used by the scene loader and by ``Simulator.validate``."""
    out = {}
    for meta in cls.model_fields[name].metadata:
        for k in ("ge", "gt", "le", "lt"):
            v = getattr(meta, k, None)
            if v is not None:
                out[k] = v
    return out


def field_unit(cls, name: str) -> str:
    """The unit a schema field declares ('' if none)."""
    extra = cls.model_fields[name].json_schema_extra or {}
    return str(extra.get("unit", "")) if isinstance(extra, dict) else ""


class ApproachCommand(Strict):
    """Move the stage: the same fields as the StageApproach message (omitted axes stay)."""

    x: float | None = Field(None, json_schema_extra={"unit": "m"})
    y: float | None = Field(None, json_schema_extra={"unit": "m"})
    z: float | None = Field(None, json_schema_extra={"unit": "m"})
    max_speed: float = Field(..., ge=1e-12, allow_inf_nan=True,
                             json_schema_extra={"unit": "m/s"},
                             description="speed limit, inf = instantaneous reposition (at "
                             "least 1e-12 m/s: a slower move's duration overflows)")
    relative: bool = False

    @field_validator("max_speed")
    @classmethod
    def _no_nan(cls, v):
        if math.isnan(v):
            raise ValueError("must be a number > 0 (inf = instantaneous), got nan")
        return v


class Command(Strict):
    """One scripted command at simulation time t; exactly one action."""

    t: float = F(..., "s", "simulation time at which it takes effect (at most the duration "
                 "limit: a later command is never applied)", ge=0, le=1e4)
    drive: DriveCommand | None = None
    approach: ApproachCommand | None = None
    support: ApproachCommand | None = None
    zero_laser: bool = False

    @model_validator(mode="after")
    def _one_action(self):
        n = ((self.drive is not None) + (self.approach is not None)
             + (self.support is not None) + bool(self.zero_laser))
        if n != 1:
            raise ValueError(f"a command needs exactly one of drive, approach, support, "
                             f"zero_laser (got {n})")
        return self


class SupportCfg(SurfaceCfg):
    """The support finger of Fig. 1 (b)-(h): a passive finger on its own XYZ stage, touching
    the sphere with its side face (planar scenes, with [plane]; docs/planar.md)."""

    model: Literal["beam", "spring"] = Field(
        "beam", description="beam: the end-effector's copper strip (beam.*) without a piezo, "
        "its modes of both bending directions (the paper: 'these fingers are beams'); spring: "
        "a rigid tip of mass `mass` on the springs `stiffness`")
    stiffness: tuple[float, float] = Field(
        (3228.0, 32.28), json_schema_extra={"unit": "N/m"},
        description="spring: tip stiffness (z, y); default: the strip's cantilever 3 E I / l^3 "
                    "across (lateral_second_moment) and along its thickness")
    mass: float = F(7.78e-5, "kg", "spring: tip mass; default: the strip's effective tip mass "
                    "33/140 rho A l (Rayleigh)", gt=0)
    damping_ratio: float = F(0.01, "-", "spring: damping ratio of the tip", ge=0, le=10)
    width: float = F(3.0e-3, "m", "spring: cross-section along z (beam: beam.width)", gt=0)
    thickness: float = F(3.0e-4, "m", "spring: cross-section along y, the side face's height "
                         "(beam: beam.area / beam.width)", gt=0)
    contact_point: float = F(0.0399, "m", "beam: where along the strip the sphere meets it",
                             gt=0)
    youngs_modulus: float = F(10.2e10, "Pa", "E of the support finger's face", gt=0)
    poisson_ratio: float = F(0.35, "-", "nu of the support finger's face", ge=0, lt=0.5)
    film: float = F(3.5e-9, "m", "adsorbed water film on the support finger", ge=0, le=1e-6)
    yield_strength: float | None = _copper_yield("support finger")
    position: tuple[float, float, float] = Field(
        (0.0, 0.0, 1.0e-3), json_schema_extra={"unit": "m"},
        description="initial stage position (x, y, z): y of the finger's underside, z of its "
                    "centre")
    max_acceleration: float = F(1.0, "m/s^2", "stage acceleration limit of every axis", gt=0)
    travel_min: tuple[float, float, float] = Field((-0.05, -0.01, -0.05),
                                                   json_schema_extra={"unit": "m"},
                                                   description="lower travel limit per axis")
    travel_max: tuple[float, float, float] = Field((0.05, 0.01, 0.05),
                                                   json_schema_extra={"unit": "m"},
                                                   description="upper travel limit per axis")


#: Friction coefficient of glass on copper, clean and dry (static; the model has one μ per
#: pair): 0.68 (Schneider, coefficient-of-friction reference chart,
#: schneider-company.com/coefficient-of-friction-reference-chart; the same value as the
#: Engineering ToolBox table). Blau (Tribology International 34, 585, 2001) warns that a
#: tabulated μ is a property of the tribosystem, not of the materials: a pair's value to set.
GLASS_COPPER_FRICTION = 0.68


class FrictionCfg(Strict):
    """Coulomb friction coefficient of each pair with the sphere (planar scenes)."""

    endeffector: float = F(GLASS_COPPER_FRICTION, "-", "pushing finger - sphere (glass on "
                           "copper, clean and dry: 0.68, Schneider reference chart)", ge=0,
                           le=10)
    support: float = F(GLASS_COPPER_FRICTION, "-", "support finger - sphere", ge=0, le=10)
    substrate: float = F(GLASS_COPPER_FRICTION, "-", "sphere - substrate", ge=0, le=10)


#: Rolling friction length δ_r (m) of a pair: the rolling moment's bound δ_r N. Heim et al.
#: (Phys. Rev. Lett. 83, 3328, 1999) measured rolling-friction forces between silica
#: microspheres (radii 0.5-2.5 um) about 1/100 of their pull-off forces: a moment F_adh R/100,
#: i.e. δ_r ≈ R/100 ≈ 10 nm at R ≈ 1 um, where the normal load is the adhesion (a
#: material length in Dominik & Tielens' model, independent of the radius). A pair's value to
#: set; its effect: docs/planar.md "Sensitivity" (bench/planar_sensitivity.py).
ROLLING_LENGTH = 1.0e-8


class RollingCfg(Strict):
    """Rolling friction length of each pair with the sphere (planar scenes): the rolling
    moment's bound is delta_r times the solid normal load (docs/planar.md "Rolling")."""

    endeffector: float = F(ROLLING_LENGTH, "m", "pushing finger - sphere (10 nm: Heim et "
                           "al. 1999, rolling forces ~1/100 of the pull-off on ~1 um silica "
                           "spheres)", ge=0, le=1e-4)
    support: float = F(ROLLING_LENGTH, "m", "support finger - sphere", ge=0, le=1e-4)
    substrate: float = F(ROLLING_LENGTH, "m", "sphere - substrate", ge=0, le=1e-4)


#: Damping ratio ζ_t of a stuck contact's tangential spring (Mindlin's 8 G* a): a numerical
#: choice more than a measured property (no source gives one for these pairs); the outcomes'
#: dependence on it is docs/planar.md "Sensitivity" (bench/planar_sensitivity.py).
TANGENTIAL_DAMPING = 0.3


class TangentialDampingCfg(Strict):
    """Damping ratio of each pair's stuck tangential spring (planar scenes). A single number
    for ``[plane] tangential_damping`` sets all three."""

    endeffector: float = F(TANGENTIAL_DAMPING, "-", "pushing finger - sphere", ge=0, le=10)
    support: float = F(TANGENTIAL_DAMPING, "-", "support finger - sphere", ge=0, le=10)
    substrate: float = F(TANGENTIAL_DAMPING, "-", "sphere - substrate", ge=0, le=10)


class StepCfg(Strict):
    """A step of the pick and place whose outcome the run reports, judged at time t."""

    name: str = Field(..., description="the step's name in the outcome table")
    kind: Literal["pick", "place", "remove", "release"] = Field(
        ..., description="what is judged (docs/planar.md 'Outcomes'): pick picked/dropped/lost; "
        "place placed/carried/lost; remove (the pushing finger from the side) removed/carried/"
        "held; release (upward) released/carried/held/lost")
    t: float = F(..., "s", "the time at which the step is judged (a step after the duration "
                 "is not judged, as a command after it is not applied)", ge=0, le=1e4)


class PlaneCfg(Strict):
    """A planar scene (Fig. 1 (a)-(i)): the sphere moves in the (z, y) plane, two fingers
    (docs/planar.md)."""

    friction: FrictionCfg = FrictionCfg()
    rolling: RollingCfg = RollingCfg()
    tangential_damping: TangentialDampingCfg = Field(
        TangentialDampingCfg(), description="damping ratio zeta_t of each pair's stuck "
        "tangential spring (Mindlin's 8 G* a), see [plane.tangential_damping]; one number sets "
        "all three; its effect is docs/planar.md 'Sensitivity'")
    steps: list[StepCfg] = Field(default_factory=list,
                                 description="the steps judged, see [[plane.steps]]")
    @field_validator("tangential_damping", mode="before")
    @classmethod
    def _one_damping_for_all(cls, v):
        """``tangential_damping = 0.3``: the same ratio for every pair (the earlier form)."""
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return {"endeffector": v, "support": v, "substrate": v}
        return v

    drive_amplitude: float | None = Field(
        None, ge=0, json_schema_extra={"unit": "V"},
        description="when set, the amplitude of every oscillating phase of the script: the "
                    "initial drive and every drive command that turns the drive on (enabled, "
                    "amplitude > 0) use it instead of their own (a sweep's one voltage axis); "
                    "at most drive.max_amplitude")


class Scene(Strict):
    """A whole scene: physical parameters, fidelity, solver, initial drive, command script."""

    name: str = "scene"
    description: str = ""
    duration: float = F(..., "s", "simulated time", gt=0, le=1e4)
    beam: BeamCfg = BeamCfg()
    piezo: PiezoCfg = PiezoCfg()
    endeffector: EndEffectorCfg = EndEffectorCfg()
    sphere: SphereCfg = SphereCfg()
    substrate: SubstrateCfg = SubstrateCfg()
    fluid: FluidCfg = FluidCfg()
    contact: ContactCfg = ContactCfg()
    drive: DriveCfg = DriveCfg()
    stage: StageCfg = StageCfg()
    laser: LaserCfg = LaserCfg()
    model: ModelCfg = ModelCfg()
    solver: SolverCfg = SolverCfg()
    support: SupportCfg | None = None
    plane: PlaneCfg | None = None
    commands: list[Command] = Field(default_factory=list)

    @model_validator(mode="after")
    def _cross_checks(self):
        b = self.beam
        if self.piezo.x_end > b.length:
            raise ValueError(f"piezo.x_end = {self.piezo.x_end} m must be <= beam.length = "
                             f"{b.length} m")
        if self.sphere.present and not (0 < self.sphere.contact_point <= b.length):
            raise ValueError(f"sphere.contact_point = {self.sphere.contact_point} m is off the "
                             f"beam: it must lie in (0, beam.length = {b.length}] m")
        if self.sphere.present and self.sphere.initial_state == "held":
            if b.initial_state == "steady":
                raise ValueError("sphere.initial_state = 'held' with beam.initial_state = "
                                 "'steady': a held sphere starts with the beam at its static "
                                 "deflection; use beam.initial_state = 'rest'")
            if abs(self.sphere.z - self.stage.position[2]) > 0.5 * b.width:
                raise ValueError(f"sphere.initial_state = 'held' needs the sphere under the "
                                 f"beam at t = 0: |sphere.z - stage.position.z| = "
                                 f"{abs(self.sphere.z - self.stage.position[2])} m exceeds "
                                 f"beam.width / 2 = {0.5 * b.width} m")
        spot = self.laser_spot
        if not (0 < spot <= b.length):
            raise ValueError(f"laser.spot = {spot} m is off the beam: it must lie in "
                             f"(0, beam.length = {b.length}] m")
        for k, name in enumerate("xyz"):
            lo, hi = self.stage.travel_min[k], self.stage.travel_max[k]
            if not lo < hi:
                raise ValueError(f"stage.travel_min.{name} = {lo} m must be < "
                                 f"stage.travel_max.{name} = {hi} m")
            if not lo <= self.stage.position[k] <= hi:
                raise ValueError(f"stage.position.{name} = {self.stage.position[k]} m is outside "
                                 f"the travel [{lo}, {hi}] m")
        if self.model.residual_flexibility and self.beam.damping_c == 0.0:
            raise ValueError("model.residual_flexibility = true needs beam.damping_c > 0 (the "
                             "residual model is the Kelvin-Voigt lag of the truncated modes); "
                             "set model.residual_flexibility = false for an undamped beam")
        if self.drive.amplitude > self.drive.max_amplitude:
            raise ValueError(f"drive.amplitude = {self.drive.amplitude} V exceeds "
                             f"drive.max_amplitude = {self.drive.max_amplitude} V")
        self._plane_checks()
        last = -1.0
        for i, c in enumerate(self.commands):
            if c.t < last:
                raise ValueError(f"commands[{i}].t = {c.t} s is earlier than the command before "
                                 f"it ({last} s): list commands in time order")
            last = c.t
            if c.drive is not None and c.drive.amplitude > self.drive.max_amplitude:
                raise ValueError(f"commands[{i}].drive.amplitude = {c.drive.amplitude} V exceeds "
                                 f"drive.max_amplitude = {self.drive.max_amplitude} V")
        # The interface laws' validity (scene/validity.py): last, on an otherwise valid scene.
        from micro_osc_sim.scene.validity import physics_problems

        problems = physics_problems(self)
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def _plane_checks(self) -> None:
        """What a planar scene needs, and what only a planar scene may use."""
        planar = self.plane is not None
        if self.support is not None and not planar:
            raise ValueError("[support] needs [plane]: the support finger exists only in a "
                             "planar scene")
        if not planar:
            if self.drive.direction != "y":
                raise ValueError("drive.direction = 'z' needs [plane] (a planar scene)")
            for i, c in enumerate(self.commands):
                if c.support is not None:
                    raise ValueError(f"commands[{i}].support needs [support] and [plane]")
                if c.drive is not None and c.drive.direction != "y":
                    raise ValueError(f"commands[{i}].drive.direction = 'z' needs [plane]")
            return
        v = self.plane.drive_amplitude
        if v is not None and v > self.drive.max_amplitude:
            raise ValueError(f"plane.drive_amplitude = {v} V exceeds drive.max_amplitude = "
                             f"{self.drive.max_amplitude} V")
        if self.contact.law != "hunt_crossley":
            raise ValueError("[plane] scenes take contact.law = 'hunt_crossley' (the paper "
                             "impact law's re-latch is not part of the planar model)")
        if self.model.air_film == "pde":
            raise ValueError("[plane] scenes take model.air_film = 'off' or 'quasi_static'")
        if self.sphere.initial_state != "on_substrate":
            raise ValueError("[plane] scenes start from Fig. 1 (a): sphere.initial_state = "
                             "'on_substrate'")
        for i, c in enumerate(self.commands):
            if c.support is not None and self.support is None:
                raise ValueError(f"commands[{i}].support needs a [support] finger")
        last = -1.0
        for i, st in enumerate(self.plane.steps):
            if st.t < last:
                raise ValueError(f"plane.steps[{i}].t = {st.t} s is earlier than the step "
                                 f"before it ({last} s)")
            last = st.t
        sup = self.support
        if sup is not None:
            for k, name in enumerate("xyz"):
                lo, hi = sup.travel_min[k], sup.travel_max[k]
                if not lo < hi:
                    raise ValueError(f"support.travel_min.{name} = {lo} m must be < "
                                     f"support.travel_max.{name} = {hi} m")
                if not lo <= sup.position[k] <= hi:
                    raise ValueError(f"support.position.{name} = {sup.position[k]} m is "
                                     f"outside the travel [{lo}, {hi}] m")
            if sup.model == "beam" and not 0 < sup.contact_point <= self.beam.length:
                raise ValueError(f"support.contact_point = {sup.contact_point} m is off the "
                                 f"strip: it must lie in (0, beam.length = {self.beam.length}] m")

    @property
    def laser_spot(self) -> float:
        """x_L along the beam (m) at the initial stage x."""
        return self.sphere.contact_point if self.laser.spot is None else self.laser.spot

    @property
    def sphere_x(self) -> float:
        """Sphere centre x in the lab frame, m."""
        return self.stage.position[0] + self.sphere.contact_point

    @property
    def laser_x(self) -> float:
        """Laser spot x in the lab frame, m."""
        return self.stage.position[0] + self.laser_spot

    @property
    def y_s(self) -> float:
        """Substrate top y_s = 2 r0 + clearance, m (PHYSICS.md §2)."""
        return 2.0 * self.sphere.radius + self.substrate.clearance

    def finger_sections(self) -> dict:
        """A planar scene's fingers' rectangular cross-sections, {"pusher" | "support":
        (half_z, half_y) m}: the pushing finger the end-effector strip (beam.width along z,
        beam.area/beam.width along y), the support finger the same strip (support.model =
        "beam") or support.width and support.thickness ("spring"). A finger's centre is
        half_y above its underside (``planar.build``)."""
        thick = self.beam.area / self.beam.width
        out = {"pusher": (0.5 * self.beam.width, 0.5 * thick)}
        sup = self.support
        if sup is not None:
            out["support"] = ((0.5 * self.beam.width, 0.5 * thick) if sup.model == "beam"
                              else (0.5 * sup.width, 0.5 * sup.thickness))
        return out
