"""A planar scene (``[plane]``, Fig. 1 (a)-(i)) compiled into a ``PlanarModel`` and its
initial state (docs/planar.md).

Contacts (rows, in this order):

  row  name  finger     surfaces                 normal laws from
  0    eo    pusher     endeffector – sphere     ``solver.contacts.pair_values`` (the y-only row)
  1    sf    support    support – sphere         the same rules on the support's surface
  2    os    substrate  sphere – substrate       the y-only row

Each finger row meets the finger's rectangular cross-section: the pushing finger is the
end-effector strip (beam.width along z, beam.area/beam.width along y), its stage's y the
underside as in the y-only model; the support finger likewise (``support.*``). The pushing
finger's modes: the strip's vertical family (beam.second_moment) and its lateral family
(beam.lateral_second_moment, piezo.lateral_second_moment), each the modes up to
model.mode_cutoff without the residual-flexibility lag (docs/planar.md "Modes"); the support
finger's the strip's without the piezo (support.model = "beam") or one mode per direction
(support.model = "spring").
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from micro_osc_sim.beam.modal import BeamProperties, calibrate_k_mv
from micro_osc_sim.errors import SceneError
from micro_osc_sim.interfaces.states import CONTACT, FLYING, P_AIR_FLYING, interface_params
from micro_osc_sim.planar.equations import mode_offset
from micro_osc_sim.planar.friction import STICK
from micro_osc_sim.planar.layout import (
    I_MODE,
    I_RMODE,
    I_STATE,
    N_IST,
    X_Y,
    X_Z,
)
from micro_osc_sim.planar.model import (
    ContactSpec,
    Finger,
    FingerModes,
    PlanarModel,
    beam_modes,
    compile_model,
    spring_modes,
)
from micro_osc_sim.scene.pairs import ContactRow
from micro_osc_sim.scene.schema import Scene
from micro_osc_sim.solver.contacts import pair_values
from micro_osc_sim.solver.layout import CT_EO, CT_OS
from micro_osc_sim.solver.model import G_GRAVITY, beam_properties, build_model, cached_modal_beam
from micro_osc_sim.solver.policies import resting_indentation

#: The planar contact rows.
ROW_EO, ROW_SF, ROW_OS = 0, 1, 2
PUSHER, SUPPORT = "pusher", "support"
SUPPORT_ROW = ContactRow("sf", "support", "sphere")


@dataclasses.dataclass(frozen=True)
class PlanarSetup:
    """A compiled planar scene: the model, the initial state (X, hybrid states), the y-only
    Model whose pair rows and air table it shares (provenance), the pushing finger's laser
    spot and contact point along it (m)."""

    model: PlanarModel
    x0: np.ndarray
    ist0: np.ndarray
    scene: Scene
    x_c: float
    x_laser: float


def lateral_properties(scene: Scene) -> BeamProperties:
    """The strip's properties for bending across its width (z): the lateral second moments."""
    b, p = scene.beam, scene.piezo
    return dataclasses.replace(beam_properties(scene),
                               ei_beam=b.youngs_modulus * b.lateral_second_moment,
                               ei_piezo=p.youngs_modulus * p.lateral_second_moment)


def _strip_modes(scene: Scene, props: BeamProperties, x_c: float, x_laser: float | None,
                 piezo: bool) -> FingerModes:
    m = scene.model
    if not piezo:  # the bare strip: no piezo layer
        props = dataclasses.replace(props, ei_piezo=0.0, rho_a_piezo=0.0)
    beam = cached_modal_beam(props, m.n_elements, m.n_modes, m.mode_cutoff, False)
    return beam_modes(beam, x_c, x_laser)


def pusher_k_mv(scene: Scene, x_c: float) -> float:
    """k_mv (N m/V): the scene's, or calibrated on the planar vertical family (the retained
    modes without the residual lag, the model the planar simulator runs) to the free amplitude
    piezo.calibration_amplitude at x_c for calibration_voltage at calibration_omega."""
    p, m = scene.piezo, scene.model
    if p.k_mv != "calibrate":
        return float(p.k_mv)
    beam = cached_modal_beam(beam_properties(scene), m.n_elements, m.n_modes, m.mode_cutoff,
                             False)
    return calibrate_k_mv(beam, x_c, p.calibration_amplitude, p.calibration_voltage,
                          p.calibration_omega)


def finger_sections(scene: Scene) -> dict:
    """{finger name: (half_z, half_y) m} of each finger's rectangular cross-section
    (``Scene.finger_sections``, which rerun's plane view draws too)."""
    return scene.finger_sections()


def _support_finger(scene: Scene) -> Finger:
    sup = scene.support
    half_z, half_y = finger_sections(scene)[SUPPORT]
    if sup.model == "beam":
        mz = _strip_modes(scene, lateral_properties(scene), sup.contact_point, None, False)
        my = _strip_modes(scene, beam_properties(scene), sup.contact_point, None, False)
    else:
        mz = spring_modes(sup.stiffness[0], sup.mass, sup.damping_ratio)
        my = spring_modes(sup.stiffness[1], sup.mass, sup.damping_ratio)
    return Finger(SUPPORT, mz, my, half_z, half_y, piezo=False,
                  stage_start=tuple(sup.position), a_max=sup.max_acceleration,
                  travel_min=tuple(sup.travel_min), travel_max=tuple(sup.travel_max),
                  offset=(0.0, -half_y))


def support_pair(scene: Scene) -> np.ndarray:
    """The support–sphere pair row: the y-only rules on the support's surface (its E, ν,
    water film, wetting angle, roughness, Hamaker constant, yield)."""
    sup = scene.support
    vals = pair_values(scene, SUPPORT_ROW)
    vals.update(E_e=sup.youngs_modulus, nu_e=sup.poisson_ratio, h_le=sup.film)
    p = interface_params("eo", vals)
    p[P_AIR_FLYING] = 0.0 if scene.model.air_film == "off" else 1.0
    return p


def build_planar(scene: Scene, rtol: float | None = None, atol: float | None = None
                 ) -> PlanarSetup:
    """Compile a planar scene: the model and the state of Fig. 1 (a) — the sphere at rest on
    the substrate at z = sphere.z, the fingers at their stages' start, at rest, apart."""
    if scene.plane is None:
        raise SceneError(f"'{scene.name}'", ["not a planar scene: it has no [plane] section"])
    y_only = build_model(scene)  # the pair rows, the air table, the resting indentation
    pos = scene.stage.position
    x_c = min(max(scene.sphere_x - pos[0], 0.0), scene.beam.length)
    x_laser = scene.laser_spot
    half_z, half_y = finger_sections(scene)[PUSHER]
    try:
        k_mv = pusher_k_mv(scene, x_c)
    except ValueError as e:
        raise SceneError(f"'{scene.name}'", [f"piezo.k_mv = 'calibrate': {e}"]) from None
    pusher = Finger(PUSHER, _strip_modes(scene, lateral_properties(scene), x_c, None, True),
                    _strip_modes(scene, beam_properties(scene), x_c, x_laser, True),
                    half_z, half_y, piezo=True, k_mv=k_mv,
                    stage_start=tuple(pos), a_max=scene.stage.max_acceleration,
                    travel_min=tuple(scene.stage.travel_min),
                    travel_max=tuple(scene.stage.travel_max), offset=(0.0, -half_y))
    fingers = [pusher]
    e_o = (scene.sphere.youngs_modulus, scene.sphere.poisson_ratio)
    e_e = (scene.endeffector.youngs_modulus, scene.endeffector.poisson_ratio)
    e_s = (scene.substrate.youngs_modulus, scene.substrate.poisson_ratio)
    fr, ro = scene.plane.friction, scene.plane.rolling
    zeta = scene.plane.tangential_damping
    contacts = [ContactSpec("eo", PUSHER, y_only.pairs[CT_EO].copy(), fr.endeffector,
                            (e_e, e_o), zeta.endeffector, ro.endeffector)]
    if scene.support is not None:
        fingers.append(_support_finger(scene))
        e_f = (scene.support.youngs_modulus, scene.support.poisson_ratio)
        contacts.append(ContactSpec("sf", SUPPORT, support_pair(scene), fr.support, (e_f, e_o),
                                    zeta.support, ro.support))
    contacts.append(ContactSpec("os", None, y_only.pairs[CT_OS].copy(), fr.substrate,
                                (e_o, e_s), zeta.substrate, ro.substrate))
    s = scene.solver
    om = 2.0 * math.pi * scene.drive.frequency
    model = compile_model(radius=scene.sphere.radius, mass=scene.sphere.mass,
                          gravity=G_GRAVITY, y_s=scene.y_s, fingers=fingers,
                          contacts=contacts, air=y_only.air, rtol=s.rtol if rtol is None else rtol,
                          atol=s.atol if atol is None else atol, omega_scale=om,
                          length_scale=scene.piezo.calibration_amplitude)
    x0 = np.zeros(mode_offset(model.n_contacts) + 2 * model.n_modes)
    ist0 = np.zeros((model.n_contacts, N_IST))
    ist0[:, I_STATE] = FLYING
    try:
        delta = resting_indentation(y_only, 0.0)
    except ValueError as e:
        raise SceneError(f"'{scene.name}'", [f"sphere.initial_state = 'on_substrate': {e}"]) \
            from None
    x0[X_Z] = scene.sphere.z
    x0[X_Y] = scene.y_s - scene.sphere.radius + delta
    k_os = model.contact_index("os")
    ist0[k_os, I_STATE] = CONTACT
    ist0[k_os, I_MODE] = ist0[k_os, I_RMODE] = STICK
    return PlanarSetup(model, x0, ist0, scene, x_c, x_laser)
